"""Batched simulation of a sweep's units (simulation/batch/): a unit's numbers do not depend on the batch it
runs in, the batch equals the loop of single-unit runs, and both equal `seca simulate` on the unit's files."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import require_tool
from seca.files.paths import REPO_ROOT
from seca.simulation.batch.lanes import lanes_source
from seca.simulation.batch.run import run_units, run_units_loop
from seca.simulation.batch.step import _agrees, _LanesStep, _MappedStep, compiled_step
from seca.simulation.batch.units import single_unit_hardware, write_unit
from seca.simulation.sweep.file import load_sweep
from seca_command import seca_executable
from small_sweep import HARDWARE, TOLERANCES, make_sweep, short_scenario


@pytest.fixture(scope="module")
def spec(tmp_path_factory: pytest.TempPathFactory):
    return load_sweep(make_sweep(tmp_path_factory.mktemp("sweep")))


@pytest.fixture(scope="module")
def batch(spec) -> dict[str, np.ndarray]:
    return run_units(spec, range(8))


def same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    """Bit for bit (NaN equal to NaN: a run that does not settle)."""
    assert list(a) == list(b)
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=a[name].dtype.kind == "f"), name


def test_columns(spec, batch) -> None:
    assert list(batch)[:1 + len(spec.parameter_names())] == ["unit", *spec.parameter_names()]
    for name in ("free_space.stroke_rms_mm", "free_space.stroke_max_mm", "free_space.peak_voltage_v",
                 "refused", "spec.stroke_rms_max_mm", "passed"):
        assert len(batch[name]) == 8, name
    assert np.array_equal(batch["unit"], np.arange(8))
    assert np.all((batch["free_space.stroke_rms_mm"] > 0.005) & (batch["free_space.stroke_rms_mm"] < 0.1))
    assert np.array_equal(batch["passed"], batch["free_space.stroke_rms_mm"] <= 0.035)
    # the tolerances act: the units differ from each other
    assert len(set(batch["free_space.stroke_rms_mm"])) == 8


def test_batching_does_not_couple_units(spec, batch) -> None:
    """Units 0..7 as one batch, as [0..3] + [4..7], alone and in another order: bit for bit the same rows (the
    batch is elementwise IEEE arithmetic per column: the mapped RK4 evaluates each column by the same code)."""
    halves = [run_units(spec, range(4)), run_units(spec, range(4, 8))]
    same(batch, {name: np.concatenate([h[name] for h in halves]) for name in batch})
    for unit in range(8):
        same({name: column[unit:unit + 1] for name, column in batch.items()}, run_units(spec, [unit]))
    backwards = run_units(spec, [3, 1])
    same({name: column[[3, 1]] for name, column in batch.items()}, backwards)


def test_batch_equals_the_loop_of_single_unit_runs(spec, batch) -> None:
    """The batch route against simulate_free_space unit by unit (the single-unit loop): bit for bit."""
    same(batch, run_units_loop(spec, range(8)))


def test_the_check_can_fail(spec, batch) -> None:
    """The comparison sees a difference of one unit's draw: another seed gives other numbers."""
    other = run_units(dataclasses.replace(spec, seed=12), range(2))
    assert not np.array_equal(other["free_space.stroke_rms_mm"], batch["free_space.stroke_rms_mm"][:2])


def test_unit_files_rerun_with_seca_simulate(spec, batch, tmp_path: Path) -> None:
    """Unit 6 written as files and run by `seca simulate free-space --json`: the same metrics as the batch, bit
    for bit (same plant, controller and metric code; JSON keeps a float's repr exactly)."""
    hardware, scenarios = write_unit(spec, 6, tmp_path)
    result = subprocess.run([seca_executable(), "simulate", "free-space", "--hardware", str(hardware), "--scenario",
                             str(scenarios["free_space"]), "--json"], capture_output=True, text=True, check=True)
    document = json.loads(result.stdout)["controllers"]["asmc_dob"]
    assert document["rms_mm"] == batch["free_space.stroke_rms_mm"][6]
    assert document["max_mm"] == batch["free_space.stroke_max_mm"][6]
    assert document["peak_voltage"] == batch["free_space.peak_voltage_v"][6]
    assert document["motor_rms_mm"] == batch["free_space.motor_rms_mm"][6]
    text, _ = single_unit_hardware(spec, 6)
    assert text == HARDWARE.read_text(encoding="utf-8")  # shared mode: the nominal hardware file


