"""`seca audit`: every proof obligation and the print-vs-derivation table, on the terminal, as JSON or a report."""

from __future__ import annotations

import argparse
import sys

from seca.audit.runner import audit_file, dumps, not_proved
from seca.codegen.report import render_report
from seca.errors import OptionError
from seca.files.output import write_file_atomically
from seca.files.owned import check_own_file, with_banner
from seca.files.terminal import show


def run(args: argparse.Namespace) -> int:
    if args.report is not None:  # before the audit runs: a user's file is never replaced
        check_own_file(args.report, args.force, lambda rule, detail: OptionError(
            f"--report {show(args.report)}", rule, detail))
    result = audit_file(args.hardware)
    if args.report is not None:
        text = with_banner(render_report(result, args.report), "audit report", args.report)
        write_file_atomically(args.report, text.encode("utf-8"))
    if args.json:
        sys.stdout.write(dumps(result))
    else:
        failed = result.failures
        print(f"seca audit: {show(args.hardware.name)}: {len(result.obligations) - len(failed)} of "
              f"{len(result.obligations)} obligations pass" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
        for obligation, verdict in result.obligations:
            print(f"  {'ok  ' if verdict.passed else 'FAIL'} {obligation.id:<28} {obligation.status:<10} "
                  f"{obligation.equations}: {obligation.route_a} vs {obligation.route_b}")

        for part, evidence in not_proved():
            print(f"  not proved: {part} ({evidence})")
        differs = sum(1 for row in result.comparisons if row["verdict"] == "differs")
        kinds = {k: sum(1 for row in result.comparisons if row.get("category") == k)
                 for k in ("extraction damage", "notation", "not compared")}
        print(f"  print vs derivation: {differs} of {len(result.comparisons)} equations differ (misprints); "
              + ", ".join(f"{n} {k}" for k, n in kinds.items()))
        if args.report is not None:
            print(f"  report: {show(args.report)}")
    if not result.passed:
        print(f"seca audit: error: obligations failed: {', '.join(result.failures)}", file=sys.stderr)
        return 1
    return 0
