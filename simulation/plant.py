"""The full-order SECA plant, eqs (1)-(10), as a CasADi fixed-step integrator.

States x = (i_m, theta_m, omega_m, theta_a, omega_a), angles from the fully open position. Effects:

- motor electrics with inductance (1a), back-EMF, torque constant (1b);
- friction (2) on the motor and on the plate as a **Karnopp** model: outside a band |omega| < omega_stick the
  friction is Coulomb + viscous (with a +/- hysteresis factor, the "+"/"-" subscripts of (2)); inside the band it
  balances the other torques up to the static level T_static (stick) and is T_static sgn(torque) beyond (break
  away). Karnopp is chosen over LuGre because (2) is itself a Karnopp-type law and it needs no extra state; the
  band is narrow enough that the results do not depend on it (:func:`seca.simulation.simulate.stick_band`, measured),
  independent of the encoder;
- the compliant transmission (4), the plate inertia (3)/(5), the disk pack contact after the free stroke
  (F_n = k_p max(0, beta theta_a - gap), eq (9) with the gap), the self-energizing torque mu R_c F_n - beta F_n
  of (10) in the positive slip phase;
- the voltage is applied by zero-order hold over each sample; the integrator is classical RK4 with a fixed step
  T_s / substeps (generated once as a CasADi function of (x, u, parameters)).

Encoder quantization and voltage saturation are applied by the simulator around this plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import casadi as ca
import numpy as np

PLANT_PARAMETERS = ("R_m", "L_m", "k_m", "k_t", "J_m", "T_coulomb_m", "T_static_m", "b_viscous_m", "N_g", "k_a",
                    "J_a", "T_coulomb_a", "T_static_a", "b_viscous_a", "beta", "k_p", "gap", "R_c", "mu",
                    "hysteresis", "omega_stick_m", "omega_stick_a", "d_torque")
STATE_NAMES = ("i_m", "theta_m", "omega_m", "theta_a", "omega_a")


@dataclass(frozen=True)
class PlantParameters:
    """The true plant: the hardware's values, possibly changed by the scenario's model mismatch."""

    values: dict[str, float]
    substeps: int = 20
    sample_time: float = 1e-3

    def vector(self) -> np.ndarray:
        return np.array([self.values[name] for name in PLANT_PARAMETERS], dtype=float)


def _karnopp(omega: ca.SX, other_torque: ca.SX, coulomb: ca.SX, static: ca.SX, viscous: ca.SX, band: ca.SX,
             hysteresis: ca.SX, inertia: ca.SX, settle: ca.SX) -> ca.SX:
    """Friction torque opposing motion: Coulomb (times 1 +- hysteresis by direction) + viscous outside the band;
    inside it, the torque that holds the body (clamped to the static level), plus the torque J omega / settle that
    brings the residual speed inside the band to rest over ``settle`` seconds (a stuck body does not drift)."""
    moving = (coulomb * (1 + hysteresis * ca.sign(omega)) * ca.sign(omega) + viscous * omega)
    sticking = ca.fmin(ca.fmax(other_torque + inertia * omega / settle, -static), static)
    return ca.if_else(ca.fabs(omega) > band, moving, sticking)


@cache
def _step_function(substeps: int) -> ca.Function:
    x = ca.SX.sym("x", 5)
    u = ca.SX.sym("u")
    h = ca.SX.sym("h")
    par = ca.SX.sym("par", len(PLANT_PARAMETERS))
    v = {name: par[k] for k, name in enumerate(PLANT_PARAMETERS)}
    settle = substeps * h / 5  # T_s / 5: the stick model's settling time, the same for any step size

    def rate(state: ca.SX) -> ca.SX:
        i, theta_m, omega_m, theta_a, omega_a = (state[k] for k in range(5))
        T_a = v["k_a"] * (theta_m / v["N_g"] - theta_a)  # (4)
        F_n = v["k_p"] * ca.fmax(0, v["beta"] * theta_a - v["gap"])  # (9) with the free stroke
        motor_drive = v["k_t"] * i - T_a / v["N_g"] + v["d_torque"]
        T_fm = _karnopp(omega_m, motor_drive, v["T_coulomb_m"], v["T_static_m"], v["b_viscous_m"],
                        v["omega_stick_m"], v["hysteresis"], v["J_m"], settle)
        plate_drive = T_a + v["mu"] * v["R_c"] * F_n - v["beta"] * F_n  # (10)
        T_fa = _karnopp(omega_a, plate_drive, v["T_coulomb_a"], v["T_static_a"], v["b_viscous_a"],
                        v["omega_stick_a"], v["hysteresis"], v["J_a"], settle)
        return ca.vertcat(
            (u - v["R_m"] * i - v["k_m"] * omega_m) / v["L_m"],  # (1a)
            omega_m,
            (motor_drive - T_fm) / v["J_m"],  # (1b)
            omega_a,
            (plate_drive - T_fa) / v["J_a"],  # (3), (5), (10)
        )

    state = x
    for _ in range(substeps):
        k1 = rate(state)
        k2 = rate(state + h / 2 * k1)
        k3 = rate(state + h / 2 * k2)
        k4 = rate(state + h * k3)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("seca_plant_step", [x, u, h, par], [state])


@dataclass
class Plant:
    parameters: PlantParameters
    state: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        self._step = _step_function(self.parameters.substeps)
        self._vector = self.parameters.vector()
        self._h = self.parameters.sample_time / self.parameters.substeps

    def advance(self, voltage: float) -> None:
        """One sample T_s under a constant (zero-order held) voltage."""
        self.state = np.asarray(self._step(self.state, voltage, self._h, self._vector)).reshape(5)

    @property
    def theta_m(self) -> float:
        return float(self.state[1])

    @property
    def stroke(self) -> float:
        """x_p = beta theta_a (8), from the open position."""
        return float(self.parameters.values["beta"] * self.state[3])

    @property
    def normal_force(self) -> float:
        v = self.parameters.values
        return float(v["k_p"] * max(0.0, v["beta"] * self.state[3] - v["gap"]))
