"""Shared fixtures: generated folders per (hardware, precision), built once per session; the rules for tools
and slow tests.

- A test that needs an outside tool asks ``require_tool``: in CI (``CI=true``) a missing tool fails the test,
  elsewhere it skips with the reason and the Debian package that has the tool (``debian-packages.txt``).
- ``@pytest.mark.slow`` tests run only with ``--slow`` or in CI; the default run deselects them.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

import support
from seca.files import private

PACKAGE_LIST = Path(__file__).resolve().parent.parent / "debian-packages.txt"
TRUE_WORDS = frozenset({"1", "true", "yes", "on"})


def in_ci() -> bool:
    """True when the CI environment variable says so (``CI=true``, as CI services set it)."""
    return os.environ.get("CI", "").strip().lower() in TRUE_WORDS


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow", action="store_true", default=False,
                     help="also run the tests marked slow (CI=true runs them too)")


def runs_slow_tests(config: pytest.Config) -> bool:
    return bool(config.getoption("--slow")) or in_ci()


def pytest_report_header(config: pytest.Config) -> str:
    if runs_slow_tests(config):
        return "seca: running every test, the slow ones too" + (" (CI: a missing tool fails)" if in_ci() else "")
    return "seca: slow tests deselected (--slow or CI=true runs them)"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if runs_slow_tests(config):
        _modules_with_slow_tests_first(items)
        return
    slow = [item for item in items if item.get_closest_marker("slow") is not None]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if item.get_closest_marker("slow") is None]


def _modules_with_slow_tests_first(items: list[pytest.Item]) -> None:
    """The modules that hold a slow test (minutes each, the longest of the set) first, each module's tests kept
    together, its slow ones first (a module-scoped fixture is set up once): the workers start the longest tests
    at once instead of one of them ending the run alone (measured: the 10-minute test of identify fit ran last)."""
    modules: dict[str, list[pytest.Item]] = {}
    for item in items:
        modules.setdefault(item.nodeid.split("::", 1)[0], []).append(item)
    def rank(item: pytest.Item) -> int:  # 0: minutes, 1: slow, 2: the rest
        return 0 if item.get_closest_marker("minutes") else 1 if item.get_closest_marker("slow") else 2

    # modules by their longest test, each kept together, its longest first (stable): the ten-minute test starts
    # at once instead of ending the run alone (measured: it ran last, with the other worker idle)
    ordered = sorted(modules.values(), key=lambda group: min(rank(i) for i in group))
    items[:] = [item for group in ordered for item in sorted(group, key=rank)]


@pytest.fixture()
def cache_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty XDG cache home of this test; the cache directory is <it>/seca."""
    home = tmp_path / "xdg"
    home.mkdir()
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    monkeypatch.delenv(private.ENVIRONMENT_SWITCH, raising=False)
    return home


@pytest.fixture(scope="session")
def generation_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("generated")


@pytest.fixture(scope="session")
def generated(generation_root: Path):
    """``generated(hardware_name, precision)`` -> folder written by the real pipeline."""

    def make(hardware_name: str, precision: str = "double") -> Path:
        return support.generated_folder(hardware_name, precision, generation_root)

    return make


def debian_package_of(tool: str, package_list: Path = PACKAGE_LIST) -> str | None:
    """The Debian package whose line in ``debian-packages.txt`` names ``tool`` as its probe."""
    for line in package_list.read_text(encoding="utf-8").splitlines():
        fields = line.split()
        if len(fields) >= 2 and not fields[0].startswith("#") and fields[1] == tool:
            return fields[0]
    return None


def missing_tool_message(name: str) -> str:
    package = debian_package_of(name)
    where = f"Debian package {package}" if package else "not in debian-packages.txt"
    return f"{name} is not installed ({where}; ./bootstrap test installs the listed packages)"


def require_tool(name: str) -> str:
    """The path of ``name`` on PATH; a missing tool fails the test in CI and skips it elsewhere."""
    path = shutil.which(name)
    if path is None:
        if in_ci():
            pytest.fail(f"CI: {missing_tool_message(name)}", pytrace=False)
        pytest.skip(missing_tool_message(name))
    return path
