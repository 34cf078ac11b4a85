"""The engagement on a driveline over a batch of units, as ``simulate_engagement`` runs it for one
(:mod:`seca.simulation.experiments`): the shafts (D1)-(D6) of every unit at once
(:class:`~seca.simulation.batch.driveline.BatchDriveline`), the lining's mu(slip, T) heated by what each pack
dissipated, the sensors of a production transmission controller (the shaft speeds quantized, the source torque
estimate, the motor current with its offset and noise) and, for the ``torque`` objective, the generated torque
layer (T1)-(T7) of every unit (``TorqueLayer(batch=N)``); the signals the clutch engineer's metrics read
(:func:`~seca.simulation.metrics.driveline_metrics`) logged per unit."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from seca.simulation.batch.driveline import BatchDriveline, batch_transmitted_mu
from seca.simulation.batch.plant import BatchPlant, normal_force
from seca.simulation.driveline import Sensors, driveline_settings, make_driveline
from seca.simulation.plant import friction_coefficient

#: the driveline signals the metrics read, per unit and sample
LOGGED = ("clutch_torque", "output_acceleration", "slip", "locked", "mu")


class BatchShafts:
    """The driveline, the sensors and (objective ``torque``) the torque layer of every unit of an engagement."""

    def __init__(self, module: Any, stacked: Any, params: Sequence[Any], scenarios: Sequence[dict[str, Any]],
                 clutch: dict[str, float], lining_start: np.ndarray, objective: str, samples: int) -> None:
        tables = [s["driveline"] for s in scenarios]
        shared = [{k: v for k, v in table.items() if k != "sensor_seed"} for table in tables]
        if any(table != shared[0] for table in shared):
            raise ValueError("the units of an engagement batch share the driveline (each its own noise seed)")
        self.settings = driveline_settings(tables[0])
        self.sensors = Sensors(self.settings)  # its speed and source-torque readings, elementwise over the units
        seeds = [int(driveline_settings(table)["sensor_seed"]) for table in tables]
        self.shafts = BatchDriveline.from_drivelines([make_driveline(tables[0], p.R_c) for p in params])
        self.clutch, self.lining_start = clutch, lining_start
        self.sample_time = float(params[0].T_s)
        self.resolution = np.array([p.encoder_resolution for p in params])
        # one generator per distinct seed, each drawn once per sample, as each unit's Sensors draws its own
        self.rngs = {seed: np.random.default_rng(seed) for seed in dict.fromkeys(seeds)}
        self.seed_of_unit = np.array([list(self.rngs).index(seed) for seed in seeds])
        self.sensed = (np.zeros(len(params)),) * 3
        self.layer = (module.TorqueLayer(self.settings["input_inertia"], params=stacked, batch=len(params))
                      if objective == "torque" else None)
        self.log = {name: np.zeros((len(params), samples)) for name in LOGGED}
        self.mu_hat_log = np.zeros((len(params), samples))  # the run's mu_hat per sample (the objective's)

    def plant_update(self, k: int, plant: BatchPlant, mu: np.ndarray) -> np.ndarray:
        """As ``driveline_state``: mu(|slip|, T) of the lining heated by the pack, the sensors read at t_k, the
        wedge's transmitted mu set in the plant, the shafts advanced over the sample with F_n and mu held."""
        c = self.clutch
        temperature = self.lining_start + self.shafts.energy.clutch / c["clutch_heat_capacity"]
        mu_now = friction_coefficient(mu, np.abs(self.shafts.slip), temperature, c["mu_slip_gradient"],
                                      c["slip_speed_reference"], c["mu_temperature_gradient"])
        force = normal_force(plant)
        sensors = self.sensors
        self.sensed = (sensors.speed(self.shafts.omega_in), sensors.speed(self.shafts.omega_c),
                       sensors.source_torque(self.shafts.source_torque(self.shafts.omega_in)))
        plant.set("mu", batch_transmitted_mu(self.shafts, mu_now, force))
        self.shafts.advance(force, mu_now, self.sample_time)
        for name in LOGGED[:-1]:
            self.log[name][:, k] = getattr(self.shafts, name)
        self.log["mu"][:, k] = mu_now
        return mu_now

    def torque_target(self, plant: BatchPlant, requested: np.ndarray, engaged: bool,
                      last_voltage: np.ndarray) -> np.ndarray:
        """The torque layer's target angle per unit at t_k on the sensors (the quantized motor angle, the
        shafts as read before they advanced, the current with offset and noise: one draw per sample) and the
        voltage the position step returned at the last sample."""
        assert self.layer is not None
        s = self.settings
        measured = np.round(plant.state[1] / self.resolution) * self.resolution
        draws = np.array([float(rng.standard_normal()) for rng in self.rngs.values()])
        current = plant.state[0] + s["current_offset"] + s["current_noise"] * draws[self.seed_of_unit]
        omega_in, omega_c, source = self.sensed
        return np.asarray(self.layer.step(measured, omega_in, omega_c, source, current, last_voltage, requested,
                                          engaged), dtype=float)

    @property
    def mu_hat(self) -> np.ndarray:
        """mu_T of the torque layer per unit."""
        assert self.layer is not None
        return np.asarray(self.layer.mu_hat, dtype=float)

    def log_mu_hat(self, k: int, mu_hat: np.ndarray) -> None:
        self.mu_hat_log[:, k] = mu_hat

    def unit_mu_hat(self, i: int) -> np.ndarray:
        """Unit i's mu_hat over the run (the paper's mu_hat or the torque layer's mu_T)."""
        return np.ascontiguousarray(self.mu_hat_log[i])

    def unit_log(self, i: int) -> dict[str, np.ndarray]:
        """Unit i's logged driveline signals (as ``DrivelineLog.arrays``: those the metrics read)."""
        log = {name: np.ascontiguousarray(values[i]) for name, values in self.log.items()}
        log["dissipated_energy"] = np.full(1, self.shafts.energy.clutch[i])
        return log
