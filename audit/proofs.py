"""Proofs of real inequalities for all reals with z3, from SymPy expressions.

:func:`prove` negates the claim and asks z3 for a model: ``unsat`` proves the claim for every real assignment
satisfying the hypotheses; ``sat`` gives a counterexample. SymPy expressions are translated structurally
(+, *, integer powers, Abs, Min, Max, rational constants, relations, And/Or/Not); anything else is refused rather than
approximated.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy as sp
import z3

if TYPE_CHECKING:  # z3 is imported by the first proof: a run that reuses saved proofs does not load it
    import z3

PROOF_TIMEOUT_MS = 20_000


@dataclass(frozen=True)
class ProofResult:
    proved: bool
    status: str  # "proved", "counterexample", "unknown"
    counterexample: dict[str, str]

    def describe(self) -> str:
        if self.proved:
            return "proved for all reals (z3: negation unsat)"
        if self.status == "counterexample":
            values = ", ".join(f"{k} = {v}" for k, v in sorted(self.counterexample.items()))
            return f"false: counterexample {values}"
        return "not proved (z3 returned unknown)"


class _Translator:
    def __init__(self) -> None:
        self.variables: dict[str, z3.ArithRef] = {}

    def __call__(self, expr: sp.Basic) -> z3.ExprRef:
        if isinstance(expr, sp.Symbol):
            return self.variables.setdefault(expr.name, z3.Real(expr.name))
        if expr.is_Rational:
            return z3.RealVal(f"{expr.p}/{expr.q}")
        if isinstance(expr, sp.Add):
            return z3.Sum([self(a) for a in expr.args])
        if isinstance(expr, sp.Mul):
            return z3.Product([self(a) for a in expr.args])
        if isinstance(expr, sp.Pow) and expr.exp.is_Integer:
            base, n = self(expr.base), int(expr.exp)
            if n >= 0:
                return z3.Product([base] * n) if n > 0 else z3.RealVal(1)
            return 1 / z3.Product([base] * (-n))
        if isinstance(expr, sp.Abs):
            inner = self(expr.args[0])
            return z3.If(inner >= 0, inner, -inner)
        if isinstance(expr, (sp.Min, sp.Max)):
            result = self(expr.args[0])
            for argument in expr.args[1:]:
                value = self(argument)
                result = z3.If(value < result, value, result) if isinstance(expr, sp.Min) else z3.If(
                    value > result, value, result)
            return result
        if isinstance(expr, sp.Piecewise):
            *pieces, (last, condition) = expr.args
            if condition != sp.true:
                raise ValueError(f"Piecewise without default: {expr}")
            result = self(last)
            for value, cond in reversed(pieces):
                result = z3.If(self(cond), self(value), result)
            return result
        if isinstance(expr, sp.core.relational.Relational):
            lhs, rhs = self(expr.lhs), self(expr.rhs)
            return {"<=": lhs <= rhs, "<": lhs < rhs, ">=": lhs >= rhs, ">": lhs > rhs, "==": lhs == rhs,
                    "!=": lhs != rhs}[expr.rel_op]
        if isinstance(expr, sp.And):
            return z3.And([self(a) for a in expr.args])
        if isinstance(expr, sp.Or):
            return z3.Or([self(a) for a in expr.args])
        if isinstance(expr, sp.Not):
            return z3.Not(self(expr.args[0]))
        if expr in (sp.true, sp.false):
            return z3.BoolVal(bool(expr))
        raise ValueError(f"cannot translate {type(expr).__name__} to z3: {expr}")


def plain(expression: sp.Basic) -> sp.Basic:
    """The expression with every symbol replaced by a real symbol of the same name and no other assumption, so
    that hypotheses such as ``k_a > 0`` are not evaluated away by SymPy's assumptions."""
    return expression.xreplace({x: sp.Symbol(x.name, real=True) for x in expression.free_symbols
                                if isinstance(x, sp.Symbol)})


def positive(*expressions: sp.Basic) -> list[sp.Basic]:
    """Hypotheses: every symbol of the (plain) expressions is > 0."""
    names = sorted({x.name for e in expressions for x in e.free_symbols if isinstance(x, sp.Symbol)})
    return [sp.Symbol(name, real=True) > 0 for name in names]


def prove(claim: sp.Basic, hypotheses: Iterable[sp.Basic] = ()) -> ProofResult:
    """Prove ``hypotheses => claim`` for all real values of the free symbols."""

    translate = _Translator()
    solver = z3.Solver()
    solver.set("timeout", PROOF_TIMEOUT_MS)
    for hypothesis in hypotheses:
        solver.add(translate(hypothesis))
    solver.add(z3.Not(translate(claim)))
    status = solver.check()
    if status == z3.unsat:
        return ProofResult(True, "proved", {})
    if status == z3.sat:
        model = solver.model()
        values = {name: str(model.eval(var, model_completion=True)) for name, var in translate.variables.items()}
        return ProofResult(False, "counterexample", values)
    return ProofResult(False, "unknown", {})
