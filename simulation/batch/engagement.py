"""The engagement experiment over a batch of units: the modes, the desired angle through each unit's mu_hat and
Phi(mu_hat) (16), the clutch's mu(slip, T) per unit, as ``simulate_engagement`` does for one; the metrics of the
second half of ENGAGE per unit (:func:`~seca.simulation.batch.rows.engagement_row`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from seca.errors import ScenarioError
from seca.simulation.batch.clutch_torque import BatchShafts
from seca.simulation.batch.params import module_view, stacked_params
from seca.simulation.batch.plant import BatchPlant, normal_force
from seca.simulation.batch.rows import engagement_row
from seca.simulation.driveline import OBJECTIVES
from seca.simulation.faults import fault_injection
from seca.simulation.loop import Run
from seca.simulation.metrics import driveline_metrics
from seca.simulation.plant import friction_coefficient
from seca.simulation.scenario import clutch_settings, force_limit, force_target, plant_parameters


@dataclasses.dataclass
class _Engagement:
    """The per-unit inputs of an engagement batch (arrays over the units, or the trajectory they share)."""

    traj: dict[str, Any]
    t: np.ndarray
    mu: np.ndarray
    force: np.ndarray  # (N, n): the requested F_nd
    plant: BatchPlant
    clutch: dict[str, float]
    lining_start: np.ndarray  # deg C per unit: the lining at t = 0 (the ambient's)


def _engagement_setup(module: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]]) -> _Engagement:
    traj = scenarios[0]["trajectory"]
    per_unit = [clutch_settings(s.get("plant", {})) for s in scenarios]
    lining_start = np.array([settings.pop("lining_start") for settings in per_unit])
    clutch = per_unit[0]
    if any(s["trajectory"] != traj or settings != clutch for s, settings in zip(scenarios, per_unit, strict=True)):
        raise ValueError("the units of an engagement batch share the trajectory and the clutch's mu(slip, T)")
    t = np.arange(round(traj["duration"] / params[0].T_s)) * params[0].T_s
    mus, forces, plants = [], [], []
    for p, scenario in zip(params, scenarios, strict=True):
        if abs(p.T_s - params[0].T_s) > 0 or fault_injection(scenario.get("fault")) is not None:
            raise ScenarioError("scenario", "one sample time and no [fault] table in a sweep", "units differ")
        view = module_view(module, p)
        mu = float(scenario["truth"]["mu"][0])
        mean_force, variation = force_target(view, traj, mu)
        force = mean_force + variation * np.sin(2 * np.pi * traj["force_frequency"] * t)
        forces.append(np.where(t >= traj["engage_start"], force, 0.0))
        plants.append(plant_parameters(p, scenario.get("mismatch", {}), mu=mu, effects=scenario.get("plant", {}),
                                       force_scale=force_limit(view, p.mu_min)))
        mus.append(mu)
    return _Engagement(traj, t, np.array(mus), np.array(forces), BatchPlant(plants), clutch, lining_start)


class _Reference:
    """The engagement's desired motor angle per unit: the approach ramp, the dithered slip-ready hold, then the
    angle of the requested force through Phi(mu_hat) (16), through the 2nd-order filter (simulate.py)."""

    def __init__(self, module: Any, params: Any, setup: _Engagement) -> None:
        self.module, self.params, self.setup = module, params, setup
        self.filtered = np.zeros((3, len(setup.mu)))
        self.ready = setup.traj["slip_ready_fraction"] * params.theta_m_contact

    def __call__(self, k: int, mu_hat: np.ndarray, torque_target: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The filtered desired angle at t_k; from ENGAGE the torque layer's ``torque_target`` where given."""
        traj, p, time = self.setup.traj, self.params, self.setup.t[k]
        wn = traj["reference_bandwidth"]
        if time < traj["approach_end"]:
            target = self.ready * time / traj["approach_end"]
        elif time < traj["engage_start"]:
            dither = traj.get("slip_ready_dither", 0.0) * p.theta_m_contact
            phase = 2 * np.pi * traj.get("dither_frequency", 4.0) * (time - traj["approach_end"])
            target = self.ready + dither * np.sin(phase)
        elif torque_target is not None:
            target = torque_target
        else:
            target = np.asarray(self.module.motor_angle_for_force(mu_hat, self.setup.force[:, k], params=p))
        f = self.filtered
        accel = wn**2 * (target - f[0]) - 2 * wn * f[1]
        f[0] = f[0] + p.T_s * f[1]
        f[1] = f[1] + p.T_s * accel
        f[2] = accel
        return f[0].copy(), f[1].copy(), f[2].copy()


def _clutch(setup: _Engagement, k: int, heat: np.ndarray, params: Any) -> np.ndarray:
    """The true mu per unit at t_k (slip profile, adiabatic heating), set in the plant; the heat advanced."""
    traj, clutch, plant = setup.traj, setup.clutch, setup.plant
    share = min(max((setup.t[k] - traj["engage_start"]) / (traj["duration"] - traj["engage_start"]), 0.0), 1.0)
    slip = clutch["slip_speed_start"] + share * (clutch["slip_speed_end"] - clutch["slip_speed_start"])
    temperature = setup.lining_start + heat / clutch["clutch_heat_capacity"]
    mu_now = friction_coefficient(setup.mu, slip, temperature, clutch["mu_slip_gradient"],
                                  clutch["slip_speed_reference"], clutch["mu_temperature_gradient"])
    plant.set("mu", mu_now)
    heat += mu_now * params.R_c * normal_force(plant) * slip * params.T_s
    return mu_now


