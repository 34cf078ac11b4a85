"""Dimensional consistency (pint): the derived relations (14)-(44) in their physical units, the control law and
adaptation laws (23)-(33), (46) as consistent sums, and the generated discrete step (21)-(47) evaluated branch by
branch with each state field in the unit the header documents.
"""

from __future__ import annotations

import sympy as sp
from pint import DimensionalityError, Quantity

from seca.audit.obligations.base import AuditContext, Verdict
from seca.derivation import constants, exports
from seca.hardware.fields import FIELDS, GAIN_FIELDS
from seca.hardware.units import unit_registry


def _units() -> dict[str, object]:
    ureg = unit_registry()
    units: dict[str, object] = {spec.field: ureg(spec.unit) for spec in (*FIELDS, *GAIN_FIELDS)}
    units.update({k.name: ureg(k.unit) for k in exports.derived_constants()})
    return units


def _quantity(expression: sp.Expr, units: dict[str, object]) -> object:
    variables = sorted(expression.free_symbols, key=str)
    return sp.lambdify(variables, expression, "math")(*(1.3 * units[x.name] for x in variables))


def check_units_of_exports(ctx: AuditContext) -> Verdict:
    """The premise static relations have the units of the generated functions (pint)."""

    ureg = unit_registry()
    units = _units()
    units.update({"mu": ureg("1"), "mu_hat": ureg("1"), "theta_m": ureg("rad"), "r_hat": ureg("N*m/rad"),
                  "r_hat_rate": ureg("N*m/(rad*s)"), "F_nd": ureg("N")})
    pr = ctx.premises
    expected = (("xi", pr.xi, "m/rad"), ("Phi", pr.normal_force_gain, "N/rad"),
                ("r", pr.reaction_stiffness, "N*m/rad"), ("theta_a", pr.plate_angle, "rad"),
                ("mu(r)", pr.mu_from_r, "1"), ("mu_hat rate", pr.mu_hat_rate, "1/s"),
                ("theta_md", pr.motor_angle_for_force, "rad"), ("J_bar", pr.J_bar, "kg*m**2"),
                ("p", pr.p, "N*m/V"), ("q", pr.q, "N*m*s/rad"))
    for name, expression, unit in expected:
        quantity = _quantity(expression, units)
        if ureg.Quantity(quantity).dimensionality != ureg(unit).dimensionality:
            return Verdict(False, f"{name} = {expression} has dimension {ureg.Quantity(quantity).dimensionality}, "
                                  f"expected {unit}")
    return Verdict(True, f"{len(expected)} derived relations have their physical units (pint)")


def check_units_of_controller(ctx: AuditContext) -> Verdict:
    """The control law (23)-(24) is a voltage and each adaptation rate (30), (32), (33), each DOB attribution term
    the unit of its estimate per second: pint adds the terms, so any inconsistent sum raises."""

    ureg = unit_registry()
    units = _units()
    units.update({"z": ureg("rad/s"), "sat_z": ureg("1"), "s_omega": ureg("1"), "omega_hat": ureg("rad/s"),
                  "theta_c": ureg("rad"), "domega_mr": ureg("rad/s**2"), "d_hat": ureg("V"), "r_hat": ureg("N*m/rad"),
                  "phi1_hat": ureg("N*m"), "phi2_hat": ureg("N*m*s/rad"), "theta_c_f": ureg("rad"),
                  "s_omega_f": ureg("1"), "omega_f": ureg("rad/s"), "J_m_bar": ureg("kg*m**2"), "phi0_hat": ureg("N*m"),
                  "p_gain": ureg("N*m/V")})
    checks = [("u (23)-(24)", ctx.premises.control_law, "V")]
    estimate_units = {"r_hat": "N*m/(rad*s)", "phi1_hat": "N*m/s", "phi2_hat": "N*m/rad", "phi0_hat": "N*m/s"}
    checks += [(f"rate of {k}", v, estimate_units[k]) for k, v in ctx.premises.adaptation_rates.items()]
    checks += [(f"DOB term of {k}", v, estimate_units[k]) for k, v in ctx.premises.dob_attribution.items()]
    for name, expression, unit in checks:
        try:
            quantity = ureg.Quantity(_quantity(expression, units))
        except Exception as exc:  # pint raises DimensionalityError on an inconsistent sum
            return Verdict(False, f"{name}: inconsistent units ({type(exc).__name__}: {exc})")
        if quantity.dimensionality != ureg(unit).dimensionality:
            return Verdict(False, f"{name} has dimension {quantity.dimensionality}, expected {unit}")
    return Verdict(True, f"{len(checks)} controller expressions are dimensionally consistent (pint)")


