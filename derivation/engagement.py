"""The desired motor angle for a desired normal force, with the free stroke (docs/api.md).

The controller measures the motor angle from the fully open position; the disks touch after the free stroke
``gap`` of x_p. In that convention the static equilibrium is (9) with the stroke offset,
F_n = k_p (beta theta_a - gap), and the torque balance (12) with T_a from (4). Solving both for (theta_a,
theta_m) at F_n = F_nd gives the motor angle that produces F_nd; at F_nd = 0 it is the contact angle.
"""

from __future__ import annotations

import sympy as sp

from . import full_model as fm
from . import reduction
from . import symbols as s
from .cache import derived


@derived
def motor_angle_for_force() -> sp.Expr:
    """theta_md(mu, F_nd), open-position convention: the solution of (4), (9) with the gap, (12)."""
    T_a = sp.Symbol("T_a", real=True)
    balance = reduction.torque_balance(s.mu)
    equations = [
        s.F_nd - s.k_p * (s.beta * s.theta_a - s.gap),  # (9) with the free stroke
        (balance.lhs - balance.rhs).subs({T_a: fm.transmission_torque(s.theta_m, s.theta_a), s.F_n: s.F_nd}),
    ]
    matrix, rhs = sp.linear_eq_to_matrix(equations, [s.theta_a, s.theta_m])
    solution = matrix.LUsolve(rhs)
    return sp.factor(solution[1])


@derived
def contact_angle() -> sp.Expr:
    """The motor angle at which the disks first touch: theta_md at F_nd = 0."""
    return sp.factor(motor_angle_for_force().subs(s.F_nd, 0))
