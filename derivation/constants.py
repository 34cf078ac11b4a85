"""The derived constants of the generated controller step: (name, expression, unit, equations, description).

Filter coefficients (ZOH, Sec. IV-A and (47)), the friction band and the jump limit of the measured angle, the
initial estimates and projection bounds of (30)-(33), the weight gamma_w of (50) and the safety layer's limits
(:func:`.safety.safety_constants`).
"""

from __future__ import annotations

import sympy as sp

from . import reduction
from . import symbols as s
from .cache import derived
from .discretization import zoh_coefficient
from .gains import gain_symbol
from .lyapunov import gamma_definition
from .safety import reacquire_samples, safety_constants


@derived
def controller_constants() -> tuple[tuple[str, sp.Expr, str, str, str], ...]:
    """Derived fields the step needs: (name, expression, unit, equations, description), in dependency order.

    Expressions are of hardware symbols, gains, and the derived constants before them in
    :func:`seca.derivation.exports.derived_constants` (beta, p_gain, q_damping, theta_m_contact, r_min, r_max).
    """
    model = reduction.reduced_model()
    tau_omega, tau_q = gain_symbol("tau_omega"), s.tau_q
    phi1_nominal = model.coulomb_friction
    phi2_nominal = model.q + model.viscous_friction
    no_load_speed = s.V_max * model.p / model.q
    return (
        ("a_omega", zoh_coefficient(tau_omega), "1", "Sec. IV-A", "ZOH coefficient of the speed low-pass"),
        ("a_q", zoh_coefficient(tau_q), "1", "(47)", "ZOH coefficient of the Q-filter"),
        ("omega_eps", 2 * s.encoder_resolution / s.T_s, "rad/s", "(24d), (32)",
         "speed below which the friction regressor sgn(omega) is linear (two encoder counts per sample)"),
        ("jump_max", 2 * no_load_speed * s.T_s + 2 * s.encoder_resolution, "rad", "Sec. IV-A",
         "largest plausible change of the measured angle in one sample (twice the no-load speed)"),
        ("fault_hold_samples", sp.Integer(5), "1", "-",
         "samples the last command is held on bad input before the safe state (the opening voltage) starts"),
        ("reacquire_samples", reacquire_samples(), "1", "Sec. IV-A",
         "consecutive consistent samples (each within jump_max of the one before) after which a rejected "
         "position is re-acquired: 1 + ceil(3 tau_omega / T_s)"),
        ("r_0", reduction.reaction_stiffness(s.mu_0), "N*m/rad", "(30)", "initial r_hat = r(mu_0)"),
        ("phi1_0", phi1_nominal, "N*m", "(32)", "initial phi1_hat: lumped Coulomb friction T_cm + T_ca / N_g"),
        ("phi1_min", sp.Integer(0), "N*m", "(32)", "projection bound of phi1_hat (friction is dissipative)"),
        ("phi1_max", 4 * (s.T_static_m + s.T_coulomb_a / s.N_g), "N*m", "(32)",
         "projection bound of phi1_hat: four times the lumped static friction"),
        ("phi2_0", phi2_nominal, "N*m*s/rad", "(33)",
         "initial phi2_hat = q + b_a / N_g^2 (phi_2' = phi_2 + q; the print's b_m leaves out q)"),
        ("phi2_min", phi2_nominal / 4, "N*m*s/rad", "(33)", "projection bound of phi2_hat"),
        ("phi2_max", 4 * phi2_nominal, "N*m*s/rad", "(33)", "projection bound of phi2_hat"),
        ("phi0_max", s.T_static_m + s.T_coulomb_a / s.N_g, "N*m", "(2)",
         "projection bound of the friction offset phi0_hat: the lumped static friction"),
        ("gamma_w", gamma_definition(), "J/V**2", "(50)",
         "weight of d_tilde^2 in W: p / (c1 c2), the unit-consistent form of (50) (audit estimates of c1, c2)"),
        *safety_constants(),
    )
