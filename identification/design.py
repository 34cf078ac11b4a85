"""`seca identify plan`: the excitation experiments for a rig, derived from a draft hardware file.

Each experiment is a voltage per sample T_s with its abort limits (:class:`Limits`) and what it informs; with
the identifiability notes (:func:`identifiability`) they make the :class:`Plan`. The plan folder that holds them
(``plan.json``, the CSVs, ``seca_experiments.h``/``.c``) is written and read back by :mod:`.plan_file`.

The draft's values may be off by :data:`TOLERANCE` (30 %) either way; every duration, amplitude and window below
is sized so that the experiment stays inside its window for any such truth (stated per rule, checked by running
the virtual rig, :mod:`.rig`, on drafts scaled by 0.7 and 1.3). The reduced model the design reads (paper
eqs (8), (15)-(19)):

    J_bar omega' + q omega + T_f(omega) + r(mu) theta = p u,   J_bar = J_m + J_a / N_g^2 (19a),
    p = k_t / R_m (19b), q = k_t k_m / R_m + b_m (19c), T_f = phi_1 sgn(omega) (17), phi_1 = T_cm + T_ca / N_g,

with theta counted from the kiss point and r(mu) = 0 in free space. Open loop, with 0 V at both ends of a pulse,
the motor turns by exactly (p / q) times the pulse's volt-seconds without friction (friction only shortens it):
theta <= |integral u dt| / k_m. That is the excursion rule; the drift rule bounds what the direction-dependent
Coulomb level (the "+/-" of (2), a constant torque phi_0 = h phi_1) adds over the time the motor moves:
phi_0 t / q.

The experiments (docs/identify.md, "The experiments"): three sets of alternating voltage pulses and a chirp in
the free stroke, slow both-way voltage ramps around the breakaway level, and a slow force ramp into the disk pack
with the disks not slipping (mu = 0: xi(0) = beta, r(0)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seca.audit.rules import validate
from seca.derivation.defaults import load_hardware
from seca.errors import IdentificationError

#: the draft's values may be this far off either way (the margins of every rule)
TOLERANCE = 0.3
#: the largest direction-dependent part of the Coulomb level the design allows, h of (1 +- h) phi_1 (the "+/-" of (2))
HYSTERESIS_MAX = 0.2
#: every voltage is a multiple of 2^-10 V: float and double hold the same value, the CSV prints it exactly
VOLTAGE_GRID = 2.0**-10
#: free-space experiments start here (fraction of the draft's free stroke, from the open stop) ...
FREE_START = 0.40
#: ... and stay within this fraction either way: [0.12, 0.68]; 0.68 < 0.7, the shortest free stroke allowed
FREE_HALF_WINDOW = 0.28
#: the force ramp starts here: short of the kiss point for a free stroke up to 30 % shorter (0.6 / 0.7 = 0.86)
FORCE_START = 0.60
#: the lowest position any experiment may reach, a fraction of the draft's free stroke from the open stop
LOWEST_POSITION = 0.12
#: the force ramp's top: this fraction of the stall force at V_max with the disks not slipping (on the draft)
FORCE_RAMP_FORCE_FRACTION = 0.4
#: the force ramp lasts this many periods of the contact mode sqrt(r(0) / J_bar) each way (quasi-static)
FORCE_RAMP_PERIODS = 15
#: samples of 0 V before each experiment's excitation (at rest at the start position: the initial condition)
PRE_ROLL_S = 0.1


@dataclass(frozen=True)
class DraftModel:
    """The reduced model (18)-(19) of the draft, with the geometry of (8) and the static relations at mu = 0."""

    T_s: float
    V_max: float
    resolution: float  # rad per encoder count
    N_g: float
    gap: float
    beta: float  # (8): x_p = beta theta_a, beta = 2 r_p tan(alpha)
    theta_contact: float  # motor angle of the free stroke, N_g gap / beta
    J_bar: float  # (19a)
    p: float  # (19b)
    q: float  # (19c)
    k_m: float
    phi_coulomb: float  # phi_1 of (17): T_cm + T_ca / N_g
    phi_static: float  # the breakaway level: T_sm + T_sa / N_g (T_sa = T_ca T_sm / T_cm, as the simulator)
    r0: float  # (19d) at mu = 0: k_a k_b / (N_g^2 (k_a + k_b)), k_b = beta^2 k_p (15a)
    Phi0: float  # (16b) at mu = 0: k_p beta k_a / (N_g (k_a + k_b))
    J_a_share: float  # J_a / N_g^2 of J_bar
    electrical_pole: float  # R_m / L_m (rad/s), A1

    @classmethod
    def from_values(cls, v: dict[str, float]) -> DraftModel:
        beta = 2.0 * v["r_p"] * math.tan(v["alpha"])
        k_b = beta**2 * v["k_p"]
        static_ratio = v["T_static_m"] / v["T_coulomb_m"] if v["T_coulomb_m"] > 0 else 1.0
        J_bar = v["J_m"] + v["J_a"] / v["N_g"] ** 2
        return cls(
            T_s=v["T_s"], V_max=v["V_max"], resolution=v["encoder_resolution"], N_g=v["N_g"], gap=v["gap"],
            beta=beta, theta_contact=v["N_g"] * v["gap"] / beta, J_bar=J_bar, p=v["k_t"] / v["R_m"],
            q=v["k_t"] * v["k_m"] / v["R_m"] + v["b_viscous_m"], k_m=v["k_m"],
            phi_coulomb=v["T_coulomb_m"] + v["T_coulomb_a"] / v["N_g"],
            phi_static=max(v["T_static_m"], v["T_coulomb_m"]) + v["T_coulomb_a"] * static_ratio / v["N_g"],
            r0=v["k_a"] * k_b / (v["N_g"] ** 2 * (v["k_a"] + k_b)),
            Phi0=v["k_p"] * beta * v["k_a"] / (v["N_g"] * (v["k_a"] + k_b)),
            J_a_share=v["J_a"] / v["N_g"] ** 2 / J_bar, electrical_pole=v["R_m"] / v["L_m"])

    @property
    def tau(self) -> float:
        """The mechanical time constant J_bar / q (s)."""
        return self.J_bar / self.q

    @property
    def breakaway_voltage(self) -> float:
        return self.phi_static / self.p

    @property
    def coulomb_voltage(self) -> float:
        return self.phi_coulomb / self.p

    def counts(self, angle: float) -> int:
        return math.floor(angle / self.resolution + 0.5)


@dataclass(frozen=True)
class Limits:
    """An experiment's abort limits: the firmware sets 0 V and ends the experiment at the first sample outside.

    Counts are relative to the start position; the stroke window is the same in m of plate stroke from the open
    stop, with the draft's geometry beta / N_g. ``force_n`` applies where a force sensor is logged (None: no bound).
    """

    voltage_v: float
    counts_min: int
    counts_max: int
    stroke_min_m: float
    stroke_max_m: float
    force_n: float | None = None

    def document(self) -> dict[str, Any]:
        return {"voltage_v": self.voltage_v, "counts_min": self.counts_min, "counts_max": self.counts_max,
                "stroke_min_m": self.stroke_min_m, "stroke_max_m": self.stroke_max_m, "force_n": self.force_n}


@dataclass(frozen=True)
class Experiment:
    """One experiment: the voltage per sample T_s (held over the sample), its limits and what it is for."""

    name: str
    kind: str
    purpose: str
    informs: tuple[str, ...]  # hardware keys the fit gets from it
    identifies: tuple[str, ...]  # the combinations of the model (18) it determines from voltage and position
    voltage: np.ndarray
    limits: Limits
    conditions: dict[str, Any]
    design: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return len(self.voltage) * self.conditions["sample_time_s"]


def on_grid(voltage: np.ndarray) -> np.ndarray:
    """Voltages on the 2^-10 V grid (:data:`VOLTAGE_GRID`)."""
    return np.round(np.asarray(voltage, dtype=float) / VOLTAGE_GRID) * VOLTAGE_GRID


def _samples(model: DraftModel, seconds: float) -> int:
    return max(1, round(seconds / model.T_s))


def _free_limits(model: DraftModel, voltage: float) -> Limits:
    half = model.counts(FREE_HALF_WINDOW * model.theta_contact)
    return Limits(voltage_v=voltage, counts_min=-half, counts_max=half,
                  stroke_min_m=(FREE_START - FREE_HALF_WINDOW) * model.gap,
                  stroke_max_m=(FREE_START + FREE_HALF_WINDOW) * model.gap)


def _conditions(model: DraftModel, start: float, mu: float | None = None, **extra: Any) -> dict[str, Any]:
    angle = start * model.theta_contact
    conditions = {"sample_time_s": model.T_s, "start_fraction_of_free_stroke": start,
                  "start_counts_from_open_stop": model.counts(angle), "start_stroke_m": start * model.gap,
                  "at_rest": True, "pre_roll_s": PRE_ROLL_S,
                  "before": "home against the open stop, move to the start position closed-loop, hold, then play "
                            "the voltages open-loop (one per sample, held over it); afterwards return closed-loop",
                  "encoder_counts": "0 at the start position, positive towards the disk pack"}
    if mu is not None:
        conditions["mu"] = mu
    return {**conditions, **extra}


def excursion_budget(model: DraftModel) -> float:
    """Half the free-space window (rad) for the designed excursion; the other half is for the drift."""
    return 0.5 * FREE_HALF_WINDOW * model.theta_contact


def drift_time(model: DraftModel) -> float:
    """The longest time (s) an experiment may move in free space: the drift phi_0 t / q of a direction-dependent
    Coulomb level h phi_1 (h <= HYSTERESIS_MAX), with the friction 30 % above and q 30 % below the draft's, stays
    within the other half of the window."""
    worst_rate = HYSTERESIS_MAX * (1 + TOLERANCE) * model.phi_coulomb / ((1 - TOLERANCE) * model.q)
    return excursion_budget(model) / worst_rate if worst_rate > 0 else math.inf


def _pulse_width(model: DraftModel, amplitude: float) -> float:
    """A pulse's width (s): its volt-seconds turn the motor by at most the excursion budget for k_m 30 % below
    the draft's (theta <= u T / k_m without friction), and at most 4 time constants (speed settled)."""
    return min(excursion_budget(model) * (1 - TOLERANCE) * model.k_m / amplitude, 4.0 * model.tau)


