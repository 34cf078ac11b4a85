"""Print vs derivation: every numbered equation as printed (:mod:`.printed`) against the paper's own law.

The derived side is the paper's law as the paper states it, taken from the derivation modules (reduction,
controller, friction_estimate, full_model) without seca's extensions (phi0_hat, the composite DOB term; listed in
:data:`EXTENSIONS`), renamed to the printed names, or computed by SymPy from rows derived before it
(:func:`derived_steps`, :func:`proof_steps`); definitions, model statements and assumptions are written as stated
(:data:`DEFINITIONS`). Two residuals are the same relation when they are equal up to a nonzero constant factor
(a positive one for inequalities) after the model's definitions (k_b, xi, w, tan(alpha) = beta / (2 r_p)) are
expanded. Each row gets a category (:data:`CATEGORIES`): ``same`` as extracted; ``notation`` once the printed
notation (:data:`.printed.READINGS`, the row's ``readings``) is read; ``extraction damage`` once the row's
``damage`` (a lost dot, bar or absolute value, a misread letter) is repaired; ``misprint`` otherwise, each
non-same row with a witness (:func:`residual_witness`); ``not compared`` where the print is a set, a statement,
or nothing the model determines.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import sympy as sp
from sympy.core.function import AppliedUndef

from seca.derivation import friction_estimate, law, reduction
from seca.derivation import full_model as fm
from seca.derivation import symbols as s

from . import printed as pr
from .latex import latex

RENAME = {"b_viscous_m": "b_m", "lambda_z": "lam", "K_z": "K", "M_z": "M", "sigma_z": "sigma", "delta_z": "delta",
          "epsilon_r": "epsilon", "omega_hat": "omega_m", "p_gain": "p", "phi2": "phi2p", "phi2_hat": "phi2p_hat",
          "theta_c": "theta_m", "domega_mr": "omega_mr_dot", "d_hat": "d_hat", "r_hat_rate": "r_hat_dot"}


def paper_law(expression: sp.Expr) -> sp.Expr:
    """The paper's law, as (18)-(27) state it: seca's friction offset phi0 (true value and estimate phi0_hat) is
    not in the paper, so it is set to zero (listed in :data:`EXTENSIONS`)."""
    return expression.subs({law.phi0_true: 0, law.phi0_hat: 0})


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
    printed_law = to_printed(paper_law(law.control_law()))
    closed = to_printed(paper_law(law.closed_loop()).subs({law.r_true: N("r"), law.phi1_true: N("phi1")}))
    rates = {k: to_printed(v) for k, v in law.adaptation_rates().items()}
    sgn = pr._namespace()["sgn"]
    z, d_tilde = N("z"), N("d_l_tilde")
    p, c1, c2 = N("p"), N("c1"), N("c2")
    c3_derived = c1 * c2 + p
    # (27) / J_bar: the coefficient of d_l (d_tilde_l = d_l - d_hat) in dz/dt, sign dropped for (53)
    d_gain = sp.Abs(sp.expand(closed / N("J_m_bar")).coeff(N("d_l")))
    d_gain = d_gain.subs(sp.Abs(N("p") / N("J_m_bar")), N("p") / N("J_m_bar"))  # p, J_bar > 0
    # dV/dt along (27) with the rates of (30), (32), (33) (the estimation errors cancel), d_l = d_hat + d_tilde_l
    v_dot = sp.expand(z * closed.subs({N("r"): N("r_hat"), N("phi1"): N("phi1_hat"), N("phi2p"): N("phi2p_hat"),
                                       N("d_l"): N("d_hat") + d_tilde})).subs(z * sgn(z), sp.Abs(z))
    w_dot = v_dot + d_tilde * (-d_tilde / N("tau_q") + N("dd_l_dz") * N("z_dot"))  # (50) with (49)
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
        "(22)": (_eq(N("J_m_bar") * N("z_dot"), to_printed(paper_law(law.open_loop_error_system()))),
                 "(18) in dz/dt"),
        "(23)": (_eq("u", (N("u_r") + N("M") * sgn(z)) / p + N("u_d")), "the solved law grouped as (24a)-(24e)"),
        **law_parts(printed_law),
        "(25)": (_eq("r_hat", r_at_hat), "(19d) at mu_hat"),
        "(27)": (_eq(N("J_m_bar") * N("z_dot"), closed), "(22) under the law"),
        "(29)": (sp.Eq(pr._namespace()["sat"](z), to_printed(law.saturation(law.z))),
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
        "(51)": (N("W_dot") <= w_dot.subs({N("d_h"): 0, N("M"): 0}),
                 "dW/dt along (27) with (30), (32), (33), (49); the dropped -p d_h z - M|z| is <= 0 for M >= |p d_h|"),
        "(53)": (sp.Abs(N("z_dot")) <= c1 * sp.Abs(z) + d_gain * sp.Abs(d_tilde),
                 "|d_tilde_l coefficient| of (27) / J_bar (the paper's c_1 |z| kept)"),
        "(55)": (N("W_dot") <= -N("K") * z**2 - d_tilde**2 / N("tau_q") + N("c3") * sp.Abs(z) * sp.Abs(d_tilde)
                 + N("c4") * d_tilde**2, "with c3 = c1 c2 + p"),
        "(57) c3": (_eq("c3", c3_derived), "-p d z <= +p |z||d|"),
        "(57) c4": (_eq("c4", c2 * d_gain), "c2 times the d_tilde_l coefficient of (53), from (27)"),
        **proof_rows(),
    }
    rows.update(derived_steps(rows, closed, r_at_hat, T_a))
    rows.update(proof_steps(rows, rates))
    return rows


def _time_derivative(expression: sp.Expr, names: dict[str, str]) -> sp.Expr:
    """d/dt of ``expression`` whose symbols ``names`` vary in time (name -> the printed name of its rate)."""
    time = sp.Symbol("time")
    moving = {N(name): sp.Function(f"{name}_of_t")(time) for name in names}
    rate = sp.diff(expression.subs(moving), time)
    for name, f in moving.items():
        rate = rate.subs(sp.Derivative(f, time), N(names[name.name]))
    return rate.subs({f: name for name, f in moving.items()})


def proof_steps(rows: dict[str, tuple[sp.Basic | None, str]], rates: dict[str, sp.Expr]
                ) -> dict[str, tuple[sp.Basic, str]]:
    """Rows of the error system and of the proofs derived from the rows before them: the rates of (20), (22),
    the error identity (20), the adaptation laws (32), (33), the sign of (31), (37) from (36), (49) from (47),
    (51) line 1 from (50), the bound (55) line 1 from (51), (53), (54), and c_3 of (57) read off it."""
    ns = pr._namespace()
    proj = ns["Proj"]
    z, d, c2 = N("z"), N("d_l_tilde"), N("c2")
    e_m = rows["(20) e_m"][0].rhs
    omega_mr = N("theta_md_dot") + N("lam") * N("e_m")  # (21): z = omega_mr - omega_m
    (d_hat_rate,) = sp.solve(rows["(47)"][0], N("d_l_hat_dot"))
    d_l_rate = N("dd_l_dz") * N("z_dot")  # d_l(z): its rate through z
    d_rate = (d_l_rate - d_hat_rate).subs(N("d_l"), N("d_hat") + d)
    w_dot = _time_derivative(rows["(50)"][0].rhs, {"V": "V_dot", "d_l_tilde": "d_l_tilde_dot"})
    v36 = rows["(36)"][0].rhs
    bound37 = v36.subs({N(t): 0 for t in ("r_tilde", "phi1_tilde", "phi2p_tilde")}).subs({N("M"): 0, N("d_h"): 0})
    bound51 = rows["(51)"][0].rhs
    z_dot_bound = rows["(53)"][0].rhs  # |z_dot| <= c1 |z| + p/J_bar |d_tilde_l|
    cross = N("dd_l_dz") * d * N("z_dot")
    bound55 = (sp.expand(bound51) - sp.expand(cross) + sp.Abs(d) * sp.Abs(N("dd_l_dz")) * z_dot_bound)
    young_input = sp.expand(bound55.subs(sp.Abs(N("dd_l_dz")), c2)
                            .subs(-N("p") * d * z, N("p") * sp.Abs(z) * sp.Abs(d)))
    c3 = sp.factor(young_input.coeff(sp.Abs(z) * sp.Abs(d)))
    c4 = rows["(57) c4"][0].rhs
    cross_term, square = sp.Abs(z) * sp.Abs(d), d**2
    bound_55 = sp.expand(young_input - c3 * cross_term + N("c3") * cross_term - c4 * square + N("c4") * square)
    bound_56 = bound_55.subs(N("c3") * cross_term, z**2 / 2 + N("c3") ** 2 * square / 2)  # Young's inequality
    bound_57 = sp.collect(sp.expand(bound_56), [z**2, d**2])
    return {
        "(20) e_m_dot": (_eq("e_m_dot", _time_derivative(e_m, {"theta_md": "theta_md_dot", "theta_m": "omega_m"})),
                         "d/dt of (20) e_m"),
        "(22) omega_mr_dot": (_eq("omega_mr_dot", _time_derivative(omega_mr, {"theta_md_dot": "theta_md_ddot",
                                                                              "e_m": "e_m_dot"})),
                              "d/dt of omega_mr = theta_md_dot + lambda e_m"),
        "(20)": (_eq("e_m", sp.solve(sp.Eq(N("e_f"), (N("F_nd") - N("F_n")).subs(
            {N("F_nd"): N("Phi") * N("theta_md"), N("F_n"): N("Phi") * N("theta_m")})).subs(
            N("theta_md"), N("e_m") + N("theta_m")), N("e_m"))[0]), "(16a) at theta_md and theta_m"),
        "(32)": (_eq("phi1_hat_dot", proj(rates["phi1_hat"])), "the rate that cancels phi1_tilde in dV/dt"),
        "(33)": (_eq("phi2p_hat_dot", proj(rates["phi2_hat"])), "the rate that cancels phi2p_tilde in dV/dt"),
        "(31) sign": (rows["(31)"][0].rhs > 0, "the sign of (31)"),
        "(37)": (N("V_dot") <= bound37, "(36) with the brackets zeroed by (30), (32), (33); -p d_h z - M|z| <= 0"),
        "(49)": (_eq("d_l_tilde_dot", d_rate), "d/dt (d_l(z) - d_hat) with (47)"),
        "(51) line 1": (_eq("W_dot", w_dot), "d/dt of (50)"),
        "(55) line 1": (N("W_dot") <= bound55, "(51) with dd_l/dz d z_dot <= |dd_l/dz| |d| |z_dot| and (53)"),
        "(57) c3": (_eq("c3", c3), "the |z||d_tilde_l| coefficient of (55) line 1 with (54), -p d z <= p |z||d|"),
        "(55)": (N("W_dot") <= bound_55, "(55) line 1 with (54) and -p d z <= p |z||d|, in c_3, c_4 of (57)"),
        "(56)": (N("W_dot") <= bound_56, "(55) with Young's inequality c_3 |z||d| <= z^2/2 + c_3^2 d^2/2"),
        "(57)": (N("W_dot") <= bound_57, "(56) collected in z^2 and d_tilde_l^2"),
        "(48)": (-bound_57.coeff(z, 2) > 0, "the z^2 coefficient of (57) negative"),
        "(48) tau_q_star": (_eq("tau_q_star", sp.solve(bound_57.coeff(d, 2), N("tau_q"))[0]),
                            "the tau_q at which the d_tilde_l^2 coefficient of (57) vanishes"),
    }


def derived_steps(rows: dict[str, tuple[sp.Basic | None, str]], closed: sp.Expr, r_at_hat: sp.Expr,
                  T_a: sp.Expr) -> dict[str, tuple[sp.Basic, str]]:
    """Rows derived by SymPy from rows derived before: the limits (11), (12), their solution (13), the rate
    chain (31), (39), (40), (42) from (19d) at mu_hat and (26), and dV/dt (36) along the paper's (27)."""
    sgn = pr._namespace()["sgn"]
    z = N("z")
    electrical, wedge = rows["(1a)"][0], rows["(10)"][0]
    limit_12 = sp.Eq(0, wedge.rhs.subs(pr._namespace()["T_fa"](N("omega_a")), 0))  # J_a -> 0, T_fa dropped
    (F_n,) = sp.solve(limit_12.subs(N("T_a"), T_a), N("F_n"))
    k_b_hat = expand_definitions(N("k_b_hat"))
    (mu_of_k_b,) = sp.solve(sp.Eq(N("k_b_hat"), k_b_hat), N("mu_hat"))
    r_of_k_b = sp.simplify(expand_definitions(r_at_hat).subs(N("mu_hat"), mu_of_k_b))
    rate_39 = sp.factor(sp.diff(r_of_k_b, N("k_b_hat"))) * N("k_b_hat_dot")
    (rate_40,) = sp.solve(sp.Eq(N("r_hat_dot"), rate_39), N("k_b_hat_dot"))
    tilde = {"r": ("r_hat", "r_tilde", "epsilon"), "phi1": ("phi1_hat", "phi1_tilde", "delta_1"),
             "phi2p": ("phi2p_hat", "phi2p_tilde", "delta_2")}
    errors = {N(true): N(hat) + N(err) for true, (hat, err, _) in tilde.items()}
    line1 = sp.expand(z * closed.subs(errors).subs(N("d_l"), N("d_hat"))) - sum(
        N(err) * N(hat + "_dot") / N(gain) for hat, err, gain in tilde.values())  # d_l = 0: d_tilde_l = 0
    return {
        "(11)": (electrical.subs(N("L_m"), 0), "(1a) at L_m = 0"),
        "(12)": (limit_12, "(10) at J_a = 0, T_fa dropped"),
        "(13)": (_eq("F_n", F_n), "(12) with (4) solved for F_n"),
        "(31)": (_eq("dr_hat_dk_b_hat", sp.factor(sp.diff(r_of_k_b, N("k_b_hat")))), "d/dk_b of (19d) at mu_hat"),
        "(39)": (_eq("r_hat_dot", rate_39), "chain rule on (19d) at mu_hat, written in k_b_hat"),
        "(40)": (_eq("k_b_hat_dot", rate_40), "(39) solved for the rate"),
        "(42)": (_eq("k_b_hat_dot", sp.diff(k_b_hat, N("mu_hat")) * N("mu_hat_dot")), "d/dt of (26) with (15b)"),
        "(36) line 1": (_eq("V_dot", line1), "(35) along the paper's (27) with d_l = 0"),
        "(36)": (_eq("V_dot", line1.subs(z * sgn(z), sp.Abs(z))), "(36) line 1 with z sgn(z) = |z|"),
    }


