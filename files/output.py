"""Output folders: replaced only when provably seca's own, atomically, one generate at a time.

The rules (README "Output folder"):

- ``DIR`` is replaced only if it is empty or ``DIR/manifest.json`` is a regular file that parses as a seca manifest
  and whose file list and sha256s match exactly what is on disk (no extra, missing, modified files, no symlinks);
  otherwise :class:`OutputError` names the offending files, unless ``force``. Even with ``force``, a non-folder,
  a symlink, ``/``, the home folder and the current folder or one of its ancestors are never replaced.
- The new files are written into a hidden sibling ``.DIR.new-*`` (the manifest first) and swapped with ``DIR`` by
  ``renameat2(RENAME_EXCHANGE)``: ``DIR`` is at every instant the complete old or the complete new set. Where the
  exchange is unavailable, two renames are used and the next run restores a ``.DIR.old-*`` left when ``DIR`` is
  missing. Retired folders are deleted manifest last, so a leftover of a killed run is still provably seca's and
  is deleted by the next run.
- ``fcntl.flock`` on a descriptor of the parent folder serializes concurrent generates (nothing is left behind).
- Every failure is an :class:`OutputError` with one line; ``DIR`` then stays as it was.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import functools
import hashlib
import json
import os
import re
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from seca.files.terminal import show

MARKER = "manifest.json"
#: how many offending names a refusal lists before "and N more"
SHOWN_NAMES = 3
_SHA256 = re.compile(r"^[0-9a-f]{64}$")
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
#: renameat2's system call number where libc does not export it (glibc < 2.28)
_RENAMEAT2_SYSCALL = {"x86_64": 316, "aarch64": 276}


class OutputError(RuntimeError):
    """The output folder cannot be (re)written safely; the message is one line."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# --- what is on disk, and whether it is seca's -------------------------------------------------------------------

def read_manifest(folder: Path) -> dict[str, str] | None:
    """The ``files`` table {relative path: sha256} of ``folder/manifest.json`` if it is a seca manifest, else None.

    A seca manifest is a regular file (not a symlink) holding a JSON object with ``"generator": "seca"`` and a
    ``files`` object of safe relative paths to lowercase sha256 hex digests.
    """
    try:
        info = os.lstat(folder / MARKER)
        if not stat.S_ISREG(info.st_mode):
            return None
        document = json.loads((folder / MARKER).read_bytes())
    except (OSError, ValueError):
        return None
    if not isinstance(document, dict) or document.get("generator") != "seca":
        return None
    files = document.get("files")
    if not isinstance(files, dict):
        return None
    if not all(isinstance(k, str) and _safe_relative(k) and k != MARKER and isinstance(v, str) and _SHA256.match(v)
               for k, v in files.items()):
        return None
    return files


def _safe_relative(name: str) -> bool:
    parts = name.split("/")
    return bool(name) and not name.startswith("/") and all(p not in ("", ".", "..") for p in parts) and "\0" not in name


def _entries(folder: Path) -> tuple[dict[str, Path], list[str], list[str]]:
    """Regular files (relative name -> path), folders and other entries (symlinks, devices) under ``folder``."""
    files: dict[str, Path] = {}
    folders: list[str] = []
    others: list[str] = []
    for dirpath, dirnames, filenames in os.walk(folder):
        base = Path(dirpath)
        for name in [*dirnames, *filenames]:
            path = base / name
            relative = path.relative_to(folder).as_posix()
            mode = os.lstat(path).st_mode
            if stat.S_ISDIR(mode):
                folders.append(relative)
            elif stat.S_ISREG(mode):
                files[relative] = path
            else:
                others.append(relative)
    return files, folders, others


