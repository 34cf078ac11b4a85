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

from seca.derivation import controller as c
from seca.derivation import exports, gains, time_scales
from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation.cache import derived

from .premises import Premises
from .proofs import ProofResult, plain, positive, prove

KINDS = ("identity", "inequality", "limit", "numeric", "units")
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
        return float(exports.evaluate(expression, self.values))


@dataclass(frozen=True)
class Obligation:
    id: str
    equations: str
    kind: str
    title: str
    check: Callable[[AuditContext], Verdict]
    hardware: bool = False  # depends on the hardware's numbers (run by `seca generate` too)


def is_zero(expression: sp.Expr) -> bool:
    return sp.simplify(sp.expand(expression)) == 0


def identity(name: str, residual: sp.Expr, derived: sp.Expr) -> Verdict:
    if is_zero(residual):
        return Verdict(True, f"{name}: the residual simplifies to 0", sp.latex(derived))
    return Verdict(False, f"{name}: residual {sp.simplify(residual)} != 0", sp.latex(derived))


# --- section II: the model and its reduction -------------------------------------------------------------------

def check_wedge_torque(ctx: AuditContext) -> Verdict:
    """(5) -> (10): the premise wedge term equals 2 r_p F_p sin(alpha) with F_p of (7), beta of (8)."""
    F = sp.Symbol("F_n", positive=True)
    residual = fm.self_energizing_torque_printed(F) - ctx.premises.wedge_term.subs(s.beta, fm.beta_definition())
    return identity("2 r_p F_p sin(alpha) = beta F_n with (7), (8)", residual,
                    sp.Eq(sp.Symbol("T_w"), ctx.premises.wedge_term))


def _static_balance(ctx: AuditContext) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Residuals of (9), (12) with (4) for the premise plate angle and normal force."""
    pr = ctx.premises
    theta_a = pr.plate_angle
    force = pr.normal_force_gain * s.theta_m
    T_a = fm.transmission_torque(s.theta_m, theta_a)
    return (force - fm.normal_force(theta_a),  # (9)
            s.beta * force - T_a - s.mu * s.R_c * force,  # (12)
            pr.xi - (s.beta - s.mu * s.R_c))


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
    """(19d): r(mu) theta_m is the gear-train torque T_a / N_g of (1b) with theta_a from (14)."""
    pr = ctx.premises
    residual = pr.reaction_stiffness * s.theta_m - fm.transmission_torque(s.theta_m, pr.plate_angle) / s.N_g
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
    """A1: (1a) as L_m -> 0 is a singularly perturbed fast subsystem; its boundary layer is stable and its
    slow manifold is (11)."""
    model = fm.full_model()
    fast_pole = -time_scales.electrical_pole_rate()
    # the slow manifold: (1a) at L_m di/dt = 0 must hold on the premise current
    residual = model.motor_electrical.lhs.subs(s.L_m, 0).subs(fm.i_m, ctx.premises.reduced_current) - s.u
    hand = ctx.premises.reduced_current
    if not (is_zero(residual) and sp.limit(fast_pole, s.L_m, 0, "+") == -sp.oo):
        return Verdict(False, f"premise current {hand} is not the slow manifold of (1a) (residual "
                              f"{sp.simplify(residual)}), or the fast pole {fast_pole} does not -> -oo")
    return Verdict(True, "boundary layer di/dt = -(R_m/L_m) i is stable, pole -> -oo as L_m -> 0; slow manifold "
                         "i_m = (u - k_m omega_m)/R_m (11)", sp.latex(sp.Eq(sp.Symbol("i_m"), hand)))


def check_a2_limit(ctx: AuditContext) -> Verdict:
    """A2: the plate equation (10) as J_a -> 0: the boundary layer's stiffness k_a + k_b(mu) must be positive
    (it is when xi > 0: no self-locking is the stability of this layer) and the slow manifold is (14)."""
    xi_value = sp.Symbol("xi_value", real=True)
    stiffness = plain(s.k_a + xi_value * s.k_p * s.beta)
    layer_stable = prove(stiffness > 0, positive(stiffness))
    xi_is_premise = is_zero(ctx.premises.xi - (s.beta - s.mu * s.R_c))
    if not (layer_stable.proved and xi_is_premise):
        return Verdict(False, f"plate boundary layer k_a + xi k_p beta > 0 for xi > 0: {layer_stable.describe()}; "
                              f"xi premise {ctx.premises.xi}")
    return Verdict(True, "J_a theta_a'' = -(k_a + k_b) theta_a + k_a theta_m / N_g: stable for xi > 0 "
                         f"(k_b = xi k_p beta; {layer_stable.describe()}), slow manifold theta_a of (14)",
                   sp.latex(sp.Eq(sp.Symbol(r"\theta_a"), ctx.premises.plate_angle)))


def check_time_scales(ctx: AuditContext) -> Verdict:
    from seca.validation import TIME_SCALE_MARGIN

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


# --- section III: error system, control law, adaptation --------------------------------------------------------

def check_error_system(ctx: AuditContext) -> Verdict:
    """(21)-(22): J_bar dz/dt with z = de + lambda e and omega' from the reduced model (18)."""
    plant = (c.p_gain * (c.u + c.d_h + c.d_l) - c.phi2_true * c.omega - c.phi1_true * c.s_omega - c.phi0_true
             - c.r_true * c.theta_c) / c.J_bar  # (18) with the friction offset, solved for omega'
    z_dot = c.domega_mr - plant  # dz/dt = d/dt (dtheta_md + lambda e) - omega' = domega_mr - omega'
    residual = ctx.premises.error_system - c.J_bar * z_dot
    return identity("J_bar z' = phi1 sgn + phi2' omega + r theta_c + J_bar domega_mr - p (u + d)", residual,
                    sp.Eq(sp.Symbol(r"\bar{J}_m \dot z"), ctx.premises.error_system))


