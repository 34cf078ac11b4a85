"""The safety layer (issue 14, item 1; docs/controller.md, "Safety layer"): limits derived from the hardware
file, plausibility of the encoder, a safe state reached actively, latched until cleared, and the status a step
reports. Checked on the generated code (C double and float = NumPy, step by step) and in the simulator with
injected faults (the scenario's ``[fault]`` table) on the engagement scenario.

Stated limits (README, docs/controller.md), each asserted below:

- Frozen encoder or stuck motor during ENGAGE: the safe state (-v_open) within SAFE_WITHIN seconds of the fault;
  the normal force never exceeds the largest target force by more than FORCE_MARGIN of it.
- NaN or spike bursts longer than fault_hold_samples: the safe state after fault_hold_samples + 1 samples; a burst
  that ends resumes control; the same force bound.
- Lost counts: the same force bound (the position error they cause is a control error, not a detected fault).
- A broken reference (NaN every second sample, far beyond the stroke in between): the force stays within
  FORCE_MARGIN of the force limit, Phi(mu) (theta_md_max - theta_m_contact), the force at the reference limit.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import support
from seca.errors import ScenarioError
from seca.simulation.baselines import VARIANTS
from seca.simulation.experiments import simulate_engagement, simulate_free_space
from seca.simulation.faults import fault_injection
from seca.simulation.scenario import load_scenario

HARDWARE = "seca_reference.toml"
SCENARIO = support.paths.REPO_ROOT / "examples" / "scenarios" / "engagement.toml"
OK, HOLDING, OPEN, REACQUIRED = 0, 1, 2, 3
HEALTH_OK, HEALTH_DEGRADED, HEALTH_FAULT = 0, 1, 2
REASON_NONE, REASON_MEASUREMENT, REASON_REFERENCE, REASON_JUMP, REASON_STATE, REASON_STROKE, REASON_FROZEN = range(7)
#: the stated limits (module docstring)
SAFE_WITHIN = 0.025  # s
FORCE_MARGIN = 0.05  # of the largest target force
FAULT_AT = 3.0  # s, inside ENGAGE (from 2.5 s), the force target rising and falling
COUNTS = ("fault_hold_samples", "reacquire_samples", "frozen_samples", "open_samples")


@pytest.fixture(scope="module")
def module(generated):
    return support.load_module(generated(HARDWARE) / "numpy" / "seca_controller.py")


class StepStatus(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("health", ctypes.c_int), ("reason", ctypes.c_int)]


class CSafety(support.CController):
    """The strict-flag C controller with seca_ctrl_step_status and seca_ctrl_clear_fault."""

    def __init__(self, folder: Path, precision: str) -> None:
        super().__init__(folder, precision)
        self.lib.seca_ctrl_step_status.restype = self.real
        self.lib.seca_ctrl_step_status.argtypes = [ctypes.c_void_p, ctypes.c_void_p, *[self.real] * 4,
                                                   ctypes.POINTER(StepStatus)]
        self.lib.seca_ctrl_clear_fault.argtypes = [ctypes.c_void_p]
        for name in ("seca_ctrl_health", "seca_ctrl_reason", "seca_ctrl_status"):
            getattr(self.lib, name).restype = ctypes.c_int
            getattr(self.lib, name).argtypes = [ctypes.c_void_p]
        self.out = StepStatus()

    def step(self, *row: float) -> float:
        return float(self.lib.seca_ctrl_step_status(ctypes.byref(self.state), ctypes.addressof(self.params), *row,
                                                    ctypes.byref(self.out)))

    def clear_fault(self) -> None:
        self.lib.seca_ctrl_clear_fault(ctypes.byref(self.state))

    def getters(self) -> tuple[int, int, int]:
        return tuple(int(getattr(self.lib, f"seca_ctrl_{n}")(ctypes.byref(self.state)))
                     for n in ("status", "health", "reason"))

    def reported(self) -> tuple[int, int, int]:
        """(status, health, reason) of the last step from the out-parameter, checked against the three getters."""
        assert self.getters() == (self.out.status, self.out.health, self.out.reason)
        return self.getters()


def frozen_rows(params: object, rest: int, frozen: int) -> list[tuple[float, ...]]:
    """At rest in contact, then the reference moves on (a slow closing ramp) while the angle stays put."""
    start = 1.1 * params.theta_m_contact
    speed = 0.1 * params.omega_ref_max
    rows = [(start, start, 0.0, 0.0)] * rest
    rows += [(start, start + speed * params.T_s * k, speed, 0.0) for k in range(1, frozen + 1)]
    return rows


# --- the constants and the header ------------------------------------------------------------------------------

def test_counts_are_integers_and_the_version_macros_name_the_build(generated, module) -> None:
    folder = generated(HARDWARE)
    header = (folder / "c" / "seca_controller.h").read_text()
    for name in COUNTS:
        assert re.search(rf"^\s*unsigned int {name};", header, re.M), name
        assert isinstance(getattr(module.DEFAULT_PARAMS, name), int), name
    manifest = json.loads((folder / "manifest.json").read_text())
    assert f'#define SECA_HARDWARE_SHA256 "{manifest["hardware"]["sha256"]}"' in header
    assert f'#define SECA_VERSION "{manifest["generator_version"]}"' in header


def test_zero_volts_is_not_the_safe_state_on_the_reference_hardware(module) -> None:
    """Near self-locking, static friction holds the wedge closed at 0 V: the residual force is more than a tenth of
    the force limit, so the safe state drives the plate open (v_open, open_samples long enough for the stroke)."""
    p = module.DEFAULT_PARAMS
    force_limit = float(module.normal_force_gain(p.mu_min)) * (p.theta_md_max - p.theta_m_contact)
    assert p.force_open_residual > 0.1 * force_limit
    assert 0 < p.v_open <= p.V_max and p.p_gain * p.v_open > 2 * p.phi1_max
    no_load_at_v_open = p.v_open * p.p_gain / p.phi2_0
    assert p.open_samples * p.T_s >= p.theta_m_max / no_load_at_v_open


def stall_band(p, values: dict[str, float], load_fraction: float, winding: float) -> tuple[float, float]:
    """The voltages between which the plant's motor at rest stays at rest under a gear load: bisection on the
    plant's own right-hand side (seca.simulation.plant, CasADi: another route than the derivation's band), the
    current settled at u / R(T_w) (di/dt = 0 at rest), the load T_a / N_g = load_fraction of the stall torque."""
    from seca.simulation.plant import PlantParameters, rate_function

    parameters = PlantParameters(values)
    resistance = values["R_m"] * (1 + values["alpha_cu"] * (winding - values["T_ref"]))
    load = load_fraction * p.k_t * p.V_max / p.R_m
    theta_m = p.N_g * load * p.N_g / values["k_a"]  # T_a = k_a (theta_m / N_g - theta_a), theta_a = 0
    rate = rate_function()

    def acceleration(u: float) -> float:
        state = np.array([u / resistance, theta_m, 0.0, 0.0, 0.0, winding])
        return float(rate(state, u, p.T_s / 20, parameters.vector())[2])

    held = resistance * load / values["k_t"]
    assert acceleration(held) == 0.0  # the balanced motor sticks

    def edge(direction: float) -> float:
        inside, outside = held, held + direction * p.V_max
        assert acceleration(outside) != 0.0
        for _ in range(60):
            middle = (inside + outside) / 2
            inside, outside = (middle, outside) if acceleration(middle) == 0.0 else (inside, middle)
        return inside

    return edge(-1.0), edge(1.0)


@pytest.mark.parametrize("winding", [25.0, 110.0])
def test_the_band_at_rest_covers_a_stall_under_the_gear_load(module, winding) -> None:
    """A healthy motor at rest under a load stays at rest anywhere in the plant's stall band (gear efficiencies
    0.9 / 0.8 in the plant, as in the hardware file; a winding at 25 and 110 deg C, R_m +33 %): the frozen rule's
    threshold from an anchor at either edge, v_frozen + hold_band_fraction (|u_anchor| + v_frozen), reaches past
    the other edge, at every load up to 90 % of the stall torque; the old threshold v_frozen alone does not (the
    false latch under load: the check can fail)."""
    from seca.simulation.scenario import plant_parameters

    p = module.DEFAULT_PARAMS
    assert (p.eta_forward, p.eta_back) == (0.9, 0.8)
    effects = {"gear_efficiency_forward": 0.9, "gear_efficiency_back": 0.8, "copper_coefficient": 0.0039}
    values = plant_parameters(p, {}, mu=p.mu_0, effects=effects).values
    old_rule_missed = False
    for load_fraction in (0.0, 0.25, 0.5, 0.9):
        low, high = stall_band(p, values, load_fraction, winding)
        for anchor in (low, high):
            threshold = p.v_frozen + p.hold_band_fraction * (abs(anchor) + p.v_frozen)
            assert high - low < threshold, (load_fraction, low, high, threshold)
        old_rule_missed |= high - low > p.v_frozen
    assert old_rule_missed


# --- the generated step ------------------------------------------------------------------------------------------

def run_numpy(module, rows: list[tuple[float, ...]]) -> tuple[list[float], list[tuple[int, int, int]]]:
    ctrl = module.Controller()
    ctrl.set_mode(2)
    outputs, reports = [], []
    for row in rows:
        outputs.append(float(ctrl.step(*row)))
        reports.append((int(ctrl.status), int(ctrl.health), int(ctrl.reason)))
    return outputs, reports


@pytest.mark.parametrize("precision", ["double", "float"])
def test_a_frozen_encoder_latches_the_safe_state_in_c_and_numpy(generated, module, precision) -> None:
    """The angle stops changing while the voltage climbs: FROZEN after frozen_samples samples of a held voltage
    v_frozen away from the one chosen at rest; the safe state is -v_open for open_samples samples, then 0 V,
    whatever the input (good samples included), until seca_ctrl_clear_fault. C and NumPy report the same."""
    p = module.DEFAULT_PARAMS
    rows = frozen_rows(p, 200, 400) + [(1.1 * p.theta_m_contact,) * 2 + (0.0, 0.0)] * (p.open_samples + 10)
    outputs, reports = run_numpy(module, rows)
    tripped = next(k for k, report in enumerate(reports) if report[0] == OPEN)
    assert reports[tripped] == (OPEN, HEALTH_FAULT, REASON_FROZEN)
    assert all(r == (OK, HEALTH_OK, REASON_NONE) for r in reports[:200])
    assert 200 < tripped < 200 + 100  # within 0.1 s of the reference moving off
    assert outputs[tripped:tripped + p.open_samples] == [-p.v_open] * p.open_samples
    assert set(outputs[tripped + p.open_samples:]) == {0.0}
    assert set(reports[tripped:]) == {(OPEN, HEALTH_FAULT, REASON_FROZEN)}  # latched: good samples change nothing

    c_ctrl = CSafety(generated(HARDWARE, precision), precision)
    c_ctrl.set_mode(2)
    for k, row in enumerate(rows):
        u = c_ctrl.step(*row)
        assert c_ctrl.reported() == reports[k], k
        if precision == "double":
            assert u == pytest.approx(outputs[k], rel=1e-12, abs=1e-12 * p.V_max), k
        elif k >= tripped:
            assert u == pytest.approx(outputs[k], rel=1e-6)
    c_ctrl.clear_fault()
    assert c_ctrl.getters() == (OK, HEALTH_OK, REASON_NONE)
    u = c_ctrl.step(*rows[0])
    assert c_ctrl.reported() == (OK, HEALTH_OK, REASON_NONE) and abs(u) < p.V_max


def test_the_frozen_rule_does_not_trip_when_the_angle_follows(module) -> None:
    """The same reference with an angle that follows it (counts changing) never trips: the check above can fail."""
    p = module.DEFAULT_PARAMS
    rows = [(theta_md, theta_md, speed, acc) for _, theta_md, speed, acc in frozen_rows(p, 200, 400)]
    _, reports = run_numpy(module, rows)
    assert all(report[1] != HEALTH_FAULT for report in reports)


def test_clear_fault_in_numpy_restarts_from_the_next_angle(module) -> None:
    p = module.DEFAULT_PARAMS
    ctrl = module.Controller()
    for row in frozen_rows(p, 50, 300):
        ctrl.step(*row)
    assert int(ctrl.health) == HEALTH_FAULT and int(ctrl.reason) == REASON_FROZEN
    estimates = float(ctrl.state.r_hat), float(ctrl.state.phi1_hat)
    ctrl.clear_fault()
    ctrl.step(0.5 * p.theta_m_contact, 0.5 * p.theta_m_contact, 0.0, 0.0)  # re-homed: a different angle
    assert (int(ctrl.status), int(ctrl.health)) == (OK, HEALTH_OK)
    assert float(ctrl.state.theta_prev) == 0.5 * p.theta_m_contact
    assert (float(ctrl.state.r_hat), float(ctrl.state.phi1_hat)) == pytest.approx(estimates, rel=1e-6)


def test_limits_report_degraded_with_their_reason(module) -> None:
    """A reference beyond its limits is limited (DEGRADED, REFERENCE); at a stroke limit the voltage towards it is
    cut (DEGRADED, STROKE); a NaN reference is rejected (HOLDING, REFERENCE)."""
    p = module.DEFAULT_PARAMS
    ctrl = module.Controller()
    mid = 0.5 * p.theta_m_contact
    for _ in range(20):
        ctrl.step(mid, mid, 0.0, 0.0)
    assert (int(ctrl.health), int(ctrl.reason)) == (HEALTH_OK, REASON_NONE)
    ctrl.step(mid, mid, 2 * p.omega_ref_max, 0.0)
    assert (int(ctrl.status), int(ctrl.health), int(ctrl.reason)) == (OK, HEALTH_DEGRADED, REASON_REFERENCE)
    ctrl.step(mid, math.nan, 0.0, 0.0)
    assert (int(ctrl.status), int(ctrl.health), int(ctrl.reason)) == (HOLDING, HEALTH_DEGRADED, REASON_REFERENCE)
    top = module.Controller()
    beyond = p.theta_m_max + p.encoder_resolution
    for _ in range(5):
        u = float(top.step(beyond, beyond + 1.0, p.omega_ref_max, 0.0))  # asks to close further
    assert u <= 0.0 and (int(top.health), int(top.reason)) == (HEALTH_DEGRADED, REASON_STROKE)


def test_the_voltage_rate_is_limited(module) -> None:
    p = module.DEFAULT_PARAMS
    ctrl = module.Controller()
    mid = 0.5 * p.theta_m_contact
    outputs = []
    for k in range(10):  # a reference step at k = 6 (fewer samples after it than the frozen rule needs)
        outputs.append(float(ctrl.step(mid, mid + 0.2 * p.theta_m_contact * (k >= 6), 0.0, 0.0)))
        assert int(ctrl.health) != HEALTH_FAULT
    assert max(outputs) == p.V_max  # the step asks for full voltage ...
    steps = [abs(b - a) for a, b in zip([0.0, *outputs], outputs, strict=False)]
    assert max(steps) == pytest.approx(p.du_max, rel=1e-12)  # ... reached at du_max per sample


# --- the scenario's [fault] table ---------------------------------------------------------------------------------

@pytest.mark.parametrize(("table", "field"), [
    ({"kind": "melted"}, "fault.kind"), ({"kind": "nan_burst", "start": -1.0}, "fault.start"),
    ({"kind": "nan_burst", "start": math.nan}, "fault.start"), ({"kind": "nan_burst", "when": 1.0}, "fault.when"),
    ({"kind": "lost_counts", "counts": "ten"}, "fault.counts"),
])
def test_a_bad_fault_table_is_refused_naming_the_field(table, field) -> None:
    with pytest.raises(ScenarioError) as caught:
        fault_injection(table, "engagement.toml")
    assert field in str(caught.value) and "\n" not in str(caught.value)


# --- injected faults in the simulator -------------------------------------------------------------------------------

class Recorder:
    """A controller that records (status, health, reason) after every step."""

    def __init__(self, controller: object) -> None:
        self._controller = controller
        self.reports: list[tuple[int, int, int]] = []

    def __getattr__(self, name: str) -> object:
        return getattr(self._controller, name)

    def step(self, *row: float) -> float:
        u = self._controller.step(*row)
        c = self._controller
        self.reports.append((int(c.status), int(c.health), int(c.reason)))
        return u


class Backend:
    """The generated NumPy module as a simulation backend, with its parameters replaceable (the unprotected
    comparison run) and the controllers it hands out recorded."""

    kind = "numpy"

    def __init__(self, module: object, **changes: object) -> None:
        self.module = module
        self.params = dataclasses.replace(module.DEFAULT_PARAMS, **changes)
        self.recorder: Recorder | None = None

    def controller(self, variant: str = "asmc_dob") -> Recorder:
        self.recorder = Recorder(self.module.Controller(params=self.params, variant=variant))
        return self.recorder


@dataclasses.dataclass
class Outcome:
    time: np.ndarray
    force: np.ndarray
    target: np.ndarray
    voltage: np.ndarray
    reports: list[tuple[int, int, int]]
    params: object
    start: float  # s, when the fault starts

    @property
    def after(self) -> np.ndarray:
        return self.time >= self.start

    def force_excess(self) -> float:
        """The largest normal force from the fault on, above the largest target force, as a fraction of it."""
        return float((self.force[self.after].max() - self.target.max()) / self.target.max())

    def safe_after(self) -> float | None:
        """Seconds from the fault to the first sample of the safe state (None: never)."""
        hits = np.flatnonzero(self.after & (self.voltage == -self.params.v_open))
        return None if len(hits) == 0 else float(self.time[hits[0]] - self.start)


def engage_with(module: object, fault: dict | None, start: float = FAULT_AT, duration: float = 4.0,
                model_plant: bool = False, **changes: object) -> Outcome:
    """The engagement scenario with ``fault`` injected; ``model_plant`` drops its [plant] effects (the plant then
    has the controller's model structure: linear disk pack, no backlash, ...)."""
    backend = Backend(module, **changes)
    scenario = load_scenario(SCENARIO)
    if model_plant:
        scenario.pop("plant", None)
    scenario["trajectory"]["duration"] = duration
    if fault is not None:
        scenario["fault"] = {"start": start, **fault}
    p = backend.params
    mu = p.mu_min + 0.52 * (p.mu_max - p.mu_min)  # the scenario's middle true mu
    run = simulate_engagement(backend, scenario, mu)
    return Outcome(run.time, run.normal_force, run.force_desired, run.voltage, backend.recorder.reports, p, start)


@pytest.mark.parametrize("start", [2.55, 3.0])
def test_a_frozen_encoder_in_engage_reaches_the_safe_state_and_bounds_the_force(module, start) -> None:
    """Frozen at 2.55 s (the force rising) and 3.0 s: the safe state within SAFE_WITHIN, the force within
    FORCE_MARGIN of the largest target, 0 N at the end (the plate driven open)."""
    outcome = engage_with(module, {"kind": "frozen_encoder"}, start)
    safe = outcome.safe_after()
    assert safe is not None and safe <= SAFE_WITHIN
    assert outcome.force_excess() <= FORCE_MARGIN
    assert outcome.force[-1] == 0.0
    assert outcome.reports[-1] == (OPEN, HEALTH_FAULT, REASON_FROZEN)
    print(f"frozen at {start} s: safe after {1e3 * safe:.0f} ms, peak force {outcome.force[outcome.after].max():.0f}"
          f" N against a largest target of {outcome.target.max():.0f} N")


def test_without_the_frozen_rule_the_force_runs_away(module) -> None:
    """The same fault with the frozen rule disabled (frozen_samples = 65535): the force passes twice the largest
    target, so the bound of the test above can fail (the issue measured 9.4 kN against 2.1 kN before the layer)."""
    outcome = engage_with(module, {"kind": "frozen_encoder"}, 2.55, frozen_samples=0xFFFF)
    assert outcome.safe_after() is None
    assert outcome.force_excess() > 1.0
    print(f"unprotected: peak force {outcome.force[outcome.after].max():.0f} N")


@pytest.mark.parametrize(("fault", "latched"), [
    ({"kind": "stuck_motor"}, True),
    ({"kind": "nan_burst", "duration": 0.3}, False),
    ({"kind": "spike_burst", "duration": 0.3, "magnitude": 5.0}, False),
])
def test_faults_that_reach_the_safe_state(module, fault, latched) -> None:
    """A stuck motor latches (FROZEN) within SAFE_WITHIN; a NaN or spike burst reaches the safe state after
    fault_hold_samples + 1 samples and control resumes after it. The force bound holds throughout."""
    outcome = engage_with(module, fault)
    p = outcome.params
    hold_time = (p.fault_hold_samples + 1) * p.T_s
    safe = outcome.safe_after()
    assert safe is not None and safe <= (SAFE_WITHIN if latched else hold_time + 1e-9)
    assert outcome.force_excess() <= FORCE_MARGIN
    final = outcome.reports[-1]
    assert final == (OPEN, HEALTH_FAULT, REASON_FROZEN) if latched else final[1] != HEALTH_FAULT


@pytest.mark.parametrize("counts", [200, -3000])
def test_lost_counts_keep_the_force_bound(module, counts) -> None:
    """200 counts lost (the controller sees the plate short of where it is) or 3000 gained (a jump: rejected,
    HOLDING, until the jump rule's window admits it): the force stays within the bound; no safe state is needed."""
    outcome = engage_with(module, {"kind": "lost_counts", "counts": counts})
    assert outcome.force_excess() <= FORCE_MARGIN
    if counts < 0:
        assert (HOLDING, HEALTH_DEGRADED, REASON_JUMP) in outcome.reports


def test_a_broken_reference_stays_below_the_force_limit(module) -> None:
    """NaN every second sample, 50 rad beyond the reference in between: the reference is limited to theta_md_max,
    so the force stays within FORCE_MARGIN of the static force at that stroke, Phi(mu) (theta_md_max -
    theta_m_contact) (the plant's dynamic overshoot over it is about 1 %)."""
    fault = {"kind": "broken_reference", "duration": 0.5, "magnitude": 50.0}
    outcome = engage_with(module, fault, model_plant=True)
    p = outcome.params
    mu = p.mu_min + 0.52 * (p.mu_max - p.mu_min)
    limit = float(module.normal_force_gain(mu)) * (p.theta_md_max - p.theta_m_contact)
    assert outcome.force.max() <= (1 + FORCE_MARGIN) * limit
    assert (OK, HEALTH_DEGRADED, REASON_REFERENCE) in outcome.reports
    # with the scenario's plant effects the progressive disk pack (cushion curve) is stiffer than the linear k_p
    # the stroke limit is derived from: measured 8.71 kN against the 7.28 kN model limit (+20 %), a known limit of
    # the stroke-based force limit (docs/controller.md); bounded here so that a worse one is caught
    effects = engage_with(module, fault)
    assert effects.force.max() <= 1.25 * limit
    print(f"broken reference: peak {outcome.force.max():.0f} N (model plant), {effects.force.max():.0f} N (plant "
          f"effects), force limit {limit:.0f} N")


@pytest.mark.slow
def test_no_fault_is_raised_in_the_fault_free_scenarios(module) -> None:
    """The whole engagement scenario at its three true mu, and the free-space scenario's four variants: never
    FAULT (no false trip of the frozen rule or the limits)."""
    backend = Backend(module)
    scenario = load_scenario(SCENARIO)
    p = backend.params
    for fraction in scenario["truth"]["mu_fraction"]:
        simulate_engagement(backend, scenario, p.mu_min + fraction * (p.mu_max - p.mu_min))
        assert all(report[1] != HEALTH_FAULT for report in backend.recorder.reports), fraction
    free = load_scenario(SCENARIO.parent / "free_space.toml")
    for variant in VARIANTS:
        simulate_free_space(backend, free, variant)
        assert all(report[1] != HEALTH_FAULT for report in backend.recorder.reports), variant
