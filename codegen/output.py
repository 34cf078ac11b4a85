"""Atomic output: a generation either replaces the whole output folder or leaves it exactly as it was."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

MARKER = "manifest.json"


class OutputError(RuntimeError):
    """The output folder cannot be (re)written safely."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_folder(out_dir: Path) -> None:
    """Refuse to replace a non-empty folder that seca did not write (it has no manifest.json)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / MARKER).is_file():
        raise OutputError(f"{out_dir}: not empty and not a seca output folder (no {MARKER}); refusing to replace it")


def write_folder(out_dir: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into a temporary sibling folder, then swap it in place of ``out_dir``.

    The old folder is renamed aside before the new one is renamed in, and restored if that fails; a crash
    leaves either the old or the new folder, never a mix, plus at most one hidden sibling to clean.
    """
    out_dir = Path(out_dir).absolute()
    check_output_folder(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.new-", dir=out_dir.parent))
    try:
        for relative, data in sorted(files.items()):
            target = staging / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        mode = 0o777 & ~_umask()
        for folder in [staging, *(p for p in staging.rglob("*") if p.is_dir())]:
            folder.chmod(mode)
        _swap(staging, out_dir)
    finally:
        if staging.exists():
            shutil.rmtree(staging)


def _swap(staging: Path, out_dir: Path) -> None:
    if not out_dir.exists():
        staging.rename(out_dir)
        return
    retired = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
    retired.rmdir()
    out_dir.rename(retired)
    try:
        staging.rename(out_dir)
    except OSError:
        retired.rename(out_dir)
        raise
    shutil.rmtree(retired)


def write_file_atomically(path: Path, data: bytes) -> None:
    """Write one file through a temporary sibling and a rename: readers see the old file or the new one."""
    path = Path(path).absolute()
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
