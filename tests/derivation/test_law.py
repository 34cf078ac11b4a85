"""The continuous-time law (:mod:`seca.derivation.law`) against hand forms of (21)-(37)."""

from __future__ import annotations

import sympy as sp

from seca.derivation import law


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
