"""The controller's derivation against hand forms of (21)-(37) and (47), and the discretization."""

from __future__ import annotations

import mpmath
import sympy as sp

from seca.derivation import controller as c
from seca.derivation import discretization, law
from seca.derivation import symbols as s
from seca.derivation.gains import gain_symbol

tau = sp.Symbol("tau", positive=True)


def is_zero(expression: sp.Expr) -> bool:
    return sp.simplify(expression) == 0


def test_control_law_is_23_24_with_J_bar() -> None:
    """(23)-(24e) typed from the paper, with J_bar where the print has J_m in (24b) and sat(z) for sgn(z)."""
    u_0 = law.K * law.z + law.J_bar * law.domega_mr  # (24b)
    u_a1 = law.r_hat * law.theta_c  # (24c)
    u_a2 = law.phi1_hat * law.s_omega + law.phi2_hat * law.omega + law.phi0_hat  # (24d) with the friction offset of (2)
    u_d = -law.d_hat  # (24e)
    hand = (u_0 + u_a1 + u_a2 + law.M * law.sat_z) / law.p_gain + u_d  # (23)
    assert is_zero(law.control_law() - hand)


def test_closed_loop_is_27() -> None:
    """(27), derived: the estimation errors times their regressors, -K z - M sat(z), and -p (d_l - d_hat) - p d_h.
    (The print has +p d_h and theta_m for the regressors.)"""
    hand = ((law.phi1_true - law.phi1_hat) * law.s_omega + (law.phi2_true - law.phi2_hat) * law.omega
            + (law.r_true - law.r_hat) * law.theta_c + (law.phi0_true - law.phi0_hat)
            - law.K * law.z - law.M * law.sat_z - law.p_gain * (law.d_l - law.d_hat) - law.p_gain * law.d_h)
    assert is_zero(law.closed_loop() - hand)


def test_adaptation_laws_are_30_32_33() -> None:
    rates = law.adaptation_rates()
    assert is_zero(rates["r_hat"] - law.epsilon_r * law.theta_c * law.z)
    assert is_zero(rates["phi1_hat"] - law.delta_1 * law.s_omega * law.z)
    assert is_zero(rates["phi2_hat"] - law.delta_2 * law.omega * law.z)
    assert is_zero(rates["phi0_hat"] - law.delta_0 * law.z)


def test_lyapunov_derivative_is_36_and_bounded_by_37() -> None:
    """Along (27) with (30), (32), (33) and d_l = d_hat, dV/dt = -K z^2 - M z sat(z) - p d_h z: the identity
    behind (36). (37) then needs M z sat(z) >= |p d_h z| (the audit's inequality); checked here: z sat(z) >= 0
    on each piece of the boundary layer."""
    rates = law.adaptation_rates()
    z_dot = law.closed_loop().subs({law.d_l: law.d_hat}) / law.J_bar
    v_dot = sp.diff(law.lyapunov_V(), law.z) * z_dot
    for estimate, name in ((law.r_hat, "r_hat"), (law.phi1_hat, "phi1_hat"), (law.phi2_hat, "phi2_hat"),
                           (law.phi0_hat, "phi0_hat")):
        v_dot += sp.diff(law.lyapunov_V(), estimate) * rates[name]
    assert is_zero(v_dot - (-law.K * law.z**2 - law.M * law.z * law.sat_z - law.p_gain * law.d_h * law.z))
    x = sp.Symbol("x", real=True)
    positive = {law.sigma: sp.Symbol("sigma", positive=True), law.delta: sp.Symbol("delta", positive=True)}
    for value, _ in law.saturation(x).args:
        assert sp.simplify(x * value.subs(positive)).is_nonnegative, value


def test_saturation_is_continuous_and_the_print_is_not() -> None:
    x = sp.Symbol("x", positive=True)
    inside, outside = (piece for piece, _ in law.saturation(x).args)
    assert is_zero(inside.subs(x, law.sigma) - outside.subs(x, law.sigma))
    printed_inside, printed_outside = (piece for piece, _ in law.printed_saturation(x).args)
    jump = sp.simplify(printed_inside.subs(x, law.sigma) - printed_outside.subs(x, law.sigma))
    assert jump != 0 and sp.simplify(jump - law.delta / (law.sigma + law.delta)) == 0


def test_zoh_step_is_exact() -> None:
    """The ZOH coefficient is 1 - exp(-T/tau); the step equals the ODE tau x' = v - x solved numerically."""
    assert is_zero(discretization.zoh_coefficient(tau) - (1 - sp.exp(-s.T_s / tau)))
    mpmath.mp.dps = 30
    tau_value, sample, v, x0 = mpmath.mpf("0.016"), mpmath.mpf("0.001"), mpmath.mpf(3), mpmath.mpf("0.5")
    numeric = mpmath.odefun(lambda time, x: (v - x) / tau_value, 0, x0)(sample)
    step = discretization.zoh_first_order_step().subs({tau: tau_value, s.T_s: sample, sp.Symbol("v", real=True): v,
                                          sp.Symbol("x0", real=True): x0})
    assert abs(mpmath.mpf(sp.N(step, 30)) - numeric) < mpmath.mpf(10) ** -20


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


def test_gains_derived_from_hardware_symbols_only() -> None:
    """Every default gain is a formula of hardware symbols and earlier gains (no free symbol left over)."""
    from seca.derivation.gains import gains

    known = set(s.HARDWARE_SYMBOLS.values())
    for gain in gains():
        assert gain.default.free_symbols <= known, gain.key
        known.add(gain_symbol(gain.field))
