"""The audit's obligations: one per derivation step and proof condition of the paper, each a check that fails.

An :class:`Obligation` has an id, the paper's equation numbers, a kind and a check. The check re-derives its
relation from the model and compares it with the premise the generated code uses (:mod:`.premises`); where the
relation is an inequality it is proved for all reals with z3 (:mod:`.proofs`); where it depends on numbers it is
evaluated on the hardware. Kinds:

- ``identity``: an equality of expressions, shown by simplification to zero;
- ``inequality``: a real inequality, proved for all reals (z3), with the hypotheses stated;
- ``limit``: a singular-perturbation limit (A1, A2) and its stability;
- ``numeric``: a check on the hardware's numbers (with any estimate labelled as such);
- ``units``: dimensional consistency.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp
from pint import DimensionalityError, Quantity

from seca.audit.rules import TIME_SCALE_MARGIN
from seca.derivation import (
    constants,
    discretization,
    evaluation,
    exports,
    friction_estimate,
    gains,
    law,
    reduction,
    time_scales,
)
from seca.derivation import controller as c
from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation.cache import derived
from seca.hardware.fields import FIELDS, gain_fields
from seca.hardware.units import unit_registry

from . import independent, singular_perturbation
from .premises import Premises
from .premises import _reduced_current as _reduced_current_premise
from .proofs import ProofResult, plain, prove
from .singular_perturbation import convergence_table

KINDS = ("identity", "inequality", "limit", "numeric", "units")
STATUSES = ("proved", "evidenced", "not covered")
#: the reduced model must follow the full one within this fraction of the motion on the hardware itself
TRAJECTORY_TOLERANCE = 0.01


@dataclass(frozen=True)
class Verdict:
    passed: bool
    detail: str
    derivation: str = ""  # LaTeX of what was derived or proved


@dataclass(frozen=True)
class AuditContext:
    """What a check may use: the hardware values (SI, gains included), and the premises under audit."""

    values: dict[str, float]
    premises: Premises = field(default_factory=Premises)

    def values_derived(self, name: str) -> float:
        """A derived constant of seca.derivation.exports on this hardware."""
        (constant,) = [k for k in exports.derived_constants() if k.name == name]
        return self.number(constant.expression)

    def number(self, expression: sp.Expr) -> float:
        return float(evaluation.evaluate(expression, self.values))


@dataclass(frozen=True)
class Obligation:
    id: str
    equations: str
    kind: str
    title: str
    check: Callable[[AuditContext], Verdict]
    hardware: bool = False  # depends on the hardware's numbers (run by `seca generate` too)
    #: what the generated code computes (route A) and the independent derivation it is compared with (route B)
    route_a: str = ""
    route_b: str = ""
    #: "proved" (identically, or for all reals, or exactly on the hardware's numbers under stated hypotheses),
    #: "evidenced" (numbers, trajectories, estimates: evidence, not proof), "not covered"
    status: str = "proved"
    #: the callables of each route (the registry test checks that they differ and that neither calls the other)
    calls_a: tuple[Callable[..., object], ...] = ()
    calls_b: tuple[Callable[..., object], ...] = ()


def is_zero(expression: sp.Expr) -> bool:
    return sp.simplify(sp.expand(expression)) == 0


def identity(name: str, residual: sp.Expr, derived: sp.Expr) -> Verdict:
    if is_zero(residual):
        return Verdict(True, f"{name}: the residual simplifies to 0", sp.latex(derived))
    return Verdict(False, f"{name}: residual {sp.simplify(residual)} != 0", sp.latex(derived))


# --- section II: the model and its reduction -------------------------------------------------------------------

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


# --- route A: the generated step, read back as continuous-time expressions -----------------------------------

#: the safety layer's limited reference (safety.reference_limits) read as the reference itself: the proofs
#: hold for a reference inside its limits; outside them the sample is DEGRADED, listed under NOT_PROVED
_REFERENCE_INSIDE_LIMITS = {sp.Symbol(f"{name}_l", real=True): sp.Symbol(name, real=True)
                            for name in ("theta_md", "dtheta_md", "ddtheta_md")}


def generated_outputs(ctx: AuditContext) -> dict[str, sp.Expr]:
    """Route A: every local of the discrete step as generated (the stages codegen prints), by name, with the
    reference inside its limits (:data:`_REFERENCE_INSIDE_LIMITS`)."""
    return {name: expression.xreplace(_REFERENCE_INSIDE_LIMITS)
            for stage in ctx.premises.discrete_stages for name, expression in stage.outputs}


def _on_continuous(expression: sp.Expr) -> sp.Expr:
    """A generated expression with its state fields and this sample's new filter values read as the continuous
    signals of the proofs (state_r_hat -> r_hat, d_hat_new -> d_hat, theta_c_f_new -> theta_c_f, ...)."""
    names = {sym.name for sym in expression.free_symbols}
    mapping = {sp.Symbol(n, real=True): sp.Symbol(n[len("state_"):], real=True) for n in names
               if n.startswith("state_")}
    mapping.update({sp.Symbol(n, real=True): sp.Symbol(n[:-len("_new")], real=True) for n in names
                    if n.endswith("_new")})
    return expression.xreplace(mapping)


def generated_law(ctx: AuditContext) -> sp.Expr:
    """Route A: u* of the generated control stage (model on, below the voltage limit), with the composite DOB
    term's d_hat and phi0_hat as generated; domega_mr and z replaced by their generated stages."""
    out = generated_outputs(ctx)
    law = _on_continuous(out["u_star"]).subs(sp.Symbol("model_on", real=True), 1)
    return law.subs(sp.Symbol("domega_mr", real=True), out["domega_mr"])


def _euler_argument(update: sp.Expr, estimate: str) -> sp.Expr:
    """The argument of the projection Min(Max(x, lower), upper) of a generated update: the Euler step x."""
    candidates = [a for a in sp.preorder_traversal(update) if isinstance(a, sp.Expr) and not isinstance(
        a, (sp.Min, sp.Max)) and a.has(sp.Symbol(f"state_{estimate}", real=True)) and a.has(s.T_s)]
    if not candidates:
        raise ValueError(f"the generated update of {estimate} has no Euler step: {update}")
    return candidates[0]


def generated_rates(ctx: AuditContext, composite: bool = True) -> dict[str, sp.Expr]:
    """Route A: d(estimate)/dt of each generated update: the Euler step's T_s coefficient, gates open;
    without ``composite`` the DOB attribution gains are 0 (the paper's laws (30), (32), (33))."""
    out = generated_outputs(ctx)
    gates = {sp.Symbol(g, real=True): 1 for g in ("engage_gate", "adapt_gate", "offset_gate")}
    rates = {}
    for name in independent.ESTIMATES:
        step = _euler_argument(out[f"{name}_new"], name)
        rate = _on_continuous(sp.diff(step, s.T_s)).subs(gates)
        if not composite:
            rate = rate.subs({sp.Symbol(g, real=True): 0 for g in independent.DOB_GAINS.values()})
        rates[name] = sp.expand(rate)
    return rates


def _closed_loop_b(ctx: AuditContext) -> sp.Expr:
    """J_bar z' with z' differentiated from the generated z (route B) under the generated law (route A)."""
    z_rate = independent.error_rate_by_differentiation(generated_outputs(ctx)["z"])
    return sp.expand(law.J_bar * z_rate.subs(s.u, generated_law(ctx)))


