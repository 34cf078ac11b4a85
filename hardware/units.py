"""Quantities of the hardware file: the small grammar a value string must pass before pint converts it to SI.

pint evaluates exact integer powers (``"9**9**9"`` runs for minutes) and parses in time quadratic in the length,
so a string is first checked against :data:`QUANTITY_GRAMMAR` (no exponent towers, no decimal commas, at most
:data:`MAX_VALUE_CHARS` characters).
"""

from __future__ import annotations

import re
from functools import cache

import pint

from seca.errors import HardwareError
from seca.files.private import private_directory
from seca.files.terminal import shown


@cache
def unit_registry() -> pint.UnitRegistry:
    """The one pint registry. Parsing pint's unit definitions costs about 0.5 s; pint keeps them parsed in a
    cache folder, here only in seca's private cache (owner and 0700 mode checked, seca.derivation.cache), and
    builds the registry from its text files where that folder is not private (or the cache is switched off)."""

    folder = private_directory("pint")
    return pint.UnitRegistry(cache_folder=folder) if folder is not None else pint.UnitRegistry()


#: The longest value string ("0.349065850398866 rad" is 21): pint's parser is quadratic in the length.
MAX_VALUE_CHARS = 64


#: Deepest parenthesis nesting in a unit expression.
MAX_UNIT_DEPTH = 3


_NUMBER = re.compile(r"\s*([+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?)")


_UNIT_TOKEN = re.compile(r"\s*(?:(?P<name>[^\W\d]\w*)|(?P<one>1)(?![\w.])"
                         r"|(?P<power>\*\*|\^)\s*(?P<exp>[+-]?[0-9])(?![0-9])|(?P<op>[*/()]))")


_DECIMAL_COMMA = re.compile(r"\d,\d")


QUANTITY_GRAMMAR = ("a decimal number (optional exponent, e.g. 4e6) and a unit of names, *, /, ** or ^ with a "
                    "one-digit integer exponent, and parentheses, e.g. \"4 kN/mm\"")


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
