"""The torque layer (T1)-(T7) as generated: the clutch-torque observer against the input shaft's momentum (D1),
mu from the torque ratio against the ratio derived from (10), the touch-point gain and the target angle against
the clutch torque on the plate's slow manifold (6), (9), (10), and the fits' regressions against a motor of the
model ((1a), (1b), (2), (10)).
"""

from __future__ import annotations

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict, identity, is_zero
from seca.derivation import symbols as s


def _outputs(ctx: AuditContext) -> dict[str, sp.Expr]:
    """Every local of the generated torque step, by name (route A)."""
    return {name: expression for stage in ctx.premises.torque_stages for name, expression in stage.outputs}


def _printed(ctx: AuditContext) -> dict[str, sp.Expr]:
    """The torque layer's derived constants as the premises print them, by name."""
    return {k[0]: k[1] for k in ctx.premises.torque_constants}


def _constant(ctx: AuditContext, name: str) -> sp.Expr:
    return _printed(ctx)[name]


def _state(name: str) -> sp.Symbol:
    return sp.Symbol(f"state_{name}", real=True)


def check_torque_observer(ctx: AuditContext) -> Verdict:
    """(T1): with the source and clutch torques held over a sample, the generated raw torque of the input shaft's
    balance is T_c exactly (w_in(T_s) by dsolve of (D1), route B), and the generated low-pass keeps it as its
    fixed point; its coefficient is the ZOH 1 - exp(-T_s / tau_torque) (the matrix exponential, route B)."""
    out = _outputs(ctx)
    inertia, source, clutch, start = (sp.Symbol(n, real=True) for n in ("J_in", "T_src", "T_c", "w_0"))
    held = {sp.Symbol("T_src", real=True): source, _state("T_src_prev"): source, _state("input_inertia"): inertia,
            _state("omega_in_prev"): start, sp.Symbol("omega_in", real=True): independent.input_speed_after_a_sample()}
    raw = identity("T_c_raw = T_c under (D1)", out["T_c_raw"].subs(held) - clutch, out["T_c_raw"])
    fixed = is_zero(out["T_c_hat_new"].subs(_state("T_c_hat"), sp.Symbol("T_c_raw", real=True))
                    - sp.Symbol("T_c_raw", real=True))
    printed = ctx.number(_constant(ctx, "a_torque"))
    _, gain = independent.zoh_by_matrix_exponential(ctx.values["tau_torque"], ctx.values["T_s"])
    zoh = abs(printed - gain) <= 1e-12 * abs(gain)
    return Verdict(raw.passed and fixed and zoh, f"{raw.detail}; fixed point {'kept' if fixed else 'moved'}; "
                   f"a_torque {printed:.15g} against the matrix exponential's {gain:.15g}", raw.derivation)


def check_torque_ratio(ctx: AuditContext) -> Verdict:
    """(T2)-(T3): the generated mu of the fitted ratio (route A, the stage ``mu_ratio`` with a = a(mu_0) times the
    scaled fit) inverts the ratio T_a / N_g over T_c derived from (10) on the slow manifold (route B), and that
    ratio is free of theta_m (of F_n) and of k_p (of the disk pack)."""
    out = _outputs(ctx)
    ratio = independent.torque_ratio_from_layer()
    free = not ratio.has(s.theta_m) and not ratio.has(s.k_p)
    scaled = sp.Symbol("ratio_a_new", real=True)
    residual = out["mu_ratio"].subs(scaled, ratio / sp.Symbol("ratio_0", real=True)) - s.mu
    inverse = identity("mu_T(a(mu)) = mu", residual, sp.Eq(sp.Symbol(r"\mu_T"), out["mu_ratio"]))
    return Verdict(inverse.passed and free, f"{inverse.detail}; the ratio {ratio} is "
                   f"{'free of' if free else 'NOT free of'} theta_m and k_p", inverse.derivation)


