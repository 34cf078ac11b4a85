"""`seca simulate`: the generated controller on the full-order plant (1)-(10), the paper's experiments.

The loop per sample T_s: encoder quantization of theta_m -> controller step (generated NumPy or C) -> voltage
(already saturated by the controller to +-V_max) held over the sample, PWM-quantized and, with a computation
delay, applied from t_k + delay T_s -> plant (:mod:`seca.simulation.plant`, fixed-step RK4 at T_s / 20).
Scenarios are TOML files (``examples/scenarios/``): trajectory, model mismatch, disturbance, and the ``[plant]``
effects the controller's model does not have (:data:`PLANT_KEYS`).
Every logged quantity of sample k is the plant at the sample instant t_k (the one the controller's theta_md(t_k)
refers to) and the voltage then computed and held over [t_k, t_k+1].
"""

from __future__ import annotations

import math
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from seca.errors import HardwareError
from seca.simulation.backends import Backend
from seca.simulation.monitor import Monitor
from seca.simulation.plant import Plant, PlantParameters, friction_coefficient

if TYPE_CHECKING:  # the backend generates the controller (SymPy): imported when a simulation runs
    from seca.simulation.backends import Backend

VARIANTS = ("pd", "smc", "asmc", "asmc_dob")
#: the free-space (Table I) controllers: the generated variants and a PD with model feedforward (not generated,
#: :class:`FeedforwardPD`), what a practitioner would use
FREE_SPACE_CONTROLLERS = ("pd", "pd_ff", "smc", "asmc", "asmc_dob")
#: settling band, a fraction of the move's stroke (the usual 2 % criterion)
SETTLING_BAND = 0.02
MODE_SLIP_READY, MODE_ENGAGE = 1, 2
#: above this fraction of the late ENGAGE samples inside the friction regressor's band omega_eps, mu_hat is
#: reported as not identifiable (measured: 8 % on the reference, 12-14 % on compact with a 0.005 deg encoder,
#: both within 1.1 %; 44-53 % with 0.02 deg and 100 % with 0.05 deg, 6-14 % off)
IDENTIFIABLE_BAND_FRACTION = 0.25


def load_scenario(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise HardwareError(str(path), "scenario", f"cannot read the scenario ({exc})") from None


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
    "slip_speed_start": (0.0, 1e4, 0.0),  # rad/s at ENGAGE
    "slip_speed_end": (0.0, 1e4, 0.0),  # rad/s at the end of the run (linear in between)
    "slip_speed_reference": (0.0, 1e4, 0.0),  # rad/s where mu is the run's rated value
    "mu_slip_gradient": (-0.1, 0.1, 0.0),  # 1/(rad/s), relative
    "mu_temperature_gradient": (-0.1, 0.1, 0.0),  # 1/K, relative, around 25 C
    "clutch_heat_capacity": (1.0, 1e6, 500.0),  # J/K, the lining and plates (adiabatic over the run)
}


def plant_effects(params: object, effects: dict[str, Any], source: str = "scenario",
                  force_scale: float | None = None) -> dict[str, Any]:
    """The ``[plant]`` table as plant values and loop options, each checked (one line naming the key). The cushion
    curve's secant is the file's k_p at the force ``cushion_calibration_force_fraction`` x ``force_scale`` (the
    force the actuator reaches at V_max with mu_min; k_p gap, the linear force of one free stroke, if None)."""
    settings = {name: off for name, (_, _, off) in PLANT_KEYS.items()}
    if not isinstance(effects, dict):
        raise HardwareError(f"{source}: plant", "a table of plant effects", f"got {effects!r}")
    for name, value in effects.items():
        if name not in PLANT_KEYS:
            raise HardwareError(f"{source}: plant.{name}", "a known plant effect",
                                f"unknown key (known: {', '.join(PLANT_KEYS)})")
        low, high, _ = PLANT_KEYS[name]
        if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
            raise HardwareError(f"{source}: plant.{name}", f"a number in [{low:g}, {high:g}]", f"got {value!r}")
        settings[name] = float(value)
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
        "gap": p.gap * (1.0 + settings["kiss_point_offset_fraction"]),
    }
    if math.isinf(values["i_max"]):
        values["i_max"] = math.inf
    return {"values": values, "delay_fraction": settings["delay"],
            "pwm_levels": int(2 ** round(settings["pwm_bits"])) if settings["pwm_bits"] else 0, "V_bus": p.V_max,
            "initial_temperature": settings["winding_temperature"]}


