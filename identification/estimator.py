"""The estimator of ``seca identify fit``: simulation-error minimization on the full-order model.

minimize over theta  sum_e sum_c sum_k (w_eck (y_eck - yhat_eck(theta)) / sigma_ec)^2

with y the logged channels (encoder counts, optionally current and force) of experiment e, yhat the simulation
of :mod:`.model` (the whole experiment from rest under the logged voltage: an output-error model, no
prediction from measured states), theta the log-factors of the draft's values. SciPy's trust-region reflective
``least_squares`` with the secant Jacobian of :mod:`.model`, theta bounded to a factor :data:`BOUND_FACTOR` of
the draft; w the weights of :meth:`.model.Record.weights`.
Stages: (1) which parameters the experiments can identify, from the Jacobian at the draft with the stated
prior noise levels (:data:`PRIOR_SIGMA`); (2) the fit with those weights; (3) sigma_ec from the residuals and
the fit again; (4) identifiability checked again at the optimum (parameters that fail are held and (3) repeats);
(5) the restarts of :func:`restarted` (the optimization floor). The free-space experiments go first
(:func:`estimate`). The bootstrap (:func:`bootstrap`) refits on the simulated outputs plus residuals resampled
in blocks.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from seca.errors import IdentificationError

from .model import SCANNED_EFFECTS, ExperimentModel, scaled_values
from .uncertainty import IDENTIFIABLE_RELATIVE_SIGMA, covariance, unidentifiable

#: every log-factor stays within ln(1/10) .. ln(10): a value within a factor of 10 of the draft
BOUND_FACTOR = 10.0
#: the noise levels assumed before any residual is seen (stage 1): an encoder count, 10 mA, 10 N
PRIOR_SIGMA = {"encoder": 1.0, "current": 0.01, "force": 10.0}
#: the block length of the residual bootstrap (samples): keeps the residuals' correlation over 50 ms at 1 kHz
BLOCK_SAMPLES = 50
#: the restarts that measure the optimization floor (:func:`restarted`), and their spread in log-factor (2 %:
#: twice the secant step)
RESTARTS = 4
RESTART_SPREAD = 0.02
#: the weighted residual of a sample whose simulation diverged (not finite)
DIVERGED = 1e6
#: the grid of the rig effects' scan (:func:`scanned`), factors of their priors: 0.15 .. 5, 7 points each
SCAN_FACTORS = np.geomspace(0.15, 5.0, 7)
#: the fits started from the scan's lowest costs
SCAN_STARTS = 3
#: the plan's kinds of experiment fitted first, alone (:func:`estimate`)
FIRST_KINDS = ("voltage_pulses", "chirp")
#: fewer residual samples than this per channel leave its noise level at the prior
_MIN_SAMPLES = 10


@dataclass
class Fit:
    """The optimum: log-factors of the free fields, their covariance, the channels' noise levels and residuals."""

    fields: tuple[str, ...]  # the fitted (free) fields
    theta: np.ndarray
    cov: np.ndarray
    sigma: dict[tuple[str, str], float]  # (experiment, channel) -> noise level
    residuals: dict[tuple[str, str], np.ndarray]  # measured - simulated, in the channel's unit
    held: dict[str, float] = field(default_factory=dict)  # field -> relative sigma when it was held
    jacobian: np.ndarray | None = None  # weighted, at the optimum
    evaluations: int = 0
    bootstrap_theta: np.ndarray | None = None  # replicates x fields
    restart_sigma: np.ndarray | None = None  # the spread of the restarts' optima, per field (log-factor)

    @property
    def total_cov(self) -> np.ndarray:
        """The Jacobian's covariance plus the restarts' variances on the diagonal."""
        return self.cov if self.restart_sigma is None else self.cov + np.diag(self.restart_sigma**2)

    @property
    def sigma_theta(self) -> np.ndarray:
        """The reported 1-sigma of each log-factor: the Jacobian's and the restarts' spread in quadrature."""
        jacobian = np.sqrt(np.diag(self.cov))
        return jacobian if self.restart_sigma is None else np.sqrt(jacobian**2 + self.restart_sigma**2)


