"""The LaTeX a reader writes for a symbol name of the derivation or the print: ``omega_m_dot`` as
\\dot{\\omega}_{m}, ``J_m_bar`` as \\bar{J}_{m}, ``phi2p_hat`` as \\hat{\\phi}'_{2}; and SymPy expressions typeset
with those names (sgn, sat, Proj upright). The comparison of print and derivation and the audit report show the
derived relations of (1)-(57) in it. No equation of its own.
"""

from __future__ import annotations

import re

import sympy as sp

_GREEK = frozenset({"alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "kappa", "lambda", "mu",
                    "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega", "Phi", "Omega"})
_ACCENTS = ("dot", "ddot", "hat", "bar", "tilde")
_SPECIAL = {"lam": r"\lambda", "epsilon": r"\varepsilon", "dd_l_dz": r"\frac{\partial d_l}{\partial z}",
            "grad_kappa": r"\nabla\kappa", "tau_q_star": r"\tau_q^{*}", "dr_hat_dk_b_hat":
            r"\frac{\partial \hat{r}}{\partial \hat{k}_b}", "sat_z": r"\operatorname{sat}(z)",
            "s_omega": r"\operatorname{sgn}(\omega)"}


def symbol_latex(name: str) -> str:
    """A symbol name as a reader writes it: ``omega_m_dot`` -> \\dot{\\omega}_{m}, ``J_m_bar`` -> \\bar{J}_{m},
    ``phi2p_hat`` -> \\hat{\\phi}'_{2}, ``d_l_tilde_dot`` -> \\dot{\\tilde{d}}_{l}, ``c1`` -> c_{1}."""
    if name in _SPECIAL:
        return _SPECIAL[name]
    parts = name.split("_")
    suffix = ""
    if len(parts) > 2 and parts[-1] in ("0", "new") and parts[-2] in _ACCENTS:  # X_hat(0), X_hat^+
        suffix = "(0)" if parts.pop() == "0" else "^{+}"
    accents: list[str] = []
    while len(parts) > 1 and parts[-1] in _ACCENTS:
        accents.insert(0, parts.pop())
    base, subscripts = parts[0], parts[1:]
    prime = ""
    match = re.fullmatch(r"([A-Za-z]+?)(\d+)(p?)", base)
    if match and match.group(1) in _GREEK | {"c", "u"} | set("abcdefghijklmnopqrstuvwxyz"):
        base, subscripts, prime = match.group(1), [match.group(2), *subscripts], "'" if match.group(3) else ""
    body = "\\" + base if base in _GREEK else base
    for accent in accents:
        body = f"\\{accent}{{{body}}}"
    sub = "_{" + ",".join(subscripts).replace(",", "") + "}" if subscripts else ""
    return body + prime + sub + suffix


def latex(expression: sp.Basic) -> str:
    """LaTeX of a SymPy expression with every symbol as :func:`symbol_latex` writes it (sgn, sat upright)."""
    names = {x: symbol_latex(x.name) for x in expression.free_symbols if isinstance(x, sp.Symbol)}
    text = sp.latex(expression, symbol_names=names)
    return re.sub(r"\\operatorname\{(sgn|sat|Proj)\}|\\(?:mathrm|text)\{(sgn|sat|Proj)\}|\b(sgn|sat|Proj)\b",
                  lambda m: r"\operatorname{" + (m.group(1) or m.group(2) or m.group(3)) + "}", text)
