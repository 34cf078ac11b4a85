"""The hardware file with its gain defaults derived (eqs (21)-(47), :mod:`.gains`): load -> defaults.

The hardware file holds given values only (:mod:`seca.hardware.file`); every gain left out of ``[controller]``
takes its default formula evaluated on the hardware here, in dependency order, at 30 digits.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import sympy as sp

from seca.errors import HardwareError
from seca.files import paths
from seca.hardware.fields import FIELDS, GAIN_FIELDS
from seca.hardware.file import Hardware, HardwareFile, load_hardware_file, parse_hardware_file
from seca.hardware.ordering import ordering_error

from . import symbols as s
from .gains import Gain, gain_symbol, gains


def _default_refusal(error: HardwareError, values: dict[str, float]) -> HardwareError:
    """A gain default that is not finite: blame a broken cross-key rule if there is one, else say which key is
    furthest from the reference hardware (the likely cause)."""
    broken = ordering_error(values)
    if broken is not None:
        return broken
    specs = [spec for spec in (*FIELDS, *GAIN_FIELDS) if spec.field in values]
    spec = max(specs, key=lambda spec: distance_from_reference(spec.field, values[spec.field]))
    if distance_from_reference(spec.field, values[spec.field]) < 1.0:
        return error
    return HardwareError(error.key, error.rule, f"{error.detail}; the value furthest from the reference hardware is "
                                                f"{spec.qualified_key} = {values[spec.field]:.6g} {spec.unit}")


@cache
def _reference_values() -> dict[str, float]:
    return dict(load_hardware(paths.REFERENCE_HARDWARE).values)


def distance_from_reference(field: str, value: float) -> float:
    """Decades between a field's value and the reference hardware's (inf when exactly one of them is 0)."""
    reference = _reference_values().get(field, value)
    if value == reference:
        return 0.0
    if value == 0.0 or reference == 0.0 or not math.isfinite(value):
        return math.inf
    return abs(math.log10(abs(value)) - math.log10(abs(reference)))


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
    keys = {spec.field: spec.qualified_key for spec in FIELDS} | {g.field: f"controller.{g.key}" for g in gains()}
    zeros = sorted(keys[name] for name in (str(sym) for sym in gain.default.free_symbols)
                   if name in inputs and name in keys and inputs[name] == 0.0)
    cause = f" ({', '.join(zeros)} = 0)" if zeros else ""
    raise HardwareError(f"controller.{gain.key}", "finite default",
                        f"the default {gain.description} is {number!r} on this hardware{cause}, not a finite "
                        f"positive number; set controller.{gain.key} in the hardware file")


def with_defaults(given: HardwareFile) -> Hardware:
    """The hardware file with every gain it leaves out at its default; a default that is not finite is refused
    naming the broken cross-key rule or the key furthest from the reference hardware."""
    try:
        gain_values = default_values(given.values, given.gains)
    except HardwareError as error:
        raise _default_refusal(error, {**given.values, **given.gains}) from None
    defaulted = tuple(spec.field for spec in GAIN_FIELDS if spec.field not in given.gains)
    return Hardware(values={**given.values, **gain_values}, source_name=given.source_name,
                    source_sha256=given.source_sha256, defaulted=defaulted)


def parse_hardware(text: str, source_name: str = "<string>") -> Hardware:
    """Parse a hardware TOML document and derive its gain defaults; :class:`HardwareError` on the first broken
    per-key rule (the cross-key rules: :func:`seca.audit.rules.validate`)."""
    return with_defaults(parse_hardware_file(text, source_name))


def load_hardware(path: str | Path) -> Hardware:
    """Read a hardware file and derive its gain defaults (per-key rules only; see :func:`seca.audit.rules.validate`)."""
    return with_defaults(load_hardware_file(path))