def test_unit_scenario_carries_the_draw(spec) -> None:
    _, scenarios = single_unit_hardware(spec, 2)
    from seca.simulation.sweep.file import draw_unit

    drawn = draw_unit(spec, 2)
    scenario = scenarios["free_space"]
    assert scenario["mismatch"]["k_p_factor"] == drawn["k_p"]
    assert scenario["mismatch"]["J_m_factor"] == 1.15 * drawn["J_m"]
    assert scenario["plant"]["winding_temperature"] == drawn["temperature_c"]
    assert scenario["plant"]["kiss_point_offset_fraction"] == pytest.approx(1.03 * drawn["gap"] - 1.0)
    assert spec.scenario_tables["free_space"]["mismatch"].get("k_p_factor") is None  # the sweep's is untouched


ENGAGEMENT = REPO_ROOT / "examples" / "scenarios" / "engagement.toml"
#: a shorter engagement than the shipped 9 s (approach 0.3 s, slip-ready to 0.8 s, engage to 2.0 s)
SHORT_ENGAGEMENT = {"duration": 2.0, "approach_end": 0.3, "engage_start": 0.8}


def inline_engagement(document: dict, tables: tuple[str, ...]) -> str:
    """The scenario document's ``tables`` as the inline tables of a sweep file's engagement scenario."""
    lines = []
    for table in tables:
        lines.append(f"[scenario.engagement.{table}]")
        lines += [f"{key} = {value!r}".replace("'", '"') for key, value in document[table].items()]
    return "\n".join(lines) + "\n"


def engagement_sweep_file(path: Path, mode: str, spec_items: str, scenario: str, extra: str = "") -> Path:
    """A sweep of 4 units of the reference hardware over TOLERANCES, the engagement scenario inline."""
    path.write_text(f'hardware = "{HARDWARE}"\nsamples = 4\nseed = 11\nmode = "{mode}"\nscenarios = ["engagement"]\n'
                    + extra + TOLERANCES.replace("stroke_rms_max_mm = 0.035", spec_items) + scenario,
                    encoding="utf-8")
    return path


def engagement_sweep(folder: Path, mode: str) -> Path:
    document = tomllib.loads(ENGAGEMENT.read_text(encoding="utf-8"))
    document["trajectory"].update(SHORT_ENGAGEMENT)
    return engagement_sweep_file(folder / f"engagement-{mode}.toml", mode,
                                 "force_error_max_percent = 30.0\nmu_error_max_percent = 10.0",
                                 inline_engagement(document, ("trajectory", "mismatch", "disturbance", "plant")))


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["shared", "per_unit"])
def test_engagement_batch_equals_the_loop(tmp_path: Path, mode: str) -> None:
    """Engagement (modes, mu_hat, the reference through Phi(mu_hat), mu(slip, T) per unit) batched against the
    single-unit simulate_engagement, shared and per-unit controllers: bit for bit."""
    spec = load_sweep(engagement_sweep(tmp_path, mode))
    batch = run_units(spec, range(3))
    same(batch, run_units_loop(spec, range(3)))
    assert np.all(batch["engagement.force_error_rms_percent"] > 1.0)
    assert np.all((batch["engagement.mu_hat_final"] >= 0.2) & (batch["engagement.mu_hat_final"] <= 0.45))
    spec_met = (batch["engagement.force_error_rms_percent"] <= 30.0) & (batch["engagement.mu_error_percent"] <= 10.0)
    assert np.array_equal(batch["passed"], spec_met)


RIG = REPO_ROOT / "examples" / "scenarios" / "engagement_rig.toml"


def driveline_sweep(folder: Path, objective: str, mode: str = "shared") -> Path:
    """The rig's engagement (a [driveline]) shortened to 3 s, the torque current's noise on, as a sweep of 4 units
    with the clutch engineer's spec items and a wear range."""
    document = tomllib.loads(RIG.read_text(encoding="utf-8"))
    document["trajectory"].update({"duration": 3.0, "approach_end": 0.3, "engage_start": 0.8})
    document["driveline"].update({"current_noise": 0.05, "sensor_seed": 7.0})
    spec_items = ("held_torque_error_max_percent = 5.0\nmu_error_in_slip_max_percent = 5.0\n"
                  "torque_error_rms_max_percent = 60.0\nlockup_jerk_max_rad_s3 = 5000.0")
    scenario = inline_engagement(document, ("trajectory", "mismatch", "disturbance", "plant", "driveline"))
    return engagement_sweep_file(folder / f"driveline-{objective}-{mode}.toml", mode, spec_items, scenario,
                                 f'objective = "{objective}"\n[wear]\nlow = 0.0\nhigh = 0.3\n')


