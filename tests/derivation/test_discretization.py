"""The discretization (:mod:`seca.derivation.discretization`): the ZOH step of (47) and the speed low-pass."""

from __future__ import annotations

import mpmath
import sympy as sp

from seca.derivation import discretization
from seca.derivation import symbols as s

tau = sp.Symbol("tau", positive=True)


def is_zero(expression: sp.Expr) -> bool:
    return sp.simplify(expression) == 0


def test_zoh_step_is_exact() -> None:
    """The ZOH coefficient is 1 - exp(-T/tau); the step equals the ODE tau x' = v - x solved numerically."""
    assert is_zero(discretization.zoh_coefficient(tau) - (1 - sp.exp(-s.T_s / tau)))
    mpmath.mp.dps = 30
    tau_value, sample, v, x0 = mpmath.mpf("0.016"), mpmath.mpf("0.001"), mpmath.mpf(3), mpmath.mpf("0.5")
    numeric = mpmath.odefun(lambda time, x: (v - x) / tau_value, 0, x0)(sample)
    step = discretization.zoh_first_order_step().subs({tau: tau_value, s.T_s: sample, sp.Symbol("v", real=True): v,
                                                       sp.Symbol("x0", real=True): x0})
    assert abs(mpmath.mpf(sp.N(step, 30)) - numeric) < mpmath.mpf(10) ** -20
