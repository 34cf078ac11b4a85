"""The discrete-time step of the ASMC-DOB controller at T_s, eqs (21)-(47): its stages (regressors, DOB, control,
adaptation), the controller state they read and commit, and the re-acquisition of a rejected position.

The stages are printed into the generated C and NumPy step (:func:`discrete_stages`, :func:`reacquisition_stage`);
the templates add the control flow (faults, modes, variant). They are built from the continuous law
(:mod:`.law`), the safety layer's limits (:mod:`.safety`) and the sampling of :mod:`.discretization`.

Design decisions the paper leaves open, with their reasons:

- DOB realization: P_n^-1 needs d omega / dt; Q(s) s omega = (omega - Q omega) / tau_q is proper, so the DOB
  filters the nominal-input part without the acceleration through Q and takes the acceleration as the
  derivative of the Q-filtered speed. Its nominal model uses the current estimates (r_hat, phi_hat), and its
  input and speed paths are aligned at the sample level (:func:`.discretization.dob_alignment`).
- Adaptation: forward Euler followed by projection onto the bounds, with the DOB attribution terms of
  :func:`.law.dob_attribution_rates`.
- Saturation: adaptation is frozen in a sample where the command saturates (the error then is not caused by
  the parameters; adapting would wind the estimates up).
- Recovery: samples rejected as jumps form a track while consecutive ones are within jump_max; after
  :func:`.safety.reacquire_samples` of them the position is re-acquired, every filter of the step reset to its
  fixed point on the track (:func:`reacquisition_stage`), the adapted estimates kept. Without it one implausible
  first sample (or a large move after a long fault) made every later sample a jump.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import friction_estimate
from . import symbols as s
from .cache import derived
from .law import (
    J_bar,
    K,
    adaptation_rates,
    control_law,
    d_hat,
    ddtheta_md,
    dob_attribution_rates,
    dtheta_md,
    filtered_error,
    omega,
    p_gain,
    phi0_hat,
    phi1_hat,
    phi2_hat,
    r_hat,
    reference_acceleration,
    saturation,
    theta_md,
    z,
)
from .safety import reference_limits, voltage_limits


@dataclass(frozen=True)
class Stage:
    """A block of the discrete step: local outputs in order, each a sympy expression of earlier values."""

    name: str
    equations: str
    outputs: tuple[tuple[str, sp.Expr], ...]
    description: str


def state(name: str) -> sp.Symbol:
    """A field of the controller state (``c->name`` in C, ``c.name`` in NumPy), value before this sample."""
    return s.real(f"state_{name}")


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
    a_omega, a_q = s.real("a_omega"), s.real("a_q")
    theta_contact, omega_eps = s.real("theta_m_contact"), s.real("omega_eps")
    model_on, dob_on, adapt_gate, engage_gate = (s.real(n) for n in ("model_on", "dob_on", "adapt_gate",
                                                                   "engage_gate"))
    elapsed = s.real("elapsed")  # samples since the last good one (1 without faults)

    def speed_path(name: str, value: sp.Expr) -> sp.Expr:
        """The speed estimate's low-pass (ZOH, tau_omega), also applied to the DOB's input and contact paths."""
        return state(name) + a_omega * (value - state(name))

    limited = {theta_md: s.real("theta_md_l"), dtheta_md: s.real("dtheta_md_l"), ddtheta_md: s.real("ddtheta_md_l")}
    regressors = (
        *reference_limits(),
        ("v_raw", (s.theta_m - state("theta_prev")) / (s.T_s * elapsed)),  # mean speed over the last sample
        ("omega_hat", speed_path("omega_hat", s.real("v_raw"))),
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
    omega_mid, theta_c_mid, s_omega_mid = s.real("omega_mid"), s.real("theta_c_path_new"), s.real("s_omega_path_new")
    raw_mid = (s.real("v_raw") + state("v_prev")) / 2
    nominal = ((phi1_hat * s_omega_mid + phi2_hat * omega_mid + phi0_hat + r_hat * theta_c_mid) / p_gain
               - s.real("u_path_new"))
    estimates = {r_hat: state("r_hat"), phi1_hat: state("phi1_hat"), phi2_hat: state("phi2_hat"),
                 phi0_hat: state("phi0_hat")}
    omega_f_new = s.real("omega_f_new")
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
            s.real("g_f_new") + J_bar * (omega_f_new - state("omega_f")) / (p_gain * s.T_s), -s.V_max), s.V_max)),
    )
    law = control_law()
    model_part = sp.expand((law + d_hat) * p_gain - K * z)  # J_bar domega_mr + Y theta_hat + M sat(z)
    if model_part.has(d_hat) or model_part.has(z):
        raise AssertionError(f"the law is not K z + model terms - d_hat: {law}")
    u_star = ((K * z + model_on * model_part) / p_gain - d_hat).subs(estimates).subs(d_hat, s.real("d_hat_new"))
    control = (
        ("u_star", u_star),
        *voltage_limits(state("u_prev")),
    )
    rates = adaptation_rates()
    composite = dob_attribution_rates()
    filtered = {d_hat: s.real("d_hat_new"), s.real("theta_c_f"): s.real("theta_c_f_new"),
                s.real("s_omega_f"): s.real("s_omega_f_new"), s.real("omega_f"): s.real("omega_f_new")}

    def euler_projected(name: str, gate: sp.Symbol, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
        rate = rates[name].subs(estimates) + composite[name].subs(filtered)
        return sp.Min(sp.Max(state(name) + s.T_s * gate * rate, lower), upper)

    adaptation = (
        ("r_hat_new", euler_projected("r_hat", engage_gate, s.real("r_min"), s.real("r_max"))),
        ("phi1_hat_new", euler_projected("phi1_hat", adapt_gate, s.real("phi1_min"), s.real("phi1_max"))),
        ("phi2_hat_new", euler_projected("phi2_hat", adapt_gate, s.real("phi2_min"), s.real("phi2_max"))),
        ("phi0_hat_new", euler_projected("phi0_hat", s.real("offset_gate"), -s.real("phi0_max"), s.real("phi0_max"))),
        ("mu_hat_new", friction_estimate.mu_in_range().subs(s.r_hat, s.real("r_hat_new"))),
    )
    return (
        Stage("regressors", "(21), (22)", regressors, "speed estimate, contact and friction regressors, z"),
        Stage("dob", "(45)-(47)", dob, "disturbance observer, exact ZOH Q-filter"),
        Stage("control", "(23)-(24)", control, "control law and voltage saturation"),
        Stage("adaptation", "(30), (32), (33), (44)", adaptation, "Euler step of the adaptation laws, projection"),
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
        s.theta_m: theta_track, state("theta_prev"): theta_track, s.real("v_raw"): v_track,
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
        fixed[unknown] = fixed[s.real(commit[name])] = value
    for name in ("theta_prev", "v_prev", "u_prev2", "d_hat"):
        values[name] = on_track(s.real(commit[name]))
    return Stage("reacquisition", "(46)-(47), Sec. IV-A",
                 tuple((name, values[name]) for name in REACQUIRED_FIELDS),
                 "re-acquisition of a rejected position: every filter at its fixed point on the track")
