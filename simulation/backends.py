"""The generated controller as a simulation backend: the NumPy module, or the C library built on the fly.

Generated code is imported or loaded only from a folder seca made for this user (docs: README, "Simulate"): a
cache entry ``$XDG_CACHE_HOME/seca/<key>`` (``~/.cache/seca/<key>``) keyed by the sha256 of the hardware bytes, the
generator's sources and the precision. On every use the cache folder and each entry are checked: owned by this
user (``os.getuid``), folders mode 0700, no file open to group or others, no symlinks, no ancestor another user
could rename (the one rule of :mod:`seca.files.private`), every file's sha256 as listed in the entry's
manifest.json (and the compiled ``.so`` as recorded in ``seca-cache.json``), nothing else; this happens *before*
anything is imported or loaded, and any mismatch discards the entry and regenerates it. When the cache folder
itself is not private, a fresh ``tempfile.mkdtemp`` folder (0700) of this process is used.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import functools
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

from seca.errors import HardwareError
from seca.files.inputs import read_input
from seca.files.output import MARKER, folder_lock, read_manifest
from seca.files.private import cache_directory, is_private_directory, is_private_file
from seca.files.sources import update_with_sources
from seca.files.terminal import show
from seca.hardware.file import MAX_FILE_BYTES
from seca.pipeline.generate import generate_files

VARIANT_CODES = {"asmc_dob": 0, "asmc": 1, "smc": 2, "pd": 3}
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-O2", "-fPIC", "-shared")
#: the compiled libraries of a cache entry and their sha256: {relative path: digest}
RECORD = "seca-cache.json"
NUMPY_MODULE = "numpy/seca_controller.py"
_PRIVATE_FOLDERS: dict[str, Path] = {}
#: the packages whose sources make the generated code (the pipeline and every layer below it)
GENERATOR_PACKAGES = ("seca.files", "seca.hardware", "seca.derivation", "seca.audit", "seca.codegen", "seca.pipeline")


@functools.cache
def generator_digest() -> str:
    """A hash of the generator's own sources: a cached generation is reused only by the same generator. Taken
    once, when this module is imported (below), next to the import of the generator it stands for: a process
    whose Python sources are edited while it runs keeps generating with the code it loaded, so its entries must
    not carry the edited sources' key (a stale entry under a new key was served to the next process). Templates
    are read when rendered, so an edited template can still race a running process (a developer's concern)."""
    digest = hashlib.sha256()
    update_with_sources(digest, GENERATOR_PACKAGES, (".py", ".jinja"))
    return digest.hexdigest()


generator_digest()


def cache_key(hardware_bytes: bytes, precision: str) -> str:
    """sha256 of (hardware bytes, generator sources, precision): one cache entry per generation input."""
    digest = hashlib.sha256()
    for part in (hardware_bytes, generator_digest().encode(), precision.encode()):
        digest.update(len(part).to_bytes(8, "little") + part)
    return digest.hexdigest()


def cache_root() -> Path | None:
    """The cache folder (:func:`seca.files.private.cache_directory`), created 0700; None unless it is a private
    folder (:func:`seca.files.private.is_private_directory`: this user's, 0700, not a symlink, and no ancestor lets
    another user rename it)."""
    try:
        root = cache_location()
        root.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        with contextlib.suppress(FileExistsError):
            os.mkdir(root, 0o700)
        if is_private_directory(root):
            return root
    except (OSError, RuntimeError):
        pass
    return None


def cache_location() -> Path:
    """The cache folder's path, ``$XDG_CACHE_HOME/seca`` (an absolute value only, as the XDG spec says) or
    ``~/.cache/seca`` (RuntimeError without a home)."""
    folder = cache_directory()
    if folder is None:
        raise RuntimeError("no home folder for the cache")
    return folder


def _entry_files(entry: Path) -> dict[str, Path] | None:
    """Every regular file under ``entry`` if the entry and all in it are private and nothing is a symlink."""
    if not is_private_directory(entry):
        return None
    files: dict[str, Path] = {}
    for dirpath, dirnames, filenames in os.walk(entry):
        for name in dirnames:
            if not is_private_directory(Path(dirpath) / name):
                return None
        for name in filenames:
            path = Path(dirpath) / name
            if not is_private_file(path):
                return None
            files[path.relative_to(entry).as_posix()] = path
    return files


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _libraries(entry: Path) -> dict[str, str]:
    try:
        record = json.loads((entry / RECORD).read_bytes())
        libraries = record["libraries"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    if not isinstance(libraries, dict) or not all(isinstance(v, str) for v in libraries.values()):
        return {}
    return libraries


def verify_entry(entry: Path, hardware_bytes: bytes, precision: str) -> bool:
    """True if ``entry`` is a complete, private, untampered generation of ``hardware_bytes`` at ``precision``."""
    try:
        files = _entry_files(entry)
        listed = read_manifest(entry)
        if files is None or listed is None:
            return False
        document = json.loads((entry / MARKER).read_bytes())
        if (document.get("precision") != precision
                or document.get("hardware", {}).get("sha256") != hashlib.sha256(hardware_bytes).hexdigest()):
            return False
        libraries = _libraries(entry) if RECORD in files else {}
        if set(files) != set(listed) | set(libraries) | {MARKER} | ({RECORD} if RECORD in files else set()):
            return False
        expected = {**listed, **libraries}
        return all(_file_sha256(files[name]) == digest for name, digest in expected.items())
    except (OSError, ValueError, AttributeError):
        return False


# --- making entries ------------------------------------------------------------------------------------------------

def _write_private(folder: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into ``folder`` (made by mkdtemp, 0700): folders 0700, files 0600, no symlink followed."""
    for relative, data in sorted(files.items()):
        target = folder / relative
        for parent in reversed(Path(relative).parents[:-1]):
            with contextlib.suppress(FileExistsError):
                os.mkdir(folder / parent, 0o700)
        handle = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)


def _generate(hardware_path: Path, precision: str) -> dict[str, bytes]:
    return generate_files(hardware_path, precision).files


def _discard(entry: Path) -> None:
    """Move a failed entry aside (atomically) and delete it; a symlink is removed itself, never followed."""
    if not os.path.lexists(entry):
        return
    if os.path.islink(entry) or not os.path.isdir(entry):
        os.unlink(entry)
        return
    trash = Path(tempfile.mkdtemp(prefix=".trash-", dir=entry.parent))
    os.rename(entry, trash / "entry")
    shutil.rmtree(trash)


def _create_entry(root: Path, entry: Path, files: dict[str, bytes]) -> None:
    staging = Path(tempfile.mkdtemp(prefix=".tmp-", dir=root))
    try:
        _write_private(staging, files)
        os.rename(staging, entry)  # fails when another process has put a (non-empty) entry there first
    except OSError:
        shutil.rmtree(staging, ignore_errors=True)
        if not os.path.isdir(entry):
            raise


def _private_temporary(key: str, hardware_path: Path, hardware_bytes: bytes, precision: str) -> Path:
    """A folder of this process only (mkdtemp, 0700), deleted at exit: used when the cache is not private."""
    if key not in _PRIVATE_FOLDERS:
        print(f"seca: the cache folder {show(cache_location())} is not private to this user (owner, mode 0700, no "
              f"symlink); generating into a temporary folder", file=sys.stderr)
        folder = Path(tempfile.mkdtemp(prefix="seca-sim-"))
        atexit.register(shutil.rmtree, folder, True)
        _write_private(folder, _generate(hardware_path, precision))
        if not verify_entry(folder, hardware_bytes, precision):
            raise RuntimeError(f"{show(hardware_path)}: changed while seca generated from it; run again")
        _PRIVATE_FOLDERS[key] = folder
    return _PRIVATE_FOLDERS[key]


def hardware_file_bytes(path: Path) -> bytes:
    """The hardware file's bytes by the rules of every input file (:mod:`seca.files.inputs`): a regular file of at
    most the hardware file's size limit (a FIFO or /dev/zero refused in one line, never waited on or read on)."""
    shown = show(path)

    def refuse(rule: str, detail: str) -> HardwareError:
        return HardwareError(shown, rule, detail)

    return read_input(path, MAX_FILE_BYTES, refuse, "the hardware file")


def generated_folder(hardware_path: Path, precision: str = "double") -> Path:
    """A verified generation of ``hardware_path``: the user's cache entry (regenerated when it fails a check)."""
    hardware_bytes = hardware_file_bytes(hardware_path)
    key = cache_key(hardware_bytes, precision)
    if key in _PRIVATE_FOLDERS:
        return _PRIVATE_FOLDERS[key]
    root = cache_root()
    if root is not None:
        entry = root / key
        with folder_lock(root):
            if verify_entry(entry, hardware_bytes, precision):
                return entry
            with contextlib.suppress(OSError):
                _discard(entry)
                _create_entry(root, entry, _generate(Path(hardware_path), precision))
            if verify_entry(entry, hardware_bytes, precision):
                return entry
    return _private_temporary(key, Path(hardware_path), hardware_bytes, precision)


def verified_bytes(folder: Path, relative: str) -> bytes:
    """The bytes of ``folder/relative`` after checking them against the folder's manifest (raise if they differ)."""
    listed = read_manifest(folder)
    data = (folder / relative).read_bytes()
    if listed is None or listed.get(relative) != hashlib.sha256(data).hexdigest():
        raise RuntimeError(f"{show(folder / relative)}: does not match {MARKER}; refusing to load it")
    return data


def load_numpy_module(folder: Path) -> ModuleType:
    """Import the generated NumPy module from bytes verified against the manifest (read once, then executed)."""
    path = folder / NUMPY_MODULE
    source = verified_bytes(folder, NUMPY_MODULE)
    name = f"seca_generated_{hashlib.sha256(source).hexdigest()[:12]}"
    module = ModuleType(name)
    module.__file__ = str(path)
    sys.modules[name] = module
    exec(compile(source, str(path), "exec"), module.__dict__)
    return module


def ctrl_struct_type(header: Path, real: type, opening: str = "struct seca_ctrl {",
                     closing: str = "};") -> type[ctypes.Structure]:
    """A ctypes mirror of ``struct seca_ctrl`` (or of the struct between ``opening`` and ``closing``), read off
    the generated header (field order and types)."""
    body = header.read_text().split(opening, 1)[1].split(closing, 1)[0]
    types = {"seca_real_t": real, "seca_mode_t": ctypes.c_int, "seca_variant_t": ctypes.c_int,
             "unsigned int": ctypes.c_uint, "int": ctypes.c_int}
    fields = []
    for line in body.splitlines():
        declaration = line.split(";", 1)[0].strip()
        if declaration and not declaration.startswith(("/*", "*")):
            kind, name = declaration.rsplit(" ", 1)
            fields.append((name, types[kind]))
    return type("SecaCtrl", (ctypes.Structure,), {"_fields_": fields})


def _record_library(folder: Path, relative: str, digest: str) -> None:
    libraries = {**_libraries(folder), relative: digest}
    handle, temporary = tempfile.mkstemp(prefix=".record-", dir=folder)
    with os.fdopen(handle, "w") as stream:
        json.dump({"libraries": libraries}, stream, indent=2, sort_keys=True)
    os.replace(temporary, folder / RECORD)


def build_c_library(folder: Path, precision: str = "double") -> Path:
    """The generated C compiled as a shared library in ``folder``: reused only if its sha256 is the recorded one,
    compiled (from sources checked against the manifest) otherwise."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("the C backend needs a C compiler (cc or gcc) on PATH")
    relative = f"c/libseca_controller_{precision}.so"
    library = folder / relative
    # the lock generated_folder verifies and replaces entries under (the cache root, the entry's parent): a build's
    # temporary .so inside the entry must not be seen by another process's verification as an unexpected file
    with folder_lock(folder.parent):
        recorded = _libraries(folder).get(relative)
        if recorded is not None and os.path.isfile(library) and not os.path.islink(library) \
                and _file_sha256(library) == recorded:
            return library
        for source in ("c/seca_controller.c", "c/seca_controller.h", "c/seca_monitors.h"):
            verified_bytes(folder, source)
        handle, temporary = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=folder / "c")
        os.close(handle)
        command = [compiler, *C_FLAGS, str(folder / "c" / "seca_controller.c"), "-o", temporary, "-lm"]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            os.unlink(temporary)
            raise RuntimeError(f"building the generated C failed:\n{result.stderr}")
        os.chmod(temporary, 0o700)
        digest = _file_sha256(Path(temporary))
        os.replace(temporary, library)
        _record_library(folder, relative, digest)
    return library


class CController:
    """The generated C controller through ctypes, with the NumPy Controller's interface (step, set_mode, mu_hat,
    state fields as attributes of ``state``)."""

    def __init__(self, folder: Path, precision: str = "double", variant: str = "asmc_dob",
                 library: Path | None = None) -> None:
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self.lib = self._lib = ctypes.CDLL(str(library or build_c_library(folder, precision)))
        self.params = ctypes.c_char.in_dll(self._lib, "seca_params_default")
        self.state = ctrl_struct_type(folder / "c" / "seca_controller.h", self.real)()
        self._lib.seca_ctrl_init_variant.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
        self._lib.seca_ctrl_set_mode.argtypes = [ctypes.c_void_p, ctypes.c_int]
        self._step = self._lib.seca_ctrl_step
        self._step.restype = self.real
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, self.real, self.real, self.real, self.real]
        self._lib.seca_ctrl_init_variant(ctypes.byref(self.state), ctypes.addressof(self.params),
                                         VARIANT_CODES[variant])

    def set_mode(self, mode: int) -> None:
        self._lib.seca_ctrl_set_mode(ctypes.byref(self.state), int(mode))

    def step(self, theta_m: float, theta_md: float, dtheta_md: float, ddtheta_md: float) -> float:
        return float(self._step(ctypes.byref(self.state), ctypes.addressof(self.params), theta_m, theta_md,
                                dtheta_md, ddtheta_md))

    @property
    def mu_hat(self) -> float:
        return float(self.state.mu_hat)

    @property
    def health(self) -> int:
        """``seca_ctrl_health``: SECA_HEALTH_OK, _DEGRADED or _FAULT (the NumPy module's HEALTH_* codes)."""
        self._lib.seca_ctrl_health.restype = ctypes.c_int
        self._lib.seca_ctrl_health.argtypes = [ctypes.c_void_p]
        return int(self._lib.seca_ctrl_health(ctypes.byref(self.state)))

    def field(self, name: str) -> float:
        return float(getattr(self.state, name))


class CTorqueLayer:
    """The generated C torque layer (``seca_torque_step``) through ctypes, with the NumPy TorqueLayer's interface."""

    def __init__(self, folder: Path, input_inertia: float, precision: str = "double",
                 library: Path | None = None) -> None:
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self._lib = ctypes.CDLL(str(library or build_c_library(folder, precision)))
        self.params = ctypes.c_char.in_dll(self._lib, "seca_params_default")
        header = folder / "c" / "seca_controller.h"
        self.state = ctrl_struct_type(header, self.real, "typedef struct seca_torque {", "} seca_torque_t;")()
        self._input_type = ctrl_struct_type(header, self.real, "typedef struct seca_torque_input {",
                                            "} seca_torque_input_t;")
        self._names = [name for name, _ in self._input_type._fields_]
        self._lib.seca_torque_init.argtypes = [ctypes.c_void_p, ctypes.c_void_p, self.real]
        self._step = self._lib.seca_torque_step
        self._step.restype = self.real
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self._lib.seca_torque_init(ctypes.byref(self.state), ctypes.addressof(self.params), input_inertia)

    def step(self, theta_m: float, omega_in: float, omega_c: float, T_src: float, i_m: float, u_m: float,
             T_d: float, engage: bool) -> float:
        values = {"theta_m": theta_m, "omega_in": omega_in, "omega_c": omega_c, "T_src": T_src, "i_m": i_m,
                  "u_m": u_m, "T_d": T_d, "engage": int(bool(engage))}
        signals = self._input_type(**{name: values[name] for name in self._names})
        return float(self._step(ctypes.byref(self.state), ctypes.addressof(self.params), ctypes.byref(signals)))

    @property
    def mu_hat(self) -> float:
        return float(self.state.mu_hat)

    @property
    def clutch_torque(self) -> float:
        return float(self.state.T_c_hat)

    @property
    def touch(self) -> float:
        return float(self.state.touch)


class Backend:
    """Controllers of one generated folder, as NumPy or C objects with the same interface."""

    def __init__(self, hardware_path: Path, kind: str = "numpy") -> None:
        if kind not in ("numpy", "c"):
            raise ValueError(f"backend: {kind!r} is not 'numpy' or 'c'")
        self.kind = kind
        self.folder = generated_folder(hardware_path)
        self.module = load_numpy_module(self.folder)  # static relations and parameters, whatever the backend
        self.params = self.module.DEFAULT_PARAMS

    def controller(self, variant: str = "asmc_dob") -> object:
        if self.kind == "c":
            return CController(self.folder, "double", variant)
        return self.module.Controller(variant=variant)

    def torque_layer(self, input_inertia: float) -> object:
        """The torque layer (T1)-(T7) for an input side of inertia J_in, as NumPy or C."""
        if self.kind == "c":
            return CTorqueLayer(self.folder, input_inertia)
        return self.module.TorqueLayer(input_inertia)
