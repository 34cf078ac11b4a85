"""The full-order SECA plant, eqs (1)-(10), as a CasADi fixed-step integrator, with the effects the controller's
model does not have.

States x = (i_m, theta_m, omega_m, theta_a, omega_a, T_w), angles from the fully open position, T_w the winding
temperature (deg C). Effects of the paper's model:

- motor electrics with inductance (1a), back-EMF, torque constant (1b);
- friction (2) on the motor and on the plate as a **Karnopp** model: outside a band |omega| < omega_stick the
  friction is Coulomb + viscous (with a +/- hysteresis factor, the "+"/"-" subscripts of (2)); inside the band it
  balances the other torques up to the static level T_static (stick) and is T_static sgn(torque) beyond (break
  away). Karnopp is chosen over LuGre because (2) is itself a Karnopp-type law and it needs no extra state; the
  band is narrow enough that the results do not depend on it (:func:`seca.simulation.scenario.stick_band`, measured),
  independent of the encoder;
- the compliant transmission (4), the plate inertia (3)/(5), the disk pack contact after the free stroke
  (F_n = k_p max(0, beta theta_a - gap), eq (9) with the gap), the self-energizing torque mu R_c F_n - beta F_n
  of (10) in the positive slip phase;
- the voltage is applied by zero-order hold over each sample; the integrator is classical RK4 with a fixed step
  T_s / substeps (generated once as a CasADi function of (x, u, parameters)).

Effects beyond the model (:class:`PlantOptions`; each off at its zero value, which gives back the plant above
bit for bit), their defaults and sources in docs/simulation.md:

- H-bridge dead time: a loss V_dt sgn(i_m) of the applied voltage, sgn smoothed as tanh(i_m / i_dt) (the only
  smoothed effect: RK4 on a sign of a state chatters at the step size);
- driver current limit |i_m| <= i_max: the driver's chopper cuts the voltage to what holds i_m at the limit,
  u_eff = clamp(u, R i + k_m omega - L (i_max + i) / tau_i, R i + k_m omega + L (i_max - i) / tau_i);
- winding temperature: R_m(T_w) = R_m (1 + alpha_cu (T_w - T_ref)), C_w T_w' = R_m(T_w) i^2 - (T_w - T_amb) / R_th;
- backlash: a dead band of full width b (plate-side angle) in the transmission, T_a = k_a dz(theta_m / N_g -
  theta_a, b / 2) with dz(x, h) = x - clamp(x, -h, h);
- load-dependent gear friction: a Coulomb torque |T_a| / N_g (1 / eta_f - 1) against the motor's motion when the
  motor drives the load (T_a omega_m > 0), |T_a| / N_g (1 - eta_b) when the load drives the motor back; the same
  load-dependent part adds to the static level;
- a progressive disk pack: F_n = k_p d (1 - c + c d / d_c) for a compression d = x_p - gap > 0 (the secant k_p at
  d_c, the local stiffness k_p (1 - c) at the kiss point), and end stops: a stiff spring k_stop past the open
  stop x_p < 0 and past the solid pack d > d_solid.

Computation delay, PWM quantization, the friction coefficient's dependence on slip speed and temperature and the
kiss-point offset act around this integrator (:class:`Plant`, :func:`friction_coefficient`, the simulator).
Encoder quantization and voltage saturation are applied by the simulator around this plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import casadi as ca
import numpy as np

PLANT_PARAMETERS = ("R_m", "L_m", "k_m", "k_t", "J_m", "T_coulomb_m", "T_static_m", "b_viscous_m", "N_g", "k_a",
                    "J_a", "T_coulomb_a", "T_static_a", "b_viscous_a", "beta", "k_p", "gap", "R_c", "mu",
                    "hysteresis", "omega_stick_m", "omega_stick_a", "d_torque",
                    # effects beyond the controller's model, each off at the value in EFFECTS_OFF
                    "V_deadtime", "i_deadtime", "i_max", "tau_current", "alpha_cu", "T_ref", "T_ambient",
                    "C_winding", "R_thermal", "backlash", "gear_forward_loss", "gear_back_loss",
                    "cushion_progression", "cushion_compression", "k_stop", "solid_compression")
#: the values that switch each effect off (the plant of the paper's model, eqs (1)-(10))
EFFECTS_OFF = {"V_deadtime": 0.0, "i_deadtime": 1.0, "i_max": math.inf, "tau_current": 1e-4, "alpha_cu": 0.0,
               "T_ref": 25.0, "T_ambient": 25.0, "C_winding": 30.0, "R_thermal": 3.0, "backlash": 0.0,
               "gear_forward_loss": 0.0, "gear_back_loss": 0.0, "cushion_progression": 0.0,
               "cushion_compression": 1.0, "k_stop": 0.0, "solid_compression": math.inf}
#: copper's temperature coefficient of resistance at 20-25 deg C (IEC 60028: 0.00393 / K)
ALPHA_COPPER = 0.0039


@dataclass(frozen=True)
class PlantParameters:
    """The true plant: the hardware's values, possibly changed by the scenario's model mismatch and effects."""

    values: dict[str, float]
    substeps: int = 20
    sample_time: float = 1e-3
    delay_fraction: float = 0.0  # u_k applied from t_k + delay_fraction T_s (u_k-1 before); 0: at t_k
    pwm_levels: int = 0  # duty steps per polarity (1024: a 10-bit duty of V_bus); 0: no quantization
    V_bus: float = 12.0
    initial_temperature: float = 25.0  # deg C, the winding at t = 0

    def vector(self) -> np.ndarray:
        values = {**EFFECTS_OFF, **self.values}
        return np.array([values[name] for name in PLANT_PARAMETERS], dtype=float)


def friction_coefficient(mu: float | np.ndarray, slip_speed: float | np.ndarray, temperature: float | np.ndarray,
                         slip_gradient: float = 0.0, slip_reference: float = 0.0, temperature_gradient: float = 0.0,
                         temperature_reference: float = 25.0) -> float | np.ndarray:
    """The clutch's true mu at a slip speed (rad/s) and a lining temperature (deg C), linear in both around the
    rated value ``mu`` (the mu of (6) the scenario names): mu (1 + g_w (dw - dw_ref)) (1 + g_T (T - T_ref)); a
    float, or an array over a batch's units (the same operations elementwise)."""
    value = (mu * (1.0 + slip_gradient * (slip_speed - slip_reference))
             * (1.0 + temperature_gradient * (temperature - temperature_reference)))
    return float(value) if np.ndim(value) == 0 else value


