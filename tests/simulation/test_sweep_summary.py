"""The answer of `seca sweep` (simulation/sweep/summary.py, report.py) against independent computations.

Each number is recomputed here another way from the same table: percentiles from the order statistics by hand,
the CDF by counting, the yield's interval from the beta quantiles of Clopper-Pearson's definition, the rank
correlation as the Pearson correlation of hand-made ranks, and the Sobol indices of a function whose variance
decomposition is known in closed form. The report's escaping is checked with hostile names.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import beta

from seca.simulation.sweep import summary


def order_statistic_percentile(values: np.ndarray, percent: float) -> float:
    """The percentile as linear interpolation between the order statistics x_(floor h), x_(ceil h), h = (n-1) p."""
    ordered = sorted(float(v) for v in values)
    h = (len(ordered) - 1) * percent / 100.0
    low, high = math.floor(h), math.ceil(h)
    return ordered[low] + (h - low) * (ordered[high] - ordered[low])


def synthetic_table(units: int = 400, seed: int = 1) -> dict[str, np.ndarray]:
    """k_p drives the metric (monotone, non-linear); R_m and J_m do not."""
    rng = np.random.default_rng(seed)
    k_p, r_m, j_m = rng.normal(1.0, 0.1, units), rng.normal(1.0, 0.05, units), rng.uniform(0.9, 1.1, units)
    metric = np.exp(4.0 * (k_p - 1.0)) + 0.002 * rng.normal(size=units)
    return {"unit": np.arange(units), "k_p": k_p, "R_m": r_m, "J_m": j_m, "free_space.stroke_rms_mm": metric,
            "spec.stroke": metric < 1.3, "passed": metric < 1.3}


def test_percentiles_equal_the_order_statistics() -> None:
    table = synthetic_table()
    stats = summary.distribution(table["free_space.stroke_rms_mm"])
    for p in summary.PERCENTILES:
        assert stats["percentiles"][f"p{p}"] == pytest.approx(
            order_statistic_percentile(table["free_space.stroke_rms_mm"], p), rel=1e-12)
    assert stats["max"] == max(table["free_space.stroke_rms_mm"].tolist())


def test_histogram_and_cdf_count_the_values() -> None:
    values = np.array([0.1, 0.2, 0.2, 0.5, 0.9, 1.0, np.nan, np.inf])
    stats = summary.distribution(values, bins=4)
    assert stats["nonfinite"] == 2 and stats["units"] == 8
    assert sum(stats["histogram"]["counts"]) == 6
    finite = [0.1, 0.2, 0.2, 0.5, 0.9, 1.0]
    for x, f in zip(stats["cdf"]["x"], stats["cdf"]["F"], strict=True):
        assert f == sum(1 for v in finite if v <= x) / len(finite)
    assert stats["cdf"]["F"][-1] == 1.0
    assert stats["histogram"]["counts"] == [3, 1, 0, 2]  # bins of width 0.225 from 0.1: 0.5 in the second


@pytest.mark.parametrize(("passed", "units"), [(37, 40), (0, 25), (25, 25), (9340, 10000)])
def test_yield_and_its_clopper_pearson_interval(passed: int, units: int) -> None:
    verdicts = np.zeros(units, dtype=bool)
    verdicts[:passed] = True
    entry = summary.binomial_yield(np.random.default_rng(0).permutation(verdicts))
    assert entry["passed"] == passed and entry["units"] == units and entry["fraction"] == passed / units
    alpha = 1 - summary.CONFIDENCE
    low = 0.0 if passed == 0 else beta.ppf(alpha / 2, passed, units - passed + 1)
    high = 1.0 if passed == units else beta.ppf(1 - alpha / 2, passed + 1, units - passed)
    assert entry["interval"] == pytest.approx([low, high], abs=1e-9)
    assert entry["interval"][0] <= entry["fraction"] <= entry["interval"][1]


def test_the_parameter_that_drives_the_metric_ranks_first() -> None:
    table = synthetic_table()
    rows = summary.rank_correlations(table, ["R_m", "J_m", "k_p"], "free_space.stroke_rms_mm")
    assert rows[0]["parameter"] == "k_p" and rows[0]["rho"] > 0.95
    assert all(abs(r["rho"]) < 0.15 for r in rows[1:])
    negative = dict(table, **{"free_space.stroke_rms_mm": -table["free_space.stroke_rms_mm"]})
    assert summary.rank_correlations(negative, ["k_p"], "free_space.stroke_rms_mm")[0]["rho"] < -0.95


def test_rank_correlation_is_the_correlation_of_the_ranks() -> None:
    table = synthetic_table(units=200, seed=5)
    rows = {r["parameter"]: r["rho"] for r in summary.rank_correlations(table, ["R_m", "k_p"],
                                                                        "free_space.stroke_rms_mm")}
    ranks = {name: np.argsort(np.argsort(table[name])) for name in ("R_m", "k_p", "free_space.stroke_rms_mm")}
    for name in ("R_m", "k_p"):
        expected = np.corrcoef(ranks[name], ranks["free_space.stroke_rms_mm"])[0, 1]
        assert rows[name] == pytest.approx(expected, abs=1e-12)


def test_a_parameter_without_tolerance_has_no_rank_and_comes_last() -> None:
    table = dict(synthetic_table(), fixed=np.ones(400))
    rows = summary.rank_correlations(table, ["fixed", "k_p"], "free_space.stroke_rms_mm")
    assert [r["parameter"] for r in rows] == ["k_p", "fixed"] and rows[1]["rho"] is None


def test_sobol_indices_of_a_function_with_a_known_decomposition() -> None:
    """y = x1 + 0.5 x2 with x1, x2 uniform on [0, 1] and x3 unused: Var = (1 + 0.25)/12, so S1 = ST = 0.8, 0.2, 0."""
    problem = summary.sobol_problem(["x1", "x2", "x3"], [(0.0, 1.0)] * 3)
    points = summary.sobol_design(problem, 1024, seed=3)
    assert points.shape == (1024 * 5, 3)
    rows = {r["parameter"]: r for r in summary.sobol_indices(problem, points[:, 0] + 0.5 * points[:, 1], seed=3)}
    for name, expected in (("x1", 0.8), ("x2", 0.2), ("x3", 0.0)):
        assert rows[name]["S1"] == pytest.approx(expected, abs=0.05)
        assert rows[name]["ST"] == pytest.approx(expected, abs=0.05)
        assert rows[name]["ST_conf"] < 0.1


def test_worst_units_are_the_largest_values_with_a_diverged_run_first() -> None:
    table = synthetic_table(units=50)
    table["free_space.stroke_rms_mm"][17] = np.nan
    rows = summary.worst_units(table, ["k_p", "R_m"], "free_space.stroke_rms_mm", "s.toml", count=4)
    finite = [(v, u) for u, v in enumerate(table["free_space.stroke_rms_mm"]) if not math.isnan(v)]
    expected = [17, *(u for _, u in sorted(finite, reverse=True)[:3])]
    assert [r["unit"] for r in rows] == expected
    assert rows[1]["parameters"]["k_p"] == table["k_p"][expected[1]]
    assert rows[1]["command"] == f"seca sweep s.toml --unit {expected[1]} --export unit-{expected[1]}"


def test_the_rerun_command_is_quoted_for_the_shell() -> None:
    assert summary.rerun_command("my sweep;rm -rf ~.toml", 3) == "seca sweep 'my sweep;rm -rf ~.toml' --unit 3 " \
                                                                 "--export unit-3"


def test_summary_json_is_strict_json_with_null_for_nan() -> None:
    table = synthetic_table(units=30)
    table["free_space.stroke_rms_mm"][0] = np.inf
    document = summary.summarize(table, ["k_p", "R_m", "J_m"], "s.toml")
    text = summary.dumps(document)
    parsed = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-standard JSON constant {name}"))
    assert parsed["worst"]["free_space.stroke_rms_mm"][0]["value"] is None
    assert parsed["yield"]["items"]["spec.stroke"]["passed"] == int(table["spec.stroke"].sum())
    assert parsed["metrics"] == ["free_space.stroke_rms_mm"] and parsed["parameters"] == ["k_p", "R_m", "J_m"]


def test_terminal_summary_names_the_yield_and_the_top_tolerance() -> None:
    table = synthetic_table()
    lines = summary.terminal_lines(summary.summarize(table, ["R_m", "J_m", "k_p"], "s.toml"))
    passed = int(table["passed"].sum())
    assert lines[0].startswith(f"  yield {100 * passed / 400:.2f} %") and f"({passed} of 400 units)" in lines[0]
    ranking = next(line for line in lines if "ranked by |rho|" in line)
    first = ranking.split(": ", 1)[1].split(", ")[0]
    assert first.startswith("k_p (rho +") and float(first.split("+")[1].rstrip(")")) >= 0.95


HOSTILE = "<script>alert(1)</script>|`x`\n[link](javascript:1)"


def test_the_report_escapes_every_outside_name(tmp_path: Path) -> None:
    from seca.simulation.sweep import report as sweep_report
    from seca.simulation.sweep.identity import Chunking, Identity
    from seca.simulation.sweep.store import open_folder

    table = synthetic_table(units=40)
    table[HOSTILE] = table.pop("k_p")
    table[f"{HOSTILE}.metric"] = table.pop("free_space.stroke_rms_mm")
    document = summary.summarize(table, [HOSTILE, "R_m"], f"{HOSTILE}.toml")
    identity = Identity({"sweep": "0" * 64}, "test", Chunking(40, 40))
    folder = open_folder(tmp_path / "out", identity)
    names = sweep_report.write_report(folder, document)
    assert {"report.md", "report.html", "summary.json", "tornado.svg", "tornado.png"} <= set(names)
    html = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    markdown = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    for text in (html, markdown):
        assert "<script" not in text and "javascript:" not in text and "\n[link]" not in text
    blocks: list[list[str]] = [[]]
    for line in markdown.splitlines():  # a name never adds a cell: each table's rows have its header's "|" count
        if line.startswith("|"):
            blocks[-1].append(line)
        elif blocks[-1]:
            blocks.append([])
    tables = [block for block in blocks if block]
    assert len(tables) >= 4
    assert all(len({line.count("|") for line in block}) == 1 for block in tables)
    assert json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))["sweep_file"] == \
        f"{HOSTILE}.toml"
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text(encoding="utf-8"))
    assert set(names) <= set(manifest["files"])


def test_column_kinds_split_parameters_metrics_and_verdicts() -> None:
    table = synthetic_table(units=5)
    drawn, metrics, verdicts = summary.column_kinds(table, ["k_p", "R_m", "J_m", "absent"])
    assert (drawn, metrics, verdicts) == (["k_p", "R_m", "J_m"], ["free_space.stroke_rms_mm"], ["spec.stroke"])


def test_the_report_is_byte_identical_for_the_same_table(tmp_path: Path) -> None:
    from seca.simulation.sweep import report as sweep_report
    from seca.simulation.sweep.identity import Chunking, Identity
    from seca.simulation.sweep.store import open_folder

    contents = []
    for name in ("first", "second"):
        document = summary.summarize(synthetic_table(units=60), ["k_p", "R_m", "J_m"], "s.toml")
        folder = open_folder(tmp_path / name, Identity({"sweep": "1" * 64}, "t", Chunking(60, 60)))
        names = sweep_report.write_report(folder, document)
        contents.append({n: (tmp_path / name / n).read_bytes() for n in names})
    assert contents[0] == contents[1]


def test_the_correlation_ratio_sees_a_two_sided_effect_that_rho_misses() -> None:
    """y = (x - 1)^2: |rho| is near 0, eta^2 large; eta^2 recomputed here bin by bin with plain loops."""
    rng = np.random.default_rng(9)
    x, noise = rng.normal(1.0, 0.1, 2000), rng.normal(1.0, 0.1, 2000)
    y = (x - 1.0) ** 2
    rows = {r["parameter"]: r for r in summary.rank_correlations({"x": x, "noise": noise, "y": y}, ["x", "noise"], "y")}
    assert abs(rows["x"]["rho"]) < 0.1 and rows["x"]["eta2"] > 0.6  # deciles: the outer ones spread
    assert rows["noise"]["eta2"] < 0.02
    interior = [order_statistic_percentile(x, 10 * k) for k in range(1, 10)]  # the deciles
    bins: dict[int, list[float]] = {}
    for xi, yi in zip(x.tolist(), y.tolist(), strict=True):
        bins.setdefault(sum(1 for e in interior if xi >= e), []).append(yi)
    mean = sum(y.tolist()) / len(y)
    between = sum(len(v) * (sum(v) / len(v) - mean) ** 2 for v in bins.values())
    total = sum((yi - mean) ** 2 for yi in y.tolist())
    assert rows["x"]["eta2"] == pytest.approx(between / total, rel=1e-9)


def test_yield_per_operating_condition_counts_each_bin() -> None:
    """The yield per condition bin, counted here by hand: mu uniform on [0.2, 0.5], units fail only below 0.25, so
    the first third [0.2, 0.3] holds every failure and the others pass; the temperature does not act (each bin
    passes the same share up to sampling); a tolerance (k_p) is no condition and gets no bins."""
    rng = np.random.default_rng(5)
    mu, temperature, k_p = rng.uniform(0.2, 0.5, 900), rng.uniform(-30.0, 110.0, 900), rng.normal(1.0, 0.05, 900)
    passed = mu >= 0.25
    table = {"unit": np.arange(900), "k_p": k_p, "temperature_c": temperature, "mu": mu,
             "engagement.mu_error_percent": np.where(passed, 1.0, 9.0), "spec.mu": passed, "passed": passed}
    document = summary.summarize(table, ["k_p", "temperature_c", "mu"], "s.toml", {})
    conditions = document["yield"]["conditions"]
    assert set(conditions) == {"mu", "temperature_c"}
    low, high = mu.min(), mu.max()
    for b, cell in enumerate(conditions["mu"]["bins"]):
        edge_low, edge_high = low + b * (high - low) / 3, low + (b + 1) * (high - low) / 3
        inside = (mu >= edge_low) & ((mu < edge_high) if b < 2 else (mu <= edge_high))
        assert cell["units"] == int(inside.sum()) and cell["passed"] == int(passed[inside].sum())
        assert cell["low"] == pytest.approx(edge_low, abs=1e-12) and cell["high"] == pytest.approx(edge_high, abs=1e-12)
    assert sum(c["units"] for c in conditions["mu"]["bins"]) == 900
    assert conditions["mu"]["worst"] == conditions["mu"]["bins"][0]
    assert [c["fraction"] for c in conditions["mu"]["bins"][1:]] == [1.0, 1.0]
    lines = summary.terminal_lines(document)
    assert any(line.startswith("    by mu (an operating condition): [0.2") for line in lines)
