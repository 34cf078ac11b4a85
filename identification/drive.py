"""The rig's drive as the fit simulates it, and its table in a log folder (``drive.toml``).

:class:`Drive` is the ECU's drive on the per-sample path of ``Plant.advance`` (:mod:`seca.simulation.plant`):
the computation delay, the PWM's duty steps, then the zero-order hold; the H-bridge dead time's voltage loss and
the driver's current limit act inside the RK4 step of the plant (1)-(10), and the gear's efficiency and the
winding's heating enter as known plant values. A log folder states it in ``drive.toml`` (:data:`DRIVE_KEYS`):
the virtual rig writes it (:func:`drive_table`), the fit reads it (:func:`read_drive`, hostile input refused
with one :class:`IdentificationError` naming the key); without one, the drive of the paper's model.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seca.errors import IdentificationError
from seca.files.inputs import read_toml
from seca.files.terminal import show


@dataclass(frozen=True)
class Drive:
    """The rig's drive as the ECU's design states it (the per-sample path of ``Plant.advance``): the computation
    delay (of T_s: u_k applied from t_k + delay T_s, u_k-1 before), the PWM's duty steps per polarity of V_bus
    (0: a continuous voltage), and the H-bridge dead time's voltage loss (V) with the driver's current limit (A)
    inside the RK4 step. All off by default: the plant of the paper's model (1)-(10)."""

    delay: float = 0.0
    pwm_levels: int = 0
    V_bus: float = 12.0
    V_deadtime: float = 0.0
    i_max: float = math.inf
    #: other plant values (:data:`PLANT_PARAMETERS` names) the user states, e.g. the gear's backlash and efficiency
    known: tuple[tuple[str, float], ...] = ()

    def steps(self, voltage: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The logged voltages as the plant's RK4 steps, exactly as ``Plant.advance`` applies them: (voltage of
        each step, its fraction of T_s, the index of the step after which each sample t_k+1 is reached)."""
        applied = voltage.astype(float)
        if self.pwm_levels:
            levels = float(self.pwm_levels)
            applied = self.V_bus * np.clip(np.round(applied / self.V_bus * levels), -levels, levels) / levels
        if self.delay <= 0.0:
            return applied, np.ones(len(applied)), np.arange(len(applied))
        held = np.r_[0.0, applied[:-1]]
        if self.delay >= 1.0:
            return held, np.ones(len(applied)), np.arange(len(applied))
        u = np.column_stack([held, applied]).ravel()
        fractions = np.tile([self.delay, 1.0 - self.delay], len(applied))
        return u, fractions, 2 * np.arange(len(applied)) + 1


#: the drive table of a log folder (``drive.toml``, :data:`DRIVE_FILE`): the ECU's design values, each
#: (lowest, highest) admissible; absent keys are off. The names and units of the simulator's ``[plant]`` table
#: (docs/simulation.md), the current limit in amperes (an ECU states its limit, not a fraction of a stall current)
DRIVE_KEYS: dict[str, tuple[float, float]] = {
    "delay": (0.0, 1.0),  # of T_s: u_k applied from t_k + delay T_s
    "pwm_bits": (0.0, 16.0),  # duty resolution of V_max per polarity (an integer); 0: a continuous voltage
    "pwm_frequency": (1.0, 1e6),  # Hz
    "dead_time": (0.0, 1e-5),  # s per switching edge of each H-bridge leg
    "current_limit_a": (1e-3, 1e4),  # A, the driver's limit
    "gear_efficiency_forward": (0.05, 1.0),  # the gearbox's data sheet: the motor drives the load
    "gear_efficiency_back": (0.05, 1.0),  # the load drives the motor back
    "copper_coefficient": (0.0, 0.01),  # 1/K, the winding's R_m(T_w) = R_m (1 + alpha (T_w - 25 C))
    "winding_heat_capacity": (1e-3, 1e5),  # J/K, the motor's data sheet
    "winding_thermal_resistance": (1e-3, 1e3),  # K/W, winding to ambient, the motor's data sheet
}
DRIVE_FILE = "drive.toml"
#: the largest drive.toml read (a dozen keys fit in 1 KiB)
MAX_DRIVE_BYTES = 64 * 1024


def drive_from_table(table: object, V_max: float, source: str) -> Drive:
    """The :class:`Drive` a log folder's drive table states (hostile input: every key known, every value a finite
    number in its range, ``pwm_bits`` an integer; else one line naming the key). The dead-time loss is the
    simulator's, 2 t_dt f_pwm V_max (the mean of the two legs' edges per period); the PWM's bus is V_max."""

    if not isinstance(table, dict):
        raise IdentificationError(source, "a table of drive values", "not a table")
    settings = {"delay": 0.0, "pwm_bits": 0.0, "pwm_frequency": 20e3, "dead_time": 0.0, "current_limit_a": math.inf,
                "gear_efficiency_forward": 1.0, "gear_efficiency_back": 1.0, "copper_coefficient": 0.0,
                "winding_heat_capacity": 30.0, "winding_thermal_resistance": 3.0}
    for key, value in table.items():
        if key not in DRIVE_KEYS:
            shown = key.encode("ascii", "backslashreplace").decode("ascii")[:40]
            raise IdentificationError(f"{source}: {shown!r}", "a known drive key",
                                      f"unknown key (known: {', '.join(DRIVE_KEYS)})")
        low, high = DRIVE_KEYS[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
            raise IdentificationError(f"{source}: {key}", f"a number in [{low:g}, {high:g}]", "out of range or "
                                      "not a number")
        if key == "pwm_bits" and value != int(value):
            raise IdentificationError(f"{source}: {key}", "an integer number of bits", "not an integer")
        settings[key] = float(value)
    bits = int(settings["pwm_bits"])
    return Drive(delay=settings["delay"], pwm_levels=2**bits if bits else 0, V_bus=V_max,
                 V_deadtime=2.0 * settings["dead_time"] * settings["pwm_frequency"] * V_max,
                 i_max=settings["current_limit_a"],
                 known=(("gear_forward_loss", 1.0 / settings["gear_efficiency_forward"] - 1.0),
                        ("gear_back_loss", 1.0 - settings["gear_efficiency_back"]),
                        ("alpha_cu", settings["copper_coefficient"]), ("C_winding", settings["winding_heat_capacity"]),
                        ("R_thermal", settings["winding_thermal_resistance"])))


def read_drive(folder: Path, V_max: float) -> Drive:
    """The log folder's drive table (:data:`DRIVE_FILE`, TOML), the drive of the paper's model where there
    is none (no delay, a continuous voltage, no dead time, no current limit)."""

    path = folder / DRIVE_FILE
    if not os.path.lexists(path):
        return Drive()

    def refuse(rule: str, detail: str) -> IdentificationError:
        return IdentificationError(show(path), rule, detail)

    # the rig's own file, like the logs: a regular file (a FIFO, /dev/zero or a symlink refused), at most 64 KiB
    table = read_toml(path, MAX_DRIVE_BYTES, refuse, DRIVE_FILE, follow_symlinks=False)
    return drive_from_table(table, V_max, show(path))


def drive_table(effects: dict[str, Any], current_limit: float) -> str:
    """The rig's drive as its ECU states it (``drive.toml`` of the log folder, read by ``seca identify fit``): the
    scenario's delay, PWM and dead time, and the current limit in amperes; empty when the drive has none."""
    lines = [f"{key} = {float(effects[key])!r}" for key in ("delay", "pwm_bits", "pwm_frequency", "dead_time",
                                                                "gear_efficiency_forward", "gear_efficiency_back",
                                                                "copper_coefficient", "winding_heat_capacity",
                                                                "winding_thermal_resistance")
             if key in effects]
    if math.isfinite(current_limit):
        lines.append(f"current_limit_a = {float(current_limit)!r}")
    if not lines:
        return ""
    return "# the drive's design values (ECU): seca identify fit simulates them\n" + "\n".join(lines) + "\n"
