"""The derivation cache (seca.derivation.cache): what it saves equals a fresh derivation, and it loads a store
only from the user's private cache directory, owned by the user, closed to others, with its hash intact."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from seca.derivation import cache
from seca.files import paths, private


def generate_in_subprocess(cache_home: Path, out: Path) -> None:
    """`seca generate` in a fresh interpreter: derives what the store lacks and saves the store."""
    environment = {**os.environ, "XDG_CACHE_HOME": str(cache_home)}
    environment.pop(private.ENVIRONMENT_SWITCH, None)
    subprocess.run([sys.executable, "-m", "seca.cli.main", "generate", "--out", str(out)], check=True, env=environment,
                   capture_output=True, cwd=paths.REPO_ROOT)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The XDG cache home of one cold `seca generate` run (its output in <it>/out); derived once per module."""
    home = tmp_path_factory.mktemp("xdg")
    generate_in_subprocess(home, home / "out")
    return home


@pytest.fixture()
def saved(first_run: Path, cache_home: Path) -> Path:
    """This test's copy of the store the first run saved, in the test's own cache directory (0700, file 0600)."""
    (stored,) = (first_run / "seca").glob("derivation-*.pickle")
    path = cache.cache_file()
    assert path is not None and path.name == stored.name
    path.parent.mkdir(mode=0o700)
    path.write_bytes(stored.read_bytes())
    path.chmod(0o600)
    return path


def resolve(name: str) -> object:
    """The decorated function a store key names ('seca.derivation.reduction.xi')."""
    module, _, attribute = name.rpartition(".")
    return getattr(importlib.import_module(module), attribute)


def test_saved_store_equals_a_fresh_derivation(saved: Path) -> None:
    """Every saved (function, arguments) result equals the function's result derived afresh in this process."""
    store = cache.load()
    names = {name for name, _ in store}
    for product in ("seca.derivation.exports.derived_constants", "seca.derivation.exports.static_functions",
                    "seca.derivation.controller.discrete_stages", "seca.derivation.lyapunov.monitor_functions",
                    "seca.derivation.gains.gains", "seca.codegen.context.printed_relations"):
        assert product in names
    with cache.fresh():
        for (name, arguments), value in store.items():
            assert resolve(name)(*arguments) == value, name


def test_the_comparison_can_fail(saved: Path) -> None:
    """A store whose entry was altered (a sign flipped in the control law) differs from the fresh derivation."""
    store = cache.load()
    key = next(k for k in store if k[0] == "seca.derivation.law.control_law")
    with cache.fresh():
        assert resolve(key[0])(*key[1]) != -store[key]


def files_of(folder: Path) -> dict[Path, bytes]:
    return {path.relative_to(folder): path.read_bytes() for path in folder.rglob("*") if path.is_file()}


def test_generation_from_the_cache_is_byte_identical(first_run: Path, tmp_path: Path) -> None:
    """A second run, which loads the store instead of deriving, writes the same files as the first (cold) run."""
    generate_in_subprocess(first_run, tmp_path / "second")
    first = files_of(first_run / "out")
    assert first and files_of(tmp_path / "second") == first


def test_store_location_and_modes(first_run: Path) -> None:
    """seca generate created <XDG_CACHE_HOME>/seca with mode 0700 and the store with mode 0600."""
    (stored,) = (first_run / "seca").glob("derivation-*.pickle")
    assert oct(stored.parent.stat().st_mode & 0o777) == "0o700"
    assert oct(stored.stat().st_mode & 0o777) == "0o600"


def test_copy_loads(saved: Path) -> None:
    """The checks below start from a store that loads: each then breaks one condition."""
    assert cache.load()


def test_directory_open_to_others_is_not_used(saved: Path) -> None:
    saved.parent.chmod(0o755)
    assert cache.load() == {}
    saved.parent.chmod(0o700)
    assert cache.load()


def test_file_open_to_others_is_not_used(saved: Path) -> None:
    saved.chmod(0o644)
    assert cache.load() == {}


def test_linked_file_is_not_followed(saved: Path, tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere.pickle"
    saved.rename(elsewhere)
    saved.symlink_to(elsewhere)
    assert cache.load() == {}


def test_linked_directory_is_not_used(saved: Path, tmp_path: Path) -> None:
    folder = saved.parent
    moved = tmp_path / "moved"
    folder.rename(moved)
    folder.symlink_to(moved, target_is_directory=True)
    assert cache.load() == {}


@pytest.mark.skipif(os.getuid() != 0, reason="changing a file's owner needs root")
def test_file_of_another_user_is_not_used(saved: Path) -> None:
    os.chown(saved, 12345, -1)
    assert cache.load() == {}


def test_altered_content_is_not_used(saved: Path) -> None:
    content = bytearray(saved.read_bytes())
    content[-10] ^= 0xFF
    saved.write_bytes(bytes(content))
    assert cache.load() == {}


def test_truncated_content_is_not_used(saved: Path) -> None:
    saved.write_bytes(saved.read_bytes()[: len(cache.MAGIC) + 40])
    assert cache.load() == {}


def test_switched_off(saved: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(private.ENVIRONMENT_SWITCH, "off")
    assert cache.load() == {}
    assert cache.save() is None


def test_key_covers_sources_and_versions() -> None:
    """The store's name changes with any hardware-field, derivation, audit or codegen source (the key is over
    their bytes)."""
    key = cache.derivation_key()
    assert len(key) == 64 and key == cache.derivation_key()
    assert cache.SOURCE_PACKAGES == ("seca.hardware", "seca.derivation", "seca.audit", "seca.codegen")
    assert {"sympy", "mpmath", "z3-solver"} <= set(cache.VERSIONED)
