"""The full-order plant and `seca simulate`: integration accuracy, closed-form cases, backends, Table I."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import support
from seca.derivation.defaults import load_hardware
from seca.errors import ScenarioError
from seca.simulation.backends import Backend
from seca.simulation.experiments import engagement, free_space, simulate_engagement
from seca.simulation.loop import Run, closed_loop, ended_in_safe_state
from seca.simulation.metrics import IDENTIFIABLE_BAND_FRACTION, SETTLING_BAND, engagement_metrics, settling_time
from seca.simulation.plant import Plant, PlantParameters
from seca.simulation.references import free_space_reference, minimum_jerk
from seca.simulation.scenario import (
    force_limit,
    force_target,
    load_scenario,
    move_height,
    plant_parameters,
    true_friction_coefficients,
)
from seca_command import seca_executable

REFERENCE = support.hardware_path("seca_reference.toml")
SCENARIOS = support.paths.REPO_ROOT / "examples" / "scenarios"


@pytest.fixture(scope="module")
def backend() -> Backend:
    return Backend(REFERENCE)


def frictionless(params, mu: float = 0.3, substeps: int = 20, **changes: float) -> PlantParameters:
    plant = plant_parameters(params, {"coulomb_factor": 0.0, "hysteresis": 0.0}, mu=mu, substeps=substeps)
    values = dict(plant.values, T_static_m=0.0, T_static_a=0.0, omega_stick_m=1e-9, omega_stick_a=1e-9, **changes)
    return PlantParameters(values, substeps, plant.sample_time)


def test_locked_rotor_current_is_the_rl_step(backend: Backend) -> None:
    """Rotor held by static friction: i(t) = (u/R)(1 - exp(-R t / L)) of (1a), to RK4 accuracy."""
    p = backend.params
    base = plant_parameters(p, {}, mu=0.3)
    plant = Plant(PlantParameters(dict(base.values, T_static_m=1e3, T_coulomb_m=1e3), 20, p.T_s))
    u = 2.0
    for k in range(1, 6):
        plant.advance(u)
        exact = u / p.R_m * (1 - math.exp(-p.R_m * k * p.T_s / p.L_m))
        assert plant.state[0] == pytest.approx(exact, rel=1e-6)
        assert abs(plant.state[2]) < 1e-12


def test_free_acceleration_reaches_the_no_load_speed(backend: Backend) -> None:
    """Without Coulomb friction a constant voltage settles at omega = p u / q', q' = q + b_a / N_g^2 ((18), r = 0)."""
    p = backend.params
    plant = Plant(frictionless(p, gap=10.0))  # no contact within the run
    u = 3.0
    speeds = []
    for _ in range(3000):  # 3 s; the lightly damped plate mode (b_a / J_a = 2.5 1/s) rings on: average 0.5 s
        plant.advance(u)
        speeds.append(plant.state[2])
    q_total = p.q_damping + p.b_viscous_a / p.N_g**2
    assert np.mean(speeds[-500:]) == pytest.approx(p.p_gain * u / q_total, rel=1e-6)


def test_static_contact_force_is_phi_times_the_contact_angle(backend: Backend) -> None:
    """At rest in contact (no friction) F_n = Phi(mu) (theta_m - theta_m_contact), eqs (9), (12), (16)."""
    p = backend.params
    mu = 0.33
    plant = Plant(frictionless(p, mu=mu, b_viscous_a=5.0))  # damping changes no equilibrium, ends the ringing
    for _ in range(3000):
        plant.advance(1.5)
    assert abs(plant.state[2]) < 1e-6, "not at rest"
    expected = float(backend.module.normal_force_gain(mu)) * (plant.theta_m - p.theta_m_contact)
    assert plant.normal_force == pytest.approx(expected, rel=1e-6)
    assert plant.normal_force > 100


@pytest.mark.parametrize("effects", [False, True])
def test_integration_converges_with_the_step(backend: Backend, effects: bool) -> None:
    """RK4 at T_s/20 against T_s/80 on a free-space move with the scenario's stick-slip friction, with and without
    its [plant] effects (backlash, dead time, gear friction, current limit: the non-smooth ones): the sampled
    angles agree to 1e-3 of the motion (Karnopp switching limits RK4 to low order at the stick transitions)."""
    p = backend.params
    scenario = load_scenario(SCENARIOS / "free_space.toml")
    runs = []
    for substeps in (20, 80):
        plant = Plant(plant_parameters(p, scenario["mismatch"], mu=p.mu_0, substeps=substeps,
                                       effects=scenario["plant"] if effects else None))
        angles = []
        for k in range(600):
            plant.advance(4.0 * math.sin(2 * math.pi * 3 * k * p.T_s))
            angles.append(plant.theta_m)
        runs.append(np.array(angles))
    motion = np.max(np.abs(runs[1]))
    assert np.max(np.abs(runs[0] - runs[1])) <= 1e-3 * motion


#: how much the max stroke error moves when the Karnopp band is narrowed 4x (measured: up to 1.7 %, ASMC on the
#: heavy-duty file, 0.0175 -> 0.0172 mm): two maxima closer than this are a tie of the plant model
MAX_ERROR_MODEL_RESOLUTION = 0.02


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_table_1_ordering_on_every_hardware_file(hardware: str) -> None:
    """PD > SMC > ASMC > ASMC+DOB in RMS and in maximum stroke error (x_p, SPEC section 5) under the scenario's
    fixed mismatch and its [plant] effects (delay, PWM, dead time, current limit, warm winding, backlash, gear
    efficiency, cushion, kiss point), with each hardware's derived gains. Measured, rms / max in mm: reference
    0.070/0.122 > 0.041/0.051 > 0.039/0.050 > 0.035/0.047; compact 0.044/0.060 > 0.036/0.045 > 0.035/0.044 >
    0.033/0.042; heavy-duty 0.096/0.190 > 0.041/0.055 > 0.040/0.053 > 0.037/0.050 (the 0.05 deg backlash is most
    of each; without the effects, 0.0094-0.063 mm and a heavy-duty max tie of ASMC and ASMC+DOB at the plant
    model's resolution, 0.0175 / 0.0174). Strict order is asserted except heavy-duty's last max, asserted within
    that resolution."""
    document, _ = free_space(support.hardware_path(hardware), SCENARIOS / "free_space.toml")
    rows = [document["controllers"][v] for v in ("pd", "smc", "asmc", "asmc_dob")]
    rms, peak_error = [row["rms_mm"] for row in rows], [row["max_mm"] for row in rows]
    assert rms == sorted(rms, reverse=True), (hardware, rms)
    assert peak_error[:3] == sorted(peak_error[:3], reverse=True), (hardware, peak_error)
    if hardware == "seca_heavy_duty.toml":
        assert peak_error[3] <= (1 + MAX_ERROR_MODEL_RESOLUTION) * peak_error[2], (hardware, peak_error)
    else:
        assert peak_error[3] < peak_error[2], (hardware, peak_error)
    assert all(row["peak_voltage"] <= load_hardware(support.hardware_path(hardware)).values["V_max"] + 1e-9
               for row in rows)


def test_results_do_not_depend_on_the_stick_band() -> None:
    """The Karnopp band is a model parameter: narrowing it 4x (and doubling the integration steps) moves the
    free-space stroke errors by less than MAX_ERROR_MODEL_RESOLUTION (compact file, SMC; measured 0.0136/0.0187
    against 0.0136/0.0186 mm with the 4x narrower band)."""
    backend = Backend(support.hardware_path("seca_compact.toml"))
    p = backend.params
    scenario = load_scenario(SCENARIOS / "free_space.toml")
    t, theta_md, dtheta_md, ddtheta_md = free_space_reference(p, scenario["trajectory"])
    errors = []
    for substeps, narrowing in ((20, 1.0), (40, 4.0)):
        values = dict(plant_parameters(p, scenario["mismatch"], mu=p.mu_0, substeps=substeps).values)
        values["omega_stick_m"] /= narrowing
        values["omega_stick_a"] /= narrowing
        plant = Plant(PlantParameters(values, substeps, p.T_s))
        run = closed_loop(backend, plant, backend.controller("smc"), t, theta_md, dtheta_md, ddtheta_md,
                    scenario["disturbance"], label="band")
        errors.append((np.sqrt(np.mean(run.stroke_error**2)), np.max(np.abs(run.stroke_error))))
    (rms, peak), (rms_fine, peak_fine) = errors
    assert abs(rms - rms_fine) <= MAX_ERROR_MODEL_RESOLUTION * rms_fine
    assert abs(peak - peak_fine) <= MAX_ERROR_MODEL_RESOLUTION * peak_fine


def test_settling_time_of_a_perfect_minimum_jerk_move() -> None:
    """A stroke that follows the minimum-jerk move exactly settles into the 2 % band when
    10 s^3 - 15 s^4 + 6 s^5 = 0.98, s = t / move_time (the root in (0, 1), from numpy.roots)."""
    move_start, move_time, height = 0.1, 0.25, 1.5e-3
    time = np.arange(0.0, 0.7, 1e-4)
    position, _, _ = minimum_jerk(time, move_start, move_time, height)
    roots = np.roots([6.0, -15.0, 10.0, 0.0, 0.0, -(1 - SETTLING_BAND)])
    (s_star,) = [r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < 1]
    zeros = np.zeros_like(time)
    run = Run(time, zeros, zeros, zeros, position, position, zeros, zeros, zeros, zeros, zeros, zeros)
    settled = settling_time(run, move_start, 0.6, height, SETTLING_BAND * height)
    assert settled == pytest.approx(s_star * move_time, abs=1e-4)  # one time step of the synthetic run


def test_both_backends_report_the_safe_state_alike() -> None:
    """A frozen count while the voltage changes latches both generated controllers (REASON_FROZEN): health
    reads HEALTH_FAULT in C (seca_ctrl_health through ctypes) as in NumPy, and not before the fault."""
    numpy_backend, c_backend = Backend(REFERENCE, "numpy"), Backend(REFERENCE, "c")
    healths = []
    for backend in (numpy_backend, c_backend):
        controller = backend.controller("asmc_dob")
        controller.set_mode(1)
        trace = []
        for k in range(400):  # the reference runs away from a frozen count at 0: the voltage changes, no motion
            controller.step(0.0, 0.05 * min(k, 100), 0.0, 0.0)
            trace.append(ended_in_safe_state(backend, controller))
        healths.append(trace)
    assert healths[0] == healths[1]
    assert not healths[0][0] and healths[0][-1]


def test_c_backend_equals_numpy_backend() -> None:
    numpy_doc, numpy_runs = free_space(REFERENCE, SCENARIOS / "free_space.toml", "numpy")
    c_doc, c_runs = free_space(REFERENCE, SCENARIOS / "free_space.toml", "c")
    for variant in numpy_runs:
        np.testing.assert_allclose(c_runs[variant].voltage, numpy_runs[variant].voltage, rtol=1e-9, atol=1e-9)
    for variant, row in numpy_doc["controllers"].items():
        assert row["rms_mm"] == pytest.approx(c_doc["controllers"][variant]["rms_mm"], rel=1e-9)


@pytest.mark.parametrize("mu", [0.25, 0.33, 0.41])
@pytest.mark.slow
def test_mu_hat_converges_on_the_full_plant_with_the_scenario_mismatch(backend: Backend, mu: float) -> None:
    """On the full-order plant with the scenario's friction mismatch (Coulomb x1.5, static x1.3, +-20 % hysteresis,
    J_m x1.15, viscous x2), mu_hat ends within 5 % of the true mu with the DOB active (measured: 0.2-0.4 %). The
    plant's [plant] effects are off: this is the friction mismatch alone (with them, docs/simulation.md)."""
    scenario = dict(load_scenario(SCENARIOS / "engagement.toml"), plant={})
    run = simulate_engagement(backend, scenario, mu)
    assert abs(run.mu_hat[-1] - mu) <= 0.05 * mu


