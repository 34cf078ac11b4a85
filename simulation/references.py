"""The free-space experiment's desired motion theta_md and its first two derivatives: a minimum-jerk stroke of the
scenario's height (:func:`~seca.simulation.scenario.move_height`), then a sine around its end point, faded in by a
smoothstep so that speed and acceleration stay continuous (the controller's inputs of (20)-(21))."""

from __future__ import annotations

import numpy as np

from seca.simulation.scenario import move_height


def minimum_jerk(t: np.ndarray, start: float, duration: float, height: float) -> tuple[np.ndarray, ...]:
    """Position, speed, acceleration of a minimum-jerk move of ``height`` starting at ``start``."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    inside = (t >= start) & (t <= start + duration)
    position = height * (10 * s**3 - 15 * s**4 + 6 * s**5)
    speed = np.where(inside, height * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration, 0.0)
    accel = np.where(inside, height * (60 * s - 180 * s**2 + 120 * s**3) / duration**2, 0.0)
    return position, speed, accel


def free_space_reference(params: object, trajectory: dict[str, float]) -> tuple[np.ndarray, ...]:
    """theta_md, its speed and acceleration: a minimum-jerk stroke, then a sine around the end point."""
    p = params
    n = round(trajectory["duration"] / p.T_s)
    t = np.arange(n) * p.T_s
    height = move_height(p, trajectory)
    position, speed, accel = minimum_jerk(t, trajectory["move_start"], trajectory["move_time"], height)
    amplitude = trajectory.get("sine_amplitude_fraction", 0.0) * p.theta_m_contact
    w = 2 * np.pi * trajectory.get("sine_frequency", 1.0)
    start = trajectory.get("sine_start", trajectory["duration"])
    fade = trajectory.get("sine_fade_in", 0.1)  # s: a smoothstep envelope keeps speed and acceleration continuous
    s = np.clip((t - start) / fade, 0.0, 1.0)
    ramp = np.where((t > start) & (t < start + fade), 1.0, 0.0)
    envelope, d_envelope = 3 * s**2 - 2 * s**3, ramp * 6 * s * (1 - s) / fade
    dd_envelope = ramp * 6 * (1 - 2 * s) / fade**2
    tau = np.maximum(t - start, 0.0)
    wave, d_wave, dd_wave = amplitude * np.sin(w * tau), amplitude * w * np.cos(w * tau), -amplitude * w**2 * np.sin(
        w * tau)
    position = position + envelope * wave
    speed = speed + d_envelope * wave + envelope * d_wave
    accel = accel + dd_envelope * wave + 2 * d_envelope * d_wave + envelope * dd_wave
    return t, position, speed, accel