def check_torque_target(ctx: AuditContext) -> Verdict:
    """(T4)-(T5): with mu_T = mu and no touch correction the generated target angle gives T_c = T_d on the slow
    manifold of (10) (theta_m from the contact point, the contact at N_g gap / beta where the gear carries nothing),
    and the generated touch step is T_s touch_rate (T_d - T_c_hat) / (dT_c / dtheta_m) with that derivative
    from (10) (route B) once in contact, touch_search times it before."""
    out = _outputs(ctx)
    requested = sp.Symbol("T_d", positive=True)
    target = out["theta_target"].subs({sp.Symbol("mu_T", real=True): s.mu, sp.Symbol("touch_new", real=True): 0,
                                       sp.Symbol("T_asked", real=True): requested})
    torque_b = independent.clutch_torque_on_layer()
    contact = s.N_g * s.gap / s.beta
    held = identity("T_c(theta_target) = T_d", torque_b.subs(s.theta_m, target - contact) - requested, target)
    common = {sp.Symbol("touch_max", real=True): sp.oo, _state("touch"): 0, sp.Symbol("slipping", real=True): 1,
              sp.Symbol("mu_T", real=True): s.mu, sp.Symbol("T_d", real=True): requested}
    step = out["touch_new"].subs({**common, sp.Symbol("contact_new", real=True): 1})
    searching = out["touch_new"].subs({**common, sp.Symbol("contact_new", real=True): 0})
    expected = s.T_s * sp.Symbol("touch_rate", real=True) * (requested - sp.Symbol("T_c_hat_new", real=True)) \
        / sp.diff(torque_b, s.theta_m)
    gain = identity("touch step", sp.simplify(step) - expected, step)
    search = identity("touch step before contact", sp.simplify(searching - sp.Symbol("touch_search", real=True)
                                                               * expected), searching)
    asked, asked_detail = _asked_torque(out["T_asked"], ctx)
    return Verdict(held.passed and gain.passed and search.passed and asked,
                   f"{held.detail}; {gain.detail}; {search.detail}; {asked_detail}", held.derivation)


def _asked_torque(asked: sp.Expr, ctx: AuditContext) -> tuple[bool, str]:
    """(T5)'s torque asked for, at sample points: T_d while the pack slips (10 slip_min), max(T_d, lockup_margin
    |T_c|) once it is locked (no slip, in ENGAGE), T_d before ENGAGE (route B: the capacity a locked pack must keep
    above the torque it carries, typed here)."""
    margin, slip_min = ctx.values["lockup_margin"], ctx.values["slip_min"]
    names = {name: sp.Symbol(name, real=True) for name in ("omega_in", "omega_c", "engage", "T_d", "T_c_hat_new")}
    worst = 0.0
    for T_d, T_c in ((20.0, 50.0), (80.0, 50.0), (30.0, -40.0), (0.0, 10.0)):
        for slip, engage, expected in ((10 * slip_min, 1, T_d), (0.0, 1, max(T_d, margin * abs(T_c))),
                                       (0.0, 0, T_d)):
            value = float(asked.subs({names["omega_in"]: 150.0, names["omega_c"]: 150.0 - slip,
                                      names["engage"]: engage, names["T_d"]: T_d, names["T_c_hat_new"]: T_c,
                                      sp.Symbol("slip_min", real=True): slip_min,
                                      sp.Symbol("lockup_margin", real=True): margin}))
            worst = max(worst, abs(value - expected) / max(abs(expected), 1.0))
    ok = worst <= 1e-12
    return ok, f"torque asked for (locked: max(T_d, {margin:g} |T_c|), slipping: T_d) within {worst:.1e} (need 1e-12)"


def _at(ctx: AuditContext, expression: sp.Expr, extra: dict[str, float]) -> float:
    """The expression at ``extra`` (locals, state fields, inputs by name), the torque layer's derived constants as
    the premises print them and the hardware's values and gains, substituted as 30-digit floats."""
    printed = _printed(ctx)
    names = {str(symbol): symbol for symbol in expression.free_symbols}
    values = {name: extra[name] if name in extra else ctx.number(printed[name]) if name in printed
              else ctx.values[name] for name in names}
    return float(expression.xreplace({names[n]: sp.Float(value, 30) for n, value in values.items()}).evalf(30))


#: route B's friction: a Coulomb level of 3 torque_scale, 20 % higher closing than opening (2)
COULOMB_SCALES, HYSTERESIS = 3.0, 0.2


def _model_motor_torque(ctx: AuditContext, closing: bool, clutch: float, mu: float) -> float:
    """Route B's motor torque (:func:`independent.moving_motor_torque`) on this hardware with route B's friction."""
    coulomb = COULOMB_SCALES * ctx.number(_constant(ctx, "torque_scale"))
    values = {"T_c": clutch, "c": coulomb, "h": HYSTERESIS}
    return ctx.number(independent.moving_motor_torque(closing).subs(
        {sp.Symbol(n, real=True): value for n, value in values.items()} | {s.mu: mu}))


