"""The driveline around the clutch (simulation/driveline.py, D1-D6), checked by routes it does not use: the energy
account against the stored energy (a conservation law), the total momentum against the source's and load's
impulse, the input speed of a constant-torque source against the closed form, the momentum at lock-up, the
static capacity at break-away; and on the closed loop, the engagement metrics of a run that locks up."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from seca.errors import ScenarioError
from seca.files.paths import REPO_ROOT
from seca.simulation.backends import Backend
from seca.simulation.driveline import Driveline, check_integration, driveline_settings, make_driveline
from seca.simulation.experiments import simulate_engagement
from seca.simulation.metrics import FILTER_SETTLING, driveline_metrics

T_S = 1e-3
RADIUS = 0.1


def ramp_force(k: int, top: float = 4000.0, ramp_s: float = 0.5) -> float:
    return min(k * T_S / ramp_s, 1.0) * top


def run_for(driveline: Driveline, samples: int, force=ramp_force, mu: float = 0.3) -> list[dict]:
    rows = []
    for k in range(samples):
        before = (driveline.omega_in, driveline.omega_c, driveline.omega_out, driveline.locked)
        driveline.advance(force(k), mu, T_S)
        rows.append({"before": before, "locked": driveline.locked, "slip": driveline.slip,
                     "torque": driveline.clutch_torque})
    return rows


def energy_residual(driveline: Driveline, initial: float) -> float:
    """Source work - (stored now - stored at start) - dissipated, relative to the source's work."""
    e = driveline.energy
    return (e.source_work - (driveline.stored_energy() - initial) - e.clutch - e.damper - e.load) / abs(e.source_work)


def test_energy_is_conserved_through_slip_lock_up_and_break_away() -> None:
    """The account closes to 1e-8 of the source's work over a run that slips, locks up, and breaks away when the
    force drops: the lock-up's relative kinetic energy is counted once, in the lining (midpoint rule: O(h^2))."""
    driveline = make_driveline({"load_linear": 0.5, "load_constant": 2.0, "output_inertia": 0.5,
                                "shaft_damping": 3.0}, RADIUS)
    initial = driveline.stored_energy()
    rows = run_for(driveline, 4000, lambda k: ramp_force(k) if k < 3000 else 300.0)
    states = [r["locked"] for r in rows]
    assert not states[0] and any(states[:3000]) and not states[-1]  # slipped, locked, broke away
    assert abs(energy_residual(driveline, initial)) < 1e-8


def test_the_check_fails_on_a_wrong_account() -> None:
    """The energy check is able to fail: the account without the lock-up's loss does not close."""
    driveline = make_driveline({"output_inertia": 0.5}, RADIUS)
    initial = driveline.stored_energy()
    rows = run_for(driveline, 2000)
    assert any(r["locked"] for r in rows)
    assert abs(energy_residual(driveline, initial)) < 1e-8
    s = driveline.settings
    driveline.energy.clutch -= 1e-3 * driveline.energy.source_work  # a lining loss 0.1 % off
    assert abs(energy_residual(driveline, initial)) > 1e-4
    assert s["input_inertia"] > 0


def test_total_momentum_follows_the_source_torque() -> None:
    """A torque source and no load: d/dt (J_in w_in + J_c w_c + J_out w_out) = T_src whatever the pack does, so the
    momentum at any time is the start's plus T_src t (an identity of D1-D4 the integration does not use)."""
    torque = 80.0
    driveline = make_driveline({"source": "torque", "source_torque": torque, "source_torque_max": 1e3,
                                "input_speed_start": 100.0, "output_speed_start": 20.0}, RADIUS)
    s = driveline.settings

    def momentum() -> float:
        return (s["input_inertia"] * driveline.omega_in + s["clutch_inertia"] * driveline.omega_c
                + s["output_inertia"] * driveline.omega_out)

    start = momentum()
    run_for(driveline, 1500)
    assert momentum() == pytest.approx(start + torque * 1500 * T_S, rel=1e-9)


def test_the_input_speed_of_a_constant_torque_source_in_slip_is_the_closed_form() -> None:
    """In slip with a constant force, J_in dw_in/dt = T_src - n mu R_c F_n (D1, D5): w_in is linear in t."""
    driveline = make_driveline({"source": "torque", "source_torque": 50.0, "input_speed_start": 300.0,
                                "friction_surfaces": 2.0}, RADIUS)
    force, mu = 1000.0, 0.3
    run_for(driveline, 200, lambda k: force, mu)
    s = driveline.settings
    expected = 300.0 + (50.0 - 2.0 * mu * RADIUS * force) / s["input_inertia"] * 200 * T_S
    assert driveline.slip > 0 and driveline.omega_in == pytest.approx(expected, rel=1e-12)


