"""The tuning procedure of a fair Table I (seca.simulation.tuning) and the PD with model feedforward.

Independent checks: the gains tuned_params derives are compared with a generation from a hardware file that gives
the same gains in [controller]; the recomputed a_q with the generated value; a tuned run's rms with a fresh run of
the gains as written to the file; the default's rms with the generated controller of the backend.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import support
from seca.errors import HardwareError, ScenarioError
from seca.simulation import tuning
from seca.simulation.backends import Backend, load_numpy_module
from seca.simulation.baselines import FeedforwardPD
from seca.simulation.experiments import simulate_free_space
from seca.simulation.metrics import free_space_metrics
from seca.simulation.scenario import load_scenario, move_height
from seca_command import seca_executable

REFERENCE = support.hardware_path("seca_reference.toml")
SCENARIO = support.paths.REPO_ROOT / "examples" / "scenarios" / "free_space.toml"
#: a tuning small enough for CI: a 0.3 s trajectory, one evaluation per gain
TINY = {"budget": 2, "draws": 1, "trajectory": {"duration": 0.3, "move_start": 0.02, "move_time": 0.15,
                                                "sine_start": 0.2}}


@pytest.fixture(scope="module")
def module():
    """The committed reference generation (generated/, from seca_reference.toml), checked against its manifest."""
    return load_numpy_module(support.paths.REPO_ROOT / "generated")


@pytest.fixture(scope="module")
def backend() -> Backend:
    return Backend(REFERENCE, "numpy")


def test_tuned_params_at_unit_multipliers_is_the_generated_default(module) -> None:
    """a_q = 1 - exp(-T_s / tau_q) as recomputed equals the generator's (SymPy) value; every other field is kept."""
    p = module.DEFAULT_PARAMS
    tuned = tuning.tuned_params(p, {})
    for field in dataclasses.fields(p):
        assert getattr(tuned, field.name) == pytest.approx(getattr(p, field.name), rel=1e-14), field.name


def _hardware_with_gains(tmp_path: Path, gains: dict[str, float]) -> Path:
    text = REFERENCE.read_text(encoding="utf-8")
    lines = [line for line in text.splitlines() if not line.startswith("tau_q")]
    at = lines.index(next(line for line in lines if line.startswith("[controller]"))) + 1
    lines[at:at] = [f"{key} = {value!r}" for key, value in gains.items()]
    path = tmp_path / "tuned.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.slow
def test_tuned_params_match_a_generation_with_the_gains_in_the_hardware_file(module, tmp_path: Path) -> None:
    """The gains the multipliers give, and those derived from them (sigma, delta, the adaptation and DOB gains,
    a_q), equal what the generator derives from a hardware file with lambda, K, M, rho, tau_q in [controller]."""
    p = module.DEFAULT_PARAMS
    multipliers = {"lambda": 1.7, "K": 0.6, "M": 2.5, "adaptation": 0.3, "tau_q": 1.9}
    tuned = tuning.tuned_params(p, multipliers)
    hardware = _hardware_with_gains(tmp_path, {
        "lambda": p.lambda_z * 1.7, "K": p.K_z * 0.6, "M": p.M_z * 2.5, "adaptation_rate": p.rho_adapt * 0.3,
        "tau_q": p.tau_q * 1.9, "tau_omega": p.tau_omega})
    regenerated = load_numpy_module(Backend(hardware, "numpy").folder).DEFAULT_PARAMS
    for name in tuning.TUNED_FIELDS:
        assert getattr(tuned, name) == pytest.approx(getattr(regenerated, name), rel=1e-12), name
    assert tuned.a_q != pytest.approx(p.a_q, rel=1e-3)  # the check can fail: a_q did change


def test_fastest_pole_against_closed_forms(module) -> None:
    p = module.DEFAULT_PARAMS
    # PD on J s^2 + (K + q) s + K lambda: a double root at (K + q) / (2 J) when (K + q)^2 = 4 J K lambda
    lam = (p.K_z + p.q_damping) ** 2 / (4 * p.J_m_bar * p.K_z)
    critical = dataclasses.replace(p, lambda_z=lam)
    assert tuning.fastest_pole(critical, "pd") == pytest.approx((p.K_z + p.q_damping) / (2 * p.J_m_bar), rel=1e-6)
    assert tuning.fastest_pole(p, "smc") == pytest.approx(max(p.lambda_z, p.K_z / p.J_m_bar))
    slow_q = dataclasses.replace(p, tau_q=1e-3)
    assert tuning.fastest_pole(slow_q, "asmc_dob") == pytest.approx(1e3)
    assert tuning.fastest_pole(slow_q, "asmc") == pytest.approx(tuning.fastest_pole(p, "asmc"))


def test_feedforward_pd_output_by_hand(module) -> None:
    p = module.DEFAULT_PARAMS
    controller = FeedforwardPD(p)
    assert controller.step(0.1, 0.1, 0.0, 0.0) == 0.0  # on the reference at rest: no command
    speed, accel = 2.0, 300.0  # theta_m still at 0.1: the speed estimate is 0
    expected = (p.J_m_bar * accel + p.phi2_0 * speed + p.phi1_0 * speed / max(p.omega_eps, speed)
                + p.K_z * (speed + p.lambda_z * 0.05)) / p.p_gain
    assert controller.step(0.1, 0.15, speed, accel) == pytest.approx(expected, rel=1e-12)
    assert controller.step(0.1, 10.0, 0.0, 0.0) == p.V_max  # saturated


