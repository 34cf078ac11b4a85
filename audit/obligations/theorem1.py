"""Section III up to Theorem 1, for the generated law: the error system (21)-(22), the closed loop (23)-(27),
dV/dt of V (34) along it with the adaptation laws (30), (32), (33) (the identity (34)-(36)), the inequality
(36)-(37) with the boundary layer (29), and the switching gain M of (36) against the worst |p d_h|.
"""

from __future__ import annotations

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict, identity, is_zero
from seca.audit.obligations.generated_step import _closed_loop_b, generated_law, generated_outputs, generated_rates
from seca.audit.proofs import prove
from seca.derivation import law
from seca.derivation import symbols as s


def check_error_system(ctx: AuditContext) -> Verdict:
    """(21)-(22): the error system the law is solved from, with the generated domega_mr (route A), equals
    J_bar dz/dt obtained by differentiating the generated z along the reduced model (18) (route B)."""
    out = generated_outputs(ctx)
    premise = ctx.premises.error_system.subs(law.domega_mr, out["domega_mr"])
    derived = law.J_bar * independent.error_rate_by_differentiation(out["z"])
    return identity("J_bar z' = phi1 sgn + phi2' omega + phi0 + r theta_c + J_bar domega_mr - p (u + d)",
                    premise - derived, sp.Eq(sp.Symbol(r"\bar{J}_m \dot z"), ctx.premises.error_system))


def check_control_law(ctx: AuditContext) -> Verdict:
    """(23)-(27): the generated u* (route A) substituted into dz/dt differentiated from the model (route B) gives
    (27): the estimation errors times their regressors, -K z - M sat(z), -p (d_l - d_hat) - p d_h."""
    target = ((law.phi1_true - law.phi1_hat) * law.s_omega + (law.phi2_true - law.phi2_hat) * law.omega
              + (law.r_true - law.r_hat) * law.theta_c + (law.phi0_true - law.phi0_hat) - law.K * law.z
              - law.M * law.sat_z - law.p_gain * (law.d_l - law.d_hat) - law.p_gain * law.d_h)
    return identity("closed loop (27)", _closed_loop_b(ctx) - target, sp.Eq(sp.Symbol("u"), generated_law(ctx)))


def check_adaptation_identity(ctx: AuditContext) -> Verdict:
    """(34)-(36): V of (34) (written in the audit) differentiated along the closed loop of the generated law
    (route B), d_l = d_hat. With the generated rates and the DOB attribution gains at 0 (the paper's (30), (32),
    (33)) dV/dt has no estimation-error terms: -K z^2 - M z sat(z) - p d_h z. With the composite terms as
    generated it has exactly one more: p d_hat sum_i (gamma_d,i / gamma_i) theta_tilde_i Q[Y_i] (the DOB-driven
    part, whose sign theorem1.composite settles)."""
    z_rate = _closed_loop_b(ctx).subs(law.d_l, law.d_hat) / law.J_bar
    claim = -law.K * law.z**2 - law.M * law.z * law.sat_z - law.p_gain * law.d_h * law.z
    plain_law = independent.lyapunov_rate(z_rate, generated_rates(ctx, composite=False)) - claim
    composite_term = law.p_gain * law.d_hat * sum(
        sp.Symbol(independent.DOB_GAINS[n], real=True) / sp.Symbol(independent.GAINS[n], real=True)
        * (sp.Symbol(independent.TRUE[n], real=True) - sp.Symbol(n, real=True)) * independent.regressor(n, True)
        for n in independent.ESTIMATES)
    full_law = independent.lyapunov_rate(z_rate, generated_rates(ctx)) - claim - composite_term
    for name, residual in (("paper's law (DOB gains 0)", plain_law), ("generated composite law", full_law)):
        if not is_zero(residual):
            return Verdict(False, f"{name}: dV/dt - (-K z^2 - M z sat(z) - p d_h z) leaves {sp.factor(residual)}")
    return Verdict(True, "dV/dt = -K z^2 - M z sat(z) - p d_h z for the paper's law; the generated composite law "
                         "adds exactly p d_hat sum (gamma_d,i / gamma_i) theta_tilde_i Q[Y_i]",
                   sp.latex(sp.Eq(sp.Symbol(r"\dot V"), claim)))