def proof_rows() -> dict[str, tuple[sp.Basic, str]]:
    """Definitions and proof steps of Theorems 1-2 in printed names; each derived here from the ones before."""
    ns = pr._namespace()
    sgn, proj, T_f, Q = ns["sgn"], ns["Proj"], ns["T_f"], ns["Q"]
    z, d, omega = N("z"), N("d_l_tilde"), N("omega_m")
    K, p, tau, c1, c2 = (N(n) for n in ("K", "p", "tau_q", "c1", "c2"))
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


#: Verdict categories: ``same``; ``notation`` (same content in other symbols: :data:`.printed.READINGS` and a row's
#: ``readings``); ``extraction damage`` (a lost dot, bar or absolute value or a misread letter of the PDF's text
#: extraction, the row's ``damage``: one policy for every row); ``misprint`` (mathematically wrong after notation
#: and extraction are read); ``not compared`` (a set, a statement, or nothing the model determines).
CATEGORIES: tuple[str, ...] = ("same", "notation", "extraction damage", "misprint", "not compared")

#: Rows whose derived side is computed (from the derivation modules, or by SymPy from rows derived before it);
#: every other compared row compares the print with a relation typed here as the model or a definition states it.
DERIVED: frozenset[str] = frozenset({
    "(1a)", "(1b)", "(3)", "(5)", "(10)", "(11)", "(12)", "(13)", "(14)", "(15b)", "(16b)", "(19a)", "(19b)",
    "(20) e_m_dot", "(22) omega_mr_dot", "(20)", "(32)", "(33)", "(31) sign", "(37)", "(49)", "(51) line 1",
    "(55) line 1", "(57) c3", "(55)", "(56)",
    "(19c)", "(19d)", "(22)", "(24b)", "(24c)", "(24d)", "(24e)", "(25)", "(27)", "(30)", "(31)", "(35)",
    "(36) line 1", "(36)", "(39)", "(40)", "(42)", "(43)", "(44)", "(48)", "(48) tau_q_star", "(51)", "(53)",
    "(57)", "(57) c4",
})