def _karnopp(omega: ca.SX, other_torque: ca.SX, coulomb: ca.SX, static: ca.SX, viscous: ca.SX, band: ca.SX,
             hysteresis: ca.SX, inertia: ca.SX, settle: ca.SX, load_coulomb: ca.SX | float = 0.0,
             load_static: ca.SX | float = 0.0) -> ca.SX:
    """Friction torque opposing motion: Coulomb (times 1 +- hysteresis by direction) + viscous outside the band;
    inside it, the torque that holds the body (clamped to the static level), plus the torque J omega / settle that
    brings the residual speed inside the band to rest over ``settle`` seconds (a stuck body does not drift).
    ``load_coulomb`` / ``load_static`` are the load-dependent (gear) parts of the two levels."""
    moving = (coulomb * (1 + hysteresis * ca.sign(omega)) * ca.sign(omega) + viscous * omega)
    moving = moving + load_coulomb * ca.sign(omega)
    level = static + load_static
    sticking = ca.fmin(ca.fmax(other_torque + inertia * omega / settle, -level), level)
    return ca.if_else(ca.fabs(omega) > band, moving, sticking)


def _dead_zone(x: ca.SX, half_width: ca.SX) -> ca.SX:
    """dz(x, h) = x - clamp(x, -h, h): zero inside the band, x -+ h outside (backlash on the spring's twist)."""
    return x - ca.fmin(ca.fmax(x, -half_width), half_width)


