"""Theorem 1 for the composite adaptation seca generates ((34)-(37), (46)): the z- and DOB-driven rates of (30),
(32), (33) as generated, dV/dt of V (34) along the model with the DOB at its quasi-static value (H1) and every DOB
gain proportional to its adaptation gain (H2), and the z3 bounds of that dV/dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict, is_zero
from seca.audit.obligations.generated_step import _closed_loop_b, generated_rates
from seca.audit.proofs import ProofResult, prove
from seca.derivation import law
from seca.derivation.cache import derived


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