def batch_engagement(module: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]],
                     variant: str, objective: str = "paper") -> list[dict[str, Any]]:
    """The engagement metrics of every unit (:func:`engagement_row`), the units integrated at once: the modes,
    the reference through each unit's mu_hat, the clutch's mu(slip, T) per unit, as ``simulate_engagement``; with
    a ``[driveline]`` the shafts, the sensors and (``objective="torque"``) the torque layer's target
    (:class:`~seca.simulation.batch.clutch_torque.BatchShafts`) and the clutch engineer's metrics."""
    if objective not in OBJECTIVES or (objective == "torque" and "driveline" not in scenarios[0]):
        raise ValueError(f"objective: {objective!r} is not one of {OBJECTIVES} (torque needs a [driveline])")
    setup = _engagement_setup(module, params, scenarios)
    traj, t, plant = setup.traj, setup.t, setup.plant
    stacked = stacked_params(module, params)
    controller = module.Controller(params=stacked, batch=len(params), variant=variant)
    reference = _Reference(module, stacked, setup)
    shafts = None if "driveline" not in scenarios[0] else BatchShafts(
        module, stacked, params, scenarios, setup.clutch, setup.lining_start, objective, len(t))
    resolution = np.array([p.encoder_resolution for p in params])
    torque = np.array([s.get("disturbance", {}).get("torque", 0.0) for s in scenarios], dtype=float)
    start = np.array([s.get("disturbance", {}).get("start", 0.0) for s in scenarios], dtype=float)
    first = int(np.argmax(t >= traj["engage_start"] + 0.5 * (traj["duration"] - traj["engage_start"])))
    log = {name: np.zeros((len(params), len(t) - first)) for name in ("omega_m", "normal_force", "mu_true")}
    heat = np.zeros(len(params))
    mode = 0
    for k in range(len(t)):
        mode = 2 if t[k] >= traj["engage_start"] else 1 if t[k] >= traj["approach_end"] else mode
        if mode:
            controller.set_mode(np.full(len(params), mode, dtype=np.int64))
        plant.set("d_torque", np.where(t[k] >= start, torque, 0.0))
        mu_true = _clutch(setup, k, heat, stacked) if shafts is None else shafts.plant_update(k, plant, setup.mu)
        torque_target = None
        if shafts is not None and shafts.layer is not None:  # every sample (its filters run from the start)
            requested = shafts.settings["friction_surfaces"] * setup.mu * stacked.R_c * setup.force[:, k]
            torque_target = shafts.torque_target(plant, requested, bool(t[k] >= traj["engage_start"]),
                                                 np.asarray(controller.state.u_prev, dtype=float))
            shafts.log_mu_hat(k, shafts.mu_hat)  # mu_T after the layer's step, as simulate_engagement logs it
        target = reference(k, np.asarray(controller.mu_hat, dtype=float), torque_target)
        measured = np.round(plant.state[1] / resolution) * resolution
        if k >= first:
            log["omega_m"][:, k - first], log["normal_force"][:, k - first] = plant.state[2], normal_force(plant)
            log["mu_true"][:, k - first] = mu_true
        plant.advance(np.asarray(controller.step(measured, *target), dtype=float))
        if shafts is not None and shafts.layer is None:  # mu_hat after the step, as closed_loop logs it
            shafts.log_mu_hat(k, np.asarray(controller.mu_hat, dtype=float))
    mu_hat = np.asarray(controller.mu_hat if shafts is None or shafts.layer is None else shafts.mu_hat, dtype=float)
    safe = np.broadcast_to(np.asarray(controller.health) == module.HEALTH_FAULT, (len(params),))
    return [_engagement_unit(log, i, setup, first, float(np.broadcast_to(mu_hat, (len(params),))[i]), p, shafts,
                             bool(safe[i])) for i, p in enumerate(params)]


def _engagement_unit(log: dict[str, np.ndarray], i: int, setup: _Engagement, first: int, mu_hat: float,
                     params: Any, shafts: BatchShafts | None, safe_state: bool) -> dict[str, Any]:
    """Unit i's row from the logged second half of ENGAGE (the force and mu_hat metrics look at nothing else)
    and, on a driveline, the whole run's shafts (:func:`driveline_metrics`)."""
    window = len(setup.t) - first
    zero = np.zeros(window)
    run = Run(setup.t[first:], zero, zero, np.ascontiguousarray(log["omega_m"][i]), zero, zero, zero,
              np.full(window, mu_hat), zero, zero, np.ascontiguousarray(log["normal_force"][i]),
              np.ascontiguousarray(setup.force[i, first:]), mu_true=np.ascontiguousarray(log["mu_true"][i]),
              safe_state=safe_state)
    clutch = None
    if shafts is not None:
        whole = np.zeros(len(setup.t))
        full = Run(setup.t, whole, whole, whole, whole, whole, whole, shafts.unit_mu_hat(i), whole, whole,
                   whole, np.ascontiguousarray(setup.force[i]))
        full.driveline = shafts.unit_log(i)
        traj = setup.traj
        clutch = driveline_metrics(full, float(setup.mu[i]), params.R_c, shafts.settings["friction_surfaces"],
                                   traj["engage_start"], traj["reference_bandwidth"])
    return engagement_row(run, np.ones(window, dtype=bool), float(setup.mu[i]), params, clutch)
