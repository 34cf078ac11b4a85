"""Common subexpression elimination for the printers: :func:`common_subexpressions` runs SymPy's CSE with
deterministic numbered temporaries and gives the compound base of every small integer power its own temporary.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import sympy as sp

from .printing import MAX_EXPANDED_POWER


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