# --- section III: error system, control law, adaptation --------------------------------------------------------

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
              + (law.r_true - law.r_hat) * law.theta_c + (law.phi0_true - law.phi0_hat)
              - law.K * law.z - law.M * law.sat_z - law.p_gain * (law.d_l - law.d_hat) - law.p_gain * law.d_h)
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


def check_projection(ctx: AuditContext) -> Verdict:
    """(30)-(31): r(mu) is monotone on [mu_min, mu_max] (its derivative keeps its sign at both ends and mu(r) has
    no pole in [r_min, r_max]: a Moebius function), so r_hat in [r(mu_max), r(mu_min)] keeps mu_hat in
    [mu_min, mu_max], where xi > 0 on the hardware."""
    dmu_dr, pole_expression = _mu_of_r_slope_and_pole(ctx.premises.mu_from_r)
    ends = [ctx.number(dmu_dr.subs(s.r_hat, sp.Symbol(bound, real=True))) for bound in ("r_min", "r_max")]
    pole = ctx.number(pole_expression)
    r_min, r_max = ctx.values_derived("r_min"), ctx.values_derived("r_max")
    monotone = all(x < 0 for x in ends) and not (r_min <= pole <= r_max)
    self_lock = check_no_self_locking(ctx)
    ok = monotone and self_lock.passed
    return Verdict(ok, f"dmu/dr at r_min, r_max = {ends[0]:.4g}, {ends[1]:.4g}, pole of mu(r) at r = {pole:.4g} "
                       f"outside [{r_min:.4g}, {r_max:.4g}]; {self_lock.detail}",
                   sp.latex(sp.Eq(sp.Symbol(r"\hat\mu"), ctx.premises.mu_from_r)))


