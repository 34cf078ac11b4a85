"""Helpers shared by the tests: generation into temporary folders, building the generated C, loading the
generated NumPy module, and the 50-digit reference of a registered relation with its condition number."""

from __future__ import annotations

import ctypes
import importlib.util
import subprocess
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType

import mpmath
import sympy as sp

from seca.codegen.context import derived_constant_values
from seca.derivation import exports
from seca.derivation.defaults import load_hardware
from seca.files import paths
from seca.files.output import write_folder
from seca.pipeline.generate import generate_files
from seca.simulation.backends import CController as BackendCController

HARDWARE_DIR = paths.REPO_ROOT / "examples" / "hardware"
VALID_HARDWARE = ("seca_reference.toml", "seca_compact.toml", "seca_heavy_duty.toml")
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-Wconversion",
                "-Wshadow")
REFERENCE_DIGITS = 50
#: unit roundoff u = eps / 2 of each precision
UNIT_ROUNDOFF = {"double": 2.0**-53, "float": 2.0**-24}


def hardware_path(name: str) -> Path:
    return HARDWARE_DIR / name


@cache
def generated_folder(hardware_name: str, precision: str, root: Path) -> Path:
    """Generate once per (hardware, precision) into ``root`` and return the folder."""
    out = root / f"{Path(hardware_name).stem}-{precision}"
    write_folder(out, generate_files(hardware_path(hardware_name), precision).files)
    return out


def compile_shared(c_dir: Path, compiler: str = "gcc") -> Path:
    """Build the generated C as a shared library with the strict flags; fail the test on any warning."""
    library = c_dir / "libseca_controller.so"
    command = [compiler, *STRICT_FLAGS, "-O2", "-fPIC", "-shared", str(c_dir / "seca_controller.c"),
               "-o", str(library), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stderr}"
    return library


class CLibrary:
    """The generated static relations called through ctypes, with ``seca_params_default`` as parameters."""

    def __init__(self, library: Path, precision: str) -> None:
        self._lib = ctypes.CDLL(str(library))
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self.params = ctypes.c_char.in_dll(self._lib, "seca_params_default")

    def call(self, name: str, *args: float) -> float:
        function = getattr(self._lib, f"seca_{name}")
        function.restype = self.real
        function.argtypes = [ctypes.c_void_p, *([self.real] * len(args))]
        return float(function(ctypes.addressof(self.params), *args))


def load_module(path: Path, name: str = "seca_controller_under_test") -> ModuleType:
    """Import a generated NumPy module from its file (a fresh module object each call)."""
    spec = importlib.util.spec_from_file_location(f"{name}_{abs(hash(str(path)))}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@dataclass(frozen=True)
class Reference:
    value: mpmath.mpf
    #: sum over the parameter fields of |x df/dx / f|: how the rounding of the fields is amplified
    field_condition: mpmath.mpf
    #: the same sum over fields and arguments: the amplification of an error in any input
    total_condition: mpmath.mpf


class HighPrecisionReference:
    """A registered relation evaluated at 50 digits with its condition numbers, independent of the printers.

    The parameter fields take the exact values of the hardware doubles and the derived constants at 50 digits
    from their definitions, so the generated code's rounding of the derived fields counts as an error.
    """

    def __init__(self, function: exports.ExportedFunction, hardware_name: str) -> None:
        hardware = load_hardware(hardware_path(hardware_name))
        fields = exports.parameter_symbols()
        self._field_values = {sym: mpmath.mpf(hardware[name]) for name, sym in fields.items()
                              if name in hardware.values}
        mpmath.mp.dps = REFERENCE_DIGITS
        for name, value in derived_constant_values(hardware).items():
            self._field_values[fields[name]] = mpmath.mpf(value)
        expression = function.expression
        used_fields = sorted(expression.free_symbols & set(fields.values()), key=str)
        self._arguments = [a.symbol for a in function.arguments]
        variables = [*self._arguments, *used_fields]
        self._used_fields = used_fields
        self._lambda = sp.lambdify(variables, [expression, *(sp.diff(expression, v) for v in variables)], "mpmath")

    def __call__(self, *arguments: float) -> Reference:
        mpmath.mp.dps = REFERENCE_DIGITS
        values = [mpmath.mpf(a) for a in arguments] + [self._field_values[f] for f in self._used_fields]
        value, *gradient = self._lambda(*values)
        terms = [abs(x * g) for x, g in zip(values, gradient, strict=True)]
        scale = abs(value)
        n_args = len(self._arguments)
        return Reference(value, mpmath.fsum(terms[n_args:]) / scale, mpmath.fsum(terms) / scale)


def first_order_bound(reference: Reference, operations: int, precision: str) -> float:
    """Relative error bound of generated code, first order in the unit roundoff u.

    Each stored field carries at most u relative error (hardware fields are exact doubles in the double build
    and rounded in the float build; derived fields are rounded in both), amplified by the field condition
    number; each of the ``operations`` arithmetic operations after CSE adds at most u, amplified by at most the
    relation's total condition number (taken >= 1). The factor 2 covers second-order terms.
    """
    u = UNIT_ROUNDOFF[precision]
    amplification = max(1.0, float(reference.total_condition))
    return 2.0 * u * (float(reference.field_condition) + operations * amplification)


def few_ulp_bound(reference: Reference, precision: str) -> float:
    """The "few ulp" bound: (1 + kappa) eps, kappa the total condition number, eps = 2u.

    These relations are short rational expressions in which every input meets the others after a few
    operations, so their rounding errors amount to at most about one ulp of backward error per input,
    amplified by kappa, plus the final rounding. Measured worst cases are 0.3-0.6 of this bound.
    """
    return 2.0 * UNIT_ROUNDOFF[precision] * (1.0 + float(reference.total_condition))


# --- the controller ---------------------------------------------------------------------------------------------



class CController(BackendCController):
    """The generated C controller, built with the tests' strict flags (warnings are errors)."""

    def __init__(self, folder: Path, precision: str, variant: str = "asmc_dob") -> None:
        super().__init__(folder, precision, variant, library=compile_shared(folder / "c"))


def bench_step_module(module_name: str) -> ModuleType:
    """bench/bench_step.py loaded as a module (``module_name`` in sys.modules): its builds and measurements, which
    the PIL and step-cost tests reuse rather than copy."""
    path = paths.REPO_ROOT / "bench" / "bench_step.py"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
