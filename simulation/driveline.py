"""The driveline around the clutch: what turns the actuator's normal force into a torque a vehicle feels.

The paper's plant ends at the normal force F_n and the clutch torque T_c = mu R_c F_n (6); its rig (Remark 2) had
an ac motor on the input shaft and an output shaft, no damper. This module adds the two shafts so that slip,
lock-up, jerk and dissipated energy exist (seca's extension, equations D1-D6; docs/simulation.md):

- (D1) input side: J_in dw_in/dt = T_src - T_c, the source a speed-controlled drive (the rig's ac motor,
  T_src = clip(g (w_set - w_in), +-T_max)) or an engine held at a torque (T_src = T_eng, up to T_max);
- (D2) clutch output side: J_c dw_c/dt = T_c - T_sh;
- (D3) drive shaft: T_sh = k_sh phi + c_sh (w_c - w_out), dphi/dt = w_c - w_out (its twist phi: shuffle);
- (D4) output side: J_out dw_out/dt = T_sh - T_load, T_load = c_0 sgn(w_out) + c_1 w_out + c_2 w_out |w_out|;
- (D5) in slip the disk pack transmits T_c = n mu R_c F_n sgn(w_in - w_c) ((6), n friction surfaces);
- (D6) when the slip crosses zero the halves lock: one speed (momentum kept; the relative kinetic energy
  J_in J_c / (J_in + J_c) s^2 / 2 is dissipated in the lining), and the torque the locked pack carries,
  T_t = (J_c T_src + J_in T_sh) / (J_in + J_c), holds them while |T_t| <= mu_s/mu n mu R_c F_n (the static
  capacity); past it the pack breaks away and slips with T_c at capacity in T_t's direction.

Integrated per controller sample T_s in ``substeps`` explicit-midpoint steps with F_n and mu held over the sample
(the actuator's plant gives them at t_k); the shafts' frequencies, sqrt(k_sh / J_c) up to a few hundred rad/s,
are far below the substep rate. An energy account (:class:`Energy`) is kept by another route than the
integration: the source's work, the kinetic and shaft energies, and what the clutch, the damper and the load
dissipated; the tests close it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seca.errors import ScenarioError
from seca.files.terminal import show
from seca.simulation.scenario import ranged_settings

SOURCES = ("speed", "torque")
#: the finest shaft-speed quantum (rad/s); 0 is exact
MIN_SPEED_RESOLUTION = 1e-6
#: the largest rate x step of :func:`check_integration`
MAX_STEP_PRODUCT = 0.5
#: the engagement objectives: the paper's (the desired force through Phi(mu_hat) (16), mu_hat from r_hat) and the
#: torque layer's (T1)-(T7) (the requested torque through mu_T, with the touch-point correction; a driveline only)
OBJECTIVES = ("paper", "torque")
#: the scenario's ``[driveline]`` keys: (lowest, highest, default); inertias in kg m^2, stiffness N m/rad, damping
#: N m s/rad, speeds rad/s, torques N m, load coefficients N m, N m s/rad, N m s^2/rad^2
DRIVELINE_KEYS: dict[str, tuple[float, float, float]] = {
    "input_inertia": (1e-4, 1e3, 0.2),  # J_in: the engine's flywheel or the rig's drive motor with the clutch drum
    "clutch_inertia": (1e-4, 1e3, 0.02),  # J_c: the driven disk, its hub and the gearbox input (reflected)
    "output_inertia": (1e-4, 1e5, 2.0),  # J_out: the vehicle or the rig's load (reflected to the shaft)
    "shaft_stiffness": (1.0, 1e7, 5000.0),  # k_sh
    "shaft_damping": (0.0, 1e4, 5.0),  # c_sh
    "friction_surfaces": (1.0, 32.0, 1.0),  # n in (D5); 1: R_c already counts them, as in (6)
    "static_factor": (1.0, 3.0, 1.2),  # mu_s / mu of the locked pack
    "source_speed": (0.0, 2000.0, 150.0),  # w_set of a speed source, rad/s (1430 rpm)
    "source_gain": (0.0, 1e5, 50.0),  # g of a speed source, N m s/rad
    "source_torque_max": (0.0, 1e5, 400.0),  # T_max, N m
    "source_torque": (-1e5, 1e5, 0.0),  # T_eng of a torque source, N m
    "input_speed_start": (-2000.0, 2000.0, 150.0),  # w_in(0), rad/s
    "output_speed_start": (-2000.0, 2000.0, 0.0),  # w_c(0) = w_out(0), rad/s
    "load_constant": (0.0, 1e5, 0.0),  # c_0
    "load_linear": (0.0, 1e5, 0.0),  # c_1
    "load_quadratic": (0.0, 1e5, 0.0),  # c_2
    # the sensors of a production transmission controller, read by the torque objective (docs/simulation.md)
    "speed_resolution": (0.0, 100.0, 0.1),  # rad/s: both shaft speeds are quantized to it
    "source_torque_error": (-0.5, 0.5, 0.0),  # the source torque estimate is (1 + error) T_src
    "source_torque_offset": (-1e4, 1e4, 0.0),  # N m, added to it
    "current_noise": (0.0, 10.0, 0.0),  # A rms, white, on the measured motor current
    "current_offset": (-10.0, 10.0, 0.0),  # A, added to it
    "sensor_seed": (0.0, 2.0**31, 0.0),  # the current noise's seed (a run is reproducible)
}


def driveline_settings(table: Any, source: str = "scenario") -> dict[str, Any]:
    """The ``[driveline]`` table, every key checked against its range (one :class:`ScenarioError` naming it)."""
    settings: dict[str, Any] = ranged_settings(table, DRIVELINE_KEYS, "driveline", (
        "a table of driveline values", "a known driveline key"), source, also_known=("source",))
    settings["source"] = table.get("source", "speed")
    if settings["source"] not in SOURCES:
        raise ScenarioError(f"{source}: driveline.source", f"one of {', '.join(SOURCES)}",
                            f"got {show(repr(settings['source']))[:40]}")
    if 0.0 < settings["speed_resolution"] < MIN_SPEED_RESOLUTION:
        raise ScenarioError(f"{source}: driveline.speed_resolution", f"0 (exact) or at least {MIN_SPEED_RESOLUTION:g}",
                            f"got {settings['speed_resolution']:g}: the quantized speed would overflow")
    if settings["sensor_seed"] != int(settings["sensor_seed"]):
        raise ScenarioError(f"{source}: driveline.sensor_seed", "an integer", f"got {settings['sensor_seed']:g}")
    return settings


def check_integration(settings: dict[str, Any], sample_time: float, substeps: int = 20,
                      source: str = "scenario") -> None:
    """Refuse a driveline the explicit midpoint steps of :meth:`Driveline.advance` cannot integrate at T_s /
    ``substeps``: the shaft's frequency sqrt(k_sh (1/J_c + 1/J_out)), its damping c_sh (1/J_c + 1/J_out) and the
    speed source's pole g / J_in, each times the step, at most :data:`MAX_STEP_PRODUCT` (far inside the midpoint
    rule's stability bound 2: the energy account closes)."""
    h = sample_time / substeps
    s = settings
    relief = 1.0 / s["clutch_inertia"] + 1.0 / s["output_inertia"]
    rates = {"shaft_stiffness": math.sqrt(s["shaft_stiffness"] * relief), "shaft_damping": s["shaft_damping"] * relief,
             "source_gain": s["source_gain"] / s["input_inertia"] if s["source"] == "speed" else 0.0}
    for key, rate in rates.items():
        if h * rate > MAX_STEP_PRODUCT:
            raise ScenarioError(f"{source}: driveline.{key}", f"rate x step <= {MAX_STEP_PRODUCT:g} with the step "
                                f"T_s / {substeps} = {h:.3g} s", f"{rate:.4g} 1/s: too stiff for the integration "
                                "(raise an inertia or lower it)")


