"""The torque layer: what turns a requested clutch torque into the motor angle the ASMC-DOB step tracks, from
the signals a production transmission controller has (seca's extension of the paper, equations T1-T5).

The paper's engagement law follows a desired normal force through Phi(mu_hat) (16); mu_hat comes from the
motor-side reaction stiffness r = Phi(mu) xi(mu) / N_g (19d), one stiffness for two unknowns (mu and the disk
pack / kiss point), so a kiss-point wear moves mu_hat instead of the force. The layer separates them:

- (T1) clutch-torque observer from the input shaft's dynamics (driveline equation D1, J_in dw_in/dt = T_src - T_c):
  T_c = T_src - J_in dw_in/dt, the torque balance over the last sample (the mean source torque of its two end
  samples, the speed's backward difference) through the ZOH low-pass of ``tau_torque``;
- (T2) the torque ratio: in the quasi-static slip phase the plate balance (12) gives T_a = xi(mu) F_n and (6)
  T_c = mu R_c F_n, so the motor-side reaction T_a / N_g over the clutch torque is
  a(mu) = xi(mu) / (N_g mu R_c), **free of F_n**: of k_p, the disk pack's curve and the kiss point;
- (T3) the ratio from the measured current: k_t i_m - d = a T_c (1 + g |s|) + b T_c s + c s (s the direction of
  the motor's motion; d the friction offset of (T7); g = (1 / eta_f + eta_b - 2) / 2 the asymmetry of the gear's
  load-dependent friction between driving (1 / eta_f - 1) and being driven back (1 - eta_b), from the hardware
  file's efficiencies, which b alone, symmetric, would leave in a; b: the rest of it, c: the Coulomb friction), a
  recursive least-squares fit with
  forgetting over the samples where the pack slips and the motor moves; mu_T = mu(a), the inverse of (T2), moved
  by at most mu_T_step per sample and kept in [mu_min, mu_max];
- (T4) the touch-point correction: an integral of the clutch-torque error, scaled by the local torque gain
  mu R_c Phi(mu) (16), that shifts the motor angle by what the kiss point and the pack curve have moved; touch_search
  times faster until the pack first carries a quarter of the request in an ENGAGE (a gap to close, no torque yet);
- (T7) the friction offset at no load: before ENGAGE and short of the kiss point (the pack open, T_c = 0,
  SLIP-READY's dither moving the motor both ways) k_t i_m = c_0 s + d, the +/- Coulomb levels of (2) c_0 (1 + h)
  and -c_0 (1 - h) with their mean d = h c_0, a constant torque in either direction of motion: in (T3), where the
  motor moves both ways while T_c varies, d would trade off against a; held from ENGAGE on;
- (T5) the target: the motor angle of the force T_d / (mu_T R_c) through (4), (9), (12) with the free stroke
  (:mod:`.engagement`), plus the correction of (T4); once the pack is locked (slip within slip_min / 10) the
  torque asked for is at least lockup_margin |T_c| (the capacity kept above the torque the locked pack carries).

Identifiability (docs/controller.md, "The torque layer"): (T1) needs the input inertia J_in and the source torque
estimate; (T7) needs the motor to move both ways before ENGAGE (moving one way it stays near its prior 0); (T3)
needs slip (|w_in - w_c| > slip_min, positive: the wedge self-energizes in positive slip only), motion of the motor
(|omega_f| > omega_motion) in both directions (the regressors T_c and T_c s, s are independent only then) and a
varying T_c; (T4) needs slip and a request T_d > 0. While the pack is locked every
estimate is held.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import engagement, reduction
from . import full_model as fm
from . import symbols as s
from .cache import derived
from .discretization import zoh_coefficient
from .gains import gain_symbol

#: the inputs of the torque step, each a sample at t_k: symbol name -> (unit, meaning)
TORQUE_INPUTS: dict[str, tuple[str, str]] = {
    "theta_m": ("rad", "measured motor angle, from the open position (the position step's input)"),
    "omega_in": ("rad/s", "input-shaft speed (engine or rig drive side of the clutch)"),
    "omega_c": ("rad/s", "clutch output-shaft speed (transmission input shaft)"),
    "T_src": ("N*m", "the input side's torque estimate: the engine's torque or the rig drive's"),
    "i_m": ("A", "measured motor current"),
    "u_m": ("V", "the voltage the position step returned at the last sample (its command to the bridge)"),
    "T_d": ("N*m", "requested clutch torque"),
}


def torque_state(name: str) -> sp.Symbol:
    """A field of the torque layer's state (``c->name`` in C, ``st.name`` in NumPy), value before this sample."""
    return s.real(f"state_{name}")