class Problem:
    """The stacked weighted residuals of every experiment as a function of the free log-factors."""

    def __init__(self, models: list[ExperimentModel], fields: tuple[str, ...],
                 sigma: dict[tuple[str, str], float], targets: dict[tuple[str, str], np.ndarray] | None = None):
        self.models, self.fields, self.sigma = models, fields, sigma
        self.targets = targets or {(m.record.name, c): m.record.measured(c) for m in models
                                   for c in m.record.channels()}
        self.weights = {(m.record.name, c): m.record.weights(c) for m in models for c in m.record.channels()}
        self.evaluations = 0

    def channel_keys(self) -> list[tuple[str, str]]:
        return [(m.record.name, c) for m in self.models for c in m.record.channels()]

    def split(self, theta: np.ndarray) -> dict[tuple[str, str], np.ndarray]:
        """measured - simulated per (experiment, channel), unweighted."""
        result = {}
        for model in self.models:
            predicted = model.simulate(self.fields, theta)
            for channel, values in predicted.items():
                result[(model.record.name, channel)] = self.targets[(model.record.name, channel)] - values
        return result

    def residual(self, theta: np.ndarray) -> np.ndarray:
        """The weighted residuals; a simulation that diverges (not finite) gives :data:`DIVERGED` per sample, so the
        trust region rejects the step."""
        self.evaluations += 1
        split = self.split(theta)
        values = np.concatenate([split[key] * self.weights[key] / self.sigma[key] for key in self.channel_keys()])
        return np.where(np.isfinite(values), values, DIVERGED)

    def costs(self, points: list[np.ndarray]) -> np.ndarray:
        """The cost (sum of squared weighted residuals) at each of ``points``, simulated as one batch per
        experiment (:meth:`.model.ExperimentModel.simulate_many`); a diverged simulation costs infinity."""
        total = np.zeros(len(points))
        for model in self.models:
            for unit, predicted in enumerate(model.simulate_many(self.fields, points)):
                for channel, values in predicted.items():
                    key = (model.record.name, channel)
                    weighted = (self.targets[key] - values) * self.weights[key] / self.sigma[key]
                    total[unit] += np.sum(weighted**2) if np.all(np.isfinite(weighted)) else np.inf
        return total

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        blocks = []
        for model in self.models:
            _, derivatives = model.sensitivities(self.fields, theta)
            for channel in model.record.channels():
                key = (model.record.name, channel)
                blocks.append(-derivatives[channel] * (self.weights[key] / self.sigma[key])[:, None])
        return np.vstack(blocks)


def _solve(problem: Problem, start: np.ndarray) -> np.ndarray:
    if not problem.fields:
        return start
    bound = np.log(BOUND_FACTOR)
    if np.any(problem.residual(np.clip(start, -bound, bound)) == DIVERGED):
        raise IdentificationError("--hardware", "a draft whose simulation of the logged voltages stays finite",
                                  "the full-order plant of the draft diverges on these logs (a value far off, "
                                  "or logs of another actuator)")
    result = least_squares(problem.residual, np.clip(start, -bound, bound), jac=problem.jacobian, method="trf",
                           bounds=(-bound, bound), x_scale=1.0, xtol=1e-8, ftol=1e-10, gtol=1e-10, max_nfev=60)
    return result.x


