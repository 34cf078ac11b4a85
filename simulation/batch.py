"""Batched simulation of a sweep's units: N units of the full-order plant (1)-(10) integrated at once, driven by
the batch NumPy controller (``Controller(params, batch=N)``), with the same per-sample arithmetic as the
single-unit loop of :mod:`seca.simulation.simulate` (and so the same numbers, tested).

A unit is files: :func:`single_unit_hardware` gives its hardware TOML and its scenario documents, which
``seca simulate --hardware FILE --scenario FILE`` runs alone. Both routes here start from them:

- the plant: each unit's :class:`~seca.simulation.plant.PlantParameters` come from
  :func:`~seca.simulation.simulate.plant_parameters` on the unit's scenario, one column per unit; the RK4 step
  (``_step_function``) is CasADi's C of that function, compiled once per process for blocks of 8 units (one
  vector register; :func:`compiled_step`, checked bit for bit against the virtual machine before use), or
  CasADi's ``Function.map(N, "serial")`` over the columns (``SECA_SWEEP_PLANT=casadi``: the same numbers, 4x
  slower); no threads, Dask's workers give the parallelism. PWM quantization, the computation delay, the
  disturbance torque and, in engagement, the clutch's mu(slip, T) and F_n are applied per unit with NumPy, as
  ``Plant.advance`` and ``simulate_engagement`` do for one;
- the controller, ``mode = "shared"``: the nominal generated controller for every unit (one ``Controller``);
  ``mode = "per_unit"`` (end-of-line calibration): each unit's controller is the generation from its *measured*
  values: the drawn true values of the calibrated tolerances, times 1 + e with e ~ N(0, sigma) where the sweep
  states a measurement error (``[per_unit.measurement_error]``; else an ideal measurement); the uncalibrated
  ones stay nominal in the unit's file. The generated NumPy code is the same text for every hardware file except
  ``DEFAULT_PARAMS`` (its stages print ``params.<name>``), so the regeneration is the unit's ``Params`` (the
  hardware values, the default gains and the derived constants exactly as ``seca generate`` computes them, by
  :func:`seca.codegen.context.parameter_values`), and the batch runs one ``Controller`` whose ``Params`` fields are
  arrays of the units' values: every stage broadcasts them.

Equality: the batch performs, per unit, the single-unit route's IEEE operations in its order (elementwise NumPy,
the same CasADi expression per column, the metrics on contiguous copies of the unit's rows), so a unit's numbers
are bit for bit those of ``seca simulate`` and of any other grouping (tested). Cost: the plant's RK4 (20
substeps x 4 stages, about 11,700 operations a sample) is most of it.

Importing this module does not import SymPy (the backend and the per-unit parameters do when a run needs them).
"""

from __future__ import annotations

import atexit
import contextlib
import copy
import ctypes
import dataclasses
import hashlib
import math
import os
import re
import shutil
import subprocess
import tempfile
import tomllib
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
import tomli_w

from seca.audit.rules import validate
from seca.codegen.context import parameter_values
from seca.derivation.defaults import parse_hardware
from seca.derivation.safety import COUNT_CONSTANTS
from seca.errors import AuditFailedError, HardwareError
from seca.files.output import folder_lock
from seca.hardware.fields import implausible_allowed
from seca.pipeline.generate import audit_verdict
from seca.simulation.backends import Backend, _private_file_ok, _private_folder_ok, cache_root
from seca.simulation.plant import PLANT_PARAMETERS, PlantParameters, _step_function
from seca.simulation.simulate import (
    IDENTIFIABLE_BAND_FRACTION,
    Run,
    clutch_settings,
    engagement_metrics,
    fault_injection,
    force_limit,
    force_target,
    free_space_metrics,
    free_space_reference,
    move_height,
    plant_parameters,
    simulate_engagement,
    simulate_free_space,
)
from seca.simulation.sweep_file import SPEC_ITEMS, TOLERANCES, SweepSpec, draw_unit

#: tolerance -> the scenario's ``[mismatch]`` factor that applies it to the plant when the controller does not
#: know it (every tolerance in "shared" mode; the uncalibrated ones in "per_unit"); ``gap`` is the kiss point,
#: ``[plant].kiss_point_offset_fraction``
MISMATCH_FACTORS = {"k_p": "k_p_factor", "k_a": "k_a_factor", "R_m": "R_m_factor", "k_t": "k_t_factor",
                    "L_m": "L_m_factor", "J_m": "J_m_factor", "J_a": "J_a_factor",
                    "friction_m": "motor_friction_factor", "friction_a": "plate_friction_factor",
                    "viscous": "viscous_factor"}
FREE_SPACE_METRICS = {"rms_mm": "stroke_rms_mm", "max_mm": "stroke_max_mm", "settling_s": "settling_s",
                      "peak_voltage": "peak_voltage_v", "motor_rms_mm": "motor_rms_mm",
                      "motor_max_mm": "motor_max_mm"}
ENGAGEMENT_METRICS = ("force_error_rms_percent", "force_error_rms_n", "clutch_torque_error_rms_percent",
                      "mu_hat_final", "mu_error_percent", "mu_bias_percent", "friction_band_fraction",
                      "mu_identifiable")


# --- a unit as files ------------------------------------------------------------------------------------------------

