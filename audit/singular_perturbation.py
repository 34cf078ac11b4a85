"""Full vs reduced model trajectories as L_m and J_a shrink (A1, A2 as singular perturbations), with CasADi.

The full model (1a), (1b), (3), (4) in free space (no contact) is integrated with CVODES (BDF, tolerances 1e-10)
beside the reduced model (18) with J_bar = J_m + J_a / N_g^2, both driven by the same open-loop voltage. The
friction torques of (2) are smoothed (tanh, width omega_s) so that both models are smooth ODEs. The plate's
Coulomb friction is set to 0 here: through the compliant gear train it winds the spring up by N_g T_ca / k_a of
motor angle before the plate slides, a presliding effect that A3 neglects and that no J_a -> 0 limit removes
(:func:`presliding_windup` reports its size); the plate's viscous friction stays, and the reduced model lumps it
as (17) does. Scaling L_m and J_a by eps = 1, 0.1, 0.01, Tikhonov's theorem predicts a trajectory error O(eps).
"""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Callable, Iterator

import casadi as ca
import numpy as np

from seca.errors import raise_if_interrupted

HORIZON_S = 0.4
SAMPLES = 401
SMOOTHING_SPEED = 0.5  # rad/s, width of the tanh friction
SCALES = (1.0, 0.1, 0.01)


def voltage(t: ca.SX, v_max: float) -> ca.SX:
    """An exciting open-loop command: a step to 40 % and a 5 Hz sine of 30 % of V_max."""
    return v_max * (0.4 + 0.3 * ca.sin(2 * np.pi * 5 * t))


def _friction(coulomb: float, viscous: float, speed: ca.SX, width: float) -> ca.SX:
    return coulomb * ca.tanh(speed / width) + viscous * speed


@contextlib.contextmanager
def messages_held() -> Iterator[None]:
    """CasADi's messages (written to Python's sys.stderr) held during the block and written after it, unless a
    Ctrl-C came: SUNDIALS then reports "rhs failed: KeyboardInterrupt" in two lines before the command's own one."""
    held, real = io.StringIO(), sys.stderr
    sys.stderr = held
    try:
        yield
    finally:
        sys.stderr = real
        raise_if_interrupted()
        real.write(held.getvalue())


def _integrate(state: ca.SX, rate: ca.SX, initial: list[float]) -> np.ndarray:
    grid = np.linspace(0.0, HORIZON_S, SAMPLES)
    integrator = ca.integrator("F", "cvodes", {"x": state, "ode": rate}, 0.0, grid[1:],
                               {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 200000})
    with messages_held():
        result = integrator(x0=initial)["xf"].full()
    return np.hstack([np.array(initial)[:, None], result])


def full_trajectory(v: dict[str, float], scale: float) -> np.ndarray:
    """theta_m(t) of the full model (1a), (1b), (3), (4) with L_m and J_a scaled."""
    t, i, theta_m, omega_m, theta_a, omega_a = (ca.SX.sym(n) for n in ("t", "i", "tm", "wm", "ta", "wa"))
    L_m, J_a = v["L_m"] * scale, v["J_a"] * scale
    T_a = v["k_a"] * (theta_m / v["N_g"] - theta_a)  # (4)
    rate = ca.vertcat(
        1.0,
        (voltage(t, v["V_max"]) - v["R_m"] * i - v["k_m"] * omega_m) / L_m,  # (1a)
        omega_m,
        (v["k_t"] * i - _friction(v["T_coulomb_m"], v["b_viscous_m"], omega_m, SMOOTHING_SPEED)
         - T_a / v["N_g"]) / v["J_m"],  # (1b)
        omega_a,
        (T_a - v["b_viscous_a"] * omega_a) / J_a,  # (3), plate Coulomb friction 0 (A3)
    )
    state = ca.vertcat(t, i, theta_m, omega_m, theta_a, omega_a)
    return _integrate(state, rate, [0.0] * 6)[2]


def reduced_trajectory(v: dict[str, float], J_bar: float, p: float, q: float) -> np.ndarray:
    """theta_m(t) of the reduced model (18) in free space (r = 0) with the given J_bar (19a), p (19b), q (19c)."""
    t, theta_m, omega_m = (ca.SX.sym(n) for n in ("t", "tm", "wm"))
    friction = v["T_coulomb_m"] * ca.tanh(omega_m / SMOOTHING_SPEED) + v["b_viscous_a"] / v["N_g"] ** 2 * omega_m
    rate = ca.vertcat(1.0, omega_m, (p * voltage(t, v["V_max"]) - q * omega_m - friction) / J_bar)
    return _integrate(ca.vertcat(t, theta_m, omega_m), rate, [0.0] * 3)[1]


def convergence_table(values: dict[str, float], reduced: dict[str, float],
                      J_bar_at: Callable[[float], float]) -> list[dict[str, float]]:
    """Max |theta_m,full - theta_m,reduced| over the horizon for each scale eps of (L_m, J_a); ``reduced`` holds
    p and q of the reduced model, ``J_bar_at(eps)`` its J_bar with J_a scaled by eps."""
    rows = []
    for scale in SCALES:
        reduced_theta = reduced_trajectory(values, J_bar_at(scale), reduced["p"], reduced["q"])
        full_theta = full_trajectory(values, scale)
        error = float(np.max(np.abs(full_theta - reduced_theta)))
        rows.append({"scale": scale, "error": error, "relative": error / float(np.max(np.abs(full_theta)))})
    return rows
