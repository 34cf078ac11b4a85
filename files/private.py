"""seca's private folders: the one rule for a folder that seca reads code or data back from.

A private folder is a real directory (no link) of this user, closed to group and others (mode 0700), that no other
user can rename away (each ancestor is this user's or root's and not writable by group or others, unless sticky
as /tmp); a file read back from it is a regular file of this user, not followed through a link, closed to group
and others (mode 0600 or 0700). The derivation cache, the generated-controller cache and the compiled block plant's
cache all check this rule (:func:`is_private_directory`, :func:`is_private_file`, :func:`read_private_file`)
before they load anything. The cache root is ``$XDG_CACHE_HOME/seca`` (``~/.cache/seca``);
``SECA_DERIVATION_CACHE=0`` switches the derivation cache (and pint's) off.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import platformdirs

ENVIRONMENT_SWITCH = "SECA_DERIVATION_CACHE"
#: the mode bits a private folder or file must not have: any access by group or others
OPEN_TO_OTHERS = 0o077
#: the bits of an ancestor that would let another user rename a private folder away
WRITABLE_BY_OTHERS = 0o022


def enabled() -> bool:
    """False when the caches are switched off (``SECA_DERIVATION_CACHE=0``)."""
    return os.environ.get(ENVIRONMENT_SWITCH, "").strip().lower() not in ("0", "off", "no", "false")


def cache_directory() -> Path | None:
    """The user's cache folder of seca (platformdirs): ``$XDG_CACHE_HOME/seca`` or ``~/.cache/seca`` on Linux,
    ``~/Library/Caches/seca`` on macOS. A relative ``XDG_CACHE_HOME`` is ignored, as the XDG specification says
    (platformdirs would take it relative to the current folder); None when there is no home folder."""
    if not os.path.isabs(os.environ.get("XDG_CACHE_HOME", "/")):
        try:
            return Path.home() / ".cache" / "seca"
        except RuntimeError:
            return None
    try:
        return platformdirs.user_cache_path("seca", appauthor=False)
    except RuntimeError:  # no home folder to expand
        return None


def private_directory(name: str) -> Path | None:
    """``<cache directory>/<name>``, created with mode 0700, for another cache of seca's (e.g. pint's parsed unit
    definitions: ``pint.UnitRegistry(cache_folder=...)``); None unless it and the cache directory are private
    folders (:func:`is_private_directory`), or when the cache is switched off. ``name``: a plain folder name."""
    if not name.isidentifier():
        raise ValueError(f"not a plain folder name: {name!r}")
    folder = cache_directory() if enabled() else None
    if folder is None:
        return None
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        (folder / name).mkdir(mode=0o700, exist_ok=True)
    except OSError:
        return None
    return folder / name if is_private_directory(folder) and is_private_directory(folder / name) else None


def _owned_and_closed(info: os.stat_result) -> bool:
    """This user's, and closed to group and others."""
    return info.st_uid == os.getuid() and stat.S_IMODE(info.st_mode) & OPEN_TO_OTHERS == 0


def is_private_directory(folder: Path) -> bool:
    """The rule for a folder seca loads from: a real directory (no link) of this user, closed to group and
    others, whose ancestors let no other user rename it away (:func:`ancestors_are_safe`)."""
    try:
        info = os.lstat(folder)
        return stat.S_ISDIR(info.st_mode) and _owned_and_closed(info) and ancestors_are_safe(Path(folder))
    except (OSError, RuntimeError):
        return False


def ancestors_are_safe(folder: Path) -> bool:
    """No other user can rename ``folder`` away: each ancestor (links resolved) is this user's or root's and not
    writable by group or others (unless sticky, as /tmp)."""
    for ancestor in Path(folder).resolve().parents:
        info = os.stat(ancestor)
        if info.st_uid not in (0, os.getuid()):
            return False
        if info.st_mode & WRITABLE_BY_OTHERS and not info.st_mode & stat.S_ISVTX:
            return False
    return True


def is_private_file(path: Path) -> bool:
    """A regular file (not a link) of this user, closed to group and others (checked without following a link)."""
    try:
        info = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISREG(info.st_mode) and _owned_and_closed(info)


def read_private_file(path: Path) -> bytes | None:
    """The file's bytes if it is a regular file (not followed through a link) of this user, closed to others."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    with os.fdopen(descriptor, "rb") as handle:
        info = os.fstat(handle.fileno())
        if not (stat.S_ISREG(info.st_mode) and _owned_and_closed(info)):
            return None
        return handle.read()
