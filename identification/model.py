"""The model residual of ``seca identify fit``: every logged experiment simulated on seca's full-order plant.

The model is the plant of :mod:`seca.simulation.plant`, eqs (1)-(10) (motor inductance (1a), Karnopp friction (2)
on the motor and the plate, the compliant gear train (4), the plate (3)/(5), the disk pack after the free stroke
(9) and the self-energizing torque of (10)), stepped by the same RK4 ``_step_function`` (its compiled block plant,
:func:`seca.simulation.batch.step.compiled_step`) under the logged voltage through the drive's per-sample path of
``Plant.advance`` (:class:`.drive.Drive`: PWM quantization, computation delay, then zero-order hold; dead-time loss and
current limit inside the step), from rest at the experiment's start angle. The hardware file's values reach the
plant through :func:`seca.simulation.scenario.plant_parameters` with no mismatch: the fit's model is the plant
the simulator builds from a hardware file, nothing re-typed here.

Outputs per sample t_k (the log's rows): the encoder angle in counts, (theta_m(t_k) - theta_m(0)) /
encoder_resolution (the log's counts are 0 at the start); where logged, the current i_m(t_k) (A) and the normal
force F_n(t_k) (N, the disk pack force of (9)).

The fitted parameters (:data:`FIT_KEYS`) are the log-factors theta_j = ln(value_j / draft_j), all O(1).

**Sensitivities.** The simulated output is not a smooth function of the parameters: the Karnopp friction of (2)
switches between sticking and sliding at the edge of its stick band, so a small change of a parameter moves a
switching instant by a sample and the output jumps there. The exact derivative of the RK4 step (CasADi's forward
mode through the mapaccum'ed step was the first design) sees none of this: on a slow both-way voltage ramp of the
reference hardware it gave |d counts / d ln T_static| = 3.8e3 (norm over the samples) where a 1 % secant gives
1.6e4, and 4e2 against 1e4 on voltage steps; static friction acts *only* through the breakaway instants. The
Jacobian is therefore the central-difference secant of +-:data:`SECANT_STEP` (1 %) in each log-factor, two
simulations per parameter, all 2 n + 1 as the units of one batch (:meth:`ExperimentModel.simulate_many`), which
averages over the switching jumps (forward differences stopped the fit 0.5-1 % off the truth, central ones at the
noise level; measured on the reference's free-space experiments).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from seca.simulation.batch.step import compiled_step
from seca.simulation.plant import PLANT_PARAMETERS
from seca.simulation.scenario import plant_parameters

from .drive import Drive
from .rig import force_scale

#: the candidate parameters: (hardware key, field of the parsed hardware); each is fitted unless its draft value
#: is 0 (a log-factor of 0 does not exist) or the logs cannot identify it (:mod:`.uncertainty`)
FIT_KEYS: tuple[tuple[str, str], ...] = (
    ("motor.R_m", "R_m"), ("motor.k_t", "k_t"), ("motor.L_m", "L_m"), ("motor.J_m", "J_m"),
    ("motor.T_coulomb", "T_coulomb_m"), ("motor.b_viscous", "b_viscous_m"),
    ("transmission.k_a", "k_a"), ("plate.J_a", "J_a"), ("plate.T_coulomb", "T_coulomb_a"),
    ("plate.b_viscous", "b_viscous_a"), ("plate.k_p", "k_p"), ("plate.gap", "gap"),
)
#: held at the draft's value by design, never fitted: what the plan's experiments cannot separate (the plan's
#: identifiability notes): L_m (the electrical pole R_m/L_m lies far above the sample rate's reach), J_a (only
#: J_bar = J_m + J_a/N_g^2 acts, J_a/N_g^2 is 0.4 % of it on the reference), k_a (in series with the disk pack,
#: 1/r(0) = N_g^2 (1/k_a + 1/(beta^2 k_p)): k_p is fitted with the draft's k_a), the plate's Coulomb level and
#: viscous term (with the motor's, only phi_1 = T_cm + T_ca/N_g and b_m + b_a/N_g^2 act on the motor side), the
#: motor's viscous term (beside the back-EMF damping k_t k_m/R_m: fitted, it took up the switching's jumps,
#: +153 % off the truth with a relative sigma of 0.1 %, measured on the reference's free-space experiments)
BY_DESIGN: dict[str, str] = {
    "L_m": "not identifiable from these experiments by design: the pole R_m/L_m is beyond the sampled motion",
    "J_a": "not identifiable from these experiments by design: only J_m + J_a/N_g^2 acts (J_m is fitted)",
    "k_a": "not identifiable from these experiments by design: in series with k_p (k_p is fitted with it held)",
    "T_coulomb_a": "not identifiable from these experiments by design: only T_cm + T_ca/N_g acts (T_cm is fitted)",
    "b_viscous_a": "not identifiable from these experiments by design: only b_m + b_a/N_g^2 acts beside k_t k_m/R_m",
    "b_viscous_m": "not identifiable from these experiments by design: b_m/p is 0.24 % of q/p = k_m + b_m/p on "
                   "the reference, inside the Karnopp switching's jumps",
}
#: a value that follows a fitted one by the draft's ratio: the back-EMF constant k_m follows the torque constant
#: k_t (equal in SI units for a DC motor, power balance e i = T omega; the hardware file's rule |k_t/k_m - 1| <= 5 %)
#: and the static (breakaway) level T_static follows the Coulomb level by the draft's ratio: it acts only at the
#: breakaway instants, where the simulated output jumps (see Sensitivities), and a fit of it stalled 23 % off
#: the truth at a residual 50 times the noise (measured on the reference's steps and chirp)
TIED: dict[str, str] = {"k_m": "k_t", "T_static_m": "T_coulomb_m"}
#: effects beyond the hardware file that the fit's model has as fitted values, with the prior each starts from
#: (the log-factor is of it, within a factor 10 either way): the direction-dependent part h of the Coulomb
#: levels (1 +- h) of (2) (h > 0 assumed), and the gear's backlash (full width of the dead band, plate-side angle,
#: rad). Neither is known from a data sheet, and both move the motor by tens to hundreds of counts in free space
#: (measured on the virtual rig: at the truth with every other effect modelled, leaving h out costs 41 counts rms
#: on ``steps_high``, leaving the 0.05 deg backlash out 48 counts)
#: and the disk pack's progression c of F_n = k_p d (1 - c + c d / d_c) (:mod:`seca.simulation.plant`), with d_c
#: the simulator's: F_n(d_c) = k_p d_c at 0.25 of the force scale (:func:`.rig.force_scale`) of the fitted values,
#: so k_p stays the file's secant (measured: a linear k_p was 7.8 % off with 55 counts rms in the force ramp)
MODEL_EFFECTS: dict[str, float] = {"hysteresis": 0.05, "backlash": math.radians(0.1), "cushion_progression": 0.2}
#: the model effects scanned at the first optimum (:func:`.estimator.scanned`)
SCANNED_EFFECTS = ("hysteresis", "backlash")
#: F_n(d_c) = k_p d_c at this fraction of the force scale: the simulator's cushion_calibration_force_fraction
CUSHION_CALIBRATION = 0.25
#: the output channels: the encoder (counts), the current (A), the normal force (N)
CHANNELS: tuple[str, ...] = ("encoder", "current", "force")
#: a plant value that is infinite when its effect is off (the current limit, the solid pack) enters the derivative
#: through fmin/fmax as inf * 0 = nan; this finite stand-in is never reached
_FINITE_INFINITY = 1e12
#: the secant step of the sensitivities, in log-factor (1 % of each value)
SECANT_STEP = 0.01


@dataclass(frozen=True)
class Record:
    """One logged experiment as the fit reads it: arrays over the samples t_k = k T_s."""

    name: str
    sample_time: float  # s
    voltage: np.ndarray  # V, held over [t_k, t_k+1]
    counts: np.ndarray  # encoder counts, 0 at the start
    start_angle: float  # theta_m(0), rad from the fully open position
    mu: float  # the friction coefficient of (10) during the experiment (0: the disks do not slip)
    kind: str = ""  # the plan's kind of experiment (voltage_pulses, chirp, voltage_ramps, force_ramp)
    current: np.ndarray | None = None  # A
    force: np.ndarray | None = None  # N

    def channels(self) -> tuple[str, ...]:
        return tuple(c for c, data in zip(CHANNELS, (self.counts, self.current, self.force), strict=True)
                     if data is not None)

    def measured(self, channel: str) -> np.ndarray:
        return {"encoder": self.counts, "current": self.current, "force": self.force}[channel]

    def weights(self, channel: str) -> np.ndarray:
        """Per sample, the weight of its residual: 1, except that an encoder reading held over a run of m samples
        (the motor at rest, or slower than a count per sample) is one observation of the quantizer, not m: each
        of its m residuals gets 1/sqrt(m), so the run counts once in the sum of squares. Measured: with weight 1
        the Jacobian's sigma was 10-25 times smaller than the errors over seeds (the rest periods' constant
        quantization error taken as independent noise)."""
        values = self.measured(channel)
        if channel != "encoder":
            return np.ones(len(values))
        starts = np.flatnonzero(np.r_[True, np.diff(values) != 0])
        lengths = np.diff(np.r_[starts, len(values)])
        return np.repeat(1.0 / np.sqrt(lengths), lengths)


def hardware_namespace(values: dict[str, float], sample_time: float) -> SimpleNamespace:
    """The values :func:`plant_parameters` reads from a parsed hardware file, with beta = 2 r_p tan(alpha) (8)."""
    beta = 2.0 * values["r_p"] * math.tan(values["alpha"])
    return SimpleNamespace(**{**values, "beta": beta, "T_s": sample_time})


def plant_vector(values: dict[str, float], mu: float, sample_time: float, drive: Drive | None = None) -> np.ndarray:
    """The plant's parameter vector (:data:`PLANT_PARAMETERS`) for hardware values, no mismatch; of the effects
    beyond the paper's model only the drive's dead-time loss and current limit (:class:`Drive`), whose smoothing
    width of sgn(i_m) is the simulator's, 1 % of the stall current V_max/R_m."""
    vector = plant_parameters(hardware_namespace(values, sample_time), {}, mu=mu).vector()
    if drive is not None and (drive.V_deadtime or math.isfinite(drive.i_max)):
        for name, value in (("V_deadtime", drive.V_deadtime), ("i_max", drive.i_max),
                            ("i_deadtime", 0.01 * values["V_max"] / values["R_m"]), ("tau_current", sample_time / 10)):
            vector[PLANT_PARAMETERS.index(name)] = value
    for name, value in () if drive is None else drive.known:
        vector[PLANT_PARAMETERS.index(name)] = value
    for name in MODEL_EFFECTS:
        if name in values:
            vector[PLANT_PARAMETERS.index(name)] = values[name]
    if "cushion_progression" in values:

        vector[PLANT_PARAMETERS.index("cushion_compression")] = (CUSHION_CALIBRATION * force_scale(values)
                                                                 / values["k_p"])
    vector[np.isinf(vector)] = _FINITE_INFINITY
    return vector