def clutch_settings(effects: dict[str, Any]) -> dict[str, float]:
    """The slip-speed profile and the mu(slip, T) law of the ``[plant]`` table (zero effect when absent)."""
    return {name: float(effects.get(name, PLANT_KEYS[name][2])) for name in
            ("slip_speed_start", "slip_speed_end", "slip_speed_reference", "mu_slip_gradient",
             "mu_temperature_gradient", "clutch_heat_capacity")}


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


def minimum_jerk(t: np.ndarray, start: float, duration: float, height: float) -> tuple[np.ndarray, ...]:
    """Position, speed, acceleration of a minimum-jerk move of ``height`` starting at ``start``."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    inside = (t >= start) & (t <= start + duration)
    position = height * (10 * s**3 - 15 * s**4 + 6 * s**5)
    speed = np.where(inside, height * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration, 0.0)
    accel = np.where(inside, height * (60 * s - 180 * s**2 + 120 * s**3) / duration**2, 0.0)
    return position, speed, accel


def move_height(params: object, trajectory: dict[str, float], source: str = "scenario") -> float:
    """The move's motor angle (rad): ``stroke`` (m of plate stroke, e.g. the paper's 3e-3) or ``stroke_fraction``
    of the free stroke ``gap``. A free-space move must stay short of contact (the gap), sine included."""
    p = params
    if "stroke" in trajectory and "stroke_fraction" in trajectory:
        raise HardwareError(f"{source}: trajectory", "one of stroke, stroke_fraction",
                            "give the move either in m or as a fraction of the free stroke, not both")
    key = "stroke" if "stroke" in trajectory else "stroke_fraction"
    if key == "stroke":
        height = trajectory["stroke"] * p.N_g / p.beta
    else:
        height = trajectory.get("stroke_fraction", 0.75) * p.theta_m_contact
    top = height + abs(trajectory.get("sine_amplitude_fraction", 0.0)) * p.theta_m_contact
    if not (height > 0.0 and top < p.theta_m_contact):
        raise HardwareError(f"{source}: trajectory.{key}", "0 < move, and move + sine amplitude < the free stroke",
                            f"the move reaches {1e3 * p.beta * top / p.N_g:.3g} mm of stroke; this hardware's free "
                            f"stroke is {1e3 * p.beta * p.theta_m_contact / p.N_g:.3g} mm (a longer move would "
                            f"enter contact)")
    return float(height)


def free_space_reference(params: object, trajectory: dict[str, float]) -> tuple[np.ndarray, ...]:
    """theta_md, its speed and acceleration: a minimum-jerk stroke, then a sine around the end point."""
    p = params
    n = round(trajectory["duration"] / p.T_s)
    t = np.arange(n) * p.T_s
    height = move_height(p, trajectory)
    position, speed, accel = minimum_jerk(t, trajectory["move_start"], trajectory["move_time"], height)
    amplitude = trajectory.get("sine_amplitude_fraction", 0.0) * p.theta_m_contact
    w = 2 * np.pi * trajectory.get("sine_frequency", 1.0)
    start = trajectory.get("sine_start", trajectory["duration"])
    fade = trajectory.get("sine_fade_in", 0.1)  # s: a smoothstep envelope keeps speed and acceleration continuous
    s = np.clip((t - start) / fade, 0.0, 1.0)
    ramp = np.where((t > start) & (t < start + fade), 1.0, 0.0)
    envelope, d_envelope = 3 * s**2 - 2 * s**3, ramp * 6 * s * (1 - s) / fade
    dd_envelope = ramp * 6 * (1 - 2 * s) / fade**2
    tau = np.maximum(t - start, 0.0)
    wave, d_wave, dd_wave = amplitude * np.sin(w * tau), amplitude * w * np.cos(w * tau), -amplitude * w**2 * np.sin(
        w * tau)
    position = position + envelope * wave
    speed = speed + d_envelope * wave + envelope * d_wave
    accel = accel + dd_envelope * wave + 2 * d_envelope * d_wave + envelope * dd_wave
    return t, position, speed, accel


@dataclass
class Run:
    """One simulated run: arrays over the samples."""

    time: np.ndarray
    theta_m: np.ndarray
    theta_md: np.ndarray
    omega_m: np.ndarray
    stroke: np.ndarray
    stroke_desired: np.ndarray
    voltage: np.ndarray
    mu_hat: np.ndarray
    phi1_hat: np.ndarray
    phi2_hat: np.ndarray
    normal_force: np.ndarray
    force_desired: np.ndarray
    lyapunov: tuple[np.ndarray, np.ndarray] | None = None  # V(k) and -K z_k^2 with --monitor
    applied_voltage: np.ndarray | None = None  # the voltage the winding's driver applied from t_k (delay, PWM)
    current: np.ndarray | None = None  # i_m(t_k)
    winding_temperature: np.ndarray | None = None  # T_w(t_k), deg C
    mu_true: np.ndarray | None = None  # the clutch's true mu over the run (slip speed, temperature)
    stroke_per_motor_angle: float = 0.0  # beta / N_g (m/rad): the motor angle as stroke, rigid gear train

    @property
    def stroke_error(self) -> np.ndarray:
        return self.stroke_desired - self.stroke

    @property
    def motor_stroke(self) -> np.ndarray:
        """The motor angle as a stroke, beta theta_m / N_g: what the encoder sees (the paper's Figs 6-8 (a))."""
        return self.stroke_per_motor_angle * self.theta_m


#: the faults a scenario's ``[fault]`` table can inject (docs/controller.md, "Safety layer"): kind -> what it does
FAULT_KINDS = {
    "frozen_encoder": "the measured angle stays at its value at `start`",
    "lost_counts": "from `start` the encoder reports `counts` counts less (negative: more)",
    "stuck_motor": "the rotor is seized at `start` (angle held, speed 0; the current still flows)",
    "nan_burst": "the measured angle is NaN",
    "spike_burst": "the measured angle is offset by `magnitude` rad, alternating in sign",
    "broken_reference": "the desired angle is NaN every second sample and `magnitude` rad off in between",
}


@dataclass
class FaultInjection:
    """A ``[fault]`` table: one fault of :data:`FAULT_KINDS` over [start, start + duration) (s)."""

    kind: str
    start: float
    duration: float
    counts: float = 0.0
    magnitude: float = 0.0
    _held: float | None = None

    def active(self, time: float) -> bool:
        return self.start <= time < self.start + self.duration

    def measure(self, time: float, measured: float, resolution: float, k: int) -> float:
        """The angle the controller is given instead of the encoder's ``measured``."""
        if self.kind == "lost_counts" and time >= self.start:
            return measured - self.counts * resolution
        if not self.active(time):
            return measured
        if self.kind == "frozen_encoder":
            self._held = measured if self._held is None else self._held
            return self._held
        if self.kind == "nan_burst":
            return float("nan")
        if self.kind == "spike_burst":
            return measured + self.magnitude * (1 if k % 2 == 0 else -1)
        return measured

    def reference(self, time: float, reference: tuple[float, float, float], k: int) -> tuple[float, float, float]:
        if self.kind != "broken_reference" or not self.active(time):
            return reference
        return (float("nan"), *reference[1:]) if k % 2 == 0 else (reference[0] + self.magnitude, *reference[1:])

    def after_advance(self, plant: Plant, time: float) -> None:
        """A seized rotor: its angle stays where it was at ``start``, its speed 0 (the plate relaxes through k_a)."""
        if self.kind == "stuck_motor" and self.active(time):
            self._held = plant.state[1] if self._held is None else self._held
            plant.state[1], plant.state[2] = self._held, 0.0


def fault_injection(table: dict[str, Any] | None, source: str = "scenario") -> FaultInjection | None:
    """The scenario's ``[fault]`` table checked (one line naming the field and the rule), or None without one."""
    if not table:
        return None
    kind = table.get("kind")
    if kind not in FAULT_KINDS:
        raise HardwareError(f"{source}: fault.kind", f"one of {', '.join(FAULT_KINDS)}", f"got {kind!r}")
    values = {}
    for key, default in (("start", 0.0), ("duration", float("inf")), ("counts", 0.0), ("magnitude", 0.0)):
        value = table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or np.isnan(value) or (
                key != "duration" and not np.isfinite(value)) or (key in ("start", "duration") and value < 0):
            raise HardwareError(f"{source}: fault.{key}", "a number (start, duration >= 0; counts, magnitude "
                                                          "finite)", f"got {value!r}")
        values[key] = float(value)
    unknown = sorted(set(table) - {"kind", *values})
    if unknown:
        raise HardwareError(f"{source}: fault.{unknown[0]}", "a key of kind, start, duration, counts, magnitude",
                            "unknown key")
    return FaultInjection(kind, **values)


def _progress(label: str, fraction: float) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r  {label}: {100 * fraction:5.1f} %")
        sys.stderr.flush()


def _field(controller: object, name: str) -> float:
    state = controller.state
    return float(getattr(state, name))


def make_monitor(backend: Backend, plant: PlantParameters, mu: float) -> Monitor:
    """The Lyapunov monitor with the truth of this plant: r(mu), lumped Coulomb phi_1, phi_2' = q + phi_2."""
    v, p = plant.values, backend.params
    q_true = v["k_t"] * v["k_m"] / v["R_m"] + v["b_viscous_m"]
    truth = backend.module.Truth(r=float(backend.module.reaction_stiffness(mu)),
                                 phi1=v["T_coulomb_m"] + v["T_coulomb_a"] / v["N_g"],
                                 phi2=q_true + v["b_viscous_a"] / v["N_g"] ** 2,
                                 phi0=v["hysteresis"] * (v["T_coulomb_m"] + v["T_coulomb_a"] / v["N_g"]))
    D = (p.T_static_m - p.T_coulomb_m) + p.k_t * p.L_m * p.lambda_z * p.V_max / p.R_m**2  # gains' |p d_h| estimate
    slack = {"encoder_resolution": p.encoder_resolution, "T_s": p.T_s, "J_m_bar": p.J_m_bar, "sigma": p.sigma_z,
             "delta": p.delta_z, "M": p.M_z, "D": D}
    return Monitor(backend.module, truth, p.T_s, p.V_max, slack)


class FeedforwardPD:
    """PD with model feedforward, the practitioner's controller of Table I: **not generated**, Python only.

    p u = J_bar ddtheta_md + phi_2(0) dtheta_md + phi_1(0) s(dtheta_md) + K z, saturated to +-V_max, with
    z = de + lambda e (21), J_bar (19a), p (19b), phi_2(0) = q + b_a / N_g^2 and phi_1(0) = T_cm + T_ca / N_g the
    nominal damping and Coulomb friction of (22), s(w) = w / max(omega_eps, |w|) the regressor of (24d) on the
    *desired* speed. The speed estimate is the generated controller's: the backward difference through the ZOH
    low-pass a_omega (Sec. IV-A). No adaptation, no switching term, no DOB.
    """

    def __init__(self, params: object) -> None:
        self.params = params
        self.theta_prev: float | None = None
        self.omega_hat = 0.0
        self.mu_hat = float(params.mu_0)
        self.state = SimpleNamespace(phi1_hat=float(params.phi1_0), phi2_hat=float(params.phi2_0), z=0.0)

    def set_mode(self, mode: int) -> None:
        """Modes do not change this controller (free space only)."""

    def step(self, theta_m: float, theta_md: float, dtheta_md: float, ddtheta_md: float) -> float:
        p = self.params
        speed = 0.0 if self.theta_prev is None else (theta_m - self.theta_prev) / p.T_s
        self.theta_prev = theta_m
        self.omega_hat += p.a_omega * (speed - self.omega_hat)
        z = dtheta_md - self.omega_hat + p.lambda_z * (theta_md - theta_m)
        self.state.z = z
        feedforward = (p.J_m_bar * ddtheta_md + p.phi2_0 * dtheta_md
                       + p.phi1_0 * dtheta_md / max(p.omega_eps, abs(dtheta_md)))
        return float(np.clip((feedforward + p.K_z * z) / p.p_gain, -p.V_max, p.V_max))


def make_controller(backend: Backend, variant: str, params: object | None = None) -> object:
    """The controller ``variant`` of :data:`FREE_SPACE_CONTROLLERS`; ``params`` (a ``Params`` of the generated
    module, e.g. tuned gains by :func:`dataclasses.replace`) runs the generated NumPy controller with them."""
    if variant == "pd_ff":
        return FeedforwardPD(backend.params if params is None else params)
    if params is None:
        return backend.controller(variant)
    if backend.kind != "numpy":
        raise ValueError("gains other than the generated defaults run on the numpy backend only")
    return backend.module.Controller(params=params, variant=variant)


def simulate_free_space(backend: Backend, scenario: dict[str, Any], variant: str,
                        monitor: Monitor | None = None, params: object | None = None) -> Run:
    """One free-space run of ``variant`` (generated defaults, or ``params``) on the scenario's trajectory."""
    p = backend.params
    t, theta_md, dtheta_md, ddtheta_md = free_space_reference(p, scenario["trajectory"])
    plant = Plant(plant_parameters(p, scenario.get("mismatch", {}), mu=p.mu_0, effects=scenario.get("plant", {}),
                                   force_scale=force_limit(backend, p.mu_min)))
    controller = make_controller(backend, variant, params)
    disturbance = scenario.get("disturbance", {})
    return _loop(backend, plant, controller, t, theta_md, dtheta_md, ddtheta_md, disturbance,
                 label=f"free-space {variant}", monitor=monitor, fault=fault_injection(scenario.get("fault")))


def _loop(backend: Backend, plant: Plant, controller: object, t: np.ndarray, theta_md: np.ndarray,
          dtheta_md: np.ndarray, ddtheta_md: np.ndarray, disturbance: dict[str, float], label: str,
          force_desired: np.ndarray | None = None, engage_at: float | None = None, slip_ready_at: float | None = None,
          reference_update: Any = None, monitor: Any = None, plant_update: Any = None,
          fault: FaultInjection | None = None) -> Run:
    p = backend.params
    n = len(t)
    log = {name: np.zeros(n) for name in ("theta_m", "omega_m", "stroke", "voltage", "mu_hat", "phi1_hat",
                                          "phi2_hat", "normal_force", "theta_md", "applied", "current",
                                          "winding", "mu_true")}
    mode = 0
    for k in range(n):
        if slip_ready_at is not None and t[k] >= slip_ready_at:
            mode = MODE_SLIP_READY
        if engage_at is not None and t[k] >= engage_at:
            mode = MODE_ENGAGE
        if mode:
            controller.set_mode(mode)
        plant.set("d_torque", disturbance.get("torque", 0.0) if t[k] >= disturbance.get("start", 0.0) else 0.0)
        log["mu_true"][k] = plant.parameters.values["mu"] if plant_update is None else plant_update(k, plant)
        reference = (theta_md[k], dtheta_md[k], ddtheta_md[k]) if reference_update is None else \
            reference_update(k, controller)
        measured = round(plant.theta_m / p.encoder_resolution) * p.encoder_resolution
        if fault is not None:
            measured = fault.measure(t[k], measured, p.encoder_resolution, k)
            reference = fault.reference(t[k], reference, k)
        u = float(controller.step(measured, *reference))
        # the plant at the sample instant t_k, where the controller compares theta_m with theta_md(t_k)
        log["theta_md"][k] = reference[0]
        log["theta_m"][k], log["omega_m"][k] = plant.theta_m, plant.state[2]
        force = plant.normal_force
        log["stroke"][k], log["voltage"][k], log["normal_force"][k] = plant.stroke, u, force
        log["current"][k], log["winding"][k] = plant.state[0], plant.state[5]
        if monitor is not None:
            monitor.record(controller, u, force > 0.0, mode)
        plant.advance(u)
        log["applied"][k] = plant.applied
        if fault is not None:
            fault.after_advance(plant, t[k])
        log["mu_hat"][k] = float(controller.mu_hat)
        log["phi1_hat"][k], log["phi2_hat"][k] = _field(controller, "phi1_hat"), _field(controller, "phi2_hat")
        if k % 500 == 0:
            _progress(label, k / n)
    if sys.stderr.isatty():
        sys.stderr.write("\r" + " " * 60 + "\r")
    stroke_desired = p.beta * log["theta_md"] / p.N_g
    return Run(t, log["theta_m"], log["theta_md"], log["omega_m"], log["stroke"], stroke_desired, log["voltage"],
               log["mu_hat"], log["phi1_hat"], log["phi2_hat"], log["normal_force"],
               np.zeros(n) if force_desired is None else force_desired, stroke_per_motor_angle=p.beta / p.N_g,
               applied_voltage=log["applied"], current=log["current"], winding_temperature=log["winding"],
               mu_true=log["mu_true"])


def settling_time(run: Run, start: float, until: float, target: float, band: float) -> float | None:
    """Settling time of a move starting at ``start``: the time after it from which the stroke stays within
    ``band`` (m) of the end point ``target`` (m) up to ``until``; None if it does not settle in that window."""
    return _time_to_stay_inside(run.time, np.abs(run.stroke - target) > band, start, until)


def _time_to_stay_inside(time: np.ndarray, outside: np.ndarray, start: float, until: float) -> float | None:
    """Time after ``start`` from which ``outside`` stays False up to ``until``; None if it is still True at the
    window's last sample."""
    window = (time >= start) & (time < until)
    indices = np.flatnonzero(window & outside)
    if len(indices) == 0:
        return 0.0
    last = indices[-1]
    return float(time[last + 1] - start) if last + 1 < len(time) and window[last + 1] else None


def free_space_metrics(run: Run, trajectory: dict[str, Any], move_stroke: float) -> dict[str, Any]:
    """Table I's metrics of one run: stroke error rms / max (mm), settling time, peak voltage, encoder side."""
    error = run.stroke_error
    # the error the encoder sees, theta_md - theta_m, in stroke units beta / N_g: without the transmission's
    # wind-up (plate friction over k_a), which no motor-side controller observes
    motor_error = run.stroke_desired - run.motor_stroke
    return {
        "rms_mm": float(np.sqrt(np.mean(error**2)) * 1e3),
        "max_mm": float(np.max(np.abs(error)) * 1e3),
        "settling_s": settling_time(run, trajectory["move_start"], trajectory.get("sine_start", run.time[-1]),
                                    move_stroke, SETTLING_BAND * move_stroke),
        "peak_voltage": float(np.max(np.abs(run.voltage))),
        "motor_rms_mm": float(np.sqrt(np.mean(motor_error**2)) * 1e3),
        "motor_max_mm": float(np.max(np.abs(motor_error)) * 1e3),
    }


def free_space(hardware: Path, scenario_path: Path, backend_kind: str = "numpy",
               monitor: bool = False) -> tuple[dict[str, Any], dict]:

    backend = Backend(hardware, backend_kind)
    scenario = load_scenario(scenario_path)
    trajectory = scenario["trajectory"]
    p = backend.params
    move_stroke = p.beta * move_height(p, trajectory, scenario_path.name) / p.N_g  # refuses before any run
    plant_effects(p, scenario.get("plant", {}), scenario_path.name)
    truth_plant = plant_parameters(p, scenario.get("mismatch", {}), mu=p.mu_0, effects=scenario.get("plant", {}),
                                   force_scale=force_limit(backend, p.mu_min)) if monitor else None
    fault_injection(scenario.get("fault"), scenario_path.name)
    monitors: dict[str, Monitor] = {}
    runs = {}
    for variant in FREE_SPACE_CONTROLLERS:
        if truth_plant is not None and variant in VARIANTS:  # the monitor reads the generated controller's V
            monitors[variant] = make_monitor(backend, truth_plant, p.mu_0)
        runs[variant] = simulate_free_space(backend, scenario, variant, monitors.get(variant))
    results = {variant: free_space_metrics(run, trajectory, move_stroke) for variant, run in runs.items()}
    document = {"scenario": str(scenario_path), "hardware": str(hardware), "backend": backend_kind,
                "V_max": float(p.V_max), "controllers": results,
                "ordering_rms": " > ".join(sorted(results, key=lambda v: -results[v]["rms_mm"])),
                "ordering_max": " > ".join(sorted(results, key=lambda v: -results[v]["max_mm"]))}
    if monitor:
        document["monitor"] = {v: m.summary(runs[v].time) for v, m in monitors.items()}
        for variant, m in monitors.items():
            runs[variant].lyapunov = (np.array(m.values), np.array(m.bounds))
    return document, runs


def engagement(hardware: Path, scenario_path: Path, backend_kind: str = "numpy",
               monitor: bool = False) -> tuple[dict[str, Any], dict]:

    backend = Backend(hardware, backend_kind)
    scenario = load_scenario(scenario_path)
    traj = scenario["trajectory"]
    mus = true_friction_coefficients(backend.params, scenario.get("truth", {}), scenario_path.name)
    fault_injection(scenario.get("fault"), scenario_path.name)  # refuses a bad [fault] table before any run
    for mu in mus:  # refuse before the first run, not after the others
        force_target(backend, traj, mu, scenario_path.name)
    plant_effects(backend.params, scenario.get("plant", {}), scenario_path.name)
    runs = {}
    rows = []
    for mu in mus:
        truth_plant = plant_parameters(backend.params, scenario.get("mismatch", {}), mu=float(mu),
                                       effects=scenario.get("plant", {}),
                                       force_scale=force_limit(backend, backend.params.mu_min))
        watcher = make_monitor(backend, truth_plant, float(mu)) if monitor else None
        run = simulate_engagement(backend, scenario, float(mu), watcher)
        if watcher is not None:
            run.lyapunov = (np.array(watcher.values), np.array(watcher.bounds))
        runs[f"mu={mu}"] = run
        engaged = run.time >= traj["engage_start"] + 0.5 * (traj["duration"] - traj["engage_start"])
        # the force the filtered reference angle asks for, through the true Phi(mu) of (16): tracking + mu_hat error
        reference_force = float(backend.module.normal_force_gain(float(mu))) * np.maximum(
            run.theta_md - backend.params.theta_m_contact, 0.0)
        force_error = reference_force - run.normal_force
        in_band = float(np.mean(np.abs(run.omega_m[engaged]) < backend.params.omega_eps))
        rows.append({
            "mu_true": float(mu), "mu_hat_final": float(run.mu_hat[-1]),
            "mu_error_percent": float(100 * abs(run.mu_hat[-1] - mu) / mu),
            **engagement_metrics(run, float(mu), backend.params.R_c, engaged),
            "normal_force_rms_error_N": float(np.sqrt(np.mean(force_error[engaged] ** 2))),
            "settling_s": _mu_settling(run, float(mu), traj["engage_start"]),
            # mu_hat is identified from sliding motion: inside |omega| < omega_eps the friction regressor is
            # linear and stick-slip friction is taken for r (docs/simulation.md); a simulator diagnostic, from
            # the plant's motor speed over the second half of ENGAGE
            "friction_band_fraction": in_band,
            "mu_identifiable": in_band <= IDENTIFIABLE_BAND_FRACTION,
            **({"monitor": watcher.summary(run.time)} if watcher is not None else {}),
        })
    document = {"scenario": str(scenario_path), "hardware": str(hardware), "backend": backend_kind,
                "V_max": float(backend.params.V_max), "runs": rows}
    if len(rows) == 1:
        document.update(rows[0])
    return document, runs


def engagement_without_adaptation(hardware: Path, scenario_path: Path, mu: float) -> Run:
    """The paper's Fig. 7 run: the engagement scenario with SMC, the same z loop with the estimates held at their
    initial values (r_hat = r(mu_0), so Phi(mu_0) in (16)) and no DOB; one true mu."""

    return simulate_engagement(Backend(hardware, "numpy"), load_scenario(scenario_path), mu, variant="smc")


def engagement_metrics(run: Run, mu: float, clutch_radius: float, engaged: np.ndarray) -> dict[str, float]:
    """What the user asked for, over the second half of ENGAGE: the normal force against the requested F_nd, the
    clutch torque T_c = mu(t) R_c F_n (6) against T_c,d = mu R_c F_nd at the run's rated mu (the torque a clutch
    of the rated mu gives under the requested force: the paper's objective), and mu_hat against the true mu at the
    end (which slip speed and temperature move away from the rated value)."""
    mu_true = run.mu_true if run.mu_true is not None else np.full(len(run.time), mu)
    force_error = run.force_desired - run.normal_force
    torque_desired = mu * clutch_radius * run.force_desired
    torque_error = torque_desired - mu_true * clutch_radius * run.normal_force
    rms = float(np.sqrt(np.mean(run.force_desired[engaged] ** 2)))
    torque_rms = float(np.sqrt(np.mean(torque_desired[engaged] ** 2)))
    return {
        "requested_force_rms_error_N": float(np.sqrt(np.mean(force_error[engaged] ** 2))),
        "requested_force_rms_error_percent": float(100 * np.sqrt(np.mean(force_error[engaged] ** 2)) / rms),
        "clutch_torque_rms_error_Nm": float(np.sqrt(np.mean(torque_error[engaged] ** 2))),
        "clutch_torque_rms_error_percent": float(100 * np.sqrt(np.mean(torque_error[engaged] ** 2)) / torque_rms),
        "mu_true_final": float(mu_true[-1]),
        "mu_hat_error_vs_final_percent": float(100 * abs(run.mu_hat[-1] - mu_true[-1]) / mu_true[-1]),
    }


def true_friction_coefficients(params: object, truth: dict[str, Any], source: str) -> list[float]:
    """The true mu values of an engagement scenario: ``truth.mu`` (absolute) or ``truth.mu_fraction`` (fractions
    of the hardware's [mu_min, mu_max], so one scenario fits any hardware); mu_0 if neither is given."""
    p = params
    if "mu" in truth and "mu_fraction" in truth:
        raise HardwareError(f"{source}: truth", "one of mu, mu_fraction", "give the true mu either absolute or as "
                                                                        "fractions of the range, not both")
    if "mu_fraction" in truth:
        fractions = _numbers(truth["mu_fraction"], f"{source}: truth.mu_fraction")
        for fraction in fractions:
            if not 0.0 <= fraction <= 1.0:
                raise HardwareError(f"{source}: truth.mu_fraction", "0 <= fraction <= 1",
                                    f"{fraction} is not a fraction of the range [mu_min, mu_max]")
        return [round(p.mu_min + fraction * (p.mu_max - p.mu_min), 6) for fraction in fractions]
    mus = _numbers(truth.get("mu", [p.mu_0]), f"{source}: truth.mu")
    for mu in mus:
        if not p.mu_min <= mu <= p.mu_max:
            raise HardwareError(f"{source}: truth.mu", "mu_min <= mu <= mu_max",
                                f"true mu {mu} is outside this hardware's range [{p.mu_min}, {p.mu_max}]")
    return mus


def _numbers(value: Any, field: str) -> list[float]:
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
                             for v in values):
        raise HardwareError(field, "a finite number or a non-empty list of them", f"got {value!r}")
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
        raise HardwareError(f"{source}: trajectory.force", "force - |force_variation| >= 0",
                            f"the target dips to {mean - abs(variation):.0f} N: the disk pack cannot pull")
    if not 0.0 < mean + abs(variation) <= limit:
        raise HardwareError(f"{source}: trajectory.force",
                            "0 < force + |force_variation| <= the force reachable at V_max",
                            f"the target peaks at {mean + abs(variation):.0f} N; at mu = {mu:g} this hardware "
                            f"reaches {limit:.0f} N (Phi(mu) (p V_max - phi_1) / r(mu), nominal friction)")
    return float(mean), float(variation)