def file_sha256(path: Path) -> str:
    """The sha256 of a file's bytes, read in 1 MiB blocks (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def foreign_entries(folder: Path) -> list[str]:
    """What makes ``folder`` not provably seca's: [] if it is empty or matches its seca manifest exactly.

    Each item is a relative name with the reason: ``(unexpected)``, ``(modified)``, ``(missing)``, ``(symlink)``.
    """
    files, folders, others = _entries(folder)
    if not files and not others:
        return [f"{name}/ (unexpected)" for name in folders]
    listed = read_manifest(folder)
    if listed is None:
        return [f"{MARKER} (missing, a symlink or not a seca manifest)",
                *(f"{name} (unexpected)" for name in sorted(set(files) | set(others)) if name != MARKER)]
    problems: list[str] = []
    for name, digest in sorted(listed.items()):
        if name not in files:
            if name not in others:
                problems.append(f"{name} (missing)")
        elif file_sha256(files[name]) != digest:
            problems.append(f"{name} (modified)")
    problems += [f"{name} (symlink)" if os.path.islink(folder / name) else f"{name} (not a regular file)"
                 for name in sorted(others)]
    problems += [f"{name}/ (unexpected)" for name in sorted(folders) if name not in _parent_folders(listed)]
    problems += [f"{name} (unexpected)" for name in sorted(set(files) - set(listed) - {MARKER})]
    return problems


def _parent_folders(listed: dict[str, str]) -> set[str]:
    return {p.as_posix() for name in listed for p in Path(name).parents}


def _listing(problems: list[str]) -> str:
    shown = ", ".join(show(p) for p in problems[:SHOWN_NAMES])
    more = len(problems) - SHOWN_NAMES
    return shown + (f" and {more} more" if more > 0 else "")


# --- refusals ------------------------------------------------------------------------------------------------------

def _protected(out_dir: Path) -> str | None:
    """Why ``out_dir`` must never be replaced, even with --force (None if it may be)."""
    resolved = out_dir.resolve()
    if resolved == Path(resolved.anchor):
        return "is the root folder"
    with contextlib.suppress(RuntimeError, KeyError):
        if resolved == Path.home().resolve():
            return "is the home folder"
    with contextlib.suppress(OSError):
        cwd = Path.cwd().resolve()
        if resolved == cwd or resolved in cwd.parents:
            return "is the current folder or one of its ancestors"
    return None


def check_output_folder(out_dir: Path, force: bool = False, kind: str | None = None) -> None:
    """Raise :class:`OutputError` unless ``out_dir`` may be replaced (see the module's rules); with ``kind``, a
    folder of another seca command (its manifest's ``kind`` another: a sweep's chunks, a plan) is refused too
    (unless ``force``): one command never replaces another's output.

    Checked under the parent folder's lock when the parent exists: a concurrent run's swap would otherwise show a
    mix of its old and new files to the check (which then calls them modified).
    """
    out_dir = Path(out_dir).absolute()
    if kind is not None and not force:
        _check_kind(out_dir, kind)
    if not out_dir.parent.is_dir() or os.path.islink(out_dir.parent):
        _check_unlocked(out_dir, force)
        return
    try:
        with folder_lock(out_dir.parent):
            _check_unlocked(out_dir, force)
    except OSError as exc:  # the parent cannot be opened for the lock
        raise OutputError(f"{show(out_dir.parent)}: cannot lock the folder: {exc.strerror or exc}") from None


def _check_kind(out_dir: Path, kind: str) -> None:
    """A seca output folder of another kind than ``kind`` is refused (an empty or missing folder is not)."""
    if read_manifest(out_dir) is None:
        return
    try:
        theirs = json.loads((out_dir / MARKER).read_bytes()).get("kind")
    except (OSError, ValueError, AttributeError):
        theirs = None
    if theirs != kind:
        shown_kind = show(theirs)[:40] if isinstance(theirs, str) else "another"
        raise OutputError(f"{show(out_dir)}: holds the output of another seca command ({shown_kind}, not {kind}); "
                          "refusing to replace it (choose another folder, or --force)")


def folder_manifest(files: dict[str, bytes], kind: str) -> bytes:
    """The ``manifest.json`` of an output folder of ``kind`` holding ``files``: each file's sha256."""
    listed = {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items()) if name != MARKER}
    return (json.dumps({"generator": "seca", "kind": kind, "files": listed}, indent=2) + "\n").encode("utf-8")


