"""A fair Table I: every free-space controller tuned by the same procedure under the same constraints.

The procedure (docs/simulation.md, "A fair Table I"), the same for PD, PD+FF, SMC, ASMC and ASMC+DOB:

1. **Search space**: each controller's own gains, as multipliers of the generated defaults in [1/8, 8] (wide
   enough that the bandwidth bound, not this box, limits lambda and K):
   PD and PD+FF lambda (21) and K (24b); SMC also M (23); ASMC also the adaptation rate (all of (30)-(33) scaled
   together); ASMC+DOB also tau_q (47). The gains that follow from them by the default relations of
   ``derivation/gains.py`` are recomputed: sigma ~ M / K and delta ~ sigma (29), the adaptation gains ~ rho K
   (delta_2 ~ 1 / lambda^2 through omega_ref), the DOB attribution gains ~ rho, and the derived constant
   a_q = 1 - exp(-T_s / tau_q) of (47). tau_omega, the speed estimate's filter, is a sensor setting common to all.
2. **Constraints**: the fastest pole of the nominal linear loop is at most the bandwidth bound omega_b (the same
   for all; :func:`bandwidth_bound`), and the peak |u| on the tuning trajectory is at most the voltage budget
   (a fraction of V_max, the same for all). A candidate outside the bandwidth bound is not simulated; one over the
   voltage budget is penalized.
3. **Objective**: the plate-stroke rms error on a *tuning* trajectory (:data:`TUNING_TRAJECTORY` over the
   scenario's), which differs from the evaluation trajectory (the scenario's own).
4. **Search**: in the log multipliers, the defaults and a Halton sample of the box, then SciPy's bounded
   Nelder-Mead from the best point (:func:`tune_controller`), with the same number of evaluations per tuned
   gain (``budget`` per gain: 20 for PD, 50 for ASMC+DOB), so that a controller with more gains gets a search
   as thorough as one with fewer. A candidate outside the bandwidth bound is not simulated. Deterministic: the
   same inputs give the same gains.
5. **Evaluation**: the tuned gains on the scenario's trajectory with its mismatch, and on ``draws`` random
   mismatch draws around it (:func:`mismatch_draw`, seeded), every controller on the same draws.

Importing this module does not import SymPy (the backend generates the controller when a run needs it).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from seca.errors import HardwareError, ScenarioError
from seca.files.inputs import read_input, read_json
from seca.files.terminal import show
from seca.simulation.backends import Backend, hardware_file_bytes
from seca.simulation.baselines import FREE_SPACE_CONTROLLERS
from seca.simulation.experiments import simulate_free_space
from seca.simulation.metrics import free_space_metrics
from seca.simulation.scenario import MAX_SCENARIO_BYTES, load_scenario, move_height

#: the gains each controller tunes (its own), by multiplier name
SEARCH_SPACE: dict[str, tuple[str, ...]] = {
    "pd": ("lambda", "K"),
    "pd_ff": ("lambda", "K"),
    "smc": ("lambda", "K", "M"),
    "asmc": ("lambda", "K", "M", "adaptation"),
    "asmc_dob": ("lambda", "K", "M", "adaptation", "tau_q"),
}
#: every multiplier stays in [1 / MULTIPLIER_RANGE, MULTIPLIER_RANGE] of the default
MULTIPLIER_RANGE = 8.0
#: the tuning trajectory: these keys over the scenario's ``[trajectory]`` (a shorter move over a different
#: stroke, a faster sine); a scenario's ``[tuning.trajectory]`` overrides them
TUNING_TRAJECTORY: dict[str, float] = {
    "duration": 1.0, "move_start": 0.05, "move_time": 0.2, "stroke_fraction": 0.5, "sine_start": 0.4,
    "sine_frequency": 6.0, "sine_amplitude_fraction": 0.1, "sine_fade_in": 0.1,
}
#: the procedure's defaults; a scenario's ``[tuning]`` table overrides them
DEFAULTS: dict[str, float] = {"budget": 10, "voltage_budget_fraction": 0.5, "draws": 8, "seed": 1}
#: the penalty slope of a voltage-budget excess (per unit of relative excess)
VOLTAGE_PENALTY = 10.0
FILE_MARKER = "seca tuned gains"
#: the largest gains file read (seca writes about 4 KiB)
MAX_GAINS_BYTES = 1024 * 1024


def bandwidth_bound(params: object) -> float:
    """omega_b (rad/s), the bound on every controller's fastest nominal closed-loop pole: a quarter of the sample
    rate, 1 / (4 T_s), and a quarter of the plate mode sqrt(k_a / J_a) (A2 keeps the plate out of the loop band).
    The generated defaults' fastest pole, K / J_bar = 4 lambda, is inside it on the example files."""
    p = params
    return float(min(1.0 / (4.0 * p.T_s), math.sqrt(p.k_a / p.J_a) / 4.0))


