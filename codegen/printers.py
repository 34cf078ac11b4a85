"""Code printers: C99 (double or float) and NumPy, built on SymPy's printers.

- :class:`CPrinter` subclasses SymPy's ``C99CodePrinter``; in float precision it uses the float32 type alias, so
  every literal carries an ``F`` suffix and every math function is the ``f`` variant (``sqrtf``, ``tanf``): no
  silent promotion to double (the build uses ``-Wdouble-promotion``). Parameter fields print as ``p->name``;
  small integer powers are expanded into products (``pow`` is slow and inexact on small targets). Max and Min
  print as the C template's comparisons with the value of C99's ``fmax`` / ``fmin`` (:data:`C_MINMAX`), not as
  library calls; one comparison where an argument is known not to be NaN (a literal or a parameter).
- :class:`NumpyPrinter` prints NumPy code with parameter fields as ``params.name``.

:func:`common_subexpressions` runs SymPy's CSE with deterministic numbered temporaries.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import sympy as sp
from sympy.codegen.ast import float32, float64, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.codeprinter import CodePrinter
from sympy.printing.numpy import NumPyPrinter

PRECISIONS = ("double", "float")
MAX_EXPANDED_POWER = 4


STATE_PREFIX = "state_"
TRUTH_PREFIX = "truth_"

#: the C names of Max and Min: static inline comparisons defined by templates/seca_controller.c.jinja with the
#: value C99's fmax / fmin return (a NaN argument gives the other argument, equal arguments the second, as
#: x86-64 glibc's and newlib's do), without the call the library functions cost per use. The general form
#: (``seca_fmax``) tests the second argument for NaN; ``_kx`` (the first argument is known not to be NaN) and
#: ``_xk`` (the second is) need one comparison. Known not NaN: a finite literal and a field of ``p`` (or its
#: negation): the generated parameters are finite (checked at generation) and the API takes them unedited.
C_MINMAX = {"Max": "seca_fmax", "Min": "seca_fmin"}
C_MINMAX_SUFFIXES = ("", "_kx", "_xk")


@dataclass(frozen=True)
class CConfig:
    """C backend options: ``precision`` is ``"double"`` or ``"float"``; ``params`` the field names of ``p``.

    Symbols named ``state_<field>`` print as ``c-><field>`` (the controller state), except the fields of
    ``state_locals``, which print as the symbol's own name ``state_<field>`` (a local copy the C step keeps).
    """

    precision: str
    params: frozenset[str]
    state_locals: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")

    @property
    def real_type(self) -> str:
        return "double" if self.precision == "double" else "float"

    def literal(self, value: float) -> str:
        """A C literal of this precision that rounds to ``value`` (shortest round-trip repr of the double)."""
        text = repr(float(value))
        if "e" not in text and "." not in text:
            text += ".0"
        return text + ("F" if self.precision == "float" else "")


class CPrinter(C99CodePrinter):
    """C99 printer for seca: ``p->field`` parameters, expanded small powers, precision-true literals."""

    def __init__(self, config: CConfig) -> None:
        alias = float32 if config.precision == "float" else float64
        super().__init__(settings={"type_aliases": {real: alias}})
        self._config = config

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr.name in self._config.params:
            return f"p->{expr.name}"
        if expr.name.startswith(STATE_PREFIX):
            field = expr.name[len(STATE_PREFIX):]
            return expr.name if field in self._config.state_locals else f"c->{field}"
        if expr.name.startswith(TRUTH_PREFIX):
            return f"t->{expr.name[len(TRUTH_PREFIX):]}"
        return super()._print_Symbol(expr)

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        return _nested_conditional(self, expr, "(({c}) ? ({a}) : ({b}))")

    def _print_Max(self, expr: sp.Max) -> str:
        return self._minmax(expr.args, C_MINMAX["Max"])

    def _print_Min(self, expr: sp.Min) -> str:
        return self._minmax(expr.args, C_MINMAX["Min"])

    def _minmax(self, args: tuple[sp.Expr, ...], function: str) -> str:
        """Left fold in SymPy's order, f(f(a, b), c), as :func:`_fold`; each application names the argument
        known not to be NaN (``_xk``: the second, else ``_kx``: the first), and f(a, b) is itself never NaN
        when a or b is not."""
        text, known = self._print(args[0]), self._not_nan(args[0])
        for argument in args[1:]:
            right = self._not_nan(argument)
            suffix = "_xk" if right else "_kx" if known else ""
            text = f"{function}{suffix}({text}, {self._print(argument)})"
            known = known or right
        return text

    def _not_nan(self, expr: sp.Expr) -> bool:
        """A finite literal, a parameter field or the negation of one: never NaN."""
        if expr.is_Number:
            return bool(expr.is_finite)
        if expr.is_Symbol:
            return expr.name in self._config.params
        if expr.is_Mul and len(expr.args) == 2 and expr.args[0] == -1:
            return self._not_nan(expr.args[1])
        return False

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exponent = expr.base, expr.exp
        if exponent.is_Integer and 1 < abs(int(exponent)) <= MAX_EXPANDED_POWER:
            product = "*".join([self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])] * abs(int(exponent)))
            if exponent > 0:
                return f"({product})"
            return f"({self._print(sp.Float(1.0))}/({product}))"
        if exponent == -1:
            return f"({self._print(sp.Float(1.0))}/{self.parenthesize(base, sp.printing.precedence.PRECEDENCE['Pow'])})"
        return super()._print_Pow(expr)


class NumpyPrinter(NumPyPrinter):
    """NumPy printer for seca: ``params.field`` parameters and the ``np`` module alias."""

    def __init__(self, params: Iterable[str]) -> None:
        super().__init__(settings={"fully_qualified_modules": True})
        self._params = frozenset(params)

    def _module_format(self, fqn: str, register: bool = True) -> str:
        text = super()._module_format(fqn, register)
        return "np." + text[len("numpy."):] if text.startswith("numpy.") else text

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr.name in self._params:
            return f"params.{expr.name}"
        if expr.name.startswith(STATE_PREFIX):
            return f"st.{expr.name[len(STATE_PREFIX):]}"
        if expr.name.startswith(TRUTH_PREFIX):
            return f"truth.{expr.name[len(TRUTH_PREFIX):]}"
        return super()._print_Symbol(expr)

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        return _nested_conditional(self, expr, "np.where({c}, {a}, {b})")

    def _print_Max(self, expr: sp.Max) -> str:
        return _fold(self, expr.args, "np.fmax")

    def _print_Min(self, expr: sp.Min) -> str:
        return _fold(self, expr.args, "np.fmin")


def _fold(printer: CodePrinter, args: tuple[sp.Expr, ...], function: str) -> str:
    """Left fold of a binary function over the arguments in SymPy's order: f(f(a, b), c); the same in every
    backend (:meth:`CPrinter._minmax` for C), so that NaN handling and rounding agree (np.fmax and the C
    comparisons, as C's fmax, ignore a NaN operand)."""
    text = printer._print(args[0])
    for argument in args[1:]:
        text = f"{function}({text}, {printer._print(argument)})"
    return text


def _nested_conditional(printer: CodePrinter, expr: sp.Piecewise, pattern: str) -> str:
    """Piecewise as nested conditionals; the last piece must be unconditional (SymPy's ``True``)."""
    *pieces, (last_value, last_condition) = expr.args
    if last_condition != sp.true:
        raise ValueError(f"Piecewise without a default piece cannot be printed: {expr}")
    text = printer._print(last_value)
    for value, condition in reversed(pieces):
        text = pattern.format(c=printer._print(condition), a=printer._print(value), b=text)
    return text


@dataclass(frozen=True)
class Straightline:
    """An expression after CSE: temporaries in order, then the result; ``operations`` counts the arithmetic."""

    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    result: sp.Expr
    operations: int


def _is_expandable_power(expr: sp.Expr) -> bool:
    return bool(expr.is_Pow and expr.exp.is_Integer and 1 < abs(int(expr.exp)) <= MAX_EXPANDED_POWER)


def _hoist_power_bases(
    temporaries: list[tuple[sp.Symbol, sp.Expr]], result: sp.Expr, names: Iterator[sp.Symbol]
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], sp.Expr]:
    """Give every compound base of a small integer power its own temporary, so ``(a + b)**2`` prints as
    ``t*t`` instead of repeating ``a + b``."""
    hoisted: list[tuple[sp.Symbol, sp.Expr]] = []
    bases: dict[sp.Expr, sp.Symbol] = {}

    def rewrite(expression: sp.Expr) -> sp.Expr:
        def replace(power: sp.Pow) -> sp.Expr:
            base = power.base
            if base not in bases:
                bases[base] = next(names)
                hoisted.append((bases[base], base))
            return sp.Pow(bases[base], power.exp, evaluate=False)

        return expression.replace(lambda e: _is_expandable_power(e) and not e.base.is_Atom, replace)

    ordered: list[tuple[sp.Symbol, sp.Expr]] = []
    for symbol, expression in temporaries:
        value = rewrite(expression)
        ordered.extend(hoisted)
        hoisted.clear()
        ordered.append((symbol, value))
    value = rewrite(result)
    ordered.extend(hoisted)
    return ordered, value


def common_subexpressions(expression: sp.Expr, prefix: str = "t") -> Straightline:
    """CSE with temporaries ``t0, t1, ...`` (deterministic: SymPy's canonical ordering, no hashing of names)."""
    names = sp.numbered_symbols(prefix, real=True)
    temporaries, (result,) = sp.cse([expression], symbols=names, order="canonical")
    temporaries, result = _hoist_power_bases(list(temporaries), result, names)
    operations = sum(sp.count_ops(e) for _, e in temporaries) + sp.count_ops(result)
    return Straightline(tuple(temporaries), result, int(operations))
