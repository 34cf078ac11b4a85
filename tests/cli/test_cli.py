"""The `seca` command line, run as a real subprocess: help texts, `seca validate`, `seca generate`, refusals."""

from __future__ import annotations

import hashlib
import json
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from seca.files import paths
from seca_command import as_from_a_terminal, run_seca, seca_executable

CLI_TIMEOUT_S = 120
REFERENCE = tomllib.loads(paths.REFERENCE_HARDWARE.read_text(encoding="utf-8"))
GENERATED_FILES = ("manifest.json", "c/seca_controller.h", "c/seca_monitors.h", "c/seca_controller.c",
                   "c/CMakeLists.txt", "c/seca_controller.mk", "numpy/seca_controller.py")


def sha256_of(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def printed_check_value(stdout: str, check_name: str) -> float:
    """The ``(value ...)`` printed on the report line of ``check_name``."""
    match = re.search(rf"^\s*(?:ok|FAIL)\s+{re.escape(check_name)}\s.*\(value ([^)]+)\)\s*$", stdout, re.MULTILINE)
    assert match, f"no {check_name!r} line in:\n{stdout}"
    return float(match.group(1))


# --- expected time-scale ratios, by hand from the TOML numbers --------------------------------------------------

def mechanical_pole_rate() -> float:
    """q / J_bar, q = k_t k_m / R_m + b_m (motor viscous friction), J_bar = J_m + J_a / N_g**2."""
    motor = REFERENCE["motor"]
    q = motor["k_t"] * motor["k_m"] / motor["R_m"] + motor["b_viscous"]
    J_bar = motor["J_m"] + REFERENCE["plate"]["J_a"] / REFERENCE["transmission"]["N_g"] ** 2
    return q / J_bar


def expected_a1_ratio() -> float:
    motor = REFERENCE["motor"]
    return mechanical_pole_rate() / (motor["R_m"] / motor["L_m"])


def expected_a2_ratio() -> float:
    slow = max(mechanical_pole_rate(), 1.0 / REFERENCE["controller"]["tau_q"])
    return slow / math.sqrt(REFERENCE["transmission"]["k_a"] / REFERENCE["plate"]["J_a"])


def test_hand_computed_ratios_of_the_reference_file() -> None:
    # q = 0.05 * 0.05 / 0.6 + 1e-5, J_bar = 8e-5 + 0.02 / 250**2, R_m / L_m = 2000 1/s
    assert expected_a1_ratio() == pytest.approx((0.0025 / 0.6 + 1e-5) / (8e-5 + 3.2e-7) / 2000.0, rel=1e-12)
    assert expected_a2_ratio() == pytest.approx(62.5 / math.sqrt(7.5e5), rel=1e-12)  # 1 / tau_q dominates


# --- help -------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("arguments", "must_mention", "must_not_mention"),
    [
        (("--help",), ("usage: seca", "generate", "validate", "SECA"), ()),
        (("generate", "--help"), ("usage: seca generate", "--hardware", "--out", "--precision", "double", "float",
                                  "manifest.json"), ()),
        (("validate", "--help"), ("usage: seca validate", "--hardware", "self-locking", "--allow-implausible"),
         ("--out",)),
    ],
    ids=["seca", "generate", "validate"],
)
def test_help_exits_zero_and_describes_the_command(arguments: tuple[str, ...], must_mention: tuple[str, ...],
                                                   must_not_mention: tuple[str, ...]) -> None:
    result = run_seca(*arguments)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    # argparse wraps help text; compare on collapsed whitespace
    text = " ".join(result.stdout.split())
    for word in must_mention:
        assert word in text
    for word in must_not_mention:
        assert word not in text


def test_no_command_is_a_usage_error() -> None:
    result = run_seca()
    assert result.returncode == 2
    assert "usage: seca" in result.stderr