#: the torque layer's state: field -> (unit, what it holds)
TORQUE_STATE: dict[str, tuple[str, str]] = {
    "input_inertia": ("kg*m**2", "J_in of (T1): the input side's inertia, set at init (a vehicle calibration)"),
    "theta_prev": ("rad", "motor angle of the last sample"),
    "omega_in_prev": ("rad/s", "input-shaft speed of the last sample"),
    "T_src_prev": ("N*m", "source torque estimate of the last sample"),
    "T_c_hat": ("N*m", "clutch torque estimate (T1)"),
    "s_f": ("1", "direction of the motor's motion, omega_f / max(|omega_f|, omega_motion) (T3)"),
    "omega_f": ("rad/s", "motor speed (backward difference) through the (T1) low-pass (T3)"),
    "ratio_a": ("1", "a of (T3) over a(mu_0): the motor-side reaction torque per clutch torque"),
    "ratio_b": ("1", "b of (T3) over a(mu_0): the gear's load-dependent friction per clutch torque"),
    "ratio_c": ("1", "c of (T3) over torque_scale: the Coulomb friction torque on the motor shaft"),
    "friction_c": ("1", "c_0 of (T7) over torque_scale: the Coulomb friction torque at no load"),
    "friction_d": ("1", "d of (T7) over torque_scale: the mean of the +/- Coulomb levels of (2)"),
    "F_cc": ("1", "covariance of the scaled (c_0, d) of the (T7) fit"),
    "F_cd": ("1", "covariance of the (T7) fit"),
    "F_dd": ("1", "covariance of the (T7) fit"),
    "i_f": ("A", "motor current through the (T1) low-pass (T6)"),
    "u_f": ("V", "the commanded voltage through the (T1) low-pass (T6)"),
    "winding_R": ("1", "R of (T6) over the file's R_m: the winding's resistance (its temperature)"),
    "winding_k": ("1", "k_e of (T6) over the file's k_m: the back-EMF and torque constant (k_t = k_e in SI)"),
    "winding_v": ("1", "v of (T6) over V_max: the bridge's voltage loss (dead time) in the current's direction"),
    "Q_RR": ("1", "covariance of the scaled (R, k_e, v) of the (T6) fit"),
    "Q_Rk": ("1", "covariance of the (T6) fit"),
    "Q_Rv": ("1", "covariance of the (T6) fit"),
    "Q_kk": ("1", "covariance of the (T6) fit"),
    "Q_kv": ("1", "covariance of the (T6) fit"),
    "Q_vv": ("1", "covariance of the (T6) fit"),
    "P_aa": ("1", "covariance of the scaled (a, b, c) of the (T3) fit"),
    "P_ab": ("1", "covariance of the (T3) fit"),
    "P_ac": ("1", "covariance of the (T3) fit"),
    "P_bb": ("1", "covariance of the (T3) fit"),
    "P_bc": ("1", "covariance of the (T3) fit"),
    "P_cc": ("1", "covariance of the (T3) fit"),
    "mu_hat": ("1", "mu_T = mu(a) of (T2)-(T3): the friction coefficient from the torque ratio"),
    "touch": ("rad", "touch-point correction of (T4), motor angle"),
    "contact": ("1", "1 once the pack has carried a quarter of the request in this ENGAGE (T4)"),
    "target": ("rad", "the last target angle (T5), from the open position"),
}
TORQUE_STATE_FIELDS = tuple(TORQUE_STATE)


@dataclass(frozen=True)
class Fit:
    """A recursive least-squares fit of n parameters: their state fields, the upper triangle of their covariance
    (row by row, n (n + 1) / 2 fields), the initial variances (the diagonal's fields -> their derived constants)
    and the prefix of the step's locals."""

    parameters: tuple[str, ...]
    covariance: tuple[str, ...]
    initial: dict[str, str]
    prefix: str

    def entries(self) -> dict[str, tuple[int, int]]:
        """Each covariance field -> its (row, column) in the upper triangle."""
        n = len(self.parameters)
        places = [(i, j) for i in range(n) for j in range(i, n)]
        if len(places) != len(self.covariance):
            raise AssertionError(f"{self.prefix}: {len(self.covariance)} covariance fields for {n} parameters")
        return dict(zip(self.covariance, places, strict=True))


