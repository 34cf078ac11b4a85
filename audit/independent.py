"""Route B of the audit: derivations from the full model (1)-(10) and the hardware that share no code with the
derivation the generated code is printed from (:mod:`seca.derivation.controller`, ``gains``, ``exports``).

Each function here is the independent side of an obligation of :mod:`.obligations`; the registry test checks
that no route-A function (the generated side) is called from here and that none of these is called from there.
Symbols are created here by name, so that route A and route B meet only in the names the generated code uses.
"""

from __future__ import annotations

import sympy as sp

from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation.cache import derived  # memoization only (once per process, kept between runs)


def real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


#: the estimates of the generated law, their true values, the adaptation gains and the regressors Y of (22)
ESTIMATES = ("r_hat", "phi1_hat", "phi2_hat", "phi0_hat")
TRUE = {"r_hat": "r", "phi1_hat": "phi1", "phi2_hat": "phi2", "phi0_hat": "phi0"}
GAINS = {"r_hat": "epsilon_r", "phi1_hat": "delta_1", "phi2_hat": "delta_2", "phi0_hat": "delta_0"}
DOB_GAINS = {"r_hat": "epsilon_dob", "phi1_hat": "delta_1_dob", "phi2_hat": "delta_2_dob",
             "phi0_hat": "delta_0_dob"}
REGRESSORS = {"r_hat": "theta_c", "phi1_hat": "s_omega", "phi2_hat": "omega_hat", "phi0_hat": None}
#: the Q-filtered regressors of the DOB attribution (the composite term)
FILTERED = {"r_hat": "theta_c_f", "phi1_hat": "s_omega_f", "phi2_hat": "omega_f", "phi0_hat": None}


def regressor(name: str, filtered: bool = False) -> sp.Expr:
    symbol = (FILTERED if filtered else REGRESSORS)[name]
    return sp.Integer(1) if symbol is None else real(symbol)


def wedge_term_from_geometry(normal_force: sp.Expr) -> sp.Expr:
    """(5)'s wedge term 2 r_p F_p sin(alpha) from the tooth geometry: F_p = F_n / cos(alpha) (7), written out."""
    return 2 * s.r_p * normal_force / sp.cos(s.alpha) * sp.sin(s.alpha)


@derived
def a1_current_limit() -> tuple[sp.Expr, sp.Expr]:
    """(1a) solved as an ODE (dsolve) for a constant voltage and speed from i(0) = i0, then L_m -> 0+ at t > 0:
    the current the reduced model may use (A1). Returns (limit current, the exponent's rate of the solution)."""
    time, i0, volt, speed = sp.Symbol("time", positive=True), real("i0"), real("u_c"), real("omega_c")
    current = sp.Function("i")
    ode = sp.Eq(s.L_m * current(time).diff(time) + s.R_m * current(time) + s.k_m * speed, volt)
    solution = sp.dsolve(ode, current(time), ics={current(0): i0}).rhs
    limit = sp.limit(solution, s.L_m, 0, "+")
    rate = -sp.diff(sp.log(sp.diff(solution, i0)), time)  # i0's factor exp(-rate t)
    return limit.subs({volt: s.u, speed: real("omega_m")}), sp.simplify(rate)


@derived
def armature_lag_torque() -> sp.Expr:
    """The torque error k_t (i_reduced - i) of A1 for a voltage ramp u = a t at rest (dsolve of (1a)), as t -> oo:
    k_t a L_m / R_m^2, the lag torque for a command slope a."""
    time, slope = sp.Symbol("time", positive=True), sp.Symbol("ramp", positive=True)
    current = sp.Function("i")
    ode = sp.Eq(s.L_m * current(time).diff(time) + s.R_m * current(time), slope * time)
    solution = sp.dsolve(ode, current(time), ics={current(0): 0}).rhs
    return sp.limit(s.k_t * (slope * time / s.R_m - solution), time, sp.oo)


@derived
def plate_layer() -> tuple[sp.Expr, sp.Expr]:
    """A2 from (10) of the full model: the boundary layer's stiffness -d(rhs)/d theta_a (friction dropped, A3)
    and the slow manifold theta_a solving rhs = 0. Returns (stiffness, theta_a on the manifold)."""
    model = fm.full_model()
    theta_a = real("theta_a_layer")
    rhs = model.plate_slip_wedge.rhs.subs(fm.T_fa(fm.omega_a_t), 0).subs(fm.theta_a_t, theta_a)
    rhs = rhs.subs(fm.theta_m_t, s.theta_m).subs(sp.tan(s.alpha), s.beta / (2 * s.r_p))
    stiffness = sp.expand(-sp.diff(rhs, theta_a))
    (manifold,) = sp.solve(rhs, theta_a)
    return stiffness, manifold


