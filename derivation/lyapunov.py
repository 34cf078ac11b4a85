"""Lyapunov functions of the proofs as monitors: V (34), the bound -K z^2 of (37), and W (50).

They are functions of the controller state (z, the estimates) and of the truth (r, phi_1, phi_2', d_l), which only a
simulation or a bench with known parameters has. W is written in the unit-consistent form W = V + (gamma/2) d_tilde^2
(the paper's (50) adds an energy to a squared voltage); gamma = p / (c1 c2) is the weight that maximizes tau_q* in
the audit's invariant form of (48), with the audit's estimates of c1, c2 (:mod:`.obligations`).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import law
from . import symbols as s
from .cache import derived
from .controller import state

TRUTH_FIELDS = ("r", "phi1", "phi2", "d_l", "phi0")


def truth(name: str) -> sp.Symbol:
    """A field of the truth struct (``t->name`` in C, ``truth.name`` in NumPy)."""
    return sp.Symbol(f"truth_{name}", real=True)


@dataclass(frozen=True)
class MonitorFunction:
    name: str
    equations: str
    expression: sp.Expr
    uses_truth: bool
    description: str


def _on_state(expression: sp.Expr) -> sp.Expr:
    """Express a proof's function in the controller's state and the truth fields."""
    return expression.subs({
        law.z: state("z"), law.r_hat: state("r_hat"), law.phi1_hat: state("phi1_hat"), law.phi2_hat: state("phi2_hat"),
        law.d_hat: state("d_hat"), law.r_true: truth("r"), law.phi1_true: truth("phi1"), law.phi2_true: truth("phi2"),
        law.d_l: truth("d_l"), law.phi0_hat: state("phi0_hat"), law.phi0_true: truth("phi0"),
    })


def theorem2_estimates() -> tuple[sp.Expr, sp.Expr]:
    """c1 = (K + M / (sigma + delta)) / J_bar and c2 = (b_m + b_a / N_g^2) / p of (53)-(54), the estimates gamma_w
    is printed from; the audit (theorem2.tau_q) derives c2 independently as |dT_f/domega| / p of the friction
    model (2) and checks that the generated gamma_w equals p / (c1 c2)."""

    c1 = (law.K + law.M / (law.sigma + law.delta)) / law.J_bar
    c2 = (s.b_viscous_m + s.b_viscous_a / s.N_g**2) / law.p_gain
    return c1, c2


def gamma_definition() -> sp.Expr:
    """gamma = p / (c1 c2): the weight of d_tilde^2 in W that maximizes tau_q* in the invariant form of (48)."""
    c1, c2 = theorem2_estimates()
    return law.p_gain / (c1 * c2)


def w_dot_bound() -> sp.Expr:
    """The bound of (57) on dW/dt in the invariant form: Young's split with weight K and gamma = p / (c1 c2) give
    dW/dt <= -(K/2) z^2 - gamma (1/tau_q - 1/tau_q*) d_tilde^2, 1/tau_q* = c2 p / J_bar + 2 p c1 c2 / K."""

    c1, c2 = theorem2_estimates()
    inverse_tau_star = c2 * law.p_gain / law.J_bar + 2 * law.p_gain * c1 * c2 / law.K
    d_tilde = truth("d_l") - state("d_hat")
    gamma = sp.Symbol("gamma_w", real=True)
    return -(law.K / 2) * state("z") ** 2 - gamma * (1 / s.tau_q - inverse_tau_star) * d_tilde**2


@derived
def monitor_functions() -> tuple[MonitorFunction, ...]:
    V = _on_state(law.lyapunov_V())
    d_tilde = truth("d_l") - state("d_hat")
    return (
        MonitorFunction("lyapunov_V", "(34)", V, True,
                        "V = J_bar z^2/2 + (r - r_hat)^2/(2 epsilon) + (phi1 - phi1_hat)^2/(2 delta_1) "
                        "+ (phi2' - phi2_hat)^2/(2 delta_2) + (phi0 - phi0_hat)^2/(2 delta_0), at the last sample's z "
                        "and the current estimates"),
        MonitorFunction("lyapunov_V_bound", "(37)", -law.K * state("z") ** 2, False,
                        "the right-hand side -K z^2 of (37): dV/dt <= -K z^2 along the continuous-time loop"),
        MonitorFunction("lyapunov_W", "(50)", V + sp.Symbol("gamma_w", real=True) / 2 * d_tilde**2, True,
                        "W = V + (gamma/2) (d_l - d_hat)^2, the unit-consistent form of (50)"),
        MonitorFunction("lyapunov_W_bound", "(57)", w_dot_bound(), True,
                        "-(K/2) z^2 - gamma (1/tau_q - 1/tau_q*) (d_l - d_hat)^2: the bound of (57) on dW/dt in the "
                        "unit-invariant form (negative for tau_q < tau_q*)"),
    )
