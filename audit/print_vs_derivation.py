"""Print vs derivation: every numbered equation as printed (:mod:`.printed`) against the derived relation.

The derived side is taken from the derivation modules (reduction, controller, friction_estimate) and renamed to
the printed names; only the model's definitions ((4), (6)-(9), (15), (19e), the error definitions (20)-(21)) are
written here, as the model states them. A printed relation is ``same`` when its residual equals the derived
residual up to a nonzero constant factor after the model's definitions (k_b, xi, w, tan(alpha) = beta / (2 r_p))
are expanded and the printed-only notation of :data:`.printed.READINGS` is read; ``differs`` otherwise, and
``not symbolic`` where the print is a set, a statement or a piecewise law the derivation does not restate.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from seca.derivation import controller as c
from seca.derivation import friction_estimate, reduction
from seca.derivation import symbols as s

from . import printed as pr

RENAME = {"b_viscous_m": "b_m", "lambda_z": "lam", "K_z": "K", "M_z": "M", "sigma_z": "sigma", "delta_z": "delta",
          "epsilon_r": "epsilon", "omega_hat": "omega_m", "p_gain": "p", "phi2": "phi2p", "phi2_hat": "phi2p_hat",
          "theta_c": "theta_m", "domega_mr": "omega_mr_dot", "d_hat": "d_hat", "r_hat_rate": "r_hat_dot"}


def N(name: str) -> sp.Symbol:
    """A printed-namespace symbol."""
    return pr._namespace()[name]


def to_printed(expression: sp.Expr) -> sp.Expr:
    """Rename the derivation's symbols to the printed names (sgn for s_omega, sgn(z) for sat_z)."""
    namespace = pr._namespace()
    sgn = namespace["sgn"]
    mapping: dict[sp.Basic, sp.Basic] = {}
    for symbol in expression.free_symbols:
        if symbol.name == "s_omega":
            mapping[symbol] = sgn(N("omega_m"))
        elif symbol.name == "sat_z":
            mapping[symbol] = sgn(N("z"))
        else:
            mapping[symbol] = sp.Symbol(RENAME.get(symbol.name, symbol.name), real=True)
    return expression.xreplace(mapping)


def expand_definitions(expression: sp.Basic, keep: frozenset[str] = frozenset()) -> sp.Basic:
    """Expand the model's definitions (15a), (15b), (19a) w, (26), and tan(alpha) = beta / (2 r_p) of (8)."""
    definitions = {
        "k_b": N("xi") * N("k_p") * N("beta"), "xi": N("beta") - N("mu") * N("R_c"),
        "k_b_hat": N("xi_hat") * N("k_p") * N("beta"), "xi_hat": N("beta") - N("mu_hat") * N("R_c"),
        "w": N("k_a") / N("N_g") ** 2,
    }
    for _ in range(3):
        expression = expression.subs({N(k): v for k, v in definitions.items() if k not in keep})
    return expression.subs(sp.tan(N("alpha")), N("beta") / (2 * N("r_p")))


def _eq(lhs: str | sp.Expr, rhs: sp.Expr) -> sp.Eq:
    return sp.Eq(N(lhs) if isinstance(lhs, str) else lhs, rhs, evaluate=False)