def unit_scenario(spec: SweepSpec, name: str, drawn: dict[str, float]) -> dict[str, Any]:
    """The unit's scenario document: the sweep's scenario with the unit's uncalibrated tolerances as
    ``[mismatch]`` factors (times the scenario's own), its kiss point in ``[plant]``, the winding soaked at the
    drawn temperature (winding and ambient, R_m(T) = R_m (1 + alpha (T - 25 C))) and, in engagement, the drawn
    true mu as ``[truth]``."""
    scenario = copy.deepcopy(spec.scenario_tables[name])
    mismatch = scenario.setdefault("mismatch", {})
    plant = scenario.setdefault("plant", {})
    for tolerance in spec.tolerances:
        # the controller's file holds the nominal value (uncalibrated) or the measured one: the plant is the file
        # times true / file
        if tolerance.name not in spec.calibrated:
            factor = drawn[tolerance.name]
        elif tolerance.name in spec.measurement_error:
            factor = 1.0 / drawn[f"{tolerance.name}_measurement"]
        else:
            continue
        if tolerance.name == "gap":
            plant["kiss_point_offset_fraction"] = (1.0 + plant.get("kiss_point_offset_fraction", 0.0)) * factor - 1.0
        else:
            key = MISMATCH_FACTORS[tolerance.name]
            mismatch[key] = float(mismatch.get(key, 1.0)) * factor
    plant["copper_coefficient"] = spec.copper_coefficient
    plant["winding_temperature"] = drawn["temperature_c"]
    plant["ambient_temperature"] = drawn["temperature_c"]
    if name == "engagement":
        scenario["truth"] = {"mu": [drawn["mu"]]}
    return scenario


def unit_hardware_text(spec: SweepSpec, drawn: dict[str, float]) -> str:
    """The unit's hardware file: the nominal file's text when no tolerance is calibrated (the shared controller),
    else the nominal document with each calibrated tolerance's keys at their measured (drawn) SI values."""
    text = spec.hardware_text
    if not spec.calibrated:
        return text

    document = tomllib.loads(text)
    for name in spec.calibrated:
        measured = drawn[name] * drawn.get(f"{name}_measurement", 1.0)
        for qualified in TOLERANCES[name][0]:
            section, key = qualified.split(".")
            document[section][key] = spec.nominal[qualified] * measured
    return "# a unit of a seca sweep: the nominal hardware with its measured values (SI units)\n" + tomli_w.dumps(
        document)


def nominal_backend(spec: SweepSpec) -> Any:
    """The NumPy backend of the nominal hardware, generated from the text the spec carries (``spec.hardware_text``,
    written to a private temporary file of the same name) under the spec's plausibility rule: a worker never
    opens the user's hardware file, so a remote cluster runs the sweep without sharing the user's files."""

    with tempfile.TemporaryDirectory(prefix="seca-sweep-") as folder, implausible_allowed(spec.allow_implausible):
        path = Path(folder) / (Path(spec.hardware).name or "hardware.toml")
        path.write_text(spec.hardware_text, encoding="utf-8")
        return Backend(path, "numpy")


def single_unit_hardware(spec: SweepSpec, index: int) -> tuple[str, dict[str, dict[str, Any]]]:
    """Unit ``index`` as files: (hardware TOML text, {scenario name: scenario document}). Written out, they rerun
    the unit with ``seca simulate free-space|engagement --hardware H --scenario S`` (the worst-unit table)."""
    drawn = draw_unit(spec, index)
    return unit_hardware_text(spec, drawn), {name: unit_scenario(spec, name, drawn) for name in spec.scenarios}


def write_unit(spec: SweepSpec, index: int, folder: Path) -> tuple[Path, dict[str, Path]]:
    """Write unit ``index``'s files into ``folder``: ``unit-<index>.toml`` and ``unit-<index>-<scenario>.toml``."""

    text, scenarios = single_unit_hardware(spec, index)
    hardware = folder / f"unit-{int(index)}.toml"
    hardware.write_text(text, encoding="utf-8")
    paths = {}
    for name, document in scenarios.items():
        paths[name] = folder / f"unit-{int(index)}-{name}.toml"
        paths[name].write_text(tomli_w.dumps(document), encoding="utf-8")
    return hardware, paths


# --- the controller's parameters per unit ----------------------------------------------------------------------------

def unit_params(module: Any, hardware_text: str, audit: bool = True) -> Any:
    """The ``Params`` ``seca generate`` writes into the unit's generated module, from its hardware text:
    :func:`seca.hardware.file.parse_hardware` (per-key rules, default gains), the physical rules of ``seca validate``,
    with ``audit`` the hardware-dependent proof obligations (``seca generate``'s gate, about 0.2 s a unit), and the
    derived constants of :func:`seca.codegen.context.parameter_values`; counts as ints, as the template prints
    them. Raises :class:`HardwareError` or ``AuditFailedError`` where ``seca generate`` would refuse the unit."""

    hardware = parse_hardware(hardware_text, "unit.toml")
    validate(hardware).raise_for_failures()
    if audit:
        audit_verdict(hardware, unaudited=False)
    values = parameter_values(hardware)
    fields = {f.name for f in dataclasses.fields(module.Params)}
    return module.Params(**{name: int(value) if name in COUNT_CONSTANTS else float(value)
                            for name, value in values.items() if name in fields})


