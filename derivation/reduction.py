"""Reduction of the full model (1)-(10) under A1-A3 to the control model, eqs (11)-(19).

- A1 (fast electrics, L_m -> 0) turns (1a) into the algebraic (11).
- A2 (fast, small plate motion, J_a -> 0) turns (10) into the torque balance (12); A3 (presliding friction
  negligible) drops the plate friction from it, its effect on the motor side is lumped into T_f of (17).
- (4), (9) and (12) are linear in (theta_a, F_n) for a given theta_m: solving them gives the plate angle (14),
  the normal force (13), (16a)-(16b), and, through the gear-train torque T_a / N_g seen by the motor, the
  reaction stiffness r(mu) of (18), (19d).

Every relation is obtained by solving or differentiating the model; none is typed in. The paper's printed
forms are compared with these in the audit.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import full_model as fm
from . import symbols as s
from .cache import derived


@derived
def xi(mu: sp.Expr) -> sp.Expr:
    """xi(mu) = beta - mu R_c, eq (15b): the net wedge lever left after the clutch torque's self-energizing.

    Read off the torque balance (12), T_a = xi(mu) F_n: it is the factor of F_n once T_c = mu R_c F_n is moved
    to the wedge side.
    """
    T_a = sp.Symbol("T_a", real=True)
    rhs = torque_balance(mu).rhs
    if sp.simplify(rhs.diff(T_a) - 1) != 0 or sp.simplify(rhs.diff(T_a, 2)) != 0:
        raise AssertionError("torque balance (12) is not of the form T_a - xi F_n")
    return sp.expand(-rhs.diff(s.F_n))


@derived
def torque_balance(mu: sp.Expr) -> sp.Eq:
    """(12): 0 = mu R_c F_n + T_a - beta F_n, the quasi-static (J_a -> 0, A2) plate equation (10), T_fa dropped (A3).

    The transmission torque T_a is kept as a symbol so that the balance reads as printed.
    """
    model = fm.full_model()
    T_a = sp.Symbol("T_a", real=True)
    rhs = model.plate_slip_wedge.rhs
    rhs = rhs.subs(fm.T_fa(fm.omega_a_t), 0)
    rhs = rhs.subs(fm.normal_force(fm.theta_a_t), s.F_n)
    rhs = rhs.subs(fm.transmission_torque(fm.theta_m_t, fm.theta_a_t), T_a).subs(s.mu, mu)
    lhs = sp.limit(model.plate_slip_wedge.lhs, s.J_a, 0)
    return sp.Eq(lhs, sp.expand(rhs))


def k_b(mu: sp.Expr) -> sp.Expr:
    """k_b(mu) = xi(mu) k_p beta, eq (15a): the wedge's reaction stiffness on the plate angle."""
    return xi(mu) * s.k_p * s.beta


@dataclass(frozen=True)
class StaticSolution:
    """The solution of (4), (9), (12) for the plate angle and the normal force, linear in theta_m."""

    plate_angle: sp.Expr  # theta_a(mu, theta_m), (14)
    normal_force: sp.Expr  # F_n(mu, theta_m), (13) / (16a)


@derived
def static_solution() -> StaticSolution:
    """Solve (9) F_n = k_p beta theta_a and (12) with T_a from (4) for (theta_a, F_n), by linear algebra.

    ``linear_eq_to_matrix`` + ``LUsolve`` takes milliseconds where ``solve`` takes tens of seconds.
    """
    T_a_value = fm.transmission_torque(s.theta_m, s.theta_a)
    T_a = sp.Symbol("T_a", real=True)
    balance = torque_balance(s.mu)
    equations = [
        sp.Eq(s.F_n, fm.normal_force(s.theta_a)),  # (9)
        sp.Eq(balance.lhs, balance.rhs.subs(T_a, T_a_value)),  # (12) with (4)
    ]
    matrix, rhs = sp.linear_eq_to_matrix([e.lhs - e.rhs for e in equations], [s.theta_a, s.F_n])
    solution = matrix.LUsolve(rhs)
    return StaticSolution(plate_angle=sp.factor(solution[0]), normal_force=sp.factor(solution[1]))


@derived
def plate_angle(mu: sp.Expr, theta_m: sp.Expr) -> sp.Expr:
    """theta_a = k_a theta_m / (N_g (k_b(mu) + k_a)), eq (14), from the solution of (4), (9), (12)."""
    return static_solution().plate_angle.subs({s.mu: mu, s.theta_m: theta_m})


