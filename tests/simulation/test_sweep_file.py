"""The sweep file of `seca sweep` (simulation/sweep/file.py): its refusals, each naming the field and the rule, and
the per-unit draws, a function of (seed, unit index) only."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from seca.errors import SweepError
from seca.files.paths import REPO_ROOT
from seca.simulation.sweep.file import TOLERANCES, draw_unit, load_sweep, uniform_numbers

HARDWARE = REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"
REFERENCE = REPO_ROOT / "examples" / "sweeps" / "reference.toml"
BASE = f'hardware = "{HARDWARE}"\nsamples = 10\nseed = 3\n'


def sweep(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(BASE + text, encoding="utf-8")
    return path


def test_reference_sweep_loads() -> None:
    spec = load_sweep(REFERENCE)
    assert spec.samples == 10000 and spec.mode == "shared" and spec.scenarios == ("free_space",)
    assert spec.hardware.resolve() == HARDWARE.resolve()
    assert spec.parameter_names() == ("k_p", "k_a", "gap", "R_m", "k_t", "J_m", "friction_m", "friction_a",
                                      "temperature_c", "mu")
    assert spec.spec == {"stroke_rms_max_mm": 0.040}
    assert spec.nominal["plate.k_p"] == 4.0e6 and spec.mu == (0.22, 0.43)
    engagement = load_sweep(REFERENCE.with_name("reference_engagement.toml"))
    assert engagement.scenarios == ("engagement",) and set(engagement.spec) == {"force_error_max_percent",
                                                                              "mu_error_max_percent"}
    assert engagement.parameter_names() == spec.parameter_names()
    per_unit = load_sweep(REFERENCE.with_name("reference_per_unit.toml"))
    assert per_unit.mode == "per_unit" and per_unit.calibrated == ("k_p", "gap", "R_m", "k_t") and per_unit.audit


@pytest.mark.parametrize(("text", "field", "rule"), [
    ("colour = 1\n", "colour", "a key of"),
    ("mode = 'each'\n", "mode", "one of shared, per_unit"),
    ("variant = 'lqr'\n", "variant", "one of pd"),
    ("scenarios = ['parking']\n", "scenarios", "one of free_space, engagement"),
    ("scenarios = []\n", "scenarios", "non-empty list"),
    ("[tolerances.k_q]\ndistribution = 'normal'\nsigma = 0.1\n", "tolerances.k_q", "a key of"),
    ("[tolerances.k_p]\ndistribution = 'gamma'\n", "tolerances.k_p.distribution", "one of normal"),
    ("[tolerances.k_p]\ndistribution = 'normal'\n", "tolerances.k_p.sigma", "required for a normal"),
    ("[tolerances.k_p]\ndistribution = 'normal'\nsigma = -0.1\n", "tolerances.k_p.sigma", "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'normal'\nsigma = 0.1\nhalf_width = 0.1\n", "tolerances.k_p.half_width",
     "the keys of a normal tolerance"),
    ("[tolerances.k_p]\ndistribution = 'uniform'\nhalf_width = 0.95\n", "tolerances.k_p.half_width",
     "a finite number in [0, 0.9]"),
    ("[tolerances.k_p]\ndistribution = 'truncated_normal'\nsigma = 0.1\nlow = 0.1\nhigh = 0.2\n",
     "tolerances.k_p.low", "low < mean < high"),
    ("[tolerances.k_p]\ndistribution = 'choice'\nvalues = []\n", "tolerances.k_p.values", "a list of 2 to"),
    ("[tolerances.k_p]\ndistribution = 'choice'\nvalues = ['a', 'b']\n", "tolerances.k_p.values", "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'normal'\nsigma = 0.1\nrelative = 1\n", "tolerances.k_p.relative",
     "true or false"),
    ("[temperature]\nlow = -60.0\nhigh = 20.0\n", "temperature.low", "a finite number in [-40, 150]"),
    ("[temperature]\nlow = 30.0\nhigh = 20.0\n", "temperature.low", "low <= high"),
    ("[temperature]\nlow = 0.0\nhigh = 20.0\ncopper_coefficient = 0.5\n", "temperature.copper_coefficient",
     "a finite number in [0, 0.01]"),
    ("[temperature]\nlow = 0.0\nhigh = 20.0\ncolour = 1\n", "temperature.colour", "a key of"),
    ("[mu]\nlow = 0.1\nhigh = 0.3\n", "mu.low", "a finite number in [0.2, 0.45]"),
    ("[spec]\nstroke_rms_max_mm = 'small'\n", "spec.stroke_rms_max_mm", "a finite number"),
    ("[spec]\nforce_error_max_percent = 10.0\n", "spec.force_error_max_percent", "needs the engagement"),
    ("[spec]\nyield = 0.9\n", "spec.yield", "a key of"),
    ("[per_unit]\ncalibrated = []\n", "per_unit", "only with mode"),
    ("mode = 'per_unit'\n[per_unit]\ncalibrated = ['k_p']\n", "per_unit.calibrated", "a list of the file's"),
    ("mode = 'per_unit'\n[per_unit]\naudit = 'no'\n", "per_unit.audit", "true or false"),
    ("mode = 'per_unit'\n[tolerances.k_p]\ndistribution = 'normal'\nsigma = 0.05\n[per_unit]\ncalibrated = ['k_p']\n"
     "measurement_error = {R_m = 0.01}\n", "per_unit.measurement_error.R_m", "a key of k_p"),
    ("mode = 'per_unit'\n[tolerances.k_p]\ndistribution = 'normal'\nsigma = 0.05\n[per_unit]\n"
     "measurement_error = {k_p = 0.5}\n", "per_unit.measurement_error.k_p", "a finite number in [0, 0.3]"),
    ("[scenario.engagement]\nfile = 'x.toml'\n", "scenario.engagement", "a key of free_space"),
    ("[scenario.free_space]\nfile = 'missing.toml'\n", "scenario.free_space.file", "a readable TOML scenario"),
    ("[scenario.free_space]\nmismatch = {}\n", "scenario.free_space.trajectory", "required in an inline"),
    ("[scenario.free_space]\nfile = 'x.toml'\nplant = {}\n", "scenario.free_space", "a file or inline tables"),
    ("[scenario.free_space]\ntrajectory = {}\nmismatch = {coulomb_facter = 1.2}\n",
     "scenario.free_space.mismatch.coulomb_facter", "a key of"),
    ("[scenario.free_space]\ntrajectory = {}\nmismatch = {k_p_factor = -1.0}\n",
     "scenario.free_space.mismatch.k_p_factor", "a finite number in [0, 100]"),
    ("[scenario.free_space]\ntrajectory = {}\nplant = {delay = 3.0}\n", "scenario.free_space: plant.delay",
     "a number in [0, 1]"),
    ("[scenario.free_space]\ntrajectory = {}\nplant = {smoke = 1.0}\n", "scenario.free_space: plant.smoke",
     "a known plant effect"),
    ("[scenario.free_space]\ntrajectory = {}\nfault = {kind = 'nan_burst'}\n", "scenario.free_space.fault",
     "no fault injection"),
])
def test_refusals_name_the_field_and_the_rule(tmp_path: Path, text: str, field: str, rule: str) -> None:
    with pytest.raises(SweepError) as caught:
        load_sweep(sweep(tmp_path, text))
    assert caught.value.key.endswith(field), caught.value
    assert rule in caught.value.rule, caught.value
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(("base", "field", "rule"), [
    ("samples = 10\nseed = 3\n", "hardware", "a path to the nominal"),
    (f'hardware = "{HARDWARE}"\nseed = 3\n', "samples", "required"),
    (f'hardware = "{HARDWARE}"\nsamples = 0\nseed = 3\n', "samples", "an integer in [1, 1000000]"),
    (f'hardware = "{HARDWARE}"\nsamples = 10\nseed = -1\n', "seed", "an integer in [0,"),
    (f'hardware = "{HARDWARE}"\nsamples = 2.5\nseed = 1\n', "samples", "an integer"),
    ('hardware = "nowhere.toml"\nsamples = 10\nseed = 3\n', "hardware", "an existing file"),
])
def test_top_level_refusals(tmp_path: Path, base: str, field: str, rule: str) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text(base, encoding="utf-8")
    with pytest.raises(SweepError) as caught:
        load_sweep(path)
    assert caught.value.key.endswith(field) and rule in caught.value.rule, caught.value


def test_file_refusals_are_one_line_and_escaped(tmp_path: Path) -> None:
    """A hostile file name is shown escaped; a big, a non-UTF-8, a broken TOML file are refused unread/unparsed."""
    path = sweep(tmp_path, "[", name="bad\nname\x1b[31m.toml")
    with pytest.raises(SweepError) as caught:
        load_sweep(path)
    assert "\n" not in str(caught.value) and "\x1b" not in str(caught.value) and caught.value.rule == "TOML syntax"
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 70000, encoding="utf-8")
    with pytest.raises(SweepError, match="at most"):
        load_sweep(big)
    (tmp_path / "huge.toml").write_text("# " + "x" * 70000, encoding="utf-8")
    with pytest.raises(SweepError, match="at most") as caught:
        load_sweep(sweep(tmp_path, "[scenario.free_space]\nfile = 'huge.toml'\n"))
    assert caught.value.key.endswith("scenario.free_space.file")
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"seed = 1 # \xff\n")
    with pytest.raises(SweepError, match="UTF-8"):
        load_sweep(latin)


def test_draws_depend_only_on_seed_and_index(tmp_path: Path) -> None:
    """A unit's draw is the same whichever other tolerances the file lists; another seed or index changes it."""
    one = load_sweep(sweep(tmp_path, "[tolerances.k_p]\ndistribution = 'normal'\nsigma = 0.05\n", "a.toml"))
    two = load_sweep(sweep(tmp_path, "[tolerances.R_m]\ndistribution = 'uniform'\nhalf_width = 0.1\n"
                                     "[tolerances.k_p]\ndistribution = 'normal'\nsigma = 0.05\n", "b.toml"))
    assert [draw_unit(one, i)["k_p"] for i in range(5)] == [draw_unit(two, i)["k_p"] for i in range(5)]
    assert draw_unit(one, 3) == draw_unit(one, 3)
    assert draw_unit(one, 3)["k_p"] != draw_unit(one, 4)["k_p"]
    assert not np.array_equal(uniform_numbers(3, 0), uniform_numbers(4, 0))
    assert uniform_numbers(3, 0).shape == (2 * len(TOLERANCES) + 3,)
    # the measurement slots, then the wear's, come after the others: adding them did not change the earlier draws
    for earlier in (len(TOLERANCES) + 2, 2 * len(TOLERANCES) + 2):
        prefix = np.random.default_rng([3, 0]).random(earlier) + 2.0**-54
        assert np.array_equal(uniform_numbers(3, 0)[:earlier], prefix)
    assert np.all((uniform_numbers(3, 0) > 0) & (uniform_numbers(3, 0) < 1))


