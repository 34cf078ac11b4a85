"""The registry of derived relations that reach generated code.

A relation is registered once here, as an :class:`ExportedFunction` (a sympy expression of its arguments and of
parameter fields) or a :class:`DerivedConstant` (a field of ``seca_params_t`` computed at generation time); every
backend (C99 double/float, NumPy) and every test reads this registry, so a new relation reaches them all.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import constants, engagement, friction_estimate, reduction, torque
from . import full_model as fm
from . import symbols as s
from .cache import derived
from .gains import gain_symbols


@dataclass(frozen=True)
class Argument:
    """A function argument: its symbol, unit, meaning, and its admissible closed interval (None: unbounded).

    The bounds are expressions of parameter fields; outside them (or for a non-finite value) the C function
    returns NaN and the NumPy function raises ``ValueError`` naming the argument and the rule.
    """

    symbol: sp.Symbol
    unit: str
    description: str
    lower: sp.Expr | None = None
    upper: sp.Expr | None = None

    @property
    def name(self) -> str:
        return self.symbol.name


@dataclass(frozen=True)
class ExportedFunction:
    """A pure function of (arguments, parameters), generated as ``seca_<name>`` in C and ``<name>`` in NumPy."""

    name: str
    title: str
    equations: str
    arguments: tuple[Argument, ...]
    expression: sp.Expr
    unit: str
    description: str


@dataclass(frozen=True)
class DerivedConstant:
    """A parameter field computed from the hardware at generation time (``expression`` in hardware symbols)."""

    symbol: sp.Symbol
    expression: sp.Expr
    unit: str
    equations: str
    description: str

    @property
    def name(self) -> str:
        return self.symbol.name


def _const(name: str, expression: sp.Expr, unit: str, equations: str, text: str) -> DerivedConstant:
    return DerivedConstant(sp.Symbol(name, real=True), expression, unit, equations, text)


@derived
def derived_constants() -> tuple[DerivedConstant, ...]:
    """Derived fields of ``seca_params_t``, in dependency order (each may use the ones before it)."""
    return (*_model_constants(), *(_const(*row) for row in constants.controller_constants()),
            *(_const(*row) for row in torque.torque_constants()))


@derived
def _model_constants() -> tuple[DerivedConstant, ...]:
    """The constants of the model (8), (15b), (19a)-(19d): the first of :func:`derived_constants`, which the
    physical rules of ``seca validate`` need without the controller's."""
    model = reduction.reduced_model()
    beta_value = fm.beta_definition()
    return (
        DerivedConstant(s.beta, beta_value, "m/rad", "(8)", "wedge stroke per plate angle, x_p = beta theta_a"),
        DerivedConstant(s.w, reduction.w_definition(), "N*m/rad", "(19a)",
                        "reaction stiffness of a rigid wedge, the upper limit of r(mu)"),
        _const("J_m_bar", model.J_bar, "kg*m**2", "(19a)", "equivalent inertia on the motor shaft"),
        _const("p_gain", model.p, "N*m/V", "(19b)", "input gain p = k_t / R_m"),
        _const("q_damping", model.q, "N*m*s/rad", "(19c)", "electrical + viscous damping q"),
        _const("theta_m_contact", engagement.contact_angle(), "rad", "(8), (9)",
               "motor angle from the open position at which the disks touch"),
        _const("xi_min", reduction.xi(s.mu_max), "m/rad", "(15b)",
               "xi(mu_max) > 0: the smallest wedge margin over the admissible mu range"),
        _const("r_min", reduction.reaction_stiffness(s.mu_max), "N*m/rad", "(19d)",
               "r(mu_max): lower bound of the reaction stiffness r over [mu_min, mu_max]"),
        _const("r_max", reduction.reaction_stiffness(s.mu_min), "N*m/rad", "(19d)",
               "r(mu_min): upper bound of the reaction stiffness r over [mu_min, mu_max]"),
    )


