"""The metrics of a run: Table I's stroke error rms / max, settling time and peak voltage (free space), and over
the second half of ENGAGE the normal force against the requested F_nd, the clutch torque T_c = mu R_c F_n (6)
against mu R_c F_nd, and mu_hat against the true mu (engagement)."""

from __future__ import annotations

from typing import Any

import numpy as np

from seca.simulation.loop import Run

#: settling band, a fraction of the move's stroke (the usual 2 % criterion)
SETTLING_BAND = 0.02


#: above this fraction of the late ENGAGE samples inside the friction regressor's band omega_eps, mu_hat is
#: reported as not identifiable (measured: 8 % on the reference, 12-14 % on compact with a 0.005 deg encoder,
#: both within 1.1 %; 44-53 % with 0.02 deg and 100 % with 0.05 deg, 6-14 % off)
IDENTIFIABLE_BAND_FRACTION = 0.25


def settling_time(run: Run, start: float, until: float, target: float, band: float) -> float | None:
    """Settling time of a move starting at ``start``: the time after it from which the stroke stays within
    ``band`` (m) of the end point ``target`` (m) up to ``until``; None if it does not settle in that window."""
    return _time_to_stay_inside(run.time, np.abs(run.stroke - target) > band, start, until)


def _time_to_stay_inside(time: np.ndarray, outside: np.ndarray, start: float, until: float) -> float | None:
    """Time after ``start`` from which ``outside`` stays False up to ``until``; None if it is still True at the
    window's last sample."""
    window = (time >= start) & (time < until)
    indices = np.flatnonzero(window & outside)
    if len(indices) == 0:
        return 0.0
    last = indices[-1]
    return float(time[last + 1] - start) if last + 1 < len(time) and window[last + 1] else None


def free_space_metrics(run: Run, trajectory: dict[str, Any], move_stroke: float) -> dict[str, Any]:
    """Table I's metrics of one run: stroke error rms / max (mm), settling time, peak voltage, encoder side."""
    error = run.stroke_error
    # the error the encoder sees, theta_md - theta_m, in stroke units beta / N_g: without the transmission's
    # wind-up (plate friction over k_a), which no motor-side controller observes
    motor_error = run.stroke_desired - run.motor_stroke
    return {
        "rms_mm": float(np.sqrt(np.mean(error**2)) * 1e3),
        "max_mm": float(np.max(np.abs(error)) * 1e3),
        "settling_s": settling_time(run, trajectory["move_start"], trajectory.get("sine_start", run.time[-1]),
                                    move_stroke, SETTLING_BAND * move_stroke),
        "peak_voltage": float(np.max(np.abs(run.voltage))),
        "motor_rms_mm": float(np.sqrt(np.mean(motor_error**2)) * 1e3),
        "motor_max_mm": float(np.max(np.abs(motor_error)) * 1e3),
    }


def engagement_metrics(run: Run, mu: float, clutch_radius: float, engaged: np.ndarray) -> dict[str, float]:
    """What the user asked for, over the second half of ENGAGE: the normal force against the requested F_nd, the
    clutch torque T_c = mu(t) R_c F_n (6) against T_c,d = mu R_c F_nd at the run's rated mu (the torque a clutch
    of the rated mu gives under the requested force: the paper's objective), and mu_hat against the true mu at the
    end (which slip speed and temperature move away from the rated value)."""
    mu_true = run.mu_true if run.mu_true is not None else np.full(len(run.time), mu)
    force_error = run.force_desired - run.normal_force
    torque_desired = mu * clutch_radius * run.force_desired
    torque_error = torque_desired - mu_true * clutch_radius * run.normal_force
    rms = float(np.sqrt(np.mean(run.force_desired[engaged] ** 2)))
    torque_rms = float(np.sqrt(np.mean(torque_desired[engaged] ** 2)))
    return {
        "requested_force_rms_error_N": float(np.sqrt(np.mean(force_error[engaged] ** 2))),
        "requested_force_rms_error_percent": float(100 * np.sqrt(np.mean(force_error[engaged] ** 2)) / rms),
        "clutch_torque_rms_error_Nm": float(np.sqrt(np.mean(torque_error[engaged] ** 2))),
        "clutch_torque_rms_error_percent": float(100 * np.sqrt(np.mean(torque_error[engaged] ** 2)) / torque_rms),
        "mu_true_final": float(mu_true[-1]),
        "mu_hat_error_vs_final_percent": float(100 * abs(run.mu_hat[-1] - mu_true[-1]) / mu_true[-1]),
    }


def force_error_parts(requested: np.ndarray, reference: np.ndarray, force: np.ndarray,
                      judged: np.ndarray) -> dict[str, float]:
    """The requested-force error F_nd - F_n over ``judged`` split into its parts, each % of the request's rms:
    the static offset (the mean error: a worn kiss point, a progressive pack, which a position loop does not see),
    the reference shaping (F_nd against the force the filtered reference angle asks for through the true Phi(mu),
    the scenario's filter), and the tracking (that force against F_n: the controller and mu_hat). The three are
    not additive in rms; the offset is signed (negative: the force is low)."""
    scale = float(np.sqrt(np.mean(requested[judged] ** 2)))
    error = force[judged] - requested[judged]

    def rms(values: np.ndarray) -> float:
        return float(100 * np.sqrt(np.mean(values**2)) / scale)

    return {"static_offset_percent": float(100 * np.mean(error) / scale),
            "varying_rms_percent": rms(error - np.mean(error)),
            "reference_shaping_rms_percent": rms(reference[judged] - requested[judged]),
            "tracking_rms_percent": rms(force[judged] - reference[judged])}


