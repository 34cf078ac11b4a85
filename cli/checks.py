"""The rule report of a hardware file on the terminal: one line per check, warnings on stderr."""

from __future__ import annotations

import sys


def print_checks(report: object) -> None:
    """One line per check: the verdict, the rule and the value in the unit the rule is stated in."""
    warnings = report.warnings  # type: ignore[attr-defined]
    for check in report.checks:  # type: ignore[attr-defined]
        mark = "ok  " if check.passed else ("warn" if check in warnings else "FAIL")
        unit = "" if check.unit == "1" else f" {check.unit}"
        print(f"  {mark} {check.name:<28} {check.rule}  (value {check.value:.6g}{unit})")
    for check in warnings:
        print(f"seca: warning: {check.key}: {check.detail} (rule: {check.rule}; accepted by --allow-implausible)",
              file=sys.stderr)