def _mu_settling(run: Run, mu: float, start: float) -> float | None:
    """Time after ENGAGE from which mu_hat stays within 5 % of the true mu (None if it does not)."""
    return _time_to_stay_inside(run.time, np.abs(run.mu_hat - mu) > 0.05 * mu, start, np.inf)


def simulate_engagement(backend: Backend, scenario: dict[str, Any], mu: float,
                        monitor: Monitor | None = None,
                        variant: str = "asmc_dob") -> Run:
    p = backend.params
    module = backend.module
    traj = scenario["trajectory"]
    n = round(traj["duration"] / p.T_s)
    t = np.arange(n) * p.T_s
    mean_force, variation = force_target(backend, traj, mu)
    force = mean_force + variation * np.sin(2 * np.pi * traj["force_frequency"] * t)
    force = np.where(t >= traj["engage_start"], force, 0.0)
    effects = scenario.get("plant", {})
    plant = Plant(plant_parameters(p, scenario.get("mismatch", {}), mu=mu, effects=effects,
                                   force_scale=force_limit(backend, p.mu_min)))
    controller = backend.controller(variant)  # "smc": the paper's Fig. 7, without adaptation
    clutch = clutch_settings(effects)
    heat = [0.0]  # J dissipated in the clutch so far

    def clutch_state(k: int, plant_now: Plant) -> float:
        """The true mu at t_k: the slip speed's linear profile over ENGAGE and the lining's adiabatic heating
        by the dissipated power T_c slip (the previous sample's), through :func:`friction_coefficient`."""
        share = min(max((t[k] - traj["engage_start"]) / (traj["duration"] - traj["engage_start"]), 0.0), 1.0)
        slip = clutch["slip_speed_start"] + share * (clutch["slip_speed_end"] - clutch["slip_speed_start"])
        temperature = 25.0 + heat[0] / clutch["clutch_heat_capacity"]
        mu_now = friction_coefficient(mu, slip, temperature, clutch["mu_slip_gradient"],
                                      clutch["slip_speed_reference"], clutch["mu_temperature_gradient"])
        plant_now.set("mu", mu_now)
        heat[0] += mu_now * p.R_c * plant_now.normal_force * slip * p.T_s
        return mu_now

    wn = traj["reference_bandwidth"]
    filtered = np.zeros(3)
    ready = traj["slip_ready_fraction"] * p.theta_m_contact

    def reference(k: int, ctrl: object) -> tuple[float, float, float]:
        time = t[k]
        if time < traj["approach_end"]:
            target = ready * time / traj["approach_end"]
        elif time < traj["engage_start"]:  # slip-ready: hold short of contact, dithered both ways (phi_0 learns)
            dither = traj.get("slip_ready_dither", 0.0) * p.theta_m_contact
            phase = 2 * np.pi * traj.get("dither_frequency", 4.0) * (time - traj["approach_end"])
            target = ready + dither * np.sin(phase)
        else:  # the desired angle follows the desired force through Phi(mu_hat), (16): adapted online
            target = float(module.motor_angle_for_force(float(ctrl.mu_hat), force[k]))
        accel = wn**2 * (target - filtered[0]) - 2 * wn * filtered[1]
        filtered[0] += p.T_s * filtered[1]
        filtered[1] += p.T_s * accel
        filtered[2] = accel
        return float(filtered[0]), float(filtered[1]), float(filtered[2])

    return _loop(backend, plant, controller, t, t, t, t, scenario.get("disturbance", {}), f"engagement mu={mu}",
                 force_desired=force, engage_at=traj["engage_start"], slip_ready_at=traj["approach_end"],
                 reference_update=reference, monitor=monitor, plant_update=clutch_state,
                 fault=fault_injection(scenario.get("fault")))