def scaled_values(draft: dict[str, float], fields: tuple[str, ...], theta: np.ndarray) -> dict[str, float]:
    """The hardware values at the log-factors ``theta`` of ``fields``: value = draft exp(theta); a tied value
    (:data:`TIED`) moves with the one it follows."""
    values = dict(draft)
    for field, factor in zip(fields, theta, strict=True):
        values[field] = draft[field] * math.exp(factor)
    for tied, follows in TIED.items():
        if follows in fields:
            values[tied] = draft[tied] * values[follows] / draft[follows]
    return values


def _batched_states(x0: np.ndarray, u: np.ndarray, h: np.ndarray, vectors: np.ndarray, ends: np.ndarray,
                    substeps: int) -> np.ndarray:
    """The states at every sample t_k (samples x 6 x units) of units (columns of ``x0``, ``vectors``) under the
    same voltage steps: one call of the compiled block plant of :mod:`seca.simulation.batch` per RK4 step for all
    units (:func:`~seca.simulation.batch.step.compiled_step`, checked bit for bit against CasADi's virtual machine)."""

    step = compiled_step(substeps)
    units = x0.shape[1]
    history = np.empty((len(ends) + 1, 6, units))
    history[0] = state = x0
    sample = 1
    for j in range(len(u)):
        state = step(state, np.full(units, u[j]), np.full(units, h[j]), vectors)
        if sample <= len(ends) and ends[sample - 1] == j:
            history[sample] = state
            sample += 1
    return history[:-1]


