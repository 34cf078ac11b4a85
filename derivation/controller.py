"""The ASMC-DOB controller, eqs (20)-(47): error system, control law, adaptation with projection, DOB, and
its discrete-time step at T_s.

Continuous-time derivation (checked by the tests and, later, the audit):

- (21) z = de + lambda e, e = theta_md - theta_m; (22) J_bar dz/dt from the reduced model (18).
- (23)-(24): the control law is *solved for*: u makes the error system, with the unknowns replaced by their
  estimates, equal to -K z - M sat(z); the DOB term u_d = -d_hat (24e) cancels the low-frequency disturbance.
- (27): substituting the law back gives the closed loop in the estimation errors.
- (30), (32), (33): each adaptation rate is the one that cancels its estimation error's cross term in dV/dt
  of V (34); the rates are obtained by solving dV/dt's coefficients for them.
- (29): the printed saturation is discontinuous at |z| = sigma (1 inside, sigma / (sigma + delta) just outside);
  seca uses the continuous boundary layer z / (sigma + delta) inside, z / (|z| + delta) outside.

Design decisions the paper leaves open, with their reasons:

- Contact regressor: the controller measures theta_m from the open position; the reaction r theta of (18) acts
  only in contact, so its regressor is theta_c = max(0, theta_m - theta_m_contact) (eq (9) with the free
  stroke). r_hat theta_c is used in every mode (it is zero before contact), so no term switches on a mode change:
  u is continuous across modes; only r_hat's adaptation is enabled in ENGAGE (Sec. IV-C).
- Friction regressor: sgn(omega) of (24d), (32) is replaced by omega / max(|omega|, omega_eps), continuous,
  omega_eps two encoder counts per sample: the quantized speed estimate would otherwise chatter the sign.
- DOB realization: P_n^-1 needs d omega / dt; Q(s) s omega = (omega - Q omega) / tau_q is proper, so the DOB
  filters the nominal-input part without the acceleration through Q and takes the acceleration as the
  derivative of the Q-filtered speed. Its nominal model uses the current estimates (r_hat, phi_hat).
- DOB at the sample level (:func:`dob_alignment`): the change of the backward-difference speed over the last two
  samples is caused by the mean of the two voltages held over them. The speed estimate is that speed through a
  linear low-pass, so the DOB compares the change of the speed estimate with the same low-pass of
  (u_k-1 + u_k-2) / 2, and evaluates viscous, contact and friction-sign terms at t_k-1 through that low-pass
  too; pairing the speed estimate with u_k-1 alone reports (T_s / 2 + tau_omega) du/dt as disturbance.
- DOB vs adaptation: with the estimates in the nominal model, d_hat = Q[d] - Q[Y theta_tilde] / p, so at low
  frequency the DOB cancels exactly the (r - r_hat) theta_c term that drives r_hat's law (30): z -> 0 and mu_hat
  stops learning. seca attributes the DOB's estimate: -p d_hat is a filtered prediction error of the linear
  regression Q[Y] theta_tilde (Y = theta_c, sgn, omega), and each law gets the composite term
  gain x Q[Y_i] x (-p d_hat) (a gradient step on that prediction error, "composite adaptation"), which adds
  -(theta_tilde . Gamma_d Q[Y])(Q[Y] . theta_tilde) <= 0 to dV/dt when d_l is uncorrelated with Y.
- Friction offset: (2) has separate + and - Coulomb levels; their mean is a constant torque phi_0 that no
  regressor of (17) represents and that, in contact, the DOB attribution would take for r (theta_c > 0 has a
  mean), while in a one-directional move it is indistinguishable from phi_1 (sgn = 1). seca adds phi_0 with
  regressor 1 to (18) and adapts it only in SLIP-READY, where the plate is short of contact (theta_c = 0) and the
  reference may move both ways (the engagement scenario dithers it); it is frozen in APPROACH and ENGAGE.
- Saturation: adaptation is frozen in a sample where the command saturates (the error then is not caused by
  the parameters; adapting would wind the estimates up).
- Recovery: samples rejected as jumps form a track while consecutive ones are within jump_max; after
  :func:`reacquire_samples` of them the position is re-acquired, every filter of the step reset to its fixed
  point on the track (:func:`reacquisition_stage`), the adapted estimates kept. Without it one implausible
  first sample (or a large move after a long fault) made every later sample a jump.

Discretization at T_s (each derived below): speed = backward difference of theta through an exactly
discretized (ZOH) first-order low-pass of time constant tau_omega; DOB filters (47) exact ZOH with tau_q;
adaptation forward Euler followed by projection (clamping onto the bounds, the Euclidean projection onto the
convex set, which never increases the distance to the true parameter).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import friction_estimate, reduction
from . import symbols as s
from .cache import derived
from .gains import gain_symbol


def _real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


# --- signals and estimates (continuous time)
theta_md, dtheta_md, ddtheta_md = _real("theta_md"), _real("dtheta_md"), _real("ddtheta_md")
omega = _real("omega_hat")  # speed (estimate)
theta_c = _real("theta_c")  # contact regressor, rad
s_omega = _real("s_omega")  # friction sign regressor
r_true, phi1_true, phi2_true = _real("r"), _real("phi1"), _real("phi2")  # true r, phi_1, phi_2' of (22)
phi0_true, phi0_hat = _real("phi0"), _real("phi0_hat")  # friction offset: the mean of the +/- levels of (2)
r_hat, phi1_hat, phi2_hat, d_hat = _real("r_hat"), _real("phi1_hat"), _real("phi2_hat"), _real("d_hat")
d_l, d_h = _real("d_l"), _real("d_h")
z, u = _real("z"), s.u
sat_z = _real("sat_z")  # sat(z) of (29), a stage output of its own

# --- gains and derived constants used by the law
lam, K, M = gain_symbol("lambda_z"), gain_symbol("K_z"), gain_symbol("M_z")
sigma, delta = gain_symbol("sigma_z"), gain_symbol("delta_z")
epsilon_r, delta_1, delta_2 = gain_symbol("epsilon_r"), gain_symbol("delta_1"), gain_symbol("delta_2")
delta_0 = gain_symbol("delta_0")
epsilon_dob = gain_symbol("epsilon_dob")
J_bar, p_gain = _real("J_m_bar"), _real("p_gain")


def tracking_error() -> sp.Expr:
    """e_m = theta_md - theta_m (Sec. III-A)."""
    return theta_md - s.theta_m


def filtered_error() -> sp.Expr:
    """z = de_m + lambda e_m, eq (21), with de_m = dtheta_md - omega."""
    return (dtheta_md - omega) + lam * tracking_error()


domega_mr = _real("domega_mr")  # d omega_mr / dt


def reference_acceleration() -> sp.Expr:
    """d omega_mr / dt = ddtheta_md + lambda de_m: the printed (22) has theta_md for ddtheta_md."""
    return ddtheta_md + lam * (dtheta_md - omega)


def saturation(x: sp.Expr) -> sp.Expr:
    """Continuous form of (29): x / (sigma + delta) for |x| <= sigma, x / (|x| + delta) outside."""
    return sp.Piecewise((x / (sigma + delta), sp.Abs(x) <= sigma), (x / (sp.Abs(x) + delta), True))


def printed_saturation(x: sp.Expr) -> sp.Expr:
    """(29) as printed: x / sigma inside, x / (|x| + delta) outside (discontinuous at |x| = sigma)."""
    return sp.Piecewise((x / sigma, sp.Abs(x) <= sigma), (x / (sp.Abs(x) + delta), True))


@derived
def open_loop_error_system(sgn: sp.Expr = s_omega, regressor: sp.Expr = theta_c) -> sp.Expr:
    """J_bar dz/dt, eq (22), from (18) with d = d_h + d_l (19e) and theta_m'' = d omega / dt.

    (18): J_bar omega' = p (u + d) - phi_2' omega - phi_1 sgn(omega) - r theta, with phi_2' = phi_2 + q.
    dz/dt = ddtheta_md + lambda de - omega' (21), so J_bar dz/dt = J_bar domega_mr - J_bar omega'.
    """
    accel = _real("omega_dot")
    model = sp.Eq(J_bar * accel, p_gain * (u + d_h + d_l) - phi2_true * omega - phi1_true * sgn - phi0_true
                  - r_true * regressor)
    (acceleration,) = sp.solve(model, accel)
    z_dot = domega_mr - acceleration  # dz/dt = d/dt (omega_mr - omega), omega_mr = dtheta_md + lambda e
    return sp.expand(J_bar * z_dot)


def estimated_error_system(sgn: sp.Expr = s_omega, regressor: sp.Expr = theta_c) -> sp.Expr:
    """(22) with the unknowns replaced by their estimates and d_h = 0, d_l = d_hat."""
    return open_loop_error_system(sgn, regressor).subs(
        {r_true: r_hat, phi1_true: phi1_hat, phi2_true: phi2_hat, phi0_true: phi0_hat, d_h: 0, d_l: d_hat})


@derived
def control_law() -> sp.Expr:
    """u of (23)-(24): the solution of estimated (22) = -K z - M sat(z), z given by (21).

    Equivalently u = (K z + J_bar domega_mr + r_hat theta_c + phi1_hat sgn + phi2_hat omega + M sat(z)) / p
    - d_hat, (24a)-(24e); the printed (24b) has J_m where the derivation gives J_bar.
    """
    target = -K * z - M * sat_z
    (law,) = sp.solve(sp.Eq(estimated_error_system(), target), u)
    return sp.expand(law)


@derived
def closed_loop() -> sp.Expr:
    """J_bar dz/dt under the control law, eq (27): estimation errors times regressors - K z - M sat - p d terms."""
    return sp.expand(open_loop_error_system().subs(u, control_law()))


def lyapunov_V() -> sp.Expr:
    """V of (34) in the estimation errors (r, phi constant): 1/2 J_bar z^2 + sum tilde^2 / (2 gain)."""
    return (J_bar * z**2 / 2 + (r_true - r_hat) ** 2 / (2 * epsilon_r) + (phi1_true - phi1_hat) ** 2 / (2 * delta_1)
            + (phi2_true - phi2_hat) ** 2 / (2 * delta_2) + (phi0_true - phi0_hat) ** 2 / (2 * delta_0))


def adaptation_rates() -> dict[str, sp.Expr]:
    """The rates of (30), (32), (33): the estimate rates that make dV/dt free of the estimation errors.

    dV/dt = z (J_bar dz/dt) - sum tilde x rate / gain along (27) with d_l = d_hat, d_h = 0; each rate is solved
    from the coefficient of its estimation error. The result is rate = gain x regressor x z. Derived once per
    process; every call returns a new dict, so a caller may change it.
    """
    return dict(_adaptation_rates())


@derived
def _adaptation_rates() -> tuple[tuple[str, sp.Expr], ...]:
    """:func:`adaptation_rates`, derived once, as an immutable tuple of (estimate, rate)."""
    rates = {name: _real(f"{name}_rate") for name in ("r_hat", "phi1_hat", "phi2_hat", "phi0_hat")}
    estimates = {"r_hat": (r_hat, r_true, epsilon_r), "phi1_hat": (phi1_hat, phi1_true, delta_1),
                 "phi0_hat": (phi0_hat, phi0_true, delta_0),
                 "phi2_hat": (phi2_hat, phi2_true, delta_2)}
    z_dot = closed_loop().subs({d_h: 0, d_l: d_hat}) / J_bar
    v_dot = sp.diff(lyapunov_V(), z) * z_dot
    for name, (_, true, gain) in estimates.items():
        v_dot += -(true - estimates[name][0]) * rates[name] / gain
    v_dot = sp.expand(v_dot)
    solved = {}
    for name, (_, true, _) in estimates.items():
        coefficient = sp.expand(v_dot).coeff(true)
        (rate,) = sp.solve(coefficient, rates[name])
        solved[name] = sp.factor(rate)
    return tuple(solved.items())


def dob_attribution_rates() -> dict[str, sp.Expr]:
    """The composite terms: gain x Q[regressor] x (-p d_hat) for r_hat, phi1_hat, phi2_hat (module docstring).

    With the estimates in the DOB's nominal model, -p d_hat = Q[Y] theta_tilde - p Q[d] at low frequency: a
    linear regression in the estimation errors with the Q-filtered regressors; each term is a gradient step on
    its squared prediction error.
    """
    prediction_error = -p_gain * d_hat
    return {
        "r_hat": epsilon_dob * _real("theta_c_f") * prediction_error,
        "phi1_hat": gain_symbol("delta_1_dob") * _real("s_omega_f") * prediction_error,
        "phi2_hat": gain_symbol("delta_2_dob") * _real("omega_f") * prediction_error,
        "phi0_hat": gain_symbol("delta_0_dob") * prediction_error,
    }


# --- discretization -----------------------------------------------------------------------------------------

@derived
def zoh_first_order_step() -> sp.Expr:
    """Exact ZOH step of tau x' = v - x over one sample: x(T) = x0 + (1 - exp(-T / tau)) (v - x0), by dsolve."""
    time, tau, v, x0 = sp.Symbol("time", positive=True), sp.Symbol("tau", positive=True), _real("v"), _real("x0")
    x = sp.Function("x")
    solution = sp.dsolve(sp.Eq(tau * x(time).diff(time), v - x(time)), x(time), ics={x(0): x0}).rhs
    return sp.simplify(solution.subs(time, s.T_s))