@cache
def derived_relations() -> dict[str, tuple[sp.Basic | None, str]]:
    """label -> (derived relation in printed names, or None with a textual derived form)."""
    model = reduction.reduced_model()
    theta_a = to_printed(reduction.plate_angle(s.mu, s.theta_m))
    phi = to_printed(reduction.normal_force_gain(s.mu))
    r = to_printed(reduction.reaction_stiffness(s.mu))
    r_at_hat = to_printed(reduction.reaction_stiffness(s.mu_hat))
    T_a = N("k_a") * (N("theta_m") / N("N_g") - N("theta_a"))
    mu_rate = to_printed(friction_estimate.mu_hat_rate())
    law = to_printed(c.control_law())
    closed = to_printed(c.closed_loop().subs({c.r_true: N("r"), c.phi1_true: N("phi1")}))
    rates = {k: to_printed(v) for k, v in c.adaptation_rates().items()}
    sgn = pr._namespace()["sgn"]
    z, d_tilde = N("z"), N("d_l_tilde")
    p, c1, c2 = N("p"), N("c1"), N("c2")
    c3_derived = c1 * c2 + p
    rows: dict[str, tuple[sp.Basic | None, str]] = {
        **full_model_rows(),
        "(4)": (_eq("T_a", T_a), "model"),
        "(6)": (_eq("T_c", N("mu") * N("R_c") * N("F_n")), "model"),
        "(7)": (_eq("F_p", N("F_n") / sp.cos(N("alpha"))), "model"),
        "(8)": (_eq("beta", 2 * N("r_p") * sp.tan(N("alpha"))), "model"),
        "(8) x_p": (_eq("x_p", N("beta") * N("theta_a")), "model"),
        "(9)": (_eq("F_n", N("k_p") * N("beta") * N("theta_a")), "model"),
        "(11)": (_eq("u", N("R_m") * N("i_m") + N("k_m") * N("omega_m")), "(1a) at L_m = 0"),
        "(12)": (_eq(N("beta") * N("F_n"), N("T_a") + N("mu") * N("R_c") * N("F_n")),
                 "(10) at J_a = 0, T_fa dropped"),
        "(13)": (_eq("F_n", T_a / (N("beta") - N("mu") * N("R_c"))), "(12) solved for F_n"),
        "(14)": (_eq("theta_a", theta_a * N("theta_m") / N("theta_m")), "solution of (4), (9), (12)"),
        "(15a)": (_eq("k_b", N("xi") * N("k_p") * N("beta")), "definition"),
        "(15b)": (_eq("xi", to_printed(reduction.xi(s.mu))), "read off (12)"),
        "(16a)": (_eq("F_n", N("Phi") * N("theta_m")), "definition of Phi"),
        "(16b)": (_eq("Phi", phi), "F_n / theta_m of the solution"),
        "(19a)": (_eq("J_m_bar", to_printed(model.J_bar)), "rigid free-space reflection of J_a through N_g"),
        "(19a) w": (_eq("w", N("k_a") / N("N_g") ** 2), "limit of r for a rigid wedge"),
        "(19b)": (_eq("p", to_printed(model.p)), "(11) in (1b)"),
        "(19c)": (_eq("q", to_printed(model.q)), "(11) in (1b)"),
        "(19d)": (_eq("r", r), "T_a / N_g per theta_m with (14)"),
        "(20)": (_eq("e_m", N("e_f") / N("Phi")), "(16a) is linear: e_f = Phi e_m"),
        "(21)": (_eq("z", N("e_m_dot") + N("lam") * N("e_m")), "definition"),
        "(22) omega_mr_dot": (_eq("omega_mr_dot", N("theta_md_ddot") + N("lam") * N("e_m_dot")),
                              "d/dt (dtheta_md + lambda e_m)"),
        "(22)": (_eq(N("J_m_bar") * N("z_dot"), to_printed(c.open_loop_error_system())), "(18) in dz/dt"),
        "(23)": (_eq("u", (N("u_r") + N("M") * sgn(z)) / p + N("u_d")), "the solved law grouped as (24a)-(24e)"),
        **law_parts(law),
        "(25)": (_eq("r_hat", r_at_hat), "(19d) at mu_hat"),
        "(27)": (_eq(N("J_m_bar") * N("z_dot"), closed), "(22) under the law"),
        "(29)": (sp.Eq(pr._namespace()["sat"](z), to_printed(c.saturation(c.z))),
                 "continuous boundary layer (seca)"),
        "(30)": (_eq("r_hat_dot", sp.Piecewise((rates["r_hat"], sp.Or(N("kappa") < 0,
                                                                        N("grad_kappa") * rates["r_hat"] <= 0)),
                                                (0, True))), "cancels r_tilde in dV/dt; projection passes the "
                                                             "update where it points inward"),
        "(31)": (_eq("dr_hat_dk_b_hat", sp.diff(N("w") * N("k_b_hat") / (N("k_b_hat") + N("k_a")), N("k_b_hat"))),
                 "d/dk_b of (25)"),
        "(33) initial": (_eq("phi2p_hat_0", N("phi2") + N("q")), "phi_2' = phi_2 + q"),
        "(36)": (_eq("V_dot", -N("K") * z**2 - N("p") * N("d_h") * z - N("M") * sp.Abs(z)
                     + N("r_tilde") * (N("theta_m") * z - N("r_hat_dot") / N("epsilon"))
                     + N("phi1_tilde") * (sgn(N("omega_m")) * z - N("phi1_hat_dot") / N("delta_1"))
                     + N("phi2p_tilde") * (N("omega_m") * z - N("phi2p_hat_dot") / N("delta_2"))),
                 "dV/dt along (27)"),
        "(39)": (_eq("r_hat_dot", N("w") * N("k_a") / (N("k_b_hat") + N("k_a")) ** 2 * N("k_b_hat_dot")),
                 "chain rule on (25)"),
        "(42)": (_eq("k_b_hat_dot", -N("k_p") * N("R_c") * N("beta") * N("mu_hat_dot")), "d/dt of (26)"),
        "(43)": (_eq("mu_hat_dot", mu_rate), "(39)-(42) solved"),
        "(44)": (_eq("mu_hat_dot", mu_rate), "(43) with (41)"),
        "(47)": (_eq(N("tau_q") * N("d_l_hat_dot"), -N("d_hat") + N("d_l")), "Q(s) = 1/(tau_q s + 1)"),
        "(51)": (_eq("W_dot", -N("K") * z**2 - N("p") * d_tilde * z - d_tilde**2 / N("tau_q")
                     + N("dd_l_dz") * d_tilde * N("z_dot")), "(37) and (49) in dW/dt"),
        "(53)": (N("z_dot") <= c1 * sp.Abs(z) + p / N("J_m_bar") * sp.Abs(d_tilde), "from (27) / J_bar"),
        "(55)": (N("W_dot") <= -N("K") * z**2 - d_tilde**2 / N("tau_q") + N("c3") * sp.Abs(z) * sp.Abs(d_tilde)
                 + N("c4") * d_tilde**2, "with c3 = c1 c2 + p"),
        "(57) c3": (_eq("c3", c3_derived), "-p d z <= +p |z||d|"),
        "(57) c4": (_eq("c4", c2 * p), "c2 p |d|^2"),
        "(48)": (None, "K > 0 and tau_q < tau_q* = 1/(c2 p/J_bar + 2 p c1 c2/K) in the invariant form"),
        **proof_rows(),
    }
    return rows


