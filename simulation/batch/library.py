"""The cache of the compiled block plant: ``plant-lanes/<key>.so`` in seca's private cache folder, keyed by the
sha256 of its C (:mod:`seca.simulation.batch.lanes`), the flags, the compiler's version and this CPU's features;
loaded only if it and its recorded sha256 pass the private-folder rule, else compiled and stored."""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from seca.files.output import folder_lock
from seca.files.private import is_private_directory, is_private_file
from seca.simulation.backends import cache_root
from seca.simulation.batch.lanes import PLANT_C_FLAGS, lanes_source


def lanes_library(function: ca.Function, compiler: str) -> Path | None:
    """The block plant's shared library: ``plant-lanes/<key>.so`` in seca's private cache folder
    (:func:`seca.simulation.backends.cache_root`; ``<key>`` the sha256 of the C, the flags, the compiler's version
    and this CPU's features, for -march=native), loaded only if it and its recorded sha256 are this user's, not
    open to others (:mod:`seca.files.private`) and match; else compiled (in a private mkdtemp folder) and stored.
    Without a private cache folder it is compiled into a temporary folder of this process."""

    folder = tempfile.mkdtemp(prefix="seca-plant-")
    try:
        generator = ca.CodeGenerator("seca_plant_step.c", {"with_header": False})
        generator.add(function)
        generator.generate(folder + os.sep)
        source = lanes_source((Path(folder) / "seca_plant_step.c").read_text(encoding="utf-8"))
        cache = _lanes_cache_folder()
        key = hashlib.sha256("\0".join([source, " ".join(PLANT_C_FLAGS), _compiler_identity(compiler)])
                             .encode()).hexdigest()
        if cache is None:
            built = _compile_lanes(source, compiler, Path(folder))
            if built is None:
                return None
            atexit_folder = tempfile.mkdtemp(prefix="seca-plant-lib-")
            _remove_at_exit(atexit_folder)
            return Path(shutil.copy2(built, atexit_folder))
        with folder_lock(cache):
            if _verified(cache, key):
                return cache / f"{key}.so"
            built = _compile_lanes(source, compiler, Path(folder))
            if built is None:
                return None
            _store(cache, key, built.read_bytes())
            return cache / f"{key}.so" if _verified(cache, key) else None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _lanes_cache_folder() -> Path | None:
    root = cache_root()
    if root is None:
        return None
    folder = root / "plant-lanes"
    with contextlib.suppress(FileExistsError):
        os.mkdir(folder, 0o700)
    return folder if is_private_directory(folder) else None


def _compiler_identity(compiler: str) -> str:
    """The compiler's path and version, and this CPU's feature flags (the code is built for them)."""

    version = subprocess.run([compiler, "--version"], capture_output=True, text=True, check=False).stdout
    try:
        features = next((line for line in Path("/proc/cpuinfo").read_text().splitlines()
                         if line.startswith(("flags", "Features"))), "")
    except OSError:
        features = ""
    return "\0".join([str(Path(compiler).resolve()), version, features])


def _compile_lanes(source: str, compiler: str, folder: Path) -> Path | None:
    path = folder / "seca_plant_lanes.c"
    path.write_text(source, encoding="utf-8")
    library = folder / "libseca_plant_lanes.so"
    for flags in (PLANT_C_FLAGS, tuple(flag for flag in PLANT_C_FLAGS if flag != "-march=native")):
        result = subprocess.run([compiler, *flags, str(path), "-o", str(library), "-lm"], capture_output=True,
                                text=True, check=False)
        if result.returncode == 0:
            return library
    return None


def _verified(cache: Path, key: str) -> bool:
    """``<key>.so`` and ``<key>.sha256`` are private regular files of this user and the digest matches."""

    library, record = cache / f"{key}.so", cache / f"{key}.sha256"
    try:
        if not (is_private_file(library) and is_private_file(record)):
            return False
        return hashlib.sha256(library.read_bytes()).hexdigest() == record.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return False


def _store(cache: Path, key: str, data: bytes) -> None:
    """Write the library and its sha256 into the cache (each through a private temporary file, then renamed)."""

    for name, content in ((f"{key}.so", data), (f"{key}.sha256", hashlib.sha256(data).hexdigest().encode())):
        handle, temporary = tempfile.mkstemp(prefix=".tmp-", dir=cache)
        with os.fdopen(handle, "wb") as stream:
            stream.write(content)
        os.chmod(temporary, 0o700 if name.endswith(".so") else 0o600)
        os.replace(temporary, cache / name)


def _remove_at_exit(folder: str) -> None:
    atexit.register(shutil.rmtree, folder, True)