#: (T3): the torque ratio's fit; (T6): the winding's; (T7): the friction's at no load
RATIO_FIT = Fit(("ratio_a", "ratio_b", "ratio_c"), ("P_aa", "P_ab", "P_ac", "P_bb", "P_bc", "P_cc"),
                {"P_aa": "P_a_0", "P_bb": "P_b_0", "P_cc": "P_c_0"}, "rls")
WINDING_FIT = Fit(("winding_R", "winding_k", "winding_v"), ("Q_RR", "Q_Rk", "Q_Rv", "Q_kk", "Q_kv", "Q_vv"),
                  {"Q_RR": "Q_R_0", "Q_kk": "Q_k_0", "Q_vv": "Q_v_0"}, "winding")
FRICTION_FIT = Fit(("friction_c", "friction_d"), ("F_cc", "F_cd", "F_dd"), {"F_cc": "P_c_0", "F_dd": "F_d_0"},
                   "friction")
FITS = (RATIO_FIT, WINDING_FIT, FRICTION_FIT)

#: torque state field <- the local of :func:`torque_stages` (or input) it takes at the end of a finite sample
TORQUE_COMMIT: tuple[tuple[str, str], ...] = (
    ("theta_prev", "theta_m"), ("omega_in_prev", "omega_in"), ("T_src_prev", "T_src"),
    ("T_c_hat", "T_c_hat_new"), ("s_f", "s_f_new"), ("omega_f", "omega_f_new"), ("i_f", "i_f_new"),
    ("u_f", "u_f_new"),
    *((name, f"{name}_new") for fit in FITS for name in (*fit.parameters, *fit.covariance)),
    ("mu_hat", "mu_T"), ("touch", "touch_new"), ("contact", "contact_new"), ("target", "theta_target"),
)


@dataclass(frozen=True)
class TorqueStage:
    """A block of the torque step: local outputs in order, each a sympy expression of earlier values."""

    name: str
    equations: str
    outputs: tuple[tuple[str, sp.Expr], ...]
    description: str


@derived
def torque_ratio() -> sp.Expr:
    """a(mu) of (T2): the motor-side reaction torque T_a / N_g over the clutch torque T_c, from (12) and (6).

    Solves the quasi-static plate balance (12) for T_a, divides by N_g (the gear of (1b)) and by T_c of (6);
    raises if F_n does not cancel (then the ratio would depend on the disk pack, which is its whole point).
    """
    T_a = sp.Symbol("T_a", real=True)
    balance = reduction.torque_balance(s.mu)
    (transmission,) = sp.solve(sp.Eq(balance.lhs, balance.rhs), T_a)
    ratio = sp.cancel(transmission / s.N_g / fm.clutch_torque(s.mu, s.F_n))
    if ratio.has(s.F_n):
        raise AssertionError(f"the torque ratio depends on the normal force: {ratio}")
    return sp.factor(ratio)


@derived
def mu_from_ratio() -> sp.Expr:
    """mu(a), the inverse of (T2): the friction coefficient whose torque ratio is a (one root, a > 0)."""
    a = s.real("a")
    roots = sp.solve(sp.Eq(torque_ratio(), a), s.mu)
    if len(roots) != 1:
        raise AssertionError(f"the torque ratio a(mu) has no unique inverse: {roots}")
    return sp.factor(roots[0])


