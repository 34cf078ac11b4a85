"""First contact: the ./bootstrap script (run for real on a fake checkout), the rules for missing tools and slow
tests, and the documentation standing on its own (no references outside the repository, api.md = the header)."""

from __future__ import annotations

import hashlib
import os
import platform
import re
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import debian_package_of, missing_tool_message, require_tool
from seca.files import paths

BOOTSTRAP = paths.REPO_ROOT / "bootstrap"
MISSING_PACKAGE = "seca-test-no-such-package"
TIMEOUT_S = 60


# --- ./bootstrap on a fake checkout -----------------------------------------------------------------------------

def write_executable(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


def expected_stamp(checkout: Path) -> str:
    """What the stamp must hold for an installed .venv: pyproject.toml's sha256, the Python version, the folder."""
    digest = hashlib.sha256((checkout / "pyproject.toml").read_bytes()).hexdigest()
    return f"{digest} {platform.python_version()} {checkout.resolve()}\n"


@pytest.fixture
def checkout(tmp_path: Path) -> Path:
    """A copy of ./bootstrap with an 'installed' .venv (stamp matching) whose pip fails loudly if called, a fake
    `seca` that echoes its arguments, and a package list with one package that is missing everywhere."""
    root = tmp_path / "checkout"
    root.mkdir()
    shutil.copy2(BOOTSTRAP, root / "bootstrap")
    (root / "pyproject.toml").write_text("[project]\nname = 'fake'\n", encoding="utf-8")
    (root / "debian-packages.txt").write_text(
        f"# test list\nfake-shell   sh\n{MISSING_PACKAGE}   /nonexistent/seca-test-probe\n", encoding="utf-8")
    write_executable(root / ".venv" / "bin" / "python",
                     f'#!/bin/sh\nif [ "$1" = -m ] && [ "$2" = pip ]; then echo "PIP CALLED" >&2; exit 99; fi\n'
                     f'exec "{sys.executable}" "$@"\n')
    write_executable(root / ".venv" / "bin" / "seca", '#!/bin/sh\necho "fake seca $*"\n')
    (root / ".venv" / ".seca-bootstrap-stamp").write_text(expected_stamp(root), encoding="utf-8")
    return root


def run_bootstrap(root: Path, *arguments: str, **environment: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "SECA_NO_APT": "1", **environment}
    env.pop("VIRTUAL_ENV", None)
    return subprocess.run(["sh", str(root / "bootstrap"), *arguments], capture_output=True, text=True,
                          timeout=TIMEOUT_S, check=False, env=env, stdin=subprocess.DEVNULL)


def test_bootstrap_is_posix_sh() -> None:
    shell = shutil.which("dash") or shutil.which("sh")
    assert shell is not None
    result = subprocess.run([shell, "-n", str(BOOTSTRAP)], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert BOOTSTRAP.read_text(encoding="utf-8").startswith("#!/bin/sh\n")
    assert os.access(BOOTSTRAP, os.X_OK), "./bootstrap must be executable"


def test_test_command_stops_naming_the_missing_package_and_the_command(checkout: Path) -> None:
    result = run_bootstrap(checkout, "test")
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        f"bootstrap: error: missing Debian packages: {MISSING_PACKAGE}; install them with: "
        f"sudo apt-get install {MISSING_PACKAGE}"]
    assert "PIP CALLED" not in result.stderr  # the stamp matched: nothing reinstalled


def test_generate_goes_on_without_the_c_packages(checkout: Path) -> None:
    result = run_bootstrap(checkout, "generate", "--precision", "float")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[-1] == "fake seca generate --precision float"
    assert any(MISSING_PACKAGE in line and line.startswith("bootstrap: note:") for line in lines)


def test_a_changed_pyproject_reinstalls_and_a_failed_install_is_not_marked(checkout: Path) -> None:
    (checkout / "pyproject.toml").write_text("[project]\nname = 'changed'\n", encoding="utf-8")
    result = run_bootstrap(checkout, "generate")
    assert result.returncode == 1
    assert "PIP CALLED" in result.stderr
    assert result.stderr.splitlines()[-1].startswith("bootstrap: error: pip install -e '.[dev]' failed")
    assert not (checkout / ".venv" / ".seca-bootstrap-stamp").exists()


@pytest.mark.parametrize("arguments", [(), ("frobnicate",), ("gen\x1b[31merate",)], ids=["none", "unknown", "escape"])
def test_usage_errors_are_one_line_and_status_2(checkout: Path, arguments: tuple[str, ...]) -> None:
    result = run_bootstrap(checkout, *arguments)
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1
    assert result.stderr.startswith("bootstrap: error: ")
    assert "\x1b" not in result.stderr
    assert result.stdout == ""


def fake_python(folder: Path, version: str, has_ensurepip: bool) -> Path:
    """An interpreter that reports ``version`` and may lack ensurepip (Debian's python3 without python3.X-venv)."""
    minor = version.split(".")[1]
    at_least_3_11 = tuple(int(part) for part in version.split(".")[:2]) >= (3, 11)
    script = f"""#!/bin/sh
case "$2" in
    *version_info\\ \\<*) exit {0 if at_least_3_11 else 1} ;;
    *python_version*) echo {version}; exit 0 ;;
    *import\\ ensurepip*) exit {0 if has_ensurepip else 1} ;;
    *-venv*) echo python3.{minor}-venv; exit 0 ;;
esac
echo "unexpected: $*" >&2
exit 97
"""
    path = folder / f"python{version}"
    write_executable(path, script)
    return path


def test_an_old_python_is_refused_naming_the_version(checkout: Path, tmp_path: Path) -> None:
    shutil.rmtree(checkout / ".venv")
    python = fake_python(tmp_path, "3.9.2", has_ensurepip=True)
    result = run_bootstrap(checkout, "setup", PYTHON=str(python))
    assert result.returncode == 1
    assert result.stderr.splitlines() == [f"bootstrap: error: seca needs Python >= 3.11; {python} is 3.9.2 "
                                          f"(set PYTHON=/path/to/python3.11 or newer)"]
    assert not (checkout / ".venv").exists()


def test_a_python_without_ensurepip_names_the_debian_package(checkout: Path, tmp_path: Path) -> None:
    shutil.rmtree(checkout / ".venv")
    python = fake_python(tmp_path, "3.11.2", has_ensurepip=False)
    result = run_bootstrap(checkout, "setup", PYTHON=str(python))
    assert result.returncode == 1
    assert result.stderr.splitlines() == [f"bootstrap: error: {python} cannot make a virtual environment (no "
                                          f"ensurepip); install it with: sudo apt-get install python3.11-venv"]
    assert not (checkout / ".venv").exists()


# --- tools: fail in CI, skip elsewhere --------------------------------------------------------------------------

def outcome_of_require_tool(name: str) -> BaseException | None:
    """What ``require_tool`` raised: caught whatever it is, so that a skip cannot pass for this test's own skip."""
    try:
        require_tool(name)
    except BaseException as raised:  # pytest's outcomes (skip, fail) derive from BaseException
        return raised
    return None


def test_a_missing_tool_fails_in_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    outcome = outcome_of_require_tool("seca-test-no-such-tool")
    assert isinstance(outcome, pytest.fail.Exception), repr(outcome)
    assert "seca-test-no-such-tool is not installed" in str(outcome)


@pytest.mark.parametrize("ci", [None, "", "false"])
def test_a_missing_tool_skips_outside_ci(monkeypatch: pytest.MonkeyPatch, ci: str | None) -> None:
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    outcome = outcome_of_require_tool("seca-test-no-such-tool")
    assert isinstance(outcome, pytest.skip.Exception), repr(outcome)
    assert "seca-test-no-such-tool is not installed" in str(outcome)


def test_a_present_tool_is_found_in_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CI", "true")
    assert require_tool("sh") == shutil.which("sh")


def test_the_message_names_the_debian_package() -> None:
    assert debian_package_of("arm-none-eabi-gcc") == "gcc-arm-none-eabi"
    assert debian_package_of("arm-none-eabi-nm") == "binutils-arm-none-eabi"
    assert debian_package_of("seca-test-no-such-tool") is None
    assert "Debian package gcc-arm-none-eabi" in missing_tool_message("arm-none-eabi-gcc")


def test_every_required_tool_is_in_the_package_list() -> None:
    """Each tool the tests ask require_tool for has its Debian package in debian-packages.txt."""
    used = set()
    for path in Path(__file__).parents[1].rglob("test_*.py"):
        used |= set(re.findall(r'require_tool\("([^"]+)"\)', path.read_text(encoding="utf-8")))
    used -= {"seca-test-no-such-tool", "sh"}
    assert used, "no require_tool calls found: the pattern is stale"
    assert {tool: debian_package_of(tool) for tool in sorted(used) if debian_package_of(tool) is None} == {}


# --- slow tests: deselected by default, run with --slow or in CI ------------------------------------------------

@pytest.mark.slow
def test_slow_marker_probe() -> None:
    """Does nothing: the probe that the selection tests below collect."""


def collected(*options: str, ci: str | None) -> str:
    env = {key: value for key, value in os.environ.items() if key != "CI"}
    if ci is not None:
        env["CI"] = ci
    probe = f"{Path(__file__).name}::test_slow_marker_probe"
    result = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-p", "no:xdist",
                             "--collect-only", "-q", probe, *options], capture_output=True, text=True,
                            timeout=TIMEOUT_S, check=False, env=env, cwd=Path(__file__).parent)
    return result.stdout


