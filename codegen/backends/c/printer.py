"""The C99 expression printer (double or float), built on SymPy's ``C99CodePrinter``.

:class:`CPrinter`: in float precision it uses the float32 type alias, so every literal carries an ``F`` suffix and
every math function is the ``f`` variant (``sqrtf``, ``tanf``): no silent promotion to double (the build uses
``-Wdouble-promotion``). Parameter fields print as ``p->name``; small integer powers are expanded into products
(``pow`` is slow and inexact on small targets). Max and Min print as the C template's comparisons with the value of
C99's ``fmax`` / ``fmin`` (:data:`C_MINMAX`), not as library calls; one comparison where an argument is known not to
be NaN (a literal or a parameter).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.codegen.ast import float32, float64, real
from sympy.printing.c import C99CodePrinter

from seca.codegen.printing import MAX_EXPANDED_POWER, STATE_PREFIX, TRUTH_PREFIX, nested_conditional

PRECISIONS = ("double", "float")


#: the C names of Max and Min: static inline comparisons defined by backends/c/seca_controller.c.jinja with the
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
        return nested_conditional(self, expr, "(({c}) ? ({a}) : ({b}))")

    def _print_Max(self, expr: sp.Max) -> str:
        return self._minmax(expr.args, C_MINMAX["Max"])

    def _print_Min(self, expr: sp.Min) -> str:
        return self._minmax(expr.args, C_MINMAX["Min"])

    def _minmax(self, args: tuple[sp.Expr, ...], function: str) -> str:
        """Left fold in SymPy's order, f(f(a, b), c), as :func:`fold`; each application names the argument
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
