"""A scenario file of ``seca simulate`` (``examples/scenarios/*.toml``), read and checked, and the true plant it
describes.

The tables: ``[trajectory]`` (the free-space move, :func:`move_height`; the engagement's force target,
:func:`force_target`, reachable by the actuator at V_max, :func:`force_limit` through (16) and (18)),
``[mismatch]`` (factors on the hardware's values: the true plant (1)-(10) differs from the controller's model,
:func:`plant_parameters`), ``[plant]`` (the effects the controller's model does not have, :data:`PLANT_KEYS`,
:func:`plant_effects`, the clutch's mu(slip, T), :func:`clutch_settings`), ``[truth]`` (the true mu,
:func:`true_friction_coefficients`), ``[disturbance]`` (read by the loop) and ``[fault]``
(:mod:`seca.simulation.faults`). Every refusal is one line naming the key and its rule.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from seca.errors import ScenarioError
from seca.files.inputs import read_toml
from seca.files.terminal import show
from seca.simulation.backends import Backend
from seca.simulation.plant import PlantParameters

#: the largest scenario file read (the shipped ones are under 4 KiB)
MAX_SCENARIO_BYTES = 64 * 1024


#: a scenario's tables (docs/simulation.md); `seca sweep` takes all but ``driveline``
SCENARIO_TABLES = ("trajectory", "mismatch", "disturbance", "plant", "truth", "fault", "tuning", "driveline")
#: a scenario's ``[trajectory]`` keys (references.free_space_reference, experiments.simulate_engagement): the
#: required ones, and the optional ones; every value a finite number >= 0
TRAJECTORY_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "free_space": (("duration", "move_start", "move_time"),
                   ("stroke", "stroke_fraction", "sine_amplitude_fraction", "sine_frequency", "sine_start",
                    "sine_fade_in")),
    "engagement": (("duration", "approach_end", "slip_ready_fraction", "engage_start", "force_frequency",
                    "reference_bandwidth"),
                   ("slip_ready_dither", "dither_frequency", "force", "force_variation", "force_fraction",
                    "force_variation_fraction")),
}
#: the longest scenario integrated (s): the engagement example runs 9 s, a sample costs a step (and memory)
MAX_DURATION_S = 60.0
#: the ``[mismatch]`` keys of a scenario (:func:`plant_parameters`): others are refused (a typo would be ignored)
MISMATCH_KEYS = ("coulomb_factor", "static_factor", "hysteresis", "J_m_factor", "R_m_factor", "viscous_factor",
                 "motor_friction_factor", "plate_friction_factor", "k_t_factor", "L_m_factor", "k_a_factor",
                 "J_a_factor", "k_p_factor")
#: the mismatch factors of a physical parameter that must stay > 0 (the others scale a friction level, 0 is none)
POSITIVE_FACTORS = ("R_m_factor", "J_m_factor", "k_t_factor", "L_m_factor", "k_a_factor", "J_a_factor", "k_p_factor")
#: the direction-dependent Coulomb level +-h of (2) keeps the friction's sign
MAX_HYSTERESIS = 0.9


def _finite(source: str, key: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value)
                                                                              and low <= value <= high):
        raise ScenarioError(f"{source}: {key}", f"a finite number in [{low:g}, {high:g}]",
                            f"got {show(repr(value))[:40]}")
    return float(value)


def _known_table(source: str, key: str, value: Any, known: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{source}: {key}", "a table", f"got {show(repr(value))[:40]}")
    for name in value:
        if name not in known:
            raise ScenarioError(f"{source}: {key}.{show(name)[:40]}", f"a key of {', '.join(known)}", "unknown key")
    return value


def check_scenario(document: dict[str, Any], experiment: str, source: str = "scenario") -> None:
    """What `seca simulate` checks of a scenario before any run (one :class:`ScenarioError` naming the key): its
    tables known and tables; the trajectory's keys for ``experiment`` ("free_space" or "engagement"), each a finite
    number >= 0, the duration at most :data:`MAX_DURATION_S`, the phases in order; the mismatch factors finite in
    [0, 100] (``hysteresis`` at most 0.9, a physical parameter's > 0); the disturbance's numbers finite."""
    _known_table(source, "scenario", document, SCENARIO_TABLES)
    trajectory = _known_table(source, "trajectory", document.get("trajectory"), tuple(
        name for part in TRAJECTORY_KEYS[experiment] for name in part))
    required = TRAJECTORY_KEYS[experiment][0]
    for item in required:
        if item not in trajectory:
            raise ScenarioError(f"{source}: trajectory.{item}", f"required in a {experiment} trajectory", "missing")
    values = {item: _finite(source, f"trajectory.{item}", value, 0.0, 1e9) for item, value in trajectory.items()}
    _finite(source, "trajectory.duration", values["duration"], 1e-3, MAX_DURATION_S)
    if experiment == "free_space":
        if values["move_time"] <= 0.0 or values["move_start"] + values["move_time"] > values["duration"]:
            raise ScenarioError(f"{source}: trajectory.move_time", "0 < move_time, move_start + move_time <= duration",
                                f"got move_start {values['move_start']:g}, move_time {values['move_time']:g}")
    elif not values["approach_end"] <= values["engage_start"] < values["duration"]:
        raise ScenarioError(f"{source}: trajectory.engage_start", "approach_end <= engage_start < duration",
                            f"got {values['approach_end']:g}, {values['engage_start']:g}, {values['duration']:g}")
    mismatch = _known_table(source, "mismatch", document.get("mismatch", {}), MISMATCH_KEYS)
    for factor, value in mismatch.items():
        number = _finite(source, f"mismatch.{factor}", value, 0.0, MAX_HYSTERESIS if factor == "hysteresis" else 100.0)
        if number <= 0.0 and factor in POSITIVE_FACTORS:
            raise ScenarioError(f"{source}: mismatch.{factor}", "> 0", "a physical parameter keeps its sign")
    disturbance = _known_table(source, "disturbance", document.get("disturbance", {}), ("torque", "start"))
    for name, value in disturbance.items():
        _finite(source, f"disturbance.{name}", value, -1e6 if name == "torque" else 0.0, 1e6)


def load_scenario(path: Path, experiment: str | None = None) -> dict[str, Any]:
    """The scenario file's document, read by the rules of every input file (:mod:`seca.files.inputs`: a regular
    file, at most :data:`MAX_SCENARIO_BYTES`, UTF-8 TOML nested at most 32 deep), and with ``experiment``
    ("free_space", "engagement") its contents checked (:func:`check_scenario`); one line otherwise."""

    def refuse(rule: str, detail: str) -> ScenarioError:
        return ScenarioError(show(path), rule, detail)

    document = read_toml(path, MAX_SCENARIO_BYTES, refuse, "the scenario file")
    if experiment is not None:
        check_scenario(document, experiment, show(Path(path).name))
    return document


def plant_parameters(params: object, mismatch: dict[str, float], mu: float, substeps: int = 20,
                     effects: dict[str, Any] | None = None, source: str = "scenario",
                     force_scale: float | None = None) -> PlantParameters:
    """The true plant: the hardware's values with the scenario's mismatch and its ``[plant]`` effects applied
    (:func:`plant_effects`; none when ``effects`` is None or empty: the paper's model (1)-(10)). The mismatch
    factors (each 1 when absent): ``coulomb_factor`` (both bodies), ``static_factor`` (plate static over Coulomb),
    ``viscous_factor``, ``R_m_factor``, ``J_m_factor``, ``hysteresis``, and per production tolerance (`seca sweep`)
    ``motor_friction_factor``, ``plate_friction_factor``, ``k_t_factor`` (k_t and k_m), ``L_m_factor``,
    ``k_a_factor``, ``J_a_factor``, ``k_p_factor``. ``force_scale``
    (N) is the force the cushion curve's calibration point is a fraction of (:func:`force_limit` at mu_min)."""
    p = params
    coulomb = mismatch.get("coulomb_factor", 1.0)
    # per body (a production tolerance, seca sweep): the motor's and the plate's friction levels apart
    coulomb_m, coulomb_a = (coulomb * mismatch.get(f"{body}_friction_factor", 1.0) for body in ("motor", "plate"))
    static_over_coulomb = mismatch.get("static_factor", p.T_static_m / max(p.T_coulomb_m, 1e-12))
    viscous = mismatch.get("viscous_factor", 1.0)
    electric = mismatch.get("k_t_factor", 1.0)  # torque and back-EMF constant together (k_t = k_m in SI)
    values = {
        "R_m": p.R_m * mismatch.get("R_m_factor", 1.0), "L_m": p.L_m * mismatch.get("L_m_factor", 1.0),
        "k_m": p.k_m * electric, "k_t": p.k_t * electric, "J_m": p.J_m * mismatch.get("J_m_factor", 1.0),
        "T_coulomb_m": p.T_coulomb_m * coulomb_m, "T_static_m": max(p.T_static_m, p.T_coulomb_m) * coulomb_m,
        "b_viscous_m": p.b_viscous_m * viscous, "N_g": p.N_g, "k_a": p.k_a * mismatch.get("k_a_factor", 1.0),
        "J_a": p.J_a * mismatch.get("J_a_factor", 1.0),
        "T_coulomb_a": p.T_coulomb_a * coulomb_a, "T_static_a": p.T_coulomb_a * coulomb_a * static_over_coulomb,
        "b_viscous_a": p.b_viscous_a * viscous, "beta": p.beta, "k_p": p.k_p * mismatch.get("k_p_factor", 1.0),
        "gap": p.gap, "R_c": p.R_c, "mu": mu,
        "hysteresis": mismatch.get("hysteresis", 0.0), "d_torque": 0.0,
    }
    values["omega_stick_m"] = stick_band(values["T_static_m"], values["J_m"], p.T_s)
    values["omega_stick_a"] = stick_band(values["T_static_a"], values["J_a"], p.T_s)
    options = plant_effects(p, effects or {}, source, force_scale)
    values.update(options.pop("values"))
    return PlantParameters(values, substeps, p.T_s, **options)


#: the scenario's ``[plant]`` keys: (lowest, highest) admissible value, and the value that switches the effect off
PLANT_KEYS: dict[str, tuple[float, float, float]] = {
    "delay": (0.0, 1.0, 0.0),  # of T_s: u_k applied from t_k + delay T_s
    "pwm_bits": (0.0, 16.0, 0.0),  # duty resolution (bits) of V_max; 0: a continuous voltage
    "pwm_frequency": (1.0, 1e6, 20e3),  # Hz
    "dead_time": (0.0, 1e-5, 0.0),  # s, per switching edge of each H-bridge leg
    "current_limit_fraction": (0.0, math.inf, math.inf),  # of the stall current V_max / R_m
    "copper_coefficient": (0.0, 0.01, 0.0),  # 1/K, R_m(T_w) = R_m (1 + alpha (T_w - 25 C))
    "winding_temperature": (-40.0, 180.0, 25.0),  # deg C at t = 0
    "ambient_temperature": (-40.0, 150.0, 25.0),  # deg C
    "winding_heat_capacity": (1e-3, 1e5, 30.0),  # J/K
    "winding_thermal_resistance": (1e-3, 1e3, 3.0),  # K/W, winding to ambient
    "backlash_deg": (0.0, 5.0, 0.0),  # full width of the dead band, plate-side angle
    "gear_efficiency_forward": (0.05, 1.0, 1.0),  # the motor drives the load
    "gear_efficiency_back": (0.05, 1.0, 1.0),  # the load drives the motor back
    "cushion_progression": (0.0, 0.95, 0.0),  # c of F_n = k_p d (1 - c + c d / d_c)
    "cushion_calibration_force_fraction": (1e-3, 10.0, 0.25),  # F(d_c) = k_p d_c, of the force scale
    "end_stop_stiffness_factor": (0.0, 1e3, 0.0),  # k_stop, of k_p
    "solid_compression_fraction": (1e-3, 10.0, 1.0),  # d_solid, of the free stroke
    "kiss_point_offset_fraction": (-0.5, 0.5, 0.0),  # the true free stroke is gap (1 + this)
    "kiss_point_wear_mm": (-5.0, 20.0, 0.0),  # and this much longer again (wear over life), mm
    "slip_speed_start": (0.0, 1e4, 0.0),  # rad/s at ENGAGE
    "slip_speed_end": (0.0, 1e4, 0.0),  # rad/s at the end of the run (linear in between)
    "slip_speed_reference": (0.0, 1e4, 0.0),  # rad/s where mu is the run's rated value
    "mu_slip_gradient": (-0.1, 0.1, 0.0),  # 1/(rad/s), relative
    "mu_temperature_gradient": (-0.1, 0.1, 0.0),  # 1/K, relative, around 25 C
    "clutch_heat_capacity": (1.0, 1e6, 500.0),  # J/K, the lining and plates (adiabatic over the run)
}


def ranged_settings(table: Any, keys: dict[str, tuple[float, float, float]], section: str, rules: tuple[str, str],
                    source: str = "scenario", also_known: tuple[str, ...] = ()) -> dict[str, float]:
    """A scenario table of numbers, ``keys`` giving each its (lowest, highest, default): the table's value of every
    key (the default when absent), each checked against its range; one :class:`ScenarioError` naming the key
    otherwise. ``rules``: the rule of a non-table and of an unknown key; ``also_known``: the keys the caller reads
    itself (skipped here, named among the known ones)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{source}: {section}", rules[0], f"got {show(repr(table))[:60]}")
    settings = {name: default for name, (_, _, default) in keys.items()}
    for name, value in table.items():
        if name in also_known:
            continue
        if name not in keys:  # an outside name, escaped and cut like every other one
            raise ScenarioError(f"{source}: {section}.{show(str(name))[:40]}", rules[1],
                                f"unknown key (known: {', '.join((*also_known, *keys))})")
        low, high, _ = keys[name]
        if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
            raise ScenarioError(f"{source}: {section}.{name}", f"a number in [{low:g}, {high:g}]",
                                f"got {show(repr(value))[:60]}")
        settings[name] = float(value)
    return settings


def plant_settings(effects: Any, source: str = "scenario") -> dict[str, float]:
    """The ``[plant]`` table's value of every key of :data:`PLANT_KEYS` (the off value when absent), each checked
    against its range (:func:`ranged_settings`)."""
    return ranged_settings(effects, PLANT_KEYS, "plant", ("a table of plant effects", "a known plant effect"), source)


def plant_effects(params: object, effects: dict[str, Any], source: str = "scenario",
                  force_scale: float | None = None) -> dict[str, Any]:
    """The ``[plant]`` table as plant values and loop options, each checked (one line naming the key). The cushion
    curve's secant is the file's k_p at the force ``cushion_calibration_force_fraction`` x ``force_scale`` (the
    force the actuator reaches at V_max with mu_min; k_p gap, the linear force of one free stroke, if None)."""
    settings = plant_settings(effects, source)
    p = params
    stall = p.V_max / p.R_m
    values = {
        "V_deadtime": 2.0 * settings["dead_time"] * settings["pwm_frequency"] * p.V_max,
        "i_deadtime": 0.01 * stall, "i_max": settings["current_limit_fraction"] * stall,
        "tau_current": p.T_s / 10, "alpha_cu": settings["copper_coefficient"], "T_ref": 25.0,
        "T_ambient": settings["ambient_temperature"], "C_winding": settings["winding_heat_capacity"],
        "R_thermal": settings["winding_thermal_resistance"],
        "backlash": math.radians(settings["backlash_deg"]),
        "gear_forward_loss": 1.0 / settings["gear_efficiency_forward"] - 1.0,
        "gear_back_loss": 1.0 - settings["gear_efficiency_back"],
        "cushion_progression": settings["cushion_progression"],
        "cushion_compression": settings["cushion_calibration_force_fraction"]
        * (p.k_p * p.gap if force_scale is None else force_scale) / p.k_p,
        "k_stop": settings["end_stop_stiffness_factor"] * p.k_p,
        "solid_compression": settings["solid_compression_fraction"] * p.gap,
        "gap": p.gap * (1.0 + settings["kiss_point_offset_fraction"]) + 1e-3 * settings["kiss_point_wear_mm"],
    }
    if math.isinf(values["i_max"]):
        values["i_max"] = math.inf
    return {"values": values, "delay_fraction": settings["delay"],
            "pwm_levels": int(2 ** round(settings["pwm_bits"])) if settings["pwm_bits"] else 0, "V_bus": p.V_max,
            "initial_temperature": settings["winding_temperature"]}


def clutch_settings(effects: dict[str, Any]) -> dict[str, float]:
    """The slip-speed profile and the mu(slip, T) law of the ``[plant]`` table (zero effect when absent), and
    ``lining_start``: the lining's temperature at t = 0, the ambient's (deg C; a cold start, a hot clutch)."""
    settings = {name: float(effects.get(name, PLANT_KEYS[name][2])) for name in
                ("slip_speed_start", "slip_speed_end", "slip_speed_reference", "mu_slip_gradient",
                 "mu_temperature_gradient", "clutch_heat_capacity")}
    settings["lining_start"] = float(effects.get("ambient_temperature", PLANT_KEYS["ambient_temperature"][2]))
    return settings


#: the Karnopp band is the speed change static friction gives in T_s / STICK_BAND_DIVISIONS (twice it)
STICK_BAND_DIVISIONS = 160


def stick_band(static_torque: float, inertia: float, sample_time: float) -> float:
    """Half-width (rad/s) of the Karnopp stick band, 2 T_static (T_s / 160) / J: a model parameter, narrow enough
    that the results no longer depend on it. Measured on the compact file (free space, stroke rms / max): a band
    from T_s / 20 gave 0.0140 / 0.0216 mm for SMC, from T_s / 160 0.0136 / 0.0187, from T_s / 640 (with 160
    integration steps) 0.0136 / 0.0186; 20 integration steps per sample suffice at T_s / 160 (0.0136 / 0.0187
    with 40). A wider band makes the plant stick while it still moves: the earlier band, half an encoder count
    per sample, made the compact motor stick at the speeds its engagement runs at."""
    return 2.0 * static_torque * (sample_time / STICK_BAND_DIVISIONS) / inertia


def move_height(params: object, trajectory: dict[str, float], source: str = "scenario") -> float:
    """The move's motor angle (rad): ``stroke`` (m of plate stroke, e.g. the paper's 3e-3) or ``stroke_fraction``
    of the free stroke ``gap``. A free-space move must stay short of contact (the gap), sine included."""
    p = params
    if "stroke" in trajectory and "stroke_fraction" in trajectory:
        raise ScenarioError(f"{source}: trajectory", "one of stroke, stroke_fraction",
                            "give the move either in m or as a fraction of the free stroke, not both")
    key = "stroke" if "stroke" in trajectory else "stroke_fraction"
    if key == "stroke":
        height = trajectory["stroke"] * p.N_g / p.beta
    else:
        height = trajectory.get("stroke_fraction", 0.75) * p.theta_m_contact
    top = height + abs(trajectory.get("sine_amplitude_fraction", 0.0)) * p.theta_m_contact
    if not (height > 0.0 and top < p.theta_m_contact):
        raise ScenarioError(f"{source}: trajectory.{key}", "0 < move, and move + sine amplitude < the free stroke",
                            f"the move reaches {1e3 * p.beta * top / p.N_g:.3g} mm of stroke; this hardware's free "
                            f"stroke is {1e3 * p.beta * p.theta_m_contact / p.N_g:.3g} mm (a longer move would "
                            f"enter contact)")
    return float(height)


def true_friction_coefficients(params: object, truth: dict[str, Any], source: str) -> list[float]:
    """The true mu values of an engagement scenario: ``truth.mu`` (absolute) or ``truth.mu_fraction`` (fractions
    of the hardware's [mu_min, mu_max], so one scenario fits any hardware); mu_0 if neither is given."""
    p = params
    if "mu" in truth and "mu_fraction" in truth:
        raise ScenarioError(f"{source}: truth", "one of mu, mu_fraction", "give the true mu either absolute or as "
                                                                        "fractions of the range, not both")
    if "mu_fraction" in truth:
        fractions = _numbers(truth["mu_fraction"], f"{source}: truth.mu_fraction")
        for fraction in fractions:
            if not 0.0 <= fraction <= 1.0:
                raise ScenarioError(f"{source}: truth.mu_fraction", "0 <= fraction <= 1",
                                    f"{fraction} is not a fraction of the range [mu_min, mu_max]")
        return [round(p.mu_min + fraction * (p.mu_max - p.mu_min), 6) for fraction in fractions]
    mus = _numbers(truth.get("mu", [p.mu_0]), f"{source}: truth.mu")
    for mu in mus:
        if not p.mu_min <= mu <= p.mu_max:
            raise ScenarioError(f"{source}: truth.mu", "mu_min <= mu <= mu_max",
                                f"true mu {mu} is outside this hardware's range [{p.mu_min}, {p.mu_max}]")
    return mus


def _numbers(value: Any, field: str) -> list[float]:
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
                             for v in values):
        raise ScenarioError(field, "a finite number or a non-empty list of them", f"got {value!r}")
    return [float(v) for v in values]


