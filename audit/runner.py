"""`seca audit`: run every obligation on a hardware file, compare print and derivation, report.

JSON shape: ``{"obligations": [{"id", "equations", "kind", "title", "status", "route_a", "route_b", "verdict",
"detail"}], "not_proved": [{"part", "evidence"}],
"print_vs_derivation": [{"equation", "printed", "derived", "verdict", "note"}]}``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from seca.audit.obligations.base import AuditContext, Obligation, Verdict
from seca.audit.obligations.registry import NOT_PROVED, run
from seca.audit.premises import Premises
from seca.audit.print_vs_derivation import compare_all
from seca.audit.rules import validate
from seca.derivation import cache
from seca.derivation.defaults import load_hardware
from seca.hardware.file import Hardware


@dataclass(frozen=True)
class AuditResult:
    hardware: Hardware
    obligations: list[tuple[Obligation, Verdict]]
    comparisons: list[dict[str, str]]

    @property
    def passed(self) -> bool:
        return all(verdict.passed for _, verdict in self.obligations)

    @property
    def failures(self) -> list[str]:
        return [obligation.id for obligation, verdict in self.obligations if not verdict.passed]


def run_audit(hardware: Hardware, premises: Premises | None = None, only_hardware: bool = False,
              compare_print: bool = True) -> AuditResult:
    """Run the obligations (only the hardware-dependent ones with ``only_hardware``) on ``premises`` (default: the
    derivation's, built once per process and shared with generation), and compare print and derivation."""

    context = AuditContext(values=hardware.values, premises=premises or Premises())
    obligations = run(context, only_hardware=only_hardware)
    comparisons: list[dict[str, str]] = []
    if compare_print:

        comparisons = compare_all()
    return AuditResult(hardware, obligations, comparisons)


def audit_file(path: str | Path) -> AuditResult:
    hardware = load_hardware(path)
    validate(hardware).raise_for_failures()
    result = run_audit(hardware)
    cache.save()  # the hardware-independent derivation, for the next run (seca.derivation.cache)
    return result


def as_json(result: AuditResult) -> dict[str, Any]:
    return {
        "hardware": {"name": result.hardware.source_name, "sha256": result.hardware.source_sha256},
        "passed": result.passed,
        "obligations": [
            {"id": o.id, "equations": o.equations, "kind": o.kind, "title": o.title, "status": o.status,
             "route_a": o.route_a, "route_b": o.route_b, "verdict": "pass" if v.passed else "fail", "detail": v.detail}
            for o, v in result.obligations
        ],
        "not_proved": [{"part": part, "evidence": evidence} for part, evidence in not_proved()],
        "print_vs_derivation": result.comparisons,
    }


def not_proved() -> tuple[tuple[str, str], ...]:
    """What the audit does not prove, with the evidence that exists instead
    (:data:`seca.audit.obligations.registry.NOT_PROVED`)."""

    return NOT_PROVED


def dumps(result: AuditResult) -> str:
    return json.dumps(as_json(result), indent=2, sort_keys=False, ensure_ascii=False) + "\n"