def scanned(problem: Problem, theta: np.ndarray, count: int = SCAN_STARTS) -> list[np.ndarray]:
    """Starts for the fit of the rig effects: the ``count`` lowest costs on a grid of them (:data:`SCAN_FACTORS`
    of each prior of :data:`.model.SCANNED_EFFECTS`, every combination, the other values at ``theta``),
    evaluated as one batch. From the priors alone the fit of h and the backlash stopped in local minima
    (steps_high with every rig effect: 3-14 counts rms, T_coulomb 7-11 % off; from the truth's h and backlash,
    0.3 counts and 0.05 %)."""
    index = [j for j, f in enumerate(problem.fields) if f in SCANNED_EFFECTS]
    if not index:
        return []
    points = []
    for combination in itertools.product(np.log(SCAN_FACTORS), repeat=len(index)):
        point = theta.copy()
        point[index] = combination
        points.append(point)
    costs = problem.costs(points)
    return [points[k] for k in np.argsort(costs, kind="stable")[:count]]


def _lowest(problem: Problem, optima: list[np.ndarray]) -> np.ndarray:
    costs = [float(np.sum(problem.residual(x) ** 2)) for x in optima]
    return optima[int(np.argmin(costs))]


def noise_levels(residuals: dict[tuple[str, str], np.ndarray], parameters: int,
                 weights: dict[tuple[str, str], np.ndarray]) -> dict[tuple[str, str], float]:
    """s_c^2 = sum w^2 r^2 / (n_c - n_p n_c / n) per (experiment, channel), n_c = sum w^2 the channel's count of
    observations (:meth:`.model.Record.weights`): the degrees of freedom shared by count."""
    counts = {key: float(np.sum(weights[key] ** 2)) for key in residuals}
    total = sum(counts.values())
    levels = {}
    for key, values in residuals.items():
        n = counts[key]
        dof = n - parameters * n / total
        levels[key] = float(np.sqrt(np.sum((weights[key] * values) ** 2) / dof)) \
            if n >= _MIN_SAMPLES and dof > 0 else PRIOR_SIGMA[key[1]]
        levels[key] = max(levels[key], 1e-6 * PRIOR_SIGMA[key[1]])
    return levels


def _restricted(theta: np.ndarray, fields: tuple[str, ...], keep: tuple[str, ...]) -> np.ndarray:
    return np.array([theta[fields.index(f)] for f in keep])


def estimate(models: list[ExperimentModel], fields: tuple[str, ...],
             threshold: float = IDENTIFIABLE_RELATIVE_SIGMA) -> Fit:
    """Stages (1)-(4) of the module's docstring; ``fields`` are the candidates (draft values not 0). Where the
    logs hold both, the free-space pulses and chirp (:data:`FIRST_KINDS`) are fitted first, then the values they
    do not inform (k_p, the gap) alone on every log with theirs held, and the fit of every log starts from there:
    from the draft, the long stick-slip ramps and the force ramp led the fit of all logs at once to a local
    minimum (R_m, k_t, J_m 5-6 % off the truth, residuals 3-60 counts; measured)."""
    first = [m for m in models if m.record.kind in FIRST_KINDS]
    start: dict[str, float] = {}
    if first and len(first) < len(models):
        opening = _estimate(first, fields, threshold, {})
        start = dict(zip(opening.fields, opening.theta, strict=True))
        rest = tuple(f for f in fields if f not in opening.fields)
        if rest:  # the values the opening could not see, alone, with the opening's values held
            moved = scaled_values(models[0].draft, opening.fields, opening.theta)
            shifted = [dataclasses.replace(m, draft=moved) for m in models]
            prior = {(m.record.name, c): PRIOR_SIGMA[c] for m in models for c in m.record.channels()}
            start.update(zip(rest, _solve(Problem(shifted, rest, prior), np.zeros(len(rest))), strict=True))
    return restarted(models, _estimate(models, fields, threshold, start))