def _check_unlocked(out_dir: Path, force: bool) -> None:
    """The rules of :func:`check_output_folder`; the caller holds the parent's lock (or there is no parent)."""
    for ancestor in reversed(out_dir.parents):
        if os.path.lexists(ancestor) and not ancestor.is_dir():
            raise OutputError(f"{show(out_dir)}: {show(ancestor)} is not a folder")
    try:
        info = os.lstat(out_dir)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"{show(out_dir)}: cannot inspect it: {exc.strerror}") from None
    if stat.S_ISLNK(info.st_mode):
        raise OutputError(f"{show(out_dir)}: is a symlink; refusing to replace it (give the real folder)")
    if not stat.S_ISDIR(info.st_mode):
        raise OutputError(f"{show(out_dir)}: exists and is not a folder; refusing to replace it")
    reason = _protected(out_dir)
    if reason is not None:
        raise OutputError(f"{show(out_dir)}: {reason}; refusing to replace it")
    try:
        problems = foreign_entries(out_dir)
    except OSError as exc:
        raise OutputError(f"{show(out_dir)}: cannot read it: {exc.strerror}") from None
    if problems and not force:
        raise OutputError(f"{show(out_dir)}: not a seca output as written by seca (checked against its {MARKER}): "
                          f"{_listing(problems)}; refusing to replace it (move them away, or use --force)")
    _check_removable(out_dir)


def _check_removable(out_dir: Path) -> None:
    """Every folder of the old output must be writable, or the swap would leave the old files behind."""
    for dirpath, _dirnames, _filenames in os.walk(out_dir):
        if not os.access(dirpath, os.W_OK | os.X_OK):
            raise OutputError(f"{show(dirpath)}: folder is not writable; cannot replace {show(out_dir)}")


# --- the swap ------------------------------------------------------------------------------------------------------

@functools.cache
def _renameat2() -> object | None:
    libc = ctypes.CDLL(None, use_errno=True)
    function = getattr(libc, "renameat2", None)
    if function is not None:
        function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
        return function
    number = _RENAMEAT2_SYSCALL.get(os.uname().machine)
    if number is None:
        return None
    syscall = libc.syscall
    return lambda *args: syscall(ctypes.c_long(number), *args)


def exchange(first: Path, second: Path) -> bool:
    """Swap two paths atomically (``renameat2(RENAME_EXCHANGE)``); False where the system cannot."""
    function = _renameat2()
    if function is None:
        return False
    result = function(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second),  # type: ignore[operator]
                      ctypes.c_uint(_RENAME_EXCHANGE))
    if result == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(second))


def _fsync_folder(folder: Path) -> None:
    handle = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(handle)
    finally:
        os.close(handle)


def remove_tree(folder: Path) -> None:
    """Delete ``folder`` with its manifest last: a partly deleted folder is still recognizably seca's."""
    for dirpath, dirnames, filenames in os.walk(folder, topdown=False):
        base = Path(dirpath)
        for name in filenames:
            if not (base == folder and name == MARKER):
                os.unlink(base / name)
        for name in dirnames:
            (os.unlink if os.path.islink(base / name) else os.rmdir)(base / name)
    with contextlib.suppress(FileNotFoundError):
        os.unlink(folder / MARKER)
    os.rmdir(folder)


def _leftover_pattern(out_dir: Path) -> re.Pattern[str]:
    return re.compile(rf"^\.{re.escape(out_dir.name)}\.(new|old)-[A-Za-z0-9_]+$")


def _partly_seca(folder: Path) -> bool:
    """A hidden staging / retired folder of ours: empty, only a manifest.json (being written or the last one
    deleted), or a seca manifest and only files it lists."""
    files, folders, others = _entries(folder)
    if others:
        return False
    if not folders and set(files) <= {MARKER}:
        return True
    listed = read_manifest(folder)
    if listed is None:
        return False
    needed = _parent_folders(listed)
    return set(files) <= set(listed) | {MARKER} and set(folders) <= needed


