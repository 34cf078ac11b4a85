"""The fit report of ``seca identify fit``: Markdown, HTML and one PNG of the residuals per experiment.

The report holds the fit quality per experiment and channel (rms residual in counts, A, N), the estimates with
their sigma (Jacobian, and bootstrap where run), the lumped parameters of the reduced model (19), the correlation
matrix, the singular values, and what is not identifiable. Experiment names are outside input: ASCII literals
and escaped cells (:mod:`seca.files.escape`). :func:`report_files` renders the report folder in memory, with its
manifest; :mod:`.writer` writes it.
"""

from __future__ import annotations

import hashlib
import io
import json

import matplotlib
import numpy as np
from markupsafe import escape
from matplotlib import pyplot as plt

from seca.files.escape import ascii_literal, md_cell
from seca.files.output import MARKER

from .identified_file import TIE_REASONS, _unit, informing_experiments
from .result import FitResult
from .uncertainty import correlation, singular_values


def residual_figures(result: FitResult) -> list[bytes]:
    """One PNG per experiment: the residual of each logged channel against time."""

    matplotlib.use("Agg")

    units = {"encoder": "counts", "current": "A", "force": "N"}
    figures = []
    for record in result.records:
        channels = record.channels()
        figure, axes = plt.subplots(len(channels), 1, figsize=(7, 1.8 * len(channels) + 0.6), sharex=True,
                                    squeeze=False)
        time = np.arange(len(record.voltage)) * record.sample_time
        for axis, channel in zip(axes[:, 0], channels, strict=True):
            residual = result.fit.residuals[(record.name, channel)]
            axis.plot(time, residual, linewidth=0.6)
            axis.set_ylabel(f"{channel} ({units[channel]})")
            axis.grid(True, linewidth=0.3)
        axes[-1, 0].set_xlabel("time (s)")
        figure.suptitle(f"measured - simulated: {ascii_literal(record.name)}", fontsize=9)
        figure.tight_layout()
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=90, metadata={"Software": None})
        plt.close(figure)
        figures.append(buffer.getvalue())
    return figures


def _rows(result: FitResult) -> dict[str, list[list[str]]]:
    """The report's tables as cells of plain text (escaped by the renderer of each language)."""
    units = {"encoder": "counts", "current": "A", "force": "N"}
    quality = [[name, channel, f"{rms:.4g} {units[channel]}", f"{result.fit.sigma[(name, channel)]:.4g}"]
               for (name, channel), rms in result.rms.items()]
    informs = informing_experiments(result)
    estimates = []
    for e in result.estimates.values():
        if e.held is not None:
            estimates.append([e.key, f"{e.draft:.6g}", "not identified: draft value kept", e.held])
        else:
            boot = "" if e.sigma_bootstrap is None else f"; bootstrap {e.sigma_bootstrap:.3g}"
            if e.sigma_parts is not None:
                boot = f" (Jacobian {e.sigma_parts[0]:.3g}, restarts {e.sigma_parts[1]:.3g}{boot})"
            elif boot:
                boot = f" ({boot[2:]})"
            source = ", ".join(ascii_literal(n) for n in informs.get(e.follows or e.field, []))
            estimates.append([e.key, f"{e.draft:.6g}", f"{e.value:.6g} \u00b1 {e.sigma:.3g}{boot} {_unit(e.key)}",
                              f"from {source}" + (f"; {TIE_REASONS[e.field]}" if e.follows else "")])
    derived = [[name, f"{value:.6g} \u00b1 {sigma:.3g}"] for name, (value, sigma) in result.derived.items()]
    fields = result.fit.fields
    matrix = correlation(result.fit.cov)
    corr = [[fields[i], *(f"{matrix[i, j]:+.2f}" for j in range(len(fields)))] for i in range(len(fields))]
    return {"quality": quality, "estimates": estimates, "derived": derived, "correlation": corr,
            "correlation_header": ["", *fields]}


_INTRO = ("Simulation-error fit of the full-order plant (1)-(10) to the logs, in log-factors of the draft's values. "
          "1 sigma = the Jacobian's standard error, sigma^2 (J^T J)^-1 with one noise level per experiment and "
          "channel estimated from its residuals (independent observations assumed; a held encoder reading counts "
          "once), and the spread of the optima of 4 restarts from the optimum (the friction's switching makes the "
          "cost rough), in quadrature. A parameter whose relative sigma exceeds 25 % keeps the draft's value.")