def stacked_params(module: Any, params: Sequence[Any]) -> Any:
    """One ``Params`` whose fields are arrays over the units (the batch controller broadcasts them); the shared
    object itself when every unit has the same."""
    if all(p is params[0] for p in params):
        return params[0]
    return module.Params(**{f.name: np.array([getattr(p, f.name) for p in params])
                            for f in dataclasses.fields(module.Params)})


def module_view(module: Any, params: Any) -> SimpleNamespace:
    """A backend-like view of the unit's generated module: the nominal module's functions with the unit's
    ``Params`` as their default (what the unit's own module does), for :func:`force_limit` and the references."""
    names = ("reaction_stiffness", "normal_force_gain", "motor_angle_for_force", "mu_from_reaction_stiffness")
    functions = {name: _bound(getattr(module, name), params) for name in names}
    return SimpleNamespace(params=params, module=SimpleNamespace(**functions, Params=module.Params))


def _bound(function: Any, params: Any) -> Any:
    def call(*arguments: Any) -> Any:
        return function(*arguments, params=params)

    return call


# --- the batched plant ------------------------------------------------------------------------------------------------

#: the flags the plant's C is compiled with: no FMA contraction and no fast-math, so that every operation is the
#: IEEE operation CasADi's virtual machine performs, in its order (checked bit for bit before use); the host's
#: vector instructions (the library is built per process, never moved to another machine)
PLANT_C_FLAGS = ("-std=c99", "-O2", "-march=native", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")
#: units per vector block of the compiled plant (AVX-512: one register of doubles)
LANES = 8
_LANES_HEADER = """#include <math.h>
#define LANES %d
/* CasADi's helpers, branch-free so that a block of units vectorizes. fmax/fmin return x on a tie (+0, -0) and
   the other argument where one is NaN: what CasADi's virtual machine returns (checked at load). */
static double casadi_fmax(double x, double y) { return (x >= y || y != y) ? x : y; }
static double casadi_fmin(double x, double y) { return (x <= y || y != y) ? x : y; }
static double casadi_sq(double x) { return x * x; }
static double casadi_fabs(double x) { return fabs(x); }
static double casadi_sign(double x) { return x < 0 ? -1 : x > 0 ? 1 : x; }
void seca_plant_lanes(long n, const double *in0, const double *in1, const double *in2, const double *in3,
                      double *out0) {
  long j0, index[LANES];
  int l;
"""


def lanes_source(casadi_c: str, lanes: int = LANES) -> str:
    """The plant step's C for blocks of ``lanes`` units: CasADi's generated statements of one unit, each variable
    an array over the block, the statements grouped into loops over the block between the tanh calls (the
    dead-time term; the rest vectorizes), inputs and outputs (dimension, unit) row-major over n units."""
    body = casadi_c[casadi_c.index("static int casadi_f0("):]
    body = body[body.index("{") + 1:body.index("  return 0;\n}")]
    head, segments, current = [_LANES_HEADER % lanes], [], []

    def close() -> None:
        if current:
            segments.append("    for (l = 0; l < LANES; l++) {\n" + "".join(current) + "    }\n")
            current.clear()

    for line in (raw.strip() for raw in body.splitlines()):
        if not line:
            continue
        if line.startswith("casadi_real "):
            names = [name.strip() for name in line[len("casadi_real "):].rstrip(";").split(",")]
            head.append("  double " + ", ".join(f"{name}[LANES]" for name in names) + ";\n")
        elif match := re.fullmatch(r"(a\d+)=arg\[(\d)\]\? arg\[\d\]\[(\d+)\] : 0;", line):
            current.append(f"      {match[1]}[l] = in{match[2]}[{match[3]} * n + index[l]];\n")
        elif match := re.fullmatch(r"if \(res\[0\]!=0\) res\[0\]\[(\d+)\]=(a\d+);", line):
            close()
            segments.append(f"    for (l = 0; l < LANES; l++) if (j0 + l < n) out0[{match[1]} * n + j0 + l] = "
                            f"{match[2]}[l];\n")
        elif (match := re.fullmatch(r"(a\d+)=([^;]*);", line)) and _arithmetic(match[2]):
            statement = f"{match[1]}[l] = " + re.sub(r"\b(a\d+)\b", r"\1[l]", match[2]) + ";\n"
            if "tanh" in statement:
                close()
                segments.append("    for (l = 0; l < LANES; l++) " + statement)
            else:
                current.append("      " + statement)
        else:
            raise ValueError(f"the plant's generated C has an unexpected line: {line[:80]!r}")
    close()
    return "".join([*head, "  for (j0 = 0; j0 < n; j0 += LANES) {\n",
                    "    for (l = 0; l < LANES; l++) index[l] = j0 + l < n ? j0 + l : n - 1;\n", *segments,
                    "  }\n}\n"])


def _arithmetic(expression: str) -> bool:
    """True for CasADi's statement right-hand sides: variables a<k>, numbers, operators and its helpers."""
    bare = re.sub(r"\b(casadi_fmax|casadi_fmin|casadi_sq|casadi_fabs|casadi_sign|tanh)\(", "(", expression)
    return re.fullmatch(r"(a\d+|[0-9.eE]+|[-+*/()?:<>!=,\s])*", bare) is not None


class _LanesStep:
    """The compiled block plant through ctypes: step(x (6, m), u (m,), h (m,), par (P, m)) -> x (6, m)."""

    def __init__(self, library: Any) -> None:

        self._library = library
        self._function = library.seca_plant_lanes
        pointer = ctypes.POINTER(ctypes.c_double)
        self._function.argtypes = [ctypes.c_long, pointer, pointer, pointer, pointer, pointer]
        self._pointer = pointer

    def __call__(self, state: np.ndarray, voltage: np.ndarray, h: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (state, voltage, h, vectors)]
        out = np.empty((6, state.shape[1]))
        self._function(state.shape[1], *(a.ctypes.data_as(self._pointer) for a in (*arrays, out)))
        return out


class _MappedStep:
    """CasADi's virtual machine over the columns (``Function.map``, serial), the same call signature."""

    def __init__(self, substeps: int) -> None:
        self.substeps = substeps

    def __call__(self, state: np.ndarray, voltage: np.ndarray, h: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        step = mapped_step(self.substeps, state.shape[1])
        return np.asarray(step(state, voltage[None, :], h[None, :], vectors))


@cache
def compiled_step(substeps: int) -> Any:
    """The RK4 step of :mod:`seca.simulation.plant` for a batch of units: CasADi's C of ``_step_function``
    (:func:`lanes_source`) built as a shared library (:func:`_lanes_library`: kept in seca's private cache,
    rebuilt where its check fails) and loaded with ctypes, 4x faster than CasADi's virtual machine here (AVX-512,
    8 units a block). Used only if it gives the virtual machine's numbers bit for bit on a test batch
    (:func:`_agrees`); the virtual machine otherwise, without a C compiler, or with ``SECA_SWEEP_PLANT=casadi``."""

    machine = _MappedStep(substeps)
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None or os.environ.get("SECA_SWEEP_PLANT") == "casadi":
        return machine
    try:
        library = _lanes_library(_step_function(substeps), compiler)
        compiled = None if library is None else _LanesStep(ctypes.CDLL(str(library)))
    except (OSError, ValueError):
        return machine
    return compiled if compiled is not None and _agrees(compiled, machine) else machine


def _lanes_library(function: ca.Function, compiler: str) -> Path | None:
    """The block plant's shared library: ``plant-lanes/<key>.so`` in seca's private cache folder
    (:func:`seca.simulation.backends.cache_root`; ``<key>`` the sha256 of the C, the flags, the compiler's version
    and this CPU's features, for -march=native), loaded only if it and its recorded sha256 are this user's, not
    writable by others and match; else compiled (in a private mkdtemp folder) and stored. Without a private cache
    folder it is compiled into a temporary folder of this process."""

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
    return folder if _private_folder_ok(os.lstat(folder)) else None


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
        if not (_private_file_ok(os.lstat(library)) and _private_file_ok(os.lstat(record))):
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


def _agrees(compiled: Any, machine: Any, units: int = 64) -> bool:
    """Bit-for-bit agreement of two batch plant steps on a spread of states, voltages and plants (seeded), the
    resting state (exact zeros: the ties of fmax/fmin and sign) included."""
    generator = np.random.default_rng(0)
    state = generator.normal(0.0, 1.0, (6, units)) * np.array([[5.0], [3.0], [100.0], [0.01], [0.5], [30.0]])
    state[5] += 25.0
    state[:, :4] = 0.0
    state[5, :4] = 25.0
    vectors = np.column_stack([PlantParameters({"R_m": 0.6, "L_m": 3e-4, "k_m": 0.05, "k_t": 0.05, "J_m": 8e-5,
                                                "T_coulomb_m": 0.02, "T_static_m": 0.026, "b_viscous_m": 1e-5,
                                                "N_g": 250.0, "k_a": 1.5e4, "J_a": 0.02, "T_coulomb_a": 2.0,
                                                "T_static_a": 2.6, "b_viscous_a": 0.05, "beta": 0.058,
                                                "k_p": 4e6, "gap": 2e-3, "R_c": 0.1, "mu": 0.3,
                                                "hysteresis": 0.2, "omega_stick_m": 4.0, "omega_stick_a": 0.8,
                                                "d_torque": 0.01, "V_deadtime": 0.24, "i_deadtime": 0.2,
                                                "i_max": 15.0, "tau_current": 1e-4, "alpha_cu": 0.0039,
                                                "backlash": 8.7e-4, "gear_forward_loss": 0.11,
                                                "gear_back_loss": 0.2, "cushion_progression": 0.4,
                                                "cushion_compression": 4e-4, "k_stop": 4e7,
                                                "solid_compression": 2e-3}).vector()] * units)
    voltage = generator.uniform(-12.0, 12.0, units)
    voltage[:2] = 0.0
    arguments = (state, voltage, np.full(units, 5e-5), vectors)
    first, second = compiled(*arguments), machine(*arguments)
    return bool(np.array_equal(first, second) and np.array_equal(np.signbit(first), np.signbit(second)))


@cache
def mapped_step(substeps: int, units: int) -> ca.Function:
    """The RK4 step of :mod:`seca.simulation.plant` over ``units`` columns in CasADi's virtual machine (map,
    serial: Dask's workers are the parallelism)."""
    return _step_function(substeps).map(units, "serial")


@dataclasses.dataclass
class BatchPlant:
    """N plants (columns), each advanced exactly as ``Plant.advance`` advances one."""

    parameters: list[PlantParameters]

    def __post_init__(self) -> None:
        substeps = {p.substeps for p in self.parameters}
        if len(substeps) != 1:
            raise ValueError("a batch integrates one number of substeps")
        self.substeps = substeps.pop()
        self.vectors = np.column_stack([p.vector() for p in self.parameters])
        self.state = np.zeros((6, len(self.parameters)))
        self.state[5] = [p.initial_temperature for p in self.parameters]
        self.h = np.array([p.sample_time / p.substeps for p in self.parameters])
        self.delay = np.array([p.delay_fraction for p in self.parameters])
        self.levels = np.array([p.pwm_levels for p in self.parameters], dtype=float)
        self.bus = np.array([p.V_bus for p in self.parameters])
        self.beta = np.array([p.values["beta"] for p in self.parameters])
        self.held = np.zeros(len(self.parameters))

    def set(self, name: str, values: np.ndarray) -> None:
        self.vectors[PLANT_PARAMETERS.index(name)] = values

    def quantize(self, voltage: np.ndarray) -> np.ndarray:
        """The PWM's mean voltage per unit (none where ``pwm_levels`` is 0), as ``Plant.quantize``."""
        levels = np.where(self.levels > 0, self.levels, 1.0)
        quantized = self.bus * np.clip(np.round(voltage / self.bus * levels), -levels, levels) / levels
        return np.where(self.levels > 0, quantized, voltage)

    def advance(self, voltage: np.ndarray) -> None:
        """One sample T_s per unit: PWM, then the delay's held voltage and the new one, zero-order held."""
        voltage = self.quantize(voltage)
        immediate = self.delay <= 0.0
        applied = np.where(immediate, voltage, self.held)
        self._integrate(applied, np.where(immediate, 1.0, np.minimum(self.delay, 1.0)), slice(None))
        split = np.flatnonzero(~immediate & (self.delay < 1.0))
        if len(split):
            self._integrate(voltage[split], 1.0 - self.delay[split], split)
        self.held = voltage

    def _integrate(self, voltage: np.ndarray, fraction: np.ndarray, columns: Any) -> None:
        state, h, vectors = self.state[:, columns], self.h[columns] * fraction, self.vectors[:, columns]
        self.state[:, columns] = compiled_step(self.substeps)(state, voltage, h, vectors)

    @property
    def stroke(self) -> np.ndarray:
        return self.beta * self.state[3]


# --- free space, batched ----------------------------------------------------------------------------------------------

def _free_space_setup(view: SimpleNamespace, scenario: dict[str, Any]) -> tuple[PlantParameters, tuple, float]:
    p = view.params
    trajectory = scenario["trajectory"]
    move_stroke = p.beta * move_height(p, trajectory, "scenario") / p.N_g
    if fault_injection(scenario.get("fault")) is not None:
        raise HardwareError("scenario: fault", "no [fault] table in a sweep", "a sweep simulates healthy units")
    plant = plant_parameters(p, scenario.get("mismatch", {}), mu=p.mu_0, effects=scenario.get("plant", {}),
                             force_scale=force_limit(view, p.mu_min))
    return plant, free_space_reference(p, trajectory), move_stroke


def batch_free_space(module: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]],
                     variant: str) -> list[dict[str, Any]]:
    """Table I's metrics of every unit (one row each, :func:`free_space_metrics`), the units integrated at once."""
    setups = [_free_space_setup(module_view(module, p), s) for p, s in zip(params, scenarios, strict=True)]
    t = setups[0][1][0]
    if any(len(s[1][0]) != len(t) for s in setups):
        raise ValueError("the units of a batch run the same number of samples")
    references = [np.array([s[1][k] for s in setups]) for k in (1, 2, 3)]  # (N, n) each
    plant = BatchPlant([s[0] for s in setups])
    controller = module.Controller(params=stacked_params(module, params), batch=len(params), variant=variant)
    resolution = np.array([p.encoder_resolution for p in params])
    torque = np.array([s.get("disturbance", {}).get("torque", 0.0) for s in scenarios], dtype=float)
    start = np.array([s.get("disturbance", {}).get("start", 0.0) for s in scenarios], dtype=float)
    log = {name: np.zeros((len(params), len(t))) for name in ("theta_m", "stroke", "voltage")}
    for k in range(len(t)):
        plant.set("d_torque", np.where(t[k] >= start, torque, 0.0))
        measured = np.round(plant.state[1] / resolution) * resolution
        u = np.asarray(controller.step(measured, *(r[:, k] for r in references)), dtype=float)
        log["theta_m"][:, k], log["stroke"][:, k], log["voltage"][:, k] = plant.state[1], plant.stroke, u
        plant.advance(u)
    rows = []
    for i, (p, scenario) in enumerate(zip(params, scenarios, strict=True)):
        theta_md = np.ascontiguousarray(references[0][i])
        zero = np.zeros(len(t))
        run = Run(t, np.ascontiguousarray(log["theta_m"][i]), theta_md, zero, np.ascontiguousarray(log["stroke"][i]),
                  p.beta * theta_md / p.N_g, np.ascontiguousarray(log["voltage"][i]), zero, zero, zero, zero, zero,
                  stroke_per_motor_angle=p.beta / p.N_g)
        rows.append(free_space_metrics(run, scenario["trajectory"], setups[i][2]))
    return rows