def _closed_loop(ctx: AuditContext) -> sp.Expr:
    return sp.expand(ctx.premises.error_system.subs(c.u, ctx.premises.control_law))


def check_control_law(ctx: AuditContext) -> Verdict:
    """(23)-(27): under the law, the error system is the estimation errors times their regressors, -K z - M sat,
    and -p (d_l - d_hat) - p d_h."""
    target = ((c.phi1_true - c.phi1_hat) * c.s_omega + (c.phi2_true - c.phi2_hat) * c.omega
              + (c.r_true - c.r_hat) * c.theta_c + (c.phi0_true - c.phi0_hat) - c.K * c.z - c.M * c.sat_z
              - c.p_gain * (c.d_l - c.d_hat) - c.p_gain * c.d_h)
    return identity("closed loop (27)", _closed_loop(ctx) - target, sp.Eq(sp.Symbol("u"), ctx.premises.control_law))


def _v_dot(ctx: AuditContext) -> sp.Expr:
    rates = ctx.premises.adaptation_rates
    z_dot = _closed_loop(ctx).subs(c.d_l, c.d_hat) / c.J_bar
    v = c.lyapunov_V()
    v_dot = sp.diff(v, c.z) * z_dot
    for estimate, name in ((c.r_hat, "r_hat"), (c.phi1_hat, "phi1_hat"), (c.phi2_hat, "phi2_hat"),
                           (c.phi0_hat, "phi0_hat")):
        v_dot += sp.diff(v, estimate) * rates[name]
    return sp.expand(v_dot)


def check_adaptation_identity(ctx: AuditContext) -> Verdict:
    """(34)-(36): with (30), (32), (33), dV/dt has no estimation-error terms: -K z^2 - M z sat(z) - p d_h z."""
    residual = _v_dot(ctx) - (-c.K * c.z**2 - c.M * c.z * c.sat_z - c.p_gain * c.d_h * c.z)
    return identity("dV/dt = -K z^2 - M z sat(z) - p d_h z", residual,
                    sp.Eq(sp.Symbol(r"\dot V"), -c.K * c.z**2 - c.M * c.z * c.sat_z - c.p_gain * c.d_h * c.z))


def check_theorem1_inequality(ctx: AuditContext) -> Verdict:
    """(37): dV/dt <= -K z^2 for all z and |p d_h| <= M with the sign law (the paper's (23)); with the continuous
    boundary layer (29) it holds wherever |z| (M - D) >= D delta, D = |p d_h| — outside a band of width
    delta D / (M - D) the argument is exact, inside it z is ultimately bounded."""
    z, D, K, M, delta, sigma = (sp.Symbol(n, real=True) for n in ("z", "D", "K", "M", "delta", "sigma"))
    v_dot_sign = -K * z**2 - M * sp.Abs(z) - D * z
    sign_law = prove(v_dot_sign <= -K * z**2, [sp.Abs(D) <= M])
    sat = ctx.premises.saturation.subs({c.z: z, c.sigma: sigma, c.delta: delta})
    v_dot_sat = -K * z**2 - M * z * sat - D * z
    band = [sp.Abs(z) * M >= sp.Abs(D) * (sigma + delta), sp.Abs(z) * (M - sp.Abs(D)) >= sp.Abs(D) * delta]
    sat_law = prove(v_dot_sat <= -K * z**2, [sp.Abs(D) < M, delta > 0, sigma > 0, *band])
    no_band = prove(v_dot_sat <= -K * z**2, [sp.Abs(D) < M, delta > 0, sigma > 0])
    D_value = ctx.number(gains.high_frequency_disturbance())
    v = ctx.values
    z_star = max(D_value * (v["sigma_z"] + v["delta_z"]) / v["M_z"], D_value * v["delta_z"] / (v["M_z"] - D_value))
    ok = sign_law.proved and sat_law.proved and not no_band.proved
    detail = (f"sign law: {sign_law.describe()}; boundary layer (29) for |z| >= z* = max(D (sigma + delta) / M, "
              f"D delta / (M - D)), D = |p d_h|: {sat_law.describe()}; inside the band: {no_band.describe()}; "
              f"on this hardware z* ~ {z_star:.3g} rad/s (ultimate bound of z, with the estimate of |p d_h|)")
    return Verdict(ok, detail, r"\dot V \le -K z^2")


