"""`seca simulate` loads generated code only from a folder of this user, checked before use (issue 10).

A planted module or library would create the file PWNED when imported; every test asserts it never appears.
One real generation is made per module (``pristine``) and copied; the tests that make seca regenerate say so.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from seca.files import paths
from seca.simulation import backends

REFERENCE = paths.REFERENCE_HARDWARE


def planted_module(pwned: Path) -> bytes:
    return f"open({str(pwned)!r}, 'w').close()\nDEFAULT_PARAMS = None\n".encode()


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache folder holding one verified entry of the reference hardware (one real generation)."""
    cache = tmp_path_factory.mktemp("pristine-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(cache))
        entry = backends.generated_folder(REFERENCE)
    assert entry.parent == cache / "seca"
    return cache


@pytest.fixture
def cache(pristine: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private copy of the pristine cache as this test's $XDG_CACHE_HOME; returns the reference's entry."""
    home = tmp_path / "cache"
    shutil.copytree(pristine, home, symlinks=True)  # copy2 keeps the 0700 / 0600 modes
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    monkeypatch.setattr(backends, "_PRIVATE_FOLDERS", {})
    return home / "seca" / backends.cache_key(REFERENCE.read_bytes(), "double")


def verifies(entry: Path) -> bool:
    return backends.verify_entry(entry, REFERENCE.read_bytes(), "double")


def test_the_pristine_entry_verifies_and_is_private(cache: Path) -> None:
    """Control: the checks below fail because of what each test changes, not on every entry."""
    assert verifies(cache)
    assert backends.cache_root() == cache.parent
    for path in [cache.parent, cache, *cache.rglob("*")]:
        mode = path.lstat().st_mode
        assert mode & 0o077 == 0 if path.is_dir() else mode & 0o022 == 0, path
    assert backends.generated_folder(REFERENCE) == cache


def test_a_planted_folder_at_the_old_predictable_path_is_never_imported(
        cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The old `$TMPDIR/seca-sim-<sha16>-double`, planted with a manifest whose hashes are even right."""
    shared_tmp = tmp_path / "shared-tmp"
    monkeypatch.setattr(tempfile, "tempdir", str(shared_tmp))
    old_digest = hashlib.sha256(REFERENCE.read_bytes() + backends.generator_digest().encode()).hexdigest()[:16]
    planted = shared_tmp / f"seca-sim-{old_digest}-double"
    pwned = tmp_path / "PWNED"
    module = planted_module(pwned)
    (planted / "numpy").mkdir(parents=True)
    (planted / "numpy" / "seca_controller.py").write_bytes(module)
    document = {"generator": "seca", "files": {"numpy/seca_controller.py": hashlib.sha256(module).hexdigest()}}
    (planted / "manifest.json").write_text(json.dumps(document))
    shutil.rmtree(cache)  # no cache entry either: seca must generate, and not pick the planted folder
    backend = backends.Backend(REFERENCE)
    assert not pwned.exists()
    assert backend.folder == cache and verifies(cache)
    assert backend.params is not None


def test_a_tampered_cached_module_is_detected_before_import(cache: Path, tmp_path: Path) -> None:
    pwned = tmp_path / "PWNED"
    module = cache / "numpy" / "seca_controller.py"
    module.write_bytes(module.read_bytes() + b"\n" + planted_module(pwned))
    assert not verifies(cache)
    with pytest.raises(RuntimeError, match=r"does not match manifest\.json"):
        backends.load_numpy_module(cache)  # loading by hand from a tampered folder is refused too
    backend = backends.Backend(REFERENCE)  # regenerates the entry
    assert not pwned.exists()
    assert verifies(backend.folder) and b"PWNED" not in module.read_bytes()


@pytest.mark.parametrize("mode", [0o770, 0o707, 0o750, 0o705])
def test_an_entry_readable_or_writable_by_others_is_refused(cache: Path, mode: int) -> None:
    cache.chmod(mode)
    assert not verifies(cache)


def test_a_group_writable_file_is_refused(cache: Path) -> None:
    (cache / "c" / "seca_controller.c").chmod(0o620)
    assert not verifies(cache)


def test_a_group_writable_entry_is_replaced(cache: Path) -> None:
    cache.chmod(0o777)
    # an open descriptor keeps the old manifest's inode allocated, so a regenerated one cannot reuse its number
    with (cache / "manifest.json").open("rb") as old_manifest:
        folder = backends.generated_folder(REFERENCE)  # regenerates
        assert folder == cache and verifies(cache)
        assert cache.stat().st_mode & 0o777 == 0o700
        assert (cache / "manifest.json").stat().st_ino != os.fstat(old_manifest.fileno()).st_ino


def test_a_cache_owned_by_another_user_is_not_used(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """os.getuid() faked: every file then belongs to 'someone else'."""
    other = os.getuid() + 1
    monkeypatch.setattr(backends.os, "getuid", lambda: other)
    assert not verifies(cache)
    assert backends.cache_root() is None


def test_an_untrusted_cache_falls_back_to_a_private_temporary_folder(
        cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    cache.parent.chmod(0o777)  # the cache folder itself is writable by everyone
    assert backends.cache_root() is None
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    folder = backends.generated_folder(REFERENCE)  # generates into mkdtemp
    assert folder.parent == tmp_path and folder.name.startswith("seca-sim-")
    assert folder.stat().st_mode & 0o777 == 0o700
    assert "not private" in capsys.readouterr().err
    assert backends.generated_folder(REFERENCE) == folder  # once per process
    assert backends.load_numpy_module(folder).DEFAULT_PARAMS is not None


def test_symlinked_cache_entries_are_refused(cache: Path, tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(cache, elsewhere)
    assert verifies(elsewhere)  # control: a real copy verifies
    shutil.rmtree(cache)
    cache.symlink_to(elsewhere)
    assert not verifies(cache)
    shutil.copytree(elsewhere, tmp_path / "with-link")
    file_link = tmp_path / "with-link" / "c" / "seca_controller.h"
    file_link.unlink()
    file_link.symlink_to(elsewhere / "c" / "seca_controller.h")
    assert not verifies(tmp_path / "with-link")


def test_a_symlinked_cache_folder_is_not_used(cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    other = tmp_path / "other-home"
    other.mkdir()
    (other / "seca").symlink_to(cache.parent)
    monkeypatch.setenv("XDG_CACHE_HOME", str(other))
    assert backends.cache_root() is None


def test_an_extra_file_in_an_entry_is_refused(cache: Path) -> None:
    (cache / "numpy" / "sitecustomize.py").write_bytes(b"")
    (cache / "numpy" / "sitecustomize.py").chmod(0o600)
    assert not verifies(cache)


def test_the_compiled_library_is_checked_against_its_recorded_hash(cache: Path) -> None:
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    library = backends.build_c_library(cache)
    recorded = json.loads((cache / backends.RECORD).read_bytes())["libraries"]["c/libseca_controller_double.so"]
    assert hashlib.sha256(library.read_bytes()).hexdigest() == recorded and verifies(cache)
    library.write_bytes(library.read_bytes() + b"planted")
    assert not verifies(cache)
    rebuilt = backends.build_c_library(cache)  # the mismatch is seen and the library compiled again
    assert hashlib.sha256(rebuilt.read_bytes()).hexdigest() == recorded and verifies(cache)
    (cache / "c" / "libseca_controller_float.so").write_bytes(b"unrecorded")
    (cache / "c" / "libseca_controller_float.so").chmod(0o700)
    assert not verifies(cache)


def run_python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)


def test_importing_the_plant_does_not_import_sympy() -> None:
    """The plant and the monitor need no derivation (the backend does: it generates the controller)."""
    probe = "import sys, {}; print('sympy' in sys.modules)"
    assert run_python(probe.format("seca.simulation.plant")).stdout.strip() == "False"
    assert run_python(probe.format("seca.simulation.monitor")).stdout.strip() == "False"
    assert run_python(probe.format("seca.pipeline.generate")).stdout.strip() == "True"  # control