def _rest(model: DraftModel) -> float:
    """0 V after a pulse until the motor stops: 4 time constants at J_bar 30 % above and q 30 % below the draft."""
    return 4.0 * model.tau * (1 + TOLERANCE) / (1 - TOLERANCE)


def pulses_experiment(model: DraftModel, name: str, level: float) -> Experiment:
    """Voltage pulses + - - + of amplitude ``level`` times the breakaway voltage: the partial sums of their
    volt-seconds are +A, 0, -A, 0, so the excursion stays within one pulse's (:func:`_pulse_width`)."""
    amplitude = float(on_grid(np.array([min(level * model.breakaway_voltage, 0.5 * model.V_max)]))[0])
    width, rest = _pulse_width(model, amplitude), _rest(model)
    parts = [np.zeros(_samples(model, PRE_ROLL_S))]
    for sign in (1, -1, -1, 1):
        parts += [np.full(_samples(model, width), sign * amplitude), np.zeros(_samples(model, rest))]
    if width < 2 * model.T_s:
        raise IdentificationError("plate.gap", "pulses of at least two samples",
                                  f"a pulse of {amplitude:.3g} V may last only {width:.3g} s (T_s = {model.T_s:g} s) "
                                  f"to keep a motor with k_m 30 % low inside the free stroke's window; the free "
                                  f"stroke is too short for open-loop experiments at this sample time")
    return Experiment(
        name=name, kind="voltage_pulses",
        purpose=f"alternating voltage pulses of {amplitude:.3g} V ({level:g} x the draft's breakaway voltage) in "
                f"the free stroke: acceleration, steady speed and coasting",
        informs=("motor.k_m", "motor.J_m", "motor.b_viscous", "motor.T_coulomb", "plate.T_coulomb"),
        identifies=("J_bar/p (19a, 19b)", "q/p = k_m + b_m/p (19c)", "phi_1/p (17)"),
        voltage=on_grid(np.concatenate(parts)), limits=_free_limits(model, amplitude),
        conditions=_conditions(model, FREE_START),
        design={"amplitude_v": amplitude, "pulse_s": width, "rest_s": rest, "pulses": 4,
                "excursion_bound_rad": amplitude * width / ((1 - TOLERANCE) * model.k_m),
                "drift_time_s": drift_time(model)})


