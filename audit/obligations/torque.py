"""The torque layer (T1)-(T5) as generated: the clutch-torque observer against the input shaft's momentum (D1),
mu from the torque ratio against the ratio derived from (10), and the touch-point gain and the target angle
against the clutch torque on the plate's slow manifold (6), (9), (10).
"""

from __future__ import annotations

import sympy as sp

from seca.audit import independent
from seca.audit.obligations.base import AuditContext, Verdict, identity, is_zero
from seca.derivation import symbols as s


def _outputs(ctx: AuditContext) -> dict[str, sp.Expr]:
    """Every local of the generated torque step, by name (route A)."""
    return {name: expression for stage in ctx.premises.torque_stages for name, expression in stage.outputs}


def _constant(ctx: AuditContext, name: str) -> sp.Expr:
    return dict((k[0], k[1]) for k in ctx.premises.torque_constants)[name]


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
