"""The continuous-time ASMC-DOB control law, eqs (20)-(34), (46): the error system, the law, the closed loop, the
Lyapunov function V and the adaptation rates, and the DOB attribution terms.

Derivation (checked by the tests and, later, the audit):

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

The discrete-time step built from this law is :mod:`.controller`; its sampling, :mod:`.discretization`.
"""

from __future__ import annotations

import sympy as sp

from . import symbols as s
from .cache import derived
from .gains import gain_symbol

# --- signals and estimates (continuous time)
theta_md, dtheta_md, ddtheta_md = s.real("theta_md"), s.real("dtheta_md"), s.real("ddtheta_md")
omega = s.real("omega_hat")  # speed (estimate)
theta_c = s.real("theta_c")  # contact regressor, rad
s_omega = s.real("s_omega")  # friction sign regressor
r_true, phi1_true, phi2_true = s.real("r"), s.real("phi1"), s.real("phi2")  # true r, phi_1, phi_2' of (22)
phi0_true, phi0_hat = s.real("phi0"), s.real("phi0_hat")  # friction offset: the mean of the +/- levels of (2)
r_hat, phi1_hat, phi2_hat, d_hat = s.real("r_hat"), s.real("phi1_hat"), s.real("phi2_hat"), s.real("d_hat")
d_l, d_h = s.real("d_l"), s.real("d_h")
z, u = s.real("z"), s.u
sat_z = s.real("sat_z")  # sat(z) of (29), a stage output of its own

# --- gains and derived constants used by the law
lam, K, M = gain_symbol("lambda_z"), gain_symbol("K_z"), gain_symbol("M_z")
sigma, delta = gain_symbol("sigma_z"), gain_symbol("delta_z")
epsilon_r, delta_1, delta_2 = gain_symbol("epsilon_r"), gain_symbol("delta_1"), gain_symbol("delta_2")
delta_0 = gain_symbol("delta_0")
epsilon_dob = gain_symbol("epsilon_dob")
J_bar, p_gain = s.real("J_m_bar"), s.real("p_gain")


def tracking_error() -> sp.Expr:
    """e_m = theta_md - theta_m (Sec. III-A)."""
    return theta_md - s.theta_m


def filtered_error() -> sp.Expr:
    """z = de_m + lambda e_m, eq (21), with de_m = dtheta_md - omega."""
    return (dtheta_md - omega) + lam * tracking_error()


domega_mr = s.real("domega_mr")  # d omega_mr / dt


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
    accel = s.real("omega_dot")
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
    rates = {name: s.real(f"{name}_rate") for name in ("r_hat", "phi1_hat", "phi2_hat", "phi0_hat")}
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
        "r_hat": epsilon_dob * s.real("theta_c_f") * prediction_error,
        "phi1_hat": gain_symbol("delta_1_dob") * s.real("s_omega_f") * prediction_error,
        "phi2_hat": gain_symbol("delta_2_dob") * s.real("omega_f") * prediction_error,
        "phi0_hat": gain_symbol("delta_0_dob") * prediction_error,
    }
