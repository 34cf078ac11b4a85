"""The writer of ``seca identify fit``: the identified hardware file and the fit report.

The hardware file is the draft's text with each identified value replaced (an SI number, 7 significant digits) and
its comment replaced by ``# identified: estimate +- sigma unit (1 sigma), from <experiments>; draft <value>``; a
value the logs do not identify keeps the draft's text and gets ``# not identified from these logs: draft value
kept (<why>)``. Everything else of the draft (other keys, comments, the gains) stays byte for byte. The result is
parsed again (:func:`seca.hardware.file.parse_hardware`) and must hold exactly the identified values. Experiment names
in comments and in the report are outside input: ASCII literals (:mod:`seca.files.escape`).

The report (Markdown and HTML, and one PNG of the residuals per experiment) holds the fit quality per experiment
and channel (rms residual in counts, A, N), the estimates with their sigma (Jacobian, and bootstrap where run),
the lumped parameters of the reduced model, the correlation matrix, the singular values, and what is not
identifiable.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import stat
from pathlib import Path

import matplotlib
import numpy as np
from markupsafe import escape
from matplotlib import pyplot as plt

from seca.derivation.defaults import parse_hardware
from seca.errors import IdentificationError
from seca.files.escape import ascii_literal, html, md_cell
from seca.files.output import MARKER, OutputError, check_output_folder, write_file_atomically, write_folder
from seca.files.terminal import show
from seca.hardware.fields import FIELDS

from .result import Estimate, FitResult
from .uncertainty import correlation, singular_values

_SECTION = re.compile(r"^\s*\[\s*([A-Za-z0-9_-]+)\s*\]\s*(?:#.*)?$")
_KEY = re.compile(r"""^(\s*)([A-Za-z0-9_-]+)(\s*=\s*)("(?:[^"\\]|\\.)*"|'[^']*'|[^\s#]+)\s*(#.*)?$""")
#: why a value follows another (:data:`seca.identification.model.TIED`)
TIE_REASONS = {"k_m": "follows motor.k_t by the draft's ratio (k_m = k_t in SI units)",
               "T_static_m": "follows motor.T_coulomb by the draft's ratio T_static / T_coulomb (not fitted apart: "
                             "docs/identify.md)"}
#: the identified file's first line: seca wrote a file whose first line is this plus the sha256 of the rest
BANNER = "# seca identify fit: identified hardware file; sha256 of the lines below: "
#: an existing --out larger than this is never seca's identified file
MAX_OWN_BYTES = 1 << 20
#: an experiment informs a parameter when it holds at least this share of the parameter's Fisher information
INFORMS_SHARE = 0.05


def informing_experiments(result: FitResult) -> dict[str, list[str]]:
    """Per fitted field, the experiments holding >= :data:`INFORMS_SHARE` of its information sum J_w[:, j]^2."""
    fit = result.fit
    lengths = [(key[0], len(r)) for key, r in fit.residuals.items()]
    shares: dict[str, list[str]] = {}
    if fit.jacobian is None:
        return shares
    for j, field in enumerate(fit.fields):
        column = fit.jacobian[:, j] ** 2
        per: dict[str, float] = {}
        start = 0
        for name, n in lengths:
            per[name] = per.get(name, 0.0) + float(np.sum(column[start:start + n]))
            start += n
        total = sum(per.values()) or 1.0
        shares[field] = [name for name, value in per.items() if value / total >= INFORMS_SHARE]
    return shares


def _unit(key: str) -> str:

    return next(spec.unit for spec in FIELDS if spec.qualified_key == key)


def _comment(estimate: Estimate, informs: dict[str, list[str]]) -> str:
    if estimate.held is not None:
        return f"# not identified from these logs: draft value kept ({estimate.held})"
    unit = _unit(estimate.key)
    source = estimate.follows or estimate.field
    names = ", ".join(ascii_literal(n) for n in informs.get(source, []))
    tied = f"; {TIE_REASONS[estimate.field]}" if estimate.follows else ""
    boot = "" if estimate.sigma_bootstrap is None else f", bootstrap {estimate.sigma_bootstrap:.2g}"
    return (f"# identified: {estimate.value:.7g} \u00b1 {estimate.sigma:.2g} {unit} (1\u03c3{boot}), "
            f"from {names}{tied}; draft {estimate.draft:.7g}")


def with_banner(body: str) -> str:
    """``body`` under the :data:`BANNER` line holding its sha256: the proof that seca wrote the file."""
    return BANNER + hashlib.sha256(body.encode("utf-8")).hexdigest() + "\n" + body


def seca_wrote(path: Path) -> bool:
    """True if ``path`` is a regular file whose first line is the banner with the sha256 of the rest (unmodified)."""
    try:
        info = os.lstat(path)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_OWN_BYTES:
            return False
        data = Path(path).read_bytes()
    except OSError:
        return False
    first, _, body = data.partition(b"\n")
    prefix = BANNER.encode("utf-8")
    return first.startswith(prefix) and first[len(prefix):] == hashlib.sha256(body).hexdigest().encode("ascii")


