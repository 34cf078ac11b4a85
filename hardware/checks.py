"""The result of a rule on a hardware file: the key it blames, the rule, the value and its limit, the verdict."""

from __future__ import annotations

from dataclasses import dataclass

from seca.errors import HardwareError


@dataclass(frozen=True)
class Check:
    """One rule evaluated on the hardware: ``passed`` when ``value`` satisfies ``rule`` against ``limit``.

    ``value`` and ``limit`` are in ``unit``, the unit the rule is stated in (``"1"``: a pure number).
    ``severity`` is ``"error"`` for a physical rule and ``"implausible"`` for a plausibility range, which
    ``--allow-implausible`` turns into a warning.
    """

    name: str
    key: str
    rule: str
    value: float
    limit: float
    passed: bool
    detail: str
    unit: str = "1"
    severity: str = "error"


@dataclass(frozen=True)
class ValidationReport:
    checks: tuple[Check, ...]
    allow_implausible: bool = False

    def blocking(self) -> list[Check]:
        """The failed checks that refuse the file (implausible values only when they are not allowed)."""
        return [c for c in self.checks if not c.passed and (c.severity == "error" or not self.allow_implausible)]

    @property
    def warnings(self) -> list[Check]:
        return [c for c in self.checks if not c.passed and c not in self.blocking()]

    @property
    def passed(self) -> bool:
        return not self.blocking()

    def raise_for_failures(self) -> None:
        for check in self.blocking():
            raise HardwareError(check.key, check.rule, check.detail)
