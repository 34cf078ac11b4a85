"""The hardware file (TOML): parsing, unit conversion to SI and the per-key rules (docs/hardware.md).

A hardware file has the sections ``[motor]``, ``[transmission]``, ``[plate]``, ``[clutch]``, ``[drive]`` and
``[controller]``. Every value is an SI number or a string with a unit (``"0.3 mH"``, ``"20 deg"``) that pint
converts to SI; a unit of the wrong dimension, an unknown key, a missing key, a non-finite or non-positive value
is refused with a :class:`HardwareError` naming the key and the rule.

The cross-key physical rules (no self-locking, the A1/A2 time-scale separations, ...) need the derived model and
live in :mod:`seca.validation`.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pint


class HardwareError(ValueError):
    """A hardware file broke a rule; ``key`` names the offending key (``section.key``) and ``rule`` the rule."""

    def __init__(self, key: str, rule: str, detail: str) -> None:
        self.key = key
        self.rule = rule
        super().__init__(f"{key}: {detail} (rule: {rule})")


@dataclass(frozen=True)
class FieldSpec:
    """One key of the hardware file.

    ``field`` is the name of the parameter in the generated code (``seca_params_t``), ``unit`` the SI unit the
    value is converted to, ``sign`` the positivity rule (``"positive"`` or ``"nonnegative"``), ``symbol`` the
    paper's symbol and ``equations`` where it enters the model.
    """

    section: str
    key: str
    field: str
    unit: str
    sign: str
    symbol: str
    equations: str
    description: str

    @property
    def qualified_key(self) -> str:
        return f"{self.section}.{self.key}"


def _spec(section: str, key: str, field: str, unit: str, sign: str, symbol: str, eqs: str, text: str) -> FieldSpec:
    return FieldSpec(section, key, field, unit, sign, symbol, eqs, text)


#: Every key of the hardware file, in the order of the generated parameter struct.
FIELDS: tuple[FieldSpec, ...] = (
    _spec("motor", "R_m", "R_m", "ohm", "positive", "R_m", "(1a)", "armature resistance"),
    _spec("motor", "L_m", "L_m", "H", "positive", "L_m", "(1a)", "armature inductance"),
    _spec("motor", "k_m", "k_m", "V*s/rad", "positive", "k_m", "(1a)", "back-EMF constant"),
    _spec("motor", "k_t", "k_t", "N*m/A", "positive", "k_t", "(1b)", "torque constant"),
    _spec("motor", "J_m", "J_m", "kg*m**2", "positive", "J_m", "(1b)", "rotor + worm + encoder inertia"),
    _spec("motor", "T_coulomb", "T_coulomb_m", "N*m", "nonnegative", "T_cm", "(2)", "motor Coulomb friction"),
    _spec("motor", "T_static", "T_static_m", "N*m", "nonnegative", "T_fsm", "(2)", "motor static friction"),
    _spec("motor", "b_viscous", "b_viscous_m", "N*m*s/rad", "nonnegative", "b_m", "(2), (19c)",
          "motor viscous friction"),
    _spec("transmission", "N_g", "N_g", "dimensionless", "positive", "N_g", "(1b), (4)",
          "gear ratio motor -> actuation plate"),
    _spec("transmission", "k_a", "k_a", "N*m/rad", "positive", "k_a", "(4)", "equivalent torsional stiffness"),
    _spec("plate", "J_a", "J_a", "kg*m**2", "positive", "J_a", "(3), (5)", "actuation plate inertia"),
    _spec("plate", "T_coulomb", "T_coulomb_a", "N*m", "nonnegative", "T_ca", "(3)", "plate Coulomb friction"),
    _spec("plate", "b_viscous", "b_viscous_a", "N*m*s/rad", "nonnegative", "b_a", "(3)", "plate viscous friction"),
    _spec("plate", "r_p", "r_p", "m", "positive", "r_p", "(5), (8)", "radius of the bevel-gear (pinion) position"),
    _spec("plate", "alpha", "alpha", "rad", "positive", "alpha", "(5), (7), (8)", "inclined surface angle"),
    _spec("plate", "k_p", "k_p", "N/m", "positive", "k_p", "(9)", "stiffness of the actuation plate / disk pack"),
    _spec("plate", "gap", "gap", "m", "nonnegative", "x_p0", "(9)", "free stroke x_p before the disks touch"),
    _spec("clutch", "R_c", "R_c", "m", "positive", "R_c", "(6)", "effective clutch radius"),
    _spec("clutch", "mu_min", "mu_min", "dimensionless", "positive", "mu_min", "(28), (30)",
          "lower bound of the disk friction coefficient"),
    _spec("clutch", "mu_max", "mu_max", "dimensionless", "positive", "mu_max", "(28), (30)",
          "upper bound of the disk friction coefficient"),
    _spec("clutch", "mu_0", "mu_0", "dimensionless", "positive", "mu_hat(0)", "(30)",
          "initial estimate of the disk friction coefficient"),
    _spec("drive", "V_max", "V_max", "V", "positive", "V_max", "(1a), (23)", "H-bridge supply, |u| <= V_max"),
    _spec("drive", "encoder_resolution", "encoder_resolution", "rad", "positive", "-", "Sec. IV-A",
          "motor-shaft angle per encoder count"),
    _spec("controller", "T_s", "T_s", "s", "positive", "T_s", "Sec. IV", "controller sample time"),
    _spec("controller", "tau_q", "tau_q", "s", "positive", "tau_q", "(47), (48)", "Q-filter time constant"),
)

SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(spec.section for spec in FIELDS))


@cache
def gain_fields() -> tuple[FieldSpec, ...]:
    """The optional keys of ``[controller]``: the gains of :mod:`seca.derivation.gains` (default when absent),
    from its static table (no SymPy expression is built to learn the names)."""
    from seca.derivation.gains import GAIN_SPECS

    return tuple(_spec("controller", g.key, g.field, g.unit, g.sign, g.key, g.equations, g.description)
                 for g in GAIN_SPECS)
REFERENCE_HARDWARE_NAME = "seca_reference.toml"


@cache
def unit_registry() -> pint.UnitRegistry:
    """The one pint registry (building it costs ~0.3 s)."""
    return pint.UnitRegistry()


@dataclass(frozen=True)
class Hardware:
    """A parsed hardware file: every value in SI units, keyed by the parameter field name.

    ``values`` holds the hardware keys and every controller gain (given, or its documented default);
    ``defaulted`` names the gains that took their default.
    """

    values: dict[str, float]
    source_name: str
    source_sha256: str
    defaulted: tuple[str, ...] = ()

    def __getitem__(self, field: str) -> float:
        return self.values[field]


def _to_si(spec: FieldSpec, raw: Any) -> float:
    key = spec.qualified_key
    if isinstance(raw, bool) or not isinstance(raw, int | float | str):
        raise HardwareError(key, "type", f"expected a number or a string with a unit, got {type(raw).__name__}")
    if isinstance(raw, str):
        ureg = unit_registry()
        try:
            quantity = ureg.Quantity(raw)
        except Exception as exc:  # pint's parser raises many types (ZeroDivisionError, TokenError, ...)
            raise HardwareError(key, "unit", f"cannot read {raw!r} as a quantity ({type(exc).__name__}: {exc})"
                                ) from None
        try:
            value = float(quantity.to(spec.unit).magnitude)
        except pint.errors.DimensionalityError:
            raise HardwareError(
                key, "unit dimension",
                f"{raw!r} has the dimension {quantity.dimensionality}, expected that of {spec.unit}",
            ) from None
    else:
        try:
            value = float(raw)
        except OverflowError:
            raise HardwareError(key, "finite", f"must be a finite number, got an integer of {len(str(raw))} digits"
                                ) from None
    if not math.isfinite(value):
        raise HardwareError(key, "finite", f"must be a finite number, got {value!r}")
    if spec.sign == "positive" and not value > 0.0:
        raise HardwareError(key, "positive", f"must be > 0 ({spec.description}), got {value!r} {spec.unit}")
    if spec.sign == "nonnegative" and not value >= 0.0:
        raise HardwareError(key, "nonnegative", f"must be >= 0 ({spec.description}), got {value!r} {spec.unit}")
    return value


def _suggest(word: str, candidates: list[str]) -> str:
    close = difflib.get_close_matches(word, candidates, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _check_known_keys(document: dict[str, Any]) -> None:
    for section, table in document.items():
        if section not in SECTIONS:
            raise HardwareError(section, "unknown key",
                                f"unknown section [{section}]{_suggest(section, list(SECTIONS))}")
        if not isinstance(table, dict):
            raise HardwareError(section, "type", f"[{section}] must be a table")
        known = [spec.key for spec in (*FIELDS, *gain_fields()) if spec.section == section]
        for key in table:
            if key not in known:
                raise HardwareError(f"{section}.{key}", "unknown key",
                                    f"unknown key in [{section}]{_suggest(key, known)} (known: {', '.join(known)})")


def parse_hardware(text: str, source_name: str = "<string>") -> Hardware:
    """Parse a hardware TOML document; raise :class:`HardwareError` on the first broken per-key rule."""
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HardwareError(source_name, "TOML syntax", str(exc)) from None
    _check_known_keys(document)
    values: dict[str, float] = {}
    for spec in FIELDS:
        table = document.get(spec.section, {})
        if spec.key not in table:
            raise HardwareError(spec.qualified_key, "required",
                                f"missing required key ({spec.description}, in {spec.unit})")
        values[spec.field] = _to_si(spec, table[spec.key])
    given = {spec.field: _to_si(spec, document["controller"][spec.key]) for spec in gain_fields()
             if spec.key in document.get("controller", {})}
    from seca.derivation.gains import default_values

    values.update(default_values(values, given))
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    defaulted = tuple(spec.field for spec in gain_fields() if spec.field not in given)
    return Hardware(values=values, source_name=source_name, source_sha256=digest, defaulted=defaulted)


def load_hardware(path: str | Path) -> Hardware:
    """Read and parse a hardware file (per-key rules only; see :func:`seca.validation.validate`)."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise HardwareError(str(path), "exists", "hardware file not found") from None
    except OSError as exc:
        raise HardwareError(str(path), "readable", f"cannot read the hardware file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise HardwareError(str(path), "UTF-8", f"hardware file is not UTF-8 text ({exc})") from None
    return parse_hardware(text, source_name=path.name)
