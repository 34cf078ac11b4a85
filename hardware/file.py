"""The hardware file (TOML): parsing, unit conversion to SI and the per-key rules (docs/hardware.md).

A hardware file has the sections ``[motor]``, ``[transmission]``, ``[plate]``, ``[clutch]``, ``[drive]`` and
``[controller]``. Every value is an SI number or a string with a unit (``"0.3 mH"``, ``"20 deg"``) that pint
converts to SI once the string has passed a small grammar (:func:`check_quantity_syntax`: no exponent towers, no
decimal commas, at most :data:`MAX_VALUE_CHARS` characters). A file over :data:`MAX_FILE_BYTES`, a unit of the
wrong dimension, an unknown key, a missing key, a non-finite or non-positive value, or a value outside its
plausible range (:data:`PLAUSIBLE`, unless ``--allow-implausible``: :func:`implausible_allowed`) is refused with
a :class:`HardwareError` naming the key and the rule, echoing at most :data:`ECHO_CHARS` characters of input.

Only the given values are parsed: the gains left out of ``[controller]`` take their defaults in
:mod:`seca.derivation.defaults`. The cross-key physical rules (no self-locking, the A1/A2 time-scale
separations, the representability of every
derived constant, ...) need the derived model and live in :mod:`seca.audit.rules`.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pint

from seca.errors import HardwareError
from seca.files.inputs import check_nesting, input_text, read_input
from seca.files.terminal import key_text, shown
from seca.hardware.fields import ALLOW_IMPLAUSIBLE, FIELDS, GAIN_FIELDS, SECTIONS, FieldSpec
from seca.hardware.plausible import plausibility_error
from seca.hardware.units import check_quantity_syntax, unit_registry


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


@dataclass(frozen=True)
class HardwareFile:
    """The values a hardware file gives, in SI: ``values`` the hardware keys, ``gains`` the gains it sets."""

    values: dict[str, float]
    gains: dict[str, float]
    source_name: str
    source_sha256: str


#: A hardware file is a page of numbers (the reference is 2 KiB); anything larger is refused unread.
MAX_FILE_BYTES = 64 * 1024

_LONG_QUOTE = re.compile(r"""(['"])([^'"]{30})[^'"]+\1""")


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
        known = [spec.key for spec in (*FIELDS, *GAIN_FIELDS) if spec.section == section]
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
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # the message may quote a key of the file ("Cannot declare ('...',) twice"): cut long quotes
        message = _LONG_QUOTE.sub(r"\1\2...\1", str(exc))
        raise HardwareError(name, "TOML syntax", shown(message, 200)[1:-1]) from None
    except RecursionError:
        raise HardwareError(name, "TOML syntax", "arrays or tables nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise HardwareError(name, "TOML syntax", shown(str(exc))) from None
    return check_nesting(document, lambda rule, detail: HardwareError(name, rule, detail))


def parse_hardware_file(text: str, source_name: str = "<string>") -> HardwareFile:
    """Parse a hardware TOML document (given values only); raise :class:`HardwareError` on the first broken
    per-key rule."""
    document = _load_toml(text, source_name)
    _check_known_keys(document)
    values: dict[str, float] = {}
    for spec in FIELDS:
        table = document.get(spec.section, {})
        if spec.key not in table and spec.default is not None:
            values[spec.field] = spec.default
            continue
        if spec.key not in table:
            raise HardwareError(spec.qualified_key, "required",
                                f"missing required key ({spec.description}, in {spec.unit})")
        values[spec.field] = _to_si(spec, table[spec.key])
    if not ALLOW_IMPLAUSIBLE.get():
        for spec in FIELDS:
            if (error := plausibility_error(spec, values[spec.field])) is not None:
                raise error
    given = {spec.field: _to_si(spec, document["controller"][spec.key]) for spec in GAIN_FIELDS
             if spec.key in document.get("controller", {})}
    digest = hashlib.sha256(text.encode("utf-8", errors="surrogatepass")).hexdigest()
    return HardwareFile(values=values, gains=given, source_name=source_name, source_sha256=digest)


def load_hardware_file(path: str | Path) -> HardwareFile:
    """Read and parse a hardware file (given values, per-key rules only)."""
    path = Path(path)
    shown_path = str(path) if str(path).isprintable() else shown(str(path), 200)

    def refuse(rule: str, detail: str) -> HardwareError:
        return HardwareError(shown_path, rule, detail)

    text = input_text(read_input(path, MAX_FILE_BYTES, refuse, "the hardware file"), refuse, "the hardware file")
    return parse_hardware_file(text, source_name=path.name)
