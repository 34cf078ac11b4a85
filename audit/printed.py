"""The paper's equations of sections II-III, (1a)-(57), transcribed *as printed*.

This module is the "printed" side of the audit's print-vs-derivation comparison. Each
:class:`PrintedEquation` gives the printed form of one numbered equation (or one labelled part of it) in LaTeX and,
where sympy can hold it, as a SymPy-parsable relation (:func:`parse`). Nothing here is derived: the derivation
modules derive, the audit compares.

Convention.

- **Misprints of the paper are kept.** A misprint is what a careful reader of the PDF would also see: a wrong
  factor, a wrong sign, a dropped operator, a relation that does not follow. It is transcribed as printed and
  explained in ``note``.
- **Extraction damage is repaired**, by one policy for every row, and recorded twice: in ``extraction`` (what the
  text extraction damaged, in words) and in ``damage`` (text replacements that give the sympy string as
  extracted), so that the audit scores the extracted print and its repair ("extraction damage") instead of
  repairing it silently. The source is a PDF-to-text conversion that writes LaTeX; the damage it does is of a few
  recognisable kinds: (i) TeX control words beginning with ``\\t`` eaten as a tab escape (``heta_m o 0`` for
  ``\\theta_m \\to 0``, ``ilde``, ``ext``); (ii) a letter misread where the paper defines no symbol of the misread
  name and its own neighbouring equations print the right one (``N_q``, ``k_n``, ``\\tau_a``); (iii) a lost dot,
  bar or absolute value ((22) omega_mr_dot, (24b), (30), (42), (47), (51) line 1, (53), (55) line 1). A row
  still wrong after the repair is a misprint.
- **Notation** (same content, other symbols) is read by :data:`READINGS` and a row's ``readings``.
- Sympy strings: ``Eq(lhs, rhs)`` or an inequality. A printed chain ``a = b = c`` is held as ``Eq(a, c)`` (the
  last member; the intermediate ones are in ``latex``); a display whose number stands on its second line has its
  first line as a separate entry ``"(36) line 1"``. Functions of mu are written by their names (``k_b``, ``xi``,
  ``r``, ``Phi`` for k_b(mu), xi(mu), r(mu), Phi(mu)); at mu_hat by the hatted names (``k_b_hat``, ``r_hat``,
  ``xi_hat``). The paper's theta_m_dot (= omega_m) is written ``omega_m``; its d_hat_l is ``d_hat``. Names the
  print needs beyond the project's list are in :data:`EXTRA_SYMBOLS` (with their meaning); printed-only names
  that stand for a listed one are in :data:`READINGS` (``parse(eq, reading=True)`` substitutes them).

Misprints found (details in each note). Model: (19a) reflects the plate inertia as J_a/N_g instead of J_a/N_g^2;
(17) is followed by "sigma_0 and sigma_1" while the equation has sigma_2; (2) is self-referential (its stick
branches test |T_fm| and return T_fm sgn(T_m), with T_m undefined). Error system and law: (22) prints phi_1 omega_m
without sgn; (23) is introduced as "the
control law (22)"; the prose swaps the roles of u_a1 and u_a2;
(25) mixes k_b(mu_hat) and k_hat_b in one fraction; (27) has +p d_h (the substitution gives -p d_h) and, in this
print, a stray q_tilde theta_m term, no sgn/derivative on theta_m and no tildes on phi_1, phi_2' (kept, possibly
extraction). Adaptation: (29) is discontinuous at |z| = sigma (1 inside, sigma/(sigma+delta) outside); the
projection operator and (30) pass the update unchanged when grad(kappa)^T zeta >= 0, the opposite of the standard
operator for an outward normal (they would let the estimate leave the set), and P is written {r in R | kappa <= 0}
with kappa "in R^p"; P_mu_hat is called closed but defined by a strict inequality; (33) starts phi_hat_2' at b_m
although phi_2' = phi_2 + q; (35) squares the derivatives (1/delta_i) phi_tilde_dot^2 instead of phi_tilde
phi_tilde_dot; (36) changes the sign of p d_h between its two lines and prints r_dot, phi_dot (no hats) and
phi_tilde_2 [theta_m z ...] in its last bracket. Theorem 2: (51) writes "=" where V_dot <= -K z^2 only gives
"<="; (53) bounds with p where (27) gives p/J_bar_m, and so (55) line 1 and c_4 = c_2 p (c_2 p / J_bar_m);
(55) defines c_3 = c_1 c_2 - p, whereas bounding
-p d_tilde_l z needs +p |z||d_tilde_l|, i.e. c_3 = c_1 c_2 + p (the printed "c_1 c_2 > p" is then beside the
point); the conditions (48) K > 1/2 and tau_q* mix the units of V (energy) and of d_tilde_l^2 (volts^2) and are not
invariant under a change of units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.core.relational import Relational
from sympy.parsing.sympy_parser import parse_expr, standard_transformations

__all__ = [
    "EXTRA_FUNCTIONS",
    "EXTRA_SYMBOLS",
    "FUNCTION_NAMES",
    "LISTED_FUNCTIONS",
    "LISTED_SYMBOLS",
    "PRINTED",
    "READINGS",
    "SYMBOL_NAMES",
    "PrintedEquation",
    "labels",
    "parse",
    "printed",
]


@dataclass(frozen=True)
class PrintedEquation:
    """One printed equation (or one labelled part of a printed display)."""

    label: str  # "(19a)", "(24b)", "Proj", "(19a) w" ...
    section: str  # "II-A", "II-B", "III-A", ...
    latex: str  # the printed form in LaTeX, as printed (extraction repaired)
    sympy: str | None  # the same as a SymPy-parsable relation, or None
    kind: str  # "definition", "equation", "inequality", "law", "set", "limit"
    extraction: str  # "" or what the text extraction damaged and how it was repaired
    note: str  # what a reviewer should know: suspected misprints of the paper, ambiguity
    #: (repaired, as extracted) text replacements that turn ``sympy`` back into the print as the extraction gave it
    #: (a lost dot, bar or absolute value, a misread letter): the audit scores such a row "extraction damage"
    damage: tuple[tuple[str, str], ...] = ()
    #: (printed, meant) text replacements for this row's notation (same content, other symbols), beside the
    #: global :data:`READINGS`: the audit scores a row that needs them "notation"
    readings: tuple[tuple[str, str], ...] = ()


# --- names used in the sympy strings --------------------------------------------------------------------------

#: The project's agreed symbol names (real Symbols in :func:`parse`).
LISTED_SYMBOLS: tuple[str, ...] = (
    "R_m", "L_m", "k_m", "k_t", "J_m", "N_g", "k_a", "J_a", "r_p", "alpha", "k_p", "R_c", "mu", "mu_hat",
    "theta_m", "theta_a", "F_n", "F_p", "F_nd", "T_a", "T_c", "beta", "xi", "k_b", "k_b_hat", "Phi", "r",
    "r_hat", "w", "J_m_bar", "p", "q", "d", "d_h", "d_l", "d_hat", "u", "i_m", "omega_m", "omega_a", "omega_m_dot",
    "omega_a_dot", "i_m_dot", "e_m", "e_m_dot", "e_f", "z", "z_dot", "lam", "K", "M", "sigma", "delta", "epsilon",
    "delta_1", "delta_2", "phi1", "phi2", "phi2p", "phi1_hat", "phi2p_hat", "r_tilde", "phi1_tilde", "phi2p_tilde",
    "d_l_tilde", "theta_md", "theta_md_dot", "theta_md_ddot", "omega_mr_dot", "u_r", "u_0", "u_a1", "u_a2", "u_d",
    "u_n", "tau_q", "tau_q_star", "c1", "c2", "c3", "c4", "V", "V_dot", "W", "W_dot", "r_hat_dot", "phi1_hat_dot",
    "phi2p_hat_dot", "k_b_hat_dot", "mu_hat_dot", "d_l_hat_dot", "d_l_tilde_dot", "dd_l_dz", "sigma_0", "sigma_2",
)  # fmt: skip

#: The project's agreed function names (undefined Functions in :func:`parse`).
LISTED_FUNCTIONS: tuple[str, ...] = ("sgn", "sat", "g", "Proj", "T_fm", "T_fa", "T_f")

#: Symbols the print needs beyond the project's list, with what each stands for.
EXTRA_SYMBOLS: dict[str, str] = {
    "x_p": "axial displacement of the actuation plate, (8)-(9)",
    "z_a": "second argument of T_fa in (10) (undefined in the paper; a friction-model state, cf. [31])",
    "b_m": "viscous friction coefficient of the motor, (2), (19c), (33)",
    "xi_hat": "xi(mu_hat), printed xi(mu_hat) in (26), (44) and xi_hat(mu_hat) in (41)",
    "q_tilde": "the printed q_tilde of (27) (no q_tilde is defined in the paper)",
    "r_dot": "the printed r_dot of (36) (the paper's rate of r_hat; see READINGS)",
    "phi1_dot": "the printed phi_1_dot of (36) (the paper's rate of phi_hat_1)",
    "phi2p_dot": "the printed phi_2'_dot of (36) (the paper's rate of phi_hat_2')",
    "phi2_tilde": "the printed phi_tilde_2 (no prime) of (36) line 2",
    "r_tilde_dot": "d r_tilde / dt, (35)",
    "phi1_tilde_dot": "d phi_tilde_1 / dt, (35)",
    "phi2_tilde_dot": "the printed d phi_tilde_2 / dt (no prime) of (35)",
    "d_tilde": "the printed d_tilde (no subscript l) of (51)",
    "dr_hat_dk_b_hat": "partial r_hat / partial k_hat_b, (31)",
    "t": "time (limits as t -> oo)",
    "s": "Laplace variable, (46)",
    "zeta": "argument of the projection operator Proj (scalar reading)",
    "kappa": "constraint function kappa of the projection set (P = {kappa <= 0}); in (30) the paper's kappa_mu",
    "grad_kappa": "grad kappa = d kappa / d chi_hat (scalar reading); in (30) the paper's grad kappa_mu",
    "r_0": "prescribed nominal value of r, initial value of r_hat, (30)",
    "f_s": "initial value of phi_hat_1, (32) (undefined in the paper; presumably the static friction)",
    "r_hat_0": "r_hat(0), (30)",
    "phi1_hat_0": "phi_hat_1(0), (32)",
    "phi2p_hat_0": "phi_hat_2'(0), (33)",
    "d_hat_0": "d_hat_l(0), (47)",
    "N_q": "the extraction's N_q of (14), a misread N_g (extraction damage)",
    "k_n": "the extraction's k_n of (44), a misread k_p (extraction damage)",
    "tau_a": "the extraction's tau_a of (56), a misread tau_q (extraction damage)",
}

#: Functions the print needs beyond the project's list.
EXTRA_FUNCTIONS: dict[str, str] = {"Q": "the DOB's low-pass filter Q(s), (46)"}

#: Printed-only symbols and the listed expression each stands for (notation, not mathematics): the hats the print
#: omits in (36), the primes it omits in (35)-(36), d_tilde for d_tilde_l, xi_hat = (15b) at mu_hat, and the
#: error rates of (35) for constant parameters (the paper: "r_hat can be assumed as a slowly varying parameter").
READINGS: dict[str, str] = {
    "r_dot": "r_hat_dot",
    "phi1_dot": "phi1_hat_dot",
    "phi2p_dot": "phi2p_hat_dot",
    "phi2_tilde": "phi2p_tilde",
    "phi2_tilde_dot": "-phi2p_hat_dot",
    "r_tilde_dot": "-r_hat_dot",
    "phi1_tilde_dot": "-phi1_hat_dot",
    "d_tilde": "d_l_tilde",
    "xi_hat": "beta - mu_hat*R_c",
}

SYMBOL_NAMES: tuple[str, ...] = LISTED_SYMBOLS + tuple(EXTRA_SYMBOLS)
FUNCTION_NAMES: tuple[str, ...] = LISTED_FUNCTIONS + tuple(EXTRA_FUNCTIONS)


def _eq(
    label: str, section: str, kind: str, latex: str, sympy: str | None, note: str = "", extraction: str = "",
    damage: tuple[tuple[str, str], ...] = (), readings: tuple[tuple[str, str], ...] = (),
) -> PrintedEquation:
    return PrintedEquation(label=label, section=section, latex=latex, sympy=sympy, kind=kind,
                           extraction=extraction, note=note, damage=damage, readings=readings)


# --- the printed equations, in paper order ---------------------------------------------------------------------

_II_A: tuple[PrintedEquation, ...] = (
    _eq("(1a)", "II-A", "equation",
        r"L_m \dot{i}_m + R_m i_m + k_m \omega_m = u",
        "Eq(L_m*i_m_dot + R_m*i_m + k_m*omega_m, u)"),
    _eq("(1b)", "II-A", "equation",
        r"J_m \dot{\omega}_m + T_{fm}(\omega_m) + \frac{T_a}{N_g} = k_t i_m",
        "Eq(J_m*omega_m_dot + T_fm(omega_m) + T_a/N_g, k_t*i_m)"),
    _eq("(2)", "II-A", "definition",
        r"T_{fm}(\omega_m) = \begin{cases} T_{cm+} + b_{m+}\omega_m & \omega_m > \epsilon_m \\"
        r" T_{cm-} + b_{m-}\omega_m & \omega_m < -\epsilon_m \\"
        r" T_m, & \text{if } |\omega_m| < \epsilon_m \text{ and } |T_{fm}| < T_{fsm} \\"
        r" T_{fm}\operatorname{sgn}(T_m), & \text{if } |\omega_m| < \epsilon_m \text{ and } |T_{fm}| > T_{fsm}"
        r" \end{cases}",
        None,
        "Piecewise stick-slip friction; not held in sympy because, as printed, it is self-referential: the stick "
        "branches test |T_fm| (the quantity being defined) against T_fsm, and the last branch returns "
        "T_fm sgn(T_m). T_m is not defined in the text (presumably the net torque that would drive the rotor, "
        "k_t i_m - T_a/N_g). The usual Karnopp form tests |T_m| and returns T_fsm sgn(T_m). That the 's' of "
        "T_fsm was lost by the extraction in the last value is possible, but the conditions show the same "
        "|T_fm| twice and are legible, so the whole is read as printed (paper's misprint, or loose notation). "
        "The strict inequalities leave |omega_m| = epsilon_m and |T| = T_fsm uncovered. The subscripts +/- "
        "(direction-dependent Coulomb and viscous coefficients) model the hysteresis; the text's b_m, T_cm are "
        "these without the direction."),
    _eq("(3)", "II-A", "equation",
        r"J_a \dot{\omega}_a = T_a - T_{fa}(\omega_a)",
        "Eq(J_a*omega_a_dot, T_a - T_fa(omega_a))",
        "Clutch open phase. T_fa is (2) with the subscript m replaced by a."),
    _eq("(4)", "II-A", "equation",
        r"T_a = k_a \left(\frac{\theta_m}{N_g} - \theta_a\right)",
        "Eq(T_a, k_a*(theta_m/N_g - theta_a))"),
    _eq("(5)", "II-A", "equation",
        r"J_a \dot{\omega}_a = T_a + T_c - 2r_p F_p \sin \alpha - T_{fa}(\omega_a)",
        "Eq(J_a*omega_a_dot, T_a + T_c - 2*r_p*F_p*sin(alpha) - T_fa(omega_a))",
        "Slip phase; the third term is the self-energizing (wedge) reinforcement."),
    _eq("(6)", "II-A", "equation",
        r"T_c = \mu R_c F_n",
        "Eq(T_c, mu*R_c*F_n)",
        "Positive slip phase only (the sign of T_c follows the slip direction)."),
    _eq("(7)", "II-A", "equation",
        r"F_p = \frac{F_n}{\cos \alpha}",
        "Eq(F_p, F_n/cos(alpha))"),
    _eq("(8) x_p", "II-A", "equation",
        r"x_p = \beta \theta_a",
        "Eq(x_p, beta*theta_a)",
        "Unnumbered, in the sentence introducing (8)."),
    _eq("(8)", "II-A", "definition",
        r"\beta \triangleq 2r_p \tan \alpha",
        "Eq(beta, 2*r_p*tan(alpha))"),
    _eq("(9)", "II-A", "equation",
        r"F_n = k_p x_p = k_p \beta \theta_a",
        "Eq(F_n, k_p*beta*theta_a)",
        "Chain; sympy holds the last member (the middle one is k_p x_p, with x_p = beta theta_a). theta_a, and "
        "so theta_m in (14)-(19), count from the contact point: there is no free stroke in the paper's model."),
    _eq("(10)", "II-A", "equation",
        r"J_a\dot{\omega}_a = \mu R_c F_n + T_a - \beta F_n - T_{fa}(\omega_a, z_a)",
        "Eq(J_a*omega_a_dot, mu*R_c*F_n + T_a - beta*F_n - T_fa(omega_a, z_a))",
        "Follows from (5)-(8): 2 r_p F_p sin(alpha) = 2 r_p tan(alpha) F_n = beta F_n. The friction gains a second "
        "argument z_a here (T_fa(omega_a) in (3) and (5)); z_a is not defined (presumably a dynamic-friction "
        "state as in [31]). Notation: T_fa(omega_a, z_a) is read as the T_fa(omega_a) of (3), (5) (same content).",
        readings=(("T_fa(omega_a, z_a)", "T_fa(omega_a)"),)),
)

_II_B: tuple[PrintedEquation, ...] = (
    _eq("(11)", "II-B", "equation",
        r"u = R_m i_m + k_m \omega_m",
        "Eq(u, R_m*i_m + k_m*omega_m)",
        "(1a) with L_m -> 0 (A1). The text justifies A1 by 'L_m is much smaller than J_m', a comparison of "
        "quantities of different dimensions; the meaningful statement is a time-scale separation L_m/R_m << "
        "mechanical time constant."),
    _eq("(12)", "II-B", "equation",
        r"2r_p F_n \tan \alpha = T_a + \mu R_c F_n",
        "Eq(2*r_p*F_n*tan(alpha), T_a + mu*R_c*F_n)",
        "(10) with J_a omega_a_dot -> 0 (A2); the plate friction T_fa is dropped as well, which A2 alone does "
        "not state (A3 concerns presliding only)."),
    _eq("(13)", "II-B", "equation",
        r"F_n = \frac{k_a \left(\theta_m / N_g - \theta_a\right)}{2r_p \tan \alpha - \mu R_c}",
        "Eq(F_n, k_a*(theta_m/N_g - theta_a)/(2*r_p*tan(alpha) - mu*R_c))",
        "Singular at xi(mu) = 0 (self-locking), which the admissible set P_mu_hat after (29) excludes."),
    _eq("(14)", "II-B", "equation",
        r"\theta_a = \frac{k_a}{N_g (k_b(\mu) + k_a)} \theta_m",
        "Eq(theta_a, k_a/(N_g*(k_b + k_a))*theta_m)",
        "Consistent with (9), (13) and (15a).",
        "The extraction prints N_q in the denominator. The paper defines no N_q; the gear ratio N_g appears in "
        "(13), (16b) and (19), and a g read as q is a glyph confusion of the conversion. Repaired to N_g.",
        damage=(("N_g*", "N_q*"),)),
    _eq("(15a)", "II-B", "definition",
        r"k_b(\mu) \triangleq \xi(\mu)(2r_pk_p \tan \alpha) = \xi(\mu)k_p\beta",
        "Eq(k_b, xi*k_p*beta)",
        "Chain; sympy holds the last member (identical to the middle one by (8))."),
    _eq("(15b)", "II-B", "definition",
        r"\xi(\mu) \triangleq 2r_p \tan \alpha - \mu R_c = \beta - \mu R_c",
        "Eq(xi, beta - mu*R_c)",
        "Chain; sympy holds the last member (identical by (8))."),
    _eq("(16a)", "II-B", "equation",
        r"F_n = \Phi(\mu)\theta_m",
        "Eq(F_n, Phi*theta_m)"),
    _eq("(16b)", "II-B", "definition",
        r"\Phi(\mu) \triangleq \frac{k_a}{\xi(\mu)} \left[\frac{k_b(\mu)}{N_g \left(k_b(\mu) + k_a\right)} \right]",
        "Eq(Phi, k_a/xi*(k_b/(N_g*(k_b + k_a))))",
        "Consistent with (9), (14), (15a): Phi = k_p beta k_a / (N_g (k_b + k_a)). As printed it is 0/0 at "
        "xi(mu) = 0 (k_b contains the factor xi); the text calls Phi nonsingular 'because all parameters are "
        "bounded', which is not the reason (the cancelled form has a positive denominator)."),
    _eq("(17)", "II-B", "equation",
        r"T_{f}(\omega_{m}) = \phi_{1} \operatorname{sgn}(\omega_{m}) + \phi_{2} \omega_{m}",
        "Eq(T_f(omega_m), phi1*sgn(omega_m) + phi2*omega_m)",
        "First line of display (17). phi_1 = sigma_0 g(omega_m) depends on the speed through g (Stribeck) yet is "
        "adapted as a constant in (32); T_f replaces T_fm of (1b) and the plate friction together."),
    _eq("(17) phi1", "II-B", "definition",
        r"\phi_{1} \triangleq \sigma_{0} g(\omega_{m})",
        "Eq(phi1, sigma_0*g(omega_m))",
        "Second line of display (17), first part."),
    _eq("(17) phi2", "II-B", "definition",
        r"\phi_{2} \triangleq \sigma_{2}",
        "Eq(phi2, sigma_2)",
        "Second line of display (17), second part. Misprint of the paper in the text that follows: 'sigma_0 and "
        "sigma_1 are dominant friction parameters', while the equation uses sigma_2 (the viscous coefficient of "
        "the LuGre model of [31]; sigma_1 there is the micro-damping). The equation is taken as meant."),
    _eq("(18)", "II-B", "equation",
        r"\bar{J}_m \dot{\omega}_m + q \omega_m + T_f(\omega_m) + r(\mu)\theta_m = p(u+d)",
        "Eq(J_m_bar*omega_m_dot + q*omega_m + T_f(omega_m) + r*theta_m, p*(u + d))",
        "The sentence introducing (18) is missing from the extraction (the text jumps from (17) to (18)); the "
        "equation itself is intact. It follows from (1b), (4), (11), (14), (17): T_a/N_g = r(mu) theta_m with "
        "(19d). theta_m counts from the contact point (see (9)); before contact the reaction is zero."),
    _eq("(19a)", "II-B", "definition",
        r"\bar{J}_m \triangleq J_m + \frac{J_a}{N_g}",
        "Eq(J_m_bar, J_m + J_a/N_g)",
        "Misprint of the paper: the plate inertia reflected to the motor shaft through the gear is J_a/N_g^2 "
        "(kinetic-energy equivalence with theta_a ~ theta_m/N_g; cf. w = k_a/N_g^2 on the same line). Under A2 "
        "the plate inertia is neglected in (12) altogether, so J_bar_m = J_m would also be consistent."),
    _eq("(19a) w", "II-B", "definition",
        r"w \triangleq \frac{k_a}{N_g^2}",
        "Eq(w, k_a/N_g**2)",
        "Second part of display (19a)."),
    _eq("(19b)", "II-B", "definition",
        r"p \triangleq \frac{k_t}{R_m}",
        "Eq(p, k_t/R_m)"),
    _eq("(19c)", "II-B", "definition",
        r"q \triangleq \left(\frac{k_t k_m}{R_m} + b_m\right)",
        "Eq(q, k_t*k_m/R_m + b_m)",
        "(1b) with (11) gives the back-EMF damping k_t k_m / R_m; the viscous friction b_m is added here although "
        "T_f in (18) already has the viscous term phi_2 omega_m (17): counted twice unless phi_2 excludes b_m. "
        "Harmless for the controller (phi_2' = phi_2 + q is estimated as one), but ambiguous."),
    _eq("(19d)", "II-B", "definition",
        r"r(\mu) \triangleq \frac{k_a k_b(\mu)}{N_g^2 [k_b(\mu) + k_a]}"
        r" = w \left(\frac{k_b(\mu)}{k_b(\mu) + k_a}\right)",
        "Eq(r, w*(k_b/(k_b + k_a)))",
        "Chain; sympy holds the last member (identical to the first by (19a) w). Consistent with T_a/N_g "
        "from (4), (14)."),
    _eq("(19e)", "II-B", "equation",
        r"d = d_h + d_l",
        "Eq(d, d_h + d_l)"),
)

_III_A: tuple[PrintedEquation, ...] = (
    _eq("(20) e_f", "III-A", "definition",
        r"e_f \triangleq F_{nd} - F_n",
        "Eq(e_f, F_nd - F_n)",
        "Unnumbered, in the sentence before (20)."),
    _eq("(20) e_m", "III-A", "definition",
        r"e_m \triangleq \theta_{md} - \theta_m",
        "Eq(e_m, theta_md - theta_m)",
        "Unnumbered, in the sentence before (20)."),
    _eq("(20) e_m_dot", "III-A", "equation",
        r"\dot{e}_m = \dot{\theta}_{md} - \dot{\theta}_m",
        "Eq(e_m_dot, theta_md_dot - omega_m)",
        "Unnumbered, in the sentence before (20); theta_m_dot is written omega_m."),
    _eq("(20)", "III-A", "equation",
        r"e_m = \Phi^{-1}(\mu)e_f",
        "Eq(e_m, e_f/Phi)",
        "Holds only if the desired angle is theta_md = F_nd / Phi(mu) with the true mu; a controller can only "
        "use Phi(mu_hat), so e_m = e_f / Phi up to the estimation error of mu."),
    _eq("(21)", "III-A", "definition",
        r"z \triangleq \dot{e}_m + \lambda e_m",
        "Eq(z, e_m_dot + lam*e_m)"),
    _eq("(22)", "III-A", "equation",
        r"\bar{J}_m \dot{z} = \phi_1 \omega_m + \phi'_2 \omega_m + r(\mu) \theta_m + \bar{J}_m \dot{\omega}_{mr}"
        r" - p(u + d_h + d_l)",
        "Eq(J_m_bar*z_dot, phi1*omega_m + phi2p*omega_m + r*theta_m + J_m_bar*omega_mr_dot - p*(u + d_h + d_l))",
        "Misprint of the paper: the first term is printed phi_1 omega_m; (18) with (17) gives phi_1 sgn(omega_m) "
        "(an operator name 'sgn' is not the kind of thing the conversion drops, and (24d), (36) have it). "
        "Otherwise (22) follows from (18), (19e), (21): J_bar z_dot = J_bar omega_mr_dot - J_bar omega_m_dot."),
    _eq("(22) omega_mr_dot", "III-A", "definition",
        r"\dot{\omega}_{mr} := \ddot{\theta}_{md} + \lambda \dot{e}_m",
        "Eq(omega_mr_dot, theta_md_ddot + lam*e_m_dot)",
        "The reference acceleration: d/dt of omega_mr = theta_md_dot + lambda e_m.",
        extraction="The extraction prints theta_md for the reference acceleration: a lost double dot (the "
                   "derivative of (21) with e_m_dot = theta_md_dot - omega_m is theta_md_ddot + lambda e_m_dot; "
                   "Theorem 1 loses the same double dot). Repaired to \\ddot{\\theta}_{md} by the audit's one "
                   "policy: a lost dot, bar or absolute value is extraction damage.",
        damage=(("theta_md_ddot", "theta_md"),)),
    _eq("(22) phi2p", "III-A", "definition",
        r"\phi'_2 = \phi_2 + q",
        "Eq(phi2p, phi2 + q)",
        "From the 'where' clause of (22)."),
)

_III_B: tuple[PrintedEquation, ...] = (
    _eq("(23)", "III-B", "law",
        r"u = \frac{1}{p} \left(u_r + M \operatorname{sgn}(z) \right) + u_d",
        "Eq(u, (u_r + M*sgn(z))/p + u_d)",
        "Introduced as 'The control law (22)': a misnumbered reference in the paper (the law is (23)). sgn(z) is "
        "replaced by sat(z), (29), in the implementation."),
    _eq("(24a)", "III-B", "law",
        r"u_r = u_0 + u_{a1} + u_{a2}",
        "Eq(u_r, u_0 + u_a1 + u_a2)"),
    _eq("(24b)", "III-B", "law",
        r"u_0 = Kz + \bar{J}_m \dot{\omega}_{mr}",
        "Eq(u_0, K*z + J_m_bar*omega_mr_dot)",
        "The model-based part of the law; (27) needs J_bar_m here.",
        extraction="The extraction prints J_m where (22) needs J_bar_m to cancel J_bar_m omega_mr_dot and give "
                   "(27) (with J_m a residual (J_bar_m - J_m) omega_mr_dot stays in the closed loop): a lost bar, "
                   "repaired to \\bar{J}_m by the audit's one policy (a lost dot, bar or absolute value is "
                   "extraction damage).",
        damage=(("J_m_bar", "J_m"),)),
    _eq("(24c)", "III-B", "law",
        r"u_{a1} = \hat{r}\theta_m",
        "Eq(u_a1, r_hat*theta_m)",
        "The prose calls u_a1 'the adaptive controller for the motion tracking' and u_a2 'the adaptive disk "
        "friction compensator': the roles are swapped (r_hat theta_m carries the disk friction coefficient "
        "through r(mu_hat); u_a2 compensates the motion friction (17))."),
    _eq("(24d)", "III-B", "law",
        r"u_{a2} = \hat{\phi}_1 \operatorname{sgn}(\dot{\theta}_m) + \hat{\phi}'_2 \dot{\theta}_m",
        "Eq(u_a2, phi1_hat*sgn(omega_m) + phi2p_hat*omega_m)",
        "theta_m_dot is written omega_m. See (24c) for the swapped roles in the prose."),
    _eq("(24e)", "III-B", "law",
        r"u_d = -\hat{d}_l",
        "Eq(u_d, -d_hat)",
        "d_hat_l is written d_hat."),
    _eq("(25)", "III-B", "definition",
        r"\hat{r} \triangleq r(\hat{\mu}) = w\left(\frac{k_b(\hat{\mu})}{\hat{k}_b(\hat{\mu}) + k_a}\right)",
        "Eq(r_hat, w*(k_b_hat/(k_b_hat + k_a)))",
        "Chain; sympy holds the last member. The print mixes k_b(mu_hat) in the numerator with k_hat_b(mu_hat) in "
        "the denominator; by (26) both are xi(mu_hat) k_p beta, so this is notation only and both are written "
        "k_b_hat. The first member r(mu_hat) is (19d) at mu_hat, consistent."),
    _eq("(26)", "III-B", "definition",
        r"\hat{k}_b \triangleq \xi(\hat{\mu}) k_p \beta",
        "Eq(k_b_hat, xi_hat*k_p*beta)",
        "xi(mu_hat) is written xi_hat (= beta - mu_hat R_c by (15b), see READINGS)."),
    _eq("(27)", "III-B", "equation",
        r"\bar{J}_m \dot{z} = \tilde{q}\theta_m + \phi_1 \operatorname{sgn}(\theta_m) + \phi'_2 \theta_m"
        r" + \tilde{r}\theta_m - Kz - M \operatorname{sgn}(z) - p\tilde{d}_l + pd_h",
        "Eq(J_m_bar*z_dot, q_tilde*theta_m + phi1*sgn(theta_m) + phi2p*theta_m + r_tilde*theta_m - K*z - M*sgn(z)"
        " - p*d_l_tilde + p*d_h)",
        "Misprint of the paper: +p d_h; substituting (23)-(24) into (22) gives -p d_h (so does the first line of "
        "(36)); immaterial for the proof since M >= |p d_h|. Substitution gives J_bar z_dot = phi_tilde_1 "
        "sgn(theta_m_dot) + phi_tilde_2' theta_m_dot + r_tilde theta_m - K z - M sgn(z) - p d_tilde_l - p d_h "
        "(with J_bar in (24b)). This line of the extraction differs from that in three more ways, kept as "
        "extracted because the text does not settle whether the PDF or the conversion is at fault: (a) a leading "
        "q_tilde theta_m term (no q_tilde is defined; q is absorbed into phi_2' by (22)) - a leftover of the print "
        "or conversion noise; (b) phi_1 and phi_2' without tildes, although the 'where' clause right after defines "
        "r_tilde, phi_tilde_1, phi_tilde_2' as the estimation errors, suggesting lost tildes; (c) sgn(theta_m) and "
        "phi_2' theta_m without the dots (theta_m_dot = omega_m). (36), 'using (23) and (27)', has the intended "
        "terms. Expect the audit to report 'differs' for all of these."),
    _eq("(27) r_tilde", "III-B", "definition",
        r"\tilde{r} = r(\mu) - \hat{r}(\hat{\mu})",
        "Eq(r_tilde, r - r_hat)",
        "From the 'where' clause of (27)."),
    _eq("(27) phi1_tilde", "III-B", "definition",
        r"\tilde{\phi}_1 = \phi_1 - \hat{\phi}_1",
        "Eq(phi1_tilde, phi1 - phi1_hat)",
        "From the 'where' clause of (27)."),
    _eq("(27) phi2p_tilde", "III-B", "definition",
        r"\tilde{\phi}'_2 = \phi'_2 - \hat{\phi}'_2",
        "Eq(phi2p_tilde, phi2p - phi2p_hat)",
        "From the 'where' clause of (27)."),
    _eq("(27) d_l_tilde", "III-B", "definition",
        r"\tilde{d}_l = d_l - \hat{d}_l",
        "Eq(d_l_tilde, d_l - d_hat)",
        "From the text after (27)."),
)

_III_C: tuple[PrintedEquation, ...] = (
    _eq("(28)", "III-C", "set",
        r"\mu \in \Omega_{\mu} \triangleq \{\mu(\omega_m) \,|\, \underline{\omega}_m < \omega_m < \bar{\omega}_m\},"
        r" \quad \underline{\omega}_m \triangleq \min_{t \in [0,T]} \omega_m,"
        r" \quad \overline{\omega}_m \triangleq \max_{t \in [0,T]} \omega_m",
        None,
        "Assumption A4 (a set, not held in sympy). With the bounds defined as the min and max of omega_m itself, "
        "the strict inequalities exclude exactly the extreme instants and the condition is otherwise vacuous; "
        "mu is written as a function of the motor speed while the text says it depends on the slip speed and "
        "temperature. The text reads it as a persistence-of-excitation condition, which the set does not state."),
    _eq("(29)", "III-C", "definition",
        r"\operatorname{sat}(z) = \begin{cases} \frac{z}{\sigma}, & \text{if } |z| \le \sigma \\"
        r" \frac{z}{|z|+\delta}, & \text{otherwise} \end{cases}",
        "Eq(sat(z), Piecewise((z/sigma, Abs(z) <= sigma), (z/(Abs(z) + delta), True)))",
        "Misprint of the paper (or an unintended design): discontinuous at |z| = sigma, sat jumps from 1 "
        "(inside) to sigma/(sigma + delta) (just outside); continuous choices are z/(sigma + delta) inside, or "
        "delta = 0. With sat in place of sgn, the term -M z sat(z) no longer dominates p d_h z inside the layer, "
        "so (37) holds only outside it."),
    _eq("Proj", "III-C", "definition",
        r"\operatorname{Proj}_{\hat{\chi}}\left(\zeta\right) = \begin{cases} \zeta, & \text{if } \hat{\chi} \in"
        r" \mathcal{P}^{0} \text{ or if } \nabla \kappa^{T} \zeta \geq 0\\ \left(1 - \varepsilon \frac{\nabla"
        r" \kappa \nabla \kappa^{T}}{\nabla \kappa^{T} \varepsilon \nabla \kappa}\right) \zeta, & \text{if }"
        r" \hat{\chi} \in \partial \mathcal{P} \text{ and } \nabla \kappa^{T} \zeta < 0 \end{cases},"
        r" \quad \mathcal{P} := \{r \in \mathbb{R} \mid \kappa \leq 0\}, \ \kappa \in \mathbb{R}^p",
        "Eq(Proj(zeta), Piecewise((zeta, Or(kappa < 0, grad_kappa*zeta >= 0)),"
        " ((1 - epsilon*grad_kappa*grad_kappa/(grad_kappa*epsilon*grad_kappa))*zeta,"
        " And(Eq(kappa, 0), grad_kappa*zeta < 0))))",
        "Unnumbered. sympy holds the scalar reading (p = 1): chi_hat in P^0 read as kappa < 0, chi_hat on the "
        "boundary as kappa = 0; on parsing the second branch collapses to 0, the scalar projection. Misprints of "
        "the paper: (a) with grad kappa the outward normal (as the text says), the standard operator (Krstic, "
        "Kanellakopoulos, Kokotovic, App. E) passes zeta when grad kappa^T zeta <= 0 and projects when it is "
        "> 0; the print has >= 0 / < 0, which lets the estimate leave P and stops it from returning; (b) "
        "P := {r in R | kappa <= 0} should be {chi_hat in R^p | kappa(chi_hat) <= 0} and kappa: R^p -> R, not "
        "'kappa in R^p'; (c) '1 -' stands for the identity matrix; (d) grad kappa is a normal, not a unit one "
        "in general. The sign convention (a) is repeated in (30), so it is the paper's, not the conversion's."),
    _eq("P_mu_hat", "III-C", "set",
        r"\mathcal{P}_{\hat{\mu}} := \{\hat{r} \in \mathbb{R} \mid \xi(\hat{\mu}) > 0\}",
        None,
        "Unnumbered, before (30): the admissible region where the clutch does not get stuck. Called 'a closed "
        "set' but defined by a strict inequality (open). After (30) the text confines r_hat to "
        "Omega_r_hat = {r_lower <= r_hat <= r_upper} within its interior, which is what a projection can "
        "enforce."),
    _eq("(30)", "III-C", "law",
        r"\dot{\hat{r}} = \operatorname{Proj} \left(\varepsilon \theta_m z \right) = \begin{cases}"
        r" \varepsilon \theta_m z, & \text{if } \hat{r} \in \mathcal{P}^0_{\hat{\mu}} \text{ or if }"
        r" \nabla \kappa^T_{\mu} \varepsilon \theta_m z \ge 0 \\ 0, & \text{otherwise} \end{cases}",
        "Eq(r_hat_dot, Piecewise((epsilon*theta_m*z, Or(kappa < 0, grad_kappa*epsilon*theta_m*z >= 0)), (0, True)))",
        "Chain; sympy holds the last member, with r_hat in P^0 read as kappa < 0 (kappa, grad_kappa for the "
        "paper's kappa_mu of P_mu_hat, which the paper does not write out). The rate epsilon theta_m z is the "
        "one that cancels r_tilde's cross term in (36). The condition >= 0 repeats the reversed sign of the "
        "projection operator (see Proj). The '0, otherwise' branch is the scalar projection.",
        "The extraction prints the left side as \\hat{r} (no dot); the paper's words 'The adaptive law of "
        "\\hat{r}', the initial condition printed with it, and (36)/(39) (which use the rate) name it the rate: "
        "repaired to \\dot{\\hat{r}}. The initial condition is extracted as '(0) = r_0' with its \\hat{r} lost; "
        "see '(30) initial'.",
        damage=(("Eq(r_hat_dot,", "Eq(r_hat,"),)),
    _eq("(30) initial", "III-C", "law",
        r"\hat{r}(0) = r_0",
        "Eq(r_hat_0, r_0)",
        "Part of display (30); r_0 'a prescribed nominal value of r'.",
        "Extracted as '(0) = r_0': the \\hat{r} before '(0)' was lost by the conversion (the following sentence "
        "names r_0 the nominal value of r); repaired."),
    _eq("(31)", "III-C", "equation",
        r"\frac{\partial \hat{r}}{\partial \hat{k}_b} = w \frac{k_a}{(\hat{k}_b + k_a)^2} > 0",
        "Eq(dr_hat_dk_b_hat, w*k_a/(k_b_hat + k_a)**2)",
        "The equality part; the sign part is '(31) sign'. Correct: differentiating (25). The conclusion drawn "
        "from it ('r_hat is positive when xi(mu_hat) > 0') follows from k_hat_b > 0, not from the derivative; "
        "the derivative gives the monotonicity that makes mu_hat <-> r_hat one-to-one."),
    _eq("(31) sign", "III-C", "inequality",
        r"w \frac{k_a}{(\hat{k}_b + k_a)^2} > 0",
        "w*k_a/(k_b_hat + k_a)**2 > 0",
        "The '> 0' of display (31); holds for w, k_a > 0 and k_hat_b != -k_a."),
    _eq("(32)", "III-C", "law",
        r"\dot{\hat{\phi}}_1 = \operatorname{Proj}\left(\delta_1 \operatorname{sgn}(\dot{\theta}_m) z\right)",
        "Eq(phi1_hat_dot, Proj(delta_1*sgn(omega_m)*z))",
        "theta_m_dot is written omega_m. The text before (32) says 'initial conditions phi_hat_1(0) and "
        "phi_hat_2(0)' (prime missing on the second)."),
    _eq("(32) initial", "III-C", "law",
        r"\hat{\phi}_1(0) = f_s",
        "Eq(phi1_hat_0, f_s)",
        "Part of display (32). f_s is not defined in the paper (presumably the static friction torque, the "
        "T_fsm of (2) seen at the motor shaft). Not compared: the model does not determine an initial value; "
        "seca's choice phi1_hat(0) = T_cm + T_ca / N_g is listed among seca's extensions."),
    _eq("(33)", "III-C", "law",
        r"\dot{\hat{\phi}}_2' = \operatorname{Proj}\left(\delta_2 \dot{\theta}_m z\right)",
        "Eq(phi2p_hat_dot, Proj(delta_2*omega_m*z))",
        "theta_m_dot is written omega_m."),
    _eq("(33) initial", "III-C", "law",
        r"\hat{\phi}_2'(0) = b_m",
        "Eq(phi2p_hat_0, b_m)",
        "Part of display (33). Questionable initial value: phi_2' = phi_2 + q = sigma_2 + k_t k_m / R_m + b_m "
        "by (19c), (22), so the nominal value is dominated by the back-EMF damping, not b_m."),
    _eq("Theorem 1", "III-C", "limit",
        r"\theta_m \to 0 \text{ and } [\ldots] \text{ as } t \to \infty",
        "Eq(Limit(theta_m, t, oo), 0)",
        "The claim of Theorem 1 (unnumbered). As printed it reads theta_m -> 0: the intended claim is the "
        "tracking error theta_tilde_m = e_m -> 0 (Theorem 2 prints theta_tilde_m). A tilde lost by the conversion "
        "is possible, but the extraction of this display shows no trace of a tilde accent (where Theorem 2's shows "
        "'ilde{'), so theta_m is kept. The hypotheses list 'theta_md, theta_md_dot, theta_md_dot in L_inf' in "
        "the extraction: the repeated item is most likely theta_md_ddot with a dot lost (outside this claim, "
        "recorded here only). 'd_l = 0' and 'A1-A4' are assumed.",
        "Extracted as '$$heta_m o 0$$ and as $t o \\infty$': TeX words starting with \\t were eaten by the "
        "conversion (\\theta -> 'heta', \\to -> ' o'); repaired to \\theta_m \\to 0 and t \\to \\infty. Between "
        "'and' and 'as' an item of the claim is missing altogether (lost by the conversion, not recoverable; "
        "marked [\\ldots]; probably the convergence of the mu error or of z, which the next sentence states "
        "separately)."),
    _eq("(34)", "III-C", "definition",
        r"V = \frac{1}{2}\bar{J}_m z^2 + \frac{1}{2\varepsilon}\tilde{r}^2 + \frac{1}{2\delta_1}\tilde{\phi}_1^2"
        r" + \frac{1}{2\delta_2}\tilde{\phi}_2'^2",
        "Eq(V, J_m_bar*z**2/2 + r_tilde**2/(2*epsilon) + phi1_tilde**2/(2*delta_1) + phi2p_tilde**2/(2*delta_2))"),
    _eq("(35)", "III-C", "equation",
        r"\dot{V} = \bar{J}_m z \dot{z} + \frac{1}{\varepsilon} \tilde{r} \dot{\tilde{r}}"
        r" + \frac{1}{\delta_1} \dot{\tilde{\phi}}_1^2 + \frac{1}{\delta_2} \dot{\tilde{\phi}}_2^2",
        "Eq(V_dot, J_m_bar*z*z_dot + r_tilde*r_tilde_dot/epsilon + phi1_tilde_dot**2/delta_1"
        " + phi2_tilde_dot**2/delta_2)",
        "Misprint of the paper: the last two terms print the squares of the derivatives; the derivative of (34) "
        "is (1/delta_1) phi_tilde_1 phi_tilde_1_dot + (1/delta_2) phi_tilde_2' phi_tilde_2'_dot (the r term is "
        "right). The prime on phi_tilde_2 is also missing (written phi2_tilde_dot). The derivative of the constant "
        "parameters' errors is minus the estimates' rates (the text before (32), garbled in the extraction as "
        "'\\dot{\\tilde{r}}_n = -\\dot{\\tilde{r}}_n', means r_tilde_dot = -r_hat_dot); see READINGS."),
    _eq("(36) line 1", "III-C", "equation",
        r"\dot{V} = z \left[\tilde{\phi}_{1} \operatorname{sgn}(\dot{\theta}_{m}) + \tilde{\phi}_{2}'"
        r" \dot{\theta}_{m} + \tilde{r} \theta_{m} - Kz - pd_{h} - M \operatorname{sgn}(z) \right]"
        r" - \frac{1}{\varepsilon} \tilde{r} \dot{r} - \frac{1}{\delta_{1}} \tilde{\phi}_{1} \dot{\phi}_{1}"
        r" - \frac{1}{\delta_{2}} \tilde{\phi}_{2}' \dot{\phi}_{2}'",
        "Eq(V_dot, z*(phi1_tilde*sgn(omega_m) + phi2p_tilde*omega_m + r_tilde*theta_m - K*z - p*d_h - M*sgn(z))"
        " - r_tilde*r_dot/epsilon - phi1_tilde*phi1_dot/delta_1 - phi2p_tilde*phi2p_dot/delta_2)",
        "First line of display (36); correct for d_l = 0 with -p d_h (the sign the substitution gives, opposite to "
        "the printed (27)). The rates print without hats: r_dot, phi_1_dot, phi_2'_dot stand for the estimates' "
        "rates (READINGS); all six occurrences in (36) lack the hat while the tildes are kept, so this is read as "
        "the paper's loose notation rather than conversion damage."),
    _eq("(36)", "III-C", "equation",
        r"\dot{V} = -Kz^{2} + pd_{h}z - M|z| + \tilde{r} \left[\theta_{m}z - \frac{\dot{r}}{\varepsilon} \right]"
        r" + \tilde{\phi}_{1} \left[\operatorname{sgn}(\dot{\theta}_{m})z - \frac{\dot{\phi}_{1}}{\delta_{1}} \right]"
        r" + \tilde{\phi}_{2} \left[\theta_{m}z - \frac{\dot{\phi}_{2}'}{\delta_{2}} \right]",
        "Eq(V_dot, -K*z**2 + p*d_h*z - M*Abs(z) + r_tilde*(theta_m*z - r_dot/epsilon)"
        " + phi1_tilde*(sgn(omega_m)*z - phi1_dot/delta_1) + phi2_tilde*(theta_m*z - phi2p_dot/delta_2))",
        "Second (numbered) line of display (36). Misprints of the paper: the sign of p d_h z changes from the first "
        "line (-p d_h z) to +p d_h z (it follows the printed (27)); the last bracket has phi_tilde_2 without prime "
        "(written phi2_tilde, READINGS) and theta_m z where the first line has theta_m_dot z (a lost dot is "
        "possible, kept as extracted; with theta_m the two lines are not equal). M|z| = M z sgn(z) is right."),
    _eq("(36) M", "III-C", "inequality",
        r"M \ge |pd_h|",
        "M >= Abs(p*d_h)",
        "Unnumbered gain condition after (36). It makes p d_h z - M|z| <= 0 for either sign of p d_h."),
    _eq("(37)", "III-C", "inequality",
        r"\dot{V} \le -Kz^2",
        "V_dot <= -K*z**2",
        "Holds with the brackets of (36) zeroed by (30), (32), (33) away from the projection boundary and "
        "M >= |p d_h|; with the printed projection signs (see Proj) the boundary terms have the wrong sign, and "
        "with sat (29) instead of sgn it holds only outside |z| <= sigma."),
    _eq("(38)", "III-C", "limit",
        r"\lim_{t \to \infty} z = 0",
        "Eq(Limit(z, t, oo), 0)",
        "By Barbalat's lemma from z in L_2 and z, z_dot in L_inf."),
    _eq("(39)", "III-C", "equation",
        r"\dot{\hat{r}} = w \frac{d}{dt} \left( \frac{\hat{k}_b}{\hat{k}_b + k_a} \right)"
        r" = w \frac{k_a}{(\hat{k}_b + k_a)^2} \dot{\hat{k}}_b",
        "Eq(r_hat_dot, w*k_a/(k_b_hat + k_a)**2*k_b_hat_dot)",
        "Chain; sympy holds the last member. Correct by the chain rule on (25)."),
    _eq("(40)", "III-C", "equation",
        r"\dot{\hat{k}}_b = \frac{(\hat{k}_b + k_a)^2}{wk_a}\dot{\hat{r}}",
        "Eq(k_b_hat_dot, (k_b_hat + k_a)**2/(w*k_a)*r_hat_dot)",
        "Introduced as 'The equation for \\hat{k}_b' (it is the one for its rate); (39) solved for the rate."),
    _eq("(41)", "III-C", "equation",
        r"\hat{k}_b = \hat{\xi}(\hat{\mu})(k_p\beta)",
        "Eq(k_b_hat, xi_hat*k_p*beta)",
        "Repeats (26) with a redundant hat on xi (printed xi_hat(mu_hat) here, xi(mu_hat) in (26) and (44)); "
        "both are written xi_hat."),
    _eq("(42)", "III-C", "equation",
        r"\dot{\hat{k}}_b = -(k_p R_c \beta) \dot{\hat{\mu}}",
        "Eq(k_b_hat_dot, -(k_p*R_c*beta)*mu_hat_dot)",
        "Correct: the time derivative of (41) with (15b).",
        "The extraction prints the left side as \\hat{k}_b (no dot). The paper's words 'The estimated parameter "
        "of k_b and its time derivative are (41), (42)' and 'Combining (40) and (42)' name it the rate; "
        "repaired to \\dot{\\hat{k}}_b.",
        damage=(("Eq(k_b_hat_dot,", "Eq(k_b_hat,"),)),
    _eq("(43)", "III-C", "equation",
        r"\dot{\hat{\mu}} = -\frac{(\hat{k}_b + k_a)^2}{wk_a k_p R_c \beta} \dot{\hat{r}}",
        "Eq(mu_hat_dot, -(k_b_hat + k_a)**2/(w*k_a*k_p*R_c*beta)*r_hat_dot)",
        "Correct: (40) and (42)."),
    _eq("(44)", "III-C", "law",
        r"\dot{\hat{\mu}} = -\frac{\{\xi(\hat{\mu})(k_p\beta) + k_a\}^2}{wk_a k_p R_c \beta} \dot{\hat{r}}",
        "Eq(mu_hat_dot, -(xi_hat*k_p*beta + k_a)**2/(w*k_a*k_p*R_c*beta)*r_hat_dot)",
        "(43) with (41) substituted; correct. xi(mu_hat) is written xi_hat.",
        "The extraction prints k_n in the denominator. The paper defines no k_n; the same denominator in (43), one "
        "line above, has k_p, and (44) is (43) with (41) substituted: a p misread as n by the conversion. "
        "Repaired to k_p.",
        damage=(("w*k_a*k_p*R_c", "w*k_a*k_n*R_c"),)),
)

_III_D: tuple[PrintedEquation, ...] = (
    _eq("(45)", "III-D", "equation",
        r"P_n: \quad \bar{J}_m \dot{\omega}_m + q \omega_m + T_f(\omega_m) + r(\mu)\theta_m = p u_n",
        "Eq(J_m_bar*omega_m_dot + q*omega_m + T_f(omega_m) + r*theta_m, p*u_n)",
        "The nominal model keeps the true r(mu) and T_f, which are unknown; an implementation must use nominal or "
        "estimated values (r_hat, phi_hat), and the choice changes what d_l contains. Computing u_n needs "
        "omega_m_dot (numerical inversion)."),
    _eq("(46)", "III-D", "law",
        r"\hat{d}_l = Q(s)d_l = Q(s)[u_n - u]",
        "Eq(d_hat, Q(s)*(u_n - u))",
        "Chain; sympy holds the last member. Mixed time/Laplace notation. The middle '=' is an approximation by "
        "the text's own account (d_l(z) ~ u_n - u), and what (18) vs (45) gives is d = u_n - u, the whole "
        "disturbance, not d_l."),
    _eq("(47)", "III-D", "law",
        r"\tau_q \dot{\hat{d}}_l = -\hat{d}_l + d_l",
        "Eq(tau_q*d_l_hat_dot, -d_hat + d_l)",
        "The first-order Q(s) = 1/(tau_q s + 1) applied to d_l in (46). d_hat_l is written d_hat, its rate "
        "d_l_hat_dot.",
        "The extraction prints the left side as \\tau_q \\hat{d}_l (no dot), which would be an algebraic "
        "relation. The paper's words give the filter an initial condition (printed with it) and call tau_q 'a "
        "time constant of (47)', and (49) differentiates through it: repaired to \\tau_q \\dot{\\hat{d}}_l.",
        damage=(("tau_q*d_l_hat_dot", "tau_q*d_hat"),)),
    _eq("(47) initial", "III-D", "law",
        r"\hat{d}_l(0) = 0",
        "Eq(d_hat_0, 0)",
        "Part of display (47)."),
    _eq("Theorem 2", "III-D", "limit",
        r"\tilde{\theta}_m \to 0, \quad \tilde{\mu} \to 0, \quad \text{and} \quad \tilde{d}_l \to 0"
        r" \quad \text{as} \quad t \to \infty",
        None,
        "The claim of Theorem 2 (unnumbered); three limits, not held in sympy. The quantifiers before it are "
        "garbled in the paper itself ('there exists tau_q* > 0 for all 0 < tau_q < tau_q* and for all z(0)'), "
        "and Omega_d_tilde vs Omega_d_tilde_l. The proof concludes only W_dot <= 0 on a level set, from which "
        "the convergence of mu_tilde and d_tilde_l does not follow without further argument.",
        "Extracted as '$ilde{ heta}_m o 0, \\quad ilde{\\mu} o 0, \\quad ext{and} \\quad ilde{d}_l o 0 \\quad "
        "ext{as} \\quad t o \\infty$': TeX words starting with \\t were eaten (tilde -> 'ilde', theta -> ' heta', "
        "to -> ' o', text -> 'ext'); repaired."),
    _eq("(48)", "III-D", "inequality",
        r"K > \frac{1}{2}",
        "K > 1/2",
        "First part of display (48). Not invariant under a change of units: K z^2 has the units of V_dot "
        "(power, since V has J_bar z^2/2), while the 1/2 comes from Young's inequality in (56) against the "
        "d_tilde_l^2/2 of W (50), in volts^2. The invariant form needs a weight on d_tilde_l^2 in W."),
    _eq("(48) tau_q_star", "III-D", "definition",
        r"\tau_q^* = \frac{1}{\frac{c_3^2}{2} + c_4}",
        "Eq(tau_q_star, 1/(c3**2/2 + c4))",
        "Second part of display (48), called an inequality in the text; it is the bound that makes the d_tilde_l^2 "
        "coefficient of (57) negative for 0 < tau_q < tau_q*. Inherits the unit issue of (48) and the c_3 "
        "misprint of (57) c3."),
    _eq("(49)", "III-D", "equation",
        r"\dot{\tilde{d}}_{l} = -\frac{1}{\tau_{q}}\tilde{d}_{l} + \frac{\partial d_{l}(z)}{\partial z}\dot{z}",
        "Eq(d_l_tilde_dot, -d_l_tilde/tau_q + dd_l_dz*z_dot)",
        "Correct from (47) if d_l depends on time only through z (the paper's d_l(z))."),
    _eq("(50)", "III-D", "definition",
        r"W(z, \tilde{d}_l) = V(z, \tilde{r}, \tilde{\phi}_1, \tilde{\phi}_2') + \frac{1}{2}\tilde{d}_l^2",
        "Eq(W, V + d_l_tilde**2/2)",
        "Adds an energy (V) and a squared voltage: see the unit note of (48)."),
    _eq("(51) line 1", "III-D", "equation",
        r"\dot{W}(z,\tilde{d}_l) = \dot{V}(z,\tilde{r},\tilde{\phi}_1,\tilde{\phi}_2') + \tilde{d}_l \dot{\tilde{d}}_l",
        "Eq(W_dot, V_dot + d_l_tilde*d_l_tilde_dot)",
        "First line of display (51): d/dt of (50).",
        extraction="The extraction prints d_tilde_l d_tilde_l: a lost dot (the derivative of d_tilde_l^2/2 is "
                   "d_tilde_l d_tilde_l_dot), repaired as in (42) and (47).",
        damage=(("d_l_tilde*d_l_tilde_dot", "d_l_tilde*d_l_tilde"),)),
    _eq("(51)", "III-D", "equation",
        r"\dot{W}(z,\tilde{d}_l) = -Kz^2 - p\tilde{d}_l z - \frac{1}{\tau_q} \tilde{d}_l^2"
        r" + \frac{\partial d_l(z)}{\partial z} \tilde{d}\dot{z}",
        "Eq(W_dot, -K*z**2 - p*d_l_tilde*z - d_l_tilde**2/tau_q + dd_l_dz*d_tilde*z_dot)",
        "Second (numbered) line of display (51). Misprint of the paper: '=' where only '<=' follows, since "
        "Theorem 1 gives V_dot <= -K z^2 (the dropped p d_h z - M|z| is <= 0). d_tilde (no subscript) stands for "
        "d_tilde_l (READINGS). The -p d_tilde_l z term is the one (27) contributes when d_l != 0."),
    _eq("(52)", "III-D", "set",
        r"\Omega_z \times \Omega_{\tilde{d}_l} \subseteq \Omega_c",
        None,
        "Set inclusion, not held in sympy. Omega_c, 'the level set of W', is not defined explicitly "
        "(presumably {W <= c}). The preceding argument ('the actuator is initially at rest, so d_tilde_l(0) = 0 "
        "with z(0) = 0') does not establish the inclusion for arbitrary compact sets."),
    _eq("(53)", "III-D", "inequality",
        r"|\dot{z}| \le c_1 |z| + p |\tilde{d}_l|",
        "Abs(z_dot) <= c1*Abs(z) + p*Abs(d_l_tilde)",
        "(55) uses it as a bound on |z_dot| (the lost absolute value: see extraction). Misprint of the paper: by "
        "(27) the d_tilde_l coefficient of z_dot is p/J_bar_m, not p (unless J_bar_m is absorbed, which the explicit "
        "p rules out). The other terms of (27) (r_tilde theta_m, friction errors) do not vanish with z, so a "
        "bound by c_1|z| alone is not justified by the text.",
        extraction="The extraction prints z_dot on the left where (55) uses a bound on |z_dot|: a lost absolute "
                   "value, repaired (the p for p/J_bar_m stays: a misprint).",
        damage=(("Abs(z_dot)", "z_dot"),)),
    _eq("(54)", "III-D", "inequality",
        r"\left|\frac{\partial d_l(z)}{\partial z}\right| \le c_2",
        "Abs(dd_l_dz) <= c2"),
    _eq("(55) line 1", "III-D", "inequality",
        r"\dot{W}(z,\tilde{d}_l) \leq -Kz^2 - p\tilde{d}_l z - \frac{1}{\tau_q} \tilde{d}_l^2"
        r"+ \left|\tilde{d}_l\right| \left| \frac{\partial d_l(z)}{\partial z} \right| \left[c_1 |z| + p "
        r"|\tilde{d}_l| \right]",
        "W_dot <= -K*z**2 - p*d_l_tilde*z - d_l_tilde**2/tau_q + Abs(d_l_tilde)*Abs(dd_l_dz)*(c1*Abs(z) + "
        "p*Abs(d_l_tilde))",
        "First line of display (55), from (51) with (53), (54); inherits the p of (53) where (27) gives "
        "p/J_bar_m.",
        extraction="The extraction prints d_tilde_l outside an absolute value where the step from (51) needs "
                   "|d_tilde_l|: a lost absolute value, repaired (the p for p/J_bar_m of (53) stays: a misprint).",
        damage=(("Abs(d_l_tilde)*Abs(dd_l_dz)", "d_l_tilde*Abs(dd_l_dz)"),)),
    _eq("(55)", "III-D", "inequality",
        r"\dot{W}(z,\tilde{d}_l) \leq -Kz^2 - \frac{1}{\tau_q} \tilde{d}_l^2 + c_3 |z| |\tilde{d}_l|"
        r" + c_4 \tilde{d}_l^2",
        "W_dot <= -K*z**2 - d_l_tilde**2/tau_q + c3*Abs(z)*Abs(d_l_tilde) + c4*d_l_tilde**2",
        "Second (numbered) line of display (55); the chain's left side W_dot is written out. The step from line 1 "
        "needs -p d_tilde_l z <= p |z||d_tilde_l|, i.e. c_3 = c_1 c_2 + p; with the printed c_3 = c_1 c_2 - p "
        "(see '(57) c3') the step is false (take d_tilde_l z < 0)."),
    _eq("(56)", "III-D", "inequality",
        r"\dot{W}(z,\tilde{d}_l) \leq -Kz^{2} - \frac{1}{\tau_{q}}\tilde{d}_{l}^{2} + \frac{1}{2}z^{2}"
        r" + \frac{c_{3}^{2}}{2}\tilde{d}_{l}^{2} + c_{4}\tilde{d}_{l}^{2}",
        "W_dot <= -K*z**2 - d_l_tilde**2/tau_q + z**2/2 + c3**2/2*d_l_tilde**2 + c4*d_l_tilde**2",
        "The chain's left side W_dot is written out. Correct step from (55) by Young's inequality "
        "c_3|z||d| <= z^2/2 + c_3^2 d^2/2 (slack (|z| - c_3|d|)^2/2); the weight 1 is where the unit issue of "
        "(48) enters.",
        "The extraction prints 1/\\tau_a in the second term. The paper defines no tau_a; the same term in (55) and "
        "(57), one line away, has tau_q: a q misread as a by the conversion (cf. N_q for N_g in (14)). "
        "Repaired to \\tau_q.",
        damage=(("d_l_tilde**2/tau_q + z**2/2", "d_l_tilde**2/tau_a + z**2/2"),)),
    _eq("(57)", "III-D", "inequality",
        r"\dot{W}(z,\tilde{d}_l) \leq -\left(K - \frac{1}{2}\right)z^2"
        r" - \left(\frac{1}{\tau_q} - \frac{c_3^2}{2} - c_4\right)\tilde{d}_l^2",
        "W_dot <= -(K - 1/2)*z**2 - (1/tau_q - c3**2/2 - c4)*d_l_tilde**2",
        "The chain's left side W_dot is written out. (56) regrouped: an identity, printed as '<='. Negative "
        "definite in (z, d_tilde_l) under (48) (the text says 'negative semidefinite')."),
    _eq("(57) c3", "III-D", "definition",
        r"c_3 = c_1c_2 - p",
        "Eq(c3, c1*c2 - p)",
        "From the 'where' clause after (57). Misprint (an error) of the paper: bounding the cross terms of (55) "
        "line 1, c_1 c_2 |z||d_tilde_l| + (-p d_tilde_l z) <= (c_1 c_2 + p)|z||d_tilde_l|; the minus sign would "
        "need d_tilde_l z >= 0 always. With c_3 = c_1 c_2 + p the side condition c_1 c_2 > p is unnecessary."),
    _eq("(57) c4", "III-D", "definition",
        r"c_4 = c_2p",
        "Eq(c4, c2*p)",
        "From the 'where' clause after (57): |dd_l/dz| times the d_tilde_l coefficient of (53). With the p of the "
        "printed (53) it is c_2 p; with the p/J_bar_m that (27) gives it is c_2 p / J_bar_m (misprint, a "
        "consequence of (53))."),
    _eq("(57) c1c2", "III-D", "inequality",
        r"c_1c_2 > p",
        "c1*c2 > p",
        "Side condition in the 'where' clause after (57), there to make the printed c_3 positive; see '(57) c3'."),
)

#: Every printed equation of sections II-III, in paper order.
PRINTED: tuple[PrintedEquation, ...] = _II_A + _II_B + _III_A + _III_B + _III_C + _III_D

_BY_LABEL: dict[str, PrintedEquation] = {eq.label: eq for eq in PRINTED}
if len(_BY_LABEL) != len(PRINTED):  # pragma: no cover - guards the table above
    raise RuntimeError("duplicate label in PRINTED")


def labels() -> tuple[str, ...]:
    """The labels of :data:`PRINTED`, in paper order."""
    return tuple(eq.label for eq in PRINTED)


def printed(label: str) -> PrintedEquation:
    """The printed equation with this label, e.g. ``printed("(19a)")``; KeyError lists the known labels."""
    try:
        return _BY_LABEL[label]
    except KeyError:
        raise KeyError(f"no printed equation {label!r}; known labels: {', '.join(labels())}") from None


@cache
def _namespace() -> dict[str, object]:
    names: dict[str, object] = {name: sp.Symbol(name, real=True) for name in SYMBOL_NAMES}
    names.update({name: sp.Function(name) for name in FUNCTION_NAMES})
    return names


def parse(eq: PrintedEquation, reading: bool = False) -> sp.Basic | None:
    """The sympy relation of ``eq`` (Eq / inequality), or None where the print has none.

    Every name must be one of :data:`SYMBOL_NAMES` / :data:`FUNCTION_NAMES` (a typo raises ValueError instead of
    becoming a new symbol). With ``reading=True`` the printed-only symbols of :data:`READINGS` are replaced by
    the listed expressions they stand for, so that notation differs no longer from the project's names.
    """
    if eq.sympy is None:
        return None
    namespace = _namespace()
    obj = parse_expr(eq.sympy, local_dict=dict(namespace), transformations=standard_transformations)
    if not isinstance(obj, Relational):
        raise ValueError(f"{eq.label}: {eq.sympy!r} does not parse to a relation (got {obj!r})")
    unknown = sorted({s.name for s in obj.free_symbols} - set(SYMBOL_NAMES))
    unknown += sorted({f.func.__name__ for f in obj.atoms(AppliedUndef)} - set(FUNCTION_NAMES))
    if unknown:
        raise ValueError(f"{eq.label}: unknown names {unknown} in {eq.sympy!r}")
    if reading:
        obj = obj.subs(
            {namespace[name]: parse_expr(text, local_dict=dict(namespace), transformations=standard_transformations)
             for name, text in READINGS.items()},
            simultaneous=True,
        )
    return obj


if __name__ == "__main__":
    for _eq_entry in PRINTED:
        _parsed = parse(_eq_entry)
        print(f"{_eq_entry.label:18} {_eq_entry.kind:11} {_parsed}")
    print(f"{len(PRINTED)} entries, {sum(e.sympy is not None for e in PRINTED)} with sympy, all parse")