def check_switching_gain(ctx: AuditContext) -> Verdict:
    estimate = ctx.number(gains.high_frequency_disturbance())
    M = ctx.values["M_z"]
    ok = estimate <= M
    return Verdict(ok, f"M = {M:.4g} N m >= |p d_h| ~ {estimate:.4g} N m (estimate: stiction excess + armature lag"
                       f", seca.derivation.gains.high_frequency_disturbance)")


def check_projection(ctx: AuditContext) -> Verdict:
    """(30)-(31): dr/dk_b > 0 for all positive k_a, k_b, w (z3), and dmu/dr < 0 on [r_min, r_max] (mu(r) is a
    Moebius function: its derivative keeps its sign between the end points unless the pole lies between them),
    so r_hat in [r(mu_max), r(mu_min)] keeps mu_hat in [mu_min, mu_max], where xi > 0 on the hardware."""
    slope, slope_positive = _stiffness_slope()
    dmu_dr, pole_expression = _mu_of_r_slope_and_pole(ctx.premises.mu_from_r)
    ends = [ctx.number(dmu_dr.subs(s.r_hat, sp.Symbol(bound, real=True))) for bound in ("r_min", "r_max")]
    pole = ctx.number(pole_expression)
    r_min, r_max = ctx.values_derived("r_min"), ctx.values_derived("r_max")
    monotone = all(x < 0 for x in ends) and not (r_min <= pole <= r_max)
    self_lock = check_no_self_locking(ctx)
    ok = slope_positive.proved and monotone and self_lock.passed
    return Verdict(ok, f"(31) dr/dk_b = {slope}: {slope_positive.describe()}; dmu/dr at r_min, r_max = "
                       f"{ends[0]:.4g}, {ends[1]:.4g}, pole of mu(r) at r = {pole:.4g} outside [{r_min:.4g}, "
                       f"{r_max:.4g}]; {self_lock.detail}",
                   sp.latex(sp.Eq(sp.Symbol(r"\partial r / \partial k_b"), slope)))


@derived
def _stiffness_slope() -> tuple[sp.Expr, ProofResult]:
    """(31): dr/dk_b of r = w k_b / (k_b + k_a) and its z3 proof of positivity (hardware-independent, once)."""
    k_b, w = sp.Symbol("k_b", real=True), sp.Symbol("w", real=True)
    k_a = sp.Symbol("k_a", real=True)
    slope = sp.factor(sp.diff(w * k_b / (k_b + k_a), k_b))
    return slope, prove(slope > 0, positive(slope))


