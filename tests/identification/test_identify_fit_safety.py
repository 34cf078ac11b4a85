"""`seca identify fit` never destroys a user's file, refuses a plan of another draft, and refuses (or marks) a misfit.

The refusals come before the fit, so these tests need no fit: the log folder holds only a plan.json (F4) or is any
folder (F1, F2: the targets are checked before the logs are read); the misfit check (F8) runs on a stubbed fit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from seca.derivation.defaults import load_hardware
from seca.errors import IdentificationError
from seca.files import paths
from seca.files.owned import seca_wrote
from seca.identification import fit as fit_module
from seca.identification.estimator import Fit
from seca.identification.fit import MISFIT_NOTE, check_plan_draft, misfits, run_fit, summarize
from seca.identification.identified_file import BANNER, identified_toml
from seca.identification.model import FIT_KEYS
from seca.identification.uncertainty import covariance
from seca_command import seca_executable

DRAFT = paths.REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"


def _seca(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([seca_executable(), *args], capture_output=True, text=True, check=False, cwd=cwd)


def _refused(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert all(word in lines[0] for word in words), lines[0]


@pytest.fixture()
def case(tmp_path: Path) -> Path:
    """A draft, a log folder (a plan.json and a measured log) and a user's folder of files, in tmp_path."""
    shutil.copy(DRAFT, tmp_path / "draft.toml")
    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "plan.json").write_text("{}\n", encoding="utf-8")
    (logs / "steps_low.csv").write_text("time_s,voltage_v,encoder_counts\n0,0,0\n", encoding="utf-8")
    return tmp_path


def _fit(case: Path, *args: str) -> subprocess.CompletedProcess:
    return _seca("identify", "fit", "--hardware", "draft.toml", "--logs", "logs", *args, cwd=case)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# --- F1: --out ---------------------------------------------------------------------------------------------------

def test_out_is_never_the_draft_nor_a_log_even_with_force(case: Path) -> None:
    before = _snapshot(case)
    os.link(case / "draft.toml", case / "hard-link.toml")
    before["hard-link.toml"] = before["draft.toml"]
    for out, words in (("draft.toml", "not the --hardware draft"), ("./draft.toml", "not the --hardware draft"),
                       ("hard-link.toml", "not the --hardware draft"), ("logs/steps_low.csv", "outside the --logs"),
                       ("logs/plan.json", "outside the --logs"), ("logs/new.toml", "outside the --logs")):
        for force in ((), ("--force",)):
            _refused(_fit(case, "--out", out, *force), "--out", words)
    assert _snapshot(case) == before  # nothing written, not even a report


def test_an_existing_user_file_is_refused_unless_force(case: Path) -> None:
    (case / "mine.toml").write_text("user = 1\n", encoding="utf-8")
    _refused(_fit(case, "--out", "mine.toml"), "--out mine.toml", "identified file seca wrote", "--force")
    assert (case / "mine.toml").read_text(encoding="utf-8") == "user = 1\n"
    assert not (case / "mine-report").exists()
    # with --force the file may be replaced: the next check (the log folder's plan.json) is what refuses here
    _refused(_fit(case, "--out", "mine.toml", "--force"), "logs/plan.json")


def test_seca_wrote_only_an_unmodified_banner_file(tmp_path: Path) -> None:
    body = "[motor]\nR_m = 0.6\n"
    import hashlib

    own = tmp_path / "own.toml"
    own.write_text(BANNER + hashlib.sha256(body.encode()).hexdigest() + "\n" + body, encoding="utf-8")
    assert seca_wrote(own)
    own.write_text(own.read_text(encoding="utf-8") + "# edited\n", encoding="utf-8")
    assert not seca_wrote(own)  # edited after seca wrote it: the user's now
    (tmp_path / "plain.toml").write_text(body, encoding="utf-8")
    assert not seca_wrote(tmp_path / "plain.toml") and not seca_wrote(tmp_path / "missing.toml")
    os.symlink(own, tmp_path / "link.toml")
    assert not seca_wrote(tmp_path / "link.toml")


# --- F2: the report folder ---------------------------------------------------------------------------------------

def test_the_report_never_overwrites_user_files_nor_the_logs(case: Path) -> None:
    user = case / "out2"
    user.mkdir()
    for name in ("ident.md", "ident.html", "ident-residuals-01.png"):
        (user / name).write_text("user's\n", encoding="utf-8")
    (case / "rep").mkdir()
    (case / "rep" / "report.md").write_text("user's report\n", encoding="utf-8")
    (case / "out2" / "ident-report").mkdir()
    (case / "out2" / "ident-report" / "notes.txt").write_text("mine\n", encoding="utf-8")
    before = _snapshot(case)
    _refused(_fit(case, "--out", "out2/ident.toml"), "--report", "notes.txt")
    _refused(_fit(case, "--out", "new.toml", "--report", "rep"), "--report", "report.md")
    _refused(_fit(case, "--out", "new.toml", "--report", "logs"), "--report", "outside the --logs")
    _refused(_fit(case, "--out", "new.toml", "--report", "logs/sub", "--force"), "--report", "outside the --logs")
    _refused(_fit(case, "--out", "coll/x.toml", "--report", "coll"), "--report", "does not hold --out")
    assert _snapshot(case) == before and not (case / "new.toml").exists()