@pytest.mark.parametrize(("options", "ci", "runs"), [((), None, False), (("--slow",), None, True),
                                                     ((), "true", True)],
                         ids=["default", "--slow", "CI=true"])
def test_slow_tests_run_only_when_asked(options: tuple[str, ...], ci: str | None, runs: bool) -> None:
    output = collected(*options, ci=ci)
    assert ("test_slow_marker_probe" in output and "1 deselected" not in output) is runs, output
    assert ("1 deselected" in output) is (not runs), output


# --- the documentation stands on its own ------------------------------------------------------------------------

OUTSIDE_REFERENCES = re.compile(r"\.\./shared|shared/paper|SPEC\.md|SPEC §|SPEC section")


def user_facing_texts() -> dict[str, str]:
    texts = {"README.md": (paths.REPO_ROOT / "README.md").read_text(encoding="utf-8")}
    for doc in sorted((paths.REPO_ROOT / "docs").glob("*.md")):
        texts[f"docs/{doc.name}"] = doc.read_text(encoding="utf-8")
    seca = Path(sys.executable).with_name("seca")
    for command in ((), ("generate",), ("validate",), ("audit",), ("simulate",)):
        result = subprocess.run([str(seca) if seca.exists() else "seca", *command, "--help"], capture_output=True,
                                text=True, timeout=TIMEOUT_S, check=False)
        assert result.returncode == 0, result.stderr
        texts[" ".join(("seca", *command, "--help"))] = result.stdout
    return texts


