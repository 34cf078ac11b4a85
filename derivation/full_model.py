"""The full SECA model, eqs (1)-(10) of the paper, as sympy equations.

The trajectories are functions of time ``t``: motor current ``i_m``, motor angle ``theta_m`` and plate angle
``theta_a`` (speeds are their derivatives, omega = d theta / dt). The friction torques T_fm, T_fa of (2) are kept
as undefined functions of the speed here; their stick-slip form belongs to the plant model of the simulator.
The clutch torque (6) and normal force (9) hold in the positive slip phase with the disks in contact; the
paper's convention, kept here, counts theta_a from the contact point (F_n = k_p beta theta_a).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import symbols as s
from .cache import derived

i_m = sp.Function("i_m", real=True)(s.t)
theta_m_t = sp.Function("theta_m", real=True)(s.t)
theta_a_t = sp.Function("theta_a", real=True)(s.t)
omega_m_t = theta_m_t.diff(s.t)
omega_a_t = theta_a_t.diff(s.t)
T_fm = sp.Function("T_fm", real=True)
T_fa = sp.Function("T_fa", real=True)


def transmission_torque(theta_m: sp.Expr, theta_a: sp.Expr) -> sp.Expr:
    """T_a = k_a (theta_m / N_g - theta_a), eq (4): the torque of the compliant gear train."""
    return s.k_a * (theta_m / s.N_g - theta_a)


def wedge_force(normal_force: sp.Expr) -> sp.Expr:
    """F_p = F_n / cos(alpha), eq (7): the rack-and-pinion tooth force for a normal force F_n."""
    return normal_force / sp.cos(s.alpha)


def clutch_torque(mu: sp.Expr, normal_force: sp.Expr) -> sp.Expr:
    """T_c = mu R_c F_n, eq (6), positive slip phase."""
    return mu * s.R_c * normal_force


def beta_definition() -> sp.Expr:
    """beta = 2 r_p tan(alpha), eq (8): axial stroke per plate angle, x_p = beta theta_a."""
    return 2 * s.r_p * sp.tan(s.alpha)


def normal_force(theta_a: sp.Expr) -> sp.Expr:
    """F_n = k_p x_p = k_p beta theta_a, eq (9), theta_a counted from the contact point."""
    return s.k_p * s.beta * theta_a


@dataclass(frozen=True)
class FullModel:
    """Eqs (1a), (1b), (3), (5) and the derived (10); every equation is ``lhs - rhs = 0`` as ``sp.Eq``."""

    motor_electrical: sp.Eq  # (1a)
    motor_mechanical: sp.Eq  # (1b)
    plate_open: sp.Eq  # (3)
    plate_slip: sp.Eq  # (5)
    plate_slip_wedge: sp.Eq  # (10), derived from (5)-(9)


def self_energizing_torque_printed(normal_force_value: sp.Expr) -> sp.Expr:
    """The third right-hand term of (5): 2 r_p F_p sin(alpha) with F_p from (7)."""
    return 2 * s.r_p * wedge_force(normal_force_value) * sp.sin(s.alpha)


def self_energizing_torque(normal_force_value: sp.Expr) -> sp.Expr:
    """2 r_p F_p sin(alpha) = beta F_n: (7) and (8) turn the wedge term of (5) into that of (10).

    Derived, not assumed: the term with F_p = F_n / cos(alpha) of (7) must equal beta's definition (8) times
    F_n identically in alpha; the function checks that and raises if it does not hold.
    """
    printed = self_energizing_torque_printed(normal_force_value)
    if not _vanishes(printed - beta_definition() * normal_force_value):
        raise AssertionError(f"wedge term {printed} does not reduce to beta F_n")
    return s.beta * normal_force_value


def _vanishes(residual: sp.Expr) -> bool:
    """Whether a trigonometric residual is identically 0: tan = sin / cos and cancel (milliseconds), else
    ``simplify`` (a second of search) before answering no."""
    rational = sp.cancel(residual.subs(sp.tan(s.alpha), sp.sin(s.alpha) / sp.cos(s.alpha)))
    return rational == 0 or sp.simplify(residual) == 0


@derived
def full_model() -> FullModel:
    """Build (1a), (1b), (3), (5), and derive (10) from (5) with (6), (7), (9)."""
    u = s.u
    T_a = transmission_torque(theta_m_t, theta_a_t)
    F_n = normal_force(theta_a_t)
    motor_electrical = sp.Eq(s.L_m * i_m.diff(s.t) + s.R_m * i_m + s.k_m * omega_m_t, u)
    motor_mechanical = sp.Eq(s.J_m * omega_m_t.diff(s.t) + T_fm(omega_m_t) + T_a / s.N_g, s.k_t * i_m)
    plate_open = sp.Eq(s.J_a * omega_a_t.diff(s.t), T_a - T_fa(omega_a_t))
    plate_slip = sp.Eq(
        s.J_a * omega_a_t.diff(s.t),
        T_a + clutch_torque(s.mu, F_n) - self_energizing_torque_printed(F_n) - T_fa(omega_a_t),
    )
    plate_slip_wedge = sp.Eq(
        s.J_a * omega_a_t.diff(s.t),
        clutch_torque(s.mu, F_n) + T_a - self_energizing_torque(F_n) - T_fa(omega_a_t),
    )
    return FullModel(motor_electrical, motor_mechanical, plate_open, plate_slip, plate_slip_wedge)