def chirp_experiment(model: DraftModel) -> Experiment:
    """A logarithmic chirp u = A w(t) cos(2 pi int f): A three times the breakaway voltage, f from f_0 (where
    the position amplitude A / (k_m 2 pi f_0), k_m 30 % low, is the excursion budget) to 1 / (10 T_s), over the
    drift time; w a Tukey window (a tenth at each end). The cosine's integral, sin / omega, is centred on the
    start (a sine's, (1 - cos) / omega, would swing twice as far one way)."""
    amplitude = float(on_grid(np.array([min(3.0 * model.breakaway_voltage, 0.5 * model.V_max)]))[0])
    f0 = amplitude / ((1 - TOLERANCE) * model.k_m * 2 * math.pi * excursion_budget(model))
    f1 = max(1.0 / (10.0 * model.T_s), 2 * f0)
    duration = min(drift_time(model), 2.0)
    n = _samples(model, duration)
    t = np.arange(n) * model.T_s
    rate = math.log(f1 / f0) / duration
    phase = 2 * math.pi * f0 * (np.exp(rate * t) - 1.0) / rate
    edge = max(1, n // 10)
    window = np.ones(n)
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(edge) / edge))
    window[:edge], window[n - edge:] = ramp, ramp[::-1]
    voltage = np.concatenate([np.zeros(_samples(model, PRE_ROLL_S)), amplitude * window * np.cos(phase),
                              np.zeros(_samples(model, _rest(model)))])
    return Experiment(
        name="chirp", kind="chirp",
        purpose=f"a {f0:.3g}-{f1:.3g} Hz logarithmic chirp of {amplitude:.3g} V in the free stroke: the inertia "
                f"and damping over frequency",
        informs=("motor.J_m", "plate.J_a", "motor.k_m", "motor.b_viscous"),
        identifies=("J_bar/p (19a, 19b)", "q/p (19c)"),
        voltage=on_grid(voltage), limits=_free_limits(model, amplitude), conditions=_conditions(model, FREE_START),
        design={"amplitude_v": amplitude, "f0_hz": f0, "f1_hz": f1, "sweep_s": duration,
                "excursion_bound_rad": amplitude / ((1 - TOLERANCE) * model.k_m * 2 * math.pi * f0),
                "drift_time_s": drift_time(model)})