def test_no_reference_outside_the_repository() -> None:
    found = {name: OUTSIDE_REFERENCES.findall(text) for name, text in user_facing_texts().items()}
    assert {name: hits for name, hits in found.items() if hits} == {}


def test_the_outside_reference_pattern_can_fail() -> None:
    for bad in ("see ../shared/SPEC.md", "the rules of SPEC §2", "paper: shared/paper/x.txt"):
        assert OUTSIDE_REFERENCES.search(bad), bad


def test_the_paper_is_cited() -> None:
    design = (paths.REPO_ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    for part in ("Jinsung Kim", "Seibum B. Choi", "Jiwon J. Oh", "IEEE/ASME Transactions on Mechatronics",
                 "vol. 23, no. 2", "2018", "Adaptive Engagement Control of a Self-Energizing Clutch Actuator"):
        assert part in design, part
    readme = (paths.REPO_ROOT / "README.md").read_text(encoding="utf-8")
    assert "IEEE/ASME Transactions on Mechatronics" in readme


def c_names_in_api_doc() -> set[str]:
    api = (paths.REPO_ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    return set(re.findall(r"\b(seca_[A-Za-z0-9_]+|SECA_[A-Z0-9_]+)\b", api))


def declared_in_header() -> set[str]:
    """The public names of the generated headers (the controller's and the monitors')."""
    header = "".join((paths.GENERATED_DIR / "c" / name).read_text(encoding="utf-8")
                     for name in ("seca_controller.h", "seca_monitors.h"))
    functions = set(re.findall(r"^(?:seca_real_t|void|seca_[a-z]+_t|int)\s+(seca_[A-Za-z0-9_]+)\(", header,
                               re.MULTILINE))
    types = set(re.findall(r"\b(seca_[a-z0-9_]+_t);", header))  # the name a typedef ends with
    enumerators = set(re.findall(r"\b(SECA_(?:MODE|VARIANT|STATUS|HEALTH|REASON)_[A-Z_]+)\b", header))
    return functions | types | enumerators | {"seca_params_default"}


def test_api_doc_names_are_declared_in_the_generated_header() -> None:
    c_dir = paths.GENERATED_DIR / "c"
    header = "".join((c_dir / name).read_text(encoding="utf-8") for name in ("seca_controller.h", "seca_monitors.h"))
    make_fragment = (c_dir / "seca_controller.mk").read_text(encoding="utf-8")
    documented = c_names_in_api_doc() - {"seca_controller"}  # the library target and file names
    make_variables = {name for name in documented if name.startswith("SECA_CONTROLLER_")}
    assert make_variables, "the make fragment's variables are documented"
    assert {name for name in make_variables if not re.search(rf"^{name} :=", make_fragment, re.M)} == set()
    assert {name for name in documented - make_variables if not re.search(rf"\b{name}\b", header)} == set()


def test_every_public_c_name_of_the_header_is_documented() -> None:
    declared = declared_in_header()
    assert {"seca_ctrl_step", "seca_xi", "seca_ctrl_t", "SECA_MODE_ENGAGE", "seca_lyapunov_W_bound"} <= declared
    assert declared - c_names_in_api_doc() == set()


def test_every_public_numpy_name_is_documented() -> None:
    module = (paths.GENERATED_DIR / "numpy" / "seca_controller.py").read_text(encoding="utf-8")
    match = re.search(r"^__all__ = \[(.*?)\]", module, re.MULTILINE | re.DOTALL)
    assert match
    public = set(re.findall(r'"(\w+)"', match.group(1)))
    api = (paths.REPO_ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    assert {"Controller", "xi", "lyapunov_V"} <= public
    assert {name for name in public if not re.search(rf"`{name}\b", api)} == set()
