"""N plants (1)-(10) as columns, each advanced exactly as :meth:`seca.simulation.plant.Plant.advance` advances
one: the PWM quantization, the computation delay's held voltage, then the batched RK4 step
(:func:`~seca.simulation.batch.step.compiled_step`); and the normal force F_n of the disk pack (9) per unit."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from seca.simulation.batch.step import compiled_step
from seca.simulation.plant import PLANT_PARAMETERS, PlantParameters


@dataclasses.dataclass
class BatchPlant:
    """N plants (columns), each advanced exactly as ``Plant.advance`` advances one."""

    parameters: list[PlantParameters]

    def __post_init__(self) -> None:
        substeps = {p.substeps for p in self.parameters}
        if len(substeps) != 1:
            raise ValueError("a batch integrates one number of substeps")
        self.substeps = substeps.pop()
        self.vectors = np.column_stack([p.vector() for p in self.parameters])
        self.state = np.zeros((6, len(self.parameters)))
        self.state[5] = [p.initial_temperature for p in self.parameters]
        self.h = np.array([p.sample_time / p.substeps for p in self.parameters])
        self.delay = np.array([p.delay_fraction for p in self.parameters])
        self.levels = np.array([p.pwm_levels for p in self.parameters], dtype=float)
        self.bus = np.array([p.V_bus for p in self.parameters])
        self.beta = np.array([p.values["beta"] for p in self.parameters])
        self.held = np.zeros(len(self.parameters))

    def set(self, name: str, values: np.ndarray) -> None:
        self.vectors[PLANT_PARAMETERS.index(name)] = values

    def quantize(self, voltage: np.ndarray) -> np.ndarray:
        """The PWM's mean voltage per unit (none where ``pwm_levels`` is 0), as ``Plant.quantize``."""
        levels = np.where(self.levels > 0, self.levels, 1.0)
        quantized = self.bus * np.clip(np.round(voltage / self.bus * levels), -levels, levels) / levels
        return np.where(self.levels > 0, quantized, voltage)

    def advance(self, voltage: np.ndarray) -> None:
        """One sample T_s per unit: PWM, then the delay's held voltage and the new one, zero-order held."""
        voltage = self.quantize(voltage)
        immediate = self.delay <= 0.0
        applied = np.where(immediate, voltage, self.held)
        self._integrate(applied, np.where(immediate, 1.0, np.minimum(self.delay, 1.0)), slice(None))
        split = np.flatnonzero(~immediate & (self.delay < 1.0))
        if len(split):
            self._integrate(voltage[split], 1.0 - self.delay[split], split)
        self.held = voltage

    def _integrate(self, voltage: np.ndarray, fraction: np.ndarray, columns: Any) -> None:
        state, h, vectors = self.state[:, columns], self.h[columns] * fraction, self.vectors[:, columns]
        self.state[:, columns] = compiled_step(self.substeps)(state, voltage, h, vectors)

    @property
    def stroke(self) -> np.ndarray:
        return self.beta * self.state[3]


def normal_force(plant: BatchPlant) -> np.ndarray:
    """F_n per unit, as ``Plant.normal_force`` computes it (Python's max(0, x) is x only where x > 0)."""
    v = {name: plant.vectors[PLANT_PARAMETERS.index(name)] for name in
         ("beta", "gap", "cushion_progression", "k_p", "cushion_compression", "k_stop", "solid_compression")}
    d = v["beta"] * plant.state[3] - v["gap"]
    d = np.where(d > 0.0, d, 0.0)
    c = v["cushion_progression"]
    solid = d - v["solid_compression"]
    return v["k_p"] * d * (1 - c + c * d / v["cushion_compression"]) + v["k_stop"] * np.where(solid > 0.0, solid, 0.0)