def zoh_coefficient(tau: sp.Expr) -> sp.Expr:
    """a = 1 - exp(-T_s / tau): the coefficient of (v - x0) in :func:`zoh_first_order_step`."""
    return _zoh_coefficient().subs(sp.Symbol("tau", positive=True), tau)


@derived
def _zoh_coefficient() -> sp.Expr:
    """:func:`zoh_coefficient` for the generic positive ``tau`` of :func:`zoh_first_order_step`, checked once."""
    v, x0 = _real("v"), _real("x0")
    step = zoh_first_order_step()
    coefficient = sp.simplify(sp.diff(step, v))
    if sp.simplify(step - (x0 + coefficient * (v - x0))) != 0:
        raise AssertionError("the ZOH step is not x0 + a (v - x0)")
    return coefficient


@derived
def dob_alignment() -> tuple[sp.Expr, sp.Expr]:
    """The sample-level inverse the DOB uses, derived: a body J theta'' = tau under torques held over each
    sample (tau_2 over [t_k-2, t_k-1], tau_1 over [t_k-1, t_k]), with v_k = (theta_k - theta_k-1) / T_s the
    backward-difference (mean) speed. Returns (residual, derived): residual is
    J (v_k - v_k-1) / T_s - (tau_1 + tau_2) / 2, which is identically 0, so the acceleration measured by the
    speed path belongs to the mean of the two held voltages, not to the last one alone (the difference is a
    lag of T_s / 2 between input and output paths: (T_s / 2) du/dt volts of false disturbance)."""
    inertia, T = sp.Symbol("J", positive=True), s.T_s
    theta0, omega0, tau_1, tau_2, t = (_real(n) for n in ("theta_0", "omega_0", "tau_1", "tau_2", "t"))
    # theta over [t_k-2, t_k-1] under tau_2, then over [t_k-1, t_k] under tau_1 (solved, not assumed)
    theta = sp.Function("theta")
    first = sp.dsolve(sp.Eq(inertia * theta(t).diff(t, 2), tau_2), theta(t),
                      ics={theta(0): theta0, theta(t).diff(t).subs(t, 0): omega0}).rhs
    theta1, omega1 = first.subs(t, T), sp.diff(first, t).subs(t, T)
    second = sp.dsolve(sp.Eq(inertia * theta(t).diff(t, 2), tau_1), theta(t),
                       ics={theta(0): theta1, theta(t).diff(t).subs(t, 0): omega1}).rhs
    v_now = (second.subs(t, T) - theta1) / T  # v_k: theta_k - theta_k-1
    v_before = (theta1 - theta0) / T  # v_k-1: theta_k-1 - theta_k-2
    residual = sp.simplify(inertia * (v_now - v_before) / T - (tau_1 + tau_2) / 2)
    return residual, sp.Eq(inertia * (sp.Symbol("v_k") - sp.Symbol("v_{k-1}")) / T, (tau_1 + tau_2) / 2)