def report_markdown(result: FitResult, figures: list[str], notes: tuple[str, ...] = ()) -> str:
    rows = _rows(result)
    warnings = [f"**WARNING: {_text(note)}**\n" for note in notes]
    out = ["# seca identify fit: report", "", *warnings, _INTRO, "", "## Fit quality per experiment", "",
           "| experiment | channel | rms residual | noise level used |", "|---|---|---|---|"]
    out += [f"| {md_cell(r[0])} | {r[1]} | {r[2]} | {r[3]} |" for r in rows["quality"]]
    out += ["", "## Estimates", "", "| key | draft | estimate (1 sigma) | source |", "|---|---|---|---|"]
    out += [f"| {r[0]} | {r[1]} | {r[2]} | {r[3].replace('|', '/')} |" for r in rows["estimates"]]
    out += ["", "## Lumped parameters of the reduced model (19)", "", "| parameter | value (1 sigma) |", "|---|---|"]
    out += [f"| {r[0]} | {r[1]} |" for r in rows["derived"]]
    out += ["", "## Correlation of the estimates", "", "| " + " | ".join(rows["correlation_header"]) + " |",
            "|" + "---|" * len(rows["correlation_header"])]
    out += ["| " + " | ".join(r) + " |" for r in rows["correlation"]]
    svals = ", ".join(f"{s:.3g}" for s in singular_values(result.fit.jacobian if result.fit.jacobian is not None
                                                          else np.zeros((0, 0))))
    out += ["", f"Singular values of the weighted Jacobian: {svals}.", "", "## Residuals", ""]
    out += [f"![residuals {i + 1}]({name})" for i, name in enumerate(figures)]
    return "\n".join(out) + "\n"


def _html_table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{_text(h)}</th>" for h in header)  # seca's own words: HTML-escaped, not a literal
    body = "".join("<tr>" + "".join(f"<td>{_text(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _text(cell: str) -> str:
    return str(escape(cell))


def report_html(result: FitResult, figures: list[str], notes: tuple[str, ...] = ()) -> str:
    rows = _rows(result)
    quality = [[ascii_literal(r[0]), *r[1:]] for r in rows["quality"]]
    parts = ["<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>seca identify fit</title></head><body>",
             "<h1>seca identify fit: report</h1>", *(f"<p><strong>WARNING: {_text(n)}</strong></p>" for n in notes),
             f"<p>{_text(_INTRO)}</p>", "<h2>Fit quality per experiment</h2>",
             _html_table(["experiment", "channel", "rms residual", "noise level used"], quality),
             "<h2>Estimates</h2>", _html_table(["key", "draft", "estimate (1 sigma)", "source"], rows["estimates"]),
             "<h2>Lumped parameters of the reduced model (19)</h2>",
             _html_table(["parameter", "value (1 sigma)"], rows["derived"]),
             "<h2>Correlation of the estimates</h2>", _html_table(rows["correlation_header"], rows["correlation"]),
             "<h2>Residuals</h2>"]
    parts += [f"<p><img alt=\"residuals {i + 1}\" src=\"{_text(name)}\"></p>" for i, name in enumerate(figures)]
    return "\n".join(parts) + "\n</body></html>\n"


def report_files(result: FitResult, notes: tuple[str, ...] = ()) -> dict[str, bytes]:
    """Every file of the report folder as bytes: ``report.md``, ``report.html``, the residual PNGs and the manifest
    (:data:`seca.files.output.MARKER`, the sha256 of each)."""
    pictures = residual_figures(result)
    names = [f"report-residuals-{i + 1:02d}.png" for i in range(len(pictures))]
    files = {"report.md": report_markdown(result, names, notes).encode("utf-8"),
             "report.html": report_html(result, names, notes).encode("utf-8")}
    files.update(dict(zip(names, pictures, strict=True)))
    manifest = {"generator": "seca", "files": {n: hashlib.sha256(d).hexdigest() for n, d in sorted(files.items())}}
    files[MARKER] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")
    return files
