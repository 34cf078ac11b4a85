"""The hardware file (TOML): parsing, unit conversion to SI and the per-key rules (docs/hardware.md).

A hardware file has the sections ``[motor]``, ``[transmission]``, ``[plate]``, ``[clutch]``, ``[drive]`` and
``[controller]``. Every value is an SI number or a string with a unit (``"0.3 mH"``, ``"20 deg"``) that pint
converts to SI once the string has passed a small grammar (:func:`check_quantity_syntax`: no exponent towers, no
decimal commas, at most :data:`MAX_VALUE_CHARS` characters). A file over :data:`MAX_FILE_BYTES`, a unit of the
wrong dimension, an unknown key, a missing key, a non-finite or non-positive value, or a value outside its
plausible range (:data:`PLAUSIBLE`, unless ``--allow-implausible``: :func:`implausible_allowed`) is refused with
a :class:`HardwareError` naming the key and the rule, echoing at most :data:`ECHO_CHARS` characters of input.

The cross-key physical rules (no self-locking, the A1/A2 time-scale separations, the representability of every
derived constant, ...) need the derived model and live in :mod:`seca.validation`.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
import re
import stat
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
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
        self.detail = detail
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


@dataclass(frozen=True)
class Plausible:
    """The plausible range of a key for a TCU clutch actuator, in ``unit`` (the unit the range is stated in)."""

    low: float
    high: float
    unit: str
    reason: str


def _range(low: float, high: float, unit: str, reason: str) -> Plausible:
    return Plausible(low, high, unit, reason)


_FRICTION_COEFFICIENT = "dry and wet clutch linings run at 0.05-0.6"
#: Plausible range of every hardware key (docs/hardware.md gives the reasoning in full).
PLAUSIBLE: dict[str, Plausible] = {
    "motor.R_m": _range(1e-3, 100.0, "ohm", "DC motors of 12-48 V actuators: tens of mOhm to tens of Ohm"),
    "motor.L_m": _range(1e-3, 100.0, "mH", "armature inductances of small DC motors: 1 uH to 100 mH"),
    "motor.k_m": _range(1e-4, 1.0, "V*s/rad", "10-500 W actuator motors: 0.1 mV s/rad to 1 V s/rad"),
    "motor.k_t": _range(1e-4, 1.0, "N*m/A", "equal to k_m in SI units for a DC motor"),
    "motor.J_m": _range(1e-8, 1e-2, "kg*m**2", "rotor + worm + encoder: 0.1 g cm^2 to 100 kg cm^2"),
    "motor.T_coulomb": _range(0.0, 1.0, "N*m", "below the stall torque of the motor (0.1-2 N m)"),
    "motor.T_static": _range(0.0, 1.0, "N*m", "below the stall torque of the motor (0.1-2 N m)"),
    "motor.b_viscous": _range(0.0, 1e-2, "N*m*s/rad", "bearing and brush drag, well below k_t k_m / R_m"),
    "transmission.N_g": _range(1.0, 1e4, "1", "worm and bevel stages: a reduction of 1 to 10^4"),
    "transmission.k_a": _range(10.0, 1e7, "N*m/rad", "shafts and gear meshes of an actuator: 10 to 10^7 N m/rad"),
    "plate.J_a": _range(1e-5, 10.0, "kg*m**2", "an actuation plate of 0.1-5 kg at 5-30 cm radius"),
    "plate.T_coulomb": _range(0.0, 100.0, "N*m", "bearing and seal friction of the plate"),
    "plate.b_viscous": _range(0.0, 10.0, "N*m*s/rad", "oil drag of the plate"),
    "plate.r_p": _range(5.0, 500.0, "mm", "inside a transmission housing: 5 mm to 0.5 m"),
    "plate.alpha": _range(1.0, 80.0, "deg", "ramp angles of self-energizing wedges: a few to 45 deg"),
    "plate.k_p": _range(0.01, 1e3, "kN/mm", "disk packs and plates: 10 N/mm to 1000 kN/mm"),
    "plate.gap": _range(0.1, 20.0, "mm", "a released clutch needs clearance against drag torque; a few mm"),
    "clutch.R_c": _range(10.0, 500.0, "mm", "effective radii of vehicle clutches: 1-50 cm"),
    "clutch.mu_min": _range(0.01, 1.0, "1", _FRICTION_COEFFICIENT),
    "clutch.mu_max": _range(0.01, 1.0, "1", _FRICTION_COEFFICIENT),
    "clutch.mu_0": _range(0.01, 1.0, "1", _FRICTION_COEFFICIENT),
    "drive.V_max": _range(1.0, 100.0, "V", "vehicle supplies: 12, 24 and 48 V boards"),
    "drive.encoder_resolution": _range(1e-6, 0.1, "rad", "encoders and Hall sensors: 6 to 10^6 counts per turn"),
    "controller.T_s": _range(0.01, 100.0, "ms", "TCU control loops run at 10 Hz to 100 kHz"),
    "controller.tau_q": _range(0.1, 1000.0, "ms", "a Q filter between 0.16 Hz and 1.6 kHz"),
}

#: When set (``--allow-implausible``), a value outside its plausible range is a warning, not a refusal.
ALLOW_IMPLAUSIBLE: ContextVar[bool] = ContextVar("seca_allow_implausible", default=False)


@contextmanager
def implausible_allowed(allowed: bool = True) -> Iterator[None]:
    """Within the block, values outside their plausible range are warnings (``--allow-implausible``)."""
    token = ALLOW_IMPLAUSIBLE.set(allowed)
    try:
        yield
    finally:
        ALLOW_IMPLAUSIBLE.reset(token)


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


REFERENCE_HARDWARE_NAME = "seca_reference.toml"


@cache
def unit_registry() -> pint.UnitRegistry:
    """The one pint registry. Parsing pint's unit definitions costs about 0.5 s; pint keeps them parsed in a
    cache folder, here only in seca's private cache (owner and 0700 mode checked, seca.derivation.cache), and
    builds the registry from its text files where that folder is not private (or the cache is switched off)."""
    from seca.derivation.cache import private_directory

    folder = private_directory("pint")
    return pint.UnitRegistry(cache_folder=folder) if folder is not None else pint.UnitRegistry()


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


#: A hardware file is a page of numbers (the reference is 2 KiB); anything larger is refused unread.
MAX_FILE_BYTES = 64 * 1024
#: The longest value string ("0.349065850398866 rad" is 21): pint's parser is quadratic in the length.
MAX_VALUE_CHARS = 64
#: How much of an input a refusal echoes.
ECHO_CHARS = 60
#: Deepest parenthesis nesting in a unit expression.
MAX_UNIT_DEPTH = 3

_NUMBER = re.compile(r"\s*([+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?)")
_UNIT_TOKEN = re.compile(r"\s*(?:(?P<name>[^\W\d]\w*)|(?P<one>1)(?![\w.])"
                         r"|(?P<power>\*\*|\^)\s*(?P<exp>[+-]?[0-9])(?![0-9])|(?P<op>[*/()]))")
_LONG_QUOTE = re.compile(r"""(['"])([^'"]{30})[^'"]+\1""")
_DECIMAL_COMMA = re.compile(r"\d,\d")
QUANTITY_GRAMMAR = ("a decimal number (optional exponent, e.g. 4e6) and a unit of names, *, /, ** or ^ with a "
                    "one-digit integer exponent, and parentheses, e.g. \"4 kN/mm\"")


def shown(text: str, limit: int = ECHO_CHARS) -> str:
    """``text`` as a refusal may echo it: printable, on one line, at most ``limit`` characters of the input."""
    return repr(text[:limit]) + (f"... ({len(text)} characters)" if len(text) > limit else "")


def key_text(name: str) -> str:
    """A section or key name from the file as it may appear in a refusal's key (escaped unless a plain name)."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]{1,40}", name) else shown(name, 40)


def _unit_tokens(unit: str) -> list[tuple[str, str]]:
    tokens: list[tuple[str, str]] = []
    position = 0
    while position < len(unit.rstrip()):
        match = _UNIT_TOKEN.match(unit, position)
        if match is None:
            raise ValueError(f"unexpected {shown(unit[position:].strip(), 12)}")
        kind = match.lastgroup if match.lastgroup != "exp" else "power"
        tokens.append((kind, match.group("exp") if kind == "power" else match.group(kind)))
        position = match.end()
    return tokens


def _check_unit_expression(tokens: list[tuple[str, str]]) -> None:
    """expr := [*|/] term ([*|/] term)*;  term := atom [(**|^) digit];  atom := name | 1 | ( expr )."""
    depth = 0
    expect_atom = True  # an atom (or, first of all, an operator) must come next
    previous = ""
    for index, (kind, text) in enumerate(tokens):
        if text == "(":
            depth += 1
            if depth > MAX_UNIT_DEPTH:
                raise ValueError(f"parentheses nested deeper than {MAX_UNIT_DEPTH}")
            expect_atom = True
        elif kind in ("name", "one"):
            expect_atom = False
        elif text == ")":
            if expect_atom or depth == 0:
                raise ValueError("unbalanced or empty parentheses")
            depth -= 1
        elif kind == "power":
            if expect_atom or previous == "power":
                raise ValueError("an exponent must follow a unit (one exponent per unit)")
        elif expect_atom and index != 0:
            raise ValueError(f"two operators in a row at {text!r}")
        else:
            expect_atom = True
        previous = kind
    if depth or (tokens and expect_atom):
        raise ValueError("the unit expression is incomplete")


def check_quantity_syntax(key: str, raw: str) -> None:
    """Refuse, before pint sees it, a string that is not a number followed by a simple unit expression.

    pint evaluates exact integer powers (``"9**9**9"`` runs for minutes) and parses in time quadratic in the
    length, so only the small grammar of :data:`QUANTITY_GRAMMAR` is passed on.
    """
    if len(raw) > MAX_VALUE_CHARS:
        raise HardwareError(key, "length", f"a value string has at most {MAX_VALUE_CHARS} characters, got "
                                           f"{len(raw)}: {shown(raw)}")
    if _DECIMAL_COMMA.search(raw):
        raise HardwareError(key, "decimal point", f"{shown(raw)} has a decimal comma; use a decimal point "
                                                  "(1.5, not 1,5)")
    number = _NUMBER.match(raw)
    try:
        if number is None:
            raise ValueError("it does not start with a number")
        _check_unit_expression(_unit_tokens(raw[number.end():]))
    except ValueError as exc:
        raise HardwareError(key, "quantity syntax", f"cannot read {shown(raw)} as a quantity: {exc}; write "
                                                    f"{QUANTITY_GRAMMAR}") from None


def _string_to_si(spec: FieldSpec, raw: str) -> float:
    key = spec.qualified_key
    check_quantity_syntax(key, raw)
    try:
        quantity = unit_registry().Quantity(raw)
    except Exception as exc:  # pint's parser raises many types (UndefinedUnitError, TokenError, ...)
        raise HardwareError(key, "unit", f"cannot read {shown(raw)} as a quantity ({type(exc).__name__}: "
                                         f"{shown(str(exc))})") from None
    try:
        return float(quantity.to(spec.unit).magnitude)
    except pint.errors.DimensionalityError:
        raise HardwareError(key, "unit dimension", f"{shown(raw)} has the dimension {quantity.dimensionality}, "
                                                   f"expected that of {spec.unit}") from None
    except (OverflowError, ZeroDivisionError, ValueError, TypeError):
        raise HardwareError(key, "finite", f"{shown(raw)} is not a finite number in {spec.unit}") from None


def _to_si(spec: FieldSpec, raw: Any) -> float:
    key = spec.qualified_key
    if isinstance(raw, bool) or not isinstance(raw, int | float | str):
        raise HardwareError(key, "type", f"expected a number or a string with a unit, got {type(raw).__name__}")
    if isinstance(raw, str):
        value = _string_to_si(spec, raw)
    else:
        try:
            value = float(raw)
        except OverflowError:
            raise HardwareError(key, "finite", f"must be a finite number, got an integer of {raw.bit_length()} bits"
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
            raise HardwareError(key_text(section), "unknown key",
                                f"unknown section [{key_text(section)}]{_suggest(section, list(SECTIONS))}")
        if not isinstance(table, dict):
            raise HardwareError(section, "type", f"[{section}] must be a table")
        known = [spec.key for spec in (*FIELDS, *gain_fields()) if spec.section == section]
        for key in table:
            if key not in known:
                raise HardwareError(f"{section}.{key_text(key)}", "unknown key",
                                    f"unknown key in [{section}]{_suggest(key, known)} (known: {', '.join(known)})")


def _load_toml(text: str, source_name: str) -> dict[str, Any]:
    name = key_text(source_name) if not source_name.isprintable() else source_name
    size = len(text.encode("utf-8", errors="surrogatepass"))
    if size > MAX_FILE_BYTES:
        raise HardwareError(name, "size", f"a hardware file has at most {MAX_FILE_BYTES} bytes, got {size}")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # the message may quote a key of the file ("Cannot declare ('...',) twice"): cut long quotes
        message = _LONG_QUOTE.sub(r"\1\2...\1", str(exc))
        raise HardwareError(name, "TOML syntax", shown(message, 200)[1:-1]) from None
    except RecursionError:
        raise HardwareError(name, "TOML syntax", "arrays or tables nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise HardwareError(name, "TOML syntax", shown(str(exc))) from None


def parse_hardware(text: str, source_name: str = "<string>") -> Hardware:
    """Parse a hardware TOML document; raise :class:`HardwareError` on the first broken per-key rule."""
    document = _load_toml(text, source_name)
    _check_known_keys(document)
    values: dict[str, float] = {}
    for spec in FIELDS:
        table = document.get(spec.section, {})
        if spec.key not in table:
            raise HardwareError(spec.qualified_key, "required",
                                f"missing required key ({spec.description}, in {spec.unit})")
        values[spec.field] = _to_si(spec, table[spec.key])
    if not ALLOW_IMPLAUSIBLE.get():
        for spec in FIELDS:
            if (error := plausibility_error(spec, values[spec.field])) is not None:
                raise error
    given = {spec.field: _to_si(spec, document["controller"][spec.key]) for spec in gain_fields()
             if spec.key in document.get("controller", {})}
    from seca.derivation.gains import default_values

    try:
        values.update(default_values(values, given))
    except HardwareError as error:
        raise _default_refusal(error, {**values, **given}) from None
    digest = hashlib.sha256(text.encode("utf-8", errors="surrogatepass")).hexdigest()
    defaulted = tuple(spec.field for spec in gain_fields() if spec.field not in given)
    return Hardware(values=values, source_name=source_name, source_sha256=digest, defaulted=defaulted)


def _default_refusal(error: HardwareError, values: dict[str, float]) -> HardwareError:
    """A gain default that is not finite: blame a broken cross-key rule if there is one, else say which key is
    furthest from the reference hardware (the likely cause)."""
    from seca.validation import distance_from_reference, ordering_error

    broken = ordering_error(values)
    if broken is not None:
        return broken
    specs = [spec for spec in (*FIELDS, *gain_fields()) if spec.field in values]
    spec = max(specs, key=lambda spec: distance_from_reference(spec.field, values[spec.field]))
    if distance_from_reference(spec.field, values[spec.field]) < 1.0:
        return error
    return HardwareError(error.key, error.rule, f"{error.detail}; the value furthest from the reference hardware is "
                                                f"{spec.qualified_key} = {values[spec.field]:.6g} {spec.unit}")


class NotRegularFileError(OSError):
    """The path names a FIFO, a device, a socket or a folder (read without blocking, then refused)."""


def read_regular_file(path: str | Path, limit: int) -> bytes:
    """At most ``limit + 1`` bytes of the regular file ``path``. Opened without blocking (a FIFO or a device
    never hangs the open) and checked on the opened descriptor (no race between a check and the open);
    :class:`NotRegularFileError` for anything but a regular file."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    with os.fdopen(os.open(path, flags), "rb") as stream:
        if not stat.S_ISREG(os.fstat(stream.fileno()).st_mode):
            raise NotRegularFileError("not a regular file (a FIFO, a device or a folder)")
        return stream.read(limit + 1)


def load_hardware(path: str | Path) -> Hardware:
    """Read and parse a hardware file (per-key rules only; see :func:`seca.validation.validate`)."""
    path = Path(path)
    shown_path = str(path) if str(path).isprintable() else shown(str(path), 200)
    try:
        data = read_regular_file(path, MAX_FILE_BYTES)
        if len(data) > MAX_FILE_BYTES:
            raise HardwareError(shown_path, "size", f"a hardware file has at most {MAX_FILE_BYTES} bytes")
        text = data.decode("utf-8")
    except FileNotFoundError:
        raise HardwareError(shown_path, "exists", "hardware file not found") from None
    except NotRegularFileError as exc:
        raise HardwareError(shown_path, "a regular file", f"the hardware file is {exc}") from None
    except OSError as exc:
        raise HardwareError(shown_path, "readable", f"cannot read the hardware file ({exc.strerror or exc})"
                            ) from None
    except UnicodeDecodeError as exc:
        raise HardwareError(shown_path, "UTF-8", f"hardware file is not UTF-8 text (byte {exc.start})") from None
    return parse_hardware(text, source_name=path.name)