@pytest.mark.parametrize("mu", [0.25, 0.41])
@pytest.mark.slow
def test_mu_hat_is_biased_without_the_friction_offset(backend: Backend, mu: float) -> None:
    """The reason for phi_0: with its adaptation off (delta_0 = delta_0_dob = 0) the hysteresis' mean torque is
    taken for r and mu_hat misses by more than 3 % (measured: 3.5-6.1 %); the [plant] effects off."""
    import dataclasses

    scenario = dict(load_scenario(SCENARIOS / "engagement.toml"), plant={})
    original = backend.module.Controller
    params = dataclasses.replace(backend.params, delta_0=0.0, delta_0_dob=0.0)
    backend.module.Controller = lambda variant="asmc_dob": original(params=params, variant=variant)
    try:
        run = simulate_engagement(backend, scenario, mu)
    finally:
        backend.module.Controller = original
    assert abs(run.mu_hat[-1] - mu) > 0.03 * mu


def test_cli_writes_json_and_figures(tmp_path: Path) -> None:
    result = subprocess.run([seca_executable(), "simulate", "free-space", "--json", "--plot", str(tmp_path)],
                            capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    assert set(document["controllers"]) == {"pd", "pd_ff", "smc", "asmc", "asmc_dob"}
    for row in document["controllers"].values():
        assert {"rms_mm", "max_mm"} <= set(row)
    for figure in document["figures"]:
        assert Path(figure).stat().st_size > 10_000


def test_monitor_summary_in_json_and_it_can_flag_saturation(backend: Backend) -> None:
    """--monitor adds the Lyapunov summary; a run that saturates the voltage has its violations flagged so."""
    result = subprocess.run([seca_executable(), "simulate", "free-space", "--json", "--monitor"], capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    summaries = json.loads(result.stdout)["monitor"]
    assert set(summaries) == {"pd", "smc", "asmc", "asmc_dob"}
    for summary in summaries.values():
        assert 0.0 <= summary["bound_holds_fraction"] <= summary["bound_holds_within_slack_fraction"] <= 1.0
        assert sum(summary["violations_by_cause"].values()) > 0  # the realistic loop does break the bound
    # the theorem's controllers stay within the stated slack; PD, which no Lyapunov argument covers, does not
    assert summaries["asmc_dob"]["bound_holds_within_slack_fraction"] >= 0.99
    assert summaries["pd"]["bound_holds_within_slack_fraction"] < 0.9
    from seca.simulation.monitor import Monitor

    monitor = Monitor(backend.module, backend.module.Truth(r=0.05, phi1=0.03, phi2=0.004), 1e-3, 12.0)
    monitor.values, monitor.bounds, monitor.z = [1.0, 1.5, 1.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    monitor.voltages, monitor.contact, monitor.modes = [0.0, 12.0, 3.0], [False] * 3, [0] * 3
    summary = monitor.summary(np.array([0.0, 1e-3, 2e-3]))
    assert summary["worst_cause"] == "saturation" and summary["bound_holds_fraction"] == 0.5


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_true_mu_fractions_fit_every_hardware(hardware: str) -> None:
    """truth.mu_fraction = f gives mu_min + f (mu_max - mu_min): on the reference range [0.20, 0.45] the
    scenario's fractions 0.2, 0.52, 0.84 are 0.25, 0.33, 0.41 (by hand); on any file they lie in the range."""
    params = Backend(support.hardware_path(hardware)).params
    mus = true_friction_coefficients(params, {"mu_fraction": [0.0, 0.2, 0.52, 0.84, 1.0]}, "s.toml")
    assert mus[0] == params.mu_min and mus[-1] == params.mu_max
    assert all(params.mu_min <= mu <= params.mu_max for mu in mus)
    if hardware == "seca_reference.toml":
        assert mus[1:4] == pytest.approx([0.25, 0.33, 0.41], abs=1e-12)


@pytest.mark.parametrize(("truth", "field", "rule"), [
    ({"mu_fraction": [0.5, 1.2]}, "truth.mu_fraction", "0 <= fraction <= 1"),
    ({"mu": [0.9]}, "truth.mu", "mu_min <= mu <= mu_max"),
    ({"mu": [0.3], "mu_fraction": [0.5]}, "truth", "one of mu, mu_fraction"),
    ({"mu_fraction": ["high"]}, "truth.mu_fraction", "a finite number"),
    ({"mu": []}, "truth.mu", "a finite number"),
])
def test_bad_true_mu_is_refused_naming_the_field(truth: dict, field: str, rule: str) -> None:
    params = Backend(REFERENCE).params
    with pytest.raises(ScenarioError) as error:
        true_friction_coefficients(params, truth, "s.toml")
    assert f"s.toml: {field}" in str(error.value) and rule in str(error.value)


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_shipped_engagement_scenario_fits_every_hardware(hardware: str) -> None:
    """The shipped scenario gives mu and the force target relative to the hardware, so every valid file runs it:
    the target's peak is below the force reachable at V_max for each of its true mu (the target is set at
    mu_min, and the reachable force grows with mu through self-energizing)."""
    backend = Backend(support.hardware_path(hardware))
    scenario = load_scenario(SCENARIOS / "engagement.toml")
    for mu in true_friction_coefficients(backend.params, scenario["truth"], "engagement.toml"):
        mean, variation = force_target(backend, scenario["trajectory"], mu)
        assert 0 < mean + variation <= force_limit(backend, mu)
        assert force_limit(backend, mu) >= force_limit(backend, backend.params.mu_min)


def test_unreachable_force_target_is_refused_naming_the_field() -> None:
    """1500 N +- 600 N, the paper-scale target, is beyond the compact actuator at mu_min (about 1.2 kN)."""
    backend = Backend(support.hardware_path("seca_compact.toml"))
    trajectory = {"force": 1500.0, "force_variation": 600.0}
    with pytest.raises(ScenarioError) as error:
        force_target(backend, trajectory, backend.params.mu_min, "engagement.toml")
    assert "engagement.toml: trajectory.force" in str(error.value)
    assert force_target(backend, {"force": 300.0, "force_variation": 100.0}, backend.params.mu_min) == (300.0, 100.0)
    with pytest.raises(ScenarioError) as dip:
        force_target(backend, {"force": 300.0, "force_variation": 400.0}, backend.params.mu_min, "engagement.toml")
    assert "force - |force_variation| >= 0" in str(dip.value)


def test_free_space_move_must_stay_short_of_contact(tmp_path: Path) -> None:
    """An absolute stroke (the paper's 3 mm) longer than the free stroke (2 mm on the reference) is refused by the
    CLI naming trajectory.stroke; 1 mm is the motor angle 1e-3 N_g / beta (x_p = beta theta / N_g, (8), (13))."""
    params = Backend(REFERENCE).params
    assert move_height(params, {"stroke": 1.0e-3}) == pytest.approx(1.0e-3 * params.N_g / params.beta, rel=1e-15)
    scenario = (SCENARIOS / "free_space.toml").read_text().replace("stroke_fraction = 0.75", "stroke = 3.0e-3")
    path = tmp_path / "paper_stroke.toml"
    path.write_text(scenario)
    result = subprocess.run([seca_executable(), "simulate", "free-space", "--scenario", str(path)], capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 2
    assert "paper_stroke.toml: trajectory.stroke" in result.stderr and "free stroke" in result.stderr


@pytest.mark.slow
def test_identifiability_flag_is_right_both_ways(tmp_path: Path) -> None:
    """`seca simulate engagement` flags mu_hat as not identifiable when the engaged motion stays inside the friction
    band omega_eps; the flag must be right: flagged on the compact file (100 % inside, mu_hat measured 8 % off),
    not flagged on the reference (8 % inside, 0.2 % off) where mu_hat is within 5 %. An estimator that learns
    mu inside the band would fail this test on purpose: the flag and its threshold must then be revisited. The
    flag diagnoses this one cause: the [plant] effects are off here, because with them mu_hat also misses on the
    reference (kiss point, backlash, cushion curve: docs/simulation.md), which the flag does not claim to see."""
    text = (SCENARIOS / "engagement.toml").read_text()
    scenario = text[:text.index("\n[plant]") + 1].replace("mu_fraction = [0.2, 0.52, 0.84]", "mu_fraction = [0.52]")
    path = tmp_path / "one_mu.toml"
    path.write_text(scenario)
    rows = {}
    for hardware in ("seca_reference.toml", "seca_compact.toml"):
        document, _ = engagement(support.hardware_path(hardware), path)
        rows[hardware] = document["runs"][0]
    reference, compact = rows["seca_reference.toml"], rows["seca_compact.toml"]
    assert reference["mu_identifiable"] and reference["mu_error_percent"] <= 5.0
    assert not compact["mu_identifiable"] and compact["mu_error_percent"] > 5.0
    assert compact["friction_band_fraction"] > IDENTIFIABLE_BAND_FRACTION >= reference["friction_band_fraction"]


def test_engagement_metrics_judge_the_request() -> None:
    """On a synthetic run: the force falls 100 N short of the request everywhere and the true mu is 10 % below
    the rated 0.3, so the torque error is 0.3 R_c F_nd - 0.27 R_c (F_nd - 100), by hand."""
    n = 100
    time = np.arange(n) * 1e-3
    requested = np.full(n, 1000.0)
    zeros = np.zeros(n)
    run = Run(time, zeros, zeros, zeros, zeros, zeros, zeros, np.full(n, 0.28), zeros, zeros, requested - 100.0,
              requested, mu_true=np.full(n, 0.27))
    metrics = engagement_metrics(run, 0.3, 0.1, np.ones(n, dtype=bool))
    assert metrics["requested_force_rms_error_N"] == pytest.approx(100.0)
    assert metrics["requested_force_rms_error_percent"] == pytest.approx(10.0)
    assert metrics["clutch_torque_rms_error_Nm"] == pytest.approx(0.3 * 0.1 * 1000 - 0.27 * 0.1 * 900)
    assert metrics["mu_true_final"] == pytest.approx(0.27)
    assert metrics["mu_hat_error_vs_final_percent"] == pytest.approx(100 * 0.01 / 0.27)