#: the peaks of the ramps, in breakaway voltages of the draft: the truth's breakaway may be 1.86 x the draft's
#: (friction 30 % up, p 30 % down) and losses of the drive (dead time) add to it, so the peaks climb
RAMP_PEAKS = (1.3, 1.8, 2.5)


def _triangle(model: DraftModel, top: float) -> tuple[np.ndarray, float]:
    """0 -> top -> 0 at the slope s that keeps the excursion within the budget: above the Coulomb voltage u_c
    the motor turns by at most (top - u_c)^2 / (s k_m); u_c at its lowest (friction 30 % low, p 30 % high) and
    k_m 30 % low."""
    lowest_coulomb = model.coulomb_voltage * (1 - TOLERANCE) / (1 + TOLERANCE)
    slope = (top - lowest_coulomb) ** 2 / ((1 - TOLERANCE) * model.k_m * excursion_budget(model))
    n_ramp = _samples(model, top / slope)
    up = np.arange(1, n_ramp + 1) / n_ramp * top
    return np.concatenate([up, up[-2::-1], [0.0]]), slope


def ramps_experiment(model: DraftModel) -> Experiment:
    """Triangular voltage ramps + - - + to each peak of :data:`RAMP_PEAKS` (times the draft's breakaway voltage)
    and back, each at the slope of :func:`_triangle`: the breakaway and stopping levels in both directions."""
    tops = [float(on_grid(np.array([min(k * model.breakaway_voltage, 0.5 * model.V_max)]))[0]) for k in RAMP_PEAKS]
    rest = np.zeros(_samples(model, _rest(model)))
    parts = [np.zeros(_samples(model, PRE_ROLL_S))]
    slopes = []
    for top in tops:
        triangle, slope = _triangle(model, top)
        slopes.append(slope)
        for sign in (1, -1, -1, 1):
            parts += [sign * triangle, rest]
    return Experiment(
        name="ramps", kind="voltage_ramps",
        purpose=f"slow both-way voltage ramps to +-{', '.join(f'{t:.3g}' for t in tops)} V "
                f"({', '.join(map(str, RAMP_PEAKS))} x the draft's breakaway voltage) at "
                f"{', '.join(f'{s:.3g}' for s in slopes)} V/s: where the motor breaks away and stops each way",
        informs=("motor.T_static", "motor.T_coulomb", "plate.T_coulomb"),
        identifies=("phi_s/p: the breakaway level (2)", "phi_1/p: the Coulomb level (17)",
                    "h: the direction-dependent part (1 +- h) phi_1 of (2)"),
        voltage=on_grid(np.concatenate(parts)), limits=_free_limits(model, max(tops)),
        conditions=_conditions(model, FREE_START),
        design={"tops_v": tops, "slopes_v_per_s": slopes, "excursion_bound_rad": excursion_budget(model)})


