"""The reduced model (18) as a test plant: J_bar omega' = p (u + d) - q omega - T_f(omega) - r(mu) theta_c.

Integrated with classical RK4 at T_s / 10 between controller samples (zero-order hold on u), optional encoder
quantization. Friction is phi_1 tanh(omega / 0.05) + (phi_2' - q) omega, smooth so RK4 keeps its order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ReducedPlant:
    params: object
    mu: float
    phi1: float
    phi2: float  # phi_2' = phi_2 + q
    r: float
    disturbance: float = 0.0  # d_l, volts
    quantize: bool = True
    substeps: int = 10

    def __post_init__(self) -> None:
        self.x = np.zeros(2)

    def _rate(self, x: np.ndarray, u: float) -> np.ndarray:
        p = self.params
        theta, omega = x
        friction = self.phi1 * np.tanh(omega / 0.05) + (self.phi2 - p.q_damping) * omega
        reaction = self.r * max(0.0, theta - p.theta_m_contact)
        return np.array([omega, (p.p_gain * (u + self.disturbance) - p.q_damping * omega - friction - reaction)
                         / p.J_m_bar])

    def advance(self, u: float) -> None:
        dt = self.params.T_s / self.substeps
        for _ in range(self.substeps):
            k1 = self._rate(self.x, u)
            k2 = self._rate(self.x + dt / 2 * k1, u)
            k3 = self._rate(self.x + dt / 2 * k2, u)
            k4 = self._rate(self.x + dt * k3, u)
            self.x = self.x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def measure(self) -> float:
        resolution = self.params.encoder_resolution
        return float(np.round(self.x[0] / resolution) * resolution) if self.quantize else float(self.x[0])


class SecondOrderReference:
    """theta_md from a critically damped 2nd-order filter of a target (the paper's nonlinear filter [38] role)."""

    def __init__(self, natural_frequency: float, sample_time: float) -> None:
        self.wn, self.dt = natural_frequency, sample_time
        self.position = self.speed = self.acceleration = 0.0

    def next(self, target: float) -> tuple[float, float, float]:
        self.acceleration = self.wn**2 * (target - self.position) - 2 * self.wn * self.speed
        self.position += self.dt * self.speed
        self.speed += self.dt * self.acceleration
        return self.position, self.speed, self.acceleration


def closed_loop(module, variant: str, plant: ReducedPlant, seconds: float, target, engage_at: float | None = None,
                params=None):
    """Run the generated NumPy controller on the plant; ``target(t, controller)`` gives the angle to reach.

    Returns a :class:`Trace` of arrays.
    """
    params = params or module.DEFAULT_PARAMS
    controller = module.Controller(params=params, variant=variant)
    reference = SecondOrderReference(30.0, params.T_s)
    log = []
    for k in range(round(seconds / params.T_s)):
        t = k * params.T_s
        if engage_at is not None and t >= engage_at:
            controller.set_mode(2)
        theta_md, dtheta_md, ddtheta_md = reference.next(target(t, controller))
        theta_at_sample = plant.x[0]  # theta_m(t_k), the instant theta_md(t_k) refers to
        u = float(controller.step(plant.measure(), theta_md, dtheta_md, ddtheta_md))
        plant.advance(u)
        log.append((t, theta_at_sample, theta_md, u, float(controller.mu_hat), float(controller.state.z)))
    return Trace(*np.array(log).T)


@dataclass(frozen=True)
class Trace:
    time: np.ndarray
    theta: np.ndarray
    theta_md: np.ndarray
    u: np.ndarray
    mu_hat: np.ndarray
    z: np.ndarray
