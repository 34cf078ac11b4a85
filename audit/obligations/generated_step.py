"""Route A: the generated discrete step (the stages codegen prints, (21)-(47)) read back as continuous-time
expressions: its locals by name with the reference inside its limits, the control law u* of (23)-(24), the Euler
rates of the adaptation laws (30), (32), (33) with the composite DOB term (46), and the closed loop J_bar z' of
(27) under the generated law (z differentiated along the reduced model (18), route B).
"""

from __future__ import annotations

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext
from seca.derivation import law
from seca.derivation import symbols as s

#: the safety layer's limited reference (controller.reference_limits) read as the reference itself: the proofs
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