def fastest_pole(params: object, variant: str) -> float:
    """The fastest pole (rad/s) of the nominal linear loop of ``variant`` on the reduced model (18).

    PD and PD+FF: p u = K (de + lambda e) (+ feedforward) on J_bar ddtheta = p u - q dtheta gives
    J_bar s^2 + (K + q) s + K lambda. The model-based controllers cancel J_bar and q (24): J_bar dz = -K z, with
    poles K / J_bar and lambda; ASMC+DOB adds the Q-filter's 1 / tau_q (47)."""
    p = params
    if variant in ("pd", "pd_ff"):
        return float(np.max(np.abs(np.roots([p.J_m_bar, p.K_z + p.q_damping, p.K_z * p.lambda_z]))))
    poles = [p.lambda_z, p.K_z / p.J_m_bar]
    if variant == "asmc_dob":
        poles.append(1.0 / p.tau_q)
    return float(max(poles))


def tuned_params(base: object, multipliers: dict[str, float]) -> object:
    """``base`` (the generated ``Params``) with the gains scaled by ``multipliers`` and every gain and derived
    constant that depends on them recomputed by the default relations (module docstring, item 1)."""
    m = {name: float(multipliers.get(name, 1.0)) for name in ("lambda", "K", "M", "adaptation", "tau_q")}
    b = base
    lam, K, M = b.lambda_z * m["lambda"], b.K_z * m["K"], b.M_z * m["M"]
    layer = m["M"] / m["K"]  # sigma = M / K, delta = sigma / 10 (29)
    rate = m["adaptation"] * m["K"]  # epsilon, delta_1, delta_0 = rho K / ref^2 (30)-(33)
    speed = 1.0 / m["lambda"] ** 2  # omega_ref = lambda theta_contact / 10 enters delta_2 as 1 / omega_ref^2
    tau_q = b.tau_q * m["tau_q"]
    return dataclasses.replace(
        b, lambda_z=lam, K_z=K, M_z=M, sigma_z=b.sigma_z * layer, delta_z=b.delta_z * layer,
        rho_adapt=b.rho_adapt * m["adaptation"], epsilon_r=b.epsilon_r * rate, delta_1=b.delta_1 * rate,
        delta_2=b.delta_2 * rate * speed, delta_0=b.delta_0 * rate, epsilon_dob=b.epsilon_dob * m["adaptation"],
        delta_1_dob=b.delta_1_dob * m["adaptation"], delta_2_dob=b.delta_2_dob * m["adaptation"] * speed,
        delta_0_dob=b.delta_0_dob * m["adaptation"], tau_q=tau_q, a_q=-math.expm1(-b.T_s / tau_q))


def tuning_scenario(scenario: dict[str, Any]) -> dict[str, Any]:
    """The scenario with the tuning trajectory: :data:`TUNING_TRAJECTORY`, then ``[tuning.trajectory]``."""
    tuning = copy.deepcopy(scenario)
    trajectory = {key: value for key, value in scenario["trajectory"].items() if key != "stroke"}
    trajectory.update(TUNING_TRAJECTORY)
    trajectory.update(scenario.get("tuning", {}).get("trajectory", {}))
    tuning["trajectory"] = trajectory
    return tuning


def settings(scenario: dict[str, Any], source: str = "scenario") -> dict[str, float]:
    """The procedure's settings: :data:`DEFAULTS` with the scenario's ``[tuning]`` values (checked)."""
    values = dict(DEFAULTS)
    for key, value in scenario.get("tuning", {}).items():
        if key == "trajectory":
            continue
        if key not in DEFAULTS:
            raise ScenarioError(f"{source}: tuning.{key}", f"one of {', '.join(sorted(DEFAULTS))}",
                                "not a setting of the tuning procedure")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise ScenarioError(f"{source}: tuning.{key}", "a finite number >= 0", f"got {value!r}")
        values[key] = value
    if not 0.0 < values["voltage_budget_fraction"] <= 1.0:
        raise ScenarioError(f"{source}: tuning.voltage_budget_fraction", "0 < fraction <= 1",
                            f"got {values['voltage_budget_fraction']!r}")
    return values