@dataclass(frozen=True)
class Stage:
    """A block of the discrete step: local outputs in order, each a sympy expression of earlier values."""

    name: str
    equations: str
    outputs: tuple[tuple[str, sp.Expr], ...]
    description: str


def state(name: str) -> sp.Symbol:
    """A field of the controller state (``c->name`` in C, ``c.name`` in NumPy), value before this sample."""
    return _real(f"state_{name}")


#: the controller state: field -> (unit, what it holds); the generated header and module document each field
STATE_DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "theta_prev": ("rad", "motor angle of the last good sample, theta_m(t_k-1)"),
    "omega_hat": ("rad/s", "speed estimate: backward difference through the tau_omega low-pass"),
    "r_hat": ("N*m/rad", "reaction stiffness estimate, (30)"),
    "mu_hat": ("1", "disk friction coefficient estimate mu(r_hat), (25), (44)"),
    "phi1_hat": ("N*m", "lumped Coulomb friction estimate, (32)"),
    "phi2_hat": ("N*m*s/rad", "viscous + electrical damping estimate phi_2' = phi_2 + q, (33)"),
    "phi0_hat": ("N*m", "friction offset estimate (mean of the +/- Coulomb levels of (2))"),
    "d_hat": ("V", "disturbance estimate of the DOB, (46)-(47)"),
    "omega_f": ("rad/s", "Q-filtered speed estimate (DOB acceleration path), (47)"),
    "g_f": ("V", "Q-filtered nominal-input residual of the DOB, (47)"),
    "theta_c_f": ("rad", "Q-filtered contact regressor (DOB attribution)"),
    "s_omega_f": ("1", "Q-filtered friction-sign regressor (DOB attribution)"),
    "u_prev": ("V", "voltage computed last sample, held over [t_k-1, t_k]"),
    "u_prev2": ("V", "voltage held over [t_k-2, t_k-1] (DOB input path)"),
    "u_path": ("V", "mean of the two last held voltages through the tau_omega low-pass (DOB input path)"),
    "theta_c_path": ("rad", "contact regressor at t_k-1 through the tau_omega low-pass (DOB)"),
    "v_prev": ("rad/s", "backward-difference speed of the last good sample, v_k-1"),
    "s_omega_path": ("1", "friction sign of the mid speed (v_k + v_k-1) / 2 through the tau_omega low-pass (DOB)"),
    "z": ("rad/s", "filtered tracking error z = de + lambda e, (21)"),
}
STATE_FIELDS = tuple(STATE_DESCRIPTIONS)
#: controller state field <- the local of :func:`discrete_stages` (or input) it takes at the end of a good sample
STATE_COMMIT: tuple[tuple[str, str], ...] = (
    ("theta_prev", "theta_m"), ("omega_hat", "omega_hat"), ("r_hat", "r_hat_new"), ("mu_hat", "mu_hat_new"),
    ("phi1_hat", "phi1_hat_new"), ("phi2_hat", "phi2_hat_new"),
    ("phi0_hat", "phi0_hat_new"), ("d_hat", "d_hat_new"), ("omega_f", "omega_f_new"),
    ("g_f", "g_f_new"), ("theta_c_f", "theta_c_f_new"), ("s_omega_f", "s_omega_f_new"), ("u_prev", "u"),
    ("u_prev2", "u_prev_held"), ("u_path", "u_path_new"),
    ("theta_c_path", "theta_c_path_new"), ("v_prev", "v_raw"), ("s_omega_path", "s_omega_path_new"), ("z", "z"),
)