def mu_settling_time(run: Run, mu: float, start: float) -> float | None:
    """Time after ENGAGE from which mu_hat stays within 5 % of the true mu (None if it does not)."""
    return _time_to_stay_inside(run.time, np.abs(run.mu_hat - mu) > 0.05 * mu, start, np.inf)


#: after ENGAGE, the clutch torque is judged from when the reference filter (2nd order, critically damped at
#: reference_bandwidth w_n) has settled to 1 %: about 6.6 / w_n
FILTER_SETTLING = 6.6
#: the lock-up jerk is the peak |d a_out / dt| from this long before lock-up to this long after it (s)
JERK_WINDOW = (0.02, 0.5)


def lockup_index(driveline: dict[str, np.ndarray], time: np.ndarray, start: float) -> int | None:
    """The first sample after ``start`` from which the pack stays locked to the end; None if it does not."""
    locked = (driveline["locked"] > 0.5) & (time >= start)
    unlocked_after = np.flatnonzero(~locked & (time >= start))
    if not locked.any():
        return None
    first = int(np.flatnonzero(locked)[0]) if len(unlocked_after) == 0 else int(unlocked_after[-1]) + 1
    return first if first < len(time) else None


#: the keys of :func:`driveline_metrics`
DRIVELINE_METRIC_NAMES = ("torque_error_rms_percent", "torque_error_max_percent", "torque_offset_percent",
                          "engagement_time_s", "slip_rate_at_lockup_rad_s2", "lockup_jerk_rad_s3",
                          "dissipated_energy_J", "mu_in_slip_end", "mu_error_in_slip_percent",
                          "slip_after_lockup_s")


def driveline_metrics(run: Run, mu: float, clutch_radius: float, surfaces: float, engage_start: float,
                      bandwidth: float) -> dict[str, Any]:
    """What a clutch engineer measures on a run with a driveline: the clutch torque in slip against the requested
    T_d = n mu R_c F_nd (rms, max and the static offset, % of the request), over the samples in slip from the
    reference's settling after ENGAGE to lock-up (a locked pack carries what the driveline needs, not the
    request: its samples are not judged); the engagement time (ENGAGE to the lock-up that lasts), the time the
    pack slipped again after its first lock-up (a re-slip: the capacity fell below the torque it carried), the
    slip speed's rate at lock-up, the lock-up jerk (peak |d a_out/dt| of the output side, rad/s^3) and the energy
    the lining dissipated (J)."""
    shafts = run.driveline
    assert shafts is not None
    if len(run.time) < 2:  # no slip to judge, no jerk to differentiate
        return {**dict.fromkeys(DRIVELINE_METRIC_NAMES), "dissipated_energy_J": float(shafts["dissipated_energy"][-1])}
    time, step = run.time, float(run.time[1] - run.time[0])
    lock = lockup_index(shafts, time, engage_start)
    end = len(time) if lock is None else lock
    locked = shafts["locked"] > 0.5
    judged = (time >= engage_start + FILTER_SETTLING / bandwidth) & (np.arange(len(time)) < end) & ~locked
    locked_after_start = np.flatnonzero(locked & (time >= engage_start))
    first_lock = int(locked_after_start[0]) if len(locked_after_start) else None
    requested = surfaces * mu * clutch_radius * run.force_desired
    error = shafts["clutch_torque"] - requested
    scale = float(np.mean(np.abs(requested[judged]))) if judged.any() else float("nan")
    jerk = np.gradient(shafts["output_acceleration"], step)
    if lock is not None:
        window = (time >= time[lock] - JERK_WINDOW[0]) & (time <= time[lock] + JERK_WINDOW[1])
        rate = (shafts["slip"][max(lock - 1, 0)] - shafts["slip"][max(lock - 11, 0)]) / (10 * step)
    return {
        "torque_error_rms_percent": float(100 * np.sqrt(np.mean(error[judged] ** 2)) / scale) if judged.any()
        else None,
        "torque_error_max_percent": float(100 * np.max(np.abs(error[judged])) / scale) if judged.any() else None,
        "torque_offset_percent": float(100 * np.mean(error[judged]) / scale) if judged.any() else None,
        "engagement_time_s": None if lock is None else float(time[lock] - engage_start),
        "slip_rate_at_lockup_rad_s2": None if lock is None else float(rate),
        "lockup_jerk_rad_s3": None if lock is None else float(np.max(np.abs(jerk[window]))),
        "dissipated_energy_J": float(shafts["dissipated_energy"][-1]),
        "mu_in_slip_end": float(shafts["mu"][end - 1]),
        # mu_hat at that same sample: what the estimate said of the slipping pack (the paper's adapts on after a
        # lock-up, the torque layer holds it)
        "mu_error_in_slip_percent": float(100 * abs(run.mu_hat[end - 1] - shafts["mu"][end - 1])
                                          / shafts["mu"][end - 1]),
        # 0 when it never locks (no re-slip; engagement_time_s says there was no lock-up)
        "slip_after_lockup_s": 0.0 if first_lock is None else float(np.count_nonzero(~locked[first_lock:]) * step),
    }
