"""The audit report a reviewer reads (issue 12, item 6): every equation MathML, laid out by a browser inside
1280 px, symbol names as a reader writes them, the summary table first, the categories and seca's extensions."""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

import support
from conftest import require_tool


@dataclass(frozen=True)
class _Verdict:
    """A verdict as the obligations record it, with the routes another part of the audit adds."""

    passed: bool
    detail: str
    derivation: str = ""
    route_a: str = ""
    route_b: str = ""


@cache
def result():
    """An audit result with the real print-vs-derivation rows and three obligations (verdicts typed here: the
    report's rendering is under test, not the obligations)."""
    from seca.audit.obligations.registry import OBLIGATIONS
    from seca.audit.print_vs_derivation import compare_all
    from seca.audit.runner import AuditResult
    from seca.derivation.defaults import load_hardware

    hardware = load_hardware(support.hardware_path("seca_reference.toml"))
    verdicts = [_Verdict(True, "a check <b>with</b> markup-like text", r"\frac{J_{m bar}}{2} \omega_{hat}",
                         "the generated NumPy module, evaluated", "dsolve of the continuous filter"),
                _Verdict(False, "failed detail", ""), _Verdict(True, "no routes", "")]
    return AuditResult(hardware, list(zip(OBLIGATIONS[:3], verdicts, strict=True)), compare_all())


@cache
def html() -> str:
    from seca.codegen.report import render_report

    return render_report(result(), Path("audit.html"))


def _math_free(text: str) -> str:
    return re.sub(r"<math\b.*?</math>", "", text, flags=re.DOTALL)


def test_every_equation_is_mathml_and_no_latex_is_left_raw() -> None:
    page = html()
    outside = _math_free(page)
    assert "\\frac" not in outside and "\\dot" not in outside and "\\tilde" not in outside
    codes = re.findall(r"<code>(.*?)</code>", page, flags=re.DOTALL)
    assert [c for c in codes if "\\" in c] == []
    rows = result().comparisons
    assert page.count("<math") >= len(rows) + sum(1 for r in rows if r.get("derived_latex")) + 1


def test_symbol_names_are_written_as_a_reader_writes_them() -> None:
    page = html()
    identifiers = re.findall(r"<mi>([^<]*)</mi>", page)
    spelled = [i for i in identifiers if re.search(r"dot|bar|hat|tilde|_", i)]
    assert spelled == [], spelled[:10]
    rows = {row["equation"]: row for row in result().comparisons}
    assert r"\dot{\omega}_{m}" in rows["(18)"]["derived_latex"] and r"\bar{J}_{m}" in rows["(18)"]["derived_latex"]
    assert "&#x002D9;" in page and "&#x000AF;" in page  # the dot and the bar accents, as MathML <mo>


def test_summary_comes_first_with_routes_and_categories() -> None:
    page = html()
    assert page.index("<h2>Summary</h2>") < page.index("<h2>Obligations</h2>") < page.index("Print vs derivation</h2>")
    summary = page[page.index("<h2>Summary</h2>"):page.index("<h2>Obligations</h2>")]
    assert "routes compared" in summary and "the generated NumPy module, evaluated" in summary
    assert "a check &lt;b&gt;with&lt;/b&gt;" in page  # the detail is escaped
    for category in ("same", "notation", "extraction damage", "misprint", "not compared"):
        assert f">{category}</td>" in page or (category == "not compared" and "not compared" in page)
    assert "phi0_hat to (22)/(24b)/(27): not in the paper" in page
    assert "from the model" in page


def test_markdown_report_has_the_categories_and_the_extensions(tmp_path: Path) -> None:
    from seca.codegen.report import render_report

    text = render_report(result(), tmp_path / "audit.md")
    assert "| equation | category | printed | derived | from the model | witness · note |" in text
    assert "**misprint**" in text and "extraction damage" in text and "seca's extensions" in text
    assert "| obligation | equations | kind | status | routes compared | verdict |" in text


def test_mathml_escapes_text_and_refuses_foreign_markup() -> None:
    from seca.codegen.report import mathml

    assert "<script>" not in mathml(r"\text{<script>alert(1)</script>}")
    assert "&lt;script&gt;" in mathml(r"\text{<script>}")


_MEASURE = """<script>
window.addEventListener('load', () => {
  const maths = Array.from(document.querySelectorAll('math'));
  const sizes = maths.map(m => { const r = m.getBoundingClientRect(); return [r.width, r.height]; });
  const cells = Array.from(document.querySelectorAll('td'));
  const pre = document.createElement('pre');
  pre.id = 'measured';
  pre.textContent = JSON.stringify({sizes: sizes, scroll: document.documentElement.scrollWidth,
    inner: window.innerWidth, mathml: typeof MathMLElement !== 'undefined',
    widest: Math.max(...cells.map(c => c.getBoundingClientRect().right))});
  document.body.appendChild(pre);
});
</script>"""


@pytest.mark.slow
def test_chromium_lays_out_the_mathml_inside_1280_px() -> None:
    """Headless Chromium: every <math> has a box, nothing is wider than the 1280 px window, no raw LaTeX."""
    chromium = require_tool("chromium")
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "audit.html"
        page.write_text(html().replace("</body>", _MEASURE + "</body>"), encoding="utf-8")
        dom = subprocess.run(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={folder}/profile",
             "--window-size=1280,2000", "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
            capture_output=True, text=True, timeout=120, check=True).stdout
    measured = json.loads(re.search(r'<pre id="measured">(.*?)</pre>', dom, flags=re.DOTALL).group(1)
                          .replace("&quot;", '"'))
    assert measured["mathml"], "the browser has no MathML"
    assert len(measured["sizes"]) == html().count("<math")
    assert all(width > 0 and height > 0 for width, height in measured["sizes"])
    assert measured["scroll"] <= 1280 and measured["widest"] <= 1280
    text = _math_free(dom)
    assert "\\frac" not in text and [c for c in re.findall(r"<code>(.*?)</code>", dom) if "\\" in c] == []
