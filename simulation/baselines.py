"""The controllers of the free-space comparison (Table I): the generated variants (PD, SMC, ASMC, ASMC+DOB) and
the baseline a practitioner would use, a PD with model feedforward (:class:`FeedforwardPD`, Python only, not
generated: z of (21), J_bar and p of (19), the nominal phi_1, phi_2 of (22), the regressor of (24d))."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from seca.simulation.backends import Backend

VARIANTS = ("pd", "smc", "asmc", "asmc_dob")


#: the free-space (Table I) controllers: the generated variants and a PD with model feedforward (not generated,
#: :class:`FeedforwardPD`), what a practitioner would use
FREE_SPACE_CONTROLLERS = ("pd", "pd_ff", "smc", "asmc", "asmc_dob")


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