def proof_rows() -> dict[str, tuple[sp.Basic, str]]:
    """Definitions and proof steps of Theorems 1-2 in printed names; each derived here from the ones before."""
    ns = pr._namespace()
    sgn, proj, T_f, Q = ns["sgn"], ns["Proj"], ns["T_f"], ns["Q"]
    z, d, omega = N("z"), N("d_l_tilde"), N("omega_m")
    K, p, tau, c1, c2, c3, c4 = (N(n) for n in ("K", "p", "tau_q", "c1", "c2", "c3", "c4"))
    tilde = {"r": ("r_tilde", "r", "r_hat", "epsilon"), "phi1": ("phi1_tilde", "phi1", "phi1_hat", "delta_1"),
             "phi2p": ("phi2p_tilde", "phi2p", "phi2p_hat", "delta_2")}
    V = N("J_m_bar") * z**2 / 2 + sum(N(t) ** 2 / (2 * N(g)) for t, _, _, g in tilde.values())
    # (35): d/dt of (34) with constant true parameters, d tilde/dt = -d hat/dt
    time = sp.Symbol("time")
    V_t = V.subs({z: sp.Function("zf")(time), **{N(t): sp.Function(t + "_f")(time) for t, _, _, _ in
                                                  tilde.values()}})
    V_dot = sp.diff(V_t, time).subs(sp.Derivative(sp.Function("zf")(time), time), N("z_dot"))
    for t, _, hat, _ in tilde.values():
        V_dot = V_dot.subs(sp.Derivative(sp.Function(t + "_f")(time), time), -N(hat + "_dot"))
        V_dot = V_dot.subs(sp.Function(t + "_f")(time), N(t))
    V_dot = V_dot.subs(sp.Function("zf")(time), z)
    regressors = {"r": N("theta_m"), "phi1": sgn(omega), "phi2p": omega}
    line1 = z * (sum(N(t) * regressors[k] for k, (t, _, _, _) in tilde.items()) - K * z - p * N("d_h")
                 - N("M") * sgn(z)) - sum(N(t) * N(hat + "_dot") / N(g) for t, _, hat, g in tilde.values())
    return {
        "(17)": (_eq(T_f(omega), N("phi1") * sgn(omega) + N("phi2") * omega), "A3: velocity-only friction"),
        "(18)": (_eq(N("J_m_bar") * N("omega_m_dot") + N("q") * omega + T_f(omega) + N("r") * N("theta_m"),
                     p * (N("u") + N("d"))), "(1b) with (11), (14), (17)"),
        "(19e)": (_eq("d", N("d_h") + N("d_l")), "definition"),
        "(20) e_f": (_eq("e_f", N("F_nd") - N("F_n")), "definition"),
        "(20) e_m": (_eq("e_m", N("theta_md") - N("theta_m")), "definition"),
        "(20) e_m_dot": (_eq("e_m_dot", N("theta_md_dot") - omega), "definition"),
        "(22) phi2p": (_eq("phi2p", N("phi2") + N("q")), "definition"),
        "(26)": (_eq("k_b_hat", N("xi_hat") * N("k_p") * N("beta")), "(15a) at mu_hat"),
        **{f"(27) {t}": (_eq(t, N(true) - N(hat)), "definition") for t, true, hat, _ in tilde.values()},
        "(27) d_l_tilde": (_eq("d_l_tilde", N("d_l") - N("d_hat")), "definition"),
        "(30) initial": (_eq("r_hat_0", N("r_0")), "initial value"),
        "Proj": (sp.Eq(proj(N("zeta")), sp.Piecewise(
            (N("zeta"), sp.Or(N("kappa") < 0, N("grad_kappa") * N("zeta") <= 0)),
            ((1 - N("epsilon") * N("grad_kappa") ** 2 / (N("grad_kappa") * N("epsilon") * N("grad_kappa")))
             * N("zeta"), True))),
                 "the standard operator passes the update unchanged where it points inward (grad kappa^T zeta <= "
                 "0); seca projects by clamping onto the box of bounds"),
        "(32)": (_eq("phi1_hat_dot", proj(N("delta_1") * sgn(omega) * z)), "cancels phi1_tilde in dV/dt"),
        "(33)": (_eq("phi2p_hat_dot", proj(N("delta_2") * omega * z)), "cancels phi2p_tilde in dV/dt"),
        "(32) initial": (_eq("phi1_hat_0", sp.Symbol("phi1_0", real=True)),
                         "seca starts phi1_hat at phi1_0 = T_cm + T_ca / N_g (f_s is undefined in the paper)"),
        "(34)": (_eq("V", V), "definition"),
        "(35)": (_eq("V_dot", V_dot), "d/dt of (34)"),
        "(36) line 1": (_eq("V_dot", line1), "(35) with (27)"),
        "(36) M": (N("M") >= sp.Abs(p * N("d_h")), "the condition of (36)-(37)"),
        "(37)": (N("V_dot") <= -K * z**2, "(36) with (30), (32), (33) and M >= |p d_h|"),
        "(38)": (sp.Eq(sp.Limit(z, N("t"), sp.oo), 0), "Barbalat"),
        "Theorem 1": (sp.Eq(sp.Limit(N("e_m"), N("t"), sp.oo), 0), "the tracking error e_m, not theta_m, -> 0"),
        "(31) sign": (N("w") * N("k_a") / (N("k_b_hat") + N("k_a")) ** 2 > 0, "w, k_a > 0"),
        "(40)": (_eq("k_b_hat_dot", (N("k_b_hat") + N("k_a")) ** 2 / (N("w") * N("k_a")) * N("r_hat_dot")),
                 "(39) solved"),
        "(41)": (_eq("k_b_hat", N("xi_hat") * N("k_p") * N("beta")), "(15a) at mu_hat"),
        "(45)": (_eq(N("J_m_bar") * N("omega_m_dot") + N("q") * omega + T_f(omega) + N("r") * N("theta_m"),
                     p * N("u_n")), "(18) with d = 0"),
        "(46)": (_eq("d_hat", Q(N("s")) * (N("u_n") - N("u"))), "definition"),
        "(47) initial": (_eq("d_hat_0", sp.Integer(0)), "initial value"),
        "(49)": (_eq("d_l_tilde_dot", -d / tau + N("dd_l_dz") * N("z_dot")), "(47) in d/dt (d_l - d_hat)"),
        "(50)": (_eq("W", N("V") + d**2 / 2), "definition (not unit-consistent: see theorem2.units)"),
        "(51) line 1": (_eq("W_dot", N("V_dot") + d * N("d_l_tilde_dot")), "d/dt of (50)"),
        "(54)": (sp.Abs(N("dd_l_dz")) <= c2, "assumption"),
        "(55) line 1": (N("W_dot") <= -K * z**2 - p * d * z - d**2 / tau
                        + sp.Abs(d) * sp.Abs(N("dd_l_dz")) * (c1 * sp.Abs(z) + p / N("J_m_bar") * sp.Abs(d)),
                        "(51) with (53), (54)"),
        "(56)": (N("W_dot") <= -K * z**2 - d**2 / tau + z**2 / 2 + c3**2 / 2 * d**2 + c4 * d**2,
                 "Young: c3 |z||d| <= z^2/2 + c3^2 d^2/2"),
        "(57)": (N("W_dot") <= -(K - sp.Rational(1, 2)) * z**2 - (1 / tau - c3**2 / 2 - c4) * d**2, "(56) collected"),
        "(48) tau_q_star": (_eq("tau_q_star", 1 / (c3**2 / 2 + c4)), "(57), the paper's normalization"),
    }


