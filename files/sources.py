"""Digests of seca's own sources: a cached result is reused only by the code that made it."""

from __future__ import annotations

import hashlib
import importlib.util
from collections.abc import Iterable
from pathlib import Path


def package_folder(package: str) -> Path:
    """The folder of an installed package (``seca.derivation``), found without importing it."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(package)
    return Path(next(iter(spec.submodule_search_locations)))


def source_files(package: str, suffixes: tuple[str, ...] = (".py",)) -> list[Path]:
    """Every file of ``package`` and its sub-packages with one of ``suffixes``, in a fixed order."""
    folder = package_folder(package)
    return sorted(path for path in folder.rglob("*") if path.suffix in suffixes and path.is_file())


def update_with_sources(digest: hashlib._Hash, packages: Iterable[str], suffixes: tuple[str, ...] = (".py",)
                        ) -> None:
    """Feed each source file's package-relative name and bytes into ``digest``."""
    for package in packages:
        folder = package_folder(package)
        for path in source_files(package, suffixes):
            digest.update(f"{package}/{path.relative_to(folder).as_posix()}\n".encode() + path.read_bytes())