#: rows of the state: the current and the motor angle
_ROW = {"theta_m": 1, "current": 0}


def _normal_force(theta_a: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """F_n of (9) with the plant's disk pack (the cushion curve and the solid pack; linear when off) per unit:
    k_p d (1 - c + c d / d_c) + k_stop max(0, d - d_solid), d = max(0, beta theta_a - gap)."""
    v = {name: vectors[PLANT_PARAMETERS.index(name)] for name in
         ("beta", "gap", "k_p", "cushion_progression", "cushion_compression", "k_stop", "solid_compression")}
    d = np.maximum(0.0, v["beta"] * theta_a - v["gap"])
    c = v["cushion_progression"]
    return v["k_p"] * d * (1 - c + c * d / v["cushion_compression"]) + v["k_stop"] * np.maximum(
        0.0, d - v["solid_compression"])


@dataclass
class ExperimentModel:
    """The simulated outputs of one record as functions of the log-factors (:func:`scaled_values`)."""

    record: Record
    draft: dict[str, float]
    resolution: float  # rad per encoder count
    substeps: int = 20
    drive: Drive = dataclasses.field(default_factory=Drive)

    def initial_state(self, values: dict[str, float]) -> np.ndarray:
        """At rest at the start angle: no current, the gear train untwisted, the winding at 25 deg C."""
        start = self.record.start_angle
        return np.array([0.0, start, 0.0, start / values["N_g"], 0.0, 25.0])

    def simulate(self, fields: tuple[str, ...], theta: np.ndarray) -> dict[str, np.ndarray]:
        """The predicted channels at ``theta``: the whole experiment from rest at its start (not restarted at
        later rests: the gear train holds a wind-up there that the encoder does not see, 2 N m of plate friction
        over k_a is 70 counts on the reference)."""
        return self.simulate_many(fields, [theta])[0]

    def simulate_many(self, fields: tuple[str, ...], thetas: list[np.ndarray]) -> list[dict[str, np.ndarray]]:
        """The predicted channels at each of ``thetas``, simulated together as the units of one batch (each
        theta a column of the compiled block plant), through the drive's per-sample path (:meth:`Drive.steps`)."""
        values = [scaled_values(self.draft, fields, theta) for theta in thetas]
        vectors = np.column_stack([plant_vector(v, self.record.mu, self.record.sample_time, self.drive)
                                   for v in values])
        x0 = np.column_stack([self.initial_state(v) for v in values])
        u, fractions, ends = self.drive.steps(self.record.voltage)
        h = fractions * self.record.sample_time / self.substeps
        states = _batched_states(x0, u, h, vectors, ends, self.substeps)
        results = []
        channels = self.record.channels()
        for unit in range(len(thetas)):
            result = {"encoder": (states[:, _ROW["theta_m"], unit] - self.record.start_angle) / self.resolution}
            if "current" in channels:
                result["current"] = states[:, _ROW["current"], unit].copy()
            if "force" in channels:
                result["force"] = _normal_force(states[:, 3, unit], vectors[:, unit])
            results.append(result)
        return results

    def sensitivities(self, fields: tuple[str, ...], theta: np.ndarray,
                      step: float = SECANT_STEP) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The predicted channels and their secant derivatives by the log-factors (N x n per channel): central
        differences of +-``step`` in each log-factor (module docstring: why not the step's exact derivative),
        the centre and the 2 n perturbed parameter sets simulated as one batch (:meth:`simulate_many`)."""
        points = [theta]
        for j in range(len(fields)):
            for sign in (1.0, -1.0):
                moved = theta.copy()
                moved[j] += sign * step
                points.append(moved)
        runs = self.simulate_many(fields, points)
        centre = runs[0]
        columns = {channel: [(runs[1 + 2 * j][channel] - runs[2 + 2 * j][channel]) / (2 * step)
                             for j in range(len(fields))] for channel in centre}
        return centre, {c: np.column_stack(v) if v else np.zeros((len(centre[c]), 0)) for c, v in columns.items()}