# --- engagement, batched ------------------------------------------------------------------------------------------

@dataclasses.dataclass
class _Engagement:
    """The per-unit inputs of an engagement batch (arrays over the units, or the trajectory they share)."""

    traj: dict[str, Any]
    t: np.ndarray
    mu: np.ndarray
    force: np.ndarray  # (N, n): the requested F_nd
    plant: BatchPlant
    clutch: dict[str, float]


def _engagement_setup(module: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]]) -> _Engagement:
    traj = scenarios[0]["trajectory"]
    clutch = clutch_settings(scenarios[0].get("plant", {}))
    if any(s["trajectory"] != traj or clutch_settings(s.get("plant", {})) != clutch for s in scenarios):
        raise ValueError("the units of an engagement batch share the trajectory and the clutch's mu(slip, T)")
    t = np.arange(round(traj["duration"] / params[0].T_s)) * params[0].T_s
    mus, forces, plants = [], [], []
    for p, scenario in zip(params, scenarios, strict=True):
        if abs(p.T_s - params[0].T_s) > 0 or fault_injection(scenario.get("fault")) is not None:
            raise HardwareError("scenario", "one sample time and no [fault] table in a sweep", "units differ")
        view = module_view(module, p)
        mu = float(scenario["truth"]["mu"][0])
        mean_force, variation = force_target(view, traj, mu)
        force = mean_force + variation * np.sin(2 * np.pi * traj["force_frequency"] * t)
        forces.append(np.where(t >= traj["engage_start"], force, 0.0))
        plants.append(plant_parameters(p, scenario.get("mismatch", {}), mu=mu, effects=scenario.get("plant", {}),
                                       force_scale=force_limit(view, p.mu_min)))
        mus.append(mu)
    return _Engagement(traj, t, np.array(mus), np.array(forces), BatchPlant(plants), clutch)


