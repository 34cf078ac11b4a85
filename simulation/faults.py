"""The faults a scenario's ``[fault]`` table injects into the loop (docs/controller.md, "Safety layer"): a frozen
or miscounting encoder, a seized rotor, NaN or spike bursts on the measured angle, a broken reference; checked
when the scenario is read (:func:`fault_injection`) and applied per sample by :class:`FaultInjection`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from seca.errors import ScenarioError
from seca.simulation.plant import Plant

#: the faults a scenario's ``[fault]`` table can inject (docs/controller.md, "Safety layer"): kind -> what it does
FAULT_KINDS = {
    "frozen_encoder": "the measured angle stays at its value at `start`",
    "lost_counts": "from `start` the encoder reports `counts` counts less (negative: more)",
    "stuck_motor": "the rotor is seized at `start` (angle held, speed 0; the current still flows)",
    "nan_burst": "the measured angle is NaN",
    "spike_burst": "the measured angle is offset by `magnitude` rad, alternating in sign",
    "broken_reference": "the desired angle is NaN every second sample and `magnitude` rad off in between",
}


@dataclass
class FaultInjection:
    """A ``[fault]`` table: one fault of :data:`FAULT_KINDS` over [start, start + duration) (s)."""

    kind: str
    start: float
    duration: float
    counts: float = 0.0
    magnitude: float = 0.0
    _held: float | None = None

    def active(self, time: float) -> bool:
        return self.start <= time < self.start + self.duration

    def measure(self, time: float, measured: float, resolution: float, k: int) -> float:
        """The angle the controller is given instead of the encoder's ``measured``."""
        if self.kind == "lost_counts" and time >= self.start:
            return measured - self.counts * resolution
        if not self.active(time):
            return measured
        if self.kind == "frozen_encoder":
            self._held = measured if self._held is None else self._held
            return self._held
        if self.kind == "nan_burst":
            return float("nan")
        if self.kind == "spike_burst":
            return measured + self.magnitude * (1 if k % 2 == 0 else -1)
        return measured

    def reference(self, time: float, reference: tuple[float, float, float], k: int) -> tuple[float, float, float]:
        if self.kind != "broken_reference" or not self.active(time):
            return reference
        return (float("nan"), *reference[1:]) if k % 2 == 0 else (reference[0] + self.magnitude, *reference[1:])

    def after_advance(self, plant: Plant, time: float) -> None:
        """A seized rotor: its angle stays where it was at ``start``, its speed 0 (the plate relaxes through k_a)."""
        if self.kind == "stuck_motor" and self.active(time):
            self._held = plant.state[1] if self._held is None else self._held
            plant.state[1], plant.state[2] = self._held, 0.0


def fault_injection(table: dict[str, Any] | None, source: str = "scenario") -> FaultInjection | None:
    """The scenario's ``[fault]`` table checked (one line naming the field and the rule), or None without one."""
    if not table:
        return None
    kind = table.get("kind")
    if kind not in FAULT_KINDS:
        raise ScenarioError(f"{source}: fault.kind", f"one of {', '.join(FAULT_KINDS)}", f"got {kind!r}")
    values = {}
    for key, default in (("start", 0.0), ("duration", float("inf")), ("counts", 0.0), ("magnitude", 0.0)):
        value = table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or np.isnan(value) or (
                key != "duration" and not np.isfinite(value)) or (key in ("start", "duration") and value < 0):
            raise ScenarioError(f"{source}: fault.{key}", "a number (start, duration >= 0; counts, magnitude "
                                                          "finite)", f"got {value!r}")
        values[key] = float(value)
    unknown = sorted(set(table) - {"kind", *values})
    if unknown:
        raise ScenarioError(f"{source}: fault.{unknown[0]}", "a key of kind, start, duration, counts, magnitude",
                            "unknown key")
    return FaultInjection(kind, **values)
