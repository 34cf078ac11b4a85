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
  :mod:`.controller`): rho / regressor_ref^2, the same rate from the DOB's prediction error.

The reference regressors are theta_ref = theta_m_contact / 4 (the compression of a quarter free stroke, about
1.5 kN on the reference hardware), 1 for the friction sign, and omega_ref = lambda theta_m_contact / 10 (a free
stroke in ten loop time constants).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from . import engagement, reduction, time_scales
from . import symbols as s
from .cache import derived


@dataclass(frozen=True)
class Gain:
    """A gain of ``[controller]``: TOML ``key``, parameter ``field``, SI unit, default (sympy), equations."""

    key: str
    field: str
    unit: str
    default: sp.Expr
    equations: str
    description: str
    sign: str = "positive"

    @property
    def symbol(self) -> sp.Symbol:
        return gain_symbol(self.field)


def gain_symbol(field: str) -> sp.Symbol:
    return sp.Symbol(field, real=True)


@dataclass(frozen=True)
class GainSpec:
    """The names of a gain without its default: TOML ``key``, parameter ``field``, SI unit, equations, sign rule."""

    key: str
    field: str
    unit: str
    equations: str
    description: str
    sign: str = "positive"


#: The gains of :func:`gains` without their SymPy defaults, in the same order: what parsing a hardware file needs
#: to know the keys of ``[controller]`` without building the derivation (a test checks it against :func:`gains`).
GAIN_SPECS: tuple[GainSpec, ...] = (
    GainSpec("lambda", "lambda_z", "1/s", "(21)", "bandwidth of the filtered error z = de + lambda e"),
    GainSpec("K", "K_z", "N*m*s/rad", "(24b)", "feedback gain on z"),
    GainSpec("M", "M_z", "N*m", "(23), (36)", "switching gain, M >= |p d_h|"),
    GainSpec("sigma", "sigma_z", "rad/s", "(29)", "boundary-layer width of sat(z)"),
    GainSpec("delta", "delta_z", "rad/s", "(29)", "approximation margin of sat(z)"),
    GainSpec("tau_omega", "tau_omega", "s", "Sec. IV-A",
             "time constant of the pseudo-differentiation that estimates the motor speed"),
    GainSpec("adaptation_rate", "rho_adapt", "1/s", "(30)-(33)",
             "target convergence rate of the estimates, used by the default adaptation gains"),
    GainSpec("epsilon", "epsilon_r", "N*m/rad**3", "(30)", "adaptation gain of r_hat"),
    GainSpec("delta_1", "delta_1", "N*m/rad", "(32)", "adaptation gain of phi_1_hat"),
    GainSpec("delta_2", "delta_2", "N*m*s**2/rad**3", "(33)", "adaptation gain of phi_2_hat"),
    GainSpec("delta_0", "delta_0", "N*m/rad", "(2), (32)", "adaptation gain of the friction offset phi0_hat"),
    GainSpec("epsilon_dob", "epsilon_dob", "1/(rad**2*s)", "(30), (46)",
             "gain of the DOB attribution term in r_hat's law (0 disables it)", "nonnegative"),
    GainSpec("delta_1_dob", "delta_1_dob", "1/s", "(32), (46)",
             "gain of the DOB attribution term in phi1_hat's law (0 disables it)", "nonnegative"),
    GainSpec("delta_2_dob", "delta_2_dob", "s/rad**2", "(33), (46)",
             "gain of the DOB attribution term in phi2_hat's law (0 disables it)", "nonnegative"),
    GainSpec("delta_0_dob", "delta_0_dob", "1/s", "(2), (46)",
             "gain of the DOB attribution term in phi0_hat's law (0 disables it)", "nonnegative"),
)