#: Rows the model does not determine: definitions, the model's own statements, assumptions, initial values; their
#: derived side is the definition as stated (``derived_kind`` "definition"). Every other row not in
#: :data:`DERIVED` is "retyped": the model determines it, and the comparison uses a relation typed here.
DEFINITIONS: frozenset[str] = frozenset({
    "(4)", "(6)", "(7)", "(8) x_p", "(8)", "(9)", "(15a)", "(16a)", "(17)", "(19a) w", "(19e)", "(20) e_f",
    "(20) e_m", "(21)", "(22) phi2p", "(26)", "(27) r_tilde", "(27) phi1_tilde", "(27) phi2p_tilde",
    "(27) d_l_tilde", "(29)", "Proj", "(30) initial", "(34)", "(36) M", "(41)", "(46)", "(47) initial", "(50)",
    "(54)",
})

#: What seca's law adds to the paper's: not compared with the print (the print does not have it), listed here.
EXTENSIONS: tuple[dict[str, str], ...] = (
    {"equations": "(22), (24b), (27)", "extension": "friction offset phi0_hat",
     "note": "seca adds phi0_hat to (22)/(24b)/(27): not in the paper (phi0_hat estimates the mean of the +/- "
             "Coulomb levels of (2)); the comparison uses the paper's law without it"},
    {"equations": "(30), (32), (33)", "extension": "composite DOB term in the adaptation",
     "note": "seca adds gain x Q[regressor] x (-p d_hat) to the rates of (30), (32), (33) (composite adaptation): "
             "not in the paper; the comparison uses the paper's z-driven rates"},
    {"equations": "(32) initial", "extension": "phi1_hat(0) = T_cm + T_ca / N_g",
     "note": "the paper starts phi1_hat at an undefined f_s; seca starts it at the lumped Coulomb friction"},
    {"equations": "(29)", "extension": "continuous boundary layer",
     "note": "seca uses z / (sigma + delta) inside |z| <= sigma (continuous); the printed z / sigma jumps at sigma"},
    {"equations": "Proj, (30)-(33)", "extension": "projection by clamping",
     "note": "seca clamps each estimate onto a box of bounds after the step; the print states a gradient projection"},
)


