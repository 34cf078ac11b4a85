"""Print vs derivation (issue 12, item 4): the paper against the paper's own law, by category, with witnesses.

The corrected transcriptions below are typed here from the paper's equations with each misprint, notation and
extraction defect put right (by hand, independently of the audit's derivation); fed to the comparison they must
come out "same". Every non-"same" row's witness is re-evaluated here with an evaluator of this file.
"""

from __future__ import annotations

import dataclasses
import json
from functools import cache
from typing import Any

import pytest
import sympy as sp
from sympy.core.function import AppliedUndef

#: label -> the printed equation with its misprint / notation / extraction damage corrected
CORRECTED: dict[str, str] = {
    "(10)": "Eq(J_a*omega_a_dot, mu*R_c*F_n + T_a - beta*F_n - T_fa(omega_a))",
    "(14)": "Eq(theta_a, k_a/(N_g*(k_b + k_a))*theta_m)",
    "(19a)": "Eq(J_m_bar, J_m + J_a/N_g**2)",
    "(22)": "Eq(J_m_bar*z_dot, phi1*sgn(omega_m) + phi2p*omega_m + r*theta_m + J_m_bar*omega_mr_dot"
            " - p*(u + d_h + d_l))",
    "(22) omega_mr_dot": "Eq(omega_mr_dot, theta_md_ddot + lam*e_m_dot)",
    "(24b)": "Eq(u_0, K*z + J_m_bar*omega_mr_dot)",
    "(27)": "Eq(J_m_bar*z_dot, (phi1 - phi1_hat)*sgn(omega_m) + (phi2p - phi2p_hat)*omega_m + (r - r_hat)*theta_m"
            " - K*z - M*sgn(z) - p*(d_l - d_hat) - p*d_h)",
    "(29)": "Eq(sat(z), Piecewise((z/(sigma + delta), Abs(z) <= sigma), (z/(Abs(z) + delta), True)))",
    "Proj": "Eq(Proj(zeta), Piecewise((zeta, Or(kappa < 0, grad_kappa*zeta <= 0)), (0, True)))",
    "(30)": "Eq(r_hat_dot, Piecewise((epsilon*theta_m*z, Or(kappa < 0, grad_kappa*epsilon*theta_m*z <= 0)),"
            " (0, True)))",
    "(33) initial": "Eq(phi2p_hat_0, phi2 + q)",
    "Theorem 1": "Eq(Limit(e_m, t, oo), 0)",
    "(35)": "Eq(V_dot, J_m_bar*z*z_dot - r_tilde*r_hat_dot/epsilon - phi1_tilde*phi1_hat_dot/delta_1"
            " - phi2p_tilde*phi2p_hat_dot/delta_2)",
    "(36) line 1": "Eq(V_dot, z*(phi1_tilde*sgn(omega_m) + phi2p_tilde*omega_m + r_tilde*theta_m - K*z - p*d_h"
                   " - M*sgn(z)) - r_tilde*r_hat_dot/epsilon - phi1_tilde*phi1_hat_dot/delta_1"
                   " - phi2p_tilde*phi2p_hat_dot/delta_2)",
    "(36)": "Eq(V_dot, -K*z**2 - p*d_h*z - M*Abs(z) + r_tilde*(theta_m*z - r_hat_dot/epsilon)"
            " + phi1_tilde*(sgn(omega_m)*z - phi1_hat_dot/delta_1) + phi2p_tilde*(omega_m*z - phi2p_hat_dot/delta_2))",
    "(42)": "Eq(k_b_hat_dot, -k_p*R_c*beta*mu_hat_dot)",
    "(44)": "Eq(mu_hat_dot, -(xi_hat*k_p*beta + k_a)**2/(w*k_a*k_p*R_c*beta)*r_hat_dot)",
    "(47)": "Eq(tau_q*d_l_hat_dot, -d_hat + d_l)",
    "(51) line 1": "Eq(W_dot, V_dot + d_l_tilde*d_l_tilde_dot)",
    "(51)": "W_dot <= -K*z**2 - p*d_l_tilde*z - d_l_tilde**2/tau_q + dd_l_dz*d_l_tilde*z_dot",
    "(53)": "Abs(z_dot) <= c1*Abs(z) + p/J_m_bar*Abs(d_l_tilde)",
    "(55) line 1": "W_dot <= -K*z**2 - p*d_l_tilde*z - d_l_tilde**2/tau_q"
                   " + Abs(d_l_tilde)*Abs(dd_l_dz)*(c1*Abs(z) + p/J_m_bar*Abs(d_l_tilde))",
    "(56)": "W_dot <= -K*z**2 - d_l_tilde**2/tau_q + z**2/2 + c3**2/2*d_l_tilde**2 + c4*d_l_tilde**2",
    "(57) c3": "Eq(c3, c1*c2 + p)",
    "(57) c4": "Eq(c4, c2*p/J_m_bar)",
}

