"""A virtual rig (``seca identify rig``): every experiment of a plan run open-loop on seca's full-order plant.

The truth is a hardware file (the "true" actuator) and a stated scenario (:data:`RIG_EFFECTS`, :data:`RIG_HYSTERESIS`):
the plant of :mod:`seca.simulation.plant` (eqs (1)-(10), RK4 at T_s / 20, zero-order hold) through
:func:`seca.simulation.scenario.plant_parameters`, with the ``[plant]`` effects of the engagement scenario that
apply with the disks not slipping: a one-sample computation delay, 10-bit PWM, H-bridge dead time, the driver's
current limit, a winding that starts at 25 deg C and heats (R_m +0.39 %/K), gear backlash and efficiency, the
progressive disk pack with end stops, a kiss point 3 % beyond the file's gap; and a direction-dependent Coulomb
level of +-10 % (the "+/-" of (2)). The clutch does not slip (mu = 0: no self-energizing torque).

Per experiment the firmware is emulated: the plant starts at rest at the plan's start position (counts from the
open stop), and every sample the encoder is read (quantized to the true encoder's counts, 0 at the start), the
current and force are measured with stated Gaussian noise (:class:`RigNoise`), :func:`limits_ok` applies the
plan's abort limits (counts window, voltage bound, force bound when force is logged) and, at the first sample
outside, the voltage is 0 and the log ends there (``rig.json`` names it). Deterministic for a seed.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from seca.audit.rules import validate
from seca.derivation.defaults import load_hardware
from seca.errors import IdentificationError
from seca.files.inputs import read_input
from seca.files.output import write_folder
from seca.files.terminal import show
from seca.identification.drive import drive_table
from seca.identification.logs import MAX_LOG_BYTES, log_csv_text, log_parquet_bytes, read_csv_columns
from seca.identification.plan_file import MAX_PLAN_BYTES, PLAN_FILE, read_plan, seca_version
from seca.simulation.plant import Plant
from seca.simulation.scenario import plant_parameters

#: the [plant] effects of the rig (examples/scenarios/engagement.toml without the slipping clutch's mu(slip, T))
RIG_EFFECTS: dict[str, float] = {
    "delay": 1.0, "pwm_bits": 10, "pwm_frequency": 20000.0, "dead_time": 0.5e-6, "current_limit_fraction": 0.75,
    "copper_coefficient": 0.0039, "winding_temperature": 25.0, "ambient_temperature": 25.0,
    "winding_heat_capacity": 30.0, "winding_thermal_resistance": 3.0, "backlash_deg": 0.05,
    "gear_efficiency_forward": 0.9, "gear_efficiency_back": 0.8, "cushion_progression": 0.4,
    "cushion_calibration_force_fraction": 0.25, "end_stop_stiffness_factor": 10.0, "solid_compression_fraction": 1.0,
    "kiss_point_offset_fraction": 0.03,
}
#: the true direction-dependent part h of the Coulomb levels (1 +- h) of (2)
RIG_HYSTERESIS = 0.1


@dataclass(frozen=True)
class RigNoise:
    """What the rig measures besides the encoder, and the standard deviation of its Gaussian noise."""

    current_a: float = 0.02  # A, a shunt amplifier's noise
    force_n: float = 5.0  # N, a load cell's noise
    log_current: bool = True
    log_force: bool = True


def beta(values: dict[str, float]) -> float:
    """beta = 2 r_p tan(alpha), eq (8)."""
    return 2.0 * values["r_p"] * math.tan(values["alpha"])


def force_scale(values: dict[str, float]) -> float:
    """The force the actuator reaches at V_max with mu_min, as :func:`seca.simulation.scenario.force_limit`: the
    reduced model at rest (18), r(mu) theta_c = p V_max - phi_1, F_n = Phi(mu) theta_c (16b), with xi(mu) =
    beta - mu R_c (15b), k_b = xi k_p beta (15a), r = k_a k_b / (N_g^2 (k_a + k_b)) (19d), Phi = k_p beta k_a /
    (N_g (k_a + k_b)). The plant's cushion curve is calibrated at a fraction of it."""
    v = values
    b = beta(v)
    k_b = (b - v["mu_min"] * v["R_c"]) * v["k_p"] * b
    r = v["k_a"] * k_b / (v["N_g"] ** 2 * (v["k_a"] + k_b))
    Phi = v["k_p"] * b * v["k_a"] / (v["N_g"] * (v["k_a"] + k_b))
    phi1 = v["T_coulomb_m"] + v["T_coulomb_a"] / v["N_g"]
    return Phi * (v["k_t"] / v["R_m"] * v["V_max"] - phi1) / r