def recover(out_dir: Path) -> None:
    """Repair what a killed run left: restore ``.DIR.old-*`` when DIR is missing, delete seca's hidden leftovers.

    Call with the parent's lock held (:func:`write_folder` does).
    """
    out_dir = Path(out_dir).absolute()
    pattern = _leftover_pattern(out_dir)
    try:
        names = sorted(n for n in os.listdir(out_dir.parent) if pattern.match(n))
    except OSError:
        return
    leftovers = [out_dir.parent / n for n in names if stat.S_ISDIR(os.lstat(out_dir.parent / n).st_mode)]
    if not os.path.lexists(out_dir):
        for candidate in leftovers:
            if ".old-" in candidate.name and read_manifest(candidate) is not None and not foreign_entries(candidate):
                os.rename(candidate, out_dir)
                leftovers.remove(candidate)
                break
    for leftover in leftovers:
        with contextlib.suppress(OSError):
            if _partly_seca(leftover):
                remove_tree(leftover)


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``folder`` (a descriptor of the folder itself: no lock file)."""
    handle = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        os.close(handle)  # releases the lock


def _write_staging(staging: Path, files: dict[str, bytes]) -> None:
    """The manifest first (a partly written staging folder is recognizably seca's), then the rest in order."""
    mode = 0o777 & ~_umask()
    for relative in sorted(files, key=lambda name: (name != MARKER, name)):
        if not _safe_relative(relative):
            raise OutputError(f"{show(relative)}: not a safe relative file name")
        target = staging / relative
        for folder in reversed(target.relative_to(staging).parents[:-1]):
            with contextlib.suppress(FileExistsError):
                os.mkdir(staging / folder, mode)
        handle = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666)
        with os.fdopen(handle, "wb") as stream:
            stream.write(files[relative])
            stream.flush()
            os.fsync(stream.fileno())
    os.chmod(staging, mode)
    _fsync_folder(staging)


def _swap(staging: Path, out_dir: Path) -> Path | None:
    """Put ``staging`` at ``out_dir``; return the path now holding the old folder (None if there was none)."""
    if not os.path.lexists(out_dir):
        os.rename(staging, out_dir)
        return None
    if exchange(staging, out_dir):
        return staging
    retired = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
    os.rmdir(retired)
    os.rename(out_dir, retired)
    try:
        os.rename(staging, out_dir)
    except OSError:
        os.rename(retired, out_dir)
        raise
    return retired


def _make_parent(parent: Path) -> None:
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{show(parent)}: a part of the path is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{show(parent)}: cannot create the folder: {exc.strerror}") from None


def write_folder(out_dir: Path, files: dict[str, bytes], force: bool = False) -> None:
    """Replace ``out_dir`` by exactly ``files`` ({relative path: bytes}, ``manifest.json`` among them).

    Refused (:class:`OutputError`, ``out_dir`` untouched) unless :func:`check_output_folder` allows it; the swap is
    atomic, concurrent calls for one parent folder are serialized, and a failure leaves ``out_dir`` as it was.
    """
    out_dir = Path(out_dir).absolute()
    check_output_folder(out_dir, force)
    _make_parent(out_dir.parent)
    try:
        with folder_lock(out_dir.parent):
            recover(out_dir)
            _check_unlocked(out_dir, force)  # again, under the lock: another run may have changed it
            _replace(out_dir, files)
    except OSError as exc:
        where = show(exc.filename) if exc.filename else show(out_dir)
        raise OutputError(f"{where}: {exc.strerror or exc}; {show(out_dir)} is left as it was") from None


def _replace(out_dir: Path, files: dict[str, bytes]) -> None:
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.new-", dir=out_dir.parent))
    try:
        _write_staging(staging, files)
        retired = _swap(staging, out_dir)
    except BaseException:
        with contextlib.suppress(OSError):
            remove_tree(staging)
        raise
    with contextlib.suppress(OSError):
        _fsync_folder(out_dir.parent)
    if retired is not None:
        with contextlib.suppress(OSError):  # the new folder is in place; the next run deletes what is left
            remove_tree(retired)


def write_file_atomically(path: Path, data: bytes) -> None:
    """Write one file through a temporary sibling and a rename: readers see the old file or the new one.

    Every failure (a folder in the way, no permission, no space) is an :class:`OutputError` of one line.
    """
    path = Path(path).absolute()
    if path.is_dir():
        raise OutputError(f"{show(path)}: is a folder, not a file")
    _make_parent(path.parent)
    try:
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"{show(path)}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except OSError as exc:
        raise OutputError(f"{show(path)}: cannot write: {exc.strerror}") from None
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