def test_distributions_have_their_stated_shape(tmp_path: Path) -> None:
    """Moments and bounds over 4000 units: normal sigma, uniform +-, truncation bounds, list values, ranges."""
    spec = load_sweep(sweep(tmp_path, """
[tolerances.k_p]
distribution = "normal"
sigma = 0.05
[tolerances.R_m]
distribution = "uniform"
half_width = 0.08
[tolerances.gap]
distribution = "truncated_normal"
relative = false
sigma = 5.0e-5
low = -1.0e-4
high = 1.5e-4
[tolerances.friction_m]
distribution = "choice"
values = [-0.2, 0.0, 0.3]
[temperature]
low = -30.0
high = 110.0
[mu]
low = 0.22
high = 0.43
"""))
    draws = [draw_unit(spec, i) for i in range(4000)]
    column = {name: np.array([d[name] for d in draws]) for name in spec.parameter_names()}
    assert abs(np.std(column["k_p"]) - 0.05) < 0.003 and abs(np.mean(column["k_p"]) - 1.0) < 0.003
    assert column["R_m"].min() >= 0.92 and column["R_m"].max() <= 1.08
    assert abs(np.std(column["R_m"]) - 0.08 / math.sqrt(3)) < 0.003
    gap = (column["gap"] - 1.0) * 2.0e-3  # absolute deviation, m
    assert gap.min() >= -1.0e-4 - 1e-12 and gap.max() <= 1.5e-4 + 1e-12 and gap.min() < -0.9e-4
    assert set(np.round(column["friction_m"], 12)) == {0.8, 1.0, 1.3}
    assert column["temperature_c"].min() >= -30 and column["temperature_c"].max() <= 110
    assert column["mu"].min() >= 0.22 and column["mu"].max() <= 0.43


