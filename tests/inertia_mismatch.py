"""The reduced model (18) with a true inertia unlike the controller's, and a first-order ZOH filter (shared by
the closed-loop and the plant-effect tests)."""

from __future__ import annotations

import numpy as np
from reduced_plant import ReducedPlant


class InertiaMismatchPlant(ReducedPlant):
    """The reduced model (18) with the true inertia (1 + excess) J_bar and the nominal damping; friction, if any,
    of exactly the controller's regressor shape phi_1 omega / max(|omega|, omega_eps) (24d)."""

    excess: float = 0.2

    def _rate(self, x: np.ndarray, u: float) -> np.ndarray:
        p = self.params
        theta, omega = x
        friction = self.phi1 * omega / max(abs(omega), p.omega_eps) + (self.phi2 - p.q_damping) * omega
        reaction = self.r * max(0.0, theta - p.theta_m_contact)
        acceleration = (p.p_gain * u - p.q_damping * omega - friction - reaction) / p.J_m_bar
        return np.array([omega, acceleration / (1.0 + self.excess)])


def first_order_zoh(signal: np.ndarray, coefficient: float) -> np.ndarray:
    out, state = np.zeros_like(signal), 0.0
    for k, value in enumerate(signal):
        state += coefficient * (value - state)
        out[k] = state
    return out