@pytest.mark.slow
@pytest.mark.parametrize(("objective", "mode"), [("paper", "shared"), ("torque", "shared"), ("torque", "per_unit")])
def test_driveline_engagement_batch_equals_the_loop(tmp_path: Path, objective: str, mode: str) -> None:
    """Engagement on a driveline (the shafts, the lining heated by the pack, the sensors with each unit's own
    current noise, for ``torque`` the torque layer) batched against the single-unit simulate_engagement: bit for
    bit, the clutch engineer's metrics included; the drawn wear reaches the plant (another wear, other numbers)."""
    spec = load_sweep(driveline_sweep(tmp_path, objective, mode))
    assert spec.driveline and spec.objective == objective and spec.parameter_names()[-1] == "wear_mm"
    # each unit its own current noise (a seed of (sweep seed, index)): the batch draws one generator per unit
    assert len({single_unit_hardware(spec, i)[1]["engagement"]["driveline"]["sensor_seed"] for i in range(3)}) == 3
    batch = run_units(spec, range(3))
    same(batch, run_units_loop(spec, range(3)))
    assert np.all((batch["wear_mm"] >= 0.0) & (batch["wear_mm"] <= 0.3))
    for name in ("held_torque_error_percent", "torque_error_rms_percent", "dissipated_energy_J"):
        assert np.all(np.isfinite(batch[f"engagement.{name}"])) and np.all(batch[f"engagement.{name}"] >= 0.0), name
    assert np.array_equal(batch["engagement.held_torque_error_percent"],
                          np.abs(batch["engagement.torque_offset_percent"]))
    met = ((batch["engagement.held_torque_error_percent"] <= 5.0)
           & (batch["engagement.mu_error_in_slip_percent"] <= 5.0)
           & (batch["engagement.torque_error_rms_percent"] <= 60.0)
           & (batch["engagement.lockup_jerk_rad_s3"] <= 5000.0))  # NaN (no lock-up) fails the jerk item
    assert np.array_equal(batch["passed"], met)
    worn = run_units(dataclasses.replace(spec, wear=(0.6, 0.6)), range(1))
    assert worn["engagement.torque_offset_percent"][0] != batch["engagement.torque_offset_percent"][0]


@pytest.mark.slow
def test_engagement_unit_files_rerun_with_seca_simulate(tmp_path: Path) -> None:
    """A per-unit engagement unit written as files and run by `seca simulate engagement --json`: the same force
    error, mu_hat and identifiability as the batch, bit for bit."""
    spec = load_sweep(engagement_sweep(tmp_path, "per_unit"))
    batch = run_units(spec, [2])
    hardware, scenarios = write_unit(spec, 2, tmp_path)
    result = subprocess.run([seca_executable(), "simulate", "engagement", "--hardware", str(hardware), "--scenario",
                             str(scenarios["engagement"]), "--json"], capture_output=True, text=True, check=True)
    row = json.loads(result.stdout)["runs"][0]
    assert row["requested_force_rms_error_percent"] == batch["engagement.force_error_rms_percent"][0]
    assert row["mu_hat_final"] == batch["engagement.mu_hat_final"][0]
    assert row["mu_error_percent"] == batch["engagement.mu_error_percent"][0]
    assert row["mu_identifiable"] == batch["engagement.mu_identifiable"][0]


def test_per_unit_controllers_equal_their_generation(tmp_path: Path) -> None:
    """per_unit: the batch's array-valued Params equal each unit's own generated module (the loop generates every
    unit's hardware file with the real pipeline), bit for bit; the unit's file holds its measured values; and the
    shared controller gives other numbers (the check can fail)."""
    spec = load_sweep(make_sweep(tmp_path, "per_unit"))
    batch = run_units(spec, range(3))
    same(batch, run_units_loop(spec, range(3)))
    text, _ = single_unit_hardware(spec, 1)
    from seca.simulation.sweep.file import draw_unit

    assert tomllib.loads(text)["plate"]["k_p"] == 4.0e6 * draw_unit(spec, 1)["k_p"]
    shared = run_units(dataclasses.replace(spec, mode="shared", calibrated=()), range(3))
    assert not np.array_equal(shared["free_space.stroke_rms_mm"], batch["free_space.stroke_rms_mm"])