#: inputs and gates of the discrete step, with their units
STEP_INPUT_UNITS = {"theta_m": "rad", "theta_md": "rad", "dtheta_md": "rad/s", "ddtheta_md": "rad/s**2",
                    "elapsed": "1", "model_on": "1", "dob_on": "1", "adapt_gate": "1", "engage_gate": "1",
                    "offset_gate": "1"}


def _same_dimension(quantities: list[object]) -> None:
    """Raise unless the quantities (zeros aside: 0 fits any unit) share one dimension."""

    dimensions = {q.dimensionality for q in quantities if isinstance(q, Quantity)}  # a computed 0 keeps its unit
    dimensions |= {Quantity(1).dimensionality for q in quantities if not isinstance(q, Quantity) and q != 0}
    if len(dimensions) > 1:
        raise DimensionalityError(*list(dimensions)[:2], extra_msg=" (branches or arguments of one expression)")


def _carrier(values: list[object]) -> object:
    """The value that carries the unit of values of one dimension: the first quantity (a literal 0 has none)."""

    return next((v for v in values if isinstance(v, Quantity)), values[0])


def _pint_value(expression: sp.Expr, arguments: dict[sp.Symbol, object]) -> object:
    """``expression`` evaluated on pint quantities, every branch of a Piecewise and every argument of Max, Min
    checked (a lambdified conditional would only see the branch it takes)."""
    if expression.is_Symbol:
        return arguments[expression]
    if expression.is_Number:
        return float(expression)
    values = [_pint_value(arg, arguments) for arg in expression.args if isinstance(arg, sp.Expr)]
    if isinstance(expression, sp.Add):
        return sum(values[1:], values[0])
    if isinstance(expression, sp.Mul):
        product = values[0]
        for value in values[1:]:
            product = product * value
        return product
    if isinstance(expression, sp.Pow):
        return values[0] ** float(expression.exp)
    if isinstance(expression, sp.Abs):
        return abs(values[0])
    if isinstance(expression, (sp.Max, sp.Min)):
        _same_dimension(values)
        return _carrier(values)
    if isinstance(expression, sp.Piecewise):
        branches = [_pint_value(branch, arguments) for branch, _ in expression.args]
        for _, condition in expression.args:
            if isinstance(condition, sp.Basic):
                for relation in condition.atoms(sp.core.relational.Relational):
                    _same_dimension([_pint_value(relation.lhs, arguments), _pint_value(relation.rhs, arguments)])
        _same_dimension(branches)
        return _carrier(branches)
    if isinstance(expression, sp.exp):
        _same_dimension([values[0], 1.0])
        return 1.0
    raise TypeError(f"no unit rule for {type(expression).__name__}")


def check_units_of_discrete_step(ctx: AuditContext) -> Verdict:
    """The generated step (the stages of :func:`seca.derivation.controller.discrete_stages`) evaluated stage by
    stage on pint quantities: every local is a consistent sum, and each state field takes a value of the unit the
    header documents for it (STATE_DESCRIPTIONS). pint treats rad as 1, so rad and 1 are not told apart."""

    ureg = unit_registry()
    units = _units()
    units.update({name: ureg(unit) for name, _, unit, *_ in constants.controller_constants()})
    units.update({name: ureg(unit) for name, unit in STEP_INPUT_UNITS.items()})
    units.update({f"state_{name}": ureg(unit) for name, (unit, _) in ctx.premises.state_descriptions.items()})
    values: dict[str, object] = {}
    for stage in ctx.premises.discrete_stages:
        for name, expression in stage.outputs:
            variables = sorted(expression.free_symbols, key=str)
            unknown = [v.name for v in variables if v.name not in values and v.name not in units]
            if unknown:
                return Verdict(False, f"{name} ({stage.equations}): no unit for {unknown}")
            arguments = {v: values[v.name] if v.name in values else 1.3 * units[v.name] for v in variables}
            try:
                values[name] = ureg.Quantity(_pint_value(expression, arguments))
            except Exception as exc:  # pint raises DimensionalityError on an inconsistent sum or comparison
                return Verdict(False, f"{name} ({stage.equations}): inconsistent units ({type(exc).__name__}: {exc})")
    for field_name, local in ctx.premises.state_commit:
        quantity = values[local] if local in values else 1.3 * units[local]
        declared = ureg(ctx.premises.state_descriptions[field_name][0])
        dimension = ureg.Quantity(quantity).dimensionality
        if dimension != declared.dimensionality:
            return Verdict(False, f"state {field_name} <- {local} has dimension {dimension}, the header documents "
                                  f"{declared.units}")
    return Verdict(True, f"{len(values)} locals of the discrete step are consistent sums and the "
                         f"{len(ctx.premises.state_commit)} state fields have their documented units (pint)")
