"""`generated/` is exactly a fresh `seca generate`, and generation is deterministic across processes."""

from __future__ import annotations

import difflib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from seca.files import paths
from seca.pipeline.generate import generate_files

REFRESH = "seca generate   # regenerates generated/ for examples/hardware/seca_reference.toml"


def tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_committed_generated_folder_is_fresh() -> None:
    fresh = generate_files(paths.REFERENCE_HARDWARE).files
    committed = tree(paths.GENERATED_DIR)
    assert sorted(committed) == sorted(fresh), f"generated/ has other files than a fresh generation; run: {REFRESH}"
    for name, data in fresh.items():
        if committed[name] != data:
            diff = "".join(difflib.unified_diff(committed[name].decode().splitlines(True),
                                                data.decode().splitlines(True), f"generated/{name}", "fresh"))
            raise AssertionError(f"generated/{name} is stale; run: {REFRESH}\n{diff[:4000]}")


def run_generate(out: Path, hash_seed: str, precision: str) -> None:
    environment = dict(os.environ, PYTHONHASHSEED=hash_seed)
    command = [sys.executable, "-m", "seca.cli.main", "generate", "--out", str(out), "--precision", precision]
    result = subprocess.run(command, env=environment, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr


@pytest.mark.slow
def test_two_generations_are_byte_identical(tmp_path: Path) -> None:
    """Two processes with different hash seeds (set and dict orders differ) write identical trees."""
    for precision in ("double", "float"):
        first, second = tmp_path / f"a-{precision}", tmp_path / f"b-{precision}"
        run_generate(first, "1", precision)
        run_generate(second, "4242", precision)
        assert tree(first) == tree(second)


def test_precisions_differ_only_where_they_should() -> None:
    double = generate_files(paths.REFERENCE_HARDWARE, "double").files
    single = generate_files(paths.REFERENCE_HARDWARE, "float").files
    assert b"typedef double seca_real_t;" in double["c/seca_controller.h"]
    assert b"typedef float seca_real_t;" in single["c/seca_controller.h"]
    source = single["c/seca_controller.c"].decode()
    body = source.split("const seca_params_t seca_params_default")[1]
    assert "double" not in body, "the float source mentions double"
    assert double["numpy/seca_controller.py"].replace(b"Precision: double", b"Precision: float") == \
        single["numpy/seca_controller.py"]


def test_float_source_has_only_float_literals() -> None:
    """Every floating literal of the float build carries the F suffix (no silent double arithmetic)."""
    import re

    source = generate_files(paths.REFERENCE_HARDWARE, "float").files["c/seca_controller.c"].decode()
    code = re.sub(r"/\*.*?\*/", "", source, flags=re.S)
    literals = re.findall(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)([fFlL]?)", code)
    assert literals, "no literal found: the pattern is wrong"
    assert [text for text, suffix in literals if suffix != "F"] == []