def law_parts(law: sp.Expr) -> dict[str, tuple[sp.Basic, str]]:
    """(24a)-(24e) read off the solved law: each part collects the law's terms in its regressors; the parts
    must add up to the law (checked)."""
    sgn = pr._namespace()["sgn"]
    p, z = N("p"), N("z")
    terms = sp.Add.make_args(sp.expand(law * p))
    part = {"u_0": sp.Integer(0), "u_a1": sp.Integer(0), "u_a2": sp.Integer(0), "u_d": sp.Integer(0),
            "switch": sp.Integer(0)}
    for term in terms:
        if term.has(N("d_hat")):
            part["u_d"] += term / p
        elif term.has(N("r_hat")):
            part["u_a1"] += term
        elif term.has(N("phi1_hat")) or term.has(N("phi2p_hat")):
            part["u_a2"] += term
        elif term.has(sgn(z)):
            part["switch"] += term
        else:
            part["u_0"] += term
    recombined = (part["u_0"] + part["u_a1"] + part["u_a2"] + part["switch"]) / p + part["u_d"]
    if sp.simplify(recombined - law) != 0:
        raise AssertionError("the parts of the law do not add up to it")
    return {
        "(24a)": (_eq("u_r", N("u_0") + N("u_a1") + N("u_a2")), "grouping of the solved law"),
        "(24b)": (_eq("u_0", part["u_0"]), "terms of the solved law without estimates"),
        "(24c)": (_eq("u_a1", part["u_a1"]), "the r_hat term of the solved law"),
        "(24d)": (_eq("u_a2", part["u_a2"]), "the friction terms of the solved law"),
        "(24e)": (_eq("u_d", part["u_d"]), "the DOB term of the solved law"),
    }


