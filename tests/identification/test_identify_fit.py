"""`seca identify fit` (issue 16, items 2-3): the uncertainty model, the identifiability rule, the identified file,
bad input, and known-truth fits of logs the virtual rig simulated.

The truth (:data:`TRUTH_FACTORS`) differs from the draft (the reference hardware) by 20-30 % in every value the
fit identifies; the values held by design (L_m, J_a, k_a, the plate's friction) and the static/Coulomb ratio are
the draft's in the truth too, so the model can represent the truth exactly (docs/identify.md gives the bias when
they differ). The rig runs with its effects off and no hysteresis (the plant of the paper's model), encoder
quantization, current and force noise.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from seca.derivation.defaults import load_hardware, parse_hardware
from seca.errors import IdentificationError
from seca.files import paths
from seca.identification.estimator import Fit
from seca.identification.fit import records_from_logs, summarize
from seca.identification.identified_file import identified_toml
from seca.identification.model import FIT_KEYS
from seca.identification.uncertainty import covariance, unidentifiable
from seca_command import seca_executable

DRAFT = paths.REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"
#: the truth: the draft's values times these (the static level with the Coulomb level, k_m with k_t)
TRUTH_FACTORS = {"R_m": 1.25, "k_t": 0.8, "k_m": 0.8, "J_m": 1.2, "T_coulomb_m": 1.3, "T_static_m": 1.3,
                 "k_p": 0.75, "gap": 1.2}
FREE_SPACE = ("steps_low", "steps_high", "chirp")


def _seca(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([seca_executable(), *args], capture_output=True, text=True, check=False, cwd=cwd, timeout=900)


# --- the uncertainty and the identifiability rule --------------------------------------------------------------

def test_covariance_is_the_spread_of_linear_least_squares_estimates() -> None:
    """(J^T J)^-1 for a unit-variance linear model against the empirical covariance of 4000 least-squares fits."""
    rng = np.random.default_rng(3)
    design = rng.standard_normal((60, 3)) @ np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.3], [0.0, 0.0, 0.2]])
    estimates = np.array([np.linalg.lstsq(design, rng.standard_normal(60), rcond=None)[0] for _ in range(4000)])
    empirical = np.cov(estimates.T)
    assert np.allclose(covariance(design), empirical, rtol=0.1, atol=0.1 * np.abs(empirical).max())


def test_a_direction_in_the_null_space_is_not_identifiable() -> None:
    """Two columns equal (R_m and k_t act only as their ratio) and one zero (no force ramp): k_t, first in the
    order of FIX_FIRST, and k_p are held; the rest stays; and a well-conditioned Jacobian holds nothing."""
    rng = np.random.default_rng(1)
    base = rng.standard_normal((200, 2)) * 10.0
    jacobian = np.column_stack([base[:, 0], base[:, 0], base[:, 1], np.zeros(200)])
    held = unidentifiable(jacobian, ("R_m", "k_t", "J_m", "k_p"))
    assert set(held) == {"k_t", "k_p"} and held["k_p"] == np.inf
    assert unidentifiable(rng.standard_normal((200, 4)) * 10.0, ("R_m", "k_t", "J_m", "k_p")) == {}
    weak = np.column_stack([base, rng.standard_normal(200) * 0.01])  # sigma 0.7 > 25 %
    assert set(unidentifiable(weak, ("R_m", "J_m", "b_viscous_m"))) == {"b_viscous_m"}


# --- the identified file ---------------------------------------------------------------------------------------

def _synthetic_result(name: str) -> object:
    """A FitResult of three fitted fields and one experiment named ``name`` (the writer's input, no fit run)."""
    draft = dict(load_hardware(DRAFT).values)
    fields = ("R_m", "k_t", "T_coulomb_m")
    theta = np.log([1.2, 0.9, 1.1])
    jacobian = np.eye(3) * 100.0
    fit = Fit(fields, theta, covariance(jacobian), {(name, "encoder"): 0.3}, {(name, "encoder"): np.zeros(3)},
              {"b_viscous_m": 0.5}, jacobian)
    return summarize(draft, [], fit, tuple(f for _, f in FIT_KEYS), {"k_m": "motor.k_m", "T_static_m":
                                                                       "motor.T_static"})


def test_identified_file_replaces_each_value_and_comments_it() -> None:
    hostile = 'x\n[motor]\nR_m = 1 # "\u202e'
    result = _synthetic_result(hostile)
    draft_text = DRAFT.read_text(encoding="utf-8")
    text = identified_toml(draft_text, result)
    assert len(text.splitlines()) == len(draft_text.splitlines()) + 1  # the banner only: the name cannot break out
    text = text.split("\n", 1)[1]
    parsed = parse_hardware(text, "identified.toml")
    draft = load_hardware(DRAFT)
    assert parsed["R_m"] == pytest.approx(draft["R_m"] * 1.2, rel=1e-6)
    assert parsed["k_m"] == pytest.approx(draft["k_m"] * 0.9, rel=1e-6)  # follows k_t
    assert parsed["T_static_m"] == pytest.approx(draft["T_static_m"] * 1.1, rel=1e-6)
    assert parsed["b_viscous_m"] == draft["b_viscous_m"]
    lines = dict(zip(draft_text.splitlines(), text.splitlines(), strict=True))
    r_line = next(line for line in text.splitlines() if line.startswith("R_m ="))
    assert "# identified: 0.72 \u00b1 0.0072 ohm (1\u03c3)" in r_line and "\\x0a" in r_line and "\n" not in r_line
    assert "\u202e" not in text
    b_line = next(line for line in text.splitlines() if line.startswith("b_viscous ="))
    assert b_line.startswith("b_viscous = 1.0e-5  # not identified from these logs: draft value kept")
    rewritten = ("R_m", "k_m", "k_t", "T_static", "T_coulomb", "b_viscous", "L_m", "J_m", "k_a", "J_a", "k_p", "gap")
    untouched = [d for d in lines if d.split("=")[0].strip() not in rewritten]
    assert all(lines[d] == d for d in untouched)


def test_a_draft_with_dotted_keys_is_refused_with_the_key() -> None:
    """A valid draft that writes [motor] as dotted keys (motor.R_m = ...) is refused, naming the key."""
    lines, in_motor = [], False
    for line in DRAFT.read_text(encoding="utf-8").splitlines():
        if line.startswith("["):
            in_motor = line.startswith("[motor]")
            if in_motor:
                continue
        lines.append(f"motor.{line}" if in_motor and "=" in line else line)
    text = "\n".join(lines) + "\n"
    assert parse_hardware(text, "dotted.toml")["R_m"] == 0.6  # a valid hardware file
    with pytest.raises(IdentificationError, match=r"^motor\.[A-Za-z_]+: .*\(rule: one `key = value` line"):
        identified_toml(text, _synthetic_result("steps"))


# --- bad input -------------------------------------------------------------------------------------------------

def test_bad_input_is_one_line_and_exit_2(tmp_path: Path) -> None:
    cases = [
        (["--logs", str(tmp_path / "missing\nfolder")], "a folder"),
        (["--logs", str(tmp_path), "--bootstrap", "-1"], "--bootstrap"),
        (["--logs", str(tmp_path), "--substeps", "0"], "--substeps"),
    ]
    for extra, text in cases:
        out = tmp_path / "identified.toml"
        result = _seca("identify", "fit", "--hardware", str(DRAFT), "--out", str(out), *extra)
        assert result.returncode == 2, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1 and text in result.stderr
        assert "Traceback" not in result.stderr and not out.exists()


def test_records_take_the_start_and_mu_from_the_plan() -> None:
    log = SimpleNamespace(entry={"conditions": {"start_counts_from_open_stop": 100, "mu": 0.0}}, resolution=1e-3,
                          sample_time=1e-3, voltage=np.zeros(5), counts=np.zeros(5, dtype=np.int64), current=None,
                          force=np.ones(5))
    (record,) = records_from_logs({"ramp": log})
    assert record.start_angle == pytest.approx(0.1) and record.mu == 0.0 and record.channels() == ("encoder",
                                                                                                     "force")
    with pytest.raises(IdentificationError, match="no log"):
        records_from_logs({})


# --- known truth -------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rig_logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """(plan folder, true hardware file, log folder of the free-space experiments) for seed 0."""
    from seca.identification.design import plan_from_hardware
    from seca.identification.plan_file import write_plan
    from seca.identification.rig import run_rig
    from seca.identification.scaled_truth import scaled_hardware_text

    root = tmp_path_factory.mktemp("identify")
    plan = root / "plan"
    write_plan(plan_from_hardware(DRAFT), plan)
    truth = root / "truth.toml"
    truth.write_text(scaled_hardware_text(load_hardware(DRAFT).values, TRUTH_FACTORS), encoding="utf-8")
    logs = root / "logs"
    run_rig(plan, truth, logs, seed=0, effects={}, hysteresis=0.0)
    subset = root / "free_space_logs"
    subset.mkdir()
    for name in ("plan.json", *(f"{e}.csv" for e in FREE_SPACE)):
        shutil.copy(logs / name, subset / name)
    return plan, truth, subset


@pytest.fixture(scope="module")
def identified_free_space(rig_logs: tuple[Path, Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``seca identify fit`` of the free-space logs: the identified file (its report beside it)."""
    out = tmp_path_factory.mktemp("fit") / "identified.toml"
    result = _seca("identify", "fit", "--hardware", str(DRAFT), "--logs", str(rig_logs[2]), "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


@pytest.mark.slow
def test_known_truth_free_space_fit_and_the_file_generates(rig_logs: tuple[Path, Path, Path],
                                                          identified_free_space: Path, tmp_path: Path) -> None:
    """The free-space experiments (voltage pulses at two levels and the chirp, current logged): R_m, k_t, J_m and
    the Coulomb level, 20-30 % off in the draft, within 2 sigma (the sigma of the file's comment) and 1 % of the
    truth (measured on seed 0: at most 0.77 %, k_t, inside its sigma); k_p and the gap, which
    only the force ramp informs, reported as not identified and kept at the draft's values; the identified file
    passes seca validate and seca generate unchanged, and the report is written."""
    out = identified_free_space
    identified, truth, draft = load_hardware(out), load_hardware(rig_logs[1]), load_hardware(DRAFT)
    text = out.read_text(encoding="utf-8")
    for key, field in (("R_m", "R_m"), ("k_t", "k_t"), ("J_m", "J_m"), ("T_coulomb", "T_coulomb_m")):
        line = next(line for line in text.splitlines() if line.startswith(f"{key} ="))
        sigma = float(re.search(r"# identified: \S+ \u00b1 (\S+) ", line).group(1))
        assert abs(identified[field] - truth[field]) <= 2 * sigma, (field, identified[field], truth[field], sigma)
        assert identified[field] == pytest.approx(truth[field], rel=0.01), field
        assert abs(identified[field] / draft[field] - 1) > 0.15  # it moved from the draft
    for key in ("k_p", "gap"):
        assert identified[key] == draft[key]
        line = next(line for line in text.splitlines() if line.startswith(f"{key} ="))
        assert "not identified from these logs: draft value kept" in line
    assert "R_m = " in text and "# identified: " in text
    report = out.parent / "identified-report"
    assert (report / "report.md").is_file() and (report / "report-residuals-01.png").is_file()
    assert _seca("validate", "--hardware", str(out)).returncode == 0
    generated = _seca("generate", "--hardware", str(out), "--out", str(tmp_path / "build"))
    assert generated.returncode == 0, generated.stderr


def _free_space_against(controller_file: Path, truth_file: Path, scenario: Path) -> dict[str, float]:
    """The stroke rms (mm) of every free-space controller generated from ``controller_file`` on the plant of the
    true file (the scenario's mismatch and effects on top of the truth's values)."""
    from seca.identification.model import hardware_namespace
    from seca.simulation import experiments

    truth = load_hardware(truth_file).values
    original = experiments.plant_parameters

    def true_plant(params: object, *args: object, **kwargs: object) -> object:
        return original(hardware_namespace(truth, truth["T_s"]), *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(experiments, "plant_parameters", true_plant)
        document, _ = experiments.free_space(controller_file, scenario)
    return {name: row["rms_mm"] for name, row in document["controllers"].items()}


@pytest.mark.slow
def test_the_identified_controller_tracks_like_the_true_files(rig_logs: tuple[Path, Path, Path],
                                                             identified_free_space: Path, tmp_path: Path) -> None:
    """Free space (the shipped scenario with its effects, a 1.2 mm move so that every file moves alike), on the
    true plant: each controller generated from the identified file within 5 % of the stroke rms of the same
    controller generated from the true file (measured: 0.1-2.7 %, ASMC+DOB 0.6 %); the draft's PD and SMC are more
    than 10 % off (measured 32 % and 15 %: the check can fail; ASMC+DOB is robust to the draft, 2.5 %)."""
    scenario = tmp_path / "free_space.toml"
    text = (paths.REPO_ROOT / "examples" / "scenarios" / "free_space.toml").read_text(encoding="utf-8")
    scenario.write_text(text.replace("stroke_fraction = 0.75 ", "stroke = 1.2e-3 "), encoding="utf-8")
    truth = rig_logs[1]
    rms = {name: _free_space_against(path, truth, scenario)
           for name, path in (("truth", truth), ("identified", identified_free_space), ("draft", DRAFT))}
    for name, value in rms["truth"].items():
        assert rms["identified"][name] == pytest.approx(value, rel=0.05), (name, rms)
    for name in ("pd", "smc"):
        assert abs(rms["draft"][name] / rms["truth"][name] - 1) > 0.10, (name, rms)


#: the coverage check: seeds of the rig's noise, and the experiment they fit (one, to keep CI time)
COVERAGE_SEEDS = range(1, 7)


@pytest.mark.slow
@pytest.mark.minutes
def test_coverage_of_the_stated_sigma_over_seeds(rig_logs: tuple[Path, Path, Path], tmp_path: Path) -> None:
    """6 seeds of the rig's noise, the `steps_high` pulses alone (current logged), each fitted from the draft 20-30
    % off: of the 24 estimates of R_m, k_t, J_m and T_coulomb at least 85 % lie within 2 sigma of the truth
    (measured: 24 of 24, rms of (estimate - truth)/sigma 0.8; 32 of 32 over 8 seeds), the sigma is not inflated
    beyond use (that rms is above 0.3), and every estimate is within 0.3 % of the truth (measured at most
    0.12 %). Without the restarts' spread in sigma, 2 sigma held 0-33 % of the time (docs/identify.md)."""
    from seca.identification.fit import fit_records
    from seca.identification.logs import read_logs
    from seca.identification.rig import run_rig

    plan, truth_path, _ = rig_logs
    truth, draft = load_hardware(truth_path), dict(load_hardware(DRAFT).values)
    z, errors = [], []
    for seed in COVERAGE_SEEDS:
        logs = tmp_path / f"logs{seed}"
        run_rig(plan, truth_path, logs, seed=seed, effects={}, hysteresis=0.0)
        records = [r for r in records_from_logs(read_logs(logs)) if r.name == "steps_high"]
        result = fit_records(draft, records, draft["encoder_resolution"])
        for field in ("R_m", "k_t", "J_m", "T_coulomb_m"):
            estimate = result.estimates[field]
            assert estimate.held is None, field
            z.append((estimate.value - truth[field]) / estimate.sigma)
            errors.append(abs(estimate.value / truth[field] - 1))
    z = np.array(z)
    assert np.mean(np.abs(z) <= 2.0) >= 0.85, z
    assert np.sqrt(np.mean(z**2)) > 0.3, z
    assert max(errors) < 3e-3, errors


def test_the_report_goes_to_its_folder_escaped(tmp_path: Path) -> None:
    """--report DIR: report.md and report.html there, the identified file at --out; a hostile experiment name is an
    escaped literal in both (no raw markup, no new Markdown line)."""
    from seca.identification.writer import write_outputs

    hostile = "<script>alert(1)</script>\n# x|y"
    out = tmp_path / "identified.toml"
    written = write_outputs(out, tmp_path / "report", DRAFT.read_text(encoding="utf-8"), _synthetic_result(hostile))
    assert out in written and (tmp_path / "report" / "report.md").is_file()
    html_text = (tmp_path / "report" / "report.html").read_text(encoding="utf-8")
    markdown = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "<script>" not in html_text and "\\x3cscript\\x3e" in html_text
    assert "<th>estimate (1 sigma)</th>" in html_text  # seca's own headers as written (was estimate \\x281 sigma\\x29)
    assert "<script>" not in markdown and "\n# x" not in markdown
    assert parse_hardware(out.read_text(encoding="utf-8"), "identified.toml")["R_m"] == pytest.approx(0.72)


def test_block_bootstrap_resamples_whole_blocks_deterministically() -> None:
    """The residual bootstrap keeps runs of BLOCK_SAMPLES consecutive residuals (their correlation) and the same
    seed gives the same draw."""
    from seca.identification.estimator import _block_resample

    values = np.arange(1000.0)
    first = _block_resample(values, np.random.default_rng(7), 50)
    again = _block_resample(values, np.random.default_rng(7), 50)
    assert len(first) == 1000 and np.array_equal(first, again)
    blocks = first.reshape(20, 50)
    assert np.all(np.diff(blocks, axis=1) == 1.0)  # each block is a run of consecutive samples
    assert not np.array_equal(first, _block_resample(values, np.random.default_rng(8), 50))


# --- the rig's drive in the fit's model ----------------------------------------------------------------------------

@pytest.mark.parametrize("delay", [0.0, 0.4, 1.0])
def test_the_drive_path_is_plant_advance(delay: float) -> None:
    """The fit's model under a drive (delay, 10-bit PWM, dead time, current limit, a gear efficiency) gives, sample
    for sample, what ``Plant.advance`` of the simulator gives for the same values (an independent loop over one
    plant; a wrong delay, quantizer or split of the sample moves the angle by many counts: checked below)."""
    import math

    from seca.identification.drive import Drive
    from seca.identification.model import ExperimentModel, Record, plant_vector
    from seca.simulation.plant import PLANT_PARAMETERS, Plant, PlantParameters

    draft = dict(load_hardware(DRAFT).values)
    resolution = draft["encoder_resolution"]
    drive = Drive(delay=delay, pwm_levels=1024, V_bus=draft["V_max"], V_deadtime=0.24, i_max=12.0,
                  known=(("gear_forward_loss", 1 / 0.9 - 1), ("backlash", math.radians(0.05))))
    rng = np.random.default_rng(3)
    voltage = np.repeat(rng.uniform(-4.0, 4.0, 30), 10)
    start = 0.4 * draft["gap"] * draft["N_g"] / (2 * draft["r_p"] * math.tan(draft["alpha"]))
    record = Record("r", draft["T_s"], voltage, np.zeros(len(voltage)), start, 0.0, current=np.zeros(len(voltage)))
    model = ExperimentModel(record, draft, resolution, 20, drive)
    predicted = model.simulate((), np.zeros(0))
    vector = plant_vector(draft, 0.0, draft["T_s"], drive)
    values = dict(zip(PLANT_PARAMETERS, vector, strict=True))
    plant = Plant(PlantParameters(values, 20, draft["T_s"], delay, 1024, draft["V_max"]),
                  state=np.array([0.0, start, 0.0, start / draft["N_g"], 0.0, 25.0]))
    angles, currents = [], []
    for u in voltage:
        angles.append((plant.theta_m - start) / resolution)
        currents.append(plant.state[0])
        plant.advance(float(u))
    np.testing.assert_allclose(predicted["encoder"], angles, rtol=0, atol=1e-9)
    np.testing.assert_allclose(predicted["current"], currents, rtol=0, atol=1e-12)
    assert np.ptp(angles) > 100
    other = ExperimentModel(record, draft, resolution, 20, Drive(delay=1.0 - delay, pwm_levels=16,
                                                                   V_bus=draft["V_max"]))
    assert np.max(np.abs(other.simulate((), np.zeros(0))["encoder"] - angles)) > 5  # the check can fail


@pytest.mark.parametrize(("text", "field"), [
    ("delay = 2.0\n", "delay"), ("pwm_bits = 10.5\n", "pwm_bits"), ("dead_time = true\n", "dead_time"),
    ("current_limit_a = nan\n", "current_limit_a"), ("wattage = 3\n", "wattage"), ("delay = [\n", "drive.toml"),
    ("\"de\\nlay\" = 1\n", "unknown key"),
])
def test_a_bad_drive_table_is_one_line_naming_the_key(tmp_path: Path, text: str, field: str) -> None:
    from seca.identification.drive import read_drive

    (tmp_path / "drive.toml").write_text(text, encoding="utf-8")
    with pytest.raises(IdentificationError) as caught:
        read_drive(tmp_path, 12.0)
    message = str(caught.value)
    assert field in message and "\n" not in message, message


@pytest.mark.slow
@pytest.mark.minutes
def test_with_the_rig_effects_on_the_free_space_fit_is_within_sigma(rig_logs: tuple[Path, Path, Path],
                                                                   tmp_path: Path) -> None:
    """The virtual rig with every effect of its scenario (delay, PWM, dead time, current limit, heating winding,
    backlash, gear efficiency, cushion, end stops, kiss-point offset, +-10 % hysteresis), the free-space
    experiments: with the log folder's drive table (written by the rig) the fit's model has the drive and fits h
    and the backlash. At the truth the model reproduces the logs to the quantizer (without the drive: > 20
    counts rms); fitted from the draft 20-30 % off, R_m, k_t, J_m, T_coulomb, h and the backlash are within 2
    sigma and 2.5 % of the truth (measured: within 0.91 %, |z| <= 0.4), encoder residuals at most 2 counts rms
    (measured 0.39-1.39; without the drive table 105 counts on steps_high and T_coulomb 72 % off)."""
    import math

    from seca.identification.drive import Drive, read_drive
    from seca.identification.fit import fit_records
    from seca.identification.logs import read_logs
    from seca.identification.model import FIT_KEYS, ExperimentModel
    from seca.identification.rig import RIG_EFFECTS, RIG_HYSTERESIS, run_rig

    plan, truth_path, _ = rig_logs
    truth, draft = dict(load_hardware(truth_path).values), dict(load_hardware(DRAFT).values)
    logs = tmp_path / "logs"
    run_rig(plan, truth_path, logs, seed=0)
    records = [r for r in records_from_logs(read_logs(logs)) if r.name in FREE_SPACE]
    drive = read_drive(logs, draft["V_max"])
    assert drive != Drive()
    fields = (*(f for _, f in FIT_KEYS if draft[f] != 0), "hysteresis", "backlash")
    at_truth = {**truth, "hysteresis": RIG_HYSTERESIS, "backlash": math.radians(RIG_EFFECTS["backlash_deg"])}
    base = {**draft, "hysteresis": 0.05, "backlash": 1e-3}
    theta = np.array([math.log(at_truth[f] / base[f]) for f in fields])
    for record in records:
        rms = []
        for candidate in (drive, Drive()):
            model = ExperimentModel(record, base, draft["encoder_resolution"], 20, candidate)
            rms.append(float(np.sqrt(np.mean((record.counts - model.simulate(fields, theta)["encoder"]) ** 2))))
        assert rms[0] < 0.7 and rms[1] > 20, (record.name, rms)
    result = fit_records(draft, records, draft["encoder_resolution"], drive=drive, effects=True)
    for field in ("R_m", "k_t", "J_m", "T_coulomb_m"):
        estimate = result.estimates[field]
        assert estimate.held is None, field
        assert abs(estimate.value - truth[field]) <= 2 * estimate.sigma, (field, estimate)
        assert abs(estimate.value / truth[field] - 1) < 0.025, (field, estimate)
    effects = {label.split(",")[0]: value for label, value in result.derived.items()
               if label.startswith(("h,", "backlash"))}
    for name, true in (("h", RIG_HYSTERESIS), ("backlash", at_truth["backlash"])):
        value, sigma = effects[name]
        assert abs(value - true) <= max(2 * sigma, 0.01 * true), (name, value, sigma)
    assert max(v for (_, c), v in result.rms.items() if c == "encoder") < 2.0, result.rms


def _engagement_against(controller_file: Path, truth_file: Path) -> list[dict[str, float]]:
    """The engagement rows (one per true mu of the shipped scenario) of the controller generated from
    ``controller_file`` on the plant of the true file (the scenario's mismatch and effects on top of the truth)."""
    from seca.identification.model import hardware_namespace
    from seca.simulation import experiments

    truth = load_hardware(truth_file).values
    original = experiments.plant_parameters

    def true_plant(params: object, *args: object, **kwargs: object) -> object:
        return original(hardware_namespace(truth, truth["T_s"]), *args, **kwargs)

    scenario = paths.REPO_ROOT / "examples" / "scenarios" / "engagement.toml"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(experiments, "plant_parameters", true_plant)
        document, _ = experiments.engagement(controller_file, scenario)
    return document["runs"]


@pytest.mark.slow
@pytest.mark.minutes
def test_the_whole_plan_controller_engages_like_the_true_files(rig_logs: tuple[Path, Path, Path],
                                                              tmp_path: Path) -> None:
    """Issue 16's item 3 in engagement: ``seca identify fit`` on every log of the plan (the force ramp gives k_p
    and the gap, which engagement needs), then the engagement scenario (its effects and mismatch, three true mu)
    on the true plant with the controller generated from the identified file, from the true file and from the
    draft. Margins: mu_hat's final error within 2 percentage points of the true file's, the requested force's rms
    error within 10 % (relative) of the true file's (measured on an earlier fit: 0.3 points and 1 %); the draft's
    controller misses by more (measured: mu_hat at mu_max, 80 / 36 / 10 % off): the check can fail."""
    logs = rig_logs[0].parent / "logs"
    out = tmp_path / "identified.toml"
    fitted = _seca("identify", "fit", "--hardware", str(DRAFT), "--logs", str(logs), "--out", str(out))
    assert fitted.returncode == 0, fitted.stderr
    rows = {name: _engagement_against(path, rig_logs[1])
            for name, path in (("truth", rig_logs[1]), ("identified", out), ("draft", DRAFT))}
    for truth_row, identified_row in zip(rows["truth"], rows["identified"], strict=True):
        assert abs(identified_row["mu_error_percent"] - truth_row["mu_error_percent"]) <= 2.0, rows
        assert identified_row["requested_force_rms_error_percent"] == pytest.approx(
            truth_row["requested_force_rms_error_percent"], rel=0.10), rows
    assert max(abs(d["mu_error_percent"] - t["mu_error_percent"])
               for d, t in zip(rows["draft"], rows["truth"], strict=True)) > 5.0, rows


def test_a_user_file_made_at_out_during_the_fit_is_not_replaced(tmp_path: Path) -> None:
    """``--out`` is checked before the fit and again just before it is written: a user's file that appears there
    while the fit runs (minutes) stays, and nothing is written (neither the file nor the report)."""
    from seca.errors import IdentificationError
    from seca.identification.writer import write_outputs

    out = tmp_path / "identified.toml"
    out.write_text("# my notes\n", encoding="utf-8")  # made after check_targets passed
    with pytest.raises(IdentificationError, match="--out"):
        write_outputs(out, tmp_path / "report", DRAFT.read_text(encoding="utf-8"), _synthetic_result("step"))
    assert out.read_text(encoding="utf-8") == "# my notes\n" and not (tmp_path / "report").exists()