def _apply(text: str, pairs: tuple[tuple[str, str], ...], reverse: bool = False) -> str:
    """Replace each pair's first text by its second (its second by its first with ``reverse``)."""
    for first, second in pairs:
        text = text.replace(second, first) if reverse else text.replace(first, second)
    return text


def readings_of(equation: pr.PrintedEquation) -> tuple[sp.Basic | None, sp.Basic | None, sp.Basic | None]:
    """(the print as extracted, read literally; with its notation read; with its extraction damage repaired too)."""
    if equation.sympy is None:
        return None, None, None
    extracted = dataclasses.replace(equation, sympy=_apply(equation.sympy, equation.damage))
    literal = pr.parse(extracted)
    noted = pr.parse(dataclasses.replace(extracted, sympy=_apply(extracted.sympy or "", equation.readings)),
                     reading=True)
    repaired = noted if not equation.damage else pr.parse(
        dataclasses.replace(equation, sympy=_apply(equation.sympy, equation.readings)), reading=True)
    return literal, noted, repaired


# --- witnesses: a stated point where the residuals are not proportional ------------------------------------------

def _numeric(expression: sp.Basic) -> sp.Basic:
    """Undefined functions as numbers: sgn as sign, every other applied function as a symbol of its own."""
    expression = expression.replace(lambda e: isinstance(e, sp.Limit), lambda e: e.args[0])
    return expression.replace(
        lambda e: isinstance(e, AppliedUndef),
        lambda e: sp.sign(e.args[0]) if e.func.__name__ == "sgn" else sp.Symbol(f"{e}", real=True))


