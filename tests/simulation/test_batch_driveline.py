"""The batched driveline (simulation/batch/driveline.py) against the scalar one (simulation/driveline.py, D1-D6):
units of varied settings (both source kinds, inertias, shaft, damping, static factors, loads, start speeds), each
with its own normal-force and mu profile, advanced one by one and as one batch; every state, the lock, the pack's
torque, the output acceleration, the energy account and the transmitted mu agree bit for bit at every sample, and
the scenarios do happen (lock-up by a zero crossing, lock-up at zero slip, break-away, a unit that only slips)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from seca.simulation.batch.driveline import BatchDriveline, batch_transmitted_mu
from seca.simulation.driveline import DRIVELINE_KEYS, Driveline, make_driveline, transmitted_mu

T_S = 5e-4
SUBSTEPS = 12
RADIUS = 0.1
SAMPLES = 2400
ENERGIES = ("source_work", "clutch", "damper", "load")


@dataclass(frozen=True)
class Unit:
    """A unit's ``[driveline]`` table and its drive: F_n ramped to ``force`` over ``ramp`` s, dropped to ``drop``
    from ``drop_at`` s on; mu = ``mu`` (1 + ``wobble`` sin(2 pi 3 t))."""

    table: dict
    force: float = 4000.0
    ramp: float = 0.3
    drop_at: float = 10.0
    drop: float = 0.0
    mu: float = 0.3
    wobble: float = 0.05

    def normal_force(self, t: float) -> float:
        return self.drop if t >= self.drop_at else min(t / self.ramp, 1.0) * self.force

    def friction(self, t: float) -> float:
        return self.mu * (1.0 + self.wobble * np.sin(2.0 * np.pi * 3.0 * t))


UNITS = (
    Unit({"output_inertia": 0.5}),  # the rig's speed-controlled motor (the defaults), locks up
    Unit({"source": "torque", "source_torque": 100.0, "input_speed_start": 100.0, "output_inertia": 0.5}),
    Unit({"input_speed_start": 80.0, "output_speed_start": 80.0, "output_inertia": 0.5}, ramp=0.1),  # zero slip
    Unit({"input_speed_start": 60.0, "output_speed_start": 60.0, "source_speed": 60.0}),  # locked from the start
    Unit({"load_linear": 0.4, "output_inertia": 0.8, "static_factor": 1.5}, force=10000.0, ramp=0.1,
         drop_at=0.7, drop=400.0),  # locks, then breaks away at the lower force
    Unit({"source": "torque", "source_torque": -60.0, "input_speed_start": -80.0, "load_constant": 2.0,
          "output_inertia": 0.6}, ramp=0.25),  # negative speeds
    Unit({"shaft_stiffness": 1e5, "shaft_damping": 50.0, "clutch_inertia": 0.01, "source_gain": 200.0,
          "output_inertia": 0.5}),
    Unit({"load_quadratic": 0.002, "load_constant": 5.0, "friction_surfaces": 4.0, "static_factor": 2.5,
          "output_inertia": 0.3}, force=3000.0, drop_at=0.7, drop=100.0),
    Unit({"input_speed_start": 100.0, "output_speed_start": 200.0, "output_inertia": 0.3}),  # negative slip
    Unit({"input_inertia": 5.0, "clutch_inertia": 0.5, "output_inertia": 50.0, "shaft_stiffness": 2e4}),
    Unit({"source_gain": 0.0, "output_speed_start": 20.0}, force=0.0),  # no normal force: it only slips
    Unit({"source": "torque", "source_torque": 500.0, "source_torque_max": 300.0, "input_speed_start": 50.0,
          "output_inertia": 0.4, "load_linear": 0.2}, force=8000.0, mu=0.35, wobble=0.2),  # the limit clips
)


def test_the_tables_are_driveline_keys() -> None:
    assert all(set(unit.table) <= {*DRIVELINE_KEYS, "source"} for unit in UNITS)


def scalar_units(units: tuple[Unit, ...] = UNITS) -> list[Driveline]:
    return [make_driveline(unit.table, RADIUS, SUBSTEPS) for unit in units]


def drive(units: tuple[Unit, ...], k: int) -> tuple[np.ndarray, np.ndarray]:
    t = k * T_S
    return (np.array([unit.normal_force(t) for unit in units]), np.array([unit.friction(t) for unit in units]))


def advance_scalars(drivelines: list[Driveline], force: np.ndarray, mu: np.ndarray) -> None:
    for d, f, m in zip(drivelines, force, mu, strict=True):
        d.advance(float(f), float(m), T_S)


def scalar_arrays(drivelines: list[Driveline], force: np.ndarray, mu: np.ndarray) -> dict[str, np.ndarray]:
    values = {name: np.array([getattr(d, name) for d in drivelines], dtype=float)
              for name in ("omega_in", "omega_c", "omega_out", "twist", "slip", "clutch_torque",
                           "output_acceleration")}
    values |= {name: np.array([getattr(d.energy, name) for d in drivelines]) for name in ENERGIES}
    values["stored"] = np.array([d.stored_energy() for d in drivelines])
    values["mu"] = np.array([transmitted_mu(d, float(m), float(f))
                             for d, m, f in zip(drivelines, mu, force, strict=True)])
    values["locked"] = np.array([d.locked for d in drivelines])
    return values


def batch_arrays(batch: BatchDriveline, force: np.ndarray, mu: np.ndarray) -> dict[str, np.ndarray]:
    values = {name: getattr(batch, name) for name in ("omega_in", "omega_c", "omega_out", "twist", "slip",
                                                      "clutch_torque", "output_acceleration")}
    values |= {name: getattr(batch.energy, name) for name in ENERGIES}
    values["stored"] = batch.stored_energy()
    values["mu"] = batch_transmitted_mu(batch, mu, force)
    values["locked"] = batch.locked
    return values


def assert_same_bits(expected: dict[str, np.ndarray], got: dict[str, np.ndarray], k: int) -> None:
    """Equal values of the same dtype, the sign of a zero included (compared as their bits)."""
    for name, want in expected.items():
        have = np.asarray(got[name])
        assert have.dtype == want.dtype and have.shape == want.shape, (name, k)
        same = np.array_equal(have, want) and np.array_equal(np.signbit(have), np.signbit(want))
        assert same, f"sample {k}: {name} differs in units {np.flatnonzero(have != want).tolist()}"


def run_both(units: tuple[Unit, ...], drivelines: list[Driveline], batch: BatchDriveline, samples: range
             ) -> np.ndarray:
    """Advance both routes over ``samples`` and compare at every one; the lock of every unit at every sample."""
    locks = np.zeros((len(samples), len(units)), dtype=bool)
    for row, k in enumerate(samples):
        force, mu = drive(units, k)
        advance_scalars(drivelines, force, mu)
        batch.advance(force, mu, T_S)
        assert_same_bits(scalar_arrays(drivelines, force, mu), batch_arrays(batch, force, mu), k)
        locks[row] = batch.locked
    return locks


def test_the_batch_is_the_scalar_drivelines_bit_for_bit() -> None:
    drivelines = scalar_units()
    batch = BatchDriveline([d.settings for d in drivelines], SUBSTEPS)
    starts_at_zero_slip = batch.slip == 0.0
    locks = run_both(UNITS, drivelines, batch, range(SAMPLES))
    ever_locked = locks.any(axis=0)
    broke_away = (locks[:-1] & ~locks[1:]).any(axis=0)
    locked_up = (~locks[:-1] & locks[1:]).any(axis=0)
    assert ever_locked[0] and ever_locked[1] and locked_up[0]  # lock-up by a zero crossing of the slip
    assert starts_at_zero_slip[2] and starts_at_zero_slip[3] and locks[0, 3]  # locked at zero slip at once
    assert broke_away[4] and broke_away[7]  # the lower force no longer holds what the pack carries
    assert not ever_locked[10] and (batch.slip[10] != 0.0)
    assert (locks.any(axis=1) & ~locks.all(axis=1)).any()  # locked and slipping units in one step
    assert np.all(batch.energy.clutch >= 0.0) and np.any(batch.energy.clutch > 0.0)


def test_from_drivelines_continues_them() -> None:
    """A batch of drivelines mid-run (two that lock, one of them breaks away later) goes on as they do, through
    the steps where all of its units are locked and where none is."""
    units = (UNITS[2], UNITS[4])
    drivelines = scalar_units(units)
    for k in range(200):
        force, mu = drive(units, k)
        advance_scalars(drivelines, force, mu)
    batch = BatchDriveline.from_drivelines(drivelines)
    locks = run_both(units, drivelines, batch, range(200, 1600))
    assert locks.all(axis=1).any() and (~locks).all(axis=1).any() and not locks[-1, 1]


def test_one_number_of_substeps() -> None:
    with pytest.raises(ValueError, match="substeps"):
        BatchDriveline.from_drivelines([make_driveline({}, RADIUS, 10), make_driveline({}, RADIUS, 20)])