# --- F4: the plan's draft ----------------------------------------------------------------------------------------

def _plan_folder(folder: Path, sha256: str) -> Path:
    folder.mkdir()
    from seca.identification.design import plan_from_hardware
    from seca.identification.plan_file import write_plan

    write_plan(plan_from_hardware(DRAFT), folder / "plan")
    text = (folder / "plan" / "plan.json").read_text(encoding="utf-8")
    real = load_hardware(DRAFT).source_sha256
    (folder / "plan.json").write_text(text.replace(real, sha256), encoding="utf-8")
    return folder


def test_a_draft_of_another_plan_is_refused_naming_the_sha256(tmp_path: Path) -> None:
    draft = load_hardware(DRAFT)
    logs = _plan_folder(tmp_path / "logs", "0" * 64)
    with pytest.raises(IdentificationError) as refusal:
        check_plan_draft(draft, logs, draft_changed=False)
    message = str(refusal.value)
    assert "plan.json: hardware.sha256" in message and "seca_reference.toml" in message
    assert "re-plan" in message and "--draft-changed" in message and "\n" not in message
    note = check_plan_draft(draft, logs, draft_changed=True)
    assert note is not None and "--draft-changed" in note
    assert check_plan_draft(draft, _plan_folder(tmp_path / "same", draft.source_sha256), False) is None
    result = _seca("identify", "fit", "--hardware", str(DRAFT), "--logs", str(logs), "--out", str(tmp_path / "o.toml"))
    _refused(result, "hardware.sha256", "--draft-changed")
    assert not (tmp_path / "o.toml").exists() and not (tmp_path / "o-report").exists()


# --- F8: a misfit ------------------------------------------------------------------------------------------------

def _result(rms_counts: float) -> object:
    """A FitResult of one experiment whose encoder residual has rms ``rms_counts``."""
    draft = dict(load_hardware(DRAFT).values)
    fields = ("R_m", "k_t", "T_coulomb_m")
    jacobian = np.eye(3) * 100.0
    residual = np.full(8, rms_counts)
    fit = Fit(fields, np.log([1.2, 0.9, 1.1]), covariance(jacobian), {("steps_low", "encoder"): rms_counts},
              {("steps_low", "encoder"): residual}, {}, jacobian)
    return summarize(draft, [], fit, tuple(f for _, f in FIT_KEYS), {"k_m": "motor.k_m",
                                                                     "T_static_m": "motor.T_static"})


def test_misfit_is_a_residual_far_above_the_sensor_level() -> None:
    assert misfits(_result(0.3)) == []  # the quantizer's 0.29 counts: noise
    assert misfits(_result(2.5)) == []
    (line,) = misfits(_result(70.0))
    assert "steps_low encoder" in line and "70" in line and "0.29" in line


def test_a_misfit_is_refused_unless_accepted_then_marked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    draft = load_hardware(DRAFT)
    text = DRAFT.read_text(encoding="utf-8")
    monkeypatch.setattr(fit_module, "fit_folder", lambda *args: (_result(70.0), draft, text, None))
    monkeypatch.setattr("seca.identification.report.residual_figures", lambda result: [b"png"])
    out, logs = tmp_path / "o.toml", tmp_path / "logs"
    logs.mkdir()
    with pytest.raises(IdentificationError, match=r"steps_low encoder.*nothing written.*--accept-misfit"):
        run_fit(DRAFT, logs, out)
    assert not out.exists() and not (tmp_path / "o-report").exists()
    lines = run_fit(DRAFT, logs, out, accept_misfit=True)
    assert any(line.startswith("warning: steps_low encoder") and MISFIT_NOTE in line for line in lines)
    assert f"# WARNING: {MISFIT_NOTE}" in out.read_text(encoding="utf-8").splitlines()[1]
    assert MISFIT_NOTE in (tmp_path / "o-report" / "report.md").read_text(encoding="utf-8")
    assert MISFIT_NOTE in (tmp_path / "o-report" / "report.html").read_text(encoding="utf-8")
    assert seca_wrote(out)
    run_fit(DRAFT, logs, out, accept_misfit=True)  # seca's own file and report folder: replaced


def test_a_changed_draft_note_is_in_the_file_and_the_report() -> None:
    note = "the draft \"d.toml\" is not the plan's: fitted with --draft-changed"
    text = identified_toml(DRAFT.read_text(encoding="utf-8"), _result(0.3), (note,))
    assert text.splitlines()[0].startswith(BANNER) and text.splitlines()[1] == f"# WARNING: {note}"