def _disk_pack_force(stroke: ca.SX, v: dict[str, ca.SX]) -> ca.SX:
    """F_n of the compression d = x_p - gap: k_p d (1 - c + c d / d_c), and the solid pack past d_solid."""
    d = ca.fmax(0, stroke - v["gap"])
    cushion = v["k_p"] * d * (1 - v["cushion_progression"] + v["cushion_progression"] * d / v["cushion_compression"])
    return cushion + v["k_stop"] * ca.fmax(0, d - v["solid_compression"])


def _drive_voltage(u: ca.SX, i: ca.SX, omega_m: ca.SX, resistance: ca.SX, v: dict[str, ca.SX]) -> ca.SX:
    """The winding's voltage: u less the dead-time loss V_dt tanh(i / i_dt), cut by the driver's current limit."""
    applied = u - v["V_deadtime"] * ca.tanh(i / v["i_deadtime"])
    hold = resistance * i + v["k_m"] * omega_m
    upper = hold + v["L_m"] * (v["i_max"] - i) / v["tau_current"]
    lower = hold - v["L_m"] * (v["i_max"] + i) / v["tau_current"]
    return ca.fmin(ca.fmax(applied, lower), upper)


def _rate_expression(state: ca.SX, u: ca.SX, v: dict[str, ca.SX], settle: ca.SX) -> ca.SX:
    i, theta_m, omega_m, theta_a, omega_a, T_w = (state[k] for k in range(6))
    resistance = v["R_m"] * (1 + v["alpha_cu"] * (T_w - v["T_ref"]))
    T_a = v["k_a"] * _dead_zone(theta_m / v["N_g"] - theta_a, v["backlash"] / 2)  # (4), with backlash
    stroke = v["beta"] * theta_a
    F_n = _disk_pack_force(stroke, v)  # (9) with the free stroke
    open_stop = v["k_stop"] * ca.fmax(0, -stroke)
    motor_drive = v["k_t"] * i - T_a / v["N_g"] + v["d_torque"]
    load = ca.fabs(T_a) / v["N_g"]
    gear = load * ca.if_else(T_a * omega_m > 0, v["gear_forward_loss"], v["gear_back_loss"])
    T_fm = _karnopp(omega_m, motor_drive, v["T_coulomb_m"], v["T_static_m"], v["b_viscous_m"],
                    v["omega_stick_m"], v["hysteresis"], v["J_m"], settle, gear, load * v["gear_forward_loss"])
    plate_drive = T_a + v["mu"] * v["R_c"] * F_n - v["beta"] * F_n + v["beta"] * open_stop  # (10)
    T_fa = _karnopp(omega_a, plate_drive, v["T_coulomb_a"], v["T_static_a"], v["b_viscous_a"],
                    v["omega_stick_a"], v["hysteresis"], v["J_a"], settle)
    voltage = _drive_voltage(u, i, omega_m, resistance, v)
    return ca.vertcat(
        (voltage - resistance * i - v["k_m"] * omega_m) / v["L_m"],  # (1a)
        omega_m,
        (motor_drive - T_fm) / v["J_m"],  # (1b)
        omega_a,
        (plate_drive - T_fa) / v["J_a"],  # (3), (5), (10)
        (resistance * i**2 - (T_w - v["T_ambient"]) / v["R_thermal"]) / v["C_winding"],
    )


def _symbols() -> tuple[ca.SX, ca.SX, ca.SX, dict[str, ca.SX]]:
    x, u, par = ca.SX.sym("x", 6), ca.SX.sym("u"), ca.SX.sym("par", len(PLANT_PARAMETERS))
    return x, u, par, {name: par[k] for k, name in enumerate(PLANT_PARAMETERS)}


@cache
def _step_function(substeps: int) -> ca.Function:
    x, u, par, v = _symbols()
    h = ca.SX.sym("h")
    settle = substeps * h / 5  # T_s / 5: the stick model's settling time, the same for any step size
    state = x
    for _ in range(substeps):
        k1 = _rate_expression(state, u, v, settle)
        k2 = _rate_expression(state + h / 2 * k1, u, v, settle)
        k3 = _rate_expression(state + h / 2 * k2, u, v, settle)
        k4 = _rate_expression(state + h * k3, u, v, settle)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("seca_plant_step", [x, u, h, par], [state])