def restarted(models: list[ExperimentModel], fit: Fit, count: int = RESTARTS, spread: float = RESTART_SPREAD) -> Fit:
    """The optimization floor: ``count`` fits from the optimum moved by ``spread`` (normal, seeded, in every
    log-factor). The simulated output jumps where the friction switches, so the cost is rough on the scale of the
    secant step and the fit stops in one of many nearby local minima (measured on the reference's free-space
    experiments: at 0.3-0.9 % from a truth whose cost was lower, no Gauss-Newton step of 1/8 to 1 descending). The
    lowest of the optima is the estimate; their spread is added in quadrature to the Jacobian's sigma."""
    if not fit.fields or count < 1:
        return fit
    rng = np.random.default_rng(0)
    problem = Problem(models, fit.fields, fit.sigma)
    optima = [fit.theta] + [_solve(problem, fit.theta + spread * rng.standard_normal(len(fit.fields)))
                            for _ in range(count)]
    costs = [float(np.sum(problem.residual(x) ** 2)) for x in optima]
    best = optima[int(np.argmin(costs))]
    jacobian = problem.jacobian(best)
    return dataclasses.replace(fit, theta=best, cov=covariance(jacobian), residuals=problem.split(best),
                               jacobian=jacobian, restart_sigma=np.std(np.array(optima), axis=0, ddof=1),
                               evaluations=fit.evaluations + problem.evaluations)


def _estimate(models: list[ExperimentModel], fields: tuple[str, ...], threshold: float,
              start: dict[str, float]) -> Fit:
    prior = {(m.record.name, c): PRIOR_SIGMA[c] for m in models for c in m.record.channels()}
    screen = Problem(models, fields, prior)
    at = np.array([start.get(f, 0.0) for f in fields])
    held = unidentifiable(screen.jacobian(at), fields, threshold)
    free = tuple(f for f in fields if f not in held)
    problem = Problem(models, free, prior)
    theta = _solve(problem, np.array([start.get(f, 0.0) for f in free]))
    starts = scanned(problem, theta)
    if starts:
        theta = _lowest(problem, [theta] + [_solve(problem, start) for start in starts])
    evaluations = problem.evaluations
    for _ in range(len(fields) + 1):
        current = Problem(models, free, problem.sigma)
        sigma = noise_levels(current.split(theta), len(free), current.weights)
        problem = Problem(models, free, sigma)
        theta = _solve(problem, theta)
        evaluations += problem.evaluations
        jacobian = problem.jacobian(theta)
        more = unidentifiable(jacobian, free, threshold)
        if not more:
            break
        held.update(more)
        keep = tuple(f for f in free if f not in more)
        theta, free = _restricted(theta, free, keep), keep
    residuals = problem.split(theta)
    return Fit(free, theta, covariance(jacobian), noise_levels(residuals, len(free), problem.weights), residuals,
               held, jacobian, evaluations)


def _block_resample(values: np.ndarray, rng: np.random.Generator, block: int) -> np.ndarray:
    n = len(values)
    if n <= block:
        return values[rng.integers(0, n, n)]
    starts = rng.integers(0, n - block + 1, int(np.ceil(n / block)))
    return np.concatenate([values[s:s + block] for s in starts])[:n]


def bootstrap(models: list[ExperimentModel], fit: Fit, replicates: int, seed: int,
              block: int = BLOCK_SAMPLES) -> np.ndarray:
    """Moving-block residual bootstrap: per replicate, the simulated outputs at the optimum plus each channel's
    residuals resampled in blocks of ``block`` samples, refitted from the optimum with the same weights and the
    same free fields. Returns the replicates' log-factors (replicates x fields); seeded, so deterministic."""
    rng = np.random.default_rng(seed)
    base = Problem(models, fit.fields, fit.sigma)
    simulated = {key: base.targets[key] - fit.residuals[key] for key in base.channel_keys()}
    rows = []
    for _ in range(replicates):
        targets = {key: simulated[key] + _block_resample(fit.residuals[key], rng, block) for key in base.channel_keys()}
        rows.append(_solve(Problem(models, fit.fields, fit.sigma, targets), fit.theta))
    return np.array(rows).reshape(replicates, len(fit.fields))