def _point(symbols: list[sp.Symbol], shift: int) -> dict[sp.Symbol, sp.Rational]:
    """A deterministic rational point: the i-th symbol (by name) takes prime(i + 1 + shift) / (i + 2)."""
    ordered = sorted(symbols, key=lambda x: x.name)
    return {x: sp.Rational(sp.prime(i + 1 + shift), i + 2) for i, x in enumerate(ordered)}


def residual_witness(printed_relation: sp.Basic, derived_relation: sp.Basic,
                     keep: frozenset[str] = frozenset()) -> dict[str, Any] | None:
    """Points P0, P1 and k = printed/derived residual at P0 with printed - k derived != 0 at P1 (the residuals are
    not proportional); for a relation printed "=" where the derivation gives an inequality, the residual of the
    printed equation against the exact value the derivation bounds. None if none of the tried points shows it."""
    a = _numeric(expand_definitions(_residual(printed_relation), keep))
    b = _numeric(expand_definitions(_residual(derived_relation), keep))
    symbols = sorted(a.free_symbols | b.free_symbols, key=lambda x: x.name)
    for shift in range(6):
        p0, p1 = _point(symbols, shift), _point(symbols, shift + 7)
        b0 = b.subs(p0)
        if not b0.is_Number or b0 == 0:
            continue
        k = a.subs(p0) / b0
        value = sp.simplify(a.subs(p1) - k * b.subs(p1))
        if value.is_Number and value != 0:
            return {"P0": {x.name: str(v) for x, v in p0.items()}, "P1": {x.name: str(v) for x, v in p1.items()},
                    "k": str(k), "value": str(value)}
    return None


