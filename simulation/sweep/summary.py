"""The answer of `seca sweep`: the distribution of every metric, the yield against the spec, the worst units and
the sensitivity of each metric to the tolerances.

The table is one row per unit (:func:`seca.simulation.sweep.store.read_table`): ``unit``, the drawn parameters (the
sweep file's tolerances), the metrics ``<scenario>.<metric>_<unit>`` (floats) and the verdicts (booleans:
``passed`` and one per spec item). Everything here is computed from that table alone:

- percentiles (1, 5, 50, 95, 99) of each metric over its finite values, a histogram and the empirical CDF
  F(x) = #{values <= x} / n at the histogram's edges; non-finite values (a unit whose run diverged) counted apart;
- the yield k / n (overall and per spec item) with its exact (Clopper-Pearson) binomial confidence interval: a
  yield from n units is an estimate of the production yield, and the interval says how good;
- the yield per operating condition (mu over life, the soak temperature, the kiss point's wear: conditions of use,
  not production spreads), in equal-width bins of each, and its worst bin;
- the worst units of each metric with their drawn parameters, and the command that reruns one;
- a sensitivity ranking per metric: Spearman's rank correlation rho between each drawn parameter and the metric
  over the Monte Carlo sample (monotone effects, any scale; scipy.stats.spearmanr). Sobol indices (S1, ST with
  confidence intervals) need their own Saltelli design and are computed by :func:`sobol_indices` (SALib).
"""

from __future__ import annotations

import json
import math
import shlex
from collections.abc import Sequence
from pathlib import PurePath
from typing import Any

import numpy as np
from SALib.analyze import sobol as sobol_analysis_of
from SALib.sample import sobol as sobol_sampling
from scipy.stats import binomtest, spearmanr

from seca.files.terminal import show

PERCENTILES = (1, 5, 50, 95, 99)
#: the confidence level of every interval (yield, Sobol)
CONFIDENCE = 0.95
HISTOGRAM_BINS = 20
#: quantile bins of a parameter for the correlation ratio eta^2 (deciles)
CORRELATION_RATIO_BINS = 10
WORST_UNITS = 5
#: the drawn columns that are operating conditions, not part tolerances (sweep/file.py CONDITIONS and WEAR)
OPERATING_CONDITIONS = ("mu", "temperature_c", "wear_mm")
#: equal-width bins of an operating condition's range for its yield
CONDITION_BINS = 3
#: the tolerances named per metric in the terminal summary
TOP_TOLERANCES = 3

Table = dict[str, np.ndarray]


def column_kinds(table: Table, parameters: Sequence[str]) -> tuple[list[str], list[str], list[str]]:
    """(parameters, metrics, verdicts) of the table: the drawn parameters as the sweep file names them, the
    float columns that are not parameters, the boolean ``spec.<item>`` columns."""
    drawn = [p for p in parameters if p in table]
    verdicts = [n for n, v in table.items() if np.asarray(v).dtype == bool and n.startswith("spec.")]
    metrics = [n for n, v in table.items() if n != "unit" and n not in drawn and np.asarray(v).dtype.kind == "f"]
    return drawn, metrics, verdicts


# --- distributions -------------------------------------------------------------------------------------------------

