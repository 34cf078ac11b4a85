"""The report of `seca sweep`: summary.json, report.md, report.html and the figures, in the sweep's folder.

Figures (matplotlib, Agg, deterministic as in :mod:`seca.simulation.plots`): ``tornado.png``/``.svg``, per metric
the tolerances ranked by Spearman's rho (bars to the left lower the metric, to the right raise it), and beside it
Sobol's total index ST with S1 when a Saltelli design was run; ``distributions.png``/``.svg``, per metric the
histogram and the empirical CDF. The Markdown and HTML come from this package's ``templates/sweep_report.*.jinja``,
rendered as seca's other templates are (:func:`seca.codegen.render.template_environment`); every value that came
from outside (the sweep file's name, parameter and metric names, the rerun commands) goes through the
escape filters of :mod:`seca.files.escape` (``md``/``md_cell``; the HTML template is autoescaped and uses
``html``).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import jinja2
import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from seca.codegen.render import template_environment
from seca.simulation.plots import _METADATA, STYLE
from seca.simulation.sweep.store import SweepFolder
from seca.simulation.sweep.summary import CONFIDENCE, PERCENTILES, dumps

#: tolerances drawn per metric in the tornado chart
TORNADO_BARS = 8
FIGURE_FORMATS = ("png", "svg")
#: the report's templates (package data of seca.simulation.sweep)
TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"
#: report file -> its template
REPORT_TEMPLATES = {"report.md": "sweep_report.md.jinja", "report.html": "sweep_report.html.jinja"}


def _pyplot() -> Any:
    matplotlib.use("Agg")

    return plt


def _figure_bytes(figure: Any, extension: str) -> bytes:
    """The figure as bytes; saved under the style too (the SVG hash salt is read when saving: fixed ids)."""

    buffer = io.BytesIO()
    with _pyplot().rc_context(STYLE):
        figure.savefig(buffer, format=extension, dpi=150, metadata=_METADATA[extension])
    return buffer.getvalue()


def _save(folder: SweepFolder, figure: Any, name: str) -> list[str]:
    plt = _pyplot()
    names = []
    for extension in FIGURE_FORMATS:
        data = _figure_bytes(figure, extension)
        folder.put(f"{name}.{extension}", lambda stream, data=data: stream.write(data))
        names.append(f"{name}.{extension}")
    plt.close(figure)
    return names


def tornado_figure(document: dict[str, Any]) -> Any:
    """One row per metric: Spearman's rho of the most influential tolerances; Sobol S1/ST beside when present."""

    plt = _pyplot()
    metrics = document["metrics"]
    sobol = document.get("sobol", {}).get("metrics", {})
    columns = 2 if sobol else 1
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(len(metrics), columns, figsize=(6.4 * columns, 0.45 + 1.9 * len(metrics)),
                                    squeeze=False, layout="constrained")
        for row, name in enumerate(metrics):
            ranked = [r for r in document["sensitivity"]["metrics"][name] if r["rho"] is not None][:TORNADO_BARS]
            empty = "no tolerance varies" if "percentiles" in document["distributions"][name] else "no finite value"
            _tornado_axis(axes[row][0], [r["parameter"] for r in ranked], [r["rho"] for r in ranked],
                          f"{name}: Spearman rho", empty)
            if sobol:
                rows = [r for r in sobol.get(name, []) if r["ST"] is not None][:TORNADO_BARS]
                _sobol_axis(axes[row][1], rows, f"{name}: Sobol indices")
    return figure


def _tornado_axis(axis: Any, labels: list[str], values: list[float], title: str, empty: str) -> None:
    positions = np.arange(len(labels))[::-1]
    colours = ["tab:red" if v > 0 else "tab:blue" for v in values]
    axis.barh(positions, values, color=colours)
    axis.set_yticks(positions, labels)
    axis.axvline(0.0, color="0.2", linewidth=0.8)
    axis.set_xlim(-1.0, 1.0)
    axis.set_title(title)
    if not labels:
        axis.text(0.5, 0.5, empty, transform=axis.transAxes, ha="center")


def _sobol_axis(axis: Any, rows: list[dict[str, Any]], title: str) -> None:
    axis.set_title(title)
    axis.set_xlim(-0.1, 1.1)
    if not rows:
        axis.text(0.5, 0.5, "no index (a metric without finite values)", transform=axis.transAxes, ha="center")
        return
    positions = np.arange(len(rows))[::-1]
    axis.barh(positions + 0.18, [r["ST"] for r in rows], height=0.36, xerr=[r["ST_conf"] for r in rows],
              color="tab:orange", label="ST (total)")
    axis.barh(positions - 0.18, [r["S1"] for r in rows], height=0.36, xerr=[r["S1_conf"] for r in rows],
              color="tab:green", label="S1 (first order)")
    axis.set_yticks(positions, [r["parameter"] for r in rows])
    axis.legend(loc="lower right")


def distributions_figure(document: dict[str, Any]) -> Any:
    """One row per metric: the histogram and the empirical CDF with the 5 % and 95 % percentiles marked."""

    plt = _pyplot()
    metrics = [m for m in document["metrics"] if "histogram" in document["distributions"][m]]
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(max(len(metrics), 1), 2, figsize=(9.0, 0.45 + 1.9 * max(len(metrics), 1)),
                                    squeeze=False, layout="constrained")
        for row, name in enumerate(metrics):
            stats = document["distributions"][name]
            edges = np.asarray(stats["histogram"]["edges"])
            axes[row][0].stairs(stats["histogram"]["counts"], edges, fill=True, color="tab:blue")
            axes[row][0].set_title(f"{name}: histogram")
            axes[row][0].set_ylabel("units")
            axes[row][1].step(stats["cdf"]["x"], stats["cdf"]["F"], where="post", color="tab:blue")
            for p in ("p5", "p95"):
                axes[row][1].axvline(stats["percentiles"][p], color="0.4", linestyle=":", linewidth=0.9)
            axes[row][1].set_ylim(0.0, 1.0)
            axes[row][1].set_title(f"{name}: CDF (dotted: 5 %, 95 %)")
    return figure


def report_context(document: dict[str, Any], figures: list[str]) -> dict[str, Any]:
    """What the templates show: the summary document, the percentile names, the figures (relative names)."""
    return {"d": document, "percentiles": [f"p{p}" for p in PERCENTILES], "confidence": CONFIDENCE,
            "figures": figures, "fmt": _number}


def _number(value: Any, digits: int = 4) -> str:
    """A number as text for the report (``-`` for None)."""
    if value is None:
        return "-"
    if isinstance(value, bool | int):
        return str(value)
    return f"{value:.{digits}g}"


def report_environment() -> jinja2.Environment:
    """seca's template environment (strict, the escape filters of :mod:`seca.files.escape`, HTML autoescaped) on
    the report's own templates."""
    return template_environment().overlay(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)))


def write_report(folder: SweepFolder, document: dict[str, Any]) -> list[str]:
    """summary.json, the figures, report.md and report.html into the sweep's folder; the names written."""

    names = _save(folder, tornado_figure(document), "tornado")
    names += _save(folder, distributions_figure(document), "distributions")
    summary = dumps(document).encode("utf-8")
    folder.put("summary.json", lambda stream: stream.write(summary))
    environment = report_environment()
    context = report_context(document, [n for n in names if n.endswith(".svg")])
    for name, template in REPORT_TEMPLATES.items():
        text = environment.get_template(template).render(**context).encode("utf-8")
        folder.put(name, lambda stream, text=text: stream.write(text))
    return [*names, "summary.json", "report.md", "report.html"]