def describe_witness(witness: dict[str, Any] | None, how: str) -> str:
    if witness is None:
        return how
    point = ", ".join(f"{name}={value}" for name, value in witness["P1"].items())
    return f"{how}; printed - k derived = {witness['value']} != 0 at P1 = ({point}), k = {witness['k']} from P0"


def _exact_witness(label: str, printed_relation: sp.Basic) -> dict[str, Any] | None:
    """(51): the print says "=", the derivation only "<=": the exact dW/dt minus the printed right side."""
    exact = derived_exact().get(label)
    if exact is None:
        return None
    return residual_witness(sp.Eq(N("W_dot"), printed_relation.rhs), sp.Eq(N("W_dot"), exact))


@cache
def derived_exact() -> dict[str, sp.Expr]:
    """The exact value a derived inequality bounds, where the print states it as an equation."""
    closed = to_printed(paper_law(law.closed_loop()).subs({law.r_true: N("r"), law.phi1_true: N("phi1")}))
    z, d = N("z"), N("d_l_tilde")
    sgn = pr._namespace()["sgn"]
    v_dot = sp.expand(z * closed.subs({N("r"): N("r_hat"), N("phi1"): N("phi1_hat"), N("phi2p"): N("phi2p_hat"),
                                       N("d_l"): N("d_hat") + d})).subs(z * sgn(z), sp.Abs(z))
    return {"(51)": v_dot + d * (-d / N("tau_q") + N("dd_l_dz") * N("z_dot"))}


