"""The derivation cache: the hardware-independent SymPy derivation, done once per process and kept between runs.

Every builder of the derivation that does not depend on the hardware (the full model (1)-(10), the reduction
(11)-(19), the controller (21)-(47), the gains' default formulas, the audit's symbolic pieces) is decorated with
:func:`derived`: within a process it is computed once (like ``functools.cache``), and its result is kept in a
store that ``seca generate`` and ``seca audit`` save (:func:`save`) to the user's cache directory, so that the next
run, for any hardware, starts from the derived objects instead of re-deriving them.

Trust: the store is a pickle, and unpickling runs code, so it is loaded only

- from ``$XDG_CACHE_HOME/seca`` (an absolute ``XDG_CACHE_HOME``) or else ``~/.cache/seca``, never from elsewhere;
- when that directory is a real directory (not a symbolic link) owned by the user with mode 0700 (no access for
  group or others), and the file is a regular file (opened without following links) owned by the user and
  accessible to nobody else;
- when its name carries the key of this derivation: a SHA-256 of the derivation and code-generation sources and of
  the Python, SymPy, mpmath and z3 versions (a changed source or version uses another file);
- when the SHA-256 of its content, written beside it in the file, matches (a truncated or altered file is
  ignored).

Anything else is not an error: the derivation is simply done afresh. ``SECA_DERIVATION_CACHE=off`` (or ``0``)
disables loading and saving. Loading rebuilds the SymPy objects with evaluation off (their arguments are already
canonical), which takes milliseconds where rebuilding them with evaluation takes a second. A test checks that the
loaded objects equal a fresh derivation (:func:`fresh`).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import pickle
import sys
import tempfile
from collections.abc import Callable, Iterator
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

from sympy.core.parameters import evaluate

from seca.files.private import (
    cache_directory,
    enabled,
    is_private_directory,
    read_private_file,
)
from seca.files.sources import update_with_sources

MAGIC = b"seca derivation cache 1\n"
#: the packages whose sources the derived objects (and what is printed from them) depend on (the audit keeps
#: its hardware-independent pieces in the store too)
SOURCE_PACKAGES = ("seca.hardware", "seca.derivation", "seca.audit", "seca.codegen")
VERSIONED = ("sympy", "mpmath", "z3-solver")

F = TypeVar("F", bound=Callable[..., Any])

_store: dict[tuple[str, tuple[Any, ...]], Any] | None = None  # key (function, arguments) -> result
_unsaved = False
_fresh_store: dict[tuple[str, tuple[Any, ...]], Any] | None = None  # set inside fresh()


def derived(function: F) -> F:
    """Compute ``function(*args)`` once per process and keep it in the store (positional arguments only)."""
    name = f"{function.__module__}.{function.__qualname__}"

    @functools.wraps(function)
    def wrapper(*args: Any) -> Any:
        global _unsaved
        store = _fresh_store if _fresh_store is not None else _loaded_store()
        key = (name, args)
        if key in store:
            return store[key]
        value = function(*args)
        store[key] = value
        if store is _store:
            _unsaved = True
        return value

    return wrapper  # type: ignore[return-value]


@contextlib.contextmanager
def fresh() -> Iterator[None]:
    """Within the block every :func:`derived` function derives afresh (memoized in a store of its own, neither
    the process's nor the saved one), e.g. to compare a fresh derivation with the loaded one."""
    global _fresh_store
    previous, _fresh_store = _fresh_store, {}
    try:
        yield
    finally:
        _fresh_store = previous


@functools.cache
def derivation_key() -> str:
    """SHA-256 of the sources of :data:`SOURCE_PACKAGES` and of the versions the derived objects depend on."""
    digest = hashlib.sha256()
    digest.update(sys.version.encode())
    for name in VERSIONED:
        digest.update(f"{name}=={_version(name)}\n".encode())
    update_with_sources(digest, SOURCE_PACKAGES)
    return digest.hexdigest()


def _version(distribution: str) -> str:
    """The installed version ("unknown" for a package installed without metadata, e.g. by a system package)."""
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "unknown"


def cache_file() -> Path | None:
    folder = cache_directory()
    return None if folder is None else folder / f"derivation-{derivation_key()[:32]}.pickle"


def _verified_payload(content: bytes) -> bytes | None:
    """The pickle inside ``content`` when its recorded SHA-256 matches, else None."""
    if not content.startswith(MAGIC):
        return None
    recorded, _, payload = content[len(MAGIC):].partition(b"\n")
    return payload if recorded == hashlib.sha256(payload).hexdigest().encode() else None


def load() -> dict[tuple[str, tuple[Any, ...]], Any]:
    """The saved store, or an empty one when there is none that passes every check of the module docstring."""
    path = cache_file() if enabled() else None
    if path is None or not is_private_directory(path.parent):
        return {}
    content = read_private_file(path)
    payload = None if content is None else _verified_payload(content)
    if payload is None:
        return {}

    try:
        with evaluate(False):  # the saved arguments are canonical already: rebuild without re-evaluating
            store = pickle.loads(payload)  # verified, from the private directory (module docstring)
    except Exception:  # an unreadable store (e.g. a class since renamed) is a cache miss, never an error
        return {}
    return store if isinstance(store, dict) else {}


def _loaded_store() -> dict[tuple[str, tuple[Any, ...]], Any]:
    global _store
    if _store is None:
        _store = load()
    return _store


#: stores of other sources or versions (other checkouts, earlier releases) kept beside the current one
KEEP_STORES = 4


def _remove_old_stores(folder: Path) -> None:
    """Keep the :data:`KEEP_STORES` most recently written stores, remove older ones."""
    stores = sorted(folder.glob("derivation-*.pickle"), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in stores[KEEP_STORES:]:
        with contextlib.suppress(OSError):
            old.unlink()


def save() -> Path | None:
    """Write the process's store to the cache directory when it holds results not saved yet (atomically, mode
    0600, in a directory created 0700); return the file written, or None. Failing to write is not an error."""
    global _unsaved
    path = cache_file() if enabled() and _unsaved and _store is not None else None
    if path is None:
        return None
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not is_private_directory(path.parent):
            return None
        payload = pickle.dumps(_store, protocol=pickle.HIGHEST_PROTOCOL)
        content = MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload
        descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=".derivation-", suffix=".tmp")
        try:
            with os.fdopen(descriptor, "wb") as handle:
                handle.write(content)
            os.replace(temporary, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
            raise
        _remove_old_stores(path.parent)
    except (OSError, pickle.PicklingError, TypeError, AttributeError):  # unwritable, or a result pickle refuses
        return None
    _unsaved = False
    return path