@derived
def discrete_stages() -> tuple[Stage, ...]:
    """The discrete-time step, stage by stage; the templates add the control flow (faults, modes, variant)."""
    a_omega, a_q = _real("a_omega"), _real("a_q")
    theta_contact, omega_eps = _real("theta_m_contact"), _real("omega_eps")
    model_on, dob_on, adapt_gate, engage_gate = (_real(n) for n in ("model_on", "dob_on", "adapt_gate",
                                                                   "engage_gate"))
    elapsed = _real("elapsed")  # samples since the last good one (1 without faults)

    def speed_path(name: str, value: sp.Expr) -> sp.Expr:
        """The speed estimate's low-pass (ZOH, tau_omega), also applied to the DOB's input and contact paths."""
        return state(name) + a_omega * (value - state(name))

    limited = {theta_md: _real("theta_md_l"), dtheta_md: _real("dtheta_md_l"), ddtheta_md: _real("ddtheta_md_l")}
    regressors = (
        *reference_limits(),
        ("v_raw", (s.theta_m - state("theta_prev")) / (s.T_s * elapsed)),  # mean speed over the last sample
        ("omega_hat", speed_path("omega_hat", _real("v_raw"))),
        ("theta_c", sp.Max(0, s.theta_m - theta_contact)),
        ("s_omega", omega / sp.Max(sp.Abs(omega), omega_eps)),
        ("z", filtered_error().subs(limited)),
        ("sat_z", saturation(z)),
        ("domega_mr", reference_acceleration().subs(limited)),
    )
    # The DOB inverts the reduced model at the sample level (see dob_alignment()): the change of the mean speed
    # over the last two samples is caused by the mean of the two voltages held over them, against the friction
    # and contact terms at the instant between them, t_k-1. The speed low-pass is linear, so the identity holds
    # for omega_hat when the input path and every term evaluated at t_k-1 pass through the same low-pass: the
    # viscous term (linear: the mid value of omega_hat), the contact term and the friction sign (nonlinear: the
    # low-pass after the nonlinearity, of theta_k-1 and of the raw mid speed (v_k + v_k-1) / 2).
    omega_mid, theta_c_mid, s_omega_mid = _real("omega_mid"), _real("theta_c_path_new"), _real("s_omega_path_new")
    raw_mid = (_real("v_raw") + state("v_prev")) / 2
    nominal = ((phi1_hat * s_omega_mid + phi2_hat * omega_mid + phi0_hat + r_hat * theta_c_mid) / p_gain
               - _real("u_path_new"))
    estimates = {r_hat: state("r_hat"), phi1_hat: state("phi1_hat"), phi2_hat: state("phi2_hat"),
                 phi0_hat: state("phi0_hat")}
    omega_f_new = _real("omega_f_new")
    dob = (
        ("u_prev_held", state("u_prev")),
        ("u_path_new", speed_path("u_path", (state("u_prev") + state("u_prev2")) / 2)),
        ("theta_c_path_new", speed_path("theta_c_path", sp.Max(0, state("theta_prev") - theta_contact))),
        ("omega_mid", (omega + state("omega_hat")) / 2),
        ("s_omega_path_new", speed_path("s_omega_path", raw_mid / sp.Max(sp.Abs(raw_mid), omega_eps))),
        ("omega_f_new", state("omega_f") + a_q * (omega - state("omega_f"))),
        ("g_f_new", state("g_f") + a_q * (nominal.subs(estimates) - state("g_f"))),
        ("theta_c_f_new", state("theta_c_f") + a_q * (theta_c_mid - state("theta_c_f"))),
        ("s_omega_f_new", state("s_omega_f") + a_q * (s_omega_mid - state("s_omega_f"))),
        ("d_hat_new", dob_on * sp.Min(sp.Max(
            _real("g_f_new") + J_bar * (omega_f_new - state("omega_f")) / (p_gain * s.T_s), -s.V_max), s.V_max)),
    )
    law = control_law()
    model_part = sp.expand((law + d_hat) * p_gain - K * z)  # J_bar domega_mr + Y theta_hat + M sat(z)
    if model_part.has(d_hat) or model_part.has(z):
        raise AssertionError(f"the law is not K z + model terms - d_hat: {law}")
    u_star = ((K * z + model_on * model_part) / p_gain - d_hat).subs(estimates).subs(d_hat, _real("d_hat_new"))
    control = (
        ("u_star", u_star),
        *voltage_limits(),
    )
    rates = adaptation_rates()
    composite = dob_attribution_rates()
    filtered = {d_hat: _real("d_hat_new"), _real("theta_c_f"): _real("theta_c_f_new"),
                _real("s_omega_f"): _real("s_omega_f_new"), _real("omega_f"): _real("omega_f_new")}

    def euler_projected(name: str, gate: sp.Symbol, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
        rate = rates[name].subs(estimates) + composite[name].subs(filtered)
        return sp.Min(sp.Max(state(name) + s.T_s * gate * rate, lower), upper)

    adaptation = (
        ("r_hat_new", euler_projected("r_hat", engage_gate, _real("r_min"), _real("r_max"))),
        ("phi1_hat_new", euler_projected("phi1_hat", adapt_gate, _real("phi1_min"), _real("phi1_max"))),
        ("phi2_hat_new", euler_projected("phi2_hat", adapt_gate, _real("phi2_min"), _real("phi2_max"))),
        ("phi0_hat_new", euler_projected("phi0_hat", _real("offset_gate"), -_real("phi0_max"), _real("phi0_max"))),
        ("mu_hat_new", friction_estimate.mu_in_range().subs(s.r_hat, _real("r_hat_new"))),
    )
    return (
        Stage("regressors", "(21), (22)", regressors, "speed estimate, contact and friction regressors, z"),
        Stage("dob", "(45)-(47)", dob, "disturbance observer, exact ZOH Q-filter"),
        Stage("control", "(23)-(24)", control, "control law and voltage saturation"),
        Stage("adaptation", "(30), (32), (33), (44)", adaptation, "Euler step of the adaptation laws, projection"),
    )


def reference_limits() -> tuple[tuple[str, sp.Expr], ...]:
    """The reference the law uses, limited (:func:`safety_constants`): theta_md to [theta_m_min, theta_md_max]
    (the force limit), dtheta_md to the no-load speed, ddtheta_md to the stall acceleration. A reference beyond them
    is broken (no motor follows it); the template reports the sample as DEGRADED (reason REFERENCE)."""
    def clamp(value: sp.Expr, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
        return sp.Min(sp.Max(value, lower), upper)

    omega_max, accel_max = _real("omega_ref_max"), _real("accel_ref_max")
    return (
        ("theta_md_l", clamp(theta_md, _real("theta_m_min"), _real("theta_md_max"))),
        ("dtheta_md_l", clamp(dtheta_md, -omega_max, omega_max)),
        ("ddtheta_md_l", clamp(ddtheta_md, -accel_max, accel_max)),
    )


def voltage_limits() -> tuple[tuple[str, sp.Expr], ...]:
    """u from u_star (23): saturated to +-V_max (1a), rate-limited to u_k-1 +- du_max, and cut towards a stroke
    limit: at or beyond theta_m_max no closing voltage (u <= 0), at or below theta_m_min no opening one (u >= 0)."""
    u_sat, u_rate, du_max = _real("u_sat"), _real("u_rate"), _real("du_max")
    return (
        ("u_sat", sp.Min(sp.Max(_real("u_star"), -s.V_max), s.V_max)),
        ("u_rate", sp.Min(sp.Max(u_sat, state("u_prev") - du_max), state("u_prev") + du_max)),
        ("u", sp.Piecewise((sp.Min(u_rate, 0), s.theta_m >= _real("theta_m_max")),
                           (sp.Max(u_rate, 0), s.theta_m <= _real("theta_m_min")), (u_rate, True))),
    )


# --- recovery from a rejected position -------------------------------------------------------------------------

#: the state fields a re-acquisition resets, in the order :func:`reacquisition_stage` computes them; every other
#: field (the adapted estimates r_hat, mu_hat, phi0/1/2_hat above all) is kept
REACQUIRED_FIELDS: tuple[str, ...] = (
    "theta_prev", "v_prev", "omega_hat", "u_prev2", "u_path", "theta_c_path", "s_omega_path", "omega_f", "g_f",
    "theta_c_f", "s_omega_f", "d_hat",
)
#: the filters among them, each x_new = x + a (input - x): reset to their fixed point x = input
_REACQUIRED_FILTERS = ("omega_hat", "u_path", "theta_c_path", "s_omega_path", "omega_f", "g_f", "theta_c_f",
                       "s_omega_f")
def reacquire_samples() -> sp.Expr:
    """N, the length of a consistent track after which the position is re-acquired: 1 + ceil(3 tau_omega / T_s).

    A track is a run of finite samples rejected by the jump rule whose consecutive differences are each within
    jump_max (twice the no-load travel per sample, Sec. IV-A). It is accepted when it has lasted three time
    constants of the speed estimate: the horizon over which the controller's own speed estimate forgets the old
    position (e^-3 = 5 %). tau_omega >= T_s (a validated rule), so N >= 4: the track's speed comes from a
    difference that is itself preceded by consistent ones.
    """
    return 1 + sp.ceiling(3 * gain_symbol("tau_omega") / s.T_s)


@derived
def reacquisition_stage() -> Stage:
    """The state a re-acquisition starts from, derived from :func:`discrete_stages`: every filter of the step
    at its fixed point for the track's last sample (angle theta_track, speed v_track, the held voltage u_prev).

    Each filter of the step is x_new = x + a (input - x) (the ZOH low-passes of tau_omega and of Q, (47)); its
    fixed point, solved here, is x = input with the inputs evaluated on the track (the speed samples v_k =
    v_k-1 = v_track, the angles theta_k = theta_k-1 = theta_track, the two held voltages = u_prev). d_hat then is
    the DOB's output (46)-(47) at that fixed point (the Q-filtered speed does not change: no acceleration term).
    The adapted estimates (r_hat, phi_hat) enter the nominal model of g_f unchanged. The template then runs the
    ordinary step on the next track sample, which is within jump_max of theta_track by construction.
    """
    theta_track, v_track, u_held = state("theta_track"), state("v_track"), state("u_prev")
    outputs = {name: expression for stage in discrete_stages() for name, expression in stage.outputs}
    commit = dict(STATE_COMMIT)
    fixed: dict[sp.Symbol, sp.Expr] = {
        s.theta_m: theta_track, state("theta_prev"): theta_track, _real("v_raw"): v_track,
        state("v_prev"): v_track, state("u_prev2"): u_held,
    }

    def on_track(expression: sp.Expr) -> sp.Expr:
        """The expression with the locals of the step expanded and the track's fixed values substituted."""
        for _ in range(len(outputs)):
            expression = expression.subs(fixed)
            pending = {sym: outputs[sym.name] for sym in expression.free_symbols
                       if sym.name in outputs and sym not in fixed}
            if not pending:
                return expression
            expression = expression.subs(pending)
        raise AssertionError("the locals of the discrete step do not resolve")

    values: dict[str, sp.Expr] = {}
    for name in _REACQUIRED_FILTERS:
        unknown = state(name)
        (value,) = sp.solve(sp.Eq(on_track(outputs[commit[name]]), unknown), unknown)
        values[name] = value
        fixed[unknown] = fixed[_real(commit[name])] = value
    for name in ("theta_prev", "v_prev", "u_prev2", "d_hat"):
        values[name] = on_track(_real(commit[name]))
    return Stage("reacquisition", "(46)-(47), Sec. IV-A",
                 tuple((name, values[name]) for name in REACQUIRED_FIELDS),
                 "re-acquisition of a rejected position: every filter at its fixed point on the track")


#: the largest count of samples the safety layer's windows take: one below the saturation of the C counters
#: (65535), so that a saturated counter still ends its window
COUNT_LIMIT = 0xFFFE
#: derived constants that count samples: ``unsigned int`` in the C parameters, ``int`` in NumPy
COUNT_CONSTANTS: tuple[str, ...] = ("fault_hold_samples", "reacquire_samples", "frozen_samples", "open_samples")


def safety_constants() -> tuple[tuple[str, sp.Expr, str, str, str], ...]:
    """The safety layer's limits (docs/controller.md, "Safety layer"), each derived from the hardware.

    Symbols: p = p_gain (19b), q = q_damping (19c), J_bar = J_m_bar (19a), r_min = r(mu_max) (19d),
    Phi(mu) (16b), tau_e = L_m / R_m (the armature's electrical time constant, (1a)), Delta = one encoder count.

    - Reference limits: |dtheta_md| <= V_max p / q (the no-load speed of (18) at V_max), |ddtheta_md| <=
      p V_max / J_bar (the stall acceleration), theta_md inside [theta_m_min, theta_md_max], theta_md_max =
      theta_m_contact + (p V_max - phi1_0) / r_max: the force limit, the stroke V_max holds for every mu.
    - Stroke: theta_m_min = -(theta_m_contact / 10 + 2 Delta) (past the fully open stop by a tenth of the free
      stroke), theta_m_max = theta_m_contact + (p V_max + phi1_max) / r_min: the farthest stroke the motor can
      push the weakest wedge reaction to at V_max (the maximum force stroke); beyond either the voltage
      towards it is cut.
    - Voltage rate: |u_k - u_k-1| <= V_max T_s / (T_s + tau_e): a full swing no faster than the armature current
      can follow.
    - Frozen encoder / stuck motor: the held voltage differs from the one chosen at the first sample of the rest
      (no count change) by more than v_frozen = 4 phi0_max / p + V_max / 32 (twice the static breakaway band of
      (2) at twice its nominal level, plus a floor), and the count has not changed for frozen_samples = 1 +
      ceil((2 sqrt(2 Delta J_bar / (p V_max / 32)) + 3 tau_e) / T_s) samples (twice the time the floor torque
      needs to move the motor one count from rest, after three electrical time constants); at most COUNT_LIMIT,
      as open_samples.
    - Safe state: u = -v_open, v_open = min(V_max, 2 phi1_max / p + V_max / 4) (twice the largest friction the
      projection admits, plus a quarter of the supply), for open_samples = ceil((theta_m_max 2 phi2_0 / (p
      v_open) + 3 tau_e + 3 J_bar / phi2_min) / T_s) samples (the whole stroke at half the nominal no-load speed
      under v_open, plus the electrical and slowest mechanical settling), then
      0 V. 0 V alone is not safe: near self-locking (small xi(mu_max), (15b), hence small r_min) static friction
      up to phi1_max holds theta_c = phi1_max / r_min, i.e. the normal force force_open_residual.
    """
    p, q, J_bar, r_min = (_real(n) for n in ("p_gain", "q_damping", "J_m_bar", "r_min"))
    phi0_max, phi1_max, phi2_min, phi2_0 = (_real(n) for n in ("phi0_max", "phi1_max", "phi2_min", "phi2_0"))
    theta_contact, theta_max, v_open = _real("theta_m_contact"), _real("theta_m_max"), _real("v_open")
    tau_e, count = s.L_m / s.R_m, s.encoder_resolution
    floor_torque = p * s.V_max / 32
    return (
        ("omega_ref_max", s.V_max * p / q, "rad/s", "(18)",
         "reference speed limit |dtheta_md|: the no-load speed V_max p / q"),
        ("accel_ref_max", p * s.V_max / J_bar, "rad/s**2", "(18)",
         "reference acceleration limit |ddtheta_md|: the stall acceleration p V_max / J_bar"),
        ("theta_m_min", -(theta_contact / 10 + 2 * count), "rad", "(9)",
         "stroke limit past the fully open stop: below it the opening voltage is cut"),
        ("theta_m_max", theta_contact + (p * s.V_max + phi1_max) / r_min, "rad", "(18), (19d)",
         "maximum force stroke: the motor angle V_max reaches against the weakest reaction r_min; beyond it the "
         "closing voltage is cut"),
        ("theta_md_max", theta_contact + sp.Max(0, p * s.V_max - _real("phi1_0")) / _real("r_max"), "rad",
         "(18), (19d)", "reference stroke limit (the force limit): the motor angle at which V_max holds the "
         "stiffest reaction r_max against the nominal friction, so every admissible mu reaches it"),
        ("du_max", s.V_max * s.T_s / (s.T_s + tau_e), "V", "(1a)",
         "voltage-rate limit per sample, V_max T_s / (T_s + L_m / R_m)"),
        ("v_frozen", 4 * phi0_max / p + s.V_max / 32, "V", "(2)",
         "voltage change without a count change that marks a frozen encoder or a stuck motor"),
        ("frozen_samples", sp.Min(1 + sp.ceiling((2 * sp.sqrt(2 * count * J_bar / floor_torque) + 3 * tau_e) / s.T_s),
                                  COUNT_LIMIT), "1", "(1), (18)",
         "samples without a count change under v_frozen after which the fault latches"),
        ("v_open", sp.Min(s.V_max, 2 * phi1_max / p + s.V_max / 4), "V", "(2), (15b)",
         "magnitude of the opening voltage of the safe state"),
        ("open_samples", sp.Min(sp.ceiling((theta_max * 2 * phi2_0 / (p * v_open) + 3 * tau_e + 3 * J_bar / phi2_min)
                                           / s.T_s), COUNT_LIMIT), "1", "(18)",
         "samples of the opening voltage in the safe state before 0 V: the whole stroke at half the no-load speed"),
        ("force_open_residual", reduction.normal_force_gain(s.mu_max) * phi1_max / r_min, "N", "(15b), (16b)",
         "normal force static friction can hold at 0 V near self-locking, Phi(mu_max) phi1_max / r_min: why the "
         "safe state opens actively"),
    )


