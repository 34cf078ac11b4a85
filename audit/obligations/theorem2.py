"""Theorem 2: Young's split and the bound (55) with c3, c4 from (51), (53), (54); the chain (56)-(57) that is
negative definite under (48); the units of (48) and (50) ('K > 1/2' is not unit-invariant, tau_q* is); and
tau_q < tau_q* of (48) on the hardware, with c1, c2 of (53)-(54) and the generated weight gamma_w of W (50).
"""

from __future__ import annotations

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict
from seca.audit.obligations.units import _quantity, _units
from seca.audit.proofs import plain, prove
from seca.derivation import law
from seca.derivation.cache import derived
from seca.hardware.units import unit_registry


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
