"""The safety layer's limits (docs/controller.md, "Safety layer"), each derived from the hardware: the reference
limits (18), the voltage saturation (1a) and its rate and stroke limits, the fault and safe-state windows, and the
re-acquisition track length (Sec. IV-A).
"""

from __future__ import annotations

import sympy as sp

from . import reduction
from . import symbols as s
from .gains import gain_symbol
from .law import ddtheta_md, dtheta_md, theta_md


def reference_limits() -> tuple[tuple[str, sp.Expr], ...]:
    """The reference the law uses, limited (:func:`safety_constants`): theta_md to [theta_m_min, theta_md_max]
    (the force limit), dtheta_md to the no-load speed, ddtheta_md to the stall acceleration. A reference beyond them
    is broken (no motor follows it); the template reports the sample as DEGRADED (reason REFERENCE)."""
    def clamp(value: sp.Expr, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
        return sp.Min(sp.Max(value, lower), upper)

    omega_max, accel_max = s.real("omega_ref_max"), s.real("accel_ref_max")
    return (
        ("theta_md_l", clamp(theta_md, s.real("theta_m_min"), s.real("theta_md_max"))),
        ("dtheta_md_l", clamp(dtheta_md, -omega_max, omega_max)),
        ("ddtheta_md_l", clamp(ddtheta_md, -accel_max, accel_max)),
    )


def voltage_limits(previous: sp.Expr) -> tuple[tuple[str, sp.Expr], ...]:
    """u from u_star (23): saturated to +-V_max (1a), rate-limited to ``previous`` +- du_max (``previous``: u_k-1,
    the voltage of the last sample), and cut towards a stroke limit: at or beyond theta_m_max no closing voltage
    (u <= 0), at or below theta_m_min no opening one (u >= 0)."""
    u_sat, u_rate, du_max = s.real("u_sat"), s.real("u_rate"), s.real("du_max")
    return (
        ("u_sat", sp.Min(sp.Max(s.real("u_star"), -s.V_max), s.V_max)),
        ("u_rate", sp.Min(sp.Max(u_sat, previous - du_max), previous + du_max)),
        ("u", sp.Piecewise((sp.Min(u_rate, 0), s.theta_m >= s.real("theta_m_max")),
                           (sp.Max(u_rate, 0), s.theta_m <= s.real("theta_m_min")), (u_rate, True))),
    )


def reacquire_samples() -> sp.Expr:
    """N, the length of a consistent track after which the position is re-acquired: 1 + ceil(3 tau_omega / T_s).

    A track is a run of finite samples rejected by the jump rule whose consecutive differences are each within
    jump_max (twice the no-load travel per sample, Sec. IV-A). It is accepted when it has lasted three time
    constants of the speed estimate: the horizon over which the controller's own speed estimate forgets the old
    position (e^-3 = 5 %). tau_omega >= T_s (a validated rule), so N >= 4: the track's speed comes from a
    difference that is itself preceded by consistent ones.
    """
    return 1 + sp.ceiling(3 * gain_symbol("tau_omega") / s.T_s)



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
      (no count change), u_anchor, by more than v_frozen + f_hold (|u_anchor| + v_frozen): v_frozen = 4 phi0_max
      / p + V_max / 32 (twice the static breakaway band of (2) at twice its nominal level, plus a floor), f_hold =
      (1 / eta_f - eta_b) / eta_b the gear's load-dependent friction band per held voltage (a motor at rest under
      the reaction T_r = T_a / N_g stays at rest while k_t i lies in [T_r - T_static - (1 - eta_b) T_r, T_r +
      T_static + (1 / eta_f - 1) T_r]; with T_r <= (p |u_anchor| + T_static) / eta_b the band is at most
      2 T_static / p + f_hold (|u_anchor| + T_static / p) volts wide: a stall under load is no frozen encoder),
      and the count has not changed for frozen_samples = 1 +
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
    p, q, J_bar, r_min = (s.real(n) for n in ("p_gain", "q_damping", "J_m_bar", "r_min"))
    phi0_max, phi1_max, phi2_min, phi2_0 = (s.real(n) for n in ("phi0_max", "phi1_max", "phi2_min", "phi2_0"))
    theta_contact, theta_max, v_open = s.real("theta_m_contact"), s.real("theta_m_max"), s.real("v_open")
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
        ("theta_md_max", theta_contact + sp.Max(0, p * s.V_max - s.real("phi1_0")) / s.real("r_max"), "rad",
         "(18), (19d)", "reference stroke limit (the force limit): the motor angle at which V_max holds the "
         "stiffest reaction r_max against the nominal friction, so every admissible mu reaches it"),
        ("du_max", s.V_max * s.T_s / (s.T_s + tau_e), "V", "(1a)",
         "voltage-rate limit per sample, V_max T_s / (T_s + L_m / R_m)"),
        ("v_frozen", 4 * phi0_max / p + s.V_max / 32, "V", "(2)",
         "voltage change without a count change that marks a frozen encoder or a stuck motor, unloaded"),
        ("hold_band_fraction", (1 / s.eta_forward - s.eta_back) / s.eta_back, "1", "(1b), (2)",
         "the gear's load-dependent friction band per volt held at rest, (1 / eta_f - eta_b) / eta_b: the voltage "
         "change without a count change grows by it times (|u_anchor| + v_frozen)"),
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