def rig_plant_parameters(values: dict[str, float], effects: dict[str, Any] | None = None,
                         hysteresis: float = RIG_HYSTERESIS) -> Any:
    """The plant of the truth ``values`` (a :class:`seca.hardware.file.Hardware`'s), disks not slipping (mu = 0)."""

    params = SimpleNamespace(**values, beta=beta(values))
    return plant_parameters(params, {"hysteresis": hysteresis}, mu=0.0,
                            effects=RIG_EFFECTS if effects is None else effects, source="rig",
                            force_scale=force_scale(values))


def limits_ok(limits: dict[str, Any], counts: int, voltage: float, force: float | None) -> bool:
    """The firmware's abort check (seca_exp_limits_ok of seca_experiments.c): counts inside the window, |u| within
    the bound, and a measured force (None: not measured) within the force bound where there is one."""
    if not limits["counts_min"] <= counts <= limits["counts_max"]:
        return False
    if not abs(voltage) <= limits["voltage_v"]:
        return False
    bound = limits.get("force_n")
    return force is None or bound is None or force <= bound


def _plan_voltages(plan_folder: Path, entry: dict[str, Any]) -> np.ndarray:
    path = plan_folder / entry["file"]
    if entry["file"] != f"{entry['name']}.csv":
        raise IdentificationError(f"{plan_folder / PLAN_FILE}: {entry['name']}.file", "<name>.csv",
                                  "the experiment's file is not named after it")
    data = read_input(path, MAX_LOG_BYTES, lambda rule, detail: IdentificationError(show(path), rule, detail),
                      "the plan's voltages", follow_symlinks=False)
    columns = read_csv_columns(path, data, ("time_s", "voltage_v"), (), max_rows=entry["samples"])
    voltage = columns["voltage_v"]
    if len(voltage) != entry["samples"]:
        raise IdentificationError(f"{path}", "the plan's samples", f"{len(voltage)} rows, plan.json says "
                                                                   f"{entry['samples']}")
    if np.any(np.abs(voltage) > entry["limits"]["voltage_v"]):
        raise IdentificationError(f"{path}: voltage_v", "within the experiment's voltage bound",
                                  "a voltage exceeds the bound of plan.json")
    return voltage


@dataclass(frozen=True)
class RigRun:
    """One experiment on the rig: the logged columns and the sample it aborted at (None: ran to the end)."""

    columns: dict[str, np.ndarray]
    aborted_at: int | None
    reason: str | None


def initial_state(entry: dict[str, Any], resolution: float, gear_ratio: float) -> np.ndarray:
    """The plant's state at an experiment's first sample (simulation/plant.py's STATE_NAMES): at rest at the
    plan's start position, ``start_counts_from_open_stop`` counts of the true encoder from the open stop, the
    gear train relaxed (theta_a = theta_m / N_g), no current; the winding temperature 0 means the plant's
    initial temperature."""
    start = entry["conditions"]["start_counts_from_open_stop"] * resolution
    return np.array([0.0, start, 0.0, start / gear_ratio, 0.0, 0.0])


def run_experiment(plant_values: Any, entry: dict[str, Any], voltage: np.ndarray, resolution: float,
                   noise: RigNoise, rng: np.random.Generator) -> RigRun:
    """One experiment open-loop on the plant, with the firmware's abort check every sample."""

    state = initial_state(entry, resolution, plant_values.values["N_g"])
    start = state[1]
    plant = Plant(plant_values, state=state)
    limits = entry["limits"]
    n = len(voltage)
    log = {"time_s": np.arange(n) * plant_values.sample_time, "voltage_v": np.zeros(n),
           "encoder_counts": np.zeros(n, dtype=np.int64)}
    if noise.log_current:
        log["current_a"] = np.zeros(n)
    if noise.log_force:
        log["force_n"] = np.zeros(n)
    aborted, reason = None, None
    for k in range(n):
        if not np.all(np.isfinite(plant.state)):
            raise IdentificationError(f"rig: {entry['name']}", "a finite plant state",
                                      f"the plant diverged at sample {k} (a true hardware file outside the "
                                      f"rules seca validate checks?)")
        counts = math.floor((plant.theta_m - start) / resolution + 0.5)
        log["encoder_counts"][k] = counts
        force = None
        if noise.log_current:
            log["current_a"][k] = plant.state[0] + noise.current_a * rng.standard_normal()
        if noise.log_force:
            force = plant.normal_force + noise.force_n * rng.standard_normal()
            log["force_n"][k] = force
        u = float(voltage[k])
        if not limits_ok(limits, counts, u, force):
            aborted = k
            reason = "counts outside the window" if not limits["counts_min"] <= counts <= limits["counts_max"] \
                else "force above its bound"
            log["voltage_v"][k] = 0.0
            break
        log["voltage_v"][k] = u
        plant.advance(u)
    end = n if aborted is None else aborted + 1
    return RigRun({name: values[:end] for name, values in log.items()}, aborted, reason)


