"""The plant of eqs (1)-(10) as it was before the effects beyond the controller's model were added (a frozen copy
of simulation/plant.py at commit 0125b52): the reference that the plant with every effect switched off must
reproduce bit for bit (tests/simulation/test_plant_effects.py)."""

from __future__ import annotations

from functools import cache

import casadi as ca

PLANT_PARAMETERS = ("R_m", "L_m", "k_m", "k_t", "J_m", "T_coulomb_m", "T_static_m", "b_viscous_m", "N_g", "k_a",
                    "J_a", "T_coulomb_a", "T_static_a", "b_viscous_a", "beta", "k_p", "gap", "R_c", "mu",
                    "hysteresis", "omega_stick_m", "omega_stick_a", "d_torque")
STATE_NAMES = ("i_m", "theta_m", "omega_m", "theta_a", "omega_a")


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
    return ca.Function("baseline_plant_step", [x, u, h, par], [state])