def _mu_argument(symbol: sp.Symbol = s.mu) -> Argument:
    return Argument(symbol, "1", "disk friction coefficient", s.mu_min, s.mu_max)


@derived
def static_functions() -> tuple[ExportedFunction, ...]:
    """The static relations of the API (docs/api.md), derived in :mod:`.reduction`, :mod:`.friction_estimate`,
    :mod:`.engagement`."""
    r_min, r_max = (sp.Symbol(name, real=True) for name in ("r_min", "r_max"))
    theta = Argument(s.theta_m, "rad", "motor angle counted from the contact point (paper convention)")
    return (
        ExportedFunction("xi", "xi(mu)", "(15b)", (_mu_argument(),), reduction.xi(s.mu), "m/rad",
                         "net wedge lever beta - mu R_c; > 0 means no self-locking"),
        ExportedFunction("normal_force_gain", "Phi(mu)", "(16b)", (_mu_argument(),),
                         reduction.normal_force_gain(s.mu), "N/rad",
                         "normal force per motor angle from the contact point, F_n = Phi(mu) theta_m (16a)"),
        ExportedFunction("reaction_stiffness", "r(mu)", "(19d)", (_mu_argument(),),
                         sp.Min(sp.Max(reduction.reaction_stiffness(s.mu), r_min), r_max), "N*m/rad",
                         "motor-side reaction torque per motor angle in contact, r(mu) theta_m of (18) "
                         "(clamped to [r_min, r_max], its exact range, so that mu(r(mu)) is defined at both ends)"),
        ExportedFunction("plate_angle", "theta_a(mu, theta_m)", "(14)", (_mu_argument(), theta),
                         reduction.plate_angle(s.mu, s.theta_m), "rad",
                         "actuation-plate angle for a motor angle, both from the contact point"),
        ExportedFunction("mu_from_reaction_stiffness", "mu(r)", "(25)",
                         (Argument(s.r_hat, "N*m/rad", "reaction stiffness r", r_min, r_max),),
                         friction_estimate.mu_in_range(), "1",
                         "the friction coefficient whose reaction stiffness r(mu) is r: (25) inverted "
                         "(clamped to [mu_min, mu_max] against rounding at the end points)"),
        ExportedFunction("mu_hat_rate", "d mu_hat / dt", "(39)-(44)",
                         (_mu_argument(s.mu_hat),
                          Argument(s.r_hat_rate, "N*m/(rad*s)", "rate of the reaction-stiffness estimate")),
                         friction_estimate.mu_hat_rate(), "1/s",
                         "rate of mu_hat that keeps r(mu_hat) = r_hat, by the chain rule"),
        ExportedFunction("motor_angle_for_force", "theta_md(mu, F_nd)", "(4), (9), (12), (16b)",
                         (_mu_argument(), Argument(s.F_nd, "N", "desired normal force", sp.Integer(0), None)),
                         engagement.motor_angle_for_force(), "rad",
                         "desired motor angle from the open position for a desired normal force, gap included"),
    )


def input_symbols() -> dict[str, sp.Symbol]:
    """The fields read from the hardware file: the hardware keys, then the gains (given or defaulted)."""
    fields = dict(s.HARDWARE_SYMBOLS)
    fields.update(gain_symbols())
    return fields


def parameter_symbols() -> dict[str, sp.Symbol]:
    """Every field of ``seca_params_t`` by name: the hardware keys, the gains, then the derived constants."""
    fields = input_symbols()
    fields.update({c.name: c.symbol for c in derived_constants()})
    return fields


def derived_constant_of(symbol: sp.Symbol) -> DerivedConstant:
    """The derived constant of a symbol (the model's found without deriving the controller's); KeyError if none."""
    for listing in (_model_constants, derived_constants):
        by_symbol = {constant.symbol: constant for constant in listing()}
        if symbol in by_symbol:
            return by_symbol[symbol]
    raise KeyError(symbol)
