"""The sweep file of `seca sweep` (TOML): a nominal hardware file, production tolerances, operating conditions and
the spec a unit is judged against; and each unit's draw, a function of (seed, unit index) only.

A unit is the nominal hardware (:mod:`seca.hardware.file`) with every toleranced parameter x of the model (1)-(10)
drawn as x = x_nom (1 + d) (``relative = true``, the default) or x = x_nom + d (absolute, SI units), the deviation
d from its distribution (normal, uniform +-, truncated normal, or a list to pick from); the winding temperature T
(R_m(T) = R_m (1 + alpha (T - 25 C)), the copper coefficient alpha) and the clutch's friction coefficient mu of
(6) are drawn uniformly over their ranges.

Every draw is one uniform number per known parameter slot, from ``np.random.default_rng([seed, index])``, mapped
by the inverse distribution function: a unit's values do not depend on the chunking, the worker count or on which
other tolerances the file lists. Importing this module does not import SymPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from seca.errors import HardwareError, InputError, SweepError
from seca.files.inputs import input_text, parse_toml, read_input, read_toml
from seca.files.paths import REPO_ROOT
from seca.files.terminal import show
from seca.hardware.fields import ALLOW_IMPLAUSIBLE, FIELDS
from seca.hardware.file import _to_si
from seca.simulation.driveline import OBJECTIVES, check_integration, driveline_settings
from seca.simulation.scenario import (
    MAX_DURATION_S,
    MAX_HYSTERESIS,
    MISMATCH_KEYS,
    POSITIVE_FACTORS,
    TRAJECTORY_KEYS,
    load_scenario,
    plant_effects,
)

#: the toleranced parameters a sweep may name, in their fixed order (the draw slots): name -> (hardware keys it
#: scales, what it is). ``k_t`` scales the torque and the back-EMF constant together (one magnet and winding:
#: k_t = k_m in SI units); the friction levels scale Coulomb and static together.
TOLERANCES: dict[str, tuple[tuple[str, ...], str]] = {
    "k_p": (("plate.k_p",), "disk-pack stiffness, (9)"),
    "k_a": (("transmission.k_a",), "transmission stiffness, (4)"),
    "gap": (("plate.gap",), "free stroke to the kiss point, (9)"),
    "R_m": (("motor.R_m",), "winding resistance at 25 C, (1a)"),
    "k_t": (("motor.k_t", "motor.k_m"), "torque and back-EMF constant, (1a), (1b)"),
    "L_m": (("motor.L_m",), "winding inductance, (1a)"),
    "J_m": (("motor.J_m",), "rotor inertia, (1b)"),
    "J_a": (("plate.J_a",), "plate inertia, (3), (5)"),
    "friction_m": (("motor.T_coulomb", "motor.T_static"), "motor Coulomb and static friction, (2)"),
    "friction_a": (("plate.T_coulomb",), "plate Coulomb and static friction, (3)"),
    "viscous": (("motor.b_viscous", "plate.b_viscous"), "viscous friction of motor and plate, (2), (3)"),
}
#: the draw slots after the tolerances: the winding temperature (deg C) and the friction coefficient mu
CONDITIONS = ("temperature_c", "mu")
#: the draw slot after the measurement errors: the kiss point's wear over life (mm, uniform over ``[wear]``), a
#: column only when the sweep file has a ``[wear]`` table (the slot is last, so no earlier draw moves)
WEAR = "wear_mm"
WEAR_RANGE = (0.0, 5.0)  # mm: wear lengthens the free stroke; 5 mm is past any clutch's life
DISTRIBUTIONS = ("normal", "uniform", "truncated_normal", "choice")
MODES = ("shared", "per_unit")
SCENARIOS = ("free_space", "engagement")
VARIANTS = ("pd", "smc", "asmc", "asmc_dob")
#: spec item -> (scenario it needs, the metric column it bounds, from above)
SPEC_ITEMS: dict[str, tuple[str, str]] = {
    "stroke_rms_max_mm": ("free_space", "free_space.stroke_rms_mm"),
    "force_error_max_percent": ("engagement", "engagement.force_error_rms_percent"),
    "mu_error_max_percent": ("engagement", "engagement.mu_error_percent"),
    # on a [driveline] only (the clutch engineer's terms, docs/sweep.md)
    "held_torque_error_max_percent": ("engagement", "engagement.held_torque_error_percent"),
    "torque_error_rms_max_percent": ("engagement", "engagement.torque_error_rms_percent"),
    "engagement_time_max_s": ("engagement", "engagement.engagement_time_s"),
    "lockup_jerk_max_rad_s3": ("engagement", "engagement.lockup_jerk_rad_s3"),
    "dissipated_energy_max_J": ("engagement", "engagement.dissipated_energy_J"),
    "mu_error_in_slip_max_percent": ("engagement", "engagement.mu_error_in_slip_percent"),
    "slip_after_lockup_max_s": ("engagement", "engagement.slip_after_lockup_s"),
}
#: the spec items whose metric exists only on a driveline
DRIVELINE_SPEC_ITEMS = ("held_torque_error_max_percent", "torque_error_rms_max_percent", "engagement_time_max_s",
                        "lockup_jerk_max_rad_s3", "dissipated_energy_max_J", "mu_error_in_slip_max_percent",
                        "slip_after_lockup_max_s")
MAX_FILE_BYTES = 64 * 1024
MAX_SAMPLES = 1_000_000
MAX_CHOICES = 1000
SENSITIVITY_METHODS = ("rank", "sobol")
#: the largest Saltelli base sample count (2^16: about 10^6 design units for a dozen parameters)
MAX_SOBOL_BASE = 2**16
#: a bounded relative deviation stays in (-1, 1) (a parameter keeps its sign); a unit whose drawn parameter crosses
#: zero anyway (absolute, or a normal far in its tail) is refused at run time (batch.physical)
MAX_RELATIVE = 0.9
TEMPERATURE_RANGE = (-40.0, 150.0)  # deg C: the range of the scenario's [plant] winding and ambient temperature
TOP_KEYS = {"hardware", "samples", "seed", "mode", "scenarios", "variant", "objective", "scenario", "tolerances",
            "temperature", "mu", "wear", "spec", "per_unit", "sensitivity"}
SCENARIO_TABLES = ("trajectory", "mismatch", "disturbance", "plant", "truth", "fault", "tuning", "driveline")


@dataclass(frozen=True)
class Tolerance:
    """One toleranced parameter: the deviation d ~ ``distribution`` (relative: x = x_nom (1 + d))."""

    name: str
    distribution: str
    relative: bool = True
    mean: float = 0.0
    sigma: float = 0.0
    half_width: float = 0.0
    low: float = -math.inf
    high: float = math.inf
    values: tuple[float, ...] = ()

    def deviation(self, u: float) -> float:
        """d for a uniform number u in (0, 1), by the inverse distribution function."""

        if self.distribution == "normal":
            return float(self.mean + self.sigma * ndtri(u))
        if self.distribution == "uniform":
            return float(self.mean + self.half_width * (2.0 * u - 1.0))
        if self.distribution == "truncated_normal":
            a, b = ndtr((self.low - self.mean) / self.sigma), ndtr((self.high - self.mean) / self.sigma)
            return float(min(max(self.mean + self.sigma * ndtri(a + u * (b - a)), self.low), self.high))
        return float(self.values[min(int(u * len(self.values)), len(self.values) - 1)])

    def factor(self, u: float, nominal: float) -> float:
        """The unit's value over the nominal one, x / x_nom."""
        d = self.deviation(u)
        return 1.0 + d if self.relative else (nominal + d) / nominal


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file. Paths are resolved against the sweep file's folder."""

    source: Path
    hardware: Path
    samples: int
    seed: int
    mode: str
    scenarios: tuple[str, ...]
    scenario_files: dict[str, Path | None]  # None: the scenario is an inline table
    scenario_tables: dict[str, dict[str, Any]]  # the scenario documents as loaded (read-only by convention)
    tolerances: tuple[Tolerance, ...]
    temperature: tuple[float, float]
    copper_coefficient: float
    mu: tuple[float, float]  # default: the hardware's [mu_min, mu_max]
    spec: dict[str, float]
    variant: str = "asmc_dob"
    calibrated: tuple[str, ...] = field(default=())  # per_unit: the tolerances the end of line measures
    nominal: dict[str, float] = field(default_factory=dict)  # SI values of the hardware keys, by qualified key
    audit: bool = True  # per_unit: each unit's generation passes the audit gate of seca generate
    measurement_error: dict[str, float] = field(default_factory=dict)  # per_unit: relative sigma by tolerance
    #: the nominal hardware file's text, read once by :func:`load_sweep`: the spec is pickled to the workers, which
    #: never open the user's files (a remote cluster need not share them); "" only for a hand-built spec
    hardware_text: str = ""
    #: ``--allow-implausible`` when the file was loaded: the workers apply the same plausibility rule
    allow_implausible: bool = False
    #: ``[sensitivity]``: the base sample count N of a Saltelli design (Sobol indices), as ``--sobol N``; None: none
    sobol: int | None = None
    #: the engagement objective: "paper" (the paper's law) or "torque" (the torque layer, on a [driveline])
    objective: str = "paper"
    #: ``[wear]``: the kiss point's wear over life (mm, uniform); None: no wear column (the scenario's own)
    wear: tuple[float, float] | None = None

    @property
    def driveline(self) -> bool:
        """Whether the engagement scenario has a ``[driveline]`` (its metrics are the clutch engineer's)."""
        return "driveline" in self.scenario_tables.get("engagement", {})

    def parameter_names(self) -> tuple[str, ...]:
        """The drawn columns in their fixed order: each tolerance's factor x / x_nom (the order of
        :data:`TOLERANCES`), then ``temperature_c`` and ``mu``, then (per_unit) each measurement's factor
        x_measured / x as ``<name>_measurement``."""
        listed = {t.name for t in self.tolerances}
        return (*(name for name in TOLERANCES if name in listed), *CONDITIONS,
                *(f"{name}_measurement" for name in TOLERANCES if name in self.measurement_error),
                *((WEAR,) if self.wear is not None else ()))

    def tolerance(self, name: str) -> Tolerance | None:
        return next((t for t in self.tolerances if t.name == name), None)