def _normal_force(plant: BatchPlant) -> np.ndarray:
    """F_n per unit, as ``Plant.normal_force`` computes it (Python's max(0, x) is x only where x > 0)."""
    v = {name: plant.vectors[PLANT_PARAMETERS.index(name)] for name in
         ("beta", "gap", "cushion_progression", "k_p", "cushion_compression", "k_stop", "solid_compression")}
    d = v["beta"] * plant.state[3] - v["gap"]
    d = np.where(d > 0.0, d, 0.0)
    c = v["cushion_progression"]
    solid = d - v["solid_compression"]
    return v["k_p"] * d * (1 - c + c * d / v["cushion_compression"]) + v["k_stop"] * np.where(solid > 0.0, solid, 0.0)


class _Reference:
    """The engagement's desired motor angle per unit: the approach ramp, the dithered slip-ready hold, then the
    angle of the requested force through Phi(mu_hat) (16), through the 2nd-order filter (simulate.py)."""

    def __init__(self, module: Any, params: Any, setup: _Engagement) -> None:
        self.module, self.params, self.setup = module, params, setup
        self.filtered = np.zeros((3, len(setup.mu)))
        self.ready = setup.traj["slip_ready_fraction"] * params.theta_m_contact

    def __call__(self, k: int, mu_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        traj, p, time = self.setup.traj, self.params, self.setup.t[k]
        wn = traj["reference_bandwidth"]
        if time < traj["approach_end"]:
            target = self.ready * time / traj["approach_end"]
        elif time < traj["engage_start"]:
            dither = traj.get("slip_ready_dither", 0.0) * p.theta_m_contact
            phase = 2 * np.pi * traj.get("dither_frequency", 4.0) * (time - traj["approach_end"])
            target = self.ready + dither * np.sin(phase)
        else:
            target = np.asarray(self.module.motor_angle_for_force(mu_hat, self.setup.force[:, k], params=p))
        f = self.filtered
        accel = wn**2 * (target - f[0]) - 2 * wn * f[1]
        f[0] = f[0] + p.T_s * f[1]
        f[1] = f[1] + p.T_s * accel
        f[2] = accel
        return f[0].copy(), f[1].copy(), f[2].copy()


def _clutch(setup: _Engagement, k: int, heat: np.ndarray, params: Any) -> np.ndarray:
    """The true mu per unit at t_k (slip profile, adiabatic heating), set in the plant; the heat advanced."""
    traj, clutch, plant = setup.traj, setup.clutch, setup.plant
    share = min(max((setup.t[k] - traj["engage_start"]) / (traj["duration"] - traj["engage_start"]), 0.0), 1.0)
    slip = clutch["slip_speed_start"] + share * (clutch["slip_speed_end"] - clutch["slip_speed_start"])
    temperature = 25.0 + heat / clutch["clutch_heat_capacity"]
    mu_now = setup.mu * (1.0 + clutch["mu_slip_gradient"] * (slip - clutch["slip_speed_reference"])) * (
        1.0 + clutch["mu_temperature_gradient"] * (temperature - 25.0))
    plant.set("mu", mu_now)
    heat += mu_now * params.R_c * _normal_force(plant) * slip * params.T_s
    return mu_now


def batch_engagement(module: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]],
                     variant: str) -> list[dict[str, Any]]:
    """The engagement metrics of every unit (:func:`engagement_row`), the units integrated at once: the modes,
    the reference through each unit's mu_hat, the clutch's mu(slip, T) per unit, as ``simulate_engagement``."""
    setup = _engagement_setup(module, params, scenarios)
    traj, t, plant = setup.traj, setup.t, setup.plant
    stacked = stacked_params(module, params)
    controller = module.Controller(params=stacked, batch=len(params), variant=variant)
    reference = _Reference(module, stacked, setup)
    resolution = np.array([p.encoder_resolution for p in params])
    torque = np.array([s.get("disturbance", {}).get("torque", 0.0) for s in scenarios], dtype=float)
    start = np.array([s.get("disturbance", {}).get("start", 0.0) for s in scenarios], dtype=float)
    first = int(np.argmax(t >= traj["engage_start"] + 0.5 * (traj["duration"] - traj["engage_start"])))
    log = {name: np.zeros((len(params), len(t) - first)) for name in ("omega_m", "normal_force", "mu_true")}
    heat = np.zeros(len(params))
    mode = 0
    for k in range(len(t)):
        mode = 2 if t[k] >= traj["engage_start"] else 1 if t[k] >= traj["approach_end"] else mode
        if mode:
            controller.set_mode(np.full(len(params), mode, dtype=np.int64))
        plant.set("d_torque", np.where(t[k] >= start, torque, 0.0))
        mu_true = _clutch(setup, k, heat, stacked)
        target = reference(k, np.asarray(controller.mu_hat, dtype=float))
        measured = np.round(plant.state[1] / resolution) * resolution
        if k >= first:
            log["omega_m"][:, k - first], log["normal_force"][:, k - first] = plant.state[2], _normal_force(plant)
            log["mu_true"][:, k - first] = mu_true
        plant.advance(np.asarray(controller.step(measured, *target), dtype=float))
    mu_hat = np.asarray(controller.mu_hat, dtype=float)
    return [_engagement_unit(log, i, setup, first, mu_hat[i], p) for i, p in enumerate(params)]


