"""Section II, the model and its reduction: the wedge term of (5) with (7), (8), (10); the singular-perturbation
limits A1 ((1a) -> (11)) and A2 ((10) -> (12), (14)); the time-scale separation and the convergence of the full
trajectories (1)-(10) to the reduced ones (18) on the hardware; the static relations (13)-(16b), r(mu) of (19d),
the reduced constants (19a)-(19c), and no self-locking (xi of (15b) over P_mu).
"""

from __future__ import annotations

import itertools

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict, identity, is_zero
from seca.audit.rules import TIME_SCALE_MARGIN
from seca.audit.singular_perturbation import convergence_table
from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation import time_scales

#: the reduced model must follow the full one within this fraction of the motion on the hardware itself
TRAJECTORY_TOLERANCE = 0.01


def check_wedge_torque(ctx: AuditContext) -> Verdict:
    """(5) -> (10): the premise wedge term (route A) equals 2 r_p F_p sin(alpha) with F_p of (7) written out in
    the audit (route B), with beta of (8)."""
    F = sp.Symbol("F_n", positive=True)
    residual = independent.wedge_term_from_geometry(F) - ctx.premises.wedge_term.subs(s.beta, fm.beta_definition())
    return identity("2 r_p F_p sin(alpha) = beta F_n with (7), (8)", residual,
                    sp.Eq(sp.Symbol("T_w"), ctx.premises.wedge_term))


