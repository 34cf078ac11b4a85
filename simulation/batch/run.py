"""The run of a sweep's units, by two routes with the same numbers: :func:`run_units` integrates each scenario's
units as one batch (:mod:`seca.simulation.batch.free_space`, :mod:`seca.simulation.batch.engagement`);
:func:`run_units_loop`, the baseline, runs each unit alone through the single-unit simulator
(:mod:`seca.simulation.experiments`) on a backend generated from the unit's hardware file."""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from seca.errors import AuditFailedError, HardwareError, ScenarioError
from seca.simulation.backends import Backend
from seca.simulation.batch.engagement import batch_engagement
from seca.simulation.batch.free_space import batch_free_space
from seca.simulation.batch.params import module_view, unit_params
from seca.simulation.batch.rows import engagement_row, prefixed, refused_row, unit_columns
from seca.simulation.batch.units import nominal_backend, physical, single_unit_hardware
from seca.simulation.driveline import driveline_settings
from seca.simulation.experiments import simulate_engagement, simulate_free_space
from seca.simulation.metrics import driveline_metrics, free_space_metrics
from seca.simulation.scenario import force_target, move_height
from seca.simulation.sweep.file import SweepSpec, draw_unit


def _engagement_row(backend: Any, scenario: dict[str, Any], variant: str, objective: str) -> dict[str, Any]:
    """One unit's engagement metrics at its true mu, from the single-unit ``simulate_engagement`` (with a
    driveline, its metrics as ``seca simulate engagement`` reports them)."""
    mu = float(scenario["truth"]["mu"][0])
    traj = scenario["trajectory"]
    run = simulate_engagement(backend, scenario, mu, variant=variant, objective=objective)
    engaged = run.time >= traj["engage_start"] + 0.5 * (traj["duration"] - traj["engage_start"])
    shafts = None
    if "driveline" in scenario:
        surfaces = driveline_settings(scenario["driveline"])["friction_surfaces"]
        shafts = driveline_metrics(run, mu, backend.params.R_c, surfaces, traj["engage_start"],
                                   traj["reference_bandwidth"])
    return engagement_row(run, engaged, mu, backend.params, shafts)


def _free_space_row(backend: Any, scenario: dict[str, Any], variant: str) -> dict[str, Any]:
    p = backend.params
    move_stroke = p.beta * move_height(p, scenario["trajectory"], "scenario") / p.N_g
    run = simulate_free_space(backend, scenario, variant)
    return free_space_metrics(run, scenario["trajectory"], move_stroke)


def _unit_backend(spec: SweepSpec, text: str, nominal: Any, folder: Path) -> Any:
    """The nominal backend when the unit's file is the nominal text, else the generation of the unit's file."""

    if not spec.calibrated:
        return nominal
    path = folder / "unit.toml"
    path.write_text(text, encoding="utf-8")
    return Backend(path, "numpy")


def run_units_loop(spec: SweepSpec, indices: Sequence[int]) -> dict[str, np.ndarray]:
    """The baseline route: each unit alone through the single-unit simulator (``simulate_free_space`` /
    ``simulate_engagement`` on a backend generated from the unit's hardware file), sharing nothing with the batch
    route but the plant and the controller modules and the unit's files. The same columns as :func:`run_units`."""
    nominal = nominal_backend(spec)
    rows = []
    with tempfile.TemporaryDirectory(prefix="seca-sweep-") as folder:
        for index in indices:
            text, scenarios = single_unit_hardware(spec, int(index))
            row: dict[str, Any] = {}
            try:
                if not physical(spec, draw_unit(spec, int(index)), scenarios):
                    raise HardwareError("tolerances", "x > 0", "a drawn parameter changed its sign")
                backend = _unit_backend(spec, text, nominal, Path(folder))
                if not _setup_possible(backend.module, backend.params, scenarios):
                    raise HardwareError("tolerances", "a unit its scenarios can run on", "an end-of-line reject")
            except _refusals():
                rows.append(refused_row(spec))
                continue
            if "free_space" in spec.scenarios:
                row.update(prefixed("free_space", _free_space_row(backend, scenarios["free_space"], spec.variant)))
            if "engagement" in spec.scenarios:
                row.update(prefixed("engagement", _engagement_row(backend, scenarios["engagement"], spec.variant,
                                                                  spec.objective)))
            rows.append({**row, "refused": False})
    return unit_columns(spec, indices, rows)


def run_units(spec: SweepSpec, indices: Sequence[int]) -> dict[str, np.ndarray]:
    """Units ``indices`` of the sweep, one row each: ``unit``, the drawn parameters (:meth:`SweepSpec.
    parameter_names`), the metrics per scenario (``free_space.stroke_rms_mm``, ``engagement.mu_error_percent``,
    ...), ``refused`` (per_unit: the unit's measured hardware file breaks a rule of seca's, so no controller is
    generated; its metrics are NaN and it fails), one boolean per spec item (``spec.<item>``) and ``passed``.
    Each scenario is integrated as one batch. A unit's row does not depend on the others in ``indices`` (tested).
    """
    backend = nominal_backend(spec)
    module = backend.module
    cases = [single_unit_hardware(spec, int(index)) for index in indices]
    params: list[Any] = []
    for index, (text, scenarios) in zip(indices, cases, strict=True):
        try:
            if not physical(spec, draw_unit(spec, int(index)), scenarios):
                params.append(None)
            else:
                unit = unit_params(module, text, spec.audit) if spec.calibrated else backend.params
                params.append(unit if _setup_possible(module, unit, scenarios) else None)
        except _refusals():
            params.append(None)
    good = [i for i, p in enumerate(params) if p is not None]
    rows: list[dict[str, Any]] = [refused_row(spec) if p is None else {"refused": False} for p in params]
    if good and "free_space" in spec.scenarios:
        results = batch_free_space(module, [params[i] for i in good],
                                   [cases[i][1]["free_space"] for i in good], spec.variant)
        for i, result in zip(good, results, strict=True):
            rows[i].update(prefixed("free_space", result))
    if good and "engagement" in spec.scenarios:
        results = batch_engagement(module, [params[i] for i in good],
                                   [cases[i][1]["engagement"] for i in good], spec.variant, spec.objective)
        for i, result in zip(good, results, strict=True):
            rows[i].update(prefixed("engagement", result))
    return unit_columns(spec, indices, rows)


def _setup_possible(module: Any, params: Any, scenarios: dict[str, dict[str, Any]]) -> bool:
    """Whether the unit's scenarios can run on its controller's parameters: the free-space move inside the unit's
    free stroke (:func:`move_height`, the unit's kiss point in per_unit mode), the engagement's force within what
    its actuator reaches (:func:`force_target`). A unit that breaks one is a refused unit (an end-of-line
    reject), never a failed chunk."""
    view = module_view(module, params)
    try:
        if "free_space" in scenarios:
            move_height(params, scenarios["free_space"]["trajectory"])
        if "engagement" in scenarios:
            document = scenarios["engagement"]
            force_target(view, document["trajectory"], float(document["truth"]["mu"][0]))
    except ScenarioError:
        return False
    return True


def _refusals() -> tuple[type[Exception], ...]:
    """What refuses a unit's generation: a broken rule, a failed proof obligation."""

    return HardwareError, AuditFailedError