@dataclass
class Energy:
    """The driveline's energy account (J) since the start: what the source put in, and where it went."""

    source_work: float = 0.0
    clutch: float = 0.0  # dissipated in the lining: slip (D5) and the lock-up (D6)
    damper: float = 0.0  # c_sh (w_c - w_out)^2
    load: float = 0.0  # T_load w_out


@dataclass
class Driveline:
    """The state of (D1)-(D6): input, clutch-output and output speeds, the shaft's twist, locked or slipping."""

    settings: dict[str, Any]
    substeps: int = 20
    omega_in: float = 0.0
    omega_c: float = 0.0
    omega_out: float = 0.0
    twist: float = 0.0
    locked: bool = False
    energy: Energy = field(default_factory=Energy)
    clutch_torque: float = 0.0  # the pack's torque over the last sample (mean)
    output_acceleration: float = 0.0  # dw_out/dt at the end of the last sample

    def __post_init__(self) -> None:
        s = self.settings
        self.omega_in = float(s["input_speed_start"])
        self.omega_c = self.omega_out = float(s["output_speed_start"])

    # --- the torques -------------------------------------------------------------------------------------------
    def source_torque(self, omega_in: float) -> float:
        """T_src of (D1): the speed source's clipped proportional control, or the engine's torque."""
        s = self.settings
        limit = s["source_torque_max"]
        if s["source"] == "speed":
            return float(np.clip(s["source_gain"] * (s["source_speed"] - omega_in), -limit, limit))
        return float(np.clip(s["source_torque"], -limit, limit))

    def load_torque(self, omega_out: float) -> float:
        """T_load of (D4)."""
        s = self.settings
        return (s["load_constant"] * math.copysign(1.0, omega_out) * (omega_out != 0.0)
                + s["load_linear"] * omega_out + s["load_quadratic"] * omega_out * abs(omega_out))

    def shaft_torque(self, omega_c: float, omega_out: float, twist: float) -> float:
        """T_sh of (D3)."""
        return self.settings["shaft_stiffness"] * twist + self.settings["shaft_damping"] * (omega_c - omega_out)

    def locked_torque(self, omega: float, omega_out: float, twist: float) -> float:
        """T_t of (D6): the torque the locked pack carries between the two halves."""
        s = self.settings
        j_in, j_c = s["input_inertia"], s["clutch_inertia"]
        return (j_c * self.source_torque(omega) + j_in * self.shaft_torque(omega, omega_out, twist)) / (j_in + j_c)

    # --- one sample --------------------------------------------------------------------------------------------
    def advance(self, normal_force: float, mu: float, sample_time: float) -> None:
        """One controller sample with F_n and mu held: ``substeps`` midpoint steps of (D1)-(D6)."""
        s = self.settings
        kinetic = s["friction_surfaces"] * mu * s["clutch_radius"] * max(normal_force, 0.0)
        capacity = s["static_factor"] * kinetic
        h = sample_time / self.substeps
        torque_sum = 0.0
        for _ in range(self.substeps):
            torque_sum += self._substep(h, kinetic, capacity)
        self.clutch_torque = torque_sum / self.substeps
        shaft = self.shaft_torque(self.omega_c, self.omega_out, self.twist)
        self.output_acceleration = (shaft - self.load_torque(self.omega_out)) / s["output_inertia"]

    def _substep(self, h: float, kinetic: float, capacity: float) -> float:
        """One step of length ``h``; the pack's torque over it."""
        if self.locked:
            carried = self.locked_torque(self.omega_in, self.omega_out, self.twist)
            if abs(carried) <= capacity:
                self._locked_step(h)
                return carried
            self.locked = False  # break-away (D6): slip in the carried torque's direction, at capacity
            return self._slip_step(h, math.copysign(capacity, carried))
        slip = self.omega_in - self.omega_c
        if slip == 0.0:  # equal speeds and not locked: locked if the pack holds what it must carry
            self._lock(capacity)
            if self.locked:
                return self._substep(h, kinetic, capacity)
        torque = math.copysign(kinetic, slip) if slip != 0.0 else 0.0
        before = slip
        transmitted = self._slip_step(h, torque)
        after = self.omega_in - self.omega_c
        if before != 0.0 and (after == 0.0 or math.copysign(1.0, after) != math.copysign(1.0, before)):
            self._lock(capacity)
        return transmitted

    def _rates(self, state: np.ndarray, clutch: float) -> np.ndarray:
        """d/dt of (w_in, w_c, w_out, phi) in slip with the pack's torque ``clutch`` (D1)-(D4)."""
        s = self.settings
        omega_in, omega_c, omega_out, twist = state
        shaft = self.shaft_torque(omega_c, omega_out, twist)
        return np.array([(self.source_torque(omega_in) - clutch) / s["input_inertia"],
                         (clutch - shaft) / s["clutch_inertia"],
                         (shaft - self.load_torque(omega_out)) / s["output_inertia"],
                         omega_c - omega_out])

    def _slip_step(self, h: float, clutch: float) -> float:
        state = np.array([self.omega_in, self.omega_c, self.omega_out, self.twist])
        middle = state + 0.5 * h * self._rates(state, clutch)
        new = state + h * self._rates(middle, clutch)
        self._account(h, middle, clutch)
        self.omega_in, self.omega_c, self.omega_out, self.twist = (float(v) for v in new)
        return clutch

    def _locked_step(self, h: float) -> None:
        """(D6) locked: w_in = w_c, (J_in + J_c) dw/dt = T_src - T_sh; midpoint as in slip."""
        s = self.settings
        inertia = s["input_inertia"] + s["clutch_inertia"]

        def rates(state: np.ndarray) -> np.ndarray:
            omega, omega_out, twist = state
            shaft = self.shaft_torque(omega, omega_out, twist)
            return np.array([(self.source_torque(omega) - shaft) / inertia,
                             (shaft - self.load_torque(omega_out)) / s["output_inertia"], omega - omega_out])

        state = np.array([self.omega_in, self.omega_out, self.twist])
        middle = state + 0.5 * h * rates(state)
        new = state + h * rates(middle)
        self._account(h, np.array([middle[0], middle[0], middle[1], middle[2]]), 0.0)
        self.omega_in = self.omega_c = float(new[0])
        self.omega_out, self.twist = float(new[1]), float(new[2])

    def _lock(self, capacity: float) -> None:
        """The slip crossed zero: one speed with the momentum of both halves; locked if the static capacity holds
        the torque it must carry (D6). The relative kinetic energy goes to the lining."""
        s = self.settings
        j_in, j_c = s["input_inertia"], s["clutch_inertia"]
        slip = self.omega_in - self.omega_c
        common = (j_in * self.omega_in + j_c * self.omega_c) / (j_in + j_c)
        self.energy.clutch += 0.5 * j_in * j_c / (j_in + j_c) * slip**2
        self.omega_in = self.omega_c = common
        self.locked = abs(self.locked_torque(common, self.omega_out, self.twist)) <= capacity

    def _account(self, h: float, middle: np.ndarray, clutch: float) -> None:
        """The energy flows over a step at its midpoint: the source's power, the lining's, the damper's, the load's."""
        omega_in, omega_c, omega_out, _ = (float(v) for v in middle)
        e = self.energy
        e.source_work += h * self.source_torque(omega_in) * omega_in
        e.clutch += h * clutch * (omega_in - omega_c)
        e.damper += h * self.settings["shaft_damping"] * (omega_c - omega_out) ** 2
        e.load += h * self.load_torque(omega_out) * omega_out

    def stored_energy(self) -> float:
        """The kinetic energy of the three inertias and the shaft's elastic energy (J)."""
        s = self.settings
        return 0.5 * (s["input_inertia"] * self.omega_in**2 + s["clutch_inertia"] * self.omega_c**2
                      + s["output_inertia"] * self.omega_out**2 + s["shaft_stiffness"] * self.twist**2)

    @property
    def slip(self) -> float:
        """w_in - w_c (rad/s)."""
        return self.omega_in - self.omega_c