def identified_toml(draft_text: str, result: FitResult, notes: tuple[str, ...] = ()) -> str:
    """The draft's text with the identified values and a comment per value (module docstring), under the banner
    and one ``# WARNING: ...`` comment line per note (a changed draft, a misfit)."""

    informs = informing_experiments(result)
    by_key = {e.key: e for e in result.estimates.values()}
    lines, section, seen = [], "", set()
    for line in draft_text.splitlines():
        header = _SECTION.match(line)
        if header:
            section = header.group(1)
        match = _KEY.match(line) if not header else None
        qualified = f"{section}.{match.group(2)}" if match else ""
        if qualified in by_key:
            estimate = by_key[qualified]
            value = match.group(4) if estimate.held is not None else f"{estimate.value:.7g}"
            line = f"{match.group(1)}{match.group(2)}{match.group(3)}{value}  {_comment(estimate, informs)}"
            seen.add(qualified)
        lines.append(line)
    missing = sorted(set(by_key) - seen)
    if missing:
        raise IdentificationError(missing[0], "one `key = value` line under its [section]",
                                  "the draft does not hold this key on a line of its own (dotted keys and inline "
                                  "tables are not rewritten); write it as `key = value` under its section")
    warnings = [f"# WARNING: {show(note)}" for note in notes]  # notes quote outside input as ASCII literals
    text = with_banner("\n".join([*warnings, *lines]) + "\n")
    parsed = parse_hardware(text, "identified.toml")
    for estimate in by_key.values():
        if not np.isclose(parsed[estimate.field], estimate.value, rtol=1e-6, atol=0.0):
            raise IdentificationError(estimate.key, "the identified value", "the rewritten file does not hold it")
    return text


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
    head = "".join(f"<th>{html(h) if h else ''}</th>" for h in header)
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


def report_folder_of(out: Path, report_folder: Path | None) -> Path:
    """Where the report goes: ``--report DIR``, else the folder ``<out's stem>-report`` beside ``--out``."""
    return Path(out).parent / f"{Path(out).stem}-report" if report_folder is None else Path(report_folder)


def _inside(path: Path, folder: Path) -> bool:
    path, folder = path.resolve(), folder.resolve()
    return path == folder or folder in path.parents


def check_targets(out: Path, report: Path, draft: Path, logs: Path, force: bool = False) -> None:
    """Refuse (one :class:`IdentificationError`) before anything is read or written: ``--out`` the draft (by path or
    inode), inside the log folder, a folder, a non-regular file, or an existing file seca did not write
    (:func:`seca_wrote`; ``force`` overrides this last rule only); the report folder inside the log folder, holding
    ``--out``, or not new/empty/seca's own (:func:`seca.files.output.check_output_folder`, ``force`` as there)."""

    out, report = Path(out), Path(report)
    if out.resolve() == Path(draft).resolve() or (out.exists() and Path(draft).exists()
                                                  and os.path.samefile(out, draft)):
        raise IdentificationError(f"--out {show(out)}", "not the --hardware draft", "it would replace the draft")
    if _inside(out, Path(logs)):
        raise IdentificationError(f"--out {show(out)}", "outside the --logs folder", "it would replace a measurement")
    if os.path.lexists(out):
        if os.path.islink(out) or not out.is_file():
            raise IdentificationError(f"--out {show(out)}", "a new file or a regular file seca wrote",
                                      "it is a folder, a symlink or not a regular file")
        if not force and not seca_wrote(out):
            raise IdentificationError(f"--out {show(out)}", "a new file or an identified file seca wrote",
                                      "it exists and its first line is not seca's banner with the sha256 of the rest "
                                      "(a user's or an edited file); choose a new name, or --force")
    if _inside(report, Path(logs)) or _inside(Path(logs), report):
        raise IdentificationError(f"--report {show(report)}", "outside the --logs folder",
                                  "the report would replace or sit among the measurements")
    if _inside(out, report):
        raise IdentificationError(f"--report {show(report)}", "a folder that does not hold --out",
                                  "the report folder is replaced as a whole")
    try:
        check_output_folder(report, force)
    except OutputError as exc:
        raise IdentificationError("--report", "new, empty or seca's own report folder", str(exc)) from None


def write_outputs(out: Path, report_folder: Path | None, draft_text: str, result: FitResult,
                  notes: tuple[str, ...] = (), force: bool = False) -> list[Path]:
    """Render everything in memory, then write the report folder (with its manifest, by the output-folder rule of
    :mod:`seca.files.output`) and, last, the hardware file, atomically."""

    toml = identified_toml(draft_text, result, notes).encode("utf-8")
    folder = report_folder_of(out, report_folder)
    pictures = residual_figures(result)
    names = [f"report-residuals-{i + 1:02d}.png" for i in range(len(pictures))]
    files = {"report.md": report_markdown(result, names, notes).encode("utf-8"),
             "report.html": report_html(result, names, notes).encode("utf-8")}
    files.update(dict(zip(names, pictures, strict=True)))
    manifest = {"generator": "seca", "files": {n: hashlib.sha256(d).hexdigest() for n, d in sorted(files.items())}}
    files[MARKER] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")
    write_folder(folder, files, force)
    write_file_atomically(out, toml)
    return [*(folder / n for n in files if n != MARKER), out]