def test_per_unit_measurement_error(tmp_path: Path) -> None:
    """A measurement error: the unit's file holds the true value times its measurement factor, the plant stays the
    true unit (file x true / measured), and the batch still equals the generation of each unit's file."""
    errors = "[per_unit]\nmeasurement_error = {R_m = 0.02, gap = 0.01, k_p = 0.03}\n"
    path = make_sweep(tmp_path, "per_unit")
    path.write_text(path.read_text(encoding="utf-8") + errors, encoding="utf-8")
    spec = load_sweep(path)
    assert spec.parameter_names()[-3:] == ("k_p_measurement", "gap_measurement", "R_m_measurement")
    from seca.simulation.sweep.file import draw_unit

    drawn = draw_unit(spec, 1)
    text, scenarios = single_unit_hardware(spec, 1)
    assert tomllib.loads(text)["motor"]["R_m"] == 0.6 * (drawn["R_m"] * drawn["R_m_measurement"])
    assert scenarios["free_space"]["mismatch"]["R_m_factor"] == 1.0 / drawn["R_m_measurement"]
    assert 0.6 * drawn["R_m"] * drawn["R_m_measurement"] / drawn["R_m_measurement"] == pytest.approx(
        0.6 * drawn["R_m"], rel=1e-15)
    batch = run_units(spec, range(2))
    same(batch, run_units_loop(spec, range(2)))
    ideal = run_units(dataclasses.replace(spec, measurement_error={}), range(2))
    assert not np.array_equal(ideal["free_space.stroke_rms_mm"], batch["free_space.stroke_rms_mm"])


def test_per_unit_refuses_a_unit_seca_generate_refuses(tmp_path: Path) -> None:
    """A unit whose measured free stroke (0.05 mm) is below the plausible range is refused by both routes: NaN
    metrics, refused, not passed; the other units run."""
    path = tmp_path / "refuse.toml"
    path.write_text(f'hardware = "{HARDWARE}"\nsamples = 4\nseed = 2\nmode = "per_unit"\n'
                    "[tolerances.gap]\ndistribution = 'choice'\nrelative = false\nvalues = [-1.95e-3, 0.0]\n"
                    + short_scenario(), encoding="utf-8")
    spec = load_sweep(path)
    batch = run_units(spec, range(4))
    assert batch["refused"].any() and not batch["refused"].all()
    assert np.array_equal(batch["refused"], batch["gap"] < 0.5)
    assert np.all(np.isnan(batch["free_space.stroke_rms_mm"][batch["refused"]]))
    assert not batch["passed"][batch["refused"]].any()
    same(batch, run_units_loop(spec, range(4)))


def test_compiled_plant_is_the_virtual_machine_bit_for_bit() -> None:
    """The plant's RK4 compiled for blocks of units equals CasADi's virtual machine (the single-unit plant's
    evaluator) bit for bit, signs of zero included, on a spread of states and at rest; the check sees a different
    step (10 substeps instead of 20)."""
    require_tool("gcc")
    compiled = compiled_step(20)
    assert isinstance(compiled, _LanesStep)
    assert _agrees(compiled, _MappedStep(20), units=261)  # 261: a last block of 5 units of 8
    assert not _agrees(compiled, _MappedStep(10))


@pytest.mark.slow
def test_compiled_plant_is_cached_and_a_tampered_library_is_rebuilt(tmp_path: Path) -> None:
    """The block plant's library is kept in seca's private cache (XDG_CACHE_HOME/seca/plant-lanes): a second
    process loads it; one whose bytes no longer match the recorded sha256 is rebuilt, not loaded."""
    require_tool("gcc")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    probe = "from seca.simulation.batch.step import compiled_step; print(type(compiled_step(20)).__name__)"

    def run() -> str:
        out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
        return out.stdout.split()[0]

    assert run() == "_LanesStep"
    folder = tmp_path / "seca" / "plant-lanes"
    library = next(folder.glob("*.so"))
    assert oct(library.stat().st_mode & 0o777) == "0o700" and oct(folder.stat().st_mode & 0o777) == "0o700"
    built = library.stat().st_mtime_ns
    assert run() == "_LanesStep" and library.stat().st_mtime_ns == built  # loaded, not rebuilt
    with library.open("ab") as stream:
        stream.write(b"tampered")
    assert run() == "_LanesStep"
    record = library.with_suffix(".sha256").read_text().strip()
    assert hashlib.sha256(library.read_bytes()).hexdigest() == record and b"tampered" not in library.read_bytes()


def test_lanes_source_refuses_unknown_statements() -> None:
    """The block C is made from CasADi's statement forms only; another form is refused (the plant then runs on
    the virtual machine)."""
    with pytest.raises(ValueError, match="unexpected line"):
        lanes_source("static int casadi_f0(const casadi_real** arg) {\n  a00=foo[1];\n  return 0;\n}\n")


