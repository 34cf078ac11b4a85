"""The premises under audit: the derived relations that the generated code uses, gathered in one record.

Every obligation of :mod:`.obligations` checks a premise against the model (and, where it depends on numbers,
against the hardware). The default premises are the derivation's; a test replaces one (``dataclasses.replace``)
to break it — a wrong sign in the control law, a missing adaptation term — and sees its obligation fail.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from seca.derivation import constants, controller, engagement, friction_estimate, law, reduction, torque
from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation.cache import derived

NORMAL_FORCE = sp.Symbol("F_n", positive=True)


@derived
def _reduced_current() -> sp.Expr:
    """(11): the current of (1a) with L_m = 0."""
    return sp.solve(fm.full_model().motor_electrical.subs(s.L_m, 0), fm.i_m)[0]


@dataclass(frozen=True)
class Premises:
    wedge_term: sp.Expr = field(default_factory=lambda: fm.self_energizing_torque(NORMAL_FORCE))
    reduced_current: sp.Expr = field(default_factory=_reduced_current)
    xi: sp.Expr = field(default_factory=lambda: reduction.xi(s.mu))
    plate_angle: sp.Expr = field(default_factory=lambda: reduction.plate_angle(s.mu, s.theta_m))
    normal_force_gain: sp.Expr = field(default_factory=lambda: reduction.normal_force_gain(s.mu))
    reaction_stiffness: sp.Expr = field(default_factory=lambda: reduction.reaction_stiffness(s.mu))
    J_bar: sp.Expr = field(default_factory=lambda: reduction.reduced_model().J_bar)
    p: sp.Expr = field(default_factory=lambda: reduction.reduced_model().p)
    q: sp.Expr = field(default_factory=lambda: reduction.reduced_model().q)
    mu_from_r: sp.Expr = field(default_factory=friction_estimate.mu_from_reaction_stiffness)
    mu_hat_rate: sp.Expr = field(default_factory=friction_estimate.mu_hat_rate)
    motor_angle_for_force: sp.Expr = field(default_factory=engagement.motor_angle_for_force)
    error_system: sp.Expr = field(default_factory=law.open_loop_error_system)
    control_law: sp.Expr = field(default_factory=law.control_law)
    adaptation_rates: dict[str, sp.Expr] = field(default_factory=law.adaptation_rates)
    saturation: sp.Expr = field(default_factory=lambda: law.saturation(law.z))
    dob_attribution: dict[str, sp.Expr] = field(default_factory=law.dob_attribution_rates)
    #: the derived constants of the step as generated: (name, expression, unit, equations, description)
    controller_constants: tuple = field(default_factory=constants.controller_constants)
    #: the Q-filter's coefficient a_q as codegen prints it (the constant of controller_constants)
    q_filter_coefficient: sp.Expr = field(default_factory=lambda: dict(
        (k[0], k[1]) for k in constants.controller_constants())["a_q"])
    #: the discrete step as generated, and the unit and meaning of each state field
    discrete_stages: tuple = field(default_factory=controller.discrete_stages)
    state_descriptions: dict[str, tuple[str, str]] = field(default_factory=lambda: dict(
        controller.STATE_DESCRIPTIONS))
    #: state field <- local at the end of a good sample, as generated
    state_commit: tuple[tuple[str, str], ...] = controller.STATE_COMMIT
    #: the speed estimate and the DOB stage of the discrete step as generated: local name -> expression
    dob_stage: dict[str, sp.Expr] = field(default_factory=lambda: {
        name: expression for stage in controller.discrete_stages() if stage.name in ("regressors", "dob")
        for name, expression in stage.outputs})
    #: the torque layer (T1)-(T7) as generated: its stages, and its derived constants
    torque_stages: tuple = field(default_factory=torque.torque_stages)
    torque_constants: tuple = field(default_factory=torque.torque_constants)
    #: c3, c4 of (55) in c1, c2, p (symbols of :func:`seca.audit.obligations.theorem2.theorem2_symbols`)
    c3: sp.Expr = field(default_factory=lambda: sp.Symbol("c1", real=True) * sp.Symbol("c2", real=True)
                        + sp.Symbol("p", real=True))
    c4: sp.Expr = field(default_factory=lambda: sp.Symbol("c2", real=True) * sp.Symbol("p", real=True))
    #: the weight a of Young's split c3 |z||d| <= (a/2) z^2 + (c3^2 / (2 a)) d^2 that (56) uses (the paper: 1)
    young_weight: sp.Expr = field(default_factory=lambda: sp.Integer(1))
