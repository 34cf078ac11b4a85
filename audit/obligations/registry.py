"""The registry: every obligation in the order `seca audit` runs and reports it (its id, the paper's equations
from (1) to (57), its kind, title, status, and routes A and B with their callables), what the audit does not
prove with the evidence that exists instead (:data:`NOT_PROVED`), and :func:`run`.
"""

from __future__ import annotations

from collections.abc import Callable

from seca.audit import independent, singular_perturbation
from seca.audit.obligations.base import AuditContext, Obligation, Verdict
from seca.audit.obligations.composite import check_composite, composite_proofs
from seca.audit.obligations.estimators import (
    _mu_of_r_slope_and_pole,
    _required_dob_stage,
    _true_parameter_ranges,
    check_dob,
    check_dob_alignment,
    check_mu_hat_rate,
    check_mu_inverse,
    check_projection,
    check_projection_lemma,
    projection_lemma,
)
from seca.audit.obligations.generated_step import generated_law, generated_outputs, generated_rates
from seca.audit.obligations.model import (
    check_a1_limit,
    check_a2_limit,
    check_no_self_locking,
    check_reaction_stiffness,
    check_reduced_constants,
    check_static_relations,
    check_time_scales,
    check_trajectories,
    check_wedge_torque,
)
from seca.audit.obligations.theorem1 import (
    check_adaptation_identity,
    check_control_law,
    check_error_system,
    check_switching_gain,
    check_theorem1_inequality,
)
from seca.audit.obligations.theorem2 import (
    check_tau_q,
    check_theorem2_chain,
    check_theorem2_young,
    check_units_of_48,
    invariant_tau_q_star,
)
from seca.audit.obligations.torque import (
    check_torque_observer,
    check_torque_ratio,
    check_torque_regressions,
    check_torque_target,
)
from seca.audit.obligations.units import (
    _pint_value,
    _quantity,
    check_units_of_controller,
    check_units_of_discrete_step,
    check_units_of_exports,
)
from seca.audit.premises import Premises
from seca.audit.premises import _reduced_current as _reduced_current_premise
from seca.audit.proofs import prove
from seca.derivation import constants, discretization, friction_estimate, gains, law, reduction, time_scales, torque
from seca.derivation import controller as c
from seca.derivation import full_model as fm
from seca.errors import raise_if_interrupted


def _ob(id: str, equations: str, kind: str, title: str, check: Callable[[AuditContext], Verdict],
        routes: tuple[str, str], calls: tuple[tuple[Callable[..., object], ...], tuple[Callable[..., object], ...]],
        hardware: bool = False, status: str = "proved") -> Obligation:
    return Obligation(id, equations, kind, title, check, hardware, routes[0], routes[1], status, calls[0], calls[1])


_PREMISE = "the premise seca.derivation generates from"