def _objective(backend: Any, scenario: dict[str, Any], variant: str, names: tuple[str, ...], budget_volts: float,
               omega_b: float, history: list[dict[str, Any]]) -> Any:
    """The function of the log multipliers that the search minimizes (rms mm, penalized), logging each run."""
    trajectory = scenario["trajectory"]
    move_stroke = backend.params.beta * move_height(backend.params, trajectory) / backend.params.N_g

    seen: dict[tuple[float, ...], float] = {}

    def cost(x: np.ndarray) -> float:
        point = tuple(float(v) for v in x)
        if point in seen:
            return seen[point]
        multipliers = {name: float(math.exp(v)) for name, v in zip(names, point, strict=True)}
        params = tuned_params(backend.params, multipliers)
        pole = fastest_pole(params, variant)
        inside = pole <= omega_b
        if not inside and history:  # outside the bandwidth bound: not simulated (the defaults always are)
            seen[point] = 1e3 * (1.0 + pole / omega_b)
            return seen[point]
        metrics = free_space_metrics(simulate_free_space(backend, scenario, variant, params=params), trajectory,
                                     move_stroke)
        excess = max(0.0, metrics["peak_voltage"] / budget_volts - 1.0)
        seen[point] = metrics["rms_mm"] * (1.0 + VOLTAGE_PENALTY * excess) + (0.0 if inside else 1e3)
        history.append({"multipliers": multipliers, "rms_mm": metrics["rms_mm"],
                        "peak_voltage": metrics["peak_voltage"], "fastest_pole": pole, "cost": seen[point],
                        "feasible": excess == 0.0 and inside})
        return seen[point]

    return cost


def tune_controller(backend: Any, scenario: dict[str, Any], variant: str, budget: int, budget_volts: float,
                    omega_b: float) -> dict[str, Any]:
    """Tune one controller over the log multipliers of :data:`SEARCH_SPACE` with ``budget`` evaluations per gain:
    the defaults and a Halton sample of the box (half of them, counting plant runs: a point outside the bandwidth
    bound is skipped), then SciPy's bounded Nelder-Mead from the best point so far (the rest, counting function
    calls). The best feasible run found is the result."""

    names = SEARCH_SPACE[variant]
    history: list[dict[str, Any]] = []
    cost = _objective(backend, scenario, variant, names, budget_volts, omega_b, history)
    n, bound = len(names), math.log(MULTIPLIER_RANGE)
    total = int(budget * n)
    values = {(0.0,) * n: cost(np.zeros(n))}
    sampler = qmc.Halton(n, scramble=False)
    sampler.fast_forward(1)  # the first Halton point is the box's corner
    for _ in range(50 * total):
        if len(history) >= total // 2:
            break
        point = tuple(float(v) for v in -bound + 2 * bound * sampler.random(1)[0])
        values[point] = cost(np.array(point))
    start = np.array(min(values, key=values.get))
    remaining = total - len(history)
    if remaining > n:
        steps = np.where(start > 0.0, -0.5, 0.5)  # x 1.65 steps from the start, into the box
        simplex = np.vstack([start, start + np.diag(steps)])
        minimize(cost, start, method="Nelder-Mead", bounds=[(-bound, bound)] * n,
                 options={"maxfev": remaining, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-7})
    default = history[0]
    feasible = [entry for entry in history if entry["feasible"]]
    best = min(feasible or [default], key=lambda entry: entry["rms_mm"])
    params = tuned_params(backend.params, best["multipliers"])
    # within_bounds False: no candidate, the defaults included, met both bounds; the defaults are kept
    return {"multipliers": best["multipliers"], "gains": gain_values(params), "tuning_rms_mm": best["rms_mm"],
            "tuning_peak_voltage": best["peak_voltage"], "fastest_pole": best["fastest_pole"],
            "default_tuning_rms_mm": default["rms_mm"], "runs": len(history), "within_bounds": bool(feasible)}


#: the Params fields :func:`tuned_params` changes, as written to the gains file
TUNED_FIELDS = ("lambda_z", "K_z", "M_z", "sigma_z", "delta_z", "rho_adapt", "epsilon_r", "delta_1", "delta_2",
                "delta_0", "epsilon_dob", "delta_1_dob", "delta_2_dob", "delta_0_dob", "tau_q", "a_q")