def full_model_rows() -> dict[str, tuple[sp.Basic, str]]:
    """(1a), (1b), (3), (5), (10) from :mod:`.full_model`, with time derivatives renamed to the printed _dot."""
    from seca.derivation import full_model as fm

    model = fm.full_model()
    namespace = pr._namespace()
    replace = {
        fm.i_m.diff(s.t): N("i_m_dot"), fm.theta_m_t.diff(s.t, 2): N("omega_m_dot"),
        fm.theta_a_t.diff(s.t, 2): N("omega_a_dot"),
        fm.T_fm(fm.omega_m_t): namespace["T_fm"](N("omega_m")), fm.T_fa(fm.omega_a_t): namespace["T_fa"](N("omega_a")),
        fm.theta_m_t.diff(s.t): N("omega_m"), fm.theta_a_t.diff(s.t): N("omega_a"),
        fm.i_m: N("i_m"), fm.theta_m_t: N("theta_m"), fm.theta_a_t: N("theta_a"),
    }

    def convert(equation: sp.Eq) -> sp.Eq:
        lhs, rhs = equation.lhs, equation.rhs
        for old, new in replace.items():
            lhs, rhs = lhs.subs(old, new), rhs.subs(old, new)
        return sp.Eq(to_printed(lhs), to_printed(rhs), evaluate=False)

    T_a_symbol = {N("k_a") * (N("theta_m") / N("N_g") - N("theta_a")): N("T_a")}
    F_n = N("k_p") * N("beta") * N("theta_a")
    plate_slip = convert(model.plate_slip).subs(T_a_symbol)
    slip_wedge = convert(model.plate_slip_wedge).subs(T_a_symbol).subs(F_n, N("F_n"))
    plate_slip = plate_slip.subs(N("mu") * N("R_c") * F_n, N("T_c")).subs(F_n / sp.cos(N("alpha")), N("F_p"))
    return {
        "(1a)": (convert(model.motor_electrical), "the model"),
        "(1b)": (convert(model.motor_mechanical).subs(T_a_symbol), "the model"),
        "(3)": (convert(model.plate_open).subs(T_a_symbol), "the model"),
        "(5)": (plate_slip, "the model"),
        "(10)": (slip_wedge, "(5) with (6), (7), (9)"),
    }