OBLIGATIONS: tuple[Obligation, ...] = (
    _ob("model.wedge_torque", "(5), (7), (8), (10)", "identity", "wedge term of (5) is beta F_n", check_wedge_torque,
        (f"{_PREMISE}: beta F_n", "2 r_p F_p sin(alpha) with F_p = F_n / cos(alpha) (7), beta (8), written out"),
        ((fm.self_energizing_torque,), (independent.wedge_term_from_geometry,))),
    _ob("reduction.a1_limit", "(1a), (11)", "limit", "A1: L_m -> 0 gives (11)", check_a1_limit,
        ("the current (11) of the reduced model", "(1a) solved by dsolve, limit L_m -> 0+ at t > 0"),
        ((_reduced_current_premise,),
         (independent.a1_current_limit,))),
    _ob("reduction.a2_limit", "(10), (12), (14)", "limit", "A2: J_a -> 0 gives (12), (14)", check_a2_limit,
        ("xi (15b) and theta_a (14) of the derivation", "(10) of the full model: stiffness -d rhs/d theta_a, root"),
        ((reduction.xi, reduction.plate_angle), (independent.plate_layer,))),
    _ob("reduction.time_scales", "A1, A2", "numeric", "time-scale separation of the hardware", check_time_scales,
        ("the hardware's numbers and the generated tau_q", "pole rates R_m/L_m, q/J_bar, sqrt(k_a/J_a), margin"),
        ((), (time_scales.electrical_pole_rate, time_scales.mechanical_pole_rate, time_scales.plate_mode_rate)),
        hardware=True, status="evidenced"),
    _ob("reduction.trajectories", "(1)-(10), (18)", "numeric",
        "full and reduced trajectories converge as L_m, J_a -> 0", check_trajectories,
        ("the reduced model (18) with the generated J_bar, p, q", "the full model (1a), (1b), (3), (4) by CVODES"),
        ((reduction.reduced_model,), (singular_perturbation.full_trajectory,)), hardware=True, status="evidenced"),
    _ob("static.relations", "(13)-(16b)", "identity", "plate angle, normal force, Phi", check_static_relations,
        (f"{_PREMISE}: theta_a (14), Phi (16)", "(9) and (12) with (4) written out, as residuals"),
        ((reduction.plate_angle, reduction.normal_force_gain), (independent.static_residuals,))),
    _ob("static.reaction_stiffness", "(19d)", "identity", "r(mu) from the gear-train torque",
        check_reaction_stiffness, (f"{_PREMISE}: r(mu) (19d)", "T_a / N_g on the slow manifold of (10)"),
        ((reduction.reaction_stiffness,), (independent.reaction_stiffness_from_layer,))),
    _ob("reduced.constants", "(19a)-(19c)", "identity", "J_bar, p, q", check_reduced_constants,
        ("J_bar, p, q of the reduced model", "kinetic energy and the steady torque-speed line"),
        ((reduction.reduced_model,), (check_reduced_constants,))),
    _ob("static.no_self_locking", "(15b), P_mu", "numeric", "xi(mu) > 0 on [mu_min, mu_max]",
        check_no_self_locking, ("xi(mu) as generated, at mu_min and mu_max", "the condition xi > 0 (xi affine)"),
        ((reduction.xi,), ()), hardware=True),
    _ob("error.system", "(21)-(22)", "identity", "open-loop error system", check_error_system,
        ("the error system the law is solved from, with the generated domega_mr",
         "d/dt of the generated z along the reduced model (18)"),
        ((law.open_loop_error_system, generated_outputs),
         (independent.error_rate_by_differentiation, independent.reduced_acceleration))),
    _ob("control.closed_loop", "(23)-(27)", "identity", "closed loop under the generated law", check_control_law,
        ("u* of the generated control stage (composite DOB term, phi0_hat)",
         "dz/dt differentiated from the model with u = u*, compared with (27)"),
        ((generated_law, generated_outputs), (independent.error_rate_by_differentiation,))),
    _ob("theorem1.identity", "(34)-(36), (30), (32), (33)", "identity",
        "dV/dt under the generated laws: free of estimation errors (DOB gains 0), one composite term as generated",
        check_adaptation_identity,
        ("the generated u* and Euler rates, with the DOB gains 0 and as generated",
         "V (34) differentiated along the closed loop derived from the model"),
        ((generated_law, generated_rates), (independent.lyapunov_rate, independent.lyapunov_function))),
    _ob("theorem1.composite", "(34)-(37), (46)", "inequality",
        "Theorem 1 for the composite (z- and DOB-driven) adaptation as generated", check_composite,
        ("the generated u* and rates with the composite DOB terms and phi0_hat",
         "V (34) along the model, DOB quasi-static (H1), gains proportional (H2); z3 bounds"),
        ((generated_law, generated_rates), (independent.lyapunov_rate, independent.parameter_error_regression,
                                            composite_proofs)), hardware=True),
    _ob("theorem1.inequality", "(36)-(37)", "inequality", "dV/dt <= -K z^2 for |p d_h| <= M",
        check_theorem1_inequality, ("the generated sat(z) stage (29)", "z3: the bound for all reals, with the band"),
        ((generated_outputs,), (prove,))),
    _ob("theorem1.switching_gain", "(36)", "numeric", "M >= worst |p d_h| over the admissible set",
        check_switching_gain, ("M as generated (the gain of the step)",
                               "max |friction (2) - (17)| over speeds and break-away levels + lag of (1a)"),
        ((gains.gains,), (independent.worst_friction_residual, independent.armature_lag_torque)), hardware=True,
        status="evidenced"),
    _ob("adaptation.projection", "(30)-(31)", "numeric", "r_hat's bounds keep mu_hat in range, xi(mu_hat) > 0",
        check_projection, ("mu(r) as generated, r_min, r_max", "sign of dmu/dr at the bounds, pole of mu(r)"),
        ((friction_estimate.mu_from_reaction_stiffness,), (_mu_of_r_slope_and_pole,)), hardware=True),
    _ob("adaptation.projection_lemma", "(30), (32), (33)", "inequality",
        "the generated projection never increases V; true parameters inside the bounds", check_projection_lemma,
        ("Min(Max(x, lower), upper) of each generated update, the generated bounds",
         "z3: (P(x) - theta)^2 <= (x - theta)^2; true ranges from the friction values and (10)"),
        ((generated_outputs,), (projection_lemma, _true_parameter_ranges)), hardware=True),
    _ob("mu_hat.rate", "(39)-(44)", "identity", "mu_hat law by the chain rule", check_mu_hat_rate,
        (f"{_PREMISE}: d mu_hat/dt", "chain rule on r(mu) derived from (10)"),
        ((friction_estimate.mu_hat_rate,), (independent.reaction_stiffness_from_layer,))),
    _ob("mu_hat.inverse", "(25)", "identity", "mu_hat from r_hat inverts (25)", check_mu_inverse,
        (f"{_PREMISE}: mu(r_hat)", "r(mu) derived from (10), composed"),
        ((friction_estimate.mu_from_reaction_stiffness,), (independent.reaction_stiffness_from_layer,))),
    _ob("dob.filter", "(45)-(47)", "identity", "DOB: generated Q coefficient = matrix-exponential ZOH, Q(0) = 1",
        check_dob, ("a_q as printed and the generated Q stages x + a_q (v - x)",
                    "exp([[A, B], [0, 0]] T_s) of Q's realization; Q(s) = C (sI - A)^-1 B"),
        ((constants.controller_constants, generated_outputs),
         (independent.zoh_by_matrix_exponential, independent.q_transfer_function))),
    _ob("dob.sample_alignment", "(45)-(47)", "identity",
        "DOB: input and speed paths aligned at the sample level (ZOH, backward difference)", check_dob_alignment,
        ("the generated DOB stage and state commits", "the stage written out in the audit; J dv/dt by dsolve"),
        ((c.discrete_stages,), (_required_dob_stage, discretization.dob_alignment))),
    _ob("theorem2.young", "(53)-(56)", "inequality", "the bounds (55)-(56), c3 corrected", check_theorem2_young,
        ("c3, c4 as seca uses them", "z3: (51), (53), (54) bounded for all reals"), ((Premises,), (prove,))),
    _ob("theorem2.chain", "(56)-(57), (48)", "inequality", "negative definiteness under (48)", check_theorem2_chain,
        ("Young's weight as seca uses it", "z3: the quadratic bound for all reals"), ((Premises,), (prove,))),
    _ob("theorem2.units", "(48), (50)", "units", "K > 1/2 is not unit-invariant; tau_q* is", check_units_of_48,
        ("p, J_bar of the derivation", "pint on tau_q* derived by optimizing gamma"),
        ((reduction.reduced_model,), (invariant_tau_q_star, _quantity))),
    _ob("theorem2.tau_q", "(48)", "numeric", "tau_q < tau_q* with c2 from the friction model", check_tau_q,
        ("tau_q and gamma_w as generated", "tau_q* with c2 = |dT_f/domega| / p differentiated from (2)"),
        ((constants.controller_constants,), (independent.friction_speed_slope, invariant_tau_q_star)), hardware=True,
        status="evidenced"),
    _ob("torque.observer", "(T1), (D1)", "identity", "the clutch-torque observer against the input shaft's momentum",
        check_torque_observer, ("the generated observer stage and a_torque as printed",
                                "w_in(T_s) of J_in dw/dt = T_src - T_c by dsolve; the ZOH by the matrix exponential"),
        ((torque.torque_stages, torque.torque_constants),
         (independent.input_speed_after_a_sample, independent.zoh_by_matrix_exponential)), hardware=True),
    _ob("torque.ratio", "(T2), (T3), (6), (10)", "identity", "mu from the torque ratio, free of F_n and k_p",
        check_torque_ratio, ("the generated mu of the fitted ratio (stage mu_ratio)",
                             "T_a / N_g over mu R_c F_n on the slow manifold of (10), written out"),
        ((torque.torque_stages,), (independent.torque_ratio_from_layer,))),
    _ob("torque.target", "(T4), (T5), (6), (9), (10)", "identity",
        "the target angle holds T_d; the touch step divides by dT_c/dtheta_m", check_torque_target,
        ("the generated target and touch stages", "T_c on the slow manifold of (10) from the contact point"),
        ((torque.torque_stages,), (independent.clutch_torque_on_layer,))),
    _ob("torque.regressions", "(T3), (T6), (T7), (1a), (1b), (2), (10)", "identity",
        "each fit's regression is exact at the truth on a motor of the model", check_torque_regressions,
        ("the generated innovations of the ratio, winding and no-load fits",
         "the reaction of (10) through the gear of (1b), the Coulomb levels of (2), the armature (1a) solved for u"),
        ((torque.torque_stages,), (independent.moving_motor_torque, independent.armature_voltage)), hardware=True,
        status="evidenced"),
    _ob("units.exports", "(14)-(44)", "units", "generated relations are dimensionally consistent",
        check_units_of_exports, ("the derived relations", "pint on the hardware units"),
        ((reduction.xi, reduction.reaction_stiffness), (_quantity,))),
    _ob("units.controller", "(23)-(33), (46)", "units", "control law and adaptation laws are consistent",
        check_units_of_controller, ("the law, rates and DOB terms", "pint on the hardware units"),
        ((law.control_law, law.adaptation_rates, law.dob_attribution_rates), (_quantity,))),
    _ob("units.discrete_step", "(21)-(47)", "units",
        "the generated step: every local and every state field in its documented unit",
        check_units_of_discrete_step, ("the generated stages and the header's units", "pint, branch by branch"),
        ((c.discrete_stages,), (_pint_value,))),
)


