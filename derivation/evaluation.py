"""Numeric evaluation of derived expressions at a hardware's values: an expression of input symbols and derived
constants (:mod:`.exports`) evaluated at a given number of significant digits, compiled once to mpmath by
``sympy.lambdify`` (the fast path of issue 11), with substitution and ``evalf`` as the slow path.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, lru_cache

import mpmath
import sympy as sp

from .exports import derived_constant_of, derived_constants, input_symbols

#: Extra decimal digits the numeric evaluation works with beyond those asked for, so that the rounding errors of
#: the operations stay below the last digit returned.
GUARD_DIGITS = 20


def evaluate(expression: sp.Expr, values: dict[str, float], digits: int = 30) -> sp.Float:
    """The expression (of input symbols and derived constants) at ``values`` (hardware keys and gains, taken as
    exact doubles), evaluated at ``digits`` significant digits.

    The expression is compiled once by ``sympy.lambdify`` to mpmath and evaluated at ``digits`` +
    :data:`GUARD_DIGITS` working digits; each derived constant it uses is evaluated the same way, from its own
    definition, once per set of values. A value that is not a finite real number, an expression with a symbol
    ``values`` lacks, or anything else mpmath cannot evaluate takes the slow path: substitution and ``evalf``,
    whose answer (a complex number, ``zoo``, an expression left with a symbol) the caller then sees.
    """
    try:
        with mpmath.workdps(digits + GUARD_DIGITS):
            numbers = _numbers(_free_symbols(expression), _key(values), digits)
            return _as_float(_compiled(expression)(*numbers), digits)
    except Exception:  # ZeroDivisionError, a complex value, a missing symbol, ...: the slow path
        return _evaluate_by_substitution(expression, values, digits)


def _evaluate_by_substitution(expression: sp.Expr, values: dict[str, float], digits: int) -> sp.Float:
    substitution = {sym: sp.Float(values[name], digits) for name, sym in input_symbols().items() if name in values}
    return sp.N(in_hardware_symbols(expression).subs(substitution), digits)


def _key(values: dict[str, float]) -> tuple[tuple[str, float], ...]:
    return tuple(sorted(values.items()))


@cache
def _free_symbols(expression: sp.Expr) -> tuple[sp.Symbol, ...]:
    return tuple(sorted(expression.free_symbols, key=lambda symbol: symbol.name))


@cache
def _compiled(expression: sp.Expr) -> Callable[..., object]:
    """The expression as an mpmath function of its free symbols (in :func:`_free_symbols` order)."""
    # docstring_limit=0: no docstring with the printed expression, which would be half of lambdify's time
    return sp.lambdify(_free_symbols(expression), expression, modules="mpmath", docstring_limit=0)


@lru_cache(maxsize=16)
def _environment(key: tuple[tuple[str, float], ...], digits: int) -> dict[sp.Symbol, mpmath.mpf]:
    """The input symbols at the values of ``key`` (exact doubles); derived constants are added by :func:`_numbers`
    as they are needed. Kept for the last few sets of values, so a validation, a generation and its audit gate
    share them."""
    symbols = input_symbols()
    return {symbols[name]: mpmath.mpf(value) for name, value in key if name in symbols}


def _numbers(symbols: tuple[sp.Symbol, ...], key: tuple[tuple[str, float], ...], digits: int) -> list[mpmath.mpf]:
    environment = _environment(key, digits)
    return [_value(symbol, environment, digits) for symbol in symbols]


def _value(symbol: sp.Symbol, environment: dict[sp.Symbol, mpmath.mpf], digits: int) -> mpmath.mpf:
    """A symbol's number: an input, or a derived constant evaluated (once) from the constants it depends on.

    Called under ``mpmath.workdps(digits + GUARD_DIGITS)``."""
    if symbol not in environment:
        constant = derived_constant_of(symbol)  # KeyError: a symbol the values do not give
        numbers = [_value(s, environment, digits) for s in _free_symbols(constant.expression)]
        value = _compiled(constant.expression)(*numbers)
        _as_float(value, digits)  # raises where it is not a finite real: the caller then takes the slow path
        environment[symbol] = mpmath.mpf(value)
    return environment[symbol]


def _as_float(value: object, digits: int) -> sp.Float:
    """An mpmath number (at the working precision) as a ``digits``-digit Float; ValueError unless it is a finite
    real."""
    if isinstance(value, mpmath.mpc):
        if value.imag != 0:
            raise ValueError("complex value")
        value = value.real
    number = mpmath.mpf(value)
    if not mpmath.isfinite(number):
        raise ValueError("not finite")
    return sp.Float(number, digits)


@cache
def in_hardware_symbols(expression: sp.Expr) -> sp.Expr:
    """Replace every derived-constant symbol by its definition, leaving hardware symbols only."""
    for constant in reversed(derived_constants()):
        expression = expression.subs(constant.symbol, constant.expression)
    return expression
