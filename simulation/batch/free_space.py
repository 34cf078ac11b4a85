"""The free-space experiment over a batch of units: every unit's minimum-jerk move through the batch controller on
its own plant, Table I's metrics per unit (:func:`~seca.simulation.metrics.free_space_metrics`), bit for bit those
of ``seca simulate free-space`` on the unit's files."""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from seca.errors import ScenarioError
from seca.simulation.batch.params import module_view, stacked_params
from seca.simulation.batch.plant import BatchPlant
from seca.simulation.faults import fault_injection
from seca.simulation.loop import Run
from seca.simulation.metrics import free_space_metrics
from seca.simulation.plant import PlantParameters
from seca.simulation.references import free_space_reference
from seca.simulation.scenario import force_limit, move_height, plant_parameters


def _free_space_setup(view: SimpleNamespace, scenario: dict[str, Any]) -> tuple[PlantParameters, tuple, float]:
    p = view.params
    trajectory = scenario["trajectory"]
    move_stroke = p.beta * move_height(p, trajectory, "scenario") / p.N_g
    if fault_injection(scenario.get("fault")) is not None:
        raise ScenarioError("scenario: fault", "no [fault] table in a sweep", "a sweep simulates healthy units")
    plant = plant_parameters(p, scenario.get("mismatch", {}), mu=p.mu_0, effects=scenario.get("plant", {}),
                             force_scale=force_limit(view, p.mu_min))
    return plant, free_space_reference(p, trajectory), move_stroke


def batch_free_space(module: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]],
                     variant: str) -> list[dict[str, Any]]:
    """Table I's metrics of every unit (one row each, :func:`free_space_metrics`), the units integrated at once."""
    setups = [_free_space_setup(module_view(module, p), s) for p, s in zip(params, scenarios, strict=True)]
    t = setups[0][1][0]
    if any(len(s[1][0]) != len(t) for s in setups):
        raise ValueError("the units of a batch run the same number of samples")
    references = [np.array([s[1][k] for s in setups]) for k in (1, 2, 3)]  # (N, n) each
    plant = BatchPlant([s[0] for s in setups])
    controller = module.Controller(params=stacked_params(module, params), batch=len(params), variant=variant)
    resolution = np.array([p.encoder_resolution for p in params])
    torque = np.array([s.get("disturbance", {}).get("torque", 0.0) for s in scenarios], dtype=float)
    start = np.array([s.get("disturbance", {}).get("start", 0.0) for s in scenarios], dtype=float)
    log = {name: np.zeros((len(params), len(t))) for name in ("theta_m", "stroke", "voltage")}
    for k in range(len(t)):
        plant.set("d_torque", np.where(t[k] >= start, torque, 0.0))
        measured = np.round(plant.state[1] / resolution) * resolution
        u = np.asarray(controller.step(measured, *(r[:, k] for r in references)), dtype=float)
        log["theta_m"][:, k], log["stroke"][:, k], log["voltage"][:, k] = plant.state[1], plant.stroke, u
        plant.advance(u)
    rows = []
    for i, (p, scenario) in enumerate(zip(params, scenarios, strict=True)):
        theta_md = np.ascontiguousarray(references[0][i])
        zero = np.zeros(len(t))
        run = Run(t, np.ascontiguousarray(log["theta_m"][i]), theta_md, zero, np.ascontiguousarray(log["stroke"][i]),
                  p.beta * theta_md / p.N_g, np.ascontiguousarray(log["voltage"][i]), zero, zero, zero, zero, zero,
                  stroke_per_motor_angle=p.beta / p.N_g)
        rows.append(free_space_metrics(run, scenario["trajectory"], setups[i][2]))
    return rows
