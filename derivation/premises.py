"""The premises under audit: the derived relations that the generated code uses, gathered in one record.

Every obligation of :mod:`.obligations` checks a premise against the model (and, where it depends on numbers,
against the hardware). The default premises are the derivation's; a test replaces one (``dataclasses.replace``)
to break it — a wrong sign in the control law, a missing adaptation term — and sees its obligation fail.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from . import controller, engagement, friction_estimate, reduction
from . import symbols as s


@dataclass(frozen=True)
class Premises:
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
    error_system: sp.Expr = field(default_factory=controller.open_loop_error_system)
    control_law: sp.Expr = field(default_factory=controller.control_law)
    adaptation_rates: dict[str, sp.Expr] = field(default_factory=controller.adaptation_rates)
    saturation: sp.Expr = field(default_factory=lambda: controller.saturation(controller.z))
    dob_attribution: dict[str, sp.Expr] = field(default_factory=controller.dob_attribution_rates)
