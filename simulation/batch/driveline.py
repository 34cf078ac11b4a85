"""N drivelines (D1)-(D6) as arrays, one element per unit, each advanced exactly as
:meth:`seca.simulation.driveline.Driveline.advance` advances one.

The substep's branches of the scalar model become masks over the units: a locked unit that holds (|T_t| <= the
static capacity, D6) takes the locked step; one past its capacity breaks away and slips at the capacity in T_t's
direction; an unlocked unit at zero slip first tries to lock (D6) and, if it holds, takes the locked step in the
same substep (the scalar's recursion); every other unit slips with the kinetic torque (D5) and locks where its slip
crossed zero. Both steps are the scalar's explicit midpoint with its formulas in its association, so every unit's
numbers are bit for bit those of a scalar :class:`~seca.simulation.driveline.Driveline` (tested). The squares of
the energy account are ``np.float_power(x, 2.0)``: libm's ``pow`` as Python's ``x**2`` calls it (``x * x``, what
``np.power`` and ``np.square`` compute, differs from it in the last bit now and then).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seca.simulation.driveline import SOURCES, Driveline

#: the settings the batch holds as arrays, attribute name -> the settings key
PARAMETERS = {"j_in": "input_inertia", "j_c": "clutch_inertia", "j_out": "output_inertia",
              "k_sh": "shaft_stiffness", "c_sh": "shaft_damping", "surfaces": "friction_surfaces",
              "static_factor": "static_factor", "source_speed": "source_speed", "gain": "source_gain",
              "limit": "source_torque_max", "engine_torque": "source_torque", "c_0": "load_constant",
              "c_1": "load_linear", "c_2": "load_quadratic", "radius": "clutch_radius"}


def _square(x: np.ndarray) -> np.ndarray:
    """x**2 as Python computes it for a float (libm's pow), elementwise."""
    return np.float_power(x, 2.0)


@dataclass
class BatchEnergy:
    """The energy account of :class:`~seca.simulation.driveline.Energy` per unit (J)."""

    source_work: np.ndarray
    clutch: np.ndarray  # the lining: slip (D5) and lock-up (D6)
    damper: np.ndarray
    load: np.ndarray

    @classmethod
    def zeros(cls, units: int) -> BatchEnergy:
        return cls(*(np.zeros(units) for _ in range(4)))


@dataclass
class _Start:
    """The torques at a substep's start state: T_src(w_in), T_load(w_out) and T_sh with w_c = w_in (locked)."""

    source: np.ndarray
    load: np.ndarray
    locked_shaft: np.ndarray


@dataclass
class _Step:
    """One substep's outcome over all units: the new state, the midpoint the account reads, the pack's torque in
    the account (0 in the locked step) and T_src, T_load at the midpoint."""

    new: tuple[np.ndarray, ...]  # (w_in, w_c, w_out, phi)
    middle: tuple[np.ndarray, ...]  # (w_in, w_c, w_out)
    clutch: np.ndarray | float
    source: np.ndarray
    load: np.ndarray

    @staticmethod
    def merged(mask: np.ndarray, locked: _Step, slipping: _Step) -> _Step:
        """``locked`` where ``mask``, ``slipping`` elsewhere."""
        def pick(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
            return tuple(np.where(mask, x, y) for x, y in zip(a, b, strict=True))

        torques = pick((locked.clutch, locked.source, locked.load), (slipping.clutch, slipping.source, slipping.load))
        return _Step(pick(locked.new, slipping.new), pick(locked.middle, slipping.middle), *torques)


@dataclass
class BatchDriveline:
    """N drivelines (D1)-(D6), one element of every array per unit; ``settings`` as
    ``make_driveline(table, clutch_radius).settings`` gives them (the source's kind may differ per unit). The
    settings are held as arrays too, under the names of :data:`PARAMETERS` (``j_in``, ``k_sh``, ``c_0``, ...)."""

    settings: list[dict[str, Any]]
    substeps: int = 20
    omega_in: np.ndarray = field(init=False)
    omega_c: np.ndarray = field(init=False)
    omega_out: np.ndarray = field(init=False)
    twist: np.ndarray = field(init=False)
    locked: np.ndarray = field(init=False)
    energy: BatchEnergy = field(init=False)
    clutch_torque: np.ndarray = field(init=False)  # the pack's torque over the last sample (mean)
    output_acceleration: np.ndarray = field(init=False)  # dw_out/dt at the end of the last sample

    def __post_init__(self) -> None:
        units = len(self.settings)
        for name, key in PARAMETERS.items():
            setattr(self, name, np.array([float(s[key]) for s in self.settings]))
        kinds = [s["source"] for s in self.settings]
        if any(kind not in SOURCES for kind in kinds):
            raise ValueError(f"a driveline's source is one of {', '.join(SOURCES)}")
        self.speed_source = np.array([kind == "speed" for kind in kinds], dtype=bool)
        self.j_sum = self.j_in + self.j_c
        self.lock_factor = 0.5 * self.j_in * self.j_c / self.j_sum  # of the lining's energy at lock-up (D6)
        self.constant_torque = np.clip(self.engine_torque, -self.limit, self.limit)
        self.omega_in = np.array([float(s["input_speed_start"]) for s in self.settings])
        self.omega_c = np.array([float(s["output_speed_start"]) for s in self.settings])
        self.omega_out = self.omega_c.copy()
        self.twist = np.zeros(units)
        self.locked = np.zeros(units, dtype=bool)
        self.energy = BatchEnergy.zeros(units)
        self.clutch_torque = np.zeros(units)
        self.output_acceleration = np.zeros(units)

    @classmethod
    def from_drivelines(cls, drivelines: Sequence[Driveline]) -> BatchDriveline:
        """The batch of scalar drivelines in their present state (speeds, twist, lock, account, last sample)."""
        substeps = {d.substeps for d in drivelines}
        if len(substeps) != 1:
            raise ValueError("a batch of drivelines integrates one number of substeps")
        batch = cls([d.settings for d in drivelines], substeps.pop())
        for name in ("omega_in", "omega_c", "omega_out", "twist", "clutch_torque", "output_acceleration"):
            setattr(batch, name, np.array([getattr(d, name) for d in drivelines], dtype=float))
        batch.locked = np.array([d.locked for d in drivelines], dtype=bool)
        for name in ("source_work", "clutch", "damper", "load"):
            setattr(batch.energy, name, np.array([getattr(d.energy, name) for d in drivelines], dtype=float))
        return batch

    def __len__(self) -> int:
        return len(self.settings)

    # --- the torques -------------------------------------------------------------------------------------------
    def source_torque(self, omega_in: np.ndarray) -> np.ndarray:
        """T_src of (D1) per unit: the speed source's clipped proportional control, or the engine's torque."""
        control = np.clip(self.gain * (self.source_speed - omega_in), -self.limit, self.limit)
        return np.where(self.speed_source, control, self.constant_torque)

    def load_torque(self, omega_out: np.ndarray) -> np.ndarray:
        """T_load of (D4) per unit."""
        return (self.c_0 * np.copysign(1.0, omega_out) * (omega_out != 0.0)
                + self.c_1 * omega_out + self.c_2 * omega_out * np.abs(omega_out))

    def shaft_torque(self, omega_c: np.ndarray, omega_out: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """T_sh of (D3) per unit."""
        return self.k_sh * twist + self.c_sh * (omega_c - omega_out)

    def locked_torque(self, omega: np.ndarray, omega_out: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """T_t of (D6) per unit: the torque the locked pack carries between the two halves."""
        return (self.j_c * self.source_torque(omega) + self.j_in * self.shaft_torque(omega, omega_out, twist)) / (
            self.j_sum)

    # --- one sample --------------------------------------------------------------------------------------------
    def advance(self, normal_force: np.ndarray, mu: np.ndarray, sample_time: float) -> None:
        """One controller sample with each unit's F_n and mu held: ``substeps`` midpoint steps of (D1)-(D6)."""
        force = np.asarray(normal_force, dtype=float)  # max(F_n, 0) below: F_n where not negative (NaN kept)
        kinetic = self.surfaces * np.asarray(mu, dtype=float) * self.radius * np.where(force < 0.0, 0.0, force)
        capacity = self.static_factor * kinetic
        h = sample_time / self.substeps
        torque_sum = np.zeros(len(self))
        for _ in range(self.substeps):
            torque_sum = torque_sum + self._substep(h, kinetic, capacity)
        self.clutch_torque = torque_sum / self.substeps
        shaft = self.shaft_torque(self.omega_c, self.omega_out, self.twist)
        self.output_acceleration = (shaft - self.load_torque(self.omega_out)) / self.j_out

    def _substep(self, h: float, kinetic: np.ndarray, capacity: np.ndarray) -> np.ndarray:
        """One step of length ``h`` of every unit, each in its branch of the scalar substep; the pack's torques."""
        was_locked = self.locked
        before = self.omega_in - self.omega_c
        at_zero = ~was_locked & (before == 0.0)
        if at_zero.any():  # equal speeds and not locked: locked if the pack holds what it must carry (D6)
            self._lock(capacity, at_zero)
        start = _Start(self.source_torque(self.omega_in), self.load_torque(self.omega_out),
                       self.shaft_torque(self.omega_in, self.omega_out, self.twist))
        carried = (self.j_c * start.source + self.j_in * start.locked_shaft) / self.j_sum  # T_t (D6)
        holds = np.abs(carried) <= capacity
        breaking = self.locked & ~holds  # break-away (D6): slip in the carried torque's direction, at capacity
        stepping_locked = self.locked & holds
        self.locked = stepping_locked
        slipping = np.where(before != 0.0, np.copysign(kinetic, before), 0.0)
        slip_torque = np.where(breaking, np.copysign(capacity, carried), slipping)
        self._apply(h, stepping_locked, slip_torque, start)
        after = self.omega_in - self.omega_c
        crossed = (~was_locked & (before != 0.0)
                   & ((after == 0.0) | (np.copysign(1.0, after) != np.copysign(1.0, before))))
        if crossed.any():
            self._lock(capacity, crossed)
        return np.where(stepping_locked, carried, slip_torque)

    def _apply(self, h: float, stepping_locked: np.ndarray, slip_torque: np.ndarray, start: _Start) -> None:
        """The locked step where ``stepping_locked``, the slip step with ``slip_torque`` elsewhere; the account."""
        if stepping_locked.all():
            step = self._locked_step(h, start)
        elif not stepping_locked.any():
            step = self._slip_step(h, slip_torque, start)
        else:
            step = _Step.merged(stepping_locked, self._locked_step(h, start), self._slip_step(h, slip_torque, start))
        self._account(h, step)
        self.omega_in, self.omega_c, self.omega_out, self.twist = step.new

    def _slip_rates(self, state: tuple[np.ndarray, ...], clutch: np.ndarray, source: np.ndarray,
                    load: np.ndarray) -> tuple[np.ndarray, ...]:
        """d/dt of (w_in, w_c, w_out, phi) in slip with the pack's torque ``clutch`` (D1)-(D4); T_src and T_load
        at ``state`` given."""
        _, omega_c, omega_out, twist = state
        shaft = self.shaft_torque(omega_c, omega_out, twist)
        return ((source - clutch) / self.j_in, (clutch - shaft) / self.j_c, (shaft - load) / self.j_out,
                omega_c - omega_out)

    def _slip_step(self, h: float, clutch: np.ndarray, start: _Start) -> _Step:
        """(D1)-(D5) in slip: the explicit midpoint step of every unit."""
        state = (self.omega_in, self.omega_c, self.omega_out, self.twist)
        half = 0.5 * h
        rates = self._slip_rates(state, clutch, start.source, start.load)
        middle = tuple(x + half * r for x, r in zip(state, rates, strict=True))
        source, load = self.source_torque(middle[0]), self.load_torque(middle[2])
        new = tuple(x + h * r for x, r in zip(state, self._slip_rates(middle, clutch, source, load), strict=True))
        return _Step(new, middle[:3], clutch, source, load)

    def _locked_rates(self, state: tuple[np.ndarray, ...], source: np.ndarray, load: np.ndarray,
                      shaft: np.ndarray) -> tuple[np.ndarray, ...]:
        """d/dt of (w, w_out, phi) locked (D6): w_in = w_c, (J_in + J_c) dw/dt = T_src - T_sh; the torques at
        ``state`` given."""
        omega, omega_out, _ = state
        return (source - shaft) / self.j_sum, (shaft - load) / self.j_out, omega - omega_out

    def _locked_step(self, h: float, start: _Start) -> _Step:
        """(D6) locked: the explicit midpoint step of every unit, both halves at one speed."""
        state = (self.omega_in, self.omega_out, self.twist)
        half = 0.5 * h
        rates = self._locked_rates(state, start.source, start.load, start.locked_shaft)
        middle = tuple(x + half * r for x, r in zip(state, rates, strict=True))
        source, load = self.source_torque(middle[0]), self.load_torque(middle[1])
        rates = self._locked_rates(middle, source, load, self.shaft_torque(*middle))
        omega, omega_out, twist = (x + h * r for x, r in zip(state, rates, strict=True))
        return _Step((omega, omega, omega_out, twist), (middle[0], middle[0], middle[1]), 0.0, source, load)

    def _lock(self, capacity: np.ndarray, mask: np.ndarray) -> None:
        """The units of ``mask`` crossed zero slip: one speed with the momentum of both halves; locked if the static
        capacity holds the torque it must carry (D6). The relative kinetic energy goes to the lining."""
        slip = self.omega_in - self.omega_c
        common = (self.j_in * self.omega_in + self.j_c * self.omega_c) / self.j_sum
        e = self.energy
        e.clutch = np.where(mask, e.clutch + self.lock_factor * _square(slip), e.clutch)
        self.omega_in = np.where(mask, common, self.omega_in)
        self.omega_c = np.where(mask, common, self.omega_c)
        holds = np.abs(self.locked_torque(common, self.omega_out, self.twist)) <= capacity
        self.locked = np.where(mask, holds, self.locked)

    def _account(self, h: float, step: _Step) -> None:
        """The energy flows over a step at its midpoint: the source's power, the lining's, the damper's, the load's."""
        omega_in, omega_c, omega_out = step.middle
        e = self.energy
        e.source_work = e.source_work + h * step.source * omega_in
        e.clutch = e.clutch + h * step.clutch * (omega_in - omega_c)
        e.damper = e.damper + h * self.c_sh * _square(omega_c - omega_out)
        e.load = e.load + h * step.load * omega_out

    def stored_energy(self) -> np.ndarray:
        """The kinetic energy of the three inertias and the shaft's elastic energy per unit (J)."""
        return 0.5 * (self.j_in * _square(self.omega_in) + self.j_c * _square(self.omega_c)
                      + self.j_out * _square(self.omega_out) + self.k_sh * _square(self.twist))

    @property
    def slip(self) -> np.ndarray:
        """w_in - w_c per unit (rad/s)."""
        return self.omega_in - self.omega_c


def batch_transmitted_mu(driveline: BatchDriveline, mu: np.ndarray, normal_force: np.ndarray) -> np.ndarray:
    """:func:`~seca.simulation.driveline.transmitted_mu` per unit: mu in slip or without a normal force, else the
    pack's torque over n R_c F_n where that is less (D5, D6)."""
    mu = np.broadcast_to(np.asarray(mu, dtype=float), driveline.omega_in.shape)
    force = np.asarray(normal_force, dtype=float)
    pressed = driveline.locked & ~(force <= 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(driveline.clutch_torque) / (driveline.surfaces * driveline.radius * force)
    return np.where(pressed & (ratio < mu), ratio, mu)
