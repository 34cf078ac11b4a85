"""A sweep's rows and columns: the metrics of a unit per scenario under their sweep names (the free-space metrics
of Table I, the engagement's force, torque (6) and mu_hat errors), the row of a refused unit (NaN, it fails), and
the columns of a chunk of units: the draws, the metrics, ``refused``, one boolean per spec item and ``passed``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from seca.simulation.loop import Run
from seca.simulation.metrics import IDENTIFIABLE_BAND_FRACTION, engagement_metrics
from seca.simulation.sweep.file import SPEC_ITEMS, SweepSpec, draw_unit

FREE_SPACE_METRICS = {"rms_mm": "stroke_rms_mm", "max_mm": "stroke_max_mm", "settling_s": "settling_s",
                      "peak_voltage": "peak_voltage_v", "motor_rms_mm": "motor_rms_mm",
                      "motor_max_mm": "motor_max_mm"}


ENGAGEMENT_METRICS = ("force_error_rms_percent", "force_error_rms_n", "clutch_torque_error_rms_percent",
                      "mu_hat_final", "mu_error_percent", "mu_bias_percent", "friction_band_fraction",
                      "mu_identifiable", "safe_state")
#: the boolean metrics (False in a refused unit's row)
BOOLEAN_METRICS = ("mu_identifiable", "safe_state")
#: the clutch engineer's metrics of an engagement on a [driveline] (simulation/metrics.py driveline_metrics): the
#: held torque's static offset as |%| (the spec bounds it) and signed, the rms and max torque error in slip, the
#: engagement time (NaN: no lock-up), the lock-up jerk, the energy the lining dissipated and mu_hat's error against
#: the lining's true mu at the last sample in slip (the rated mu moves with the lining's temperature), and the time
#: the pack slipped again after its first lock-up
DRIVELINE_METRICS = ("held_torque_error_percent", "torque_offset_percent", "torque_error_rms_percent",
                     "torque_error_max_percent", "engagement_time_s", "lockup_jerk_rad_s3", "dissipated_energy_J",
                     "mu_error_in_slip_percent", "slip_after_lockup_s")


def engagement_row(run: Run, engaged: np.ndarray, mu: float, params: Any,
                   shafts: dict[str, Any] | None = None) -> dict[str, Any]:
    """The engagement metrics of ``seca simulate engagement`` over the second half of ENGAGE (``engaged``): the
    normal force against the *requested* F_nd, the clutch torque, mu_hat at the end against the true mu of the
    run, whether mu_hat is identifiable (the motor outside the friction band omega_eps, simulate.py) and whether the
    controller ended in its safe state (a monitor latched: 0 V, the clutch opens); with a
    driveline, its metrics (``shafts``: :func:`~seca.simulation.metrics.driveline_metrics`) as
    :data:`DRIVELINE_METRICS`."""
    metrics = engagement_metrics(run, mu, params.R_c, engaged)
    in_band = float(np.mean(np.abs(run.omega_m[engaged]) < params.omega_eps))
    return {**({} if shafts is None else clutch_row(shafts)),
            "force_error_rms_percent": metrics["requested_force_rms_error_percent"],
            "force_error_rms_n": metrics["requested_force_rms_error_N"],
            "clutch_torque_error_rms_percent": metrics["clutch_torque_rms_error_percent"],
            "mu_hat_final": float(run.mu_hat[-1]), "mu_error_percent": float(100 * abs(run.mu_hat[-1] - mu) / mu),
            "mu_bias_percent": float(100 * (run.mu_hat[-1] - mu) / mu),  # signed: for the sensitivity ranking
            "friction_band_fraction": in_band, "mu_identifiable": in_band <= IDENTIFIABLE_BAND_FRACTION,
            "safe_state": bool(run.safe_state)}


def clutch_row(shafts: dict[str, Any]) -> dict[str, Any]:
    """The driveline metrics under their sweep names (None, no lock-up or no slip after the transient: NaN)."""
    offset = shafts["torque_offset_percent"]
    return {"held_torque_error_percent": None if offset is None else abs(offset),
            **{name: shafts[name] for name in DRIVELINE_METRICS[1:]}}


def prefixed(scenario: str, metrics: dict[str, Any]) -> dict[str, Any]:
    if scenario == "free_space":
        metrics = {FREE_SPACE_METRICS[key]: value for key, value in metrics.items() if key in FREE_SPACE_METRICS}
    return {f"{scenario}.{key}": (math.nan if value is None else value) for key, value in metrics.items()}


def metric_names(spec: SweepSpec) -> tuple[str, ...]:
    """The metric columns of the sweep's scenarios, in a fixed order."""
    names: list[str] = []
    if "free_space" in spec.scenarios:
        names += [f"free_space.{name}" for name in FREE_SPACE_METRICS.values()]
    if "engagement" in spec.scenarios:
        names += [f"engagement.{name}" for name in (*(DRIVELINE_METRICS if spec.driveline else ()),
                                                    *ENGAGEMENT_METRICS)]
    return tuple(names)


def refused_row(spec: SweepSpec) -> dict[str, Any]:
    return {**{name: (False if name.endswith(BOOLEAN_METRICS) else math.nan) for name in metric_names(spec)},
            "refused": True}


def unit_columns(spec: SweepSpec, indices: Sequence[int], rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Rows to columns: unit, the draws, the metrics, refused, the spec items and passed."""
    draws = [draw_unit(spec, int(index)) for index in indices]
    columns: dict[str, np.ndarray] = {"unit": np.array([int(i) for i in indices], dtype=np.int64)}
    for name in spec.parameter_names():
        columns[name] = np.array([d[name] for d in draws], dtype=float)
    for name in metric_names(spec):
        kind = bool if name.endswith(BOOLEAN_METRICS) else float
        columns[name] = np.array([row[name] for row in rows], dtype=kind)
    columns["refused"] = np.array([row["refused"] for row in rows], dtype=bool)
    passed = ~columns["refused"]
    for item, limit in spec.spec.items():
        met = columns[SPEC_ITEMS[item][1]] <= limit  # NaN (refused) is not met
        columns[f"spec.{item}"] = met
        passed = passed & met
    if "engagement.safe_state" in columns:  # a unit whose clutch opened on a latched fault is no good unit
        passed = passed & ~columns["engagement.safe_state"]
    columns["passed"] = passed
    return columns
