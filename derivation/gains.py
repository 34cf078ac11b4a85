"""Controller gains of the ASMC-DOB design, eqs (21)-(47), with defaults derived from the hardware.

Each gain can be set in the hardware file's ``[controller]`` section; a gain left out gets the default below,
a formula of the hardware (and of the gains before it), so that a hardware change gives sensible gains without
hand tuning. The rationale of each default:

- ``lambda`` (21): bandwidth of e given z, at most a tenth of the plate mode sqrt(k_a / J_a) (A2 keeps the
  plate quasi-static inside the loop band) and 20 samples per time constant: min(1 / (20 T_s), omega_a / 10).
- ``K`` (24b): puts the z-loop pole K / J_bar at 4 lambda, so z settles before e does: K = 4 lambda J_bar.
- ``M`` (23): the switching gain must dominate |p d_h| (36)-(37). The default is 1.25 times the estimate of
  :func:`high_frequency_disturbance`: the stiction excess T_fsm - T_cm that the velocity-only friction model (17)
  cannot represent (A3) plus the torque error of the neglected armature lag (A1), k_t (L_m / R_m) (du/dt) / R_m
  with du/dt = lambda V_max.
- ``sigma``, ``delta`` (29): the boundary layer where M sat(z) has slope M / (sigma + delta) ~ K: sigma = M / K,
  delta = sigma / 10.
- ``tau_omega``: the pseudo-differentiator's low-pass, a decade above the loop: max(2 T_s, 1 / (10 lambda)).
- ``epsilon`` (30), ``delta_1`` (32), ``delta_2`` (33): the quasi-static error z ~ (parameter error x regressor) / K
  makes each estimate converge at the rate (gain x regressor^2 / K); the defaults give the rate rho = lambda / 20
  (twenty loop time constants) at the reference regressors below.
- ``epsilon_dob``, ``delta_1_dob``, ``delta_2_dob``: the gains of the DOB attribution terms (see
  :mod:`.law`): rho / regressor_ref^2, the same rate from the DOB's prediction error.

- ``tau_torque`` (T1): the clutch-torque observer differentiates a shaft speed as the DOB differentiates the motor's,
  so it takes the Q-filter's time constant: tau_q.
- ``mu_memory`` (T3): the torque-ratio fit forgets over fifty observer time constants (0.8 s on the reference
  hardware, a period of a dithered request and a few of SLIP-READY's): 50 tau_torque. The lining's mu fades as the
  pack heats (1-1.5 %/s on heavy-duty's engagement, 140 kJ), and the fit lags a drift by about its rate times the
  memory: 100 tau_torque left mu_T 4.7-5.5 % above heavy-duty's lining, 50 leaves 2.0-3.5 % (the rated mu then
  7-10 % off: the lining is not the rated one; docs/simulation.md).
- ``touch_rate`` (T4): the touch-point integral below the observer and the reference filter, which lag it: half
  the rate at which it rang with a dithered request (6.25 1/s on the reference hardware, 1 / (10 tau_torque)), a
  gain margin of 2: 1 / (20 tau_torque), 3.1 1/s (the engagement's held-torque offset at 0.3 mm of wear within
  2.4 %; 1 / (30 tau_torque) left 6.6 % at mu = 0.41, the rms in slip 0 to 2 points lower).
- ``slip_min`` (T3), (T4): one turn of slip in a hundred observer time constants, 2 pi / (100 tau_torque)
  (3.9 rad/s, 37 rpm, on the reference hardware): above it the pack slips and transmits mu R_c F_n; nearer
  lock-up it may stick.
- ``touch_search`` (T4): until the pack first carries a quarter of the request in an ENGAGE there is no torque to
  feed back, only a gap to close: the touch integral runs at twice touch_rate there (at 0.3 mm of wear compact's
  held torque -5.6 % with 1, -1.3 % with 2; 4 overshot at first contact, the rms in slip up to 7 points).
- ``lockup_margin`` (T5): a locked pack's capacity held at 6/5 of the torque it carries (a 20 % margin, that of a
  clutch's clamp-load reserve against the driveline's torque swings) so that a falling request does not let it
  slip again.

The reference regressors are theta_ref = theta_m_contact / 4 (the compression of a quarter free stroke, about
1.5 kN on the reference hardware), 1 for the friction sign, and omega_ref = lambda theta_m_contact / 10 (a free
stroke in ten loop time constants).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from seca.hardware.fields import GAIN_FIELDS, FieldSpec

from . import engagement, reduction, time_scales
from . import symbols as s
from .cache import derived


@dataclass(frozen=True)
class Gain:
    """A gain of ``[controller]``: its key (:class:`~seca.hardware.fields.FieldSpec`) and its default (sympy)."""

    spec: FieldSpec
    default: sp.Expr

    @property
    def key(self) -> str:
        return self.spec.key

    @property
    def field(self) -> str:
        return self.spec.field

    @property
    def unit(self) -> str:
        return self.spec.unit

    @property
    def equations(self) -> str:
        return self.spec.equations

    @property
    def description(self) -> str:
        return self.spec.description

    @property
    def sign(self) -> str:
        return self.spec.sign

    @property
    def symbol(self) -> sp.Symbol:
        return gain_symbol(self.field)


def gain_symbol(field: str) -> sp.Symbol:
    return sp.Symbol(field, real=True)


@derived
def gains() -> tuple[Gain, ...]:
    """The gains in the order of :data:`~seca.hardware.fields.GAIN_FIELDS` (dependency order); each default may use
    the hardware symbols and the gains before it."""
    model = reduction.reduced_model()
    lam, K, M, sigma, rho = (gain_symbol(n) for n in ("lambda_z", "K_z", "M_z", "sigma_z", "rho_adapt"))
    free_stroke_angle = engagement.contact_angle().subs(s.beta, 2 * s.r_p * sp.tan(s.alpha))
    theta_ref = free_stroke_angle / 4
    omega_ref = lam * free_stroke_angle / 10
    rho_value = lam / 20
    defaults = {
        "lambda_z": sp.Min(1 / (20 * s.T_s), time_scales.plate_mode_rate() / 10),
        "K_z": 4 * lam * model.J_bar,
        "M_z": sp.Rational(5, 4) * high_frequency_disturbance(),
        "sigma_z": M / K,
        "delta_z": sigma / 10,
        "tau_omega": sp.Max(2 * s.T_s, 1 / (10 * lam)),
        "rho_adapt": rho_value,
        "epsilon_r": rho * K / theta_ref**2,
        "delta_1": rho * K,
        "delta_2": rho * K / omega_ref**2,
        "delta_0": rho * K,
        "epsilon_dob": rho / theta_ref**2,
        "delta_1_dob": rho,
        "delta_2_dob": rho / omega_ref**2,
        "delta_0_dob": rho,
        "tau_torque": s.tau_q,
        "mu_memory": 50 * gain_symbol("tau_torque"),
        "touch_rate": 1 / (20 * gain_symbol("tau_torque")),
        "slip_min": 2 * sp.pi / (100 * gain_symbol("tau_torque")),
        "touch_search": sp.Integer(2),
        "lockup_margin": sp.Rational(6, 5),
    }
    return tuple(Gain(spec, defaults[spec.field]) for spec in GAIN_FIELDS)


def high_frequency_disturbance() -> sp.Expr:
    """Estimate of |p d_h| (N m), the high-frequency torque the reduced model (18) leaves out, used for M.

    Stiction excess over Coulomb friction (A3, eq (2) vs (17)) plus the armature-lag torque error (A1): the
    reduced current (11) leads the true one by L_m / R_m, so with the command changing at lambda V_max per second
    the torque error is k_t L_m lambda V_max / R_m^2. An estimate over the operating envelope, not a bound.
    """
    lam = gain_symbol("lambda_z")
    return (s.T_static_m - s.T_coulomb_m) + s.k_t * s.L_m * lam * s.V_max / s.R_m**2


def gain_symbols() -> dict[str, sp.Symbol]:
    """The gains' parameter symbols by field, in the order of :func:`gains` (from the static table)."""
    return {spec.field: gain_symbol(spec.field) for spec in GAIN_FIELDS}