def test_lock_up_keeps_the_momentum_and_holds_while_the_capacity_does() -> None:
    driveline = make_driveline({"output_inertia": 0.3}, RADIUS)
    s = driveline.settings
    rows = run_for(driveline, 3000)
    k = next(i for i, r in enumerate(rows) if r["locked"])
    assert all(r["locked"] and r["slip"] == 0.0 for r in rows[k:])  # stays locked, one speed
    assert all(abs(r["torque"]) <= s["static_factor"] * 0.3 * RADIUS * 4000.0 + 1e-9 for r in rows[k:])
    assert rows[k - 1]["slip"] > 0  # it slipped the sample before


def test_break_away_at_the_static_capacity() -> None:
    """Locked, then the force falls: the pack slips as soon as the carried torque exceeds mu_s/mu n mu R_c F_n,
    not before."""
    driveline = make_driveline({"output_inertia": 0.3, "load_linear": 0.3}, RADIUS)
    run_for(driveline, 3000)
    assert driveline.locked
    carried = abs(driveline.locked_torque(driveline.omega_in, driveline.omega_out, driveline.twist))
    capacity_force = carried / (driveline.settings["static_factor"] * 0.3 * RADIUS)
    driveline.advance(1.05 * capacity_force, 0.3, T_S)
    assert driveline.locked
    driveline.advance(0.5 * capacity_force, 0.3, T_S)
    assert not driveline.locked


@pytest.mark.parametrize(("table", "key"), [({"input_inertia": 0.0}, "driveline.input_inertia"),
                                            ({"source": "rocket"}, "driveline.source"),
                                            ({"shaft_stifness": 1.0}, "driveline.shaft_stifness"),
                                            ({"output_inertia": True}, "driveline.output_inertia"),
                                            ({"speed_resolution": 1e-320}, "driveline.speed_resolution"),
                                            ({"sensor_seed": 1.9}, "driveline.sensor_seed")])
def test_driveline_values_outside_their_rule_are_refused(table: dict, key: str) -> None:
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        driveline_settings(table, "rig.toml")


def test_a_driveline_too_stiff_for_its_integration_is_refused() -> None:
    """A shaft of 1e6 N m/rad on a 1 g m^2 hub rings at 3.2e4 rad/s: 1.6 per 50 us midpoint step (the energy
    diverges); refused naming the key. The shipped rig (505 rad/s, 0.025 per step) passes; the check can fail on
    the damping and the speed source's pole too."""
    check_integration(driveline_settings({}), 1e-3)
    for table, key in (({"shaft_stiffness": 1e6, "clutch_inertia": 1e-3}, "driveline.shaft_stiffness"),
                       ({"shaft_damping": 1e4, "clutch_inertia": 1e-3}, "driveline.shaft_damping"),
                       ({"source_gain": 1e5, "input_inertia": 1e-3}, "driveline.source_gain")):
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
            check_integration(driveline_settings(table), 1e-3, source="rig.toml")


@pytest.fixture(scope="module")
def rig_run() -> tuple[object, dict]:
    """The shipped rig scenario, shortened: a lighter load so that it locks up within 2 s of ENGAGE, one true mu."""
    scenario = tomllib.loads((REPO_ROOT / "examples" / "scenarios" / "engagement_rig.toml").read_text())
    scenario["trajectory"]["duration"] = 5.0
    scenario["driveline"]["output_inertia"] = 0.3
    backend = Backend(REPO_ROOT / "examples" / "hardware" / "seca_reference.toml", "numpy")
    mu = 0.33
    return simulate_engagement(backend, scenario, mu), {"scenario": scenario, "mu": mu, "backend": backend}


def test_an_engagement_on_the_rig_locks_up_and_reports_the_clutch_engineers_numbers(rig_run: tuple) -> None:
    run, context = rig_run
    trajectory = context["scenario"]["trajectory"]
    metrics = driveline_metrics(run, context["mu"], context["backend"].params.R_c, 1.0, trajectory["engage_start"],
                                trajectory["reference_bandwidth"])
    shafts = run.driveline
    assert metrics["engagement_time_s"] is not None and 0.2 < metrics["engagement_time_s"] < 2.5
    lock = round((trajectory["engage_start"] + metrics["engagement_time_s"]) / T_S)
    assert np.all(shafts["slip"][lock:] == 0.0) and np.all(shafts["locked"][lock:] == 1.0)
    assert np.all(shafts["slip"][:lock] >= 0.0) and shafts["slip"][lock - 1] > 0  # it slipped into lock-up
    assert metrics["lockup_jerk_rad_s3"] > 0 and metrics["dissipated_energy_J"] > 0
    # the lining's energy is the slip work of the pack (its own integral over the logged samples, another route)
    slip_work = float(np.sum(shafts["clutch_torque"] * np.where(shafts["slip"] != 0, shafts["slip"], 0.0)) * T_S)
    assert metrics["dissipated_energy_J"] == pytest.approx(slip_work, rel=0.02)
    assert metrics["torque_error_rms_percent"] is not None and metrics["torque_offset_percent"] < 0


