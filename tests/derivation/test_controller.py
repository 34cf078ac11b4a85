"""The discrete step (:mod:`seca.derivation.controller`): the speed estimate of its first stage."""

from __future__ import annotations

import sympy as sp

from seca.derivation import controller as c
from seca.derivation import symbols as s


def test_speed_estimate_is_exact_on_ramps() -> None:
    """Backward difference + unit-gain low-pass: a ramp of slope v gives an estimate converging to v."""
    outputs = dict(c.discrete_stages()[0].outputs)
    speed = outputs["omega_hat"].subs(sp.Symbol("v_raw", real=True), outputs["v_raw"])
    a, v, T = sp.Rational(2, 5), sp.Rational(7, 3), sp.Rational(1, 1000)
    estimate = sp.Integer(0)
    for k in range(60):
        estimate = speed.subs({sp.Symbol("a_omega", real=True): a, s.T_s: T, sp.Symbol("elapsed", real=True): 1,
                               c.state("omega_hat"): estimate, c.state("theta_prev"): v * k * T,
                               s.theta_m: v * (k + 1) * T})
    assert abs(estimate - v) < sp.Rational(1, 10**12)
