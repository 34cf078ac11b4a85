"""Every file seca writes beside the user's follows one ownership rule (issue 27): a single file (the audit report,
the identified hardware file) replaces an existing one only when its first line is seca's banner with the sha256
of the rest; a folder of figures (``seca simulate --plot DIR``) only when it is new, empty or seca's own. A user's
``notes.md`` was overwritten by ``seca audit --report notes.md`` before."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import pytest

import seca.cli.audit
from seca.audit.obligations.registry import OBLIGATIONS
from seca.audit.runner import AuditResult
from seca.cli.main import main
from seca.derivation.defaults import load_hardware
from seca.files.owned import SHA256_TEXT, check_own_file, seca_wrote, with_banner
from seca.files.paths import REPO_ROOT


@pytest.mark.parametrize("name", ["report.md", "report.html", "identified.toml", "report.txt"])
def test_a_banner_proves_seca_wrote_the_file_until_it_is_edited(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    text = with_banner("# body\n<p>two lines</p>\n", "audit report", path)
    path.write_text(text, encoding="utf-8")
    assert seca_wrote(path)
    first, body = text.split("\n", 1)
    assert first.endswith(hashlib.sha256(body.encode()).hexdigest() + ("" if name.endswith(".toml") else " -->"))
    assert SHA256_TEXT in first and first.startswith("# seca " if name.endswith(".toml") else "<!-- seca ")
    path.write_text(text + "a reviewer's note\n", encoding="utf-8")  # edited: the user's now
    assert not seca_wrote(path)
    path.write_text(first.replace("<!-- ", "# ") + "\n" + body, encoding="utf-8")  # a banner half in one syntax
    assert not seca_wrote(path) or name.endswith(".toml")


def test_what_is_not_seca_s(tmp_path: Path) -> None:
    (tmp_path / "plain.md").write_text("# my notes\n", encoding="utf-8")
    own = tmp_path / "own.md"
    own.write_text(with_banner("x\n", "audit report", own), encoding="utf-8")
    (tmp_path / "link.md").symlink_to(own)
    for name in ("plain.md", "link.md", "missing.md"):
        assert not seca_wrote(tmp_path / name), name
    (tmp_path / "folder.md").mkdir()
    assert not seca_wrote(tmp_path / "folder.md")
    with pytest.raises(ValueError, match="printable ASCII"):
        with_banner("x", "a\nforged line", own)


def test_check_own_file_refuses_a_users_file_a_link_and_a_folder(tmp_path: Path) -> None:
    def refuse(rule: str, detail: str) -> Exception:
        return RuntimeError(f"{rule}: {detail}")

    (tmp_path / "notes.md").write_text("mine\n", encoding="utf-8")
    with pytest.raises(RuntimeError, match="a new file or a file seca wrote"):
        check_own_file(tmp_path / "notes.md", False, refuse)
    check_own_file(tmp_path / "notes.md", True, refuse)  # --force
    (tmp_path / "dir.md").mkdir()
    (tmp_path / "link.md").symlink_to(tmp_path / "notes.md")
    for name in ("dir.md", "link.md"):
        with pytest.raises(RuntimeError, match="a new file or a regular file seca wrote"):
            check_own_file(tmp_path / name, True, refuse)  # never, --force or not
    check_own_file(tmp_path / "new.md", False, refuse)


@dataclass(frozen=True)
class Verdict:
    passed: bool
    detail: str
    derivation: str = ""
    route_a: str = "route A"
    route_b: str = "route B"


def small_result() -> AuditResult:
    """An audit result of the reference hardware with two obligations (typed verdicts: the file's ownership is under
    test, not the audit) and no print-vs-derivation rows."""
    hardware = load_hardware(REPO_ROOT / "examples" / "hardware" / "seca_reference.toml")
    verdicts = [Verdict(True, "holds"), Verdict(True, "holds")]
    return AuditResult(hardware, list(zip(OBLIGATIONS[:2], verdicts, strict=True)), [])


class AuditRan(Exception):  # noqa: N818 (what the stub says happened)
    pass


def test_seca_audit_never_replaces_a_users_report_and_refuses_before_the_audit(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def audit_file(*args: object) -> None:
        raise AuditRan

    monkeypatch.setattr(seca.cli.audit, "audit_file", audit_file)
    notes = tmp_path / "notes.md"
    notes.write_text("# my notes\n", encoding="utf-8")
    assert main(["audit", "--report", str(notes)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "--report" in lines[0] and "a new file or a file seca wrote" in lines[0]
    assert notes.read_text(encoding="utf-8") == "# my notes\n"
    with pytest.raises(AuditRan):  # --force goes on to the audit
        main(["audit", "--report", str(notes), "--force"])


def test_seca_audit_rewrites_its_own_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """The report seca wrote is replaced by the next run; once edited it is the user's and refused."""
    monkeypatch.setattr(seca.cli.audit, "audit_file", lambda *args: small_result())
    report = tmp_path / "audit.html"
    for _ in range(2):
        main(["audit", "--report", str(report)])
        assert seca_wrote(report) and "seca audit" in report.read_text(encoding="utf-8")
    capsys.readouterr()
    report.write_text(report.read_text(encoding="utf-8") + "<!-- reviewed -->\n", encoding="utf-8")
    assert main(["audit", "--report", str(report)]) == 2
    assert "a new file or a file seca wrote" in capsys.readouterr().err