def _ratio_residual(ctx: AuditContext, innovation: sp.Expr, mu: float, clutch: float, closing: bool) -> float:
    """(T3)'s innovation on a motor of the model (route B, :func:`independent.moving_motor_torque`: the reaction
    through the gear of (1b), (2)'s Coulomb levels c (1 +- h)) with (T7)'s offset d = h c and the fit at the truth,
    a = a(mu), b = a (1 / eta_f - eta_b) / 2, c; over the motor torque."""
    scale, reference = (ctx.number(_constant(ctx, name)) for name in ("torque_scale", "ratio_0"))
    coulomb = COULOMB_SCALES * scale
    ratio = ctx.number(independent.torque_ratio_from_layer().subs(s.mu, mu))
    motor = _model_motor_torque(ctx, closing, clutch, mu)
    gear = 1 / ctx.values["eta_forward"] - ctx.values["eta_back"]
    truth = {"state_ratio_a": ratio / reference, "state_ratio_b": ratio * gear / 2 / reference,
             "state_ratio_c": coulomb / scale, "friction_d_new": HYSTERESIS * coulomb / scale,
             "tau_m_f_new": motor, "s_f_new": 1.0 if closing else -1.0, "T_c_hat_new": clutch}
    return _at(ctx, innovation, truth) * scale / abs(motor)


def _no_load_residual(ctx: AuditContext, innovation: sp.Expr, closing: bool) -> float:
    """(T7)'s innovation at no load (T_c = 0 in route B's motor torque: (2)'s Coulomb level of the direction of
    motion alone), the fit at c and d = h c; over the motor torque."""
    scale = ctx.number(_constant(ctx, "torque_scale"))
    coulomb = COULOMB_SCALES * scale
    motor = _model_motor_torque(ctx, closing, 0.0, 0.3)  # no clutch torque: mu does not enter
    truth = {"state_friction_c": coulomb / scale, "state_friction_d": HYSTERESIS * coulomb / scale,
             "tau_m_f_new": motor, "s_f_new": 1.0 if closing else -1.0}
    return _at(ctx, innovation, truth) * scale / abs(motor)


def _winding_residual(ctx: AuditContext, out: dict[str, sp.Expr], current: float, previous: float,
                      speed: float) -> float:
    """(T6)'s innovation on a winding that is not the file's (R = 1.3 R_m, k_e = 0.9 k_m, a 0.2 V bridge loss in
    the current's direction i / max(|i|, current_small)): the voltage of (1a) (route B,
    :func:`independent.armature_voltage`) with the current's derivative the backward difference over the sample,
    the fit at those values; over the voltage."""
    v = ctx.values
    small = ctx.number(_constant(ctx, "current_small"))
    loss = 0.2
    armature = independent.armature_voltage().subs({s.R_m: 1.3 * v["R_m"], s.k_m: 0.9 * v["k_m"]})
    voltage = ctx.number(armature.subs({sp.Symbol("i", real=True): current, sp.Symbol("omega", real=True): speed,
                                        sp.Symbol("di_dt", real=True): (current - previous) / v["T_s"]}))
    voltage += loss * current / max(abs(current), small)
    known = {"u_f_new": voltage, "i_f_new": current, "state_i_f": previous, "omega_f_new": speed}
    truth = {**known, "winding_y": _at(ctx, out["winding_y"], known), "state_winding_R": 1.3,
             "state_winding_k": 0.9, "state_winding_v": loss / v["V_max"]}
    return _at(ctx, out["winding_innovation"], truth) * v["V_max"] / abs(voltage)


def check_torque_regressions(ctx: AuditContext) -> Verdict:
    """(T3), (T6), (T7): each generated fit's innovation (route A) vanishes at the true parameters on a motor of
    the model (route B: the reaction of (10) through the gear of (1b), the Coulomb levels of (2), the armature
    (1a)), in both directions of motion, at three mu, two clutch torques and several currents; within 1e-12 of the
    motor torque or the voltage (the constants and the truth enter as doubles: about 1e-16 when the regression is
    exact, a wrong term is of order one). What it shows: the regressions are the model's; not that the fits
    converge (the not-proved list)."""
    out = _outputs(ctx)
    ratio = max(abs(_ratio_residual(ctx, out["rls_innovation"], mu, clutch, closing))
                for mu in (0.22, 0.3, 0.43) for clutch in (5.0, 50.0) for closing in (True, False))
    no_load = max(abs(_no_load_residual(ctx, out["friction_innovation"], closing)) for closing in (True, False))
    winding = max(abs(_winding_residual(ctx, out, current, previous, speed))
                  for current, previous in ((2.0, 1.9), (-3.0, -2.5), (1e-4, 0.0)) for speed in (40.0, -5.0))
    ok = max(ratio, no_load, winding) <= 1e-12
    return Verdict(ok, f"innovation at the truth: (T3) {ratio:.1e}, (T7) {no_load:.1e}, (T6) {winding:.1e} of the "
                   "motor torque or the voltage (need 1e-12)", "")