def test_tiny_tuning_reproduces_from_its_gains(backend: Backend) -> None:
    """Tune PD and ASMC+DOB on a 0.3 s trajectory (one evaluation per gain); the gains as written give the
    reported rms in a fresh run, the default's rms is the generated controller's, and every bound holds."""
    scenario = load_scenario(SCENARIO) | {"tuning": TINY}
    document = tuning.tune(backend, scenario, ("pd", "asmc_dob"))
    tuned_trajectory = tuning.tuning_scenario(scenario)
    trajectory = tuned_trajectory["trajectory"]
    p = backend.params
    stroke = p.beta * move_height(p, trajectory) / p.N_g
    omega_b = document["procedure"]["bandwidth_bound_rad_s"]
    for variant, row in document["controllers"].items():
        params = dataclasses.replace(p, **json.loads(json.dumps(row["gains"])))
        fresh = free_space_metrics(simulate_free_space(backend, tuned_trajectory, variant, params=params),
                                   trajectory, stroke)
        assert fresh["rms_mm"] == pytest.approx(row["tuning_rms_mm"], rel=1e-12)
        default = free_space_metrics(simulate_free_space(backend, tuned_trajectory, variant), trajectory, stroke)
        assert default["rms_mm"] == pytest.approx(row["default_tuning_rms_mm"], rel=1e-12)
        assert row["tuning_rms_mm"] <= row["default_tuning_rms_mm"]
        assert tuning.fastest_pole(params, variant) <= omega_b
        assert row["tuning_peak_voltage"] <= document["procedure"]["voltage_budget_V"]
        assert row["runs"] >= 2  # the defaults and at least one other candidate were simulated
    assert document["controllers"]["asmc_dob"]["multipliers"].keys() == set(tuning.SEARCH_SPACE["asmc_dob"])


def test_mismatch_draws_are_seeded_and_differ() -> None:
    scenario = load_scenario(SCENARIO)
    first = tuning.mismatch_draw(scenario, np.random.default_rng(3))
    again = tuning.mismatch_draw(scenario, np.random.default_rng(3))
    other = tuning.mismatch_draw(scenario, np.random.default_rng(4))
    assert first == again
    assert first["mismatch"] != other["mismatch"]
    assert scenario == load_scenario(SCENARIO)  # the scenario itself is not changed
    assert 0.0 <= first["mismatch"]["hysteresis"] <= 0.3


def test_an_unknown_tuning_setting_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"tuning\.speed"):
        tuning.settings({"tuning": {"speed": 3}})
    with pytest.raises(ScenarioError, match="voltage_budget_fraction"):
        tuning.settings({"tuning": {"voltage_budget_fraction": 1.5}})
    assert tuning.settings({"tuning": {"budget": 3}})["budget"] == 3


def test_gains_file_is_reused_and_a_foreign_file_is_refused(tmp_path: Path, monkeypatch) -> None:
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(SCENARIO.read_text() + "\n[tuning]\nbudget = 1\ndraws = 0\n[tuning.trajectory]\n"
                        "duration = 0.3\nmove_start = 0.02\nmove_time = 0.15\nsine_start = 0.2\n")
    gains = tmp_path / "gains.json"
    document, runs = tuning.tune_command(REFERENCE, scenario, gains, controllers=("pd",))
    written = gains.read_bytes()
    assert json.loads(written)["format"] == tuning.FILE_MARKER
    assert set(runs) == {"pd"} and document["evaluation_tuned"]["draws"] == 0

    def no_search(*args, **kwargs):
        raise AssertionError("the gains file matched: no search expected")

    monkeypatch.setattr(tuning, "tune", no_search)
    tuning.tune_command(REFERENCE, scenario, gains, controllers=("pd",))
    assert gains.read_bytes() == written
    foreign = tmp_path / "notes.json"
    foreign.write_text("my notes\n")
    with pytest.raises(HardwareError, match="--gains"):
        tuning.tune_command(REFERENCE, scenario, foreign, controllers=("pd",))
    assert foreign.read_text() == "my notes\n"


def test_cli_refuses_a_foreign_gains_file_in_one_line(tmp_path: Path) -> None:
    foreign = tmp_path / "notes\nfile.json"
    foreign.write_text("[1, 2]")
    result = subprocess.run([seca_executable(), "simulate", "tune", "--gains", str(foreign)], capture_output=True,
                            text=True, timeout=120, check=False)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "--gains" in result.stderr
    assert "Traceback" not in result.stderr
    assert foreign.read_text() == "[1, 2]"


def test_bandwidth_bound_is_the_stated_rule(module) -> None:
    p = module.DEFAULT_PARAMS
    assert tuning.bandwidth_bound(p) == pytest.approx(min(250.0, math.sqrt(15000.0 / 0.02) / 4))
    assert tuning.fastest_pole(p, "asmc_dob") <= tuning.bandwidth_bound(p)


def test_cli_tune_refuses_the_c_backend_in_one_line() -> None:
    result = subprocess.run([seca_executable(), "simulate", "tune", "--backend", "c"], capture_output=True, text=True,
                            timeout=120, check=False)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "--backend" in result.stderr and "Traceback" not in result.stderr


def test_tuning_is_deterministic_and_the_voltage_budget_binds(backend: Backend) -> None:
    """The same inputs give the same document; a budget below the defaults' peak voltage leaves no candidate
    within bounds, which the result says (the check can fail: with the usual budget it is within bounds)."""
    scenario = load_scenario(SCENARIO) | {"tuning": TINY}
    first = tuning.tune(backend, scenario, ("pd",))
    assert tuning.tune(backend, scenario, ("pd",)) == first
    assert first["controllers"]["pd"]["within_bounds"]
    starved = load_scenario(SCENARIO) | {"tuning": TINY | {"voltage_budget_fraction": 0.01}}
    row = tuning.tune(backend, starved, ("pd",))["controllers"]["pd"]
    assert not row["within_bounds"] and row["multipliers"] == {"lambda": 1.0, "K": 1.0}