def test_simulate_plot_refuses_a_folder_of_user_files_before_simulating(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "figures"
    folder.mkdir()
    (folder / "fig6_free_space.png").write_bytes(b"my own figure")
    assert main(["simulate", "free-space", "--plot", str(folder)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "fig6_free_space.png" in lines[0]
    assert (folder / "fig6_free_space.png").read_bytes() == b"my own figure"


def test_one_command_never_replaces_anothers_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """A banner or a manifest of another seca command is not this command's: `seca audit --report` refuses an
    identified hardware file (and the very file it audits), `seca simulate --plot` a sweep's folder."""
    from seca.files.output import MARKER, folder_manifest
    from seca.identification.identified_file import with_banner as identified

    monkeypatch.setattr(seca.cli.audit, "audit_file", lambda *args: small_result())
    hardware = tmp_path / "identified.toml"
    hardware.write_text(identified((REPO_ROOT / "examples" / "hardware" / "seca_reference.toml").read_text()),
                        encoding="utf-8")
    before = hardware.read_bytes()
    assert main(["audit", "--hardware", str(hardware), "--report", str(hardware)]) == 2
    assert "--report" in capsys.readouterr().err and hardware.read_bytes() == before
    other = tmp_path / "copy.toml"
    other.write_bytes(before)  # another identified file: seca's, but not an audit report
    assert main(["audit", "--report", str(other)]) == 2
    assert "audit report banner" in capsys.readouterr().err and other.read_bytes() == before

    sweep = tmp_path / "sweep-out"
    sweep.mkdir()
    chunks = {"chunk-00000.parquet": b"PAR1"}
    (sweep / "chunk-00000.parquet").write_bytes(chunks["chunk-00000.parquet"])
    (sweep / MARKER).write_bytes(folder_manifest(chunks, "sweep"))
    assert main(["simulate", "free-space", "--plot", str(sweep)]) == 2
    line = capsys.readouterr().err.strip()
    assert "another seca command" in line and (sweep / "chunk-00000.parquet").exists()


def test_a_plot_folder_seca_wrote_is_replaced_by_the_next_run(tmp_path: Path) -> None:
    """The figures folder's manifest (kind simulate-figures, every file's sha256) makes it seca's: the rule lets
    the next --plot replace it, and only it."""
    from seca.files.output import MARKER, check_output_folder, folder_manifest, write_folder

    files = {"fig.png": b"png"}
    folder = tmp_path / "figures"
    write_folder(folder, {**files, MARKER: folder_manifest(files, "simulate-figures")})
    check_output_folder(folder, kind="simulate-figures")
    (folder / "fig.png").write_bytes(b"edited")
    with pytest.raises(Exception, match="not a seca output as written by seca"):
        check_output_folder(folder, kind="simulate-figures")