def make_driveline(table: Any, clutch_radius: float, substeps: int = 20, source: str = "scenario") -> Driveline:
    """The driveline of a scenario's ``[driveline]`` table on a clutch of effective radius R_c (6)."""
    settings = driveline_settings(table, source)
    settings["clutch_radius"] = float(clutch_radius)
    return Driveline(settings, substeps)


@dataclass
class Sensors:
    """The signals of a production transmission controller at a sample instant (the torque objective's inputs):
    the shaft speeds quantized to ``speed_resolution``, the source torque estimate with its stated error, the
    motor current with noise and offset."""

    settings: dict[str, Any]
    rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(int(self.settings["sensor_seed"]))

    def speed(self, omega: float | np.ndarray) -> float | np.ndarray:
        """A shaft speed quantized to ``speed_resolution`` (half to even; a float or an array of them)."""
        step = self.settings["speed_resolution"]
        return omega if step == 0.0 else np.round(omega / step) * step

    def source_torque(self, torque: float | np.ndarray) -> float | np.ndarray:
        s = self.settings
        return (1.0 + s["source_torque_error"]) * torque + s["source_torque_offset"]

    def current(self, current: float) -> float:
        s = self.settings
        return current + s["current_offset"] + s["current_noise"] * float(self.rng.standard_normal())

    def read(self, driveline: Driveline) -> tuple[float, float, float]:
        """(w_in, w_c, T_src) as sensed at this instant."""
        return (self.speed(driveline.omega_in), self.speed(driveline.omega_c),
                self.source_torque(driveline.source_torque(driveline.omega_in)))