@derived
def normal_force_gain(mu: sp.Expr) -> sp.Expr:
    """Phi(mu) = F_n / theta_m, eqs (16a)-(16b): the normal force per motor angle (from the contact point)."""
    return sp.factor(sp.cancel(static_solution().normal_force / s.theta_m)).subs(s.mu, mu)


@derived
def reaction_stiffness(mu: sp.Expr) -> sp.Expr:
    """r(mu), eq (19d): the motor-side reaction T_a / N_g per motor angle, with theta_a from (14).

    Substituting (14) into the gear-train torque (4) seen by the motor in (1b) gives r(mu) theta_m of (18).
    """
    torque_on_motor = fm.transmission_torque(s.theta_m, plate_angle(s.mu, s.theta_m)) / s.N_g
    return sp.factor(sp.cancel(torque_on_motor / s.theta_m)).subs(s.mu, mu)


@derived
def w_definition() -> sp.Expr:
    """w = k_a / N_g**2, eq (19a): r(mu) -> w as the wedge becomes rigid (k_b -> oo); derived as that limit."""
    k_b_symbol = sp.Symbol("k_b", positive=True)
    r_in_k_b = sp.factor(reaction_stiffness(s.mu).subs(s.beta, k_b_symbol / (xi(s.mu) * s.k_p)))
    return sp.limit(r_in_k_b, k_b_symbol, sp.oo)


@dataclass(frozen=True)
class ReducedModel:
    """The reduced motor equation (18): J_bar omega' + q omega + T_f(omega) + r(mu) theta_m = p (u + d)."""

    J_bar: sp.Expr  # (19a)
    p: sp.Expr  # (19b)
    q: sp.Expr  # (19c)
    coulomb_friction: sp.Expr  # phi_1 of (17) for the lumped Coulomb friction
    viscous_friction: sp.Expr  # phi_2 of (17): viscous friction not already in q
    equation: sp.Eq  # (18) with d = 0


@derived
def reduced_model() -> ReducedModel:
    """Derive (18)-(19c) from (1a), (1b), (3): A1 (L_m -> 0) and a rigid free-space transmission.

    In free space (F_n = 0) the plate is driven through the gear train only; with the transmission rigid on the
    slow time scale, theta_a = theta_m / N_g, so (3) gives T_a = J_a theta_m'' / N_g + T_fa. Substituting into
    (1b) and (11) into the current collects J_bar (19a), p (19b), q (19c) and the friction lumped on the motor
    shaft: T_fm + T_fa / N_g, with each friction torque Coulomb + viscous as in (2).
    """
    model = fm.full_model()
    omega = sp.Symbol("omega_m", real=True)
    accel = sp.Symbol("omega_m_dot", real=True)
    sgn = sp.Symbol("sgn_omega_m", real=True)
    # (11): A1, L_m -> 0 in (1a), solved for the current.
    current = sp.solve(model.motor_electrical.subs(s.L_m, 0), fm.i_m)[0]
    # rigid free-space kinematics and the plate equation (3) solved for T_a
    T_a = sp.Symbol("T_a", real=True)
    plate = model.plate_open.rhs.subs(fm.transmission_torque(fm.theta_m_t, fm.theta_a_t), T_a)
    plate = sp.Eq(model.plate_open.lhs, plate).subs(fm.theta_a_t, fm.theta_m_t / s.N_g).doit()
    T_a_value = sp.solve(plate, T_a)[0]
    friction_m = s.T_coulomb_m * sgn + s.b_viscous_m * omega
    friction_a = s.T_coulomb_a * sgn + s.b_viscous_a * omega / s.N_g
    lhs = s.J_m * accel + friction_m + T_a_value / s.N_g
    lhs = lhs.subs(fm.T_fa(fm.omega_m_t / s.N_g), friction_a)
    lhs = lhs.subs(fm.theta_m_t.diff(s.t, 2), accel).subs(fm.theta_m_t.diff(s.t), omega)
    rhs = (s.k_t * current).subs(fm.omega_m_t, omega)
    balance = sp.expand(lhs - rhs)  # = 0
    J_bar = balance.coeff(accel)
    p = -balance.coeff(s.u)
    q = sp.expand(balance.coeff(omega) - s.b_viscous_a / s.N_g**2)
    coulomb = balance.coeff(sgn)
    viscous = s.b_viscous_a / s.N_g**2
    r_theta = reaction_stiffness(s.mu) * s.theta_m
    equation = sp.Eq(J_bar * accel + q * omega + coulomb * sgn + viscous * omega + r_theta, p * s.u)
    return ReducedModel(J_bar=J_bar, p=p, q=q, coulomb_friction=coulomb, viscous_friction=viscous,
                        equation=equation)
