"""`seca audit`: every proof obligation and the print-vs-derivation table, on the terminal, as JSON or a report."""

from __future__ import annotations

import argparse
import os
import sys

from seca.audit.runner import audit_file, dumps, not_proved
from seca.codegen.report import render_report
from seca.errors import OptionError
from seca.files.output import write_file_atomically
from seca.files.owned import check_own_file, with_banner
from seca.files.terminal import show

#: what the report's banner names (seca.files.owned)
REPORT_KIND = "audit report"


def _check_report(args: argparse.Namespace) -> None:
    """``--report``: never the hardware file, never a file seca did not write as an audit report (unless
    ``--force``)."""
    def refuse(rule: str, detail: str) -> OptionError:
        return OptionError(f"--report {show(args.report)}", rule, detail)

    if os.path.lexists(args.report) and os.path.lexists(args.hardware) and os.path.samefile(args.report,
                                                                                              args.hardware):
        raise refuse("not the --hardware file", "the report would replace the hardware file it audits")
    check_own_file(args.report, args.force, refuse, REPORT_KIND)


def run(args: argparse.Namespace) -> int:
    if args.report is not None:  # before the audit runs: a user's file is never replaced
        _check_report(args)
    result = audit_file(args.hardware)
    if args.report is not None:
        text = with_banner(render_report(result, args.report), REPORT_KIND, args.report)
        _check_report(args)  # again: the file may have been made or edited during the audit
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
