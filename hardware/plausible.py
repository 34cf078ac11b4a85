"""A hardware value against its plausible range (:data:`seca.hardware.fields.PLAUSIBLE`), in the unit the range is
stated in: a refusal naming the key, or a warning under ``--allow-implausible``."""

from __future__ import annotations

from functools import cache

from seca.errors import HardwareError
from seca.hardware.fields import PLAUSIBLE, FieldSpec
from seca.hardware.units import unit_registry


@cache
def _display_factor(si_unit: str, unit: str) -> float:
    if unit == "1":
        return 1.0
    return float(unit_registry().Quantity(1.0, si_unit).to(unit).magnitude)


def in_range_unit(spec: FieldSpec, value: float) -> float:
    """A value in SI as a number in the unit its plausible range is stated in."""
    return value * _display_factor(spec.unit, PLAUSIBLE[spec.qualified_key].unit)


def plausibility_error(spec: FieldSpec, value: float) -> HardwareError | None:
    """The refusal of a value outside its plausible range, or None when it is inside."""
    plausible = PLAUSIBLE[spec.qualified_key]
    shown_value = in_range_unit(spec, value)
    if plausible.low <= shown_value <= plausible.high:
        return None
    unit = "" if plausible.unit == "1" else f" {plausible.unit}"
    return HardwareError(spec.qualified_key, "plausible range",
                         f"{shown_value:.6g}{unit} is outside [{plausible.low:g}, {plausible.high:g}]{unit} "
                         f"({plausible.reason}); pass --allow-implausible to accept it with a warning")