@derived
def torque_constants() -> tuple[tuple[str, sp.Expr, str, str, str], ...]:
    """The derived fields of the torque layer: (name, expression, unit, equations, description).

    The fit of (T3) runs on scaled quantities so that its covariance is of order one on any hardware: the ratios
    over a(mu_0), the torques over ``torque_scale``, 1 % of the motor's stall torque p V_max (19b)."""
    tau_torque, memory = gain_symbol("tau_torque"), gain_symbol("mu_memory")
    ratio = torque_ratio()
    scale = s.real("torque_scale")
    coulomb = s.T_static_m + s.T_coulomb_a / s.N_g
    return (
        ("a_torque", zoh_coefficient(tau_torque), "1", "(T1)", "ZOH coefficient of the clutch-torque observer"),
        ("forgetting", sp.exp(-s.T_s / memory), "1", "(T3)",
         "forgetting factor of the torque-ratio fit: exp(-T_s / mu_memory)"),
        ("ratio_0", ratio.subs(s.mu, s.mu_0), "1/rad", "(T2)", "a(mu_0): the fit's unit of a and b"),
        ("torque_scale", s.k_t * s.V_max / (100 * s.R_m), "N*m", "(T3)",
         "the fit's unit of torque: 1 % of the stall torque p V_max"),
        ("P_a_0", (ratio.subs(s.mu, s.mu_min) / ratio.subs(s.mu, s.mu_0))**2, "1", "(T3)",
         "initial P of a / a(mu_0): (a(mu_min) / a(mu_0))^2, the whole admissible range"),
        ("P_b_0", (ratio.subs(s.mu, s.mu_min) / ratio.subs(s.mu, s.mu_0))**2 / 25, "1", "(T3)",
         "initial P of b / a(mu_0): a fifth of a's spread (a gear's load-dependent loss 1 / eta - 1 is at most "
         "20 %), squared"),
        ("P_c_0", 1 + (2 * coulomb / scale)**2, "1", "(T3)",
         "initial P of c / torque_scale: 1 + (2 (T_static_m + T_coulomb_a / N_g) / torque_scale)^2"),
        ("F_d_0", (coulomb / (2 * scale))**2, "1", "(T7)",
         "initial P of d / torque_scale: ((T_static_m + T_coulomb_a / N_g) / 2 / torque_scale)^2, d up to half "
         "the lumped static friction at one sigma; a sixteenth of c_0's, so that a motion one way only leaves d "
         "near 0"),
        ("gear_asymmetry", (1 / s.eta_forward + s.eta_back - 2) / 2, "1", "(1b), (T3)",
         "g of (T3): half the difference of the gear's load-dependent loss driving (1 / eta_f - 1) and driven "
         "back (1 - eta_b); the reaction T_a / N_g costs the motor (1 + g + b s) T_a / N_g moving in direction s"),
        ("omega_motion", 4 * s.encoder_resolution / tau_torque, "rad/s", "(T3)",
         "the motor moves (the fit runs) above this filtered speed: four encoder counts per observer time constant "
         "(the filtered speed of a motor at rest is 0: its count does not change)"),
        ("mu_T_step", s.T_s * (s.mu_max - s.mu_min) / memory, "1", "(T3)",
         "largest change of mu_T per sample: the admissible range over the fit's memory (the fit's transient, "
         "before the motor has moved both ways, does not reach the target)"),
        ("Q_R_0", sp.Rational(1, 4), "1", "(T6)",
         "initial variance of R / R_m: (1/2)^2, a copper winding from -40 to 180 deg C (0.39 %/K)"),
        ("Q_k_0", sp.Rational(1, 25), "1", "(T6)", "initial variance of k_e / k_m: (1/5)^2, a magnet's tolerance"),
        ("Q_v_0", sp.Rational(1, 100), "1", "(T6)",
         "initial variance of v / V_max: (1/10)^2, a bridge's dead-time loss"),
        ("current_small", s.V_max / (100 * s.R_m), "A", "(T6)",
         "the current's direction is i_f / max(|i_f|, current_small): 1 % of the stall current V_max / R_m"),
        ("touch_max", s.N_g * s.gap / (2 * s.beta), "rad", "(T4)",
         "largest touch-point correction: half the free stroke, as a motor angle"),
    )