def force_limit(backend: Backend, mu: float) -> float:
    """The largest normal force the actuator can push to at V_max with true mu, from the reduced model at rest
    (18) with the Coulomb friction phi_1 opposing: r(mu) theta_c = p V_max - phi_1, F_n = Phi(mu) theta_c (16)."""
    p, module = backend.params, backend.module
    theta_c = (p.p_gain * p.V_max - p.phi1_0) / float(module.reaction_stiffness(mu))
    return float(module.normal_force_gain(mu)) * theta_c


def force_target(backend: Backend, trajectory: dict[str, Any], mu: float,
                 source: str = "scenario") -> tuple[float, float]:
    """Mean desired normal force and the amplitude of its variation (N): ``force`` / ``force_variation`` in N, or
    ``force_fraction`` / ``force_variation_fraction`` of :func:`force_limit` at mu_min (the weakest clutch the
    hardware admits, so the target is the same for every true mu and reachable for each). Refused when the peak
    exceeds the limit at the true mu: such a run only measures saturation."""
    p = backend.params
    if "force_fraction" in trajectory:
        limit = force_limit(backend, p.mu_min)
        mean, variation = (limit * trajectory["force_fraction"],
                           limit * trajectory.get("force_variation_fraction", 0.0))
    else:
        mean, variation = trajectory["force"], trajectory.get("force_variation", 0.0)
    limit = force_limit(backend, mu)
    if mean - abs(variation) < 0.0:
        raise ScenarioError(f"{source}: trajectory.force", "force - |force_variation| >= 0",
                            f"the target dips to {mean - abs(variation):.0f} N: the disk pack cannot pull")
    if not 0.0 < mean + abs(variation) <= limit:
        raise ScenarioError(f"{source}: trajectory.force",
                            "0 < force + |force_variation| <= the force reachable at V_max",
                            f"the target peaks at {mean + abs(variation):.0f} N; at mu = {mu:g} this hardware "
                            f"reaches {limit:.0f} N (Phi(mu) (p V_max - phi_1) / r(mu), nominal friction)")
    return float(mean), float(variation)