EXPECTED: dict[str, str] = {
    "(10)": "notation", "(36) line 1": "notation",
    "(14)": "extraction damage", "(22) omega_mr_dot": "extraction damage", "(24b)": "extraction damage",
    "(42)": "extraction damage", "(44)": "extraction damage", "(47)": "extraction damage",
    "(51) line 1": "extraction damage", "(56)": "extraction damage",
    "(19a)": "misprint", "(22)": "misprint", "(27)": "misprint", "(29)": "misprint", "Proj": "misprint",
    "(30)": "misprint", "(33) initial": "misprint", "Theorem 1": "misprint", "(35)": "misprint", "(36)": "misprint",
    "(51)": "misprint", "(53)": "misprint", "(55) line 1": "misprint", "(57) c3": "misprint", "(57) c4": "misprint",
    "(48)": "same", "(48) tau_q_star": "same", "(57)": "same", "(32) initial": "not compared",
}


@cache
def rows() -> dict[str, dict[str, Any]]:
    from seca.audit.print_vs_derivation import compare_all

    return {row["equation"]: row for row in compare_all()}


def test_categories_are_the_stated_ones() -> None:
    table = rows()
    assert {label: table[label]["category"] for label in EXPECTED} == EXPECTED
    differing = {label for label, row in table.items() if row["category"] not in ("same", "not compared")}
    assert differing == set(CORRECTED), "every differing row has a corrected transcription here"
    for row in table.values():
        assert row["verdict"] == ("differs" if row["category"] == "misprint" else
                                  "not compared" if row["category"] == "not compared" else "same")


def test_every_corrected_transcription_is_same() -> None:
    from seca.audit import printed
    from seca.audit.print_vs_derivation import compare

    wrong = {}
    for label, text in CORRECTED.items():
        fixed = dataclasses.replace(printed.printed(label), sympy=text, damage=(), readings=())
        category = compare(fixed)["category"]
        if category != "same":
            wrong[label] = category
    assert wrong == {}


def test_a_wrong_transcription_is_caught() -> None:
    """The check can fail: the paper's (57) c4 = c2 p, and a broken (16b), are misprints."""
    from seca.audit import printed
    from seca.audit.print_vs_derivation import compare

    c4 = dataclasses.replace(printed.printed("(57) c4"), sympy="Eq(c4, c2*p)")
    assert compare(c4)["category"] == "misprint"
    original = printed.printed("(16b)")
    broken = dataclasses.replace(original, sympy=original.sympy.replace("k_b + k_a", "k_b - k_a"))
    assert compare(original)["category"] == "same"
    assert compare(broken)["category"] == "misprint"
    # the extraction policy: the (51) line 1 print as extracted (lost dot) is scored, not silently repaired
    lost_dot = dataclasses.replace(printed.printed("(51) line 1"), sympy="Eq(W_dot, V_dot + d_l_tilde*d_l_tilde)",
                                   damage=())
    assert compare(lost_dot)["category"] == "misprint"


def _value(expression: sp.Basic, point: dict[str, str]) -> sp.Basic:
    """This file's own evaluator: sgn -> sign, other applied functions by their printed name, Limit -> argument."""
    expression = expression.replace(lambda e: isinstance(e, sp.Limit), lambda e: e.args[0])
    expression = expression.replace(lambda e: isinstance(e, AppliedUndef) and e.func.__name__ == "sgn",
                                    lambda e: sp.sign(e.args[0]))
    named = {str(f): f for f in expression.atoms(AppliedUndef)} | {x.name: x for x in expression.free_symbols}
    return sp.simplify(expression.subs({named[name]: sp.Rational(v) for name, v in point.items() if name in named}))


