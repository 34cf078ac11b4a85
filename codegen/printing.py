"""What every backend's expression printer shares: the symbol prefixes of the controller state (``state_``) and of
the simulation truth (``truth_``), the largest integer power printed as a product, and the two printed forms that
must agree across backends (the left fold of Max / Min, Piecewise as nested conditionals).
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.codeprinter import CodePrinter

#: the largest |n| of an integer power x**n printed as a product (pow is slow and inexact on small targets)
MAX_EXPANDED_POWER = 4
#: the symbol name prefix of a controller state field (``state_u_prev``) and of a true value (``truth_r``)
STATE_PREFIX = "state_"
TRUTH_PREFIX = "truth_"


def fold(printer: CodePrinter, args: tuple[sp.Expr, ...], function: str) -> str:
    """Left fold of a binary function over the arguments in SymPy's order: f(f(a, b), c); the same in every
    backend (:meth:`CPrinter._minmax` for C), so that NaN handling and rounding agree (np.fmax and the C
    comparisons, as C's fmax, ignore a NaN operand)."""
    text = printer._print(args[0])
    for argument in args[1:]:
        text = f"{function}({text}, {printer._print(argument)})"
    return text


def nested_conditional(printer: CodePrinter, expr: sp.Piecewise, pattern: str) -> str:
    """Piecewise as nested conditionals; the last piece must be unconditional (SymPy's ``True``)."""
    *pieces, (last_value, last_condition) = expr.args
    if last_condition != sp.true:
        raise ValueError(f"Piecewise without a default piece cannot be printed: {expr}")
    text = printer._print(last_value)
    for value, condition in reversed(pieces):
        text = pattern.format(c=printer._print(condition), a=printer._print(value), b=text)
    return text