def test_a_re_slip_after_lock_up_is_timed_and_locked_samples_are_not_judged(rig_run: tuple) -> None:
    """The rig run with the pack made to slip again for 50 samples after its lock-up: slip_after_lockup_s grows by
    those 50 samples, the engagement time moves to the lock-up that lasts, and the torque error in slip is that of the
    slipping samples alone (the locked ones' torque, set the driveline's, any value here, changes nothing)."""
    run, context = rig_run
    trajectory = context["scenario"]["trajectory"]

    def metrics_of(shafts: dict) -> dict:
        return driveline_metrics(dataclasses.replace(run, driveline=shafts), context["mu"],
                                 context["backend"].params.R_c, 1.0, trajectory["engage_start"],
                                 trajectory["reference_bandwidth"])

    before = metrics_of(run.driveline)  # the rig's own run slips again too, before the lock-up that lasts
    lock = round((trajectory["engage_start"] + before["engagement_time_s"]) / T_S)
    shafts = {name: np.array(values, copy=True) for name, values in run.driveline.items()}
    shafts["locked"][lock + 100:lock + 150] = 0.0
    shafts["clutch_torque"][lock:lock + 100] = 1e6  # locked: the driveline's torque, not judged
    after = metrics_of(shafts)
    assert after["slip_after_lockup_s"] == pytest.approx(before["slip_after_lockup_s"] + 50 * T_S, rel=1e-9)
    assert after["engagement_time_s"] == pytest.approx(before["engagement_time_s"] + 150 * T_S, rel=1e-9)
    requested = context["mu"] * context["backend"].params.R_c * run.force_desired
    judged = (run.time >= trajectory["engage_start"] + FILTER_SETTLING / trajectory["reference_bandwidth"])
    judged &= (np.arange(len(run.time)) < lock + 150) & (shafts["locked"] < 0.5)
    error = shafts["clutch_torque"][judged] - requested[judged]
    assert after["torque_offset_percent"] == pytest.approx(100 * error.mean() / np.abs(requested[judged]).mean(),
                                                           rel=1e-12)


def test_the_shipped_rig_scenario_is_valid() -> None:
    scenario = tomllib.loads(Path(REPO_ROOT / "examples" / "scenarios" / "engagement_rig.toml").read_text())
    settings = driveline_settings(scenario["driveline"])
    assert settings["source"] == "speed" and settings["output_inertia"] == 1.0


@pytest.mark.slow
def test_the_torque_objective_holds_the_requested_torque_and_finds_mu_where_the_paper_law_does_not() -> None:
    """The shipped rig (kiss point 3 % worn, progressive pack, gear losses, the sensors' resolution) at mu = 0.33,
    both objectives until lock-up: the torque layer's static offset within 5 % and mu_T within 5 % of the true mu;
    the paper's law beside it, its offset beyond -10 % (the kiss point it does not see), measured the same way."""
    scenario = tomllib.loads((REPO_ROOT / "examples" / "scenarios" / "engagement_rig.toml").read_text())
    scenario["trajectory"]["duration"] = 6.0
    backend = Backend(REPO_ROOT / "examples" / "hardware" / "seca_reference.toml", "numpy")
    trajectory, mu = scenario["trajectory"], 0.33
    offsets = {}
    for objective in ("paper", "torque"):
        run = simulate_engagement(backend, scenario, mu, objective=objective)
        metrics = driveline_metrics(run, mu, backend.params.R_c, 1.0, trajectory["engage_start"],
                                    trajectory["reference_bandwidth"])
        offsets[objective] = metrics["torque_offset_percent"]
        if objective == "torque":
            assert run.mu_hat[-1] == pytest.approx(mu, rel=0.05)
    assert abs(offsets["torque"]) < 5.0 and offsets["paper"] < -10.0, offsets


def test_the_torque_objective_needs_a_driveline() -> None:
    scenario = tomllib.loads((REPO_ROOT / "examples" / "scenarios" / "engagement.toml").read_text())
    backend = Backend(REPO_ROOT / "examples" / "hardware" / "seca_reference.toml", "numpy")
    with pytest.raises(ValueError, match="objective"):
        simulate_engagement(backend, scenario, 0.33, objective="torque")