def _static_balance(ctx: AuditContext) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Residuals of (9), (12) with (4) for the premise plate angle and normal force."""
    pr = ctx.premises
    nine, twelve = independent.static_residuals(pr.plate_angle, pr.normal_force_gain * s.theta_m)
    return nine, twelve, pr.xi - (s.beta - s.mu * s.R_c)


def check_static_relations(ctx: AuditContext) -> Verdict:
    """(13)-(16b): the premise theta_a and Phi satisfy (9) and (12) with (4) identically in mu, theta_m."""
    nine, twelve, xi = _static_balance(ctx)
    for name, residual in (("(9) F_n = k_p beta theta_a", nine), ("(12) torque balance", twelve),
                           ("(15b) xi = beta - mu R_c", xi)):
        if not is_zero(residual):
            return Verdict(False, f"{name} fails: residual {sp.simplify(residual)}")
    return Verdict(True, "theta_a (14) and F_n = Phi theta_m (16) satisfy (9) and (12) with (4); xi as (15b)",
                   sp.latex(sp.Eq(sp.Symbol("Phi"), ctx.premises.normal_force_gain)))


def check_reaction_stiffness(ctx: AuditContext) -> Verdict:
    """(19d): the premise r(mu) (route A) is the gear-train torque T_a / N_g per motor angle on the slow manifold
    of (10), derived in the audit (route B)."""
    pr = ctx.premises
    residual = pr.reaction_stiffness - independent.reaction_stiffness_from_layer()
    return identity("r theta_m = T_a / N_g", residual, sp.Eq(sp.Symbol("r"), pr.reaction_stiffness))


def check_reduced_constants(ctx: AuditContext) -> Verdict:
    """(19a)-(19c) from physics independent of the derivation: kinetic energy and the steady torque-speed line."""
    pr = ctx.premises
    omega, u = sp.symbols("omega u", real=True)
    kinetic = sp.Rational(1, 2) * s.J_m * omega**2 + sp.Rational(1, 2) * s.J_a * (omega / s.N_g) ** 2
    current = (u - s.k_m * omega) / s.R_m  # (1a) at di/dt = 0
    torque = s.k_t * current - s.b_viscous_m * omega  # available torque at constant speed
    residuals = {
        "J_bar from kinetic energy 1/2 J_bar omega^2": kinetic - sp.Rational(1, 2) * pr.J_bar * omega**2,
        "p u - q omega is the steady motor torque": torque - (pr.p * u - pr.q * omega),
    }
    for name, residual in residuals.items():
        if not is_zero(residual):
            return Verdict(False, f"{name}: residual {sp.simplify(residual)} (premise J_bar = {pr.J_bar})")
    return Verdict(True, "J_bar = J_m + J_a/N_g^2 (the print has J_a/N_g), p = k_t/R_m, q = k_t k_m/R_m + b_m",
                   sp.latex(sp.Eq(sp.Symbol(r"\bar{J}_m"), pr.J_bar)))


def check_a1_limit(ctx: AuditContext) -> Verdict:
    """A1: (1a) solved as an ODE (dsolve, route B) for constant u, omega from any i(0); as L_m -> 0+ at t > 0 the
    solution is the premise current (11) of the reduced model (route A), and its rate R_m / L_m -> oo."""
    limit, rate = independent.a1_current_limit()
    premise = ctx.premises.reduced_current.subs(fm.omega_m_t, sp.Symbol("omega_m", real=True))
    residual = limit - premise
    fast = sp.limit(rate, s.L_m, 0, "+") == sp.oo
    if not (is_zero(residual) and fast):
        return Verdict(False, f"lim L_m->0 of the solution of (1a) is {limit}, the premise current is {premise} "
                              f"(residual {sp.simplify(residual)}); boundary-layer rate {rate} -> oo: {fast}")
    return Verdict(True, f"i(t) of (1a) by dsolve tends to (u - k_m omega_m)/R_m as L_m -> 0+ (any i(0), t > 0), "
                         f"decay rate {rate} -> oo: the premise current (11)",
                   sp.latex(sp.Eq(sp.Symbol("i_m"), premise)))


def check_a2_limit(ctx: AuditContext) -> Verdict:
    """A2: the plate equation (10) of the full model as J_a -> 0 (route B: its stiffness -d rhs/d theta_a and the
    root of rhs = 0): the stiffness is k_a + xi k_p beta with the premise xi, and the slow manifold is the premise
    theta_a (14) (route A). The layer's stability (stiffness > 0) follows from xi > 0, a condition on the hardware
    checked by static.no_self_locking (a positive sum is not proved here again)."""
    stiffness, manifold = independent.plate_layer()
    residuals = {"stiffness k_a + xi k_p beta": stiffness - (s.k_a + ctx.premises.xi * s.k_p * s.beta),
                 "slow manifold (14)": manifold - ctx.premises.plate_angle}
    for name, residual in residuals.items():
        if not is_zero(residual):
            return Verdict(False, f"A2 {name}: residual {sp.simplify(residual)} (from (10): {stiffness}, "
                                  f"{manifold})")
    return Verdict(True, f"(10) with J_a -> 0: J_a theta_a'' = -({stiffness}) theta_a + ..., stiffness "
                         "k_a + xi k_p beta (stable where xi > 0: static.no_self_locking), slow manifold = (14)",
                   sp.latex(sp.Eq(sp.Symbol(r"\theta_a"), ctx.premises.plate_angle)))


def check_time_scales(ctx: AuditContext) -> Verdict:
    v = ctx.values
    electrical = ctx.number(time_scales.electrical_pole_rate())
    mechanical = ctx.number(time_scales.mechanical_pole_rate())
    plate = ctx.number(time_scales.plate_mode_rate())
    a1 = mechanical / electrical
    a2 = max(mechanical, 1 / v["tau_q"]) / plate
    ok = a1 <= TIME_SCALE_MARGIN and a2 <= TIME_SCALE_MARGIN
    return Verdict(ok, f"A1 ratio (q/J_bar)/(R_m/L_m) = {a1:.4g}, A2 ratio max(q/J_bar, 1/tau_q)/sqrt(k_a/J_a) = "
                       f"{a2:.4g} (limit {TIME_SCALE_MARGIN})")


def check_no_self_locking(ctx: AuditContext) -> Verdict:
    xi_low = ctx.number(ctx.premises.xi.subs(s.mu, s.mu_max))
    xi_high = ctx.number(ctx.premises.xi.subs(s.mu, s.mu_min))
    ok = min(xi_low, xi_high) > 0
    return Verdict(ok, f"xi(mu_max) = {xi_low:.6g} m/rad, xi(mu_min) = {xi_high:.6g} m/rad (xi affine in mu)")


def check_trajectories(ctx: AuditContext) -> Verdict:
    reduced = {name: ctx.number(getattr(ctx.premises, name)) for name in ("p", "q")}
    J_scaled = sp.Lambda(sp.Symbol("eps"), ctx.premises.J_bar.subs(s.J_a, s.J_a * sp.Symbol("eps")))
    table = convergence_table(ctx.values, reduced, lambda eps: ctx.number(J_scaled(eps)))
    errors = [row["error"] for row in table]
    decreasing = all(b < a for a, b in itertools.pairwise(errors))
    order = errors[-2] / errors[-1] if errors[-1] > 0 else float("inf")
    relative = table[0]["relative"]
    ok = decreasing and order > 3.0 and relative <= TRAJECTORY_TOLERANCE
    rows = "; ".join(f"scale {row['scale']:g}: max |theta_full - theta_reduced| = {row['error']:.3g} rad"
                     for row in table)
    return Verdict(ok, f"{rows} (error ratio per decade {order:.3g}, need > 3; on this hardware "
                       f"{100 * relative:.3g} % of the motion, need <= {100 * TRAJECTORY_TOLERANCE:g} %)")