def gain_values(params: object) -> dict[str, float]:
    return {name: float(getattr(params, name)) for name in TUNED_FIELDS}


def tune(backend: Any, scenario: dict[str, Any], controllers: tuple[str, ...] = FREE_SPACE_CONTROLLERS,
         source: str = "scenario") -> dict[str, Any]:
    """Tune every controller of ``controllers`` by the procedure of this module; the document of the gains file."""
    values = settings(scenario, source)
    tuning = tuning_scenario(scenario)
    move_height(backend.params, tuning["trajectory"], f"{source}: tuning")  # refuses a move into contact
    omega_b = bandwidth_bound(backend.params)
    budget_volts = values["voltage_budget_fraction"] * backend.params.V_max
    results = {variant: tune_controller(backend, tuning, variant, int(values["budget"]), budget_volts, omega_b)
               for variant in controllers}
    return {"procedure": {"objective": "plate stroke rms error on the tuning trajectory",
                          "bandwidth_bound_rad_s": omega_b, "voltage_budget_V": budget_volts,
                          "evaluations_per_gain": int(values["budget"]), "multiplier_range": MULTIPLIER_RANGE,
                          "tuning_trajectory": tuning["trajectory"]},
            "controllers": results}


def mismatch_draw(scenario: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """A random draw around the scenario's mismatch: each factor times exp(N(0, 0.15)) (about +-15 %), the
    hysteresis uniform in [0, 0.3], the disturbance torque times U(0.5, 1.5). Other scenario tables are kept."""
    drawn = copy.deepcopy(scenario)
    mismatch = drawn.setdefault("mismatch", {})
    for key in ("coulomb_factor", "J_m_factor", "R_m_factor", "viscous_factor"):
        mismatch[key] = float(mismatch.get(key, 1.0) * math.exp(rng.normal(0.0, 0.15)))
    if "static_factor" in mismatch:
        mismatch["static_factor"] = float(max(1.0, mismatch["static_factor"] * math.exp(rng.normal(0.0, 0.1))))
    mismatch["hysteresis"] = float(rng.uniform(0.0, 0.3))
    disturbance = drawn.setdefault("disturbance", {})
    disturbance["torque"] = float(disturbance.get("torque", 0.0) * rng.uniform(0.5, 1.5))
    return drawn


def evaluate(backend: Any, scenario: dict[str, Any], gains: dict[str, dict[str, float]] | None,
             controllers: tuple[str, ...] = FREE_SPACE_CONTROLLERS, draws: int = 8,
             seed: int = 1) -> dict[str, Any]:
    """Table I on the scenario's trajectory: the scenario as written (draw 0) and ``draws`` mismatch draws.
    ``gains`` (field -> value per controller, from :func:`tune`) or None for the generated defaults."""
    rng = np.random.default_rng(seed)
    scenarios = [scenario] + [mismatch_draw(scenario, rng) for _ in range(draws)]
    trajectory = scenario["trajectory"]
    p = backend.params
    move_stroke = p.beta * move_height(p, trajectory) / p.N_g
    rows: dict[str, list[dict[str, Any]]] = {variant: [] for variant in controllers}
    for drawn in scenarios:
        for variant in controllers:
            params = None if gains is None else dataclasses.replace(p, **gains[variant])
            run = simulate_free_space(backend, drawn, variant, params=params)
            rows[variant].append(free_space_metrics(run, trajectory, move_stroke))
    orderings = [" > ".join(sorted(controllers, key=lambda v, i=i: -rows[v][i]["rms_mm"]))
                 for i in range(len(scenarios))]
    summary = {variant: _spread(entries) for variant, entries in rows.items()}
    counts = {ordering: orderings.count(ordering) for ordering in sorted(set(orderings))}
    return {"nominal": {variant: entries[0] for variant, entries in rows.items()}, "draws": draws, "seed": seed,
            "spread": summary, "orderings_rms": counts, "ordering_nominal": orderings[0],
            "rank_rms": {variant: _ranks(rows, variant, len(scenarios)) for variant in controllers}}


def _spread(entries: list[dict[str, Any]]) -> dict[str, float]:
    rms = np.array([entry["rms_mm"] for entry in entries])
    peaks = np.array([entry["peak_voltage"] for entry in entries])
    return {"rms_mm_mean": float(rms.mean()), "rms_mm_min": float(rms.min()), "rms_mm_max": float(rms.max()),
            "max_mm_max": float(max(entry["max_mm"] for entry in entries)), "peak_voltage_max": float(peaks.max())}


def _ranks(rows: dict[str, list[dict[str, Any]]], variant: str, count: int) -> list[int]:
    """The rank (1 = smallest rms) of ``variant`` on each draw."""
    return [1 + sum(rows[other][i]["rms_mm"] < rows[variant][i]["rms_mm"] for other in rows) for i in range(count)]


# --- the gains file ------------------------------------------------------------------------------------------------

def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_key(hardware: Path, scenario_path: Path, controllers: tuple[str, ...]) -> dict[str, Any]:
    """What a cached gains file must match to be reused: hardware and scenario bytes, the controllers."""
    return {"hardware_sha256": _digest(hardware_file_bytes(Path(hardware))),
            "scenario_sha256": _digest(read_input(scenario_path, MAX_SCENARIO_BYTES, lambda rule, detail: ScenarioError(
                show(scenario_path), rule, detail), "the scenario file")), "controllers": list(controllers),
            "procedure_sha256": _digest(Path(__file__).read_bytes())}


def read_gains_file(path: Path, key: dict[str, Any]) -> dict[str, Any] | None:
    """The cached document of ``path`` if it is a gains file of the same inputs; None if there is none or it is
    stale. A file that is not a seca gains file is refused (it is not overwritten)."""
    if not os.path.lexists(path):
        return None
    rule = f"a {FILE_MARKER} file (JSON) written by seca simulate tune, or a path that does not exist"

    def refuse(broken: str, detail: str) -> HardwareError:
        return HardwareError(f"--gains {show(path)}", f"{broken}: {rule}", f"refusing to overwrite it ({detail})")

    document = read_json(path, MAX_GAINS_BYTES, refuse, "the gains file")
    if not isinstance(document, dict) or document.get("format") != FILE_MARKER:
        raise refuse("format", "no format marker")
    return document if document.get("key") == key else None


def write_gains_file(path: Path, document: dict[str, Any]) -> None:
    """Write the gains file atomically (a temporary file in the same folder, then a rename): never half-written."""
    path = Path(path)
    text = json.dumps(document, indent=2, sort_keys=True) + "\n"
    handle, temporary = tempfile.mkstemp(prefix=".seca-gains-", dir=path.parent if str(path.parent) else ".")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def tune_command(hardware: Path, scenario_path: Path, gains_path: Path, retune: bool = False,
                 controllers: tuple[str, ...] = FREE_SPACE_CONTROLLERS) -> tuple[dict[str, Any], dict]:
    """`seca simulate tune`: tune (or reuse the gains file), then evaluate tuned and default gains on the
    scenario's trajectory over its mismatch draws. Returns the document and the tuned runs of draw 0."""

    scenario = load_scenario(scenario_path, "free_space")
    values = settings(scenario, scenario_path.name)
    key = file_key(hardware, scenario_path, controllers)
    cached = read_gains_file(gains_path, key)  # refuses a file that is not a gains file, before any run
    cached = None if retune else cached
    backend = Backend(hardware, "numpy")
    p = backend.params
    move_height(p, scenario["trajectory"], scenario_path.name)
    if cached is None:
        tuned = tune(backend, scenario, controllers, scenario_path.name)
        cached = {"format": FILE_MARKER, "key": key, "hardware": Path(hardware).name,
                  "scenario": Path(scenario_path).name, **tuned}
        write_gains_file(gains_path, cached)
    gains = {variant: row["gains"] for variant, row in cached["controllers"].items()}
    draws, seed = int(values["draws"]), int(values["seed"])
    document = {"hardware": str(hardware), "scenario": str(scenario_path), "gains_file": str(gains_path),
                "V_max": float(p.V_max),
                "procedure": cached["procedure"], "tuned": cached["controllers"],
                "evaluation_tuned": evaluate(backend, scenario, gains, controllers, draws, seed),
                "evaluation_default": evaluate(backend, scenario, None, controllers, draws, seed)}
    runs = {variant: simulate_free_space(backend, scenario, variant, params=dataclasses.replace(p, **gains[variant]))
            for variant in controllers}
    return document, runs
