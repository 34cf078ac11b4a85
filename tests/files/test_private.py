"""The private-folder rule (seca.files.private), the one the derivation cache, the generated-controller cache and
the compiled block plant's cache check before they load anything: a real directory of this user, mode 0700, no
ancestor another user could rename it through; files regular, this user's, closed to group and others."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from seca.derivation import cache
from seca.files import private
from seca.simulation import backends
from seca.simulation.batch import library


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    """A private folder (0700) holding a private file ``data`` (0600)."""
    made = tmp_path / "private"
    made.mkdir(mode=0o700)
    made.chmod(0o700)
    (made / "data").write_bytes(b"seca")
    (made / "data").chmod(0o600)
    return made


def test_relative_xdg_cache_home_is_ignored(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert private.cache_directory() == tmp_path / ".cache" / "seca"


def test_private_directory_for_other_caches(cache_home: Path) -> None:
    """A sub-folder for another cache (pint's) is created 0700 inside the private cache directory."""
    folder = private.private_directory("pint")
    assert folder == cache_home / "seca" / "pint"
    assert oct(folder.stat().st_mode & 0o777) == "0o700"
    (cache_home / "seca").chmod(0o755)
    assert private.private_directory("pint") is None
    with pytest.raises(ValueError, match="plain folder name"):
        private.private_directory("../elsewhere")


def test_the_private_folder_and_file_pass(folder: Path) -> None:
    """Control: each test below fails because of the one condition it breaks."""
    assert private.is_private_directory(folder)
    assert private.is_private_file(folder / "data")
    assert private.read_private_file(folder / "data") == b"seca"


@pytest.mark.parametrize("mode", [0o750, 0o705, 0o770, 0o707, 0o710, 0o701, 0o777])
def test_a_folder_open_to_group_or_others_is_refused(folder: Path, mode: int) -> None:
    folder.chmod(mode)
    assert not private.is_private_directory(folder)


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o620, 0o602, 0o660, 0o644, 0o700 | 0o044])
def test_a_file_open_to_group_or_others_is_refused(folder: Path, mode: int) -> None:
    (folder / "data").chmod(mode)
    assert not private.is_private_file(folder / "data")
    assert private.read_private_file(folder / "data") is None


def test_links_are_refused(folder: Path, tmp_path: Path) -> None:
    linked_folder = tmp_path / "linked-folder"
    linked_folder.symlink_to(folder, target_is_directory=True)
    linked_file = folder / "linked-data"
    linked_file.symlink_to(folder / "data")
    assert not private.is_private_directory(linked_folder)
    assert not private.is_private_file(linked_file)
    assert private.read_private_file(linked_file) is None


def test_a_file_or_a_missing_path_is_not_a_private_folder(folder: Path) -> None:
    assert not private.is_private_directory(folder / "data")
    assert not private.is_private_directory(folder / "missing")
    assert not private.is_private_file(folder)
    assert not private.is_private_file(folder / "missing")
    assert private.read_private_file(folder / "missing") is None


def test_another_users_folder_and_file_are_refused(folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """os.getuid() faked: every file then belongs to 'someone else'."""
    other = os.getuid() + 1
    monkeypatch.setattr(os, "getuid", lambda: other)
    assert not private.is_private_directory(folder)
    assert not private.is_private_file(folder / "data")
    assert private.read_private_file(folder / "data") is None


def test_an_ancestor_writable_by_others_is_refused(tmp_path: Path) -> None:
    """Another user could rename the folder away through a group- or world-writable ancestor; a sticky one (as
    /tmp) lets only the owner rename what is in it."""
    shared = tmp_path / "shared"
    inner = shared / "seca"
    inner.mkdir(parents=True, mode=0o700)
    inner.chmod(0o700)
    shared.chmod(0o755)
    assert private.is_private_directory(inner) and private.ancestors_are_safe(inner)
    for mode in (0o775, 0o757, 0o777):
        shared.chmod(mode)
        assert not private.is_private_directory(inner), oct(mode)
    shared.chmod(0o1777)
    assert private.is_private_directory(inner)
    shared.chmod(0o755)


def test_an_ancestor_of_another_user_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An ancestor neither this user's nor root's: its owner could rename the folder away."""
    inner = tmp_path / "seca"
    inner.mkdir(mode=0o700)
    real = os.stat
    parent = os.stat(tmp_path)

    def stat_of_another_owner(path: object, *args: object, **kwargs: object) -> os.stat_result:
        info = real(path, *args, **kwargs)
        if os.path.samestat(info, parent):
            fields = list(info)
            fields[4] = os.getuid() + 1  # st_uid
            return os.stat_result(fields)
        return info

    monkeypatch.setattr(os, "stat", stat_of_another_owner)
    assert not private.ancestors_are_safe(inner)
    assert not private.is_private_directory(inner)


def test_the_derivation_and_simulation_caches_share_the_rule() -> None:
    """One rule: the generated-controller cache and the block plant's cache check the files module's own."""
    assert cache.is_private_directory is private.is_private_directory
    assert cache.read_private_file is private.read_private_file
    assert backends.is_private_directory is private.is_private_directory
    assert backends.is_private_file is private.is_private_file
    assert library.is_private_directory is private.is_private_directory
    assert library.is_private_file is private.is_private_file
