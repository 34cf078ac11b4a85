"""The shared types of the obligations: an :class:`Obligation` (an id, the paper's equation numbers, a kind, a
status, the two routes it compares and their callables), the :class:`Verdict` its check returns, the
:class:`AuditContext` the check reads (the hardware's values, the premises under audit), and the verdict of an
identity (a residual that simplifies to 0). No equation of its own: each family names the equations it checks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp

from seca.audit.premises import Premises
from seca.derivation import evaluation, exports

KINDS = ("identity", "inequality", "limit", "numeric", "units")
STATUSES = ("proved", "evidenced", "not covered")


@dataclass(frozen=True)
class Verdict:
    passed: bool
    detail: str
    derivation: str = ""  # LaTeX of what was derived or proved


@dataclass(frozen=True)
class AuditContext:
    """What a check may use: the hardware values (SI, gains included), and the premises under audit."""

    values: dict[str, float]
    premises: Premises = field(default_factory=Premises)

    def values_derived(self, name: str) -> float:
        """A derived constant of seca.derivation.exports on this hardware."""
        (constant,) = [k for k in exports.derived_constants() if k.name == name]
        return self.number(constant.expression)

    def number(self, expression: sp.Expr) -> float:
        return float(evaluation.evaluate(expression, self.values))


@dataclass(frozen=True)
class Obligation:
    id: str
    equations: str
    kind: str
    title: str
    check: Callable[[AuditContext], Verdict]
    hardware: bool = False  # depends on the hardware's numbers (run by `seca generate` too)
    #: what the generated code computes (route A) and the independent derivation it is compared with (route B)
    route_a: str = ""
    route_b: str = ""
    #: "proved" (identically, or for all reals, or exactly on the hardware's numbers under stated hypotheses),
    #: "evidenced" (numbers, trajectories, estimates: evidence, not proof), "not covered"
    status: str = "proved"
    #: the callables of each route (the registry test checks that they differ and that neither calls the other)
    calls_a: tuple[Callable[..., object], ...] = ()
    calls_b: tuple[Callable[..., object], ...] = ()


def is_zero(expression: sp.Expr) -> bool:
    return sp.simplify(sp.expand(expression)) == 0


def identity(name: str, residual: sp.Expr, derived: sp.Expr) -> Verdict:
    if is_zero(residual):
        return Verdict(True, f"{name}: the residual simplifies to 0", sp.latex(derived))
    return Verdict(False, f"{name}: residual {sp.simplify(residual)} != 0", sp.latex(derived))