def force_ramp_experiment(model: DraftModel) -> Experiment:
    """A slow voltage ramp 0 -> U -> 0 from short of the kiss point into the disk pack, the disks not slipping
    (mu = 0). Quasi-static in contact, p u = +-phi_1 + r(0) (theta - theta_c) (18), so the stall force is
    F_n = Phi(0) (theta - theta_c) = (N_g / beta) (p u -+ phi_1) (r(0) = beta Phi(0) / N_g from (12)): it does not
    depend on k_p or k_a. The top U gives FORCE_RAMP_FORCE_FRACTION of the stall force at V_max on the draft; the
    ramp lasts FORCE_RAMP_PERIODS periods of the contact mode sqrt(r(0) / J_bar) each way (at least 1 s)."""
    c = FORCE_RAMP_FORCE_FRACTION
    top = float(on_grid(np.array([(c * model.p * model.V_max + (1 - c) * model.phi_coulomb) / model.p]))[0])
    omega_contact = math.sqrt(model.r0 / model.J_bar)
    ramp_s = max(FORCE_RAMP_PERIODS * 2 * math.pi / omega_contact, 1.0)
    n_ramp = _samples(model, ramp_s)
    up = np.arange(1, n_ramp + 1) / n_ramp * top
    hold = np.full(_samples(model, 0.25 * ramp_s), top)
    voltage = np.concatenate([np.zeros(_samples(model, PRE_ROLL_S)), up, hold, up[-2::-1], [0.0],
                              np.zeros(_samples(model, 0.25 * ramp_s))])
    force_bound = float(math.floor(1.25 * (model.N_g / model.beta) * (1 + TOLERANCE) * model.p * top))  # whole N
    contact_max = (1 + TOLERANCE) * 1.05 * model.theta_contact  # +30 %, and 5 % of kiss-point wear on top
    compression_max = force_bound * model.beta / (model.N_g * (1 - TOLERANCE) * model.r0)
    start = FORCE_START * model.theta_contact
    limits = Limits(voltage_v=top, counts_min=-model.counts(start - LOWEST_POSITION * model.theta_contact),
                    counts_max=model.counts(contact_max + compression_max - start),
                    stroke_min_m=LOWEST_POSITION * model.gap,
                    stroke_max_m=(contact_max + compression_max) * model.beta / model.N_g, force_n=force_bound)
    stall = (model.N_g / model.beta) * (model.p * top - model.phi_coulomb)
    return Experiment(
        name="force_ramp", kind="force_ramp",
        purpose=f"a slow voltage ramp to {top:.3g} V and back ({ramp_s:.3g} s each way) from short of the kiss "
                f"point into the disk pack, disks not slipping: the kiss point and the force-stroke curve "
                f"(about {stall:.0f} N at the top on the draft)",
        informs=("plate.gap", "plate.k_p", "motor.T_coulomb", "plate.T_coulomb"),
        identifies=("theta_m,contact: the kiss point (gap = beta theta_m,contact / N_g, (8))",
                    "r(0)/p (19d); with a force sensor Phi(0) = N_g r(0) / beta (16b), hence p",
                    "k_p through r(0) = k_a beta^2 k_p / (N_g^2 (k_a + beta^2 k_p)), k_a from the draft"),
        voltage=on_grid(voltage), limits=limits,
        conditions=_conditions(model, FORCE_START, mu=0.0, clutch="not slipping: no clutch torque, xi(0) = beta"),
        design={"top_v": top, "ramp_s": ramp_s, "contact_mode_rad_s": omega_contact, "stall_force_n": stall,
                "contact_max_rad": contact_max, "compression_max_rad": compression_max})