def _categorize(equation: pr.PrintedEquation, derived: sp.Basic) -> tuple[str, str, dict[str, Any] | None]:
    """(category, how the category was decided, witness) of a printed relation against the derived one."""
    literal, noted, repaired = readings_of(equation)
    keep = _defined_symbol(repaired)
    if same(literal, derived, keep):
        return "same", "", None
    if noted != literal and same(noted, derived, keep):
        return "notation", "read literally it differs, its notation read it is the derived relation", \
            residual_witness(literal, derived, keep) if literal.rel_op == derived.rel_op else None
    if repaired != noted and same(repaired, derived, keep):
        return "extraction damage", "as extracted it differs, repaired it is the derived relation", \
            residual_witness(noted, derived, keep)
    if repaired.rel_op != derived.rel_op:
        shown = {"==": "=", "<=": "<=", ">=": ">=", "<": "<", ">": ">"}
        return "misprint", f"printed '{shown[repaired.rel_op]}' where the derivation gives '{shown[derived.rel_op]}'", \
            _exact_witness(equation.label, repaired) or residual_witness(repaired, derived, keep)
    return "misprint", "repaired and read, it still differs", residual_witness(repaired, derived, keep)


def compare(equation: pr.PrintedEquation) -> dict[str, Any]:
    """One row: SPEC's keys (equation, printed, derived, verdict, note) and category, witness, derived_from_model.

    ``verdict`` is ``differs`` for a misprint, ``same`` for same, notation and extraction damage (the content is
    the derived one), ``not compared`` otherwise; ``category`` says which.
    """
    derived, how = derived_relations().get(equation.label, (None, ""))
    row: dict[str, Any] = {"equation": equation.label, "printed": equation.latex, "printed_latex": equation.latex}
    note = equation.note
    if equation.extraction:
        note = f"{note} [extraction repaired: {equation.extraction}]".strip()
    if equation.sympy is None or derived is None:
        derived_text = how or "not restated by the derivation (see the note)"
        row.update(derived=derived_text, derived_text=derived_text, verdict="not compared", note=note,
                   category="not compared", witness="", witness_point={}, derived_from_model=False,
                   derived_kind="")
        return row
    category, decided, witness = _categorize(equation, derived)
    verdict = {"same": "same", "notation": "same", "extraction damage": "same", "misprint": "differs"}[category]
    row.update(derived=str(derived), derived_latex=latex(derived), verdict=verdict,
               note=f"derived: {how}. {note}".strip(), category=category,
               witness=describe_witness(witness, decided) if category != "same" else "",
               witness_point=witness or {}, derived_from_model=equation.label in DERIVED,
               derived_kind="derived" if equation.label in DERIVED else
               "definition" if equation.label in DEFINITIONS else "retyped")
    return row


PUBLIC_KEYS: tuple[str, ...] = ("equation", "printed", "derived", "verdict", "note", "category", "witness",
                                "derived_from_model")


def public_row(row: dict[str, Any]) -> dict[str, Any]:
    """The JSON form of a row: SPEC's keys and category, witness, derived_from_model."""
    return {key: row[key] for key in PUBLIC_KEYS}


def compare_all() -> list[dict[str, Any]]:
    """One row per printed equation of sections II-III (every label of :mod:`.printed`)."""
    return [compare(equation) for equation in pr.PRINTED]


def counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """Rows per category, in :data:`CATEGORIES` order."""
    return {category: sum(1 for row in rows if row["category"] == category) for category in CATEGORIES}
