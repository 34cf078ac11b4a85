"""`seca generate`, composed at the top of the pipeline: load (the given values, seca.hardware.file) -> defaults
(the gains, seca.derivation.defaults) -> rules (seca.audit.rules) -> the audit gate (seca.audit) -> render (the
one context and the files, seca.codegen) -> write (atomically, seca.files.output).

Nothing below imports this module: codegen renders what it is given and knows nothing of the audit's checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from seca.audit.rules import validate
from seca.audit.runner import run_audit
from seca.codegen.context import build_context
from seca.codegen.render import render_files
from seca.derivation import cache
from seca.derivation.defaults import load_hardware
from seca.errors import AuditFailedError
from seca.files.output import check_output_folder, write_folder
from seca.hardware.checks import ValidationReport
from seca.hardware.file import Hardware


@dataclass(frozen=True)
class Generation:
    hardware: Hardware
    report: ValidationReport
    files: dict[str, bytes]


def audit_verdict(hardware: Hardware, unaudited: bool) -> dict[str, object]:
    """Run the hardware-dependent obligations; raise AuditFailedError on a failure unless ``unaudited``."""

    result = run_audit(hardware, only_hardware=True, compare_print=False)
    failures = [(o, v) for o, v in result.obligations if not v.passed]
    if failures and not unaudited:
        raise AuditFailedError(failures)
    return {
        "verdict": "unaudited" if failures else "passed",
        "scope": "the hardware-dependent obligations of `seca audit`; the hardware-independent ones are "
                 "checked by `seca audit` and the test suite",
        "obligations": {o.id: "pass" if v.passed else "fail" for o, v in result.obligations},
        "failures": {o.id: v.detail for o, v in failures},
    }


def generate_files(hardware_path: str | Path, precision: str = "double", unaudited: bool = False) -> Generation:
    """Load, validate and audit (raising on a broken rule or a failed obligation) and render; write nothing."""
    hardware = load_hardware(hardware_path)
    report = validate(hardware, precision)
    report.raise_for_failures()
    context = build_context(hardware, report, precision)
    context["audit"] = audit_verdict(hardware, unaudited)
    return Generation(hardware=hardware, report=report, files=render_files(context))


def generate(hardware_path: str | Path, out_dir: str | Path, precision: str = "double",
             unaudited: bool = False, force: bool = False) -> Generation:
    """Generate into ``out_dir``; on any refusal the folder is left exactly as it was (``force``: replace a
    folder that is not provably seca's own, see files/output.py)."""

    check_output_folder(Path(out_dir), force)
    generation = generate_files(hardware_path, precision, unaudited)
    write_folder(Path(out_dir), generation.files, force)
    cache.save()  # the hardware-independent derivation, for the next run (seca.derivation.cache)
    return generation