@derived
def _mu_of_r_slope_and_pole(mu_from_r: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """dmu/dr of the premise mu(r) (25) and the r of its pole (the root of its denominator), derived once each."""
    return sp.diff(mu_from_r, s.r_hat), sp.solve(sp.fraction(sp.together(mu_from_r))[1], s.r_hat)[0]


def check_mu_hat_rate(ctx: AuditContext) -> Verdict:
    """(39)-(44): with mu_hat(t) following the premise rate (route A), d/dt r(mu_hat) equals d r_hat/dt, with
    r(mu) derived from (10) in the audit (route B, chain rule)."""
    r = independent.reaction_stiffness_from_layer()
    residual = sp.diff(r, s.mu).subs(s.mu, s.mu_hat) * ctx.premises.mu_hat_rate - s.r_hat_rate
    return identity("r'(mu_hat) mu_hat_dot = r_hat_dot", residual,
                    sp.Eq(sp.Symbol(r"\dot{\hat\mu}"), ctx.premises.mu_hat_rate))


def check_mu_inverse(ctx: AuditContext) -> Verdict:
    """(25): the premise mu(r) (route A) inverts r(mu) of (10) derived in the audit (route B)."""
    residual = ctx.premises.mu_from_r.subs(s.r_hat, independent.reaction_stiffness_from_layer()) - s.mu
    return identity("mu(r(mu)) = mu", residual, sp.Eq(sp.Symbol(r"\hat\mu"), ctx.premises.mu_from_r))


def check_dob(ctx: AuditContext) -> Verdict:
    """(45)-(47): the generated Q-filter (route A: a_q as printed, and the stage x + a_q (v - x)) against the
    continuous Q(s) = 1/(tau_q s + 1) discretized by the matrix exponential (route B); Q(0) = 1 and properness
    from the state-space realization's transfer function."""
    out = generated_outputs(ctx)
    a_q = sp.Symbol("a_q", real=True)
    structure = [name for name, state_name, signal in (
        ("omega_f_new", "omega_f", law.omega), ("theta_c_f_new", "theta_c_f", sp.Symbol("theta_c_path_new", real=True)),
        ("s_omega_f_new", "s_omega_f", sp.Symbol("s_omega_path_new", real=True)))
        if not is_zero(out[name] - (c.state(state_name) + a_q * (signal - c.state(state_name))))]
    coefficient = ctx.number(ctx.premises.q_filter_coefficient)
    A_d, B_d = independent.zoh_by_matrix_exponential(ctx.values["tau_q"], ctx.values["T_s"])
    error = max(abs(B_d - coefficient), abs(A_d - (1 - coefficient)))
    Q = independent.q_transfer_function()
    sv = sp.Symbol("s")
    dc_gain = sp.limit(Q, sv, 0)
    numerator, denominator = sp.fraction(sp.together(Q * sv))
    proper = sp.degree(numerator, sv) <= sp.degree(denominator, sv)
    ok = not structure and error <= 1e-12 and dc_gain == 1 and proper
    return Verdict(ok, f"generated a_q = {coefficient:.15g}, exp([[A, B], [0, 0]] T_s) gives B_d = {B_d:.15g}, "
                       f"A_d = {A_d:.15g} (difference {error:.2g}, need <= 1e-12); stages x + a_q (v - x): "
                       f"{'yes' if not structure else 'NOT ' + ', '.join(structure)}; Q(0) = {dc_gain}; "
                       f"Q s proper: {proper}", sp.latex(sp.Eq(sp.Symbol("Q"), Q)))


def _required_dob_stage() -> dict[str, sp.Expr]:
    """The DOB stage the sample-level identity requires, written out here independently of discrete_stages():
    every term of the nominal inverse at t_k-1, through the speed estimate's low-pass (coefficient a_omega)."""
    real = {name: sp.Symbol(name, real=True) for name in (
        "a_q", "a_omega", "v_raw", "omega_hat", "theta_m_contact", "omega_eps", "u_path_new", "omega_mid",
        "theta_c_path_new", "s_omega_path_new", "p_gain", "elapsed", "g_f_new", "omega_f_new", "dob_on")}
    a_omega, state = real["a_omega"], c.state

    def low_pass(name: str, value: sp.Expr) -> sp.Expr:
        return state(name) + a_omega * (value - state(name))

    raw_mid = (real["v_raw"] + state("v_prev")) / 2
    nominal = ((state("phi1_hat") * real["s_omega_path_new"] + state("phi2_hat") * real["omega_mid"]
                + state("phi0_hat") + state("r_hat") * real["theta_c_path_new"]) / real["p_gain"]
               - real["u_path_new"])
    acceleration = law.J_bar * (real["omega_f_new"] - state("omega_f")) / (real["p_gain"] * s.T_s)
    return {
        "v_raw": (s.theta_m - state("theta_prev")) / (s.T_s * real["elapsed"]),
        "omega_hat": low_pass("omega_hat", real["v_raw"]),
        "u_prev_held": state("u_prev"),
        "u_path_new": low_pass("u_path", (state("u_prev") + state("u_prev2")) / 2),
        "theta_c_path_new": low_pass("theta_c_path", sp.Max(0, state("theta_prev") - real["theta_m_contact"])),
        "omega_mid": (real["omega_hat"] + state("omega_hat")) / 2,
        "s_omega_path_new": low_pass("s_omega_path", raw_mid / sp.Max(sp.Abs(raw_mid), real["omega_eps"])),
        "omega_f_new": state("omega_f") + real["a_q"] * (real["omega_hat"] - state("omega_f")),
        "g_f_new": state("g_f") + real["a_q"] * (nominal - state("g_f")),
        "d_hat_new": real["dob_on"] * sp.Min(sp.Max(real["g_f_new"] + acceleration, -s.V_max), s.V_max),
    }


#: state field <- the local that holds its new value, for every state the DOB's identity involves
DOB_COMMITS = {"theta_prev": "theta_m", "omega_hat": "omega_hat", "u_prev": "u", "u_prev2": "u_prev_held",
               "v_prev": "v_raw", "u_path": "u_path_new", "theta_c_path": "theta_c_path_new",
               "s_omega_path": "s_omega_path_new", "omega_f": "omega_f_new", "g_f": "g_f_new"}


def check_dob_alignment(ctx: AuditContext) -> Verdict:
    """(45)-(47) at the sample level: the backward-difference speed's change over two samples belongs to the
    mean of the two held voltages (derived by :func:`seca.derivation.discretization.dob_alignment`). The speed
    estimate low-passes that speed (a_omega), a linear filter, so the DOB's input path must be the same low-pass
    of (u_k-1 + u_k-2) / 2, its acceleration the change of the Q-filtered speed estimate over T_s times J_bar/p,
    and every other term of the nominal inverse evaluated at t_k-1 and low-passed the same way; each of these
    states must take the value its path computes (u_k-2 and v_k-1 the ones of one sample earlier). Any other
    pairing leaves a lag that the DOB reports as disturbance."""
    residual, derived = discretization.dob_alignment()
    stage = ctx.premises.dob_stage
    problems = [name for name, required in _required_dob_stage().items()
                if name not in stage or not is_zero(stage[name] - required)]
    commit = dict(ctx.premises.state_commit)
    for field_name, local in DOB_COMMITS.items():
        if commit.get(field_name) != local:
            problems.append(f"state {field_name} committed from {commit.get(field_name)}, not {local}")
    ok = is_zero(residual) and not problems
    return Verdict(ok, f"J (v_k - v_k-1) / T_s = mean of the two held torques: {is_zero(residual)}; the generated "
                       f"DOB stage has the required paths"
                   + (f" except: {'; '.join(problems)}" if problems else " (speed, input, acceleration, viscous, "
                      "contact, friction sign, and the commits of their states)"), sp.latex(derived))


def _composite_symbols() -> dict[str, sp.Symbol]:
    return {n: sp.Symbol(n, real=True) for n in ("z", "w", "K", "M", "kappa", "p", "d_h", "d_l", "sat")}


def composite_form() -> sp.Expr:
    """The theorem's dV/dt in (z, w): -K z^2 - M z sat - p d_h z - z w - kappa w (w - p d_l)."""
    v = _composite_symbols()
    z, w = v["z"], v["w"]
    return (-v["K"] * z**2 - v["M"] * z * v["sat"] - v["p"] * v["d_h"] * z - z * w
            - v["kappa"] * w * (w - v["p"] * v["d_l"]))


def composite_proofs() -> tuple[ProofResult, ProofResult, ProofResult]:
    """z3, for all reals: (i) d_l = 0, |p d_h| <= M, z sat = |z|, 4 K kappa > 1: dV/dt <= -(K - 1/(4 kappa)) z^2;
    (ii) any d_l, 2 K kappa > 1: dV/dt <= -(K - 1/(2 kappa)) z^2 + kappa p^2 d_l^2 / 2; (iii) without the
    composite term (kappa = 0) no bound -c z^2 holds (a counterexample is expected)."""
    v = _composite_symbols()
    z, K, kappa, p = v["z"], v["K"], v["kappa"], v["p"]
    form = composite_form()
    common = [K > 0, kappa > 0, p > 0, sp.Abs(p * v["d_h"]) <= v["M"], sp.Eq(z * v["sat"], sp.Abs(z))]
    exact = prove(kappa * form.subs(v["d_l"], 0) <= -(K * kappa - sp.Rational(1, 4)) * z**2,
                  [*common, 4 * K * kappa > 1])
    bounded = prove(kappa * form <= -(K * kappa - sp.Rational(1, 2)) * z**2 + kappa**2 * p**2 * v["d_l"] ** 2 / 2,
                    [*common, 2 * K * kappa > 1])
    plain_law = prove(form.subs({kappa: 0, v["d_l"]: 0}) <= -K * z**2 / 2, [K > 0, p > 0, *common[3:]])
    return exact, bounded, plain_law


@dataclass(frozen=True)
class _StagesOnly:
    """An audit context that holds nothing but the generated stages (what route A of the identity reads)."""

    discrete_stages: tuple

    @property
    def premises(self) -> _StagesOnly:
        return self


@derived
def composite_identity_holds(stages: tuple) -> bool:
    """The hardware-independent part of :func:`check_composite`: dV/dt of the generated law (route A, the given
    stages) under H1, H2 equals composite_form() (route B). Derived once per set of stages (a mutated stage is
    another key)."""
    ctx = _StagesOnly(stages)
    v = _composite_symbols()
    kappa = sp.Symbol("kappa", real=True)
    w = independent.parameter_error_regression()
    quasi_static = {law.d_hat: law.d_l - w / law.p_gain, **{sp.Symbol(f, real=True): independent.regressor(n)
                    for n, f in independent.FILTERED.items() if f}}
    ratios = {sp.Symbol(g, real=True): kappa * sp.Symbol(independent.GAINS[n], real=True)
              for n, g in independent.DOB_GAINS.items()}
    z_rate = _closed_loop_b(ctx).subs(quasi_static) / law.J_bar
    rates = {n: r.subs(quasi_static).subs(ratios) for n, r in generated_rates(ctx).items()}
    v_dot = independent.lyapunov_rate(z_rate, rates)
    target = composite_form().subs({v["z"]: law.z, v["w"]: w, v["K"]: law.K, v["M"]: law.M, v["p"]: law.p_gain,
                                    v["d_h"]: law.d_h, v["d_l"]: law.d_l, v["sat"]: law.sat_z})
    identity_ok = is_zero(v_dot - target)
    return identity_ok


def check_composite(ctx: AuditContext) -> Verdict:
    """Theorem 1 for the law seca generates (composite adaptation). Route A: the generated u* and rates (z-driven
    + DOB-driven terms, phi0_hat included). Route B: V of (34) differentiated along the reduced model with the
    DOB at its quasi-static value d_hat = d_l - w / p, w = Y . theta_tilde (hypotheses H1: Q = 1 in the band, the
    Q-filtered regressors equal Y; H2: every DOB gain is kappa x its adaptation gain). Under H1, H2 dV/dt is
    identically composite_form(); z3 bounds it. H2 and 4 K kappa > 1 are checked on the hardware's gains."""
    identity_ok = composite_identity_holds(tuple(ctx.premises.discrete_stages))
    exact, bounded, plain_law = composite_proofs()
    values = ctx.values
    gains_ratio = [values[g] / values[independent.GAINS[n]] for n, g in independent.DOB_GAINS.items()]
    equal = max(gains_ratio) - min(gains_ratio) <= 1e-9 * max(abs(x) for x in gains_ratio) if any(
        gains_ratio) else False
    k_value = gains_ratio[0] if equal else float("nan")
    margin = 4 * values["K_z"] * k_value
    ok = identity_ok and exact.proved and bounded.proved and not plain_law.proved and equal and margin > 1
    detail = (f"dV/dt of the generated law under H1, H2 = -K z^2 - M z sat - p d_h z - z w - kappa w (w - p d_l): "
              f"{identity_ok}; with d_l = 0, |p d_h| <= M, 4 K kappa > 1: dV/dt <= -(K - 1/(4 kappa)) z^2 "
              f"{exact.describe()}; any d_l, 2 K kappa > 1: dV/dt <= -(K - 1/(2 kappa)) z^2 + kappa p^2 d_l^2/2 "
              f"{bounded.describe()}; without the composite term: {plain_law.describe()}; on this hardware "
              f"DOB gain / adaptation gain = {', '.join(f'{x:.6g}' for x in gains_ratio)} (H2 "
              f"{'holds' if equal else 'FAILS: the ratios differ or are 0, the proof does not apply'}), "
              f"4 K kappa = {margin:.4g} (need > 1)")
    return Verdict(ok, detail, sp.latex(sp.Eq(sp.Symbol(r"\dot V"), composite_form())))


def projection_lemma(update: sp.Expr, step: sp.Expr, lower: sp.Expr, upper: sp.Expr) -> ProofResult:
    """z3: for the generated projected update P(x) and any true value theta in [lower, upper], (P(x) - theta)^2
    <= (x - theta)^2: the projection never increases V's term (theta - estimate)^2 / (2 gain)."""
    x, truth = sp.Symbol("x_step", real=True), sp.Symbol("theta_true", real=True)
    projected = plain(update.xreplace({step: x}))
    lo, hi = plain(lower), plain(upper)
    return prove((projected - truth) ** 2 <= (x - truth) ** 2, [lo <= truth, truth <= hi])


def _true_parameter_ranges(ctx: AuditContext) -> dict[str, tuple[float, float]]:
    """Route B: the range of each true parameter on the hardware: r(mu) over [mu_min, mu_max] from the plate
    layer of (10) (r theta_m = T_a / N_g), phi1 between the lumped Coulomb and break-away levels, phi2' = q + b_a /
    N_g^2 from (1a), (1b), phi0 = 0 (the hardware's friction levels are symmetric)."""
    v = ctx.values
    _, manifold = independent.plate_layer()
    r_of_mu = fm.transmission_torque(s.theta_m, manifold) / (s.N_g * s.theta_m)
    r_values = [ctx.number(sp.cancel(r_of_mu).subs(s.mu, s.mu_min)), ctx.number(sp.cancel(r_of_mu).subs(s.mu,
                                                                                                        s.mu_max))]
    plate = v["T_coulomb_a"] / v["N_g"]
    phi2 = v["k_t"] * v["k_m"] / v["R_m"] + v["b_viscous_m"] + v["b_viscous_a"] / v["N_g"] ** 2
    return {"r_hat": (min(r_values), max(r_values)),
            "phi1_hat": (v["T_coulomb_m"] + plate, v["T_static_m"] + plate),
            "phi2_hat": (phi2, phi2), "phi0_hat": (0.0, 0.0)}


def check_projection_lemma(ctx: AuditContext) -> Verdict:
    """The projection of every generated update (route A: Min(Max(x, lower), upper) as generated) never
    increases V (z3, route B: the lemma for all reals with theta in [lower, upper]); and on the hardware every
    true parameter lies inside its generated bounds, the lemma's hypothesis."""
    out = generated_outputs(ctx)
    constants = {k[0]: k[1] for k in ctx.premises.controller_constants}
    problems, notes = [], []
    ranges = _true_parameter_ranges(ctx)
    for name in independent.ESTIMATES:
        update = out[f"{name}_new"]
        step = _euler_argument(update, name)
        bounds = sorted((a for a in update.atoms(sp.Symbol) if a.name.endswith(("_min", "_max"))), key=str)
        lower, upper = ((b for b in bounds if b.name.endswith("_min")), (b for b in bounds if b.name.endswith(
            "_max")))
        lo, hi = next(lower, None), next(upper, None)
        lo_expr = -hi if name == "phi0_hat" else lo
        if hi is None or lo_expr is None:
            problems.append(f"{name}: no projection bounds in {update}")
            continue
        proof = projection_lemma(update, step, lo_expr, hi)
        if not proof.proved:
            problems.append(f"{name}: {proof.describe()}")
        numbers = {k: ctx.number(constants[b.name]) if b.name in constants else ctx.values_derived(b.name)
                   for k, b in (("lo", lo if lo is not None else hi), ("hi", hi))}
        low = -numbers["hi"] if name == "phi0_hat" else numbers["lo"]
        truth_low, truth_high = ranges[name]
        slack = 1e-12 * max(abs(low), abs(numbers["hi"]), 1e-300)  # r_min, r_max are r(mu) at the ends
        inside = low - slack <= truth_low and truth_high <= numbers["hi"] + slack
        notes.append(f"{name} true [{truth_low:.4g}, {truth_high:.4g}] in [{low:.4g}, {numbers['hi']:.4g}]")
        if not inside:
            problems.append(f"{name}: true range [{truth_low:.4g}, {truth_high:.4g}] outside the generated bounds "
                            f"[{low:.4g}, {numbers['hi']:.4g}]")
    if problems:
        return Verdict(False, "; ".join(problems))
    return Verdict(True, "(P(x) - theta)^2 <= (x - theta)^2 for the generated projection of r_hat, phi1_hat, "
                         "phi2_hat, phi0_hat (z3, for all reals, theta in the bounds); " + "; ".join(notes),
                   r"(P(x) - \theta)^2 \le (x - \theta)^2")


# --- Theorem 2 --------------------------------------------------------------------------------------------------

def theorem2_symbols() -> dict[str, sp.Symbol]:
    return {n: sp.Symbol(n, real=True) for n in ("z", "d", "K", "p", "c1", "c2", "c3", "c4", "tau", "gamma", "a",
                                                  "cd")}


def check_theorem2_young(ctx: AuditContext) -> Verdict:
    """(55)-(56): c3 |z||d| <= z^2/2 + c3^2 d^2/2 for all reals (Young), and the printed (55) from (51), (53),
    (54): -p d z + c2 |d| (c1 |z| + p |d|) <= c3 |z||d| + c4 d^2 holds with c3 = c1 c2 + p, NOT with the printed
    c3 = c1 c2 - p (z3 counterexample)."""
    v = theorem2_symbols()
    z, d, p, c1, c2 = v["z"], v["d"], v["p"], v["c1"], v["c2"]
    young = prove(v["c3"] * sp.Abs(z) * sp.Abs(d) <= z**2 / 2 + v["c3"] ** 2 * d**2 / 2)
    lhs = -p * d * z + c2 * sp.Abs(d) * (c1 * sp.Abs(z) + p * sp.Abs(d))
    hypotheses = [p > 0, c1 > 0, c2 > 0, c1 * c2 > p]
    c3, c4 = plain(ctx.premises.c3), plain(ctx.premises.c4)
    premise = prove(lhs <= c3 * sp.Abs(z) * sp.Abs(d) + c4 * d**2, hypotheses)
    printed = prove(lhs <= (c1 * c2 - p) * sp.Abs(z) * sp.Abs(d) + c2 * p * d**2, hypotheses)
    ok = young.proved and premise.proved
    detail = (f"Young: {young.describe()}; (55) with c3 = {c3}, c4 = {c4}: {premise.describe()}; with the "
              f"printed c3 = c1 c2 - p: {printed.describe()} (the -p d z term is bounded by +p |z||d|)")
    return Verdict(ok, detail, sp.Eq(sp.Symbol("c_3"), c3))


def check_theorem2_chain(ctx: AuditContext) -> Verdict:
    """(56)-(57) and (48): the quadratic bound is negative definite iff K > 1/2 and 1/tau_q > c3^2/2 + c4 (the
    paper's normalization); proved for all reals, and the converse fails (counterexample) for K < 1/2."""
    v = theorem2_symbols()
    z, d, K, c3, c4, tau = v["z"], v["d"], v["K"], v["c3"], v["c4"], v["tau"]
    a = ctx.premises.young_weight
    bound = -K * z**2 - d**2 / tau + c3 * sp.Abs(z) * sp.Abs(d) + c4 * d**2
    quadratic = -(K - a / 2) * z**2 - (1 / tau - c3**2 / (2 * a) - c4) * d**2
    step = prove(bound <= quadratic, [tau > 0])
    negative = prove(quadratic <= 0, [sp.Rational(1, 2) < K, tau > 0, 1 / tau > c3**2 / 2 + c4])
    tight = prove(quadratic <= 0, [sp.Rational(1, 2) > K, tau > 0, 1 / tau > c3**2 / 2 + c4])
    ok = step.proved and negative.proved and not tight.proved
    return Verdict(ok, f"(55) <= (57): {step.describe()}; (57) <= 0 under (48): {negative.describe()}; "
                       f"without K > 1/2: {tight.describe()}",
                   r"\dot W \le -(K - \tfrac12) z^2 - (\tfrac{1}{\tau_q} - \tfrac{c_3^2}{2} - c_4)\tilde d_l^2")


@derived
def invariant_tau_q_star() -> sp.Expr:
    """tau_q* in the hardware's units. W = V + (gamma/2) d^2 (gamma in J/V^2 makes W an energy), (53) as
    |z'| <= c1 |z| + (p / J_bar) |d| (J_bar kept), Young with weight a = K:
    dW/dt <= -(K/2) z^2 - gamma (1/tau_q - c2 p / J_bar - (p + gamma c1 c2)^2 / (2 gamma K)) d^2;
    the best gamma = p / (c1 c2) gives tau_q* = 1 / (c2 p / J_bar + 2 p c1 c2 / K), and K > 0 suffices."""
    p, c1, c2, K = (sp.Symbol(n, positive=True) for n in ("p", "c1", "c2", "K"))
    gamma = sp.Symbol("gamma", positive=True)
    J = sp.Symbol("J_bar", positive=True)
    margin = 1 / sp.Symbol("tau_q", positive=True) - c2 * p / J - (p + gamma * c1 * c2) ** 2 / (2 * gamma * K)
    (best,) = [g for g in sp.solve(sp.diff(margin, gamma), gamma) if g.is_positive]
    tau_star = sp.solve(margin.subs(gamma, best), sp.Symbol("tau_q", positive=True))[0]
    return sp.simplify(tau_star)


@derived
def _c2_at_tau_q_star() -> sp.Expr:
    """The c2 at which tau_q* of :func:`invariant_tau_q_star` equals tau_q: the largest |dd_l/dz| (48) allows."""
    tau_q, c2 = sp.Symbol("tau_q", positive=True), sp.Symbol("c2", positive=True)
    (limit,) = sp.solve(sp.Eq(invariant_tau_q_star(), tau_q), c2)
    return limit


def theorem2_estimates(ctx: AuditContext) -> dict[str, float]:
    """c1, c2 of (53)-(54) over the operating envelope: c1 = (K + M / (sigma + delta)) / J_bar, the closed loop's
    linear growth in z (boundary-layer slope included); c2 = |dT_f/domega| / p from the hardware's friction model
    (2) in slip, differentiated (route B), the viscous coefficients taken 100 % uncertain (hypothesis)."""
    values = ctx.values
    J_bar, p = ctx.number(ctx.premises.J_bar), ctx.number(ctx.premises.p)
    c1 = (values["K_z"] + values["M_z"] / (values["sigma_z"] + values["delta_z"])) / J_bar
    c2 = ctx.number(independent.friction_speed_slope()) / p
    return {"c1": c1, "c2": c2, "p": p, "J_bar": J_bar, "K": values["K_z"]}


def check_tau_q(ctx: AuditContext) -> Verdict:
    """(48): the generated tau_q (route A) below tau_q* with c2 derived from the friction model (route B); and the
    generated weight gamma_w of W equals p / (c1 c2) with that c2."""
    est = theorem2_estimates(ctx)
    tau_star = invariant_tau_q_star()
    value = float(tau_star.subs({sp.Symbol(k, positive=True): val for k, val in est.items()}))
    tau_q = ctx.values["tau_q"]
    constants = {k[0]: k[1] for k in ctx.premises.controller_constants}
    gamma = ctx.number(constants["gamma_w"].subs({law.J_bar: ctx.premises.J_bar, law.p_gain: ctx.premises.p}))
    gamma_b = est["p"] / (est["c1"] * est["c2"])
    gamma_ok = abs(gamma - gamma_b) <= 1e-9 * abs(gamma_b)
    ok = 0 < tau_q < value and gamma_ok
    numbers = {sp.Symbol(k, positive=True): val for k, val in est.items() if k != "c2"}
    c2_limit = float(_c2_at_tau_q_star().subs(numbers).subs(sp.Symbol("tau_q", positive=True), tau_q))
    return Verdict(ok, f"tau_q = {tau_q:.4g} s < tau_q* = {value:.4g} s (invariant form, c1 = {est['c1']:.4g} 1/s, "
                       f"c2 = |dT_f/domega| / p = {est['c2']:.4g} V s/rad from the friction model); the condition "
                       f"holds while |dd_l/dz| < {c2_limit:.4g} V s/rad; generated gamma_w = {gamma:.6g}, p/(c1 c2) "
                       f"= {gamma_b:.6g}: {'equal' if gamma_ok else 'DIFFERENT'}",
                   sp.latex(sp.Eq(sp.Symbol(r"\tau_q^*"), tau_star)))


def _units() -> dict[str, object]:

    ureg = unit_registry()
    units: dict[str, object] = {spec.field: ureg(spec.unit) for spec in (*FIELDS, *gain_fields())}
    units.update({k.name: ureg(k.unit) for k in exports.derived_constants()})
    return units


def _quantity(expression: sp.Expr, units: dict[str, object]) -> object:
    variables = sorted(expression.free_symbols, key=str)
    return sp.lambdify(variables, expression, "math")(*(1.3 * units[x.name] for x in variables))


def check_units_of_48(ctx: AuditContext) -> Verdict:
    """(48): 'K > 1/2' compares K (N m s/rad) with a pure number, because W = V + d^2/2 (50) adds an energy to a
    squared voltage: its truth changes with the unit system. The invariant form tau_q < tau_q* must have the
    dimension of time, with p and J_bar of the premises and c1 [1/s], c2 [V s/rad] of (53)-(54)."""

    ureg = unit_registry()
    units = _units()
    p_units = _quantity(ctx.premises.p, units)
    J_units = _quantity(ctx.premises.J_bar, units)
    tau_star = invariant_tau_q_star()
    values = {"p": p_units, "J_bar": J_units, "K": 1.3 * ureg("N*m*s/rad"), "c1": 1.3 * ureg("1/s"),
              "c2": 1.3 * ureg("V*s/rad")}
    variables = sorted(tau_star.free_symbols, key=str)
    tau_units = sp.lambdify(variables, tau_star, "math")(*(values[x.name] for x in variables))
    time_ok = tau_units.dimensionality == ureg("s").dimensionality
    K = ctx.values["K_z"] * ureg("N*m*s/rad")
    flips = (K.to("N*m*s/rad").magnitude > 0.5) != (K.to("N*mm*ms/rad").magnitude > 0.5)
    v_dim = (ureg("kg*m**2") * ureg("rad/s") ** 2).dimensionality
    d_dim = (ureg("V") ** 2).dimensionality
    return Verdict(time_ok and v_dim != d_dim,
                   f"V has dimension {v_dim}, d_l^2/2 has {d_dim}: (48) 'K > 1/2' is not unit-invariant (for this "
                   f"K = {K.magnitude:.4g} N m s/rad its truth {'flips' if flips else 'does not flip'} between SI "
                   f"and N mm ms/rad); the invariant tau_q* has dimension {tau_units.dimensionality} "
                   f"({'time, consistent' if time_ok else 'NOT time'})",
                   sp.Eq(sp.Symbol("tau_q^*"), tau_star))


def check_units_of_exports(ctx: AuditContext) -> Verdict:
    """The premise static relations have the units of the generated functions (pint)."""

    ureg = unit_registry()
    units = _units()
    units.update({"mu": ureg("1"), "mu_hat": ureg("1"), "theta_m": ureg("rad"), "r_hat": ureg("N*m/rad"),
                  "r_hat_rate": ureg("N*m/(rad*s)"), "F_nd": ureg("N")})
    pr = ctx.premises
    expected = (("xi", pr.xi, "m/rad"), ("Phi", pr.normal_force_gain, "N/rad"),
                ("r", pr.reaction_stiffness, "N*m/rad"), ("theta_a", pr.plate_angle, "rad"),
                ("mu(r)", pr.mu_from_r, "1"), ("mu_hat rate", pr.mu_hat_rate, "1/s"),
                ("theta_md", pr.motor_angle_for_force, "rad"), ("J_bar", pr.J_bar, "kg*m**2"),
                ("p", pr.p, "N*m/V"), ("q", pr.q, "N*m*s/rad"))
    for name, expression, unit in expected:
        quantity = _quantity(expression, units)
        if ureg.Quantity(quantity).dimensionality != ureg(unit).dimensionality:
            return Verdict(False, f"{name} = {expression} has dimension {ureg.Quantity(quantity).dimensionality}, "
                                  f"expected {unit}")
    return Verdict(True, f"{len(expected)} derived relations have their physical units (pint)")


def check_units_of_controller(ctx: AuditContext) -> Verdict:
    """The control law (23)-(24) is a voltage and each adaptation rate (30), (32), (33), each DOB attribution term
    the unit of its estimate per second: pint adds the terms, so any inconsistent sum raises."""

    ureg = unit_registry()
    units = _units()
    units.update({"z": ureg("rad/s"), "sat_z": ureg("1"), "s_omega": ureg("1"), "omega_hat": ureg("rad/s"),
                  "theta_c": ureg("rad"), "domega_mr": ureg("rad/s**2"), "d_hat": ureg("V"), "r_hat": ureg("N*m/rad"),
                  "phi1_hat": ureg("N*m"), "phi2_hat": ureg("N*m*s/rad"), "theta_c_f": ureg("rad"),
                  "s_omega_f": ureg("1"), "omega_f": ureg("rad/s"), "J_m_bar": ureg("kg*m**2"), "phi0_hat": ureg("N*m"),
                  "p_gain": ureg("N*m/V")})
    checks = [("u (23)-(24)", ctx.premises.control_law, "V")]
    estimate_units = {"r_hat": "N*m/(rad*s)", "phi1_hat": "N*m/s", "phi2_hat": "N*m/rad", "phi0_hat": "N*m/s"}
    checks += [(f"rate of {k}", v, estimate_units[k]) for k, v in ctx.premises.adaptation_rates.items()]
    checks += [(f"DOB term of {k}", v, estimate_units[k]) for k, v in ctx.premises.dob_attribution.items()]
    for name, expression, unit in checks:
        try:
            quantity = ureg.Quantity(_quantity(expression, units))
        except Exception as exc:  # pint raises DimensionalityError on an inconsistent sum
            return Verdict(False, f"{name}: inconsistent units ({type(exc).__name__}: {exc})")
        if quantity.dimensionality != ureg(unit).dimensionality:
            return Verdict(False, f"{name} has dimension {quantity.dimensionality}, expected {unit}")
    return Verdict(True, f"{len(checks)} controller expressions are dimensionally consistent (pint)")


#: inputs and gates of the discrete step, with their units
STEP_INPUT_UNITS = {"theta_m": "rad", "theta_md": "rad", "dtheta_md": "rad/s", "ddtheta_md": "rad/s**2",
                    "elapsed": "1", "model_on": "1", "dob_on": "1", "adapt_gate": "1", "engage_gate": "1",
                    "offset_gate": "1"}


def _same_dimension(quantities: list[object]) -> None:
    """Raise unless the quantities (zeros aside: 0 fits any unit) share one dimension."""

    dimensions = {q.dimensionality for q in quantities if isinstance(q, Quantity)}  # a computed 0 keeps its unit
    dimensions |= {Quantity(1).dimensionality for q in quantities if not isinstance(q, Quantity) and q != 0}
    if len(dimensions) > 1:
        raise DimensionalityError(*list(dimensions)[:2], extra_msg=" (branches or arguments of one expression)")


def _carrier(values: list[object]) -> object:
    """The value that carries the unit of values of one dimension: the first quantity (a literal 0 has none)."""

    return next((v for v in values if isinstance(v, Quantity)), values[0])


def _pint_value(expression: sp.Expr, arguments: dict[sp.Symbol, object]) -> object:
    """``expression`` evaluated on pint quantities, every branch of a Piecewise and every argument of Max, Min
    checked (a lambdified conditional would only see the branch it takes)."""
    if expression.is_Symbol:
        return arguments[expression]
    if expression.is_Number:
        return float(expression)
    values = [_pint_value(arg, arguments) for arg in expression.args if isinstance(arg, sp.Expr)]
    if isinstance(expression, sp.Add):
        return sum(values[1:], values[0])
    if isinstance(expression, sp.Mul):
        product = values[0]
        for value in values[1:]:
            product = product * value
        return product
    if isinstance(expression, sp.Pow):
        return values[0] ** float(expression.exp)
    if isinstance(expression, sp.Abs):
        return abs(values[0])
    if isinstance(expression, (sp.Max, sp.Min)):
        _same_dimension(values)
        return _carrier(values)
    if isinstance(expression, sp.Piecewise):
        branches = [_pint_value(branch, arguments) for branch, _ in expression.args]
        for _, condition in expression.args:
            if isinstance(condition, sp.Basic):
                for relation in condition.atoms(sp.core.relational.Relational):
                    _same_dimension([_pint_value(relation.lhs, arguments), _pint_value(relation.rhs, arguments)])
        _same_dimension(branches)
        return _carrier(branches)
    if isinstance(expression, sp.exp):
        _same_dimension([values[0], 1.0])
        return 1.0
    raise TypeError(f"no unit rule for {type(expression).__name__}")


def check_units_of_discrete_step(ctx: AuditContext) -> Verdict:
    """The generated step (the stages of :func:`seca.derivation.controller.discrete_stages`) evaluated stage by
    stage on pint quantities: every local is a consistent sum, and each state field takes a value of the unit the
    header documents for it (STATE_DESCRIPTIONS). pint treats rad as 1, so rad and 1 are not told apart."""

    ureg = unit_registry()
    units = _units()
    units.update({name: ureg(unit) for name, _, unit, *_ in constants.controller_constants()})
    units.update({name: ureg(unit) for name, unit in STEP_INPUT_UNITS.items()})
    units.update({f"state_{name}": ureg(unit) for name, (unit, _) in ctx.premises.state_descriptions.items()})
    values: dict[str, object] = {}
    for stage in ctx.premises.discrete_stages:
        for name, expression in stage.outputs:
            variables = sorted(expression.free_symbols, key=str)
            unknown = [v.name for v in variables if v.name not in values and v.name not in units]
            if unknown:
                return Verdict(False, f"{name} ({stage.equations}): no unit for {unknown}")
            arguments = {v: values[v.name] if v.name in values else 1.3 * units[v.name] for v in variables}
            try:
                values[name] = ureg.Quantity(_pint_value(expression, arguments))
            except Exception as exc:  # pint raises DimensionalityError on an inconsistent sum or comparison
                return Verdict(False, f"{name} ({stage.equations}): inconsistent units ({type(exc).__name__}: {exc})")
    for field_name, local in ctx.premises.state_commit:
        quantity = values[local] if local in values else 1.3 * units[local]
        declared = ureg(ctx.premises.state_descriptions[field_name][0])
        dimension = ureg.Quantity(quantity).dimensionality
        if dimension != declared.dimensionality:
            return Verdict(False, f"state {field_name} <- {local} has dimension {dimension}, the header documents "
                                  f"{declared.units}")
    return Verdict(True, f"{len(values)} locals of the discrete step are consistent sums and the "
                         f"{len(ctx.premises.state_commit)} state fields have their documented units (pint)")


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


def _ob(id: str, equations: str, kind: str, title: str, check: Callable[[AuditContext], Verdict],
        routes: tuple[str, str], calls: tuple[tuple[Callable[..., object], ...], tuple[Callable[..., object], ...]],
        hardware: bool = False, status: str = "proved") -> Obligation:
    return Obligation(id, equations, kind, title, check, hardware, routes[0], routes[1], status, calls[0], calls[1])


_PREMISE = "the premise seca.derivation generates from"
OBLIGATIONS: tuple[Obligation, ...] = (
    _ob("model.wedge_torque", "(5), (7), (8), (10)", "identity", "wedge term of (5) is beta F_n", check_wedge_torque,
        (f"{_PREMISE}: beta F_n", "2 r_p F_p sin(alpha) with F_p = F_n / cos(alpha) (7), beta (8), written out"),
        ((fm.self_energizing_torque,), (independent.wedge_term_from_geometry,))),
    _ob("reduction.a1_limit", "(1a), (11)", "limit", "A1: L_m -> 0 gives (11)", check_a1_limit,
        ("the current (11) of the reduced model", "(1a) solved by dsolve, limit L_m -> 0+ at t > 0"),
        ((_reduced_current_premise,),
         (independent.a1_current_limit,))),
    _ob("reduction.a2_limit", "(10), (12), (14)", "limit", "A2: J_a -> 0 gives (12), (14)", check_a2_limit,
        ("xi (15b) and theta_a (14) of the derivation", "(10) of the full model: stiffness -d rhs/d theta_a, root"),
        ((reduction.xi, reduction.plate_angle), (independent.plate_layer,))),
    _ob("reduction.time_scales", "A1, A2", "numeric", "time-scale separation of the hardware", check_time_scales,
        ("the hardware's numbers and the generated tau_q", "pole rates R_m/L_m, q/J_bar, sqrt(k_a/J_a), margin"),
        ((), (time_scales.electrical_pole_rate, time_scales.mechanical_pole_rate, time_scales.plate_mode_rate)),
        hardware=True, status="evidenced"),
    _ob("reduction.trajectories", "(1)-(10), (18)", "numeric",
        "full and reduced trajectories converge as L_m, J_a -> 0", check_trajectories,
        ("the reduced model (18) with the generated J_bar, p, q", "the full model (1a), (1b), (3), (4) by CVODES"),
        ((reduction.reduced_model,), (singular_perturbation.full_trajectory,)), hardware=True, status="evidenced"),
    _ob("static.relations", "(13)-(16b)", "identity", "plate angle, normal force, Phi", check_static_relations,
        (f"{_PREMISE}: theta_a (14), Phi (16)", "(9) and (12) with (4) written out, as residuals"),
        ((reduction.plate_angle, reduction.normal_force_gain), (independent.static_residuals,))),
    _ob("static.reaction_stiffness", "(19d)", "identity", "r(mu) from the gear-train torque",
        check_reaction_stiffness, (f"{_PREMISE}: r(mu) (19d)", "T_a / N_g on the slow manifold of (10)"),
        ((reduction.reaction_stiffness,), (independent.reaction_stiffness_from_layer,))),
    _ob("reduced.constants", "(19a)-(19c)", "identity", "J_bar, p, q", check_reduced_constants,
        ("J_bar, p, q of the reduced model", "kinetic energy and the steady torque-speed line"),
        ((reduction.reduced_model,), (check_reduced_constants,))),
    _ob("static.no_self_locking", "(15b), P_mu", "numeric", "xi(mu) > 0 on [mu_min, mu_max]",
        check_no_self_locking, ("xi(mu) as generated, at mu_min and mu_max", "the condition xi > 0 (xi affine)"),
        ((reduction.xi,), ()), hardware=True),
    _ob("error.system", "(21)-(22)", "identity", "open-loop error system", check_error_system,
        ("the error system the law is solved from, with the generated domega_mr",
         "d/dt of the generated z along the reduced model (18)"),
        ((law.open_loop_error_system, generated_outputs),
         (independent.error_rate_by_differentiation, independent.reduced_acceleration))),
    _ob("control.closed_loop", "(23)-(27)", "identity", "closed loop under the generated law", check_control_law,
        ("u* of the generated control stage (composite DOB term, phi0_hat)",
         "dz/dt differentiated from the model with u = u*, compared with (27)"),
        ((generated_law, generated_outputs), (independent.error_rate_by_differentiation,))),
    _ob("theorem1.identity", "(34)-(36), (30), (32), (33)", "identity",
        "dV/dt under the generated laws: free of estimation errors (DOB gains 0), one composite term as generated",
        check_adaptation_identity,
        ("the generated u* and Euler rates, with the DOB gains 0 and as generated",
         "V (34) differentiated along the closed loop derived from the model"),
        ((generated_law, generated_rates), (independent.lyapunov_rate, independent.lyapunov_function))),
    _ob("theorem1.composite", "(34)-(37), (46)", "inequality",
        "Theorem 1 for the composite (z- and DOB-driven) adaptation as generated", check_composite,
        ("the generated u* and rates with the composite DOB terms and phi0_hat",
         "V (34) along the model, DOB quasi-static (H1), gains proportional (H2); z3 bounds"),
        ((generated_law, generated_rates), (independent.lyapunov_rate, independent.parameter_error_regression,
                                            composite_proofs)), hardware=True),
    _ob("theorem1.inequality", "(36)-(37)", "inequality", "dV/dt <= -K z^2 for |p d_h| <= M",
        check_theorem1_inequality, ("the generated sat(z) stage (29)", "z3: the bound for all reals, with the band"),
        ((generated_outputs,), (prove,))),
    _ob("theorem1.switching_gain", "(36)", "numeric", "M >= worst |p d_h| over the admissible set",
        check_switching_gain, ("M as generated (the gain of the step)",
                               "max |friction (2) - (17)| over speeds and break-away levels + lag of (1a)"),
        ((gains.gains,), (independent.worst_friction_residual, independent.armature_lag_torque)), hardware=True,
        status="evidenced"),
    _ob("adaptation.projection", "(30)-(31)", "numeric", "r_hat's bounds keep mu_hat in range, xi(mu_hat) > 0",
        check_projection, ("mu(r) as generated, r_min, r_max", "sign of dmu/dr at the bounds, pole of mu(r)"),
        ((friction_estimate.mu_from_reaction_stiffness,), (_mu_of_r_slope_and_pole,)), hardware=True),
    _ob("adaptation.projection_lemma", "(30), (32), (33)", "inequality",
        "the generated projection never increases V; true parameters inside the bounds", check_projection_lemma,
        ("Min(Max(x, lower), upper) of each generated update, the generated bounds",
         "z3: (P(x) - theta)^2 <= (x - theta)^2; true ranges from the friction values and (10)"),
        ((generated_outputs,), (projection_lemma, _true_parameter_ranges)), hardware=True),
    _ob("mu_hat.rate", "(39)-(44)", "identity", "mu_hat law by the chain rule", check_mu_hat_rate,
        (f"{_PREMISE}: d mu_hat/dt", "chain rule on r(mu) derived from (10)"),
        ((friction_estimate.mu_hat_rate,), (independent.reaction_stiffness_from_layer,))),
    _ob("mu_hat.inverse", "(25)", "identity", "mu_hat from r_hat inverts (25)", check_mu_inverse,
        (f"{_PREMISE}: mu(r_hat)", "r(mu) derived from (10), composed"),
        ((friction_estimate.mu_from_reaction_stiffness,), (independent.reaction_stiffness_from_layer,))),
    _ob("dob.filter", "(45)-(47)", "identity", "DOB: generated Q coefficient = matrix-exponential ZOH, Q(0) = 1",
        check_dob, ("a_q as printed and the generated Q stages x + a_q (v - x)",
                    "exp([[A, B], [0, 0]] T_s) of Q's realization; Q(s) = C (sI - A)^-1 B"),
        ((constants.controller_constants, generated_outputs),
         (independent.zoh_by_matrix_exponential, independent.q_transfer_function))),
    _ob("dob.sample_alignment", "(45)-(47)", "identity",
        "DOB: input and speed paths aligned at the sample level (ZOH, backward difference)", check_dob_alignment,
        ("the generated DOB stage and state commits", "the stage written out in the audit; J dv/dt by dsolve"),
        ((c.discrete_stages,), (_required_dob_stage, discretization.dob_alignment))),
    _ob("theorem2.young", "(53)-(56)", "inequality", "the bounds (55)-(56), c3 corrected", check_theorem2_young,
        ("c3, c4 as seca uses them", "z3: (51), (53), (54) bounded for all reals"), ((Premises,), (prove,))),
    _ob("theorem2.chain", "(56)-(57), (48)", "inequality", "negative definiteness under (48)", check_theorem2_chain,
        ("Young's weight as seca uses it", "z3: the quadratic bound for all reals"), ((Premises,), (prove,))),
    _ob("theorem2.units", "(48), (50)", "units", "K > 1/2 is not unit-invariant; tau_q* is", check_units_of_48,
        ("p, J_bar of the derivation", "pint on tau_q* derived by optimizing gamma"),
        ((reduction.reduced_model,), (invariant_tau_q_star, _quantity))),
    _ob("theorem2.tau_q", "(48)", "numeric", "tau_q < tau_q* with c2 from the friction model", check_tau_q,
        ("tau_q and gamma_w as generated", "tau_q* with c2 = |dT_f/domega| / p differentiated from (2)"),
        ((constants.controller_constants,), (independent.friction_speed_slope, invariant_tau_q_star)), hardware=True,
        status="evidenced"),
    _ob("units.exports", "(14)-(44)", "units", "generated relations are dimensionally consistent",
        check_units_of_exports, ("the derived relations", "pint on the hardware units"),
        ((reduction.xi, reduction.reaction_stiffness), (_quantity,))),
    _ob("units.controller", "(23)-(33), (46)", "units", "control law and adaptation laws are consistent",
        check_units_of_controller, ("the law, rates and DOB terms", "pint on the hardware units"),
        ((law.control_law, law.adaptation_rates, law.dob_attribution_rates), (_quantity,))),
    _ob("units.discrete_step", "(21)-(47)", "units",
        "the generated step: every local and every state field in its documented unit",
        check_units_of_discrete_step, ("the generated stages and the header's units", "pint, branch by branch"),
        ((c.discrete_stages,), (_pint_value,))),
)

#: what the audit does not prove, with the evidence that exists instead
NOT_PROVED: tuple[tuple[str, str], ...] = (
    ("mode switching (APPROACH, SLIP-READY, ENGAGE) and the adaptation gates",
     "V is not shown to decrease across a mode change; evidence: the simulator's Lyapunov monitor "
     "(seca.simulation.monitor) on the scenarios"),
    ("phi0_hat gating (adapted in SLIP-READY only) and the freeze while the voltage saturates",
     "theorem1.composite holds with every gate open; frozen estimates keep V's parameter part constant, but the "
     "switching itself is not proved; evidence: the Lyapunov monitor"),
    ("the discrete-time step (forward Euler at T_s, the ZOH DOB, the backward-difference speed)",
     "the continuous-time proofs apply to the sampled loop only as T_s -> 0; evidence: the simulator's "
     "Lyapunov monitor and the closed-loop tests"),
    ("H1: the DOB at its quasi-static value (Q = 1 in the band, Q-filtered regressors equal to the regressors)",
     "a hypothesis of theorem1.composite; evidence: the simulator (the DOB's estimate against the truth)"),
    ("the friction inside the stick band |omega| < omega_eps and the voltage clamp of u and d_hat",
     "outside the admissible set of theorem1.switching_gain; evidence: the simulator"),
    ("the safety layer: the reference limits, the voltage-rate limit, the stroke cut-off and the opening safe state",
     "the proofs take the reference inside its limits and u = u_star; a limited, rate-limited or safe-state sample is "
     "outside them; evidence: the fault-injection tests (tests/test_safety.py) and the simulator"),
)


def run(ctx: AuditContext, only_hardware: bool = False) -> list[tuple[Obligation, Verdict]]:
    results = []
    for obligation in OBLIGATIONS:
        if only_hardware and not obligation.hardware:
            continue
        try:
            verdict = obligation.check(ctx)
        except Exception as exc:  # a check that crashes has failed, with the reason
            verdict = Verdict(False, f"check raised {type(exc).__name__}: {exc}")
        results.append((obligation, verdict))
    return results
