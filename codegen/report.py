"""The audit report as Markdown (LaTeX math) or HTML (presentation MathML, renders offline), from templates.

Every equation of the HTML report is MathML: the printed equations from their LaTeX transcription
(:mod:`seca.audit.printed`), the derived ones from SymPy's LaTeX with every symbol written as a reader writes it
(:func:`seca.audit.latex.latex`: omega_m_dot as ω̇_m, J_m_bar as J̄_m), both converted by
``latex2mathml``. The HTML template autoescapes every text; the MathML is marked safe here
(:class:`markupsafe.Markup`) — latex2mathml escapes the characters of its input — and the hardware file's name
goes through ``|html`` / ``|md`` (files/escape.py).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from latex2mathml.converter import convert
from markupsafe import Markup

from seca.audit.latex import latex
from seca.audit.print_vs_derivation import EXTENSIONS
from seca.audit.runner import AuditResult, not_proved
from seca.codegen.context import generator_version
from seca.codegen.render import template_environment

#: The print-vs-derivation categories in report order, with the sentence the report gives each.
CATEGORY_TEXT: dict[str, str] = {
    "same": "the print is the derived relation",
    "notation": "same content, other symbols (residual zero once the notation is read)",
    "extraction damage": "a lost dot, bar or absolute value, or a misread letter, of the PDF's text extraction "
                         "(residual zero once repaired)",
    "misprint": "mathematically wrong: a non-zero residual at the stated point",
    "not compared": "a set, a statement, or nothing the model determines",
}


#: The elements latex2mathml writes; any other tag in its output would be markup taken from the input.
MATHML_ELEMENTS: frozenset[str] = frozenset({
    "math", "mrow", "mi", "mn", "mo", "mtext", "mspace", "msub", "msup", "msubsup", "mfrac", "msqrt", "mroot",
    "mover", "munder", "munderover", "mtable", "mtr", "mtd", "mstyle", "menclose", "mpadded", "mphantom",
    "merror", "semantics", "annotation", "mmultiscripts", "mprescripts", "none", "mlabeledtr"})


def _escape_text(text: str) -> str:
    """Escape <, > and a bare & (latex2mathml's own character references &#x...; stay)."""
    text = re.sub(r"&(?!#x[0-9A-Fa-f]+;|#[0-9]+;|[A-Za-z]+;)", "&amp;", text)
    return text.replace("<", "&lt;").replace(">", "&gt;")


def _visible(text: str) -> int:
    """A rough count of the characters a formula shows (commands, braces and scripts markers not counted)."""
    structural = r"\\(?:left|right|frac|bar|dot|ddot|hat|tilde|operatorname|mathrm|text|quad|,|;)(?![A-Za-z])"
    return len(re.sub(r"\\[A-Za-z]+", "x", re.sub(structural, "", text)).translate(str.maketrans("", "", "{}^_ ")))


def _terms(text: str) -> list[str]:
    """The formula cut before each + or - that stands outside every brace, parenthesis and bracket."""
    pieces, start, depth, i = [], 0, 0, 0
    while i < len(text):
        if text.startswith("\\left", i) or text.startswith("\\right", i):
            depth += 1 if text.startswith("\\left", i) else -1
            i += 5 if text.startswith("\\left", i) else 6
            continue
        char = text[i]
        depth += (char in "{([") - (char in "})]")
        before = text[:i].rstrip()
        if char in "+-" and depth == 0 and before and before[-1] not in "{(=^_,&" and not re.search(
                r"\\(le|leq|ge|geq|triangleq|to|cdot|quad)$|:=$", before):
            pieces.append(text[start:i])
            start = i
        i += 1
    return [*pieces, text[start:]]


def wrap_latex(text: str, width: int = 22) -> str:
    """A long formula as lines of about ``width`` shown characters (an array, one line a row), cut only between
    top-level terms; a formula with an environment (cases) or short enough is left as it is."""
    if _visible(text) <= width or "\\begin" in text:
        return text
    lines: list[str] = []
    for term in _terms(text):
        if lines and _visible(lines[-1]) + _visible(term) <= width:
            lines[-1] += term
        else:
            lines.append(term)
    if len(lines) == 1:
        return text
    return r"\begin{array}{l}" + r" \\ \quad ".join(lines) + r"\end{array}"


def mathml(latex_text: str, wrap: bool = False) -> Markup:
    """Presentation MathML of a LaTeX formula (long ones cut into lines with ``wrap``), or nothing. latex2mathml
    leaves the text of \\text{...} as it is, so each <mtext> body is escaped here; an output with any other
    element than MathML's is shown as text."""
    if not latex_text:
        return Markup("")
    converted = convert(wrap_latex(latex_text) if wrap else latex_text)
    body = re.sub(r"<mtext>(.*?)</mtext>", lambda m: f"<mtext>{_escape_text(m.group(1))}</mtext>", converted,
                  flags=re.DOTALL)
    if set(re.findall(r"</?([A-Za-z][\w:-]*)", body)) - MATHML_ELEMENTS:
        return Markup("<code>{}</code>").format(latex_text)
    return Markup(body)


#: A LaTeX fragment quoted in a note: a math command, its brace groups, sub- and superscripts.
_FRAGMENT = re.compile(r"\\(?:dot|ddot|hat|bar|tilde|theta|tau|mu|omega|phi|xi|frac|infty|to)(?![A-Za-z])"
                       r"(?:\{(?:[^{}]|\{[^{}]*\})*\}|_\{[^{}]*\}|_[A-Za-z0-9]|\^\{[^{}]*\})*")


def note_html(text: str) -> Markup:
    """A note, escaped, with each LaTeX fragment it quotes (``\\dot{\\hat{r}}``) typeset as inline MathML."""
    pieces, start = [], 0
    for match in _FRAGMENT.finditer(text):
        pieces += [Markup.escape(text[start:match.start()]), _fragment(match.group(0))]
        start = match.end()
    return Markup("").join([*pieces, Markup.escape(text[start:])])


def _fragment(latex_text: str) -> Markup:
    """A quoted fragment as MathML; one latex2mathml cannot read (a lone \\frac) stays text."""
    try:
        return mathml(latex_text)
    except Exception:  # latex2mathml raises its own exception types for an incomplete formula
        return Markup.escape(latex_text)


def _cell(text: str) -> str:
    """A Markdown table cell: a '|' (LaTeX absolute values) would end the cell, so it is escaped."""
    return text.replace("|", r"\|").replace("\n", " ")


def _obligation(obligation: Any, verdict: Any) -> dict[str, Any]:
    """One obligation; route_a / route_b / status are shown when the obligation (or its verdict) has them."""
    def field(name: str) -> str:
        return str(getattr(verdict, name, "") or getattr(obligation, name, "") or "")

    derivation = getattr(verdict, "derivation", "")
    latex_text = reader_accents(derivation) if isinstance(derivation, str) else _sympy_latex(derivation)
    return {"id": obligation.id, "equations": obligation.equations, "kind": obligation.kind,
            "title": obligation.title, "passed": verdict.passed, "detail": verdict.detail,
            "route_a": field("route_a"), "route_b": field("route_b"),
            "status": field("status") or ("pass" if verdict.passed else "FAIL"),
            "latex": latex_text, "mathml": mathml(latex_text)}


def reader_accents(text: str) -> str:
    """SymPy's LaTeX of names such as J_bar, J_m_bar, omega_hat (J_{bar}, J_{m bar}, \\omega_{hat}) as a reader
    writes them: \\bar{J}, \\bar{J}_{m}, \\hat{\\omega}."""
    accents = "bar|hat|tilde|dot|ddot"
    text = re.sub(rf"(\\?[A-Za-z]+)_{{(\w+) ({accents})}}", r"\\\3{\1}_{\2}", text)
    return re.sub(rf"(\\?[A-Za-z]+)_{{({accents})}}", r"\\\2{\1}", text)


def _sympy_latex(expression: Any) -> str:
    return latex(expression)


def _comparison(row: dict[str, Any]) -> dict[str, Any]:
    printed_latex = row.get("printed_latex", row["printed"])
    derived_latex = row.get("derived_latex", "")
    category = row.get("category", row["verdict"])
    return dict(row, category=category, printed_cell=_cell(printed_latex),
                derived_cell=_cell(f"${derived_latex}$" if derived_latex else row["derived"]),
                note_cell=_cell(row["note"]), witness_cell=_cell(row.get("witness", "")),
                note_html=note_html(row["note"]),
                printed_mathml=mathml(printed_latex, wrap=True), derived_mathml=mathml(derived_latex, wrap=True),
                derived_text="" if derived_latex else row["derived"],
                from_model="yes" if row.get("derived_from_model") else
                f"no ({row['derived_kind']})" if row.get("derived_kind") else "no",
                css=category.replace(" ", "-"))


def report_context(result: AuditResult) -> dict[str, Any]:
    obligations = [_obligation(o, v) for o, v in result.obligations]
    comparisons = [_comparison(row) for row in result.comparisons]
    counts = {c: sum(1 for row in comparisons if row["category"] == c) for c in CATEGORY_TEXT}
    compared = [row for row in comparisons if row["category"] != "not compared"]
    return {
        "hardware_name": result.hardware.source_name,
        "hardware_sha256": result.hardware.source_sha256,
        "version": generator_version(),
        "passed": result.passed,
        "n_passed": sum(1 for o in obligations if o["passed"]),
        "obligations": obligations,
        "not_proved": [{"part": part, "evidence": evidence} for part, evidence in not_proved()],
        "has_routes": any(o["route_a"] or o["route_b"] for o in obligations),
        "comparisons": comparisons,
        "categories": [{"name": c, "count": counts[c], "text": t} for c, t in CATEGORY_TEXT.items()],
        "n_compared": len(compared),
        "n_derived": sum(1 for row in compared if row.get("derived_from_model")),
        "n_definitions": sum(1 for row in compared if row.get("derived_kind") == "definition"),
        "n_differs": sum(1 for row in comparisons if row["verdict"] == "differs"),
        "extensions": EXTENSIONS,
    }


def render_report(result: AuditResult, path: Path) -> str:
    name = "audit_report.html.jinja" if path.suffix.lower() in (".html", ".htm") else "audit_report.md.jinja"
    return template_environment().get_template(name).render(**report_context(result))