def _residual(relation: sp.Basic) -> sp.Expr:
    return relation.lhs - relation.rhs


def same(printed_relation: sp.Basic, derived_relation: sp.Basic, keep: frozenset[str]) -> bool:
    """Equal residuals up to a nonzero constant factor (a positive one for inequalities of the same sense)."""
    if printed_relation.rel_op != derived_relation.rel_op:
        return False
    a = sp.simplify(expand_definitions(_residual(printed_relation), keep))
    b = sp.simplify(expand_definitions(_residual(derived_relation), keep))
    if sp.simplify(a - b) == 0:
        return True
    if a == 0 or b == 0:
        return False
    ratio = sp.simplify(a / b)
    if not (ratio.is_number and ratio != 0):
        return False
    return printed_relation.rel_op == "==" or bool(ratio > 0)


def _defined_symbol(relation: sp.Basic) -> frozenset[str]:
    lhs = getattr(relation, "lhs", None)
    return frozenset({lhs.name}) if isinstance(lhs, sp.Symbol) else frozenset()


def compare(equation: pr.PrintedEquation) -> dict[str, str]:
    printed_relation = pr.parse(equation, reading=True)
    derived, how = derived_relations().get(equation.label, (None, ""))
    row = {"equation": equation.label, "printed": equation.latex, "printed_latex": equation.latex}
    note = equation.note
    if equation.extraction:
        note = f"{note} [extraction repaired: {equation.extraction}]".strip()
    if printed_relation is None or derived is None:
        verdict = "differs" if equation.label == "(48)" else "not compared"
        derived_text = how or "not restated by the derivation (see the note)"
        row.update(derived=derived_text, derived_latex=r"\text{" + derived_text.replace("_", r"\_") + "}",
                   verdict=verdict, note=note)
        return row
    keep = _defined_symbol(printed_relation)
    verdict = "same" if same(printed_relation, derived, keep) else "differs"
    row.update(derived=str(derived), derived_latex=sp.latex(derived), verdict=verdict,
               note=f"derived: {how}. {note}".strip(), printed_mathml=_mathml(printed_relation),
               derived_mathml=_mathml(derived))
    return row


def _mathml(relation: sp.Basic) -> str:
    from sympy.printing.mathml import mathml

    try:
        body = mathml(relation, printer="presentation")
    except Exception:  # a construct SymPy's MathML printer lacks: fall back to the text form
        return f"<code>{relation}</code>"
    return f'<math xmlns="http://www.w3.org/1998/Math/MathML">{body}</math>'



def compare_all() -> list[dict[str, str]]:
    """One row per printed equation of sections II-III (every label of :mod:`.printed`)."""
    return [compare(equation) for equation in pr.PRINTED]
