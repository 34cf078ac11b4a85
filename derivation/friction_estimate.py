"""The disk friction coefficient from the reaction stiffness: mu(r), the inverse of (25), and the rate (39)-(44).

The adaptation law (30) acts on r_hat; the controller needs mu_hat = mu(r_hat) (for Phi(mu_hat) and the desired
motor angle) and, where mu_hat is integrated instead of recomputed, d mu_hat / dt from d r_hat / dt. Both follow
from r(mu) of (19d): the first by solving r(mu) = r_hat for mu (r is a Moebius function of mu, so the solution
is unique), the second by the chain rule, d mu_hat / dt = r_hat_rate / r'(mu_hat), which the audit compares
with the printed (43)-(44).
"""

from __future__ import annotations

import sympy as sp

from . import reduction
from . import symbols as s
from .cache import derived


@derived
def mu_from_reaction_stiffness() -> sp.Expr:
    """mu(r_hat): the unique solution of r(mu) = r_hat, eq (25) inverted."""
    numerator, denominator = sp.fraction(sp.together(reduction.reaction_stiffness(s.mu)))
    polynomial = sp.Poly(sp.expand(numerator - s.r_hat * denominator), s.mu)
    if polynomial.degree() != 1:
        raise AssertionError(f"r(mu) = r_hat is not linear in mu after clearing the denominator: {polynomial}")
    a, b = polynomial.all_coeffs()
    return sp.factor(-b / a)


@derived
def mu_in_range() -> sp.Expr:
    """mu(r_hat) clamped to [mu_min, mu_max]: at r_hat = r_min or r_max the inverse's rounding may land an ulp
    outside the admissible range, where xi(mu) and Phi(mu) would refuse it; the clamp changes nothing else."""
    return sp.Min(sp.Max(mu_from_reaction_stiffness(), s.mu_min), s.mu_max)


@derived
def mu_hat_rate() -> sp.Expr:
    """d mu_hat / dt for a given d r_hat / dt, as a function of mu_hat: eqs (39)-(44) by the chain rule.

    (39) is d r_hat / dt = r'(mu_hat) d mu_hat / dt with r' = dr/dk_b dk_b/dmu; (43)-(44) invert it.
    """
    slope = sp.diff(reduction.reaction_stiffness(s.mu), s.mu)
    return sp.factor(s.r_hat_rate / slope).subs(s.mu, s.mu_hat)