@derived
def gains() -> tuple[Gain, ...]:
    """The gains in dependency order; each default may use the hardware symbols and the gains before it."""
    model = reduction.reduced_model()
    lam, K, M, sigma, rho = (gain_symbol(n) for n in ("lambda_z", "K_z", "M_z", "sigma_z", "rho_adapt"))
    free_stroke_angle = engagement.contact_angle().subs(s.beta, 2 * s.r_p * sp.tan(s.alpha))
    theta_ref = free_stroke_angle / 4
    omega_ref = lam * free_stroke_angle / 10
    rho_value = lam / 20
    return (
        Gain("lambda", "lambda_z", "1/s", sp.Min(1 / (20 * s.T_s), time_scales.plate_mode_rate() / 10), "(21)",
             "bandwidth of the filtered error z = de + lambda e"),
        Gain("K", "K_z", "N*m*s/rad", 4 * lam * model.J_bar, "(24b)", "feedback gain on z"),
        Gain("M", "M_z", "N*m", sp.Rational(5, 4) * high_frequency_disturbance(), "(23), (36)",
             "switching gain, M >= |p d_h|"),
        Gain("sigma", "sigma_z", "rad/s", M / K, "(29)", "boundary-layer width of sat(z)"),
        Gain("delta", "delta_z", "rad/s", sigma / 10, "(29)", "approximation margin of sat(z)"),
        Gain("tau_omega", "tau_omega", "s", sp.Max(2 * s.T_s, 1 / (10 * lam)), "Sec. IV-A",
             "time constant of the pseudo-differentiation that estimates the motor speed"),
        Gain("adaptation_rate", "rho_adapt", "1/s", rho_value, "(30)-(33)",
             "target convergence rate of the estimates, used by the default adaptation gains"),
        Gain("epsilon", "epsilon_r", "N*m/rad**3", rho * K / theta_ref**2, "(30)", "adaptation gain of r_hat"),
        Gain("delta_1", "delta_1", "N*m/rad", rho * K, "(32)", "adaptation gain of phi_1_hat"),
        Gain("delta_2", "delta_2", "N*m*s**2/rad**3", rho * K / omega_ref**2, "(33)", "adaptation gain of phi_2_hat"),
        Gain("delta_0", "delta_0", "N*m/rad", rho * K, "(2), (32)", "adaptation gain of the friction offset phi0_hat"),
        Gain("epsilon_dob", "epsilon_dob", "1/(rad**2*s)", rho / theta_ref**2, "(30), (46)",
             "gain of the DOB attribution term in r_hat's law (0 disables it)", "nonnegative"),
        Gain("delta_1_dob", "delta_1_dob", "1/s", rho, "(32), (46)",
             "gain of the DOB attribution term in phi1_hat's law (0 disables it)", "nonnegative"),
        Gain("delta_2_dob", "delta_2_dob", "s/rad**2", rho / omega_ref**2, "(33), (46)",
             "gain of the DOB attribution term in phi2_hat's law (0 disables it)", "nonnegative"),
        Gain("delta_0_dob", "delta_0_dob", "1/s", rho, "(2), (46)",
             "gain of the DOB attribution term in phi0_hat's law (0 disables it)", "nonnegative"),
    )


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
    return {spec.field: gain_symbol(spec.field) for spec in GAIN_SPECS}


def default_values(hardware_values: dict[str, float], given: dict[str, float]) -> dict[str, float]:
    """Every gain: the given ones, the rest from their default formulas, in order (53-bit results).

    A default that is not a finite real on this hardware (a division by a zero free stroke ``plate.gap``, an
    underflow of a tiny ``lambda``, ...) is refused with a HardwareError naming the gain and its zero inputs.
    """
    numbers = {sym: sp.Float(hardware_values[name], 30) for name, sym in s.HARDWARE_SYMBOLS.items()}
    values: dict[str, float] = {}
    for gain in gains():
        if gain.field in given:
            values[gain.field] = given[gain.field]
        else:
            given_numbers = {gain_symbol(k): sp.Float(v, 30) for k, v in values.items()}
            try:
                value = gain.default.evalf(30, subs={**numbers, **given_numbers})  # one evaluation, not two subs
            except (ZeroDivisionError, OverflowError, ValueError):  # a zero or extreme input: substitute exactly
                value = sp.N(gain.default.subs(numbers).subs(given_numbers), 30)
            values[gain.field] = _finite_default(gain, value, {**hardware_values, **values})
    return values


def _finite_default(gain: Gain, value: sp.Expr, inputs: dict[str, float]) -> float:
    number = float(value) if value.is_real and value.is_finite else math.nan
    if math.isfinite(number) and (number > 0.0 or (number == 0.0 and gain.sign == "nonnegative")):
        return number
    from seca.hardware import FIELDS, HardwareError

    keys = {spec.field: spec.qualified_key for spec in FIELDS} | {g.field: f"controller.{g.key}" for g in gains()}
    zeros = sorted(keys[name] for name in (str(sym) for sym in gain.default.free_symbols)
                   if name in inputs and name in keys and inputs[name] == 0.0)
    cause = f" ({', '.join(zeros)} = 0)" if zeros else ""
    raise HardwareError(f"controller.{gain.key}", "finite default",
                        f"the default {gain.description} is {number!r} on this hardware{cause}, not a finite "
                        f"positive number; set controller.{gain.key} in the hardware file")
