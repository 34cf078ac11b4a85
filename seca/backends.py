"""The generated controller as a simulation backend: the NumPy module, or the C library built on the fly."""

from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

from seca.codegen.generate import generate_files
from seca.codegen.output import write_folder

VARIANT_CODES = {"asmc_dob": 0, "asmc": 1, "smc": 2, "pd": 3}
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-O2", "-fPIC", "-shared")


def _generator_digest() -> str:
    """A hash of the generator's own sources: a cached generation is reused only by the same generator."""
    from seca import codegen, derivation, templates

    digest = hashlib.sha256()
    for package in (codegen, derivation, templates):
        for path in sorted(Path(package.__file__).parent.glob("*.*")):
            if path.suffix in (".py", ".jinja"):
                digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


def generated_folder(hardware_path: Path, precision: str = "double") -> Path:
    """Generate (once per hardware file content and generator version) into a cache folder and return it."""
    digest = hashlib.sha256(Path(hardware_path).read_bytes() + _generator_digest().encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / f"seca-sim-{digest}-{precision}"
    if not (folder / "manifest.json").is_file():
        write_folder(folder, generate_files(hardware_path, precision).files)
    return folder


def load_numpy_module(folder: Path) -> ModuleType:
    path = folder / "numpy" / "seca_controller.py"
    name = f"seca_generated_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def ctrl_struct_type(header: Path, real: type) -> type[ctypes.Structure]:
    """A ctypes mirror of ``struct seca_ctrl``, read off the generated header (field order and types)."""
    body = header.read_text().split("struct seca_ctrl {", 1)[1].split("};", 1)[0]
    types = {"seca_real_t": real, "seca_mode_t": ctypes.c_int, "seca_variant_t": ctypes.c_int,
             "unsigned int": ctypes.c_uint, "int": ctypes.c_int}
    fields = []
    for line in body.splitlines():
        declaration = line.split(";", 1)[0].strip()
        if declaration and not declaration.startswith(("/*", "*")):
            kind, name = declaration.rsplit(" ", 1)
            fields.append((name, types[kind]))
    return type("SecaCtrl", (ctypes.Structure,), {"_fields_": fields})


def build_c_library(folder: Path, precision: str = "double") -> Path:
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("the C backend needs a C compiler (cc or gcc) on PATH")
    library = folder / "c" / f"libseca_controller_{precision}.so"
    if not library.exists():
        command = [compiler, *C_FLAGS, str(folder / "c" / "seca_controller.c"), "-o", str(library), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise RuntimeError(f"building the generated C failed:\n{result.stderr}")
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

    def field(self, name: str) -> float:
        return float(getattr(self.state, name))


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