def _definitions(expression: sp.Basic) -> sp.Basic:
    """The model's definitions (15a), (15b), (19a) w, (8), typed here."""
    R = {n: sp.Symbol(n, real=True) for n in ("k_b", "xi", "k_b_hat", "xi_hat", "w", "beta", "mu", "mu_hat",
                                               "R_c", "k_p", "k_a", "N_g", "alpha", "r_p")}
    for _ in range(3):
        expression = expression.subs({
            R["k_b"]: R["xi"] * R["k_p"] * R["beta"], R["xi"]: R["beta"] - R["mu"] * R["R_c"],
            R["k_b_hat"]: R["xi_hat"] * R["k_p"] * R["beta"], R["xi_hat"]: R["beta"] - R["mu_hat"] * R["R_c"],
            R["w"]: R["k_a"] / R["N_g"] ** 2})
    return expression.subs(sp.tan(R["alpha"]), R["beta"] / (2 * R["r_p"]))


def test_every_witness_is_a_nonzero_residual_at_its_point() -> None:
    """Re-evaluate each witness: printed residual - k x derived residual at P1, with k from P0."""
    from seca.audit import printed
    from seca.audit.print_vs_derivation import derived_exact, derived_relations, readings_of

    checked = 0
    for label, row in rows().items():
        if row["category"] in ("same", "not compared"):
            assert row["witness"] == "" and row["witness_point"] == {}
            continue
        witness = row["witness_point"]
        assert witness, label
        literal, noted, repaired = readings_of(printed.printed(label))
        shown = {"notation": literal, "extraction damage": noted, "misprint": repaired}[row["category"]]
        derived = derived_relations()[label][0]
        a, b = _definitions(shown.lhs - shown.rhs), _definitions(derived.lhs - derived.rhs)
        if shown.rel_op != derived.rel_op:  # (51): "=" printed, only "<=" derived: against the exact value
            a, b = shown.lhs - shown.rhs, shown.lhs - derived_exact()[label]
        k = _value(a, witness["P0"]) / _value(b, witness["P0"])
        value = _value(a, witness["P1"]) - k * _value(b, witness["P1"])
        assert sp.simplify(value - sp.Rational(witness["value"])) == 0 and value != 0, label
        assert witness["value"] in row["witness"], label
        checked += 1
    assert checked == len(CORRECTED)


def test_the_law_compared_is_the_papers_and_seca_extensions_are_listed() -> None:
    from seca.audit.print_vs_derivation import EXTENSIONS, derived_relations

    for label in ("(22)", "(24b)", "(27)", "(24d)"):
        assert "phi0" not in str(derived_relations()[label][0]), label
    listed = " ".join(e["note"] for e in EXTENSIONS)
    assert "phi0_hat to (22)/(24b)/(27): not in the paper" in listed
    assert "composite" in listed and "(32) initial" in {e["equations"] for e in EXTENSIONS}


def test_json_rows_keep_spec_keys_and_count_derived_rows() -> None:
    from seca.audit.print_vs_derivation import CATEGORIES, counts, public_row

    table = rows()
    for row in table.values():
        public = public_row(row)
        assert list(public) == ["equation", "printed", "derived", "verdict", "note", "category", "witness",
                                "derived_from_model"]
        json.dumps(row)  # every row is JSON (the runner dumps it as is)
        assert row["category"] in CATEGORIES
    tally = counts(list(table.values()))
    assert sum(tally.values()) == len(table)
    compared = [row for row in table.values() if row["category"] != "not compared"]
    derived = sum(1 for row in compared if row["derived_from_model"])
    assert derived >= 51, derived  # (1a)-(57): the rows whose derived side is computed, not typed
    kinds = {row["derived_kind"] for row in compared}
    assert kinds == {"derived", "definition", "retyped"}
    retyped = [row["equation"] for row in compared if row["derived_kind"] == "retyped"]
    assert len(retyped) <= 8, retyped
    assert all(row["derived_from_model"] == (row["derived_kind"] == "derived") for row in compared)


@pytest.mark.parametrize(("name", "latex"), [
    ("omega_m_dot", r"\dot{\omega}_{m}"), ("J_m_bar", r"\bar{J}_{m}"), ("phi2p_hat", r"\hat{\phi}'_{2}"),
    ("d_l_tilde_dot", r"\dot{\tilde{d}}_{l}"), ("theta_md_ddot", r"\ddot{\theta}_{md}"), ("c1", "c_{1}"),
    ("phi1_hat_0", r"\hat{\phi}_{1}(0)"), ("lam", r"\lambda"), ("r_hat_dot", r"\dot{\hat{r}}"),
])
def test_symbol_names_as_a_reader_writes_them(name: str, latex: str) -> None:
    from seca.audit.latex import symbol_latex

    assert symbol_latex(name) == latex