def identifiability(model: DraftModel) -> list[str]:
    """What voltage and position determine, and what needs current or force logging (from (1a), (12), (16)-(19))."""
    return [
        "From voltage and encoder position alone the reduced model (18) is known up to its input gain p = k_t/R_m: "
        "J_bar/p, q/p, phi_1/p, phi_s/p, the hysteresis h, r(0)/p and the kiss point theta_m,contact.",
        f"q/p = k_m + b_m/p (19c) gives k_m (b_m/p is {100 * (model.q - model.p * model.k_m) / model.q:.2g} % of "
        "q/p on the draft), and k_t = k_m in SI units; R_m = k_t/p, J_bar, the friction torques and r(0) then "
        "need p, which voltage and position cannot give.",
        "Current logging (current_a, any experiment): the winding (1a) u = R_m i + L_m di/dt + k_m omega gives "
        "R_m and k_m separately (at a stall in the force ramp R_m = u/i); the torques are then known relative to "
        "k_t (J_bar/k_t, phi_1/k_t, r(0)/k_t from (1b)), and k_t = k_m in SI units (e i = T omega) makes p = "
        "k_t/R_m and every torque absolute; the winding warms while current flows (R_m +0.39 %/K).",
        "Force logging (force_n, force ramp): F_n = Phi(0) (theta_m - theta_m,contact) (16), and r(0) = beta "
        "Phi(0)/N_g (12), so r(0) absolute and p = r(0)/(r(0)/p); with current logged too, k_t = r(0)/(r(0)/k_t) "
        "without the assumption k_t = k_m.",
        "k_p and k_a enter r(0) and Phi(0) only in series, 1/r(0) = N_g^2 (1/k_a + 1/(beta^2 k_p)): one of them "
        "comes from the draft (k_a: the plate mode sqrt(k_a/J_a) is not seen on the motor side).",
        f"J_a enters only through J_bar (J_a/N_g^2 is {100 * model.J_a_share:.2g} % of it on the draft): J_m and "
        "J_a are not separable; J_a is taken from the draft.",
        f"L_m: the electrical pole R_m/L_m = {model.electrical_pole:.3g} rad/s lies above the chirp's top "
        "frequency; not identifiable from position (current logging shows it weakly).",
        "mu_min, mu_max, mu_0 are not identified: the disks never slip in these experiments.",
    ]


@dataclass(frozen=True)
class Plan:
    """The experiments for one draft hardware file."""

    hardware_name: str
    hardware_sha256: str
    model: DraftModel
    experiments: tuple[Experiment, ...]


def design_plan(values: dict[str, float], hardware_name: str, hardware_sha256: str) -> Plan:
    """Every experiment for the draft's values (SI, keyed by parameter field as
    :class:`seca.hardware.file.Hardware`)."""
    model = DraftModel.from_values(values)
    experiments = (
        pulses_experiment(model, "steps_low", 2.0),
        pulses_experiment(model, "steps_mid", 3.0),
        pulses_experiment(model, "steps_high", 5.0),
        chirp_experiment(model),
        ramps_experiment(model),
        force_ramp_experiment(model),
    )
    return Plan(hardware_name, hardware_sha256, model, experiments)


def plan_from_hardware(path: Path) -> Plan:
    """Read and validate the draft (the physical rules of seca validate), then design its experiments."""

    hardware = load_hardware(path)
    validate(hardware).raise_for_failures()
    return design_plan(hardware.values, hardware.source_name, hardware.source_sha256)