def test_unknown_precision_is_a_usage_error(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run_seca("generate", "--out", out, "--precision", "half")
    assert result.returncode == 2
    assert "invalid choice: 'half'" in result.stderr
    assert not out.exists()


# --- seca validate ----------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def validate_reference() -> subprocess.CompletedProcess[str]:
    return run_seca("validate")


def test_validate_without_arguments_checks_the_reference_file(
        validate_reference: subprocess.CompletedProcess[str]) -> None:
    assert validate_reference.returncode == 0, validate_reference.stderr
    assert validate_reference.stderr == ""
    lines = validate_reference.stdout.splitlines()
    assert lines[0] == f"seca validate: {paths.REFERENCE_HARDWARE}"
    assert "FAIL" not in validate_reference.stdout
    assert all(line.startswith("  ok   ") for line in lines[1:])


def test_validate_prints_the_a1_ratio(validate_reference: subprocess.CompletedProcess[str]) -> None:
    printed = printed_check_value(validate_reference.stdout, "A1 time-scale separation")
    expected = expected_a1_ratio()
    assert math.isclose(printed, expected, rel_tol=5e-4)  # 4 significant digits
    assert f"{printed:.4g}" == f"{expected:.4g}"


def test_validate_prints_the_a2_ratio(validate_reference: subprocess.CompletedProcess[str]) -> None:
    printed = printed_check_value(validate_reference.stdout, "A2 time-scale separation")
    assert math.isclose(printed, expected_a2_ratio(), rel_tol=5e-4)


def test_validate_reports_the_failing_check_and_exits_2(tmp_path: Path) -> None:
    text = paths.REFERENCE_HARDWARE.read_text(encoding="utf-8")
    assert text.count("\nmu_max = 0.45") == 1
    bad = tmp_path / "self_locking.toml"
    bad.write_text(text.replace("\nmu_max = 0.45", "\nmu_max = 0.6"), encoding="utf-8")  # > 2 r_p tan(a) / R_c
    result = run_seca("validate", "--hardware", bad)
    assert result.returncode == 2
    assert result.stderr.splitlines()[0].startswith("seca validate: error: clutch.mu_max: ")
    assert re.search(r"^\s*FAIL\s+no self-locking\s", result.stdout, re.MULTILINE)


# --- seca generate ----------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def generated_double(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("cli-double") / "generated"
    return out, run_seca("generate", "--out", out)


@pytest.fixture(scope="module")
def generated_float(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli-float") / "generated"
    result = run_seca("generate", "--out", out, "--precision", "float")
    assert result.returncode == 0, result.stderr
    return out


def test_generate_writes_the_expected_files(generated_double: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, result = generated_double
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    written = sorted(path.relative_to(out).as_posix() for path in out.rglob("*") if path.is_file())
    assert written == sorted(GENERATED_FILES)
    for relative in GENERATED_FILES:
        assert f"wrote {out / relative}" in result.stdout
    assert result.stdout.splitlines()[0] == f"seca generate: {paths.REFERENCE_HARDWARE.name} -> {out} (double)"


def test_manifest_hashes_match_the_files(generated_double: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, _ = generated_double
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert set(manifest["files"]) == set(GENERATED_FILES) - {"manifest.json"}
    for relative, digest in manifest["files"].items():
        assert sha256_of(out / relative) == digest, relative


def test_manifest_hashes_the_hardware_file_bytes(
        generated_double: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, _ = generated_double
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["hardware"]["sha256"] == hashlib.sha256(paths.REFERENCE_HARDWARE.read_bytes()).hexdigest()
    assert manifest["hardware"]["name"] == paths.REFERENCE_HARDWARE.name
    assert manifest["precision"] == "double"


def test_double_precision_header(generated_double: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, _ = generated_double
    header = (out / "c" / "seca_controller.h").read_text(encoding="utf-8")
    assert "typedef double seca_real_t;" in header
    assert "typedef float seca_real_t;" not in header


def test_float_precision_header(generated_float: Path) -> None:
    header = (generated_float / "c" / "seca_controller.h").read_text(encoding="utf-8")
    assert "typedef float seca_real_t;" in header
    assert "typedef double seca_real_t;" not in header
    manifest = json.loads((generated_float / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["precision"] == "float"
    for relative, digest in manifest["files"].items():
        assert sha256_of(generated_float / relative) == digest, relative


def test_generate_refuses_a_bad_file_with_a_one_line_reason(tmp_path: Path) -> None:
    text = paths.REFERENCE_HARDWARE.read_text(encoding="utf-8")
    assert text.count("\nk_p = 4.0e6") == 1
    bad = tmp_path / "negative_stiffness.toml"
    bad.write_text(text.replace("\nk_p = 4.0e6", "\nk_p = -4.0e6"), encoding="utf-8")
    out = tmp_path / "out"
    result = run_seca("generate", "--hardware", bad, "--out", out)
    assert result.returncode == 2
    assert result.stdout == ""
    reason = result.stderr.splitlines()[0]
    assert reason.startswith("seca generate: error: plate.k_p: ")
    assert reason.endswith("(rule: positive)")
    assert "Traceback" not in result.stderr
    assert not out.exists()


# --- seca --version ---------------------------------------------------------------------------------------------

PYPROJECT = tomllib.loads((paths.REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def pinned_in_pyproject() -> dict[str, str]:
    """``{name: version}`` of the ``==`` pins of pyproject.toml, read from the file, not from package metadata."""
    pins = {}
    for requirement in PYPROJECT["project"]["dependencies"]:
        name, sep, version = requirement.partition("==")
        if sep:
            pins[name.strip()] = version.strip()
    return pins


def git_head() -> str | None:
    try:
        result = subprocess.run(["git", "-C", str(paths.REPO_ROOT), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=CLI_TIMEOUT_S, check=False)
    except OSError:
        return None
    return result.stdout.strip() if result.returncode == 0 else None


def test_version_names_the_package_the_pinned_libraries_and_the_commit() -> None:
    result = run_seca("--version")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    lines = result.stdout.splitlines()
    assert lines[0] == f"seca {PYPROJECT['project']['version']}"
    pins = pinned_in_pyproject()
    assert sorted(pins) == ["casadi", "jinja2", "sympy"]
    assert lines[1] == ", ".join(f"{name} {pins[name]}" for name in ("sympy", "casadi", "jinja2"))
    head = git_head()
    if head is None:
        assert len(lines) == 2
    else:
        assert lines[2:] == [f"git commit {head}"]


def test_version_imports_neither_sympy_nor_casadi_nor_pint() -> None:
    code = ("import sys\nfrom seca.cli.main import main\ntry:\n    main(['--version'])\nexcept SystemExit as e:\n"
            "    assert e.code in (0, None), e.code\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'sympy', 'casadi', 'pint', 'numpy'}))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=CLI_TIMEOUT_S,
                            check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[-1] == "[]"


def test_version_omits_the_commit_outside_a_checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from seca.files.version import git_commit

    assert git_commit(tmp_path) is None  # not a git work tree
    assert git_commit(paths.REPO_ROOT / "seca") is None  # inside one, but not its top level
    if git_head() is not None:
        assert git_commit(paths.REPO_ROOT) == git_head()
    monkeypatch.setenv("PATH", str(tmp_path))  # no git at all
    assert git_commit(paths.REPO_ROOT) is None


HOSTILE_TERMINAL_NAME = "hw\x1b[2J\x1b]0;owned\x07\u202eevil\nsecond line.toml"


def test_a_hostile_file_name_reaches_the_terminal_as_one_printable_line(tmp_path: Path) -> None:
    """Names are echoed with every non-printable character escaped (cli.shown): no escape sequence, bidi control
    or newline reaches the terminal, on success (stdout) or refusal (stderr)."""
    good = tmp_path / HOSTILE_TERMINAL_NAME
    good.write_bytes(paths.REFERENCE_HARDWARE.read_bytes())
    accepted = run_seca("validate", "--hardware", good)
    missing = run_seca("validate", "--hardware", tmp_path / ("missing" + HOSTILE_TERMINAL_NAME))
    assert accepted.returncode == 0 and missing.returncode == 2
    header = accepted.stdout.splitlines()[0]
    assert header.startswith("seca validate: ") and "\\x1b[2J" in header and "\\u202e" in header
    assert len(missing.stderr.splitlines()) == 1 and "\\nsecond line" in missing.stderr
    for text in (accepted.stdout, missing.stderr):
        assert "\x1b" not in text and "\u202e" not in text and "\x07" not in text


def test_ctrl_c_is_one_line_and_the_sigint_status() -> None:
    """Ctrl-C during a long command (the engagement simulation runs ~10 s): one line on stderr, exit 130, no
    traceback (a user interrupting seca is not a crash)."""
    import signal
    import time

    process = subprocess.Popen([seca_executable(), "simulate", "engagement"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, preexec_fn=as_from_a_terminal)
    time.sleep(1.5)  # past the interpreter's start and seca's imports, inside the simulation
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines() == ["seca simulate: interrupted"]


#: a process that raises KeyboardInterrupt the moment the command line's first module is imported: the
#: deterministic stand-in for Ctrl-C while seca loads
_INTERRUPT_WHILE_LOADING = """
import builtins, sys
real_import = builtins.__import__

def interrupting(name, *args, **kwargs):
    if name == "seca.errors" or (name == "errors" and args and args[0] and args[0].get("__package__") == "seca"):
        raise KeyboardInterrupt
    return real_import(name, *args, **kwargs)

builtins.__import__ = interrupting
from seca.cli.entry import main
sys.exit(main())
"""


def test_ctrl_c_while_seca_loads_is_one_line_and_the_sigint_status() -> None:
    """Ctrl-C while the command line's modules are imported (before its handler could run): one line, exit 130
    (a 74-line KeyboardInterrupt traceback and exit -2 before, with the console script on seca.cli.main)."""
    done = subprocess.run([sys.executable, "-c", _INTERRUPT_WHILE_LOADING, "audit"], capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 130, done.stderr
    assert done.stderr.strip().splitlines() == ["seca: interrupted"]


@pytest.mark.parametrize("delay", [0.3, 0.8])
def test_ctrl_c_at_any_moment_of_start_up_is_one_line(delay: float) -> None:
    """SIGINT at several moments of `seca audit`'s start-up (its imports, then the command): one line, exit 130,
    never a traceback. The earliest moments (Python's own start, before seca's code runs) are not seca's."""
    import signal
    import time

    process = subprocess.Popen([seca_executable(), "audit"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, preexec_fn=as_from_a_terminal)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130 and "Traceback" not in stderr, (delay, process.returncode, stderr[-800:])
    assert len(stderr.strip().splitlines()) == 1 and stderr.strip().endswith("interrupted")


def test_an_interrupt_python_cannot_raise_is_not_printed(capsys, monkeypatch) -> None:
    """A Ctrl-C inside a weakref callback of the import system reaches sys.unraisablehook (Python prints
    "Exception ignored" and a traceback; seen once in a clean-clone run): the console script's hook drops it (the
    interrupt is remembered and the command ends with its one line) and passes anything else to Python's."""
    import sys

    from seca.errors import quiet_unraisable_interrupt

    class Raising:
        def __init__(self, error: BaseException) -> None:
            self.error = error

        def __del__(self) -> None:
            raise self.error

    monkeypatch.setattr(sys, "unraisablehook", quiet_unraisable_interrupt)
    Raising(KeyboardInterrupt())  # collected at once: its __del__ raises where Python cannot
    assert capsys.readouterr().err == ""
    Raising(ValueError("other"))
    assert "ValueError: other" in capsys.readouterr().err


def test_the_console_script_is_the_entry_with_the_handler() -> None:
    assert PYPROJECT["project"]["scripts"]["seca"] == "seca.cli.entry:main"