def check_theorem1_inequality(ctx: AuditContext) -> Verdict:
    """(37): dV/dt <= -K z^2 for all z and |p d_h| <= M with the sign law (the paper's (23)); with the continuous
    boundary layer (29) it holds wherever |z| (M - D) >= D delta, D = |p d_h| — outside a band of width
    delta D / (M - D) the argument is exact, inside it z is ultimately bounded."""
    z, D, K, M, delta, sigma = (sp.Symbol(n, real=True) for n in ("z", "D", "K", "M", "delta", "sigma"))
    v_dot_sign = -K * z**2 - M * sp.Abs(z) - D * z
    sign_law = prove(v_dot_sign <= -K * z**2, [sp.Abs(D) <= M])
    sat = generated_outputs(ctx)["sat_z"].subs({law.z: z, law.sigma: sigma, law.delta: delta})  # as generated
    v_dot_sat = -K * z**2 - M * z * sat - D * z
    band = [sp.Abs(z) * M >= sp.Abs(D) * (sigma + delta), sp.Abs(z) * (M - sp.Abs(D)) >= sp.Abs(D) * delta]
    sat_law = prove(v_dot_sat <= -K * z**2, [sp.Abs(D) < M, delta > 0, sigma > 0, *band])
    no_band = prove(v_dot_sat <= -K * z**2, [sp.Abs(D) < M, delta > 0, sigma > 0])
    D_value = worst_high_frequency_torque(ctx)
    v = ctx.values
    z_star = max(D_value * (v["sigma_z"] + v["delta_z"]) / v["M_z"], D_value * v["delta_z"] / (v["M_z"] - D_value))
    ok = sign_law.proved and sat_law.proved and not no_band.proved
    detail = (f"sign law: {sign_law.describe()}; boundary layer (29) for |z| >= z* = max(D (sigma + delta) / M, "
              f"D delta / (M - D)), D = |p d_h|: {sat_law.describe()}; inside the band: {no_band.describe()}; "
              f"on this hardware z* ~ {z_star:.3g} rad/s (ultimate bound of z, with the worst |p d_h| of "
              f"theorem1.switching_gain)")
    return Verdict(ok, detail, r"\dot V \le -K z^2")


def _lag_torque(ctx: AuditContext) -> float:
    """The armature-lag torque of (1a) (dsolve, route B) for the command slope lambda V_max."""
    return ctx.number(independent.armature_lag_torque().subs(sp.Symbol("ramp", positive=True),
                                                              sp.Symbol("lambda_z", real=True) * s.V_max))


def worst_high_frequency_torque(ctx: AuditContext) -> float:
    """Route B's worst |p d_h| over the admissible set: friction residual plus armature lag (N m)."""
    return independent.worst_friction_residual(ctx.values) + _lag_torque(ctx)


def check_switching_gain(ctx: AuditContext) -> Verdict:
    """(36): M as generated (route A) against the worst case of |p d_h| over the admissible set (route B): the
    largest residual of the hardware's friction (2) against the lumped (17) over sliding speeds and break-away
    levels in [T_coulomb, T_static], plus the armature-lag torque of (1a) by dsolve for the command slope
    lambda V_max (hypothesis: the command changes no faster)."""
    v = ctx.values
    friction = independent.worst_friction_residual(v)
    lag = _lag_torque(ctx)
    worst = friction + lag
    M = v["M_z"]
    return Verdict(worst <= M, f"M = {M:.4g} N m >= worst |p d_h| = {worst:.4g} N m (friction residual over the "
                               f"admissible set {friction:.4g} N m + armature lag {lag:.4g} N m at du/dt = "
                               f"lambda V_max)")