def _rls(fit: Fit, phi: tuple[sp.Expr, ...], y: sp.Expr, gate: sp.Expr) -> tuple[tuple[str, sp.Expr], ...]:
    """One step of recursive least squares with forgetting lambda on y = phi^T theta (``fit``'s parameters),
    applied where gate = 1: K = P phi / (lambda + phi^T P phi), theta += K (y - phi^T theta), P = (P - K phi^T P)
    / lambda, then P scaled so that no diagonal entry exceeds its initial value (no wind-up of P in a direction the
    data do not excite; a scalar scaling keeps P positive definite and is free of the entries' units)."""
    lam = s.real("forgetting")
    theta = sp.Matrix([torque_state(n) for n in fit.parameters])
    indices = fit.entries()
    P = sp.zeros(len(fit.parameters))
    for name, (row, column) in indices.items():
        P[row, column] = P[column, row] = torque_state(name)
    regressor = sp.Matrix(phi)
    innovation, denominator = s.real(f"{fit.prefix}_innovation"), s.real(f"{fit.prefix}_denominator")
    gain = P * regressor / denominator
    updated = (P - gain * regressor.T * P) / lam
    outputs: list[tuple[str, sp.Expr]] = [
        (str(innovation), y - (regressor.T * theta)[0]),
        (str(denominator), lam + (regressor.T * P * regressor)[0]),
    ]
    for k, name in enumerate(fit.parameters):
        outputs.append((f"{name}_new", theta[k] + gate * gain[k] * innovation))
    initial = {name: s.real(value) for name, value in fit.initial.items()}
    for name in initial:
        outputs.append((f"{name}_raw", updated[indices[name]]))
    scale = f"{fit.prefix}_P_scale"
    outputs.append((scale, sp.Min(1, *(value / sp.Max(s.real(f"{name}_raw"), value * sp.Rational(1, 10**12))
                                      for name, value in initial.items()))))
    for name in fit.covariance:
        value = s.real(f"{name}_raw") if name in initial else updated[indices[name]]
        outputs.append((f"{name}_new", torque_state(name) + gate * (value * s.real(scale) - torque_state(name))))
    return tuple(outputs)


