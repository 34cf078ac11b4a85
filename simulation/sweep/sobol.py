"""Sobol indices of the tolerances for `seca sweep --sobol N`: a Saltelli design, run on the sweep's cluster.

The design lives in the space of the draw's uniform numbers (one per toleranced parameter and per operating
condition, as :func:`seca.simulation.sweep.file.draw_unit` uses them): SALib's Sobol-sequence sample of N base
points in [0, 1]^D gives N (D + 2) points (first and total order), each mapped through the parameter's own inverse
distribution function (:meth:`~seca.simulation.sweep.file.Tolerance.factor`), so the indices are those of the
tolerances as the sweep file states them (normal, uniform, truncated, list). The points are run in chunks on the
cluster by :func:`design_units` (the batched routes of :mod:`seca.simulation.batch` for each of the sweep's
scenarios, through their public pieces) and analyzed by SALib (:func:`seca.simulation.sweep.summary.sobol_indices`).

The operating condition ``mu`` enters engagement only and is left out of a free-space design. The design is not
resumable (it is not written per chunk): it is a separate, smaller run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.special import ndtri

from seca.errors import AuditFailedError, HardwareError
from seca.hardware.fields import implausible_allowed
from seca.simulation.batch.engagement import batch_engagement
from seca.simulation.batch.free_space import batch_free_space
from seca.simulation.batch.params import unit_params
from seca.simulation.batch.rows import FREE_SPACE_METRICS
from seca.simulation.batch.units import nominal_backend, physical, unit_hardware_text, unit_scenario
from seca.simulation.sweep import summary
from seca.simulation.sweep.file import TOLERANCES, WEAR, uniform_ranges

#: keeps a uniform number off 0 and 1, where a normal's inverse distribution function is infinite
_EDGE = 2.0**-53


def design_parameters(spec: Any) -> list[str]:
    """The parameters of the design: every drawn parameter that varies and that the sweep's scenarios depend on
    (the clutch's mu enters engagement only)."""
    names = []
    for name in spec.parameter_names():
        if name == "mu" and ("engagement" not in spec.scenarios or spec.mu[1] <= spec.mu[0]):
            continue
        if name == "temperature_c" and spec.temperature[1] <= spec.temperature[0]:
            continue
        if name == WEAR and spec.wear[1] <= spec.wear[0]:
            continue
        names.append(name)
    return names


def drawn_values(spec: Any, names: Sequence[str], u: np.ndarray) -> dict[str, float]:
    """A unit's drawn values for the uniform numbers ``u`` (one per name), the others at their median: the
    mapping of ``draw_unit`` (each tolerance's factor x / x_nom, the temperature and mu uniform over their
    ranges, per_unit each measurement's factor 1 + sigma ndtri(u))."""

    given = dict(zip(names, np.clip(u, _EDGE, 1.0 - _EDGE), strict=True))
    drawn: dict[str, float] = {}
    for tolerance in spec.tolerances:
        nominal = spec.nominal[TOLERANCES[tolerance.name][0][0]]
        drawn[tolerance.name] = tolerance.factor(float(given.get(tolerance.name, 0.5)), nominal)
    for name, (low, high) in uniform_ranges(spec).items():
        drawn[name] = float(low + (high - low) * given.get(name, 0.5))
    if getattr(spec, "measurement_error", None):

        for name, sigma in spec.measurement_error.items():
            drawn[f"{name}_measurement"] = float(1.0 + sigma * ndtri(given.get(f"{name}_measurement", 0.5)))
    return {name: drawn[name] for name in spec.parameter_names()}


def design_units(spec: Any, draws: Sequence[dict[str, float]]) -> dict[str, np.ndarray]:
    """The float metrics of every scenario of the sweep for units with the given drawn values, each scenario
    integrated as one batch (the pieces of ``batch.run_units``: the unit's scenario and, per_unit, its measured
    parameters); a unit whose measured file is refused has NaN metrics."""
    backend = nominal_backend(spec)
    params: list[Any] = []
    for drawn in draws:
        if not physical(spec, drawn):  # a parameter that changed its sign: refused, as in run_units
            params.append(None)
            continue
        try:
            params.append(unit_params(backend.module, unit_hardware_text(spec, drawn), spec.audit)
                          if spec.calibrated else backend.params)
        except (HardwareError, AuditFailedError):
            params.append(None)
    good = [i for i, p in enumerate(params) if p is not None]
    columns: dict[str, np.ndarray] = {}
    for scenario in spec.scenarios if good else ():
        arguments = (backend.module, [params[i] for i in good],
                     [unit_scenario(spec, scenario, draws[i]) for i in good], spec.variant)
        rows = batch_free_space(*arguments) if scenario == "free_space" else batch_engagement(
            *arguments, getattr(spec, "objective", "paper"))
        if scenario == "free_space":
            rows = [{FREE_SPACE_METRICS[k]: v for k, v in row.items() if k in FREE_SPACE_METRICS}
                    for row in rows]
        for key in (rows[0] if rows else {}):
            if all(isinstance(row[key], float | int | None) and not isinstance(row[key], bool) for row in rows):
                column = np.full(len(draws), np.nan)
                for i, row in zip(good, rows, strict=True):
                    column[i] = np.nan if row[key] is None else row[key]
                columns[f"{scenario}.{key}"] = column
    return columns


def _chunk(spec: Any, names: Sequence[str], points: np.ndarray) -> dict[str, np.ndarray]:
    """One task (on a worker): the design points' metrics, under the spec's plausibility rule."""

    with implausible_allowed(bool(getattr(spec, "allow_implausible", False))):
        return design_units(spec, [drawn_values(spec, names, row) for row in points])


def sobol_analysis(spec: Any, base_samples: int, client: Any, chunk_size: int) -> dict[str, Any]:
    """Run the Saltelli design of ``base_samples`` on the Dask ``client`` in chunks and return the ``sobol``
    section of the summary: per metric S1 and ST with their confidence intervals."""
    names = design_parameters(spec)
    problem = summary.sobol_problem(names, [(0.0, 1.0)] * len(names))
    points = summary.sobol_design(problem, base_samples, seed=int(spec.seed) % 2**32)
    futures = [client.submit(_chunk, spec, names, points[start:start + chunk_size], pure=False)
               for start in range(0, len(points), chunk_size)]
    parts = [future.result() for future in futures]
    outputs = {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}
    return {"base_samples": base_samples, "points": len(points), "parameters": names,
            "space": "the uniform numbers of the draw (each parameter through its own distribution)",
            "metrics": {name: summary.sobol_indices(problem, values, seed=int(spec.seed) % 2**32)
                        for name, values in outputs.items()}}