def test_a_driveline_scenario_sweeps_with_its_objective_wear_and_clutch_spec(tmp_path: Path) -> None:
    """A scenario file with a [driveline] is swept with it (its table checked by the simulator's rule), the torque
    objective and the clutch engineer's spec items need it, [wear] adds a last column; each broken rule is refused
    naming its field; an unknown table of a scenario file is refused."""
    import shutil

    shutil.copy(REPO_ROOT / "examples" / "scenarios" / "engagement_rig.toml", tmp_path / "rig.toml")
    text = 'scenarios = ["engagement"]\n[scenario.engagement]\nfile = "rig.toml"\n'
    plain = load_sweep(sweep(tmp_path, text))
    assert plain.driveline and plain.objective == "paper" and plain.wear is None
    assert "wear_mm" not in plain.parameter_names()
    torque = load_sweep(sweep(tmp_path, 'objective = "torque"\n' + text + "[wear]\nlow = 0.0\nhigh = 0.3\n"
                              "[spec]\nheld_torque_error_max_percent = 5.0\nlockup_jerk_max_rad_s3 = 3000.0\n",
                              "torque.toml"))
    assert torque.objective == "torque" and torque.wear == (0.0, 0.3)
    assert torque.parameter_names()[-1] == "wear_mm"
    wear = [draw_unit(torque, i)["wear_mm"] for i in range(200)]
    assert 0.0 <= min(wear) < 0.02 and 0.28 < max(wear) <= 0.3
    assert draw_unit(torque, 3)["mu"] == draw_unit(plain, 3)["mu"]  # the wear's slot moved no other draw
    assert torque.spec == {"held_torque_error_max_percent": 5.0, "lockup_jerk_max_rad_s3": 3000.0}
    no_shafts = 'scenarios = ["engagement"]\n'
    for extra, field in (('objective = "torque"\n' + no_shafts, r"objective"),
                         (no_shafts + "[spec]\nheld_torque_error_max_percent = 5.0\n",
                          r"spec\.held_torque_error_max_percent"),
                         ("[wear]\nlow = 0.0\nhigh = 0.3\n", r"wear"),
                         (no_shafts + "[wear]\nlow = 0.0\nhigh = 30.0\n", r"wear\.high"),
                         ('objective = "stroke"\n' + no_shafts, r"objective")):
        with pytest.raises(SweepError, match=field):
            load_sweep(sweep(tmp_path, extra, "bad.toml"))
    (tmp_path / "bad-rig.toml").write_text((tmp_path / "rig.toml").read_text().replace(
        "input_inertia = 0.2", "input_inertia = -0.2"), encoding="utf-8")
    with pytest.raises(SweepError, match=r"driveline\.input_inertia"):
        load_sweep(sweep(tmp_path, text.replace("rig.toml", "bad-rig.toml")))
    (tmp_path / "odd.toml").write_text((REPO_ROOT / "examples" / "scenarios" / "engagement.toml").read_text()
                                       + "\n[gearbox]\nratio = 3.0\n", encoding="utf-8")
    with pytest.raises(SweepError, match=r"scenario\.engagement\.gearbox"):
        load_sweep(sweep(tmp_path, text.replace("rig.toml", "odd.toml")))