def _engagement_unit(log: dict[str, np.ndarray], i: int, setup: _Engagement, first: int, mu_hat: float,
                     params: Any) -> dict[str, Any]:
    """Unit i's row from the logged second half of ENGAGE (the metrics look at nothing else)."""
    window = len(setup.t) - first
    zero = np.zeros(window)
    run = Run(setup.t[first:], zero, zero, np.ascontiguousarray(log["omega_m"][i]), zero, zero, zero,
              np.full(window, mu_hat), zero, zero, np.ascontiguousarray(log["normal_force"][i]),
              np.ascontiguousarray(setup.force[i, first:]), mu_true=np.ascontiguousarray(log["mu_true"][i]))
    return engagement_row(run, np.ones(window, dtype=bool), float(setup.mu[i]), params)


# --- one unit at a time (the baseline route, and engagement) ---------------------------------------------------------

def _engagement_row(backend: Any, scenario: dict[str, Any], variant: str) -> dict[str, Any]:
    """One unit's engagement metrics at its true mu, from the single-unit ``simulate_engagement``."""
    mu = float(scenario["truth"]["mu"][0])
    traj = scenario["trajectory"]
    run = simulate_engagement(backend, scenario, mu, variant=variant)
    engaged = run.time >= traj["engage_start"] + 0.5 * (traj["duration"] - traj["engage_start"])
    return engagement_row(run, engaged, mu, backend.params)