def transmitted_mu(driveline: Driveline, mu: float, normal_force: float) -> float:
    """The friction coefficient the wedge feels: the pack's torque over n R_c F_n (the last sample's), mu in slip,
    less when locked below its capacity (the self-energizing reaction follows the friction force that acts)."""
    s = driveline.settings
    if not driveline.locked or normal_force <= 0.0:
        return mu
    return min(mu, abs(driveline.clutch_torque) / (s["friction_surfaces"] * s["clutch_radius"] * normal_force))


#: the driveline signals a run logs, per sample
LOGGED = ("omega_in", "omega_c", "omega_out", "slip", "clutch_torque", "shaft_torque", "output_acceleration",
          "locked", "mu", "dissipated_energy")


class DrivelineLog:
    """The driveline's signals at every sample of a run (after the sample's step)."""

    def __init__(self, samples: int) -> None:
        self.values = {name: np.zeros(samples) for name in LOGGED}

    def record(self, k: int, driveline: Driveline, mu: float) -> None:
        v = self.values
        v["omega_in"][k], v["omega_c"][k], v["omega_out"][k] = (driveline.omega_in, driveline.omega_c,
                                                                 driveline.omega_out)
        v["slip"][k] = driveline.slip
        v["clutch_torque"][k] = driveline.clutch_torque
        v["shaft_torque"][k] = driveline.shaft_torque(driveline.omega_c, driveline.omega_out, driveline.twist)
        v["output_acceleration"][k] = driveline.output_acceleration
        v["locked"][k] = float(driveline.locked)
        v["mu"][k] = mu
        v["dissipated_energy"][k] = driveline.energy.clutch

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: values.copy() for name, values in self.values.items()}
