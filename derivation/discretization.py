"""The discretization of the controller at T_s (Sec. IV-A, (47)): the exact zero-order-hold step of a first-order
low-pass and the sample-level alignment of the DOB's input and speed paths.

- Speed: the backward difference of theta through an exactly discretized (ZOH) first-order low-pass of time
  constant tau_omega; the DOB filters (47) are the exact ZOH of Q with tau_q: x_new = x + a (v - x) with
  a = 1 - exp(-T_s / tau) (:func:`zoh_coefficient`, derived by solving the filter's equation over one sample).
- DOB at the sample level (:func:`dob_alignment`): the change of the backward-difference speed over the last two
  samples is caused by the mean of the two voltages held over them. The speed estimate is that speed through a
  linear low-pass, so the DOB compares the change of the speed estimate with the same low-pass of
  (u_k-1 + u_k-2) / 2, and evaluates viscous, contact and friction-sign terms at t_k-1 through that low-pass
  too; pairing the speed estimate with u_k-1 alone reports (T_s / 2 + tau_omega) du/dt as disturbance.
- Adaptation: forward Euler followed by projection (clamping onto the bounds, the Euclidean projection onto the
  convex set, which never increases the distance to the true parameter), written in :mod:`.controller`.
"""

from __future__ import annotations

import sympy as sp

from . import symbols as s
from .cache import derived


@derived
def zoh_first_order_step() -> sp.Expr:
    """Exact ZOH step of tau x' = v - x over one sample: x(T) = x0 + (1 - exp(-T / tau)) (v - x0), by dsolve."""
    time, tau, v, x0 = sp.Symbol("time", positive=True), sp.Symbol("tau", positive=True), s.real("v"), s.real("x0")
    x = sp.Function("x")
    solution = sp.dsolve(sp.Eq(tau * x(time).diff(time), v - x(time)), x(time), ics={x(0): x0}).rhs
    return sp.simplify(solution.subs(time, s.T_s))


def zoh_coefficient(tau: sp.Expr) -> sp.Expr:
    """a = 1 - exp(-T_s / tau): the coefficient of (v - x0) in :func:`zoh_first_order_step`."""
    return _zoh_coefficient().subs(sp.Symbol("tau", positive=True), tau)


@derived
def _zoh_coefficient() -> sp.Expr:
    """:func:`zoh_coefficient` for the generic positive ``tau`` of :func:`zoh_first_order_step`, checked once."""
    v, x0 = s.real("v"), s.real("x0")
    step = zoh_first_order_step()
    coefficient = sp.simplify(sp.diff(step, v))
    if sp.simplify(step - (x0 + coefficient * (v - x0))) != 0:
        raise AssertionError("the ZOH step is not x0 + a (v - x0)")
    return coefficient


@derived
def dob_alignment() -> tuple[sp.Expr, sp.Expr]:
    """The sample-level inverse the DOB uses, derived: a body J theta'' = tau under torques held over each
    sample (tau_2 over [t_k-2, t_k-1], tau_1 over [t_k-1, t_k]), with v_k = (theta_k - theta_k-1) / T_s the
    backward-difference (mean) speed. Returns (residual, derived): residual is
    J (v_k - v_k-1) / T_s - (tau_1 + tau_2) / 2, which is identically 0, so the acceleration measured by the
    speed path belongs to the mean of the two held voltages, not to the last one alone (the difference is a
    lag of T_s / 2 between input and output paths: (T_s / 2) du/dt volts of false disturbance)."""
    inertia, T = sp.Symbol("J", positive=True), s.T_s
    theta0, omega0, tau_1, tau_2, t = (s.real(n) for n in ("theta_0", "omega_0", "tau_1", "tau_2", "t"))
    # theta over [t_k-2, t_k-1] under tau_2, then over [t_k-1, t_k] under tau_1 (solved, not assumed)
    theta = sp.Function("theta")
    first = sp.dsolve(sp.Eq(inertia * theta(t).diff(t, 2), tau_2), theta(t),
                      ics={theta(0): theta0, theta(t).diff(t).subs(t, 0): omega0}).rhs
    theta1, omega1 = first.subs(t, T), sp.diff(first, t).subs(t, T)
    second = sp.dsolve(sp.Eq(inertia * theta(t).diff(t, 2), tau_1), theta(t),
                       ics={theta(0): theta1, theta(t).diff(t).subs(t, 0): omega1}).rhs
    v_now = (second.subs(t, T) - theta1) / T  # v_k: theta_k - theta_k-1
    v_before = (theta1 - theta0) / T  # v_k-1: theta_k-1 - theta_k-2
    residual = sp.simplify(inertia * (v_now - v_before) / T - (tau_1 + tau_2) / 2)
    return residual, sp.Eq(inertia * (sp.Symbol("v_k") - sp.Symbol("v_{k-1}")) / T, (tau_1 + tau_2) / 2)
