"""The identified hardware file of ``seca identify fit``: the draft's text with the fitted values.

The hardware file is the draft's text with each identified value replaced (an SI number, 7 significant digits) and its
comment replaced by ``# identified: estimate +- sigma unit (1 sigma), from <experiments>; draft <value>``; a value the
logs do not identify keeps the draft's text and gets ``# not identified from these logs: draft value kept (<why>)``.
Everything else of the draft (other keys, comments, the gains) stays byte for byte. The result is parsed again
(:func:`seca.derivation.defaults.parse_hardware`) and must hold exactly the identified values. Experiment names in
comments are outside input: ASCII literals (:mod:`seca.files.escape`). Its first line, the banner with the sha256 of the
rest (:func:`with_banner`), is how seca knows a file it may replace (:func:`seca.files.owned.seca_wrote`). The
experiments that inform a value (:func:`informing_experiments`) are its share of the Fisher information of the
weighted Jacobian; the report (:mod:`.report`) names them too.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from seca.derivation.defaults import parse_hardware
from seca.errors import IdentificationError
from seca.files import owned
from seca.files.escape import ascii_literal
from seca.files.terminal import show
from seca.hardware.fields import FIELDS

from .result import Estimate, FitResult

_SECTION = re.compile(r"^\s*\[\s*([A-Za-z0-9_-]+)\s*\]\s*(?:#.*)?$")
_KEY = re.compile(r"""^(\s*)([A-Za-z0-9_-]+)(\s*=\s*)("(?:[^"\\]|\\.)*"|'[^']*'|[^\s#]+)\s*(#.*)?$""")
#: why a value follows another (:data:`seca.identification.model.TIED`)
TIE_REASONS = {"k_m": "follows motor.k_t by the draft's ratio (k_m = k_t in SI units)",
               "T_static_m": "follows motor.T_coulomb by the draft's ratio T_static / T_coulomb (not fitted apart: "
                             "docs/identify.md)"}
#: what the banner of the identified file names (seca.files.owned)
BANNER_WHAT = "identify fit: identified hardware file"
#: the identified file's first line: seca wrote a file whose first line is this plus the sha256 of the rest
BANNER = f"# seca {BANNER_WHAT}{owned.SHA256_TEXT}"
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
    """``body`` under the :data:`BANNER` line holding its sha256 (:func:`seca.files.owned.with_banner`): the proof
    that seca wrote the file."""
    return owned.with_banner(body, BANNER_WHAT, Path("identified.toml"))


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