def run_rig(plan_folder: Path, true_hardware: Path, out_folder: Path, seed: int = 0, noise: RigNoise | None = None,
            effects: dict[str, Any] | None = None, hysteresis: float = RIG_HYSTERESIS, log_format: str = "csv",
            force: bool = False) -> dict[str, RigRun]:
    """Run every experiment of the plan folder on the plant of ``true_hardware`` and write the log folder
    ``out_folder`` (plan.json copied, one log per experiment, rig.json: the truth's file, seed, noise, scenario,
    aborts) by the output-folder rule. Returns the runs by experiment name."""

    if log_format not in ("csv", "parquet"):
        raise IdentificationError("--format", "csv or parquet", f"got {log_format!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise IdentificationError("--seed", "an integer in [0, 2^63)", f"got {seed!r}")
    noise = RigNoise() if noise is None else noise
    plan_folder = Path(plan_folder)
    if Path(out_folder).resolve() == plan_folder.resolve():

        raise IdentificationError(show(out_folder), "a folder other than the plan's",
                                  "the logs would replace the plan folder; give another --out")
    plan = read_plan(plan_folder)
    truth = load_hardware(true_hardware)

    validate(truth).raise_for_failures()  # the plant of a file outside the rules may not integrate
    plant_values = rig_plant_parameters(truth.values, effects, hysteresis)
    if abs(plant_values.sample_time - plan["sample_time_s"]) > 1e-12 * plan["sample_time_s"]:
        raise IdentificationError(f"{truth.source_name}: controller.T_s", "the plan's sample time",
                                  f"the true hardware samples at {plant_values.sample_time:g} s, the plan at "
                                  f"{plan['sample_time_s']:g} s")
    resolution = truth["encoder_resolution"]
    runs: dict[str, RigRun] = {}
    for index, entry in enumerate(plan["experiments"]):
        voltage = _plan_voltages(plan_folder, entry)
        rng = np.random.default_rng([seed, index])
        runs[entry["name"]] = run_experiment(plant_values, entry, voltage, resolution, noise, rng)
    files = {PLAN_FILE: read_input(plan_folder / PLAN_FILE, MAX_PLAN_BYTES, lambda rule, detail: IdentificationError(
        show(plan_folder / PLAN_FILE), rule, detail), "plan.json", follow_symlinks=False)}
    for name, run in runs.items():
        if log_format == "csv":
            files[f"{name}.csv"] = log_csv_text(run.columns).encode("utf-8")
        else:
            files[f"{name}.parquet"] = log_parquet_bytes(run.columns)
    files["rig.json"] = _rig_document(truth, seed, noise, plant_values, effects, hysteresis, runs)
    drive = drive_table(RIG_EFFECTS if effects is None else effects, plant_values.values["i_max"])
    if drive:
        files["drive.toml"] = drive.encode("utf-8")
    files["manifest.json"] = _manifest(files)
    write_folder(out_folder, files, force=force)
    return runs


def _rig_document(truth: Any, seed: int, noise: RigNoise, plant_values: Any, effects: dict[str, Any] | None,
                  hysteresis: float, runs: dict[str, RigRun]) -> bytes:
    document = {
        "format": "seca-identify-rig", "truth": {"name": truth.source_name, "sha256": truth.source_sha256},
        "seed": seed, "noise": asdict(noise), "effects": RIG_EFFECTS if effects is None else effects,
        "hysteresis": hysteresis, "mu": 0.0, "substeps": plant_values.substeps,
        "aborted": {name: {"sample": run.aborted_at, "reason": run.reason} for name, run in runs.items()
                    if run.aborted_at is not None},
    }
    return (json.dumps(document, indent=2, sort_keys=True) + "\n").encode("utf-8")


def _manifest(files: dict[str, bytes]) -> bytes:
    manifest = {"generator": "seca", "generator_version": seca_version(), "kind": "identify-rig-logs",
                "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())}}
    return (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")


