"""``epsilon_dob = 0`` (a DOB attribution term switched off): what the docs say holds (issue 27, the docs and
``seca generate`` disagreed): the file's rules accept it (``seca validate`` exit 0), ``seca generate`` refuses it on
the composite Lyapunov obligation (its hypothesis H2 needs the four DOB gains in one positive ratio to their
adaptation gains), naming ``theorem1.composite``, one line, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from hardware_text import REFERENCE_TEXT
from seca_command import run_seca


@pytest.fixture
def dob_off(tmp_path: Path) -> Path:
    assert REFERENCE_TEXT.count("\n[controller]") == 1 and "epsilon_dob" not in REFERENCE_TEXT
    text = REFERENCE_TEXT.replace("\n[controller]", "\n[controller]\nepsilon_dob = 0.0", 1)
    path = tmp_path / "dob_off.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_rules_accept_a_zero_dob_gain_and_generate_refuses_it_on_the_composite_proof(dob_off: Path,
                                                                                         tmp_path: Path) -> None:
    validated = run_seca("validate", "--hardware", dob_off)
    assert validated.returncode == 0, validated.stdout + validated.stderr
    out = tmp_path / "out"
    generated = run_seca("generate", "--hardware", dob_off, "--out", out)
    lines = generated.stderr.strip().splitlines()
    assert generated.returncode == 2 and len(lines) == 1, generated.stderr
    assert "theorem1.composite" in lines[0] and "--unaudited" in lines[0]
    assert not out.exists()


def test_the_docs_say_what_generate_does() -> None:
    docs = Path(__file__).resolve().parents[2] / "docs"
    for name in ("hardware.md", "controller.md"):
        text = " ".join((docs / name).read_text(encoding="utf-8").split())
        assert "theorem1.composite" in text, name