@derived
def _mu_of_r_slope_and_pole(mu_from_r: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """dmu/dr of the premise mu(r) (25) and the r of its pole (the root of its denominator), derived once each."""
    return sp.diff(mu_from_r, s.r_hat), sp.solve(sp.fraction(sp.together(mu_from_r))[1], s.r_hat)[0]


def check_mu_hat_rate(ctx: AuditContext) -> Verdict:
    """(39)-(44): with mu_hat(t) following the premise rate, d/dt r(mu_hat) equals d r_hat/dt (chain rule)."""
    r = ctx.premises.reaction_stiffness
    residual = sp.diff(r, s.mu).subs(s.mu, s.mu_hat) * ctx.premises.mu_hat_rate - s.r_hat_rate
    return identity("r'(mu_hat) mu_hat_dot = r_hat_dot", residual,
                    sp.Eq(sp.Symbol(r"\dot{\hat\mu}"), ctx.premises.mu_hat_rate))


def check_mu_inverse(ctx: AuditContext) -> Verdict:
    residual = ctx.premises.mu_from_r.subs(s.r_hat, ctx.premises.reaction_stiffness) - s.mu
    return identity("mu(r(mu)) = mu", residual, sp.Eq(sp.Symbol(r"\hat\mu"), ctx.premises.mu_from_r))


def check_dob(ctx: AuditContext) -> Verdict:
    """(45)-(47): Q(s) = 1/(tau_q s + 1) has unit DC gain, the realization Q s omega = (omega - Q omega)/tau_q is
    an identity of transfer functions, the DOB from theta is proper, and its ZOH discretization is exact."""
    sv, tau = sp.Symbol("s"), sp.Symbol("tau_q", positive=True)
    Q = 1 / (tau * sv + 1)
    identity_ok = is_zero(Q * sv - (1 - Q) / tau)
    dc_gain = sp.limit(Q, sv, 0)
    from_speed = Q * sv  # acceleration part of Q P_n^-1 from the measured (backward-difference) speed
    numerator, denominator = sp.fraction(sp.together(from_speed))
    proper = sp.degree(numerator, sv) <= sp.degree(denominator, sv)
    zoh = is_zero(ctx.premises.q_filter_coefficient.subs(s.tau_q, tau) - c.zoh_coefficient(tau))
    ok = identity_ok and dc_gain == 1 and proper and zoh
    return Verdict(ok, f"Q(0) = {dc_gain}; Q s = (1 - Q)/tau_q: {identity_ok}; Q P_n^-1 from the measured "
                       f"speed proper: {proper}; ZOH coefficient 1 - exp(-T_s/tau_q): {zoh}",
                   sp.latex(sp.Eq(sp.Symbol("Q"), Q)))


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
    acceleration = c.J_bar * (real["omega_f_new"] - state("omega_f")) / (real["p_gain"] * s.T_s)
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
    mean of the two held voltages (derived by :func:`seca.derivation.controller.dob_alignment`). The speed
    estimate low-passes that speed (a_omega), a linear filter, so the DOB's input path must be the same low-pass
    of (u_k-1 + u_k-2) / 2, its acceleration the change of the Q-filtered speed estimate over T_s times J_bar/p,
    and every other term of the nominal inverse evaluated at t_k-1 and low-passed the same way; each of these
    states must take the value its path computes (u_k-2 and v_k-1 the ones of one sample earlier). Any other
    pairing leaves a lag that the DOB reports as disturbance."""
    residual, derived = c.dob_alignment()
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
    """c1, c2 of (53)-(54) over the operating envelope (estimates, labelled):
    c1 = (K + M / (sigma + delta)) / J_bar, the closed loop's linear growth in z (boundary-layer slope included);
    c2 = (b_m + b_a / N_g^2) / p: d_l depends on z through the velocity-dependent friction the model lumps, its
    mechanical viscous part taken 100 % uncertain (the electrical damping is in the nominal model)."""
    from seca.derivation.lyapunov import theorem2_estimates as estimate_expressions

    premises = {c.J_bar: ctx.premises.J_bar, c.p_gain: ctx.premises.p}
    c1, c2 = (ctx.number(e.subs(premises)) for e in estimate_expressions())
    return {"c1": c1, "c2": c2, "p": ctx.number(ctx.premises.p), "J_bar": ctx.number(ctx.premises.J_bar),
            "K": ctx.values["K_z"]}


def check_tau_q(ctx: AuditContext) -> Verdict:
    est = theorem2_estimates(ctx)
    tau_star = invariant_tau_q_star()
    value = float(tau_star.subs({sp.Symbol(k, positive=True): val for k, val in est.items()}))
    tau_q = ctx.values["tau_q"]
    ok = 0 < tau_q < value
    numbers = {sp.Symbol(k, positive=True): val for k, val in est.items() if k != "c2"}
    c2_limit = float(_c2_at_tau_q_star().subs(numbers).subs(sp.Symbol("tau_q", positive=True), tau_q))
    return Verdict(ok, f"tau_q = {tau_q:.4g} s < tau_q* = {value:.4g} s (invariant form, estimates c1 = "
                       f"{est['c1']:.4g} 1/s, c2 = {est['c2']:.4g} V s/rad); the condition holds while "
                       f"|dd_l/dz| < {c2_limit:.4g} V s/rad",
                   sp.latex(sp.Eq(sp.Symbol(r"\tau_q^*"), tau_star)))


def _units() -> dict[str, object]:
    from seca.hardware import FIELDS, gain_fields, unit_registry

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
    from seca.hardware import unit_registry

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
    from seca.hardware import unit_registry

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
    from seca.hardware import unit_registry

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
    from pint import DimensionalityError, Quantity

    dimensions = {q.dimensionality for q in quantities if isinstance(q, Quantity)}  # a computed 0 keeps its unit
    dimensions |= {Quantity(1).dimensionality for q in quantities if not isinstance(q, Quantity) and q != 0}
    if len(dimensions) > 1:
        raise DimensionalityError(*list(dimensions)[:2], extra_msg=" (branches or arguments of one expression)")


def _carrier(values: list[object]) -> object:
    """The value that carries the unit of values of one dimension: the first quantity (a literal 0 has none)."""
    from pint import Quantity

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
    from seca.hardware import unit_registry

    ureg = unit_registry()
    units = _units()
    units.update({name: ureg(unit) for name, _, unit, *_ in c.controller_constants()})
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
    from .singular_perturbation import convergence_table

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


OBLIGATIONS: tuple[Obligation, ...] = (
    Obligation("model.wedge_torque", "(5), (7), (8), (10)", "identity", "wedge term of (5) is beta F_n",
               check_wedge_torque),
    Obligation("reduction.a1_limit", "(1a), (11)", "limit", "A1: L_m -> 0 gives (11)", check_a1_limit),
    Obligation("reduction.a2_limit", "(10), (12), (14)", "limit", "A2: J_a -> 0 gives (12), (14)", check_a2_limit),
    Obligation("reduction.time_scales", "A1, A2", "numeric", "time-scale separation of the hardware",
               check_time_scales, hardware=True),
    Obligation("reduction.trajectories", "(1)-(10), (18)", "numeric",
               "full and reduced trajectories converge as L_m, J_a -> 0", check_trajectories, hardware=True),
    Obligation("static.relations", "(13)-(16b)", "identity", "plate angle, normal force, Phi", check_static_relations),
    Obligation("static.reaction_stiffness", "(19d)", "identity", "r(mu) from the gear-train torque",
               check_reaction_stiffness),
    Obligation("reduced.constants", "(19a)-(19c)", "identity", "J_bar, p, q", check_reduced_constants),
    Obligation("static.no_self_locking", "(15b), P_mu", "numeric", "xi(mu) > 0 on [mu_min, mu_max]",
               check_no_self_locking, hardware=True),
    Obligation("error.system", "(21)-(22)", "identity", "open-loop error system", check_error_system),
    Obligation("control.closed_loop", "(23)-(27)", "identity", "closed loop under the control law",
               check_control_law),
    Obligation("theorem1.identity", "(34)-(36), (30), (32), (33)", "identity",
               "dV/dt free of estimation errors under the adaptation laws", check_adaptation_identity),
    Obligation("theorem1.inequality", "(36)-(37)", "inequality", "dV/dt <= -K z^2 for |p d_h| <= M",
               check_theorem1_inequality),
    Obligation("theorem1.switching_gain", "(36)", "numeric", "M >= |p d_h| (estimate)", check_switching_gain,
               hardware=True),
    Obligation("adaptation.projection", "(30)-(31)", "inequality", "projection keeps xi(mu_hat) > 0",
               check_projection, hardware=True),
    Obligation("mu_hat.rate", "(39)-(44)", "identity", "mu_hat law by the chain rule", check_mu_hat_rate),
    Obligation("mu_hat.inverse", "(25)", "identity", "mu_hat from r_hat inverts (25)", check_mu_inverse),
    Obligation("dob.filter", "(45)-(47)", "identity", "DOB: unit DC gain, proper realization, exact ZOH",
               check_dob),
    Obligation("dob.sample_alignment", "(45)-(47)", "identity",
               "DOB: input and speed paths aligned at the sample level (ZOH, backward difference)",
               check_dob_alignment),
    Obligation("theorem2.young", "(53)-(56)", "inequality", "the bounds (55)-(56), c3 corrected",
               check_theorem2_young),
    Obligation("theorem2.chain", "(56)-(57), (48)", "inequality", "negative definiteness under (48)",
               check_theorem2_chain),
    Obligation("theorem2.units", "(48), (50)", "units", "K > 1/2 is not unit-invariant; tau_q* is",
               check_units_of_48),
    Obligation("theorem2.tau_q", "(48)", "numeric", "tau_q < tau_q* in the hardware's units (estimates)",
               check_tau_q, hardware=True),
    Obligation("units.exports", "(14)-(44)", "units", "generated relations are dimensionally consistent",
               check_units_of_exports),
    Obligation("units.controller", "(23)-(33), (46)", "units", "control law and adaptation laws are consistent",
               check_units_of_controller),
    Obligation("units.discrete_step", "(21)-(47)", "units",
               "the generated step: every local and every state field in its documented unit",
               check_units_of_discrete_step),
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
