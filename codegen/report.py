"""The audit report as Markdown (LaTeX math) or HTML (presentation MathML, renders offline), from templates.

The HTML template autoescapes every expression; the MathML that seca prints itself is marked safe here
(:class:`markupsafe.Markup`), and the hardware file's name goes through ``|html`` / ``|md``
(codegen/escape.py).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import sympy as sp
from markupsafe import Markup
from sympy.printing.mathml import mathml

from seca.audit import AuditResult
from seca.audit.runner import not_proved

from .context import generator_version
from .render import template_environment


def _latex(item: object) -> str:
    if isinstance(item, sp.Basic):
        return sp.latex(item)
    return str(item or "")


def _mathml(item: object) -> Markup:
    """Presentation MathML of a SymPy expression (printed by SymPy: markup), else the text escaped in <code>."""
    if isinstance(item, sp.Basic):
        return Markup('<math xmlns="http://www.w3.org/1998/Math/MathML">{}</math>').format(
            Markup(mathml(item, printer="presentation")))
    return _code(item) if item else Markup("")


def _code(text: object) -> Markup:
    return Markup("<code>{}</code>").format(text)


def _cell(text: str) -> str:
    """A Markdown table cell: a '|' (LaTeX absolute values) would end the cell, so it is escaped."""
    return text.replace("|", r"\|").replace("\n", " ")


def report_context(result: AuditResult) -> dict[str, Any]:
    obligations = [
        {"id": o.id, "equations": o.equations, "kind": o.kind, "title": o.title, "passed": v.passed,
         "status": o.status, "route_a": o.route_a, "route_b": o.route_b, "route_a_cell": _cell(o.route_a),
         "route_b_cell": _cell(o.route_b),
         "detail": v.detail, "latex": _latex(v.derivation), "mathml": _mathml(v.derivation)}
        for o, v in result.obligations
    ]
    comparisons = [
        dict(row, printed_cell=_cell(row.get("printed_latex", row["printed"])),
             derived_cell=_cell(row.get("derived_latex", row["derived"])), note_cell=_cell(row["note"]),
             printed_latex=row.get("printed_latex", row["printed"]),
             derived_latex=row.get("derived_latex", row["derived"]),
             printed_mathml=Markup(row["printed_mathml"]) if "printed_mathml" in row else _code(row["printed"]),
             derived_mathml=Markup(row["derived_mathml"]) if "derived_mathml" in row else _code(row["derived"]))
        for row in result.comparisons
    ]
    return {
        "hardware_name": result.hardware.source_name,
        "hardware_sha256": result.hardware.source_sha256,
        "version": generator_version(),
        "passed": result.passed,
        "n_passed": sum(1 for o in obligations if o["passed"]),
        "obligations": obligations,
        "not_proved": [{"part": part, "evidence": evidence} for part, evidence in not_proved()],
        "comparisons": comparisons,
        "n_differs": sum(1 for row in comparisons if row["verdict"] == "differs"),
    }


def render_report(result: AuditResult, path: Path) -> str:
    name = "audit_report.html.jinja" if path.suffix.lower() in (".html", ".htm") else "audit_report.md.jinja"
    return template_environment().get_template(name).render(**report_context(result))