#: what the audit does not prove, with the evidence that exists instead
NOT_PROVED: tuple[tuple[str, str], ...] = (
    ("mode switching (APPROACH, SLIP-READY, ENGAGE) and the adaptation gates",
     "V is not shown to decrease across a mode change; evidence: the simulator's Lyapunov monitor "
     "(seca.simulation.monitor) on the scenarios"),
    ("phi0_hat gating (adapted in SLIP-READY only) and the freeze while the voltage saturates",
     "theorem1.composite holds with every gate open; frozen estimates keep V's parameter part constant, but the "
     "switching itself is not proved; evidence: the Lyapunov monitor"),
    ("the discrete-time step (forward Euler at T_s, the ZOH DOB, the backward-difference speed)",
     "the continuous-time proofs apply to the sampled loop only as T_s -> 0; evidence: the simulator's "
     "Lyapunov monitor and the closed-loop tests"),
    ("H1: the DOB at its quasi-static value (Q = 1 in the band, Q-filtered regressors equal to the regressors)",
     "a hypothesis of theorem1.composite; evidence: the simulator (the DOB's estimate against the truth)"),
    ("the friction inside the stick band |omega| < omega_eps and the voltage clamp of u and d_hat",
     "outside the admissible set of theorem1.switching_gain; evidence: the simulator"),
    ("the safety layer: the reference limits, the voltage-rate limit, the stroke cut-off and the opening safe state",
     "the proofs take the reference inside its limits and u = u_star; a limited, rate-limited or safe-state sample is "
     "outside them; evidence: the fault-injection tests (tests/test_safety.py) and the simulator"),
)