def _refuse(source: str, key: str, rule: str, detail: str) -> SweepError:
    return SweepError(f"{source}: {key}", rule, detail)


def _number(source: str, key: str, value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) \
            or not low <= value <= high:
        raise _refuse(source, key, f"a finite number in [{low:g}, {high:g}]", f"got {show(repr(value))[:60]}")
    return float(value)


def _integer(source: str, key: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise _refuse(source, key, f"an integer in [{low}, {high}]", f"got {show(repr(value))[:60]}")
    return value


def _choice(source: str, key: str, value: Any, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise _refuse(source, key, f"one of {', '.join(options)}", f"got {show(repr(value))[:60]}")
    return value


def _table(source: str, key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise _refuse(source, key, "a table", f"got {type(value).__name__}")
    return value


def _known(source: str, prefix: str, table: dict[str, Any], known: set[str] | tuple[str, ...]) -> None:
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise _refuse(source, f"{prefix}{show(unknown[0])[:40]}", f"a key of {', '.join(sorted(known))}",
                      "unknown key")


def _tolerance(source: str, name: str, table: Any) -> Tolerance:
    key = f"tolerances.{name}"
    table = _table(source, key, table)
    _known(source, f"{key}.", table, ("distribution", "relative", "mean", "sigma", "half_width", "low", "high",
                                      "values"))
    distribution = _choice(source, f"{key}.distribution", table.get("distribution"), DISTRIBUTIONS)
    relative = table.get("relative", True)
    if not isinstance(relative, bool):
        raise _refuse(source, f"{key}.relative", "true or false", f"got {show(repr(relative))[:60]}")
    bound = MAX_RELATIVE if relative else math.inf
    needs = {"normal": ("sigma",), "uniform": ("half_width",), "truncated_normal": ("sigma", "low", "high"),
             "choice": ("values",)}[distribution]
    allowed = {*needs, "distribution", "relative", *(("mean",) if distribution != "choice" else ())}
    for extra in sorted(set(table) - allowed):
        raise _refuse(source, f"{key}.{extra}", f"the keys of a {distribution} tolerance: {', '.join(sorted(allowed))}",
                      "not used by this distribution")
    for missing in needs:
        if missing not in table:
            raise _refuse(source, f"{key}.{missing}", f"required for a {distribution} tolerance", "missing")
    values: dict[str, Any] = {"mean": _number(source, f"{key}.mean", table.get("mean", 0.0), -bound, bound)}
    for width in ("sigma", "half_width"):
        if width in table:
            values[width] = _number(source, f"{key}.{width}", table[width], 0.0, bound)
            if values[width] <= 0.0:
                raise _refuse(source, f"{key}.{width}", "> 0", "a zero width draws nothing; leave the key out")
    if distribution == "uniform" and relative and abs(values["mean"]) + values["half_width"] > bound:
        raise _refuse(source, key, f"|mean| + half_width <= {bound:g}", "the deviation could flip the sign")
    if distribution == "truncated_normal":
        values["low"] = _number(source, f"{key}.low", table["low"], -bound, bound)
        values["high"] = _number(source, f"{key}.high", table["high"], -bound, bound)
        if not values["low"] < values["mean"] < values["high"]:
            raise _refuse(source, f"{key}.low", "low < mean < high", f"got low {values['low']:g}, mean "
                                                                    f"{values['mean']:g}, high {values['high']:g}")
    if distribution == "choice":
        raw = table["values"]
        if not isinstance(raw, list) or not 2 <= len(raw) <= MAX_CHOICES:
            raise _refuse(source, f"{key}.values", f"a list of 2 to {MAX_CHOICES} numbers",
                          "one value draws nothing (shift the hardware file instead)" if isinstance(raw, list)
                          and len(raw) == 1 else "got something else")
        values["values"] = tuple(_number(source, f"{key}.values", v, -bound, bound) for v in raw)
        del values["mean"]
    return Tolerance(name, distribution, relative, **values)


def _range(source: str, key: str, table: Any, low: float, high: float, extra: tuple[str, ...] = ()
           ) -> tuple[float, float]:
    table = _table(source, key, table)
    _known(source, f"{key}.", table, ("low", "high", *extra))
    for bound in ("low", "high"):
        if bound not in table:
            raise _refuse(source, f"{key}.{bound}", "required", "missing")
    lower = _number(source, f"{key}.low", table["low"], low, high)
    upper = _number(source, f"{key}.high", table["high"], low, high)
    if lower > upper:
        raise _refuse(source, f"{key}.low", "low <= high", f"got low {lower:g} > high {upper:g}")
    return lower, upper


def _scenario(source: str, folder: Path, name: str, table: Any) -> tuple[Path | None, dict[str, Any]]:
    """A scenario: ``file = "x.toml"`` (relative to the sweep file) or inline tables; the example by default."""

    key = f"scenario.{name}"
    table = _table(source, key, {} if table is None else table)
    _known(source, f"{key}.", table, ("file", *SCENARIO_TABLES))
    if "file" in table and len(table) > 1:
        other = sorted(set(table) - {"file"})[0]
        raise _refuse(source, key, "a file or inline tables, not both", f"got file and {other}")
    if "file" in table or not table:
        raw = table.get("file", str(REPO_ROOT / "examples" / "scenarios" / f"{name}.toml"))
        if not isinstance(raw, str) or not raw or "\x00" in raw:
            raise _refuse(source, f"{key}.file", "a path (text)", f"got {show(repr(raw))[:60]}")
        path = folder / raw
        try:  # the reader of every input file: a regular file, its size, UTF-8 TOML, its nesting
            return path, load_scenario(path)
        except InputError as error:
            raise _refuse(source, f"{key}.file", f"a readable TOML scenario file, relative to the sweep file "
                          f"({error.rule})", f"{show(path.name)[:60]}: {show(error.detail)[:160]}") from None
    for sub in table:
        _table(source, f"{key}.{sub}", table[sub])
    if "trajectory" not in table:
        raise _refuse(source, f"{key}.trajectory", "required in an inline scenario", "missing")
    return None, table


def _read(path: Path) -> tuple[str, dict[str, Any]]:
    """The sweep file's document by the rules of every input file (:mod:`seca.files.inputs`)."""
    source = show(path.name)

    def refuse(rule: str, detail: str) -> SweepError:
        return SweepError(show(path) if rule in ("exists", "a regular file", "readable") else source, rule, detail)

    return source, read_toml(path, MAX_FILE_BYTES, refuse, "the sweep file")


def load_sweep(path: Path) -> SweepSpec:
    """Read and check a sweep file; raise :class:`SweepError` (one line: the field and the rule) on the first
    broken rule. Unknown keys are refused; sizes are limited (file, samples, list lengths)."""
    path = Path(path)
    source, document = _read(path)
    _known(source, "", document, TOP_KEYS)
    hardware = _hardware_path(source, path.parent, document.get("hardware"))
    for required in ("samples", "seed"):
        if required not in document:
            raise _refuse(source, required, "required", "missing")
    samples = _integer(source, "samples", document["samples"], 1, MAX_SAMPLES)
    seed = _integer(source, "seed", document["seed"], 0, 2**63 - 1)
    mode = _choice(source, "mode", document.get("mode", "shared"), MODES)
    variant = _choice(source, "variant", document.get("variant", "asmc_dob"), VARIANTS)
    objective = _choice(source, "objective", document.get("objective", "paper"), OBJECTIVES)
    scenarios = _scenario_names(source, document.get("scenarios", ["free_space"]))
    inline = _table(source, "scenario", document.get("scenario", {}))
    _known(source, "scenario.", inline, scenarios)
    loaded = {name: _scenario(source, path.parent, name, inline.get(name)) for name in scenarios}
    tolerance_table = _table(source, "tolerances", document.get("tolerances", {}))
    _known(source, "tolerances.", tolerance_table, tuple(TOLERANCES))
    tolerances = tuple(_tolerance(source, name, tolerance_table[name]) for name in TOLERANCES
                       if name in tolerance_table)
    temperature, copper = _temperature(source, document.get("temperature", {"low": 25.0, "high": 25.0}))
    hardware_text, nominal = _nominal(source, hardware)
    for name, (_, table) in loaded.items():
        _check_scenario(source, name, table, nominal)
    mu_range = nominal["clutch.mu_min"], nominal["clutch.mu_max"]
    mu = _range(source, "mu", document["mu"], *mu_range) if "mu" in document else mu_range
    wear = _range(source, "wear", document["wear"], *WEAR_RANGE) if "wear" in document else None
    if wear is not None and "engagement" not in scenarios:
        raise _refuse(source, "wear", "needs the engagement scenario in `scenarios`", "wear moves the kiss point")
    driveline = "driveline" in loaded.get("engagement", (None, {}))[1]
    if objective == "torque" and not driveline:
        raise _refuse(source, "objective", "\"torque\" needs a [driveline] in the engagement scenario",
                      "the torque layer reads the shaft speeds")
    spec = _spec_items(source, document.get("spec", {}), scenarios, driveline)
    calibrated, audit, measurement = _calibrated(source, document.get("per_unit"), mode, tolerances)
    sobol = _sensitivity(source, document.get("sensitivity", {}))
    return SweepSpec(path, hardware, samples, seed, mode, scenarios, {n: f for n, (f, _) in loaded.items()},
                     {n: t for n, (_, t) in loaded.items()}, tolerances, temperature, copper, mu, spec, variant,
                     calibrated, nominal, audit, measurement, hardware_text, ALLOW_IMPLAUSIBLE.get(), sobol,
                     objective, wear)


def _sensitivity(source: str, table: Any) -> int | None:
    """``[sensitivity]``: ``method = "rank"`` (the default: Spearman's rho of the Monte Carlo sweep only) or
    ``"sobol"`` with ``base_samples = N``, a power of 2 (a Saltelli design of N (parameters + 2) units, as
    ``--sobol N``, which overrides it). Returns N or None."""
    table = _table(source, "sensitivity", table)
    _known(source, "sensitivity.", table, ("method", "base_samples"))
    method = _choice(source, "sensitivity.method", table.get("method", "rank"), SENSITIVITY_METHODS)
    if method != "sobol":
        if "base_samples" in table:
            raise _refuse(source, "sensitivity.base_samples", 'only with method = "sobol"', "not used by rank")
        return None
    if "base_samples" not in table:
        raise _refuse(source, "sensitivity.base_samples", 'required with method = "sobol"', "missing")
    return sobol_base_samples(f"{source}: sensitivity.base_samples", table["base_samples"])


def sobol_base_samples(field_name: str, value: Any, error: type[InputError] = SweepError) -> int:
    """A Saltelli design's base sample count: a power of 2 in [2, MAX_SOBOL_BASE] (the rule of ``--sobol`` and of
    ``[sensitivity]``); refused as ``error`` (the sweep file's :class:`SweepError`, or the command line's)."""
    if isinstance(value, bool) or not isinstance(value, int) or not 2 <= value <= MAX_SOBOL_BASE \
            or value & (value - 1):
        raise error(field_name, f"a power of 2 from 2 to {MAX_SOBOL_BASE}", f"got {show(repr(value))[:60]}")
    return value




def _check_trajectory(source: str, name: str, trajectory: Any) -> None:
    """The ``[trajectory]`` a unit runs: known keys, the required ones, finite numbers >= 0, 0 < duration <=
    :data:`MAX_DURATION_S` (each sample costs the batch a step), and the phases inside it (a divisor stays > 0)."""
    key = f"scenario.{name}.trajectory"
    trajectory = _table(source, key, trajectory)
    required, optional = TRAJECTORY_KEYS[name]
    _known(source, f"{key}.", trajectory, (*required, *optional))
    for item in required:
        if item not in trajectory:
            raise _refuse(source, f"{key}.{item}", f"required in a {name} trajectory", "missing")
    values = {item: _number(source, f"{key}.{item}", value, 0.0, 1e9) for item, value in trajectory.items()}
    _number(source, f"{key}.duration", values["duration"], 1e-3, MAX_DURATION_S)
    if name == "free_space":
        if values["move_time"] <= 0.0 or values["move_start"] + values["move_time"] > values["duration"]:
            raise _refuse(source, f"{key}.move_time", "0 < move_time, move_start + move_time <= duration",
                          f"got move_start {values['move_start']:g}, move_time {values['move_time']:g}")
        if "stroke" not in values and "stroke_fraction" not in values:
            raise _refuse(source, f"{key}.stroke_fraction", "stroke or stroke_fraction required", "missing")
    elif not values["approach_end"] <= values["engage_start"] < values["duration"]:
        raise _refuse(source, f"{key}.engage_start", "approach_end <= engage_start < duration",
                      f"got {values['approach_end']:g}, {values['engage_start']:g}, {values['duration']:g}")


def _check_scenario(source: str, name: str, scenario: dict[str, Any], nominal: dict[str, float]) -> None:
    """What a sweep can check before any run: the mismatch keys and values, the ``[plant]`` effects (their keys
    and ranges, simulate.plant_effects) and no ``[fault]`` (a sweep simulates healthy units)."""

    key = f"scenario.{name}"
    if scenario.get("fault"):
        raise _refuse(source, f"{key}.fault", "no fault injection in a sweep", "a sweep simulates healthy units")
    _known(source, f"{key}.", scenario, SCENARIO_TABLES)
    if "driveline" in scenario:
        if name != "engagement":
            raise _refuse(source, f"{key}.driveline", "a [driveline] in the engagement scenario only",
                          "free space has no clutch torque")
        try:  # the simulator's rules for the table, refused as a field of the sweep file
            settings = driveline_settings(scenario["driveline"], f"{source}: {key}")
            check_integration(settings, nominal["controller.T_s"], source=f"{source}: {key}")
        except InputError as error:
            raise SweepError(error.key, error.rule, error.detail) from None
    mismatch = _table(source, f"{key}.mismatch", scenario.get("mismatch", {}))
    _known(source, f"{key}.mismatch.", mismatch, MISMATCH_KEYS)
    for factor, value in mismatch.items():
        number = _number(source, f"{key}.mismatch.{factor}", value, 0.0, MAX_HYSTERESIS if factor == "hysteresis"
                         else 100.0)
        if number <= 0.0 and factor in POSITIVE_FACTORS:
            raise _refuse(source, f"{key}.mismatch.{factor}", "> 0", "a physical parameter of the plant keeps its "
                                                                   "sign (0 divides by zero in (1)-(10))")
    params = SimpleNamespace(**{qualified.split(".")[1]: value for qualified, value in nominal.items()
                                if qualified.split(".")[0] in ("drive", "controller")},
                             R_m=nominal["motor.R_m"], k_p=nominal["plate.k_p"], gap=nominal["plate.gap"])
    try:
        plant_effects(params, scenario.get("plant", {}), f"{source}: {key}")
    except InputError as error:  # the simulator's rule for the [plant] table, refused as a field of the sweep file
        raise SweepError(error.key, error.rule, error.detail) from None
    _check_trajectory(source, name, scenario.get("trajectory"))


def _hardware_path(source: str, folder: Path, raw: Any) -> Path:
    if not isinstance(raw, str) or not raw or "\x00" in raw:
        raise _refuse(source, "hardware", "a path to the nominal hardware file (text)", f"got {show(repr(raw))[:60]}")
    hardware = folder / raw
    if not hardware.is_file():
        raise _refuse(source, "hardware", "an existing file, relative to the sweep file",
                      f"{show(hardware)[:160]} is not a file")
    return hardware


def _scenario_names(source: str, names: Any) -> tuple[str, ...]:
    if not isinstance(names, list) or not names or len(set(map(str, names))) != len(names):
        raise _refuse(source, "scenarios", f"a non-empty list of distinct names of {', '.join(SCENARIOS)}",
                      f"got {show(repr(names))[:60]}")
    return tuple(_choice(source, "scenarios", name, SCENARIOS) for name in names)


def _temperature(source: str, table: Any) -> tuple[tuple[float, float], float]:
    """The winding temperature range (deg C, uniform) and the copper coefficient alpha of R_m(T)."""
    table = _table(source, "temperature", table)
    _known(source, "temperature.", table, ("low", "high", "copper_coefficient"))
    temperature = _range(source, "temperature", {k: v for k, v in table.items() if k != "copper_coefficient"},
                         *TEMPERATURE_RANGE)
    return temperature, _number(source, "temperature.copper_coefficient", table.get("copper_coefficient", 0.0039),
                                0.0, 0.01)


def _spec_items(source: str, table: Any, scenarios: tuple[str, ...], driveline: bool) -> dict[str, float]:
    """The spec: upper bounds on metrics of the simulated scenarios (each item optional; the clutch engineer's
    items need a [driveline])."""
    table = _table(source, "spec", table)
    _known(source, "spec.", table, tuple(SPEC_ITEMS))
    spec = {}
    for item, value in table.items():
        spec[item] = _number(source, f"spec.{item}", value, 0.0, 1e6)
        if SPEC_ITEMS[item][0] not in scenarios:
            raise _refuse(source, f"spec.{item}", f"needs the {SPEC_ITEMS[item][0]} scenario in `scenarios`",
                          "its metric is not simulated")
        if item in DRIVELINE_SPEC_ITEMS and not driveline:
            raise _refuse(source, f"spec.{item}", "needs a [driveline] in the engagement scenario",
                          "without the shafts there is no slip, lock-up or clutch torque in slip")
    return spec


def _calibrated(source: str, table: Any, mode: str, tolerances: tuple[Tolerance, ...]
                ) -> tuple[tuple[str, ...], bool, dict[str, float]]:
    """per_unit: the tolerances the end of line measures (``per_unit.calibrated``; default: every one), whether
    each unit's generation runs the audit gate (``per_unit.audit``, default true, as seca generate) and the
    measurement errors (``[per_unit.measurement_error]``: a relative sigma per calibrated tolerance; none: the
    measured value is the true one)."""
    listed = tuple(t.name for t in tolerances)
    if table is None:
        return (listed if mode == "per_unit" else ()), True, {}
    table = _table(source, "per_unit", table)
    _known(source, "per_unit.", table, ("calibrated", "audit", "measurement_error"))
    if mode != "per_unit":
        raise _refuse(source, "per_unit", "only with mode = \"per_unit\"", "a shared controller calibrates nothing")
    names = table.get("calibrated", list(listed))
    if not isinstance(names, list) or not all(isinstance(n, str) and n in listed for n in names):
        raise _refuse(source, "per_unit.calibrated", f"a list of the file's tolerances ({', '.join(listed)})",
                      f"got {show(repr(names))[:60]}")
    calibrated = tuple(name for name in listed if name in names)
    audit = table.get("audit", True)
    if not isinstance(audit, bool):
        raise _refuse(source, "per_unit.audit", "true or false", f"got {show(repr(audit))[:60]}")
    errors = _table(source, "per_unit.measurement_error", table.get("measurement_error", {}))
    _known(source, "per_unit.measurement_error.", errors, calibrated)
    measurement = {name: _number(source, f"per_unit.measurement_error.{name}", errors[name], 0.0, 0.3)
                   for name in TOLERANCES if name in errors}
    return calibrated, audit, measurement


def _nominal(source: str, hardware: Path) -> tuple[str, dict[str, float]]:
    """The nominal hardware file's text and its values in SI units by qualified key (``plate.k_p``), the per-key
    conversion of :mod:`seca.hardware.file` without its gain defaults (which derive, and import SymPy)."""

    def refuse(rule: str, detail: str) -> HardwareError:
        return HardwareError(show(hardware.name), rule, detail)

    try:
        text = input_text(read_input(hardware, MAX_FILE_BYTES, refuse, "the hardware file"), refuse)
        document = parse_toml(text, refuse)
        return text, {spec.qualified_key: _to_si(spec, document[spec.section][spec.key])
                      if spec.default is None or spec.key in document.get(spec.section, {}) else spec.default
                      for spec in FIELDS}
    except HardwareError as error:
        raise _refuse(source, "hardware", "a valid hardware file", str(error)) from None
    except (KeyError, TypeError) as exc:
        raise _refuse(source, "hardware", "a valid hardware file (seca validate)",
                      f"{show(hardware.name)}: {show(type(exc).__name__)} {show(exc)[:60]}") from None


def uniform_numbers(seed: int, index: int) -> np.ndarray:
    """One uniform number in (0, 1) per draw slot (:data:`TOLERANCES`, then :data:`CONDITIONS`, then a
    measurement error per tolerance, then :data:`WEAR`) of unit ``index``: ``default_rng([seed, index])``,
    shifted by half a step (2^-54) off 0. Each slot is fixed: a unit's draw of one parameter does not depend on
    the others listed."""
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or index < 0:
        raise ValueError(f"index: a unit index is an integer >= 0, got {index!r}")
    generator = np.random.default_rng([int(seed), int(index)])
    return generator.random(2 * len(TOLERANCES) + len(CONDITIONS) + 1) + 2.0**-54


def uniform_ranges(spec: SweepSpec) -> dict[str, tuple[float, float]]:
    """The drawn columns uniform over a range: the temperature, mu and (with ``[wear]``) the wear."""
    return {"temperature_c": spec.temperature, "mu": spec.mu, **({WEAR: spec.wear} if spec.wear is not None else {})}


def draw_unit(spec: SweepSpec, index: int) -> dict[str, float]:
    """Unit ``index``'s drawn values, by :meth:`SweepSpec.parameter_names`: each tolerance's factor x / x_nom
    (of its first hardware key), ``temperature_c`` (deg C, uniform over the range), ``mu`` (uniform) and, per
    unit, each calibrated value's measurement factor 1 + e, e ~ N(0, sigma). They depend only on (seed, index)."""

    u = uniform_numbers(spec.seed, index)
    slots = {name: k for k, name in enumerate((*TOLERANCES, *CONDITIONS, *(f"{n}_measurement" for n in TOLERANCES),
                                               WEAR))}
    drawn: dict[str, float] = {}
    for tolerance in spec.tolerances:
        nominal = spec.nominal[TOLERANCES[tolerance.name][0][0]]
        drawn[tolerance.name] = tolerance.factor(float(u[slots[tolerance.name]]), nominal)
    for name, (low, high) in uniform_ranges(spec).items():
        drawn[name] = float(low + (high - low) * u[slots[name]]) if high > low else float(low)
    for name, sigma in spec.measurement_error.items():
        drawn[f"{name}_measurement"] = float(1.0 + sigma * ndtri(u[slots[f"{name}_measurement"]]))
    return {name: drawn[name] for name in spec.parameter_names()}