@derived
def reduced_acceleration() -> sp.Expr:
    """omega' of the reduced model (18), with the friction offset phi0, solved from J_bar omega' = p (u + d)
    - phi2' omega - phi1 sgn - phi0 - r theta_c (the model the generated law inverts)."""
    accel = real("omega_dot")
    model = sp.Eq(real("J_m_bar") * accel, real("p_gain") * (s.u + real("d_h") + real("d_l"))
                  - real("phi2") * real("omega_hat") - real("phi1") * real("s_omega") - real("phi0")
                  - real("r") * real("theta_c"))
    (solution,) = sp.solve(model, accel)
    return solution


@derived
def error_rate_by_differentiation(z_definition: sp.Expr) -> sp.Expr:
    """dz/dt of the generated z (a function of theta_m, omega_hat, theta_md, dtheta_md) along time, with
    d omega / dt of the reduced model (18) and the reference's second derivative ddtheta_md."""
    time = sp.Symbol("time", real=True)
    theta, reference = sp.Function("theta")(time), sp.Function("theta_d")(time)
    on_time = z_definition.subs({real("omega_hat"): theta.diff(time), s.theta_m: theta,
                                 real("dtheta_md"): reference.diff(time), real("theta_md"): reference})
    rate = sp.diff(on_time, time)
    rate = rate.subs({theta.diff(time, 2): reduced_acceleration(), reference.diff(time, 2): real("ddtheta_md")})
    return sp.expand(rate.subs({theta.diff(time): real("omega_hat"), reference.diff(time): real("dtheta_md"),
                                theta: s.theta_m, reference: real("theta_md")}))


@derived
def lyapunov_function() -> sp.Expr:
    """V of (34) with the offset term: J_bar z^2 / 2 + sum (true - estimate)^2 / (2 gain)."""
    v = real("J_m_bar") * real("z") ** 2 / 2
    for name in ESTIMATES:
        v += (real(TRUE[name]) - real(name)) ** 2 / (2 * real(GAINS[name]))
    return v


def lyapunov_rate(z_rate: sp.Expr, rates: dict[str, sp.Expr]) -> sp.Expr:
    """dV/dt along trajectories: dV/dz z' + sum dV/d(estimate) estimate' (true parameters constant)."""
    v = lyapunov_function()
    total = sp.diff(v, real("z")) * z_rate
    for name in ESTIMATES:
        total += sp.diff(v, real(name)) * rates[name]
    return sp.expand(total)


def parameter_error_regression() -> sp.Expr:
    """w = Y . theta_tilde: the regressors of (22) times the estimation errors."""
    return sum((real(TRUE[n]) - real(n)) * regressor(n) for n in ESTIMATES)


def zoh_by_matrix_exponential(tau: float, sample: float) -> tuple[float, float]:
    """Q(s) = 1 / (tau s + 1) as x' = -x / tau + v / tau, discretized under a zero-order hold by the matrix
    exponential of the augmented matrix [[A, B], [0, 0]] T_s (van Loan): returns (A_d, B_d)."""
    a, b = sp.Rational(-1), sp.Rational(1)
    tau_s, time = sp.Symbol("tau", positive=True), sp.Symbol("T", positive=True)
    augmented = sp.Matrix([[a / tau_s, b / tau_s], [0, 0]]) * time
    exponential = sp.simplify(augmented.exp())
    numbers = {tau_s: sp.Float(tau, 30), time: sp.Float(sample, 30)}
    return float(exponential[0, 0].subs(numbers)), float(exponential[0, 1].subs(numbers))


@derived
def q_transfer_function() -> sp.Expr:
    """Q(s) = C (s I - A)^-1 B of the realization above (A = -1/tau, B = 1/tau, C = 1)."""
    sv, tau = sp.Symbol("s"), sp.Symbol("tau_q", positive=True)
    return sp.simplify((sp.Matrix([[1]]) * (sv * sp.eye(1) - sp.Matrix([[-1 / tau]])).inv()
                        * sp.Matrix([[1 / tau]]))[0, 0])


def friction_slip(values: dict[str, float], speed: float, level_m: float) -> float:
    """Friction on the motor shaft of (2) in slip, motor and plate (through N_g), with the motor's level
    ``level_m`` between its Coulomb and static values (break-away): the hardware's friction model."""
    sign = 1.0 if speed > 0 else -1.0
    plate_speed = speed / values["N_g"]
    plate = values["T_coulomb_a"] * sign + values["b_viscous_a"] * plate_speed
    return level_m * sign + values["b_viscous_m"] * speed + plate / values["N_g"]


def lumped_friction(values: dict[str, float], speed: float) -> float:
    """The friction (17) at its nominal lumped values: (T_cm + T_ca / N_g) sgn + (b_m + b_a / N_g^2) omega."""
    sign = 1.0 if speed > 0 else -1.0
    coulomb = values["T_coulomb_m"] + values["T_coulomb_a"] / values["N_g"]
    return coulomb * sign + (values["b_viscous_m"] + values["b_viscous_a"] / values["N_g"] ** 2) * speed