NOT_PROVED += (
    ("the winding's fit (T6): that R and k_e converge on an engagement's motion",
     "(1a) holds exactly through the shared low-pass; k_e is identifiable only where the back-EMF stands above the "
     "dead-time loss that moves with the same direction (a motor at tens of rad/s); evidence: tests/codegen/"
     "test_torque_layer.py (60 rad/s: R, k_e within 1 %; 2 rad/s: k_e held near its prior) and the sweep"),
    ("the torque layer's fit (T3) under its gates: that a converges, and to what, on a real gear",
     "the gates (slip, motion, T_c > 0) and the prior make it well posed when the motor moves both ways while T_c "
     "varies; a gear whose asymmetry differs from the file's efficiencies biases a by the difference; evidence: "
     "tests/codegen/test_torque_layer.py (the file's gear, a symmetric 10 % one, a worn kiss point) and the "
     "engagement runs on the driveline"),
    ("the no-load friction fit (T7): that d converges, and that the pack is open before ENGAGE",
     "its regression is (2)'s (torque.regressions); d is identifiable only when the motor moves both ways before "
     "ENGAGE (SLIP-READY's dither), and the fit takes the clutch torque for 0 there; evidence: tests/codegen/"
     "test_torque_layer.py (0.03 N m +- 20 %: d within 5 %, mu_T within 1 %) and the engagement runs"),
    ("the touch-point loop (T4) with the position loop and the reference filter inside it",
     "no stability proof of the cascade; evidence: the engagement runs (it rings at 6.25 1/s, hence the default "
     "1 / (20 tau_torque), a gain margin of 2) and the touch test on a progressive pack"),
)


def run(ctx: AuditContext, only_hardware: bool = False) -> list[tuple[Obligation, Verdict]]:
    results = []
    for obligation in OBLIGATIONS:
        if only_hardware and not obligation.hardware:
            continue
        try:
            verdict = obligation.check(ctx)
        except Exception as exc:  # a check that crashes has failed, with the reason
            raise_if_interrupted()  # unless the crash was a Ctrl-C inside a library (CasADi's integrators)
            verdict = Verdict(False, f"check raised {type(exc).__name__}: {exc}")
        results.append((obligation, verdict))
    return results