def distribution(values: np.ndarray, bins: int = HISTOGRAM_BINS) -> dict[str, Any]:
    """Percentiles (linear interpolation between order statistics), mean, extremes, histogram and empirical CDF of
    the finite values; ``nonfinite`` counts the others."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    document: dict[str, Any] = {"units": int(values.size), "nonfinite": int(values.size - finite.size)}
    if finite.size == 0:
        return document
    quantiles = np.percentile(finite, PERCENTILES)
    counts, edges = np.histogram(finite, bins=bins)
    ordered = np.sort(finite)
    cdf = np.searchsorted(ordered, edges, side="right") / finite.size
    document.update({
        "percentiles": {f"p{p}": float(q) for p, q in zip(PERCENTILES, quantiles, strict=True)},
        "mean": float(finite.mean()), "min": float(ordered[0]), "max": float(ordered[-1]),
        "histogram": {"edges": edges.tolist(), "counts": counts.tolist()},
        "cdf": {"x": edges.tolist(), "F": cdf.tolist()},
    })
    return document


# --- yield ---------------------------------------------------------------------------------------------------------

def binomial_yield(passed: np.ndarray, confidence: float = CONFIDENCE) -> dict[str, Any]:
    """k of n units pass: the yield k/n and its exact two-sided Clopper-Pearson interval at ``confidence``."""

    passed = np.asarray(passed, dtype=bool)
    units, count = int(passed.size), int(passed.sum())
    if units == 0:
        return {"passed": 0, "units": 0, "fraction": None, "interval": None, "confidence": confidence}
    interval = binomtest(count, units).proportion_ci(confidence_level=confidence, method="exact")
    return {"passed": count, "units": units, "fraction": count / units,
            "interval": [float(interval.low), float(interval.high)], "confidence": confidence,
            "method": "Clopper-Pearson (exact binomial)"}


def condition_yields(table: Table, parameters: Sequence[str], bins: int = CONDITION_BINS) -> dict[str, Any]:
    """The yield per operating condition: for each condition column that varies, the units in ``bins``
    equal-width bins of its drawn range (the last bin closed; a non-finite value in no bin), each bin's binomial
    yield, and the worst bin; mu only in a sweep that runs the engagement (free space does not depend on it)."""
    result: dict[str, Any] = {}
    passed = np.asarray(table["passed"], dtype=bool)
    engagement = any(name.startswith("engagement.") for name in table)
    for name in (n for n in OPERATING_CONDITIONS if n in parameters and (n != "mu" or engagement)):
        values = np.asarray(table[name], dtype=float)
        finite = np.isfinite(values)
        if not finite.any():
            continue
        low, high = float(np.min(values[finite])), float(np.max(values[finite]))
        if not high > low:
            continue
        edges = np.linspace(low, high, bins + 1)
        index = np.where(finite, np.minimum(np.searchsorted(edges, np.where(finite, values, low), side="right") - 1,
                                            bins - 1), -1)
        cells = [{"low": float(edges[b]), "high": float(edges[b + 1]), **binomial_yield(passed[index == b])}
                 for b in range(bins)]
        judged = [c for c in cells if c["fraction"] is not None]
        result[name] = {"bins": cells, "worst": min(judged, key=lambda c: c["fraction"]) if judged else None}
    return result


# --- sensitivity ---------------------------------------------------------------------------------------------------

def rank_correlations(table: Table, parameters: Sequence[str], metric: str) -> list[dict[str, Any]]:
    """Spearman's rho (and its p-value) of ``metric`` with each drawn parameter, over the units where the metric
    is finite, and the correlation ratio eta^2 (:func:`correlation_ratio`: rho misses an effect of both signs, as
    of a kiss point off either way on an absolute error); sorted by |rho|, largest first. A parameter that does
    not vary (no tolerance) has rho None, last."""

    y = np.asarray(table[metric], dtype=float)
    keep = np.isfinite(y)
    rows = []
    for name in parameters:
        x = np.asarray(table[name], dtype=float)[keep]
        if x.size < 3 or np.ptp(x) == 0 or np.ptp(y[keep]) == 0:
            rows.append({"parameter": name, "rho": None, "p_value": None, "eta2": None})
            continue
        result = spearmanr(x, y[keep])
        rows.append({"parameter": name, "rho": float(result.statistic), "p_value": float(result.pvalue),
                     "eta2": correlation_ratio(x, y[keep])})
    return sorted(rows, key=lambda row: (row["rho"] is None, -abs(row["rho"] or 0.0), row["parameter"]))


def correlation_ratio(x: np.ndarray, y: np.ndarray, bins: int = CORRELATION_RATIO_BINS) -> float | None:
    """eta^2 = Var(E[y | x's quantile bin]) / Var(y): the share of the metric's variance explained by the parameter
    alone, two-sided effects included (a first-order Sobol index estimated from the Monte Carlo sample; biased up
    by about (bins - 1) / n). None when y does not vary or the sample is too small for the bins."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    total = float(np.sum((y - y.mean()) ** 2))
    if y.size < 2 * bins or total == 0.0 or np.ptp(x) == 0:
        return None
    edges = np.quantile(x, np.linspace(0.0, 1.0, bins + 1))
    group = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
    counts = np.bincount(group, minlength=bins)
    sums = np.bincount(group, weights=y, minlength=bins)
    used = counts > 0
    between = float(np.sum(counts[used] * (sums[used] / counts[used] - y.mean()) ** 2))
    return between / total


def sobol_problem(names: Sequence[str], bounds: Sequence[tuple[float, float]]) -> dict[str, Any]:
    """SALib's problem: the tolerances as uniform ranges [low, high] (a normal's +-3 sigma, a list's extremes)."""
    return {"num_vars": len(names), "names": list(names), "bounds": [[float(a), float(b)] for a, b in bounds]}


def sobol_design(problem: dict[str, Any], base_samples: int, seed: int) -> np.ndarray:
    """The Saltelli design of SALib: base_samples x (D + 2) points (first and total order, no second order)."""

    return sobol_sampling.sample(problem, base_samples, calc_second_order=False, seed=seed)


def sobol_indices(problem: dict[str, Any], outputs: np.ndarray, seed: int,
                  confidence: float = CONFIDENCE) -> list[dict[str, Any]]:
    """S1 and ST of one metric over the Saltelli design (SALib's estimators, bootstrap confidence intervals),
    sorted by ST, largest first. Points whose metric is not finite make the indices undefined: None."""

    outputs = np.asarray(outputs, dtype=float)
    if not np.all(np.isfinite(outputs)) or np.ptp(outputs) == 0:
        return [{"parameter": n, "S1": None, "S1_conf": None, "ST": None, "ST_conf": None} for n in problem["names"]]
    result = sobol_analysis_of.analyze(problem, outputs, calc_second_order=False, conf_level=confidence, seed=seed,
                           print_to_console=False)
    rows = [{"parameter": name, "S1": float(result["S1"][i]), "S1_conf": float(result["S1_conf"][i]),
             "ST": float(result["ST"][i]), "ST_conf": float(result["ST_conf"][i])}
            for i, name in enumerate(problem["names"])]
    return sorted(rows, key=lambda row: (-row["ST"], row["parameter"]))


# --- worst units ---------------------------------------------------------------------------------------------------

def rerun_command(sweep_file: str, unit: int, export: str | None = None) -> str:
    """The shell command that writes one unit's hardware file and scenario (quoted for a POSIX shell)."""
    export = export or f"unit-{unit}"
    return " ".join(shlex.quote(part) for part in ("seca", "sweep", sweep_file, "--unit", str(unit), "--export",
                                                  export))


def worst_units(table: Table, parameters: Sequence[str], metric: str, sweep_file: str,
                count: int = WORST_UNITS) -> list[dict[str, Any]]:
    """The ``count`` units with the largest value of ``metric`` (a non-finite value first: a diverged run is the
    worst), with their drawn parameters, verdict and the command that reruns each."""
    values = np.asarray(table[metric], dtype=float)
    key = np.where(np.isfinite(values), values, np.inf)
    order = np.lexsort((np.asarray(table["unit"]), -key))[:count]
    rows = []
    for i in order:
        unit = int(table["unit"][i])
        rows.append({"unit": unit, "value": float(values[i]),
                     "passed": bool(table["passed"][i]) if "passed" in table else None,
                     "parameters": {p: float(table[p][i]) for p in parameters},
                     "command": rerun_command(sweep_file, unit)})
    return rows


# --- the whole answer ----------------------------------------------------------------------------------------------

def summarize(table: Table, parameters: Sequence[str], sweep_file: str,
              limits: dict[str, float] | None = None) -> dict[str, Any]:
    """The summary document (summary.json): units, yield, distributions, rank correlations, worst units.

    ``limits`` maps a metric to the spec's upper bound on it; the worst units (the largest values) are listed for
    those metrics, for every metric when the spec bounds none.
    """
    drawn, metrics, verdicts = column_kinds(table, parameters)
    units = int(np.asarray(table["unit"]).size)
    judged = [m for m in metrics if m in (limits or {})] or metrics
    document: dict[str, Any] = {
        "sweep_file": sweep_file, "sweep_name": PurePath(sweep_file).name, "units": units,
        "parameters": drawn, "metrics": metrics,
        "limits": {m: float(v) for m, v in (limits or {}).items() if m in metrics},
        "refused": int(np.sum(table["refused"])) if "refused" in table else 0,
        # units whose controller ended latched in its safe state (engagement: they fail)
        "safe_state": int(np.sum(table["engagement.safe_state"])) if "engagement.safe_state" in table else 0,
        "yield": {"overall": binomial_yield(table["passed"]) if "passed" in table else None,
                  "items": {name: binomial_yield(table[name]) for name in verdicts},
                  "conditions": condition_yields(table, drawn) if "passed" in table else {}},
        "distributions": {name: distribution(table[name]) for name in metrics},
        "sensitivity": {"method": "spearman", "metrics": {name: rank_correlations(table, drawn, name)
                                                          for name in metrics}},
        "worst": {name: worst_units(table, drawn, name, sweep_file) for name in judged},
    }
    return document


def _percent(fraction: float | None) -> str:
    return "-" if fraction is None else f"{100 * fraction:.2f} %"


def yield_text(entry: dict[str, Any] | None) -> str:
    """``93.4 % [92.9 %, 93.9 %] (9340 of 10000)`` with the confidence level."""
    if not entry or entry["fraction"] is None:
        return "no units"
    low, high = entry["interval"]
    return (f"{_percent(entry['fraction'])} [{_percent(low)}, {_percent(high)}] at "
            f"{100 * entry['confidence']:.0f} % confidence ({entry['passed']} of {entry['units']} units)")


def _ranking_text(rows: list[dict[str, Any]]) -> str:
    ranked = [r for r in rows if r["rho"] is not None][:TOP_TOLERANCES]
    return ", ".join(f"{show(r['parameter'])} (rho {r['rho']:+.2f})" for r in ranked) or "no tolerance varies"


def _eta_text(rows: list[dict[str, Any]]) -> str:
    ranked = sorted((r for r in rows if r.get("eta2") is not None), key=lambda r: -r["eta2"])[:TOP_TOLERANCES]
    return ", ".join(f"{show(r['parameter'])} ({r['eta2']:.2f})" for r in ranked) or "-"


def terminal_lines(document: dict[str, Any]) -> list[str]:
    """The terminal summary: the yield (overall, per spec item), each metric's median / p95 / p99 and its three
    most influential tolerances, the worst unit and the command to rerun it."""
    lines = [f"  yield {yield_text(document['yield']['overall'])}"]
    if document.get("refused"):
        lines.append(f"    {document['refused']} units refused (their measured hardware file breaks a rule of "
                     "seca's: no controller is generated; they fail)")
    if document.get("safe_state"):
        lines.append(f"    {document['safe_state']} units ended in the safe state (a monitor of the safety layer "
                     "latched, the clutch opened; they fail)")
    lines += [f"    {show(name)}: {yield_text(entry)}" for name, entry in document["yield"]["items"].items()]
    for name, entry in document["yield"].get("conditions", {}).items():
        lines.append(f"    by {show(name)} (an operating condition): " + "; ".join(
            f"[{c['low']:.4g}, {c['high']:.4g}] {_percent(c['fraction'])} ({c['passed']} of {c['units']})"
            for c in entry["bins"]))
    for name in document["metrics"]:
        stats = document["distributions"][name]
        if "percentiles" not in stats:
            lines.append(f"  {show(name)}: no finite value ({stats['nonfinite']} units)")
            continue
        p = stats["percentiles"]
        extra = f", {stats['nonfinite']} not finite" if stats["nonfinite"] else ""
        limit = document.get("limits", {}).get(name)
        bound = "" if limit is None else f" (spec <= {limit:.4g})"
        lines.append(f"  {show(name)}{bound}: p50 {p['p50']:.4g}, p95 {p['p95']:.4g}, p99 {p['p99']:.4g}, max "
                     f"{stats['max']:.4g}{extra}")
        rows = document["sensitivity"]["metrics"][name]
        lines.append(f"    ranked by |rho|: {_ranking_text(rows)}")
        lines.append(f"    ranked by eta^2 (effects of both signs): {_eta_text(rows)}")
        sobol = document.get("sobol", {}).get("metrics", {}).get(name)
        if sobol:
            ranked = [r for r in sobol if r["ST"] is not None and r["ST_conf"] is not None][:TOP_TOLERANCES]
            lines.append("    Sobol ST: " + (", ".join(f"{show(r['parameter'])} {r['ST']:.2f}+-{r['ST_conf']:.2f}"
                                                      for r in ranked) or "- (the metric does not vary)"))
        worst = document["worst"].get(name, [])[:1]
        for row in worst:
            lines.append(f"    worst unit {row['unit']}: {row['value']:.4g}; rerun: {show(row['command'])}")
    return lines


def json_ready(value: Any) -> Any:
    """The document with every non-finite float (JSON has no NaN or infinity) as None."""
    if isinstance(value, dict):
        return {key: json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(document: dict[str, Any]) -> str:
    """summary.json: strict JSON (no NaN), keys in the document's order, a final newline."""

    return json.dumps(json_ready(document), indent=2, allow_nan=False) + "\n"