def engagement_row(run: Run, engaged: np.ndarray, mu: float, params: Any) -> dict[str, Any]:
    """The engagement metrics of ``seca simulate engagement`` over the second half of ENGAGE (``engaged``): the
    normal force against the *requested* F_nd, the clutch torque, mu_hat at the end against the true mu of the
    run, and whether mu_hat is identifiable (the motor outside the friction band omega_eps, simulate.py)."""
    metrics = engagement_metrics(run, mu, params.R_c, engaged)
    in_band = float(np.mean(np.abs(run.omega_m[engaged]) < params.omega_eps))
    return {"force_error_rms_percent": metrics["requested_force_rms_error_percent"],
            "force_error_rms_n": metrics["requested_force_rms_error_N"],
            "clutch_torque_error_rms_percent": metrics["clutch_torque_rms_error_percent"],
            "mu_hat_final": float(run.mu_hat[-1]), "mu_error_percent": float(100 * abs(run.mu_hat[-1] - mu) / mu),
            "mu_bias_percent": float(100 * (run.mu_hat[-1] - mu) / mu),  # signed: for the sensitivity ranking
            "friction_band_fraction": in_band, "mu_identifiable": in_band <= IDENTIFIABLE_BAND_FRACTION}


def _free_space_row(backend: Any, scenario: dict[str, Any], variant: str) -> dict[str, Any]:
    p = backend.params
    move_stroke = p.beta * move_height(p, scenario["trajectory"], "scenario") / p.N_g
    run = simulate_free_space(backend, scenario, variant)
    return free_space_metrics(run, scenario["trajectory"], move_stroke)


def _unit_backend(spec: SweepSpec, text: str, nominal: Any, folder: Path) -> Any:
    """The nominal backend when the unit's file is the nominal text, else the generation of the unit's file."""

    if not spec.calibrated:
        return nominal
    path = folder / "unit.toml"
    path.write_text(text, encoding="utf-8")
    return Backend(path, "numpy")


