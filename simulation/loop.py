"""The closed loop of ``seca simulate``, sample by sample, and the run it logs (:class:`Run`).

The loop per sample T_s: encoder quantization of theta_m -> controller step (generated NumPy or C) -> voltage
(already saturated by the controller to +-V_max) held over the sample, PWM-quantized and, with a computation
delay, applied from t_k + delay T_s -> plant (:mod:`seca.simulation.plant`, (1)-(10), fixed-step RK4 at T_s / 20).
Every logged quantity of sample k is the plant at the sample instant t_k (the one the controller's theta_md(t_k)
refers to) and the voltage then computed and held over [t_k, t_k+1]. The modes: free space, SLIP_READY, ENGAGE.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from seca.simulation.backends import Backend
from seca.simulation.faults import FaultInjection
from seca.simulation.plant import Plant

MODE_SLIP_READY, MODE_ENGAGE = 1, 2


@dataclass
class Run:
    """One simulated run: arrays over the samples."""

    time: np.ndarray
    theta_m: np.ndarray
    theta_md: np.ndarray
    omega_m: np.ndarray
    stroke: np.ndarray
    stroke_desired: np.ndarray
    voltage: np.ndarray
    mu_hat: np.ndarray
    phi1_hat: np.ndarray
    phi2_hat: np.ndarray
    normal_force: np.ndarray
    force_desired: np.ndarray
    lyapunov: tuple[np.ndarray, np.ndarray] | None = None  # V(k) and -K z_k^2 with --monitor
    applied_voltage: np.ndarray | None = None  # the voltage the winding's driver applied from t_k (delay, PWM)
    current: np.ndarray | None = None  # i_m(t_k)
    winding_temperature: np.ndarray | None = None  # T_w(t_k), deg C
    mu_true: np.ndarray | None = None  # the clutch's true mu over the run (slip speed, temperature)
    stroke_per_motor_angle: float = 0.0  # beta / N_g (m/rad): the motor angle as stroke, rigid gear train
    driveline: dict[str, np.ndarray] | None = None  # the shafts of a [driveline] scenario (simulation.driveline)
    safe_state: bool = False  # the controller ended in its safe state (health HEALTH_FAULT: a monitor latched)

    @property
    def stroke_error(self) -> np.ndarray:
        return self.stroke_desired - self.stroke

    @property
    def motor_stroke(self) -> np.ndarray:
        """The motor angle as a stroke, beta theta_m / N_g: what the encoder sees (the paper's Figs 6-8 (a))."""
        return self.stroke_per_motor_angle * self.theta_m


def ended_in_safe_state(backend: Backend, controller: object) -> bool:
    """Whether the controller's health reads HEALTH_FAULT (the generated NumPy or C controller's; False for a
    baseline, which has none)."""
    health = getattr(controller, "health", None)
    fault = getattr(backend.module, "HEALTH_FAULT", None)
    return health is not None and fault is not None and bool(np.all(np.asarray(health) == fault))


def _progress(label: str, fraction: float) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r  {label}: {100 * fraction:5.1f} %")
        sys.stderr.flush()


def _field(controller: object, name: str) -> float:
    state = controller.state
    return float(getattr(state, name))


def closed_loop(backend: Backend, plant: Plant, controller: object, t: np.ndarray, theta_md: np.ndarray,
                dtheta_md: np.ndarray, ddtheta_md: np.ndarray, disturbance: dict[str, float], label: str,
                force_desired: np.ndarray | None = None, engage_at: float | None = None,
                slip_ready_at: float | None = None, reference_update: Any = None, monitor: Any = None,
                plant_update: Any = None, fault: FaultInjection | None = None) -> Run:
    """Run ``controller`` on ``plant`` over the samples ``t``: the desired motion given (free space) or computed
    per sample by ``reference_update(k, controller)`` (engagement), the plant's mu per sample by
    ``plant_update(k, plant)``, SLIP_READY from ``slip_ready_at`` and ENGAGE from ``engage_at``, the scenario's
    disturbance torque and ``fault``; ``monitor`` records the Lyapunov function of every sample."""
    p = backend.params
    n = len(t)
    log = {name: np.zeros(n) for name in ("theta_m", "omega_m", "stroke", "voltage", "mu_hat", "phi1_hat",
                                          "phi2_hat", "normal_force", "theta_md", "applied", "current",
                                          "winding", "mu_true")}
    mode = 0
    for k in range(n):
        if slip_ready_at is not None and t[k] >= slip_ready_at:
            mode = MODE_SLIP_READY
        if engage_at is not None and t[k] >= engage_at:
            mode = MODE_ENGAGE
        if mode:
            controller.set_mode(mode)
        plant.set("d_torque", disturbance.get("torque", 0.0) if t[k] >= disturbance.get("start", 0.0) else 0.0)
        log["mu_true"][k] = plant.parameters.values["mu"] if plant_update is None else plant_update(k, plant)
        reference = (theta_md[k], dtheta_md[k], ddtheta_md[k]) if reference_update is None else \
            reference_update(k, controller)
        measured = round(plant.theta_m / p.encoder_resolution) * p.encoder_resolution
        if fault is not None:
            measured = fault.measure(t[k], measured, p.encoder_resolution, k)
            reference = fault.reference(t[k], reference, k)
        u = float(controller.step(measured, *reference))
        # the plant at the sample instant t_k, where the controller compares theta_m with theta_md(t_k)
        log["theta_md"][k] = reference[0]
        log["theta_m"][k], log["omega_m"][k] = plant.theta_m, plant.state[2]
        force = plant.normal_force
        log["stroke"][k], log["voltage"][k], log["normal_force"][k] = plant.stroke, u, force
        log["current"][k], log["winding"][k] = plant.state[0], plant.state[5]
        if monitor is not None:
            monitor.record(controller, u, force > 0.0, mode)
        plant.advance(u)
        log["applied"][k] = plant.applied
        if fault is not None:
            fault.after_advance(plant, t[k])
        log["mu_hat"][k] = float(controller.mu_hat)
        log["phi1_hat"][k], log["phi2_hat"][k] = _field(controller, "phi1_hat"), _field(controller, "phi2_hat")
        if k % 500 == 0:
            _progress(label, k / n)
    if sys.stderr.isatty():
        sys.stderr.write("\r" + " " * 60 + "\r")
    stroke_desired = p.beta * log["theta_md"] / p.N_g
    return Run(t, log["theta_m"], log["theta_md"], log["omega_m"], log["stroke"], stroke_desired, log["voltage"],
               log["mu_hat"], log["phi1_hat"], log["phi2_hat"], log["normal_force"],
               np.zeros(n) if force_desired is None else force_desired, stroke_per_motor_angle=p.beta / p.N_g,
               applied_voltage=log["applied"], current=log["current"], winding_temperature=log["winding"],
               mu_true=log["mu_true"], safe_state=ended_in_safe_state(backend, controller))
