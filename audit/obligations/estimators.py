"""The estimators: the projection (30)-(31) that keeps mu_hat in range (xi > 0) and the projection lemma of
(30), (32), (33); mu_hat from r_hat, the inverse of (25), and its rate by the chain rule (39)-(44); the
disturbance observer's Q-filter (45)-(47) and its alignment at the sample level.
"""

from __future__ import annotations

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict, identity, is_zero
from seca.audit.obligations.generated_step import _euler_argument, generated_outputs
from seca.audit.obligations.model import check_no_self_locking
from seca.audit.proofs import ProofResult, plain, prove
from seca.derivation import controller as c
from seca.derivation import discretization, law
from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation.cache import derived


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
