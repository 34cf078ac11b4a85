"""A sweep's unit as files: its hardware TOML (the nominal text, or with its calibrated tolerances at their
measured values) and its scenario documents (the uncalibrated tolerances as ``[mismatch]`` factors of (1)-(10),
the kiss point, the soak temperature, the drawn true mu), from the unit's draw
(:func:`~seca.simulation.sweep.file.draw_unit`); ``seca simulate --hardware FILE --scenario FILE`` reruns a unit
alone. A unit whose draw flips a parameter's sign is not physical (:func:`physical`)."""

from __future__ import annotations

import copy
import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from seca.errors import ScenarioError
from seca.hardware.fields import implausible_allowed
from seca.simulation.backends import Backend
from seca.simulation.scenario import plant_settings
from seca.simulation.sweep.file import TOLERANCES, WEAR, SweepSpec, draw_unit

#: tolerance -> the scenario's ``[mismatch]`` factor that applies it to the plant when the controller does not
#: know it (every tolerance in "shared" mode; the uncalibrated ones in "per_unit"); ``gap`` is the kiss point,
#: ``[plant].kiss_point_offset_fraction``
MISMATCH_FACTORS = {"k_p": "k_p_factor", "k_a": "k_a_factor", "R_m": "R_m_factor", "k_t": "k_t_factor",
                    "L_m": "L_m_factor", "J_m": "J_m_factor", "J_a": "J_a_factor",
                    "friction_m": "motor_friction_factor", "friction_a": "plate_friction_factor",
                    "viscous": "viscous_factor"}


def unit_scenario(spec: SweepSpec, name: str, drawn: dict[str, float], index: int | None = None) -> dict[str, Any]:
    """The unit's scenario document: the sweep's scenario with the unit's uncalibrated tolerances as
    ``[mismatch]`` factors (times the scenario's own), its kiss point in ``[plant]``, the winding soaked at the
    drawn temperature (winding and ambient, R_m(T) = R_m (1 + alpha (T - 25 C))) and, in engagement, the drawn
    true mu as ``[truth]``, the drawn wear (``[wear]``) as ``kiss_point_wear_mm`` and, given the unit's ``index``,
    its own sensor noise seed (:func:`unit_sensor_seed`; a Sobol design point keeps the scenario's)."""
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
        if WEAR in drawn:  # the kiss point's wear over life, in place of the scenario's own
            plant["kiss_point_wear_mm"] = drawn[WEAR]
        if "driveline" in scenario and index is not None:  # each unit its own sensor noise: (seed, index) only
            scenario["driveline"]["sensor_seed"] = unit_sensor_seed(spec.seed, index,
                                                                    scenario["driveline"].get("sensor_seed", 0))
    return scenario


def unit_sensor_seed(seed: int, index: int, scenario_seed: float) -> int:
    """The sensor noise seed of unit ``index``: drawn from (the sweep's seed, the index, the scenario's seed), in
    [0, 2^31), so that units do not share one noise sequence."""
    return int(np.random.SeedSequence([int(seed), int(index), int(scenario_seed)]).generate_state(1)[0] % 2**31)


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
    return unit_hardware_text(spec, drawn), {name: unit_scenario(spec, name, drawn, index)
                                             for name in spec.scenarios}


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


def physical(spec: SweepSpec, drawn: dict[str, float], scenarios: dict[str, dict[str, Any]] | None = None) -> bool:
    """Whether the unit is a part that can exist and be simulated: every drawn tolerance keeps its parameter's
    sign, x / x_nom > 0, and the unit's scenarios (``scenarios``, from :func:`unit_scenario`) keep every ``[plant]``
    value in its range (:func:`~seca.simulation.scenario.plant_settings`: a kiss point drawn past +-50 % of the free
    stroke, a soak temperature outside the winding's range). An absolute deviation, or a normal one far in its
    tail, can cross either bound: such a unit is refused (NaN metrics, it fails) rather than simulated, and never
    fails its chunk."""
    if not all(drawn[t.name] > 0.0 and math.isfinite(drawn[t.name]) for t in spec.tolerances):
        return False
    try:
        for document in (scenarios or {}).values():
            plant_settings(document.get("plant", {}))
    except ScenarioError:
        return False
    return True