def run_units_loop(spec: SweepSpec, indices: Sequence[int]) -> dict[str, np.ndarray]:
    """The baseline route: each unit alone through the single-unit simulator (``simulate_free_space`` /
    ``simulate_engagement`` on a backend generated from the unit's hardware file), sharing nothing with the batch
    route but the plant and the controller modules and the unit's files. The same columns as :func:`run_units`."""
    nominal = nominal_backend(spec)
    rows = []
    with tempfile.TemporaryDirectory(prefix="seca-sweep-") as folder:
        for index in indices:
            text, scenarios = single_unit_hardware(spec, int(index))
            row: dict[str, Any] = {}
            try:
                if not physical(spec, draw_unit(spec, int(index))):
                    raise HardwareError("tolerances", "x > 0", "a drawn parameter changed its sign")
                backend = _unit_backend(spec, text, nominal, Path(folder))
            except _refusals():
                rows.append(_refused_row(spec))
                continue
            for name in spec.scenarios:
                route = _free_space_row if name == "free_space" else _engagement_row
                row.update(_prefixed(name, route(backend, scenarios[name], spec.variant)))
            rows.append({**row, "refused": False})
    return _columns(spec, indices, rows)


# --- the batch route --------------------------------------------------------------------------------------------------

def run_units(spec: SweepSpec, indices: Sequence[int]) -> dict[str, np.ndarray]:
    """Units ``indices`` of the sweep, one row each: ``unit``, the drawn parameters (:meth:`SweepSpec.
    parameter_names`), the metrics per scenario (``free_space.stroke_rms_mm``, ``engagement.mu_error_percent``,
    ...), ``refused`` (per_unit: the unit's measured hardware file breaks a rule of seca's, so no controller is
    generated; its metrics are NaN and it fails), one boolean per spec item (``spec.<item>``) and ``passed``.
    Each scenario is integrated as one batch. A unit's row does not depend on the others in ``indices`` (tested).
    """
    backend = nominal_backend(spec)
    module = backend.module
    cases = [single_unit_hardware(spec, int(index)) for index in indices]
    params: list[Any] = []
    for index, (text, _) in zip(indices, cases, strict=True):
        try:
            if not physical(spec, draw_unit(spec, int(index))):
                params.append(None)
            else:
                params.append(unit_params(module, text, spec.audit) if spec.calibrated else backend.params)
        except _refusals():
            params.append(None)
    good = [i for i, p in enumerate(params) if p is not None]
    rows: list[dict[str, Any]] = [_refused_row(spec) if p is None else {"refused": False} for p in params]
    if good and "free_space" in spec.scenarios:
        results = batch_free_space(module, [params[i] for i in good],
                                   [cases[i][1]["free_space"] for i in good], spec.variant)
        for i, result in zip(good, results, strict=True):
            rows[i].update(_prefixed("free_space", result))
    if good and "engagement" in spec.scenarios:
        results = batch_engagement(module, [params[i] for i in good],
                                   [cases[i][1]["engagement"] for i in good], spec.variant)
        for i, result in zip(good, results, strict=True):
            rows[i].update(_prefixed("engagement", result))
    return _columns(spec, indices, rows)


def physical(spec: SweepSpec, drawn: dict[str, float]) -> bool:
    """Whether every drawn tolerance keeps its parameter's sign, x / x_nom > 0. An absolute deviation, or a
    normal one far in its tail, can cross zero: such a unit is not a part that exists (a negative stiffness,
    resistance or inertia in (1)-(10)); it is refused (NaN metrics, it fails) rather than simulated."""
    return all(drawn[t.name] > 0.0 and math.isfinite(drawn[t.name]) for t in spec.tolerances)


def _refusals() -> tuple[type[Exception], ...]:
    """What refuses a unit's generation: a broken rule, a failed proof obligation."""

    return HardwareError, AuditFailedError


def _prefixed(scenario: str, metrics: dict[str, Any]) -> dict[str, Any]:
    if scenario == "free_space":
        metrics = {FREE_SPACE_METRICS[key]: value for key, value in metrics.items() if key in FREE_SPACE_METRICS}
    return {f"{scenario}.{key}": (math.nan if value is None else value) for key, value in metrics.items()}


def metric_names(spec: SweepSpec) -> tuple[str, ...]:
    """The metric columns of the sweep's scenarios, in a fixed order."""
    names: list[str] = []
    if "free_space" in spec.scenarios:
        names += [f"free_space.{name}" for name in FREE_SPACE_METRICS.values()]
    if "engagement" in spec.scenarios:
        names += [f"engagement.{name}" for name in ENGAGEMENT_METRICS]
    return tuple(names)


def _refused_row(spec: SweepSpec) -> dict[str, Any]:
    return {**{name: (False if name.endswith("identifiable") else math.nan) for name in metric_names(spec)},
            "refused": True}


def _columns(spec: SweepSpec, indices: Sequence[int], rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Rows to columns: unit, the draws, the metrics, refused, the spec items and passed."""
    draws = [draw_unit(spec, int(index)) for index in indices]
    columns: dict[str, np.ndarray] = {"unit": np.array([int(i) for i in indices], dtype=np.int64)}
    for name in spec.parameter_names():
        columns[name] = np.array([d[name] for d in draws], dtype=float)
    for name in metric_names(spec):
        kind = bool if name.endswith("identifiable") else float
        columns[name] = np.array([row[name] for row in rows], dtype=kind)
    columns["refused"] = np.array([row["refused"] for row in rows], dtype=bool)
    passed = ~columns["refused"]
    for item, limit in spec.spec.items():
        met = columns[SPEC_ITEMS[item][1]] <= limit  # NaN (refused) is not met
        columns[f"spec.{item}"] = met
        passed = passed & met
    columns["passed"] = passed
    return columns
