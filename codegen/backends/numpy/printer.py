"""The NumPy expression printer: :class:`NumpyPrinter` prints parameter fields as ``params.name``, the controller
state as ``st.field``, the truth as ``truth.field``, with the ``np`` module alias.
"""

from __future__ import annotations

from collections.abc import Iterable

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from seca.codegen.printing import STATE_PREFIX, TRUTH_PREFIX, fold, nested_conditional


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
        return nested_conditional(self, expr, "np.where({c}, {a}, {b})")

    def _print_Max(self, expr: sp.Max) -> str:
        return fold(self, expr.args, "np.fmax")

    def _print_Min(self, expr: sp.Min) -> str:
        return fold(self, expr.args, "np.fmin")