@derived
def torque_stages() -> tuple[TorqueStage, ...]:
    """The torque step, stage by stage; the templates add the gates' inputs and the commit."""
    theta_m, omega_in, omega_c, T_src, i_m, u_m, T_d = (s.real(n) for n in TORQUE_INPUTS)
    a_t = s.real("a_torque")
    engage = s.real("engage")
    slip_min = gain_symbol("slip_min")

    def low_pass(name: str, value: sp.Expr) -> sp.Expr:
        return torque_state(name) + a_t * (value - torque_state(name))

    observer = (
        ("T_c_raw", (T_src + torque_state("T_src_prev")) / 2
         - torque_state("input_inertia") * (omega_in - torque_state("omega_in_prev")) / s.T_s),
        ("T_c_hat_new", low_pass("T_c_hat", s.real("T_c_raw"))),
    )
    v = (theta_m - torque_state("theta_prev")) / s.T_s
    slipping = sp.Piecewise((1, omega_in - omega_c > slip_min), (0, True))
    omega_f, motion = s.real("omega_f_new"), s.real("omega_motion")
    regressors = (
        ("slipping", engage * slipping),
        ("omega_f_new", low_pass("omega_f", v)),
        ("s_f_new", omega_f / sp.Max(sp.Abs(omega_f), motion)),
        ("fit_gate", s.real("slipping") * sp.Piecewise((1, sp.Abs(omega_f) > motion), (0, True))
         * sp.Piecewise((1, s.real("T_c_hat_new") > 0), (0, True))),
    )
    i_f = s.real("i_f_new")
    # (1a) through the same low-pass: u_f = R i_f + L di_f/dt + k_e omega_f + v dir(i_f), scaled by V_max
    winding = (
        ("i_f_new", low_pass("i_f", i_m)),
        ("u_f_new", low_pass("u_f", u_m)),
        ("winding_y", (s.real("u_f_new") - s.L_m * (i_f - torque_state("i_f")) / s.T_s) / s.V_max),
        *_rls(WINDING_FIT, (s.R_m * i_f / s.V_max, s.k_m * omega_f / s.V_max,
                            i_f / sp.Max(sp.Abs(i_f), s.real("current_small"))),
              s.real("winding_y"), 1),
        ("k_t_hat", s.k_t * s.real("winding_k_new")),
        ("tau_m_f_new", s.real("k_t_hat") * i_f),
    )
    # (T7) before ENGAGE, the pack open (the motor short of the kiss point as corrected by (T4): not a release of a
    # loaded pack): the motor torque of a motor moving either way is c_0 s + d
    open_pack = sp.Piecewise((1, theta_m < s.real("theta_m_contact") + torque_state("touch")), (0, True))
    no_load = (
        ("friction_gate", (1 - engage) * open_pack * sp.Piecewise((1, sp.Abs(omega_f) > motion), (0, True))),
        *_rls(FRICTION_FIT, (s.real("s_f_new"), sp.Integer(1)), s.real("tau_m_f_new") / s.real("torque_scale"),
              s.real("friction_gate")),
    )
    T_c = s.real("T_c_hat_new")
    scaled = T_c * s.real("ratio_0") / s.real("torque_scale")  # a T_c in units of the torque scale, a = a(mu_0)
    measured = s.real("tau_m_f_new") / s.real("torque_scale") - s.real("friction_d_new")  # less (T7)'s offset
    geared = scaled * (1 + s.real("gear_asymmetry") * sp.Abs(s.real("s_f_new")))
    fit = (*_rls(RATIO_FIT, (geared, scaled * s.real("s_f_new"), s.real("s_f_new")), measured, s.real("fit_gate")),
           ("mu_ratio", mu_from_ratio().subs(s.real("a"), s.real("ratio_a_new") * s.real("ratio_0"))),
           ("mu_T", sp.Min(sp.Max(s.real("mu_ratio"), torque_state("mu_hat") - s.real("mu_T_step"), s.mu_min),
                           torque_state("mu_hat") + s.real("mu_T_step"), s.mu_max)))
    mu_T = s.real("mu_T")
    slope = mu_T * s.R_c * reduction.normal_force_gain(mu_T)  # dT_c / dtheta_m of (6), (16)
    touch_gate = s.real("slipping") * sp.Piecewise((1, T_d > 0), (0, True))
    # (T5) once locked (the slip within slip_min / 10, in ENGAGE) the capacity asked for is at least lockup_margin
    # times the torque the locked pack carries: a request that falls below it would let the pack slip again
    locked = engage * sp.Piecewise((1, sp.Abs(omega_in - omega_c) <= slip_min / 10), (0, True))
    asked = sp.Max(T_d, locked * gain_symbol("lockup_margin") * sp.Abs(s.real("T_c_hat_new")))
    touch_max = s.real("touch_max")
    # (T4) before the pack first carries a quarter of the request in this ENGAGE there is no torque to feed back,
    # only a gap to close: the integral runs touch_search times faster
    target = (
        ("contact_new", engage * sp.Max(torque_state("contact"), sp.Piecewise((1, 4 * T_c >= T_d), (0, True)))),
        ("touch_new", sp.Min(sp.Max(torque_state("touch") + s.T_s * gain_symbol("touch_rate") * touch_gate
                                    * (1 + (gain_symbol("touch_search") - 1) * (1 - s.real("contact_new")))
                                    * (T_d - T_c) / slope, -touch_max), touch_max)),
        ("T_asked", asked),
        ("theta_target", engagement.motor_angle_for_force().subs(
            {s.mu: mu_T, s.F_nd: sp.Max(s.real("T_asked"), 0) / (mu_T * s.R_c)})
         + s.real("touch_new")),
    )
    return (
        TorqueStage("observer", "(T1)", observer, "clutch-torque observer from the input shaft (D1)"),
        TorqueStage("regressors", "(T3)", regressors, "the fit's gates and its filtered regressors"),
        TorqueStage("winding", "(1a), (T6)", winding,
                    "the winding's resistance and back-EMF constant from the current and the voltage: k_t for (T3)"),
        TorqueStage("no_load", "(2), (T7)", no_load,
                    "the friction levels at no load before ENGAGE: the offset d of the +/- Coulomb levels"),
        TorqueStage("fit", "(T2), (T3)", fit, "recursive least squares of the torque ratio, mu from the ratio"),
        TorqueStage("target", "(T4), (T5)", target, "touch-point correction and the target motor angle"),
    )


def torque_initial_state() -> dict[str, sp.Expr]:
    """The state at init (fields not named start at 0): the ratio of mu_0 and the file's winding, each fit's prior
    variances, mu_0."""
    priors = {name: s.real(value) for fit in FITS for name, value in fit.initial.items()}
    return {"ratio_a": sp.Integer(1), "winding_R": sp.Integer(1), "winding_k": sp.Integer(1), **priors,
            "mu_hat": s.mu_0, "target": s.real("theta_m_contact")}