def worst_friction_residual(values: dict[str, float], speeds: int = 41, levels: int = 21) -> float:
    """max |friction (2) - lumped (17)| over the admissible set: sliding speeds up to the no-load speed both ways,
    the motor's friction level anywhere in [T_coulomb, T_static] (a grid; the residual is affine in the level,
    so the end points are on it)."""
    top = values["V_max"] * values["k_t"] / values["R_m"] / (values["k_t"] * values["k_m"] / values["R_m"])
    worst = 0.0
    for i in range(speeds):
        speed = top * ((i + 1) / speeds) * (1 if i % 2 else -1)
        for j in range(levels):
            level = values["T_coulomb_m"] + (values["T_static_m"] - values["T_coulomb_m"]) * j / (levels - 1)
            worst = max(worst, abs(friction_slip(values, speed, level) - lumped_friction(values, speed)))
    return worst


@derived
def friction_speed_slope() -> sp.Expr:
    """|d T_f / d omega| of the hardware friction (2) in slip (motor + plate through N_g), by differentiation."""
    speed = sp.Symbol("omega_s", positive=True)
    friction = (s.T_coulomb_m + s.b_viscous_m * speed
                + (s.T_coulomb_a + s.b_viscous_a * speed / s.N_g) / s.N_g)
    return sp.diff(friction, speed)


@derived
def reaction_stiffness_from_layer() -> sp.Expr:
    """r(mu) from (10) directly: the gear-train torque T_a / N_g of (4) on the plate layer's slow manifold, per
    motor angle."""
    _, manifold = plate_layer()
    torque = s.k_a * (s.theta_m / s.N_g - manifold) / s.N_g
    return sp.cancel(torque / s.theta_m)


def static_residuals(theta_a: sp.Expr, force: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """The residuals of (9) F_n = k_p beta theta_a and of (12) beta F_n = T_a + mu R_c F_n with (4) written out,
    for a plate angle and a normal force (of theta_m)."""
    transmission = s.k_a * (s.theta_m / s.N_g - theta_a)
    return force - s.k_p * s.beta * theta_a, s.beta * force - transmission - s.mu * s.R_c * force


# --- the torque layer (T1)-(T7) --------------------------------------------------------------------------------


@derived
def torque_ratio_from_layer() -> sp.Expr:
    """a(mu) from (10) directly: the gear-train torque T_a / N_g of (4) on the plate layer's slow manifold over the
    clutch torque mu R_c F_n of (6), F_n = k_p beta theta_a of (9), both written out here; theta_m cancels."""
    _, manifold = plate_layer()
    motor_side = s.k_a * (s.theta_m / s.N_g - manifold) / s.N_g
    clutch = s.mu * s.R_c * s.k_p * s.beta * manifold
    return sp.factor(sp.cancel(motor_side / clutch))


@derived
def clutch_torque_on_layer() -> sp.Expr:
    """T_c(theta_m) = mu R_c k_p beta theta_a on the slow manifold of (10), theta_m counted from the contact point."""
    _, manifold = plate_layer()
    return sp.expand(s.mu * s.R_c * s.k_p * s.beta * manifold)


@derived
def input_speed_after_a_sample() -> sp.Expr:
    """w_in(T_s) of J_in dw/dt = T_src - T_c (D1) from w_in(0) = w_0, both torques held: dsolve."""
    time = sp.Symbol("time", positive=True)
    speed = sp.Function("w")
    inertia, source, clutch, start = (real(n) for n in ("J_in", "T_src", "T_c", "w_0"))
    ode = sp.Eq(inertia * speed(time).diff(time), source - clutch)
    solution = sp.dsolve(ode, speed(time), ics={speed(0): start}).rhs
    return sp.expand(solution.subs(time, s.T_s))


@derived
def armature_voltage() -> sp.Expr:
    """u of the armature (1a), L_m di/dt + R_m i + k_m omega = u, solved for u, in the symbols i, di_dt, omega."""
    current, slope, speed = real("i"), real("di_dt"), real("omega")
    equation = fm.full_model().motor_electrical
    moving = equation.subs({fm.i_m.diff(s.t): slope}).subs({fm.i_m: current, fm.omega_m_t: speed})
    (voltage,) = sp.solve(moving, s.u)
    return sp.expand(voltage)


def moving_motor_torque(closing: bool) -> sp.Expr:
    """The motor torque of a motor moving against a slipping pack that carries T_c: the reaction a(mu) T_c of the
    slow manifold of (10) through a gear that costs 1 / eta_forward of it driving the load (closing) and returns
    eta_back of it driven back (opening), plus the Coulomb level of (2) in the direction of motion, c (1 + h)
    closing and -c (1 - h) opening (their mean h c), in the symbols T_c, c, h."""
    clutch, coulomb, hysteresis = real("T_c"), real("c"), real("h")
    reaction = torque_ratio_from_layer() * clutch
    if closing:
        return reaction / s.eta_forward + coulomb * (1 + hysteresis)
    return reaction * s.eta_back - coulomb * (1 - hysteresis)