@cache
def rate_function(substeps: int = 20) -> ca.Function:
    """dx/dt at (x, u, h, par): the right-hand side the integrator steps (h sets the stick model's settling time,
    substeps h / 5), for checks of the plant's static relations."""
    x, u, par, v = _symbols()
    h = ca.SX.sym("h")
    return ca.Function("seca_plant_rate", [x, u, h, par], [_rate_expression(x, u, v, substeps * h / 5)])


@cache
def _outputs_function() -> ca.Function:
    """(transmission torque T_a, normal force F_n, winding voltage) at a state, for the log and the tests."""
    x, u, par, v = _symbols()
    resistance = v["R_m"] * (1 + v["alpha_cu"] * (x[5] - v["T_ref"]))
    T_a = v["k_a"] * _dead_zone(x[1] / v["N_g"] - x[3], v["backlash"] / 2)
    return ca.Function("seca_plant_outputs", [x, u, par],
                       [T_a, _disk_pack_force(v["beta"] * x[3], v), _drive_voltage(u, x[0], x[2], resistance, v)])


@dataclass
class Plant:
    parameters: PlantParameters
    state: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        self._step = _step_function(self.parameters.substeps)
        self._vector = self.parameters.vector()
        self._values = {**EFFECTS_OFF, **self.parameters.values}
        self._h = self.parameters.sample_time / self.parameters.substeps
        self.state = np.asarray(self.state, dtype=float)
        if len(self.state) == 6 and not self.state[5]:
            self.state[5] = self.parameters.initial_temperature
        self._held = 0.0  # the voltage still applied from the previous sample (computation delay)
        self.applied = 0.0  # the voltage applied at the start of the last sample

    def set(self, name: str, value: float) -> None:
        """Change one plant parameter between samples (the disturbance torque, the friction coefficient)."""
        self._vector[PLANT_PARAMETERS.index(name)] = value

    def quantize(self, voltage: float) -> float:
        """The mean voltage a PWM of ``pwm_levels`` duty steps per polarity gives: V_bus round(u / V_bus n) / n."""
        levels = self.parameters.pwm_levels
        if not levels:
            return voltage
        bus = self.parameters.V_bus
        return float(bus * np.clip(np.round(voltage / bus * levels), -levels, levels) / levels)

    def advance(self, voltage: float) -> None:
        """One sample T_s: the voltage computed at t_k, quantized by the PWM, applied from t_k + delay T_s (the
        previous sample's before that); zero-order held."""
        delay = self.parameters.delay_fraction
        voltage = self.quantize(voltage)
        if delay <= 0.0:
            self.applied = voltage
            self._integrate(voltage, 1.0)
        else:
            self.applied = self._held
            self._integrate(self._held, min(delay, 1.0))
            if delay < 1.0:
                self._integrate(voltage, 1.0 - delay)
        self._held = voltage

    def _integrate(self, voltage: float, fraction: float) -> None:
        self.state = np.asarray(self._step(self.state, voltage, self._h * fraction, self._vector)).reshape(6)

    def outputs(self, voltage: float = 0.0) -> tuple[float, float, float]:
        """(T_a, F_n, winding voltage under ``voltage``) at the present state."""
        values = _outputs_function()(self.state, voltage, self._vector)
        return float(values[0]), float(values[1]), float(values[2])

    @property
    def theta_m(self) -> float:
        return float(self.state[1])

    @property
    def stroke(self) -> float:
        """x_p = beta theta_a (8), from the open position."""
        return float(self.parameters.values["beta"] * self.state[3])

    @property
    def normal_force(self) -> float:
        """F_n at the present state (:func:`_disk_pack_force` in floats: a CasADi call costs 100 us a sample)."""
        v = self._values
        d = max(0.0, v["beta"] * float(self.state[3]) - v["gap"])
        c = v["cushion_progression"]
        return float(v["k_p"] * d * (1 - c + c * d / v["cushion_compression"])
                     + v["k_stop"] * max(0.0, d - v["solid_compression"]))
