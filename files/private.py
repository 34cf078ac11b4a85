"""seca's private folders: the one rule for a folder that seca reads code or data back from.

A private folder is a real directory (no link) of this user, closed to group and others (mode 0700); a file read
back from it is a regular file of this user, not followed through a link, closed to others. The cache root is
``$XDG_CACHE_HOME/seca`` (``~/.cache/seca``); ``SECA_DERIVATION_CACHE=0`` switches every cache off.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

ENVIRONMENT_SWITCH = "SECA_DERIVATION_CACHE"


def enabled() -> bool:
    """False when the caches are switched off (``SECA_DERIVATION_CACHE=0``)."""
    return os.environ.get(ENVIRONMENT_SWITCH, "").strip().lower() not in ("0", "off", "no", "false")


def cache_directory() -> Path | None:
    """``$XDG_CACHE_HOME/seca`` when XDG_CACHE_HOME is an absolute path, else ``~/.cache/seca`` (None: no home)."""
    root = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(root):
        try:
            root = str(Path.home() / ".cache")
        except RuntimeError:
            return None
    return Path(root) / "seca"


def private_directory(name: str) -> Path | None:
    """``<cache directory>/<name>``, created with mode 0700, for another cache of seca's (e.g. pint's parsed unit
    definitions: ``pint.UnitRegistry(cache_folder=...)``); None unless it and the cache directory are real
    directories of this user closed to others, or when the cache is switched off. ``name``: a plain folder name."""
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


def is_private_directory(folder: Path) -> bool:
    """A real directory (no link) of this user, closed to group and others."""
    try:
        info = os.lstat(folder)
    except OSError:
        return False
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() and stat.S_IMODE(info.st_mode) & 0o077 == 0


def read_private_file(path: Path) -> bytes | None:
    """The file's bytes if it is a regular file (not followed through a link) of this user, closed to others."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    with os.fdopen(descriptor, "rb") as handle:
        info = os.fstat(handle.fileno())
        if not (stat.S_ISREG(info.st_mode) and info.st_uid == os.getuid()
                and stat.S_IMODE(info.st_mode) & 0o077 == 0):
            return None
        return handle.read()
