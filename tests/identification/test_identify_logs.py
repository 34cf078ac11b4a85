"""The log folder of `seca identify` (issue 16): the reader's refusals, the virtual rig's determinism and aborts.

The rig runs the reference plan on seca's full-order plant; the logs are read back by :func:`read_logs` and,
independently, by Python's csv module. Each refusal is one line naming the file, the column and the rule, also
through the command line (`seca identify check`, exit status 2). The aborts are shown both ways: no abort on
truths 30 % off the draft, an abort where a plan's window is crossed (a draft 5x off, a narrowed window).
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seca.derivation.defaults import load_hardware
from seca.errors import IdentificationError
from seca.identification.design import plan_from_hardware
from seca.identification.logs import read_logs
from seca.identification.plan_file import write_plan
from seca.identification.rig import RigNoise, limits_ok, run_rig
from seca.identification.scaled_truth import scaled_hardware_text

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "examples" / "hardware" / "seca_reference.toml"


def seca(*arguments: str) -> subprocess.CompletedProcess:
    executable = Path(sys.executable).with_name("seca")
    return subprocess.run([str(executable) if executable.exists() else "seca", *arguments], capture_output=True,
                          text=True, check=False)


@pytest.fixture(scope="module")
def plan_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("identify") / "plan"
    write_plan(plan_from_hardware(REFERENCE), folder)
    return folder


@pytest.fixture(scope="module")
def log_folder(plan_folder: Path) -> Path:
    folder = plan_folder.parent / "logs"
    run_rig(plan_folder, REFERENCE, folder, seed=1)
    return folder


def independent_csv(path: Path) -> dict[str, list[str]]:
    with open(path, newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    return {name: [row[i] for row in rows[1:]] for i, name in enumerate(rows[0])}


def test_rig_logs_read_back_as_written(log_folder: Path) -> None:
    logs = read_logs(log_folder)
    plan = json.loads((log_folder / "plan.json").read_text())
    assert list(logs) == [e["name"] for e in plan["experiments"]]
    for name, log in logs.items():
        raw = independent_csv(log_folder / f"{name}.csv")
        assert log.counts.dtype == np.int64
        assert log.counts.tolist() == [int(c) for c in raw["encoder_counts"]]
        assert log.voltage.tolist() == [float(v) for v in raw["voltage_v"]]
        assert np.allclose(log.time, [float(t) for t in raw["time_s"]], rtol=0, atol=1e-12)
        assert log.current is not None and log.force is not None
        assert not log.aborted
        assert np.allclose(log.angle, log.counts * plan["encoder_resolution_rad"])


def test_rig_commands_the_plan_and_quantizes_the_encoder(plan_folder: Path, log_folder: Path) -> None:
    """The logged voltage is the plan's CSV (no abort) and the counts are integers that move (the motor turns)."""
    for name, log in read_logs(log_folder).items():
        planned = [float(v) for v in independent_csv(plan_folder / f"{name}.csv")["voltage_v"]]
        assert log.voltage.tolist() == planned
        assert np.ptp(log.counts) > 100, name


def test_rig_is_deterministic_for_a_seed_and_the_seed_matters(plan_folder: Path, log_folder: Path,
                                                              tmp_path: Path) -> None:
    run_rig(plan_folder, REFERENCE, tmp_path / "again", seed=1)
    for path in sorted(log_folder.iterdir()):
        assert (tmp_path / "again" / path.name).read_bytes() == path.read_bytes(), path.name
    run_rig(plan_folder, REFERENCE, tmp_path / "other", seed=2)
    other = read_logs(tmp_path / "other")
    first = read_logs(log_folder)
    assert not np.array_equal(other["steps_low"].current, first["steps_low"].current)  # the noise is the seed's
    assert np.array_equal(other["steps_low"].counts, first["steps_low"].counts)  # the encoder has no noise


def test_parquet_logs_read_as_the_csv_ones(plan_folder: Path, log_folder: Path, tmp_path: Path) -> None:
    run_rig(plan_folder, REFERENCE, tmp_path / "parquet", seed=1, log_format="parquet")
    assert sorted(p.suffix for p in (tmp_path / "parquet").glob("*_*.*")) == [".parquet"] * 4
    parquet, text = read_logs(tmp_path / "parquet"), read_logs(log_folder)
    for name in text:
        assert np.array_equal(parquet[name].counts, text[name].counts)
        assert np.allclose(parquet[name].voltage, text[name].voltage, rtol=0, atol=0)
        assert np.allclose(parquet[name].current, text[name].current, rtol=1e-8)


def test_no_optional_channels_when_not_logged(plan_folder: Path, tmp_path: Path) -> None:
    run_rig(plan_folder, REFERENCE, tmp_path / "bare", seed=1, noise=RigNoise(log_current=False, log_force=False))
    log = read_logs(tmp_path / "bare")["steps_low"]
    assert log.current is None and log.force is None
    assert independent_csv(tmp_path / "bare" / "steps_low.csv").keys() == {"time_s", "voltage_v", "encoder_counts"}


@pytest.mark.parametrize("factor", [0.7, 1.3])
def test_no_abort_on_truths_30_percent_off_the_draft(plan_folder: Path, tmp_path: Path, factor: float) -> None:
    truth = tmp_path / f"truth_{factor}.toml"
    truth.write_text(scaled_hardware_text(load_hardware(REFERENCE).values, factor))
    runs = run_rig(plan_folder, truth, tmp_path / "logs", seed=0)
    plan = json.loads((plan_folder / "plan.json").read_text())
    for entry in plan["experiments"]:
        run = runs[entry["name"]]
        assert run.aborted_at is None, entry["name"]
        counts = run.columns["encoder_counts"]
        used = max(counts.max() / entry["limits"]["counts_max"], counts.min() / entry["limits"]["counts_min"])
        assert 0.01 < used < 0.7, (entry["name"], used)  # the motor moves, with margin to the window


def test_abort_when_the_draft_is_far_off(tmp_path: Path) -> None:
    """A draft whose motor constants are 5x the truth's (beyond the 30 % design): the pulses cross the window,
    the firmware's check stops them at the first sample outside, 0 V there, and the log ends."""
    values = load_hardware(REFERENCE).values
    draft = tmp_path / "draft.toml"
    draft.write_text(scaled_hardware_text(values, {"k_m": 5.0, "k_t": 5.0, "R_m": 5.0, "J_m": 5.0}))
    write_plan(plan_from_hardware(draft), tmp_path / "plan")
    runs = run_rig(tmp_path / "plan", REFERENCE, tmp_path / "logs", seed=0)
    run = runs["steps_high"]
    assert run.aborted_at is not None and run.reason == "counts outside the window"
    plan = json.loads((tmp_path / "plan" / "plan.json").read_text())
    limits = next(e for e in plan["experiments"] if e["name"] == "steps_high")["limits"]
    counts = run.columns["encoder_counts"]
    assert len(counts) == run.aborted_at + 1
    assert not limits["counts_min"] <= counts[-1] <= limits["counts_max"]
    assert np.all((counts[:-1] >= limits["counts_min"]) & (counts[:-1] <= limits["counts_max"]))
    assert run.columns["voltage_v"][-1] == 0.0
    log = read_logs(tmp_path / "logs")["steps_high"]
    assert log.aborted
    rig = json.loads((tmp_path / "logs" / "rig.json").read_text())
    assert rig["aborted"]["steps_high"]["sample"] == run.aborted_at


def narrowed_plan(plan_folder: Path, target: Path, name: str, **limits: float) -> Path:
    shutil.copytree(plan_folder, target)
    (target / "manifest.json").unlink(missing_ok=True)
    document = json.loads((target / "plan.json").read_text())
    for entry in document["experiments"]:
        if entry["name"] == name:
            entry["limits"].update(limits)
    (target / "plan.json").write_text(json.dumps(document))
    return target


def test_abort_at_a_narrowed_window_and_force_bound(plan_folder: Path, tmp_path: Path) -> None:
    plan = narrowed_plan(plan_folder, tmp_path / "plan", "steps_low", counts_max=100)
    plan = narrowed_plan(plan, tmp_path / "plan2", "force_ramp", force_n=500.0)
    runs = run_rig(plan, REFERENCE, tmp_path / "logs", seed=0)
    assert runs["steps_low"].columns["encoder_counts"][-1] > 100
    assert runs["steps_low"].reason == "counts outside the window"
    assert runs["force_ramp"].reason == "force above its bound"
    assert runs["force_ramp"].columns["force_n"][-1] > 500.0 >= runs["force_ramp"].columns["force_n"][:-1].max()
    assert runs["chirp"].aborted_at is None
    logs = read_logs(tmp_path / "logs")
    assert logs["steps_low"].aborted and logs["force_ramp"].aborted and not logs["chirp"].aborted


def test_limits_check_both_ways() -> None:
    limits = {"counts_min": -10, "counts_max": 10, "voltage_v": 1.0, "force_n": 100.0}
    assert limits_ok(limits, 10, -1.0, 100.0)
    assert not limits_ok(limits, 11, 0.0, None)
    assert not limits_ok(limits, -11, 0.0, None)
    assert not limits_ok(limits, 0, 1.5, None)
    assert not limits_ok(limits, 0, float("nan"), None)
    assert not limits_ok(limits, 0, 0.0, 100.5)
    assert limits_ok({**limits, "force_n": None}, 0, 0.0, 1e9)


# --- refusals ------------------------------------------------------------------------------------------------------

def _rewrite(path: Path, edit) -> None:
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")


def _set_cell(column: str, row: int, value: str):
    def edit(lines: list[str]) -> list[str]:
        header = lines[0].split(",")
        cells = lines[row].split(",")
        cells[header.index(column)] = value
        lines[row] = ",".join(cells)
        return lines
    return edit


def _drop_column(column: str):
    def edit(lines: list[str]) -> list[str]:
        index = lines[0].split(",").index(column)
        return [",".join(c for i, c in enumerate(line.split(",")) if i != index) for line in lines]
    return edit


def _swap_time(lines: list[str]) -> list[str]:
    first, second = lines[5].split(","), lines[6].split(",")
    first[0], second[0] = second[0], first[0]
    lines[5], lines[6] = ",".join(first), ",".join(second)
    return lines


def _plan_format(folder: Path) -> None:
    document = json.loads((folder / "plan.json").read_text())
    document["format"] = "something else"
    (folder / "plan.json").write_text(json.dumps(document))


def _plan_bad_window(folder: Path) -> None:
    document = json.loads((folder / "plan.json").read_text())
    document["experiments"][0]["limits"]["counts_min"] = 5
    (folder / "plan.json").write_text(json.dumps(document))


#: (what is broken, how, the file, the column or field named, the rule named)
REFUSALS = {
    "missing column": (lambda f: _rewrite(f / "steps_low.csv", _drop_column("encoder_counts")),
                       "steps_low.csv", "encoder_counts", "required column"),
    "unknown column": (lambda f: _rewrite(f / "chirp.csv", lambda ls: [ls[0] + ",temperature"]
                                          + [x + ",1" for x in ls[1:]]), "chirp.csv", "temperature", "known column"),
    "NaN": (lambda f: _rewrite(f / "steps_mid.csv", _set_cell("voltage_v", 7, "nan")), "steps_mid.csv",
            "voltage_v", "a finite decimal number"),
    "infinite": (lambda f: _rewrite(f / "steps_mid.csv", _set_cell("current_a", 7, "1e999")), "steps_mid.csv",
                 "current_a", "a finite decimal number"),
    "not an integer count": (lambda f: _rewrite(f / "ramps.csv", _set_cell("encoder_counts", 9, "1.5")),
                             "ramps.csv", "encoder_counts", "an integer"),
    "non-monotonic time": (lambda f: _rewrite(f / "chirp.csv", _swap_time), "chirp.csv", "time_s",
                           "strictly increasing"),
    "uneven time": (lambda f: _rewrite(f / "chirp.csv", _set_cell("time_s", 20, "0.0184")), "chirp.csv", "time_s",
                    "one sample every T_s"),
    "time not from 0": (lambda f: _rewrite(f / "chirp.csv", _set_cell("time_s", 1, "-0.5")), "chirp.csv", "time_s",
                        "starts at 0"),
    "voltage too large": (lambda f: _rewrite(f / "steps_low.csv", _set_cell("voltage_v", 30, "12.0")),
                          "steps_low.csv", "voltage_v", "too large"),
    "current too large": (lambda f: _rewrite(f / "steps_low.csv", _set_cell("current_a", 30, "1e6")),
                          "steps_low.csv", "current_a", "too large"),
    "more rows than planned": (lambda f: _rewrite(f / "steps_low.csv", lambda ls: ls + ls[-1:]), "steps_low.csv",
                               "steps_low.csv", "too large"),
    "counts outside the window before the end": (
        lambda f: _rewrite(f / "steps_low.csv", _set_cell("encoder_counts", 40, "999999")), "steps_low.csv",
        "encoder_counts", "inside the window"),
    "counts not 0 at the start": (lambda f: _rewrite(f / "steps_low.csv", _set_cell("encoder_counts", 1, "3")),
                                  "steps_low.csv", "encoder_counts", "0 at the start position"),
    "ragged row": (lambda f: _rewrite(f / "ramps.csv", lambda ls: [*ls[:3], ls[3] + ",7", *ls[4:]]), "ramps.csv",
                   "row 4", "one field per column"),
    "wrong plan": (_plan_format, "plan.json", "plan.json", "plan format"),
    "plan window": (_plan_bad_window, "plan.json", "counts_min", "counts_min <= 0 <= counts_max"),
    "no plan": (lambda f: (f / "plan.json").unlink(), "plan.json", "plan.json", "exists"),
    "unknown experiment": (lambda f: (f / "bogus.csv").write_text("time_s\n0\n"), "bogus.csv", "bogus",
                           "a known experiment"),
    "two logs of one experiment": (lambda f: shutil.copy(f / "chirp.csv", f / "chirp.parquet"), "chirp",
                                   "chirp.parquet", "one log per experiment"),
    "bad parquet": (lambda f: ((f / "chirp.csv").unlink(), (f / "chirp.parquet").write_bytes(b"PAR1 no")),
                    "chirp.parquet", "chirp.parquet", "Parquet"),
}


@pytest.mark.parametrize("case", list(REFUSALS))
def test_log_refusals_are_one_line_naming_file_column_and_rule(log_folder: Path, tmp_path: Path, case: str) -> None:
    breaker, file, field, rule = REFUSALS[case]
    folder = tmp_path / "logs"
    shutil.copytree(log_folder, folder)
    breaker(folder)
    with pytest.raises(IdentificationError) as caught:
        read_logs(folder)
    message = str(caught.value)
    assert "\n" not in message
    assert file in message and field in message and rule in message, message


def test_the_untouched_copy_is_accepted(log_folder: Path, tmp_path: Path) -> None:
    """The refusal cases start from a copy that reads (so each refusal is the breakage's, not the copy's)."""
    shutil.copytree(log_folder, tmp_path / "logs")
    assert len(read_logs(tmp_path / "logs")) == 6


@pytest.mark.parametrize("case", ["NaN", "uneven time", "unknown experiment", "wrong plan"])
def test_log_refusals_through_the_command_line(log_folder: Path, tmp_path: Path, case: str) -> None:
    breaker, file, _field, rule = REFUSALS[case]
    folder = tmp_path / "logs"
    shutil.copytree(log_folder, folder)
    breaker(folder)
    result = seca("identify", "check", "--logs", str(folder))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("seca identify: error: ")
    assert file in lines[0] and rule in lines[0]
    assert "Traceback" not in result.stderr


def test_check_command_summarizes_the_logs(log_folder: Path) -> None:
    result = seca("identify", "check", "--logs", str(log_folder))
    assert result.returncode == 0, result.stderr
    assert "steps_low   864 of 864 samples" in result.stdout and "complete" in result.stdout


@pytest.mark.parametrize("name", ["x\n\x1b[31mred", "a;rm -rf ~", "\u202eevil", "$(touch PWNED)"])
def test_hostile_log_file_names_reach_the_terminal_escaped(log_folder: Path, tmp_path: Path, name: str) -> None:
    folder = tmp_path / "logs"
    shutil.copytree(log_folder, folder)
    (folder / f"{name}.csv").write_text("time_s\n0\n")
    result = seca("identify", "check", "--logs", str(folder))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "\x1b" not in result.stderr and "\u202e" not in result.stderr
    assert "a known experiment" in result.stderr
    assert not (tmp_path / "PWNED").exists()


def _plan_start(folder: Path) -> None:
    document = json.loads((folder / "plan.json").read_text())
    document["experiments"][2]["conditions"]["start_counts_from_open_stop"] = "../etc"
    (folder / "plan.json").write_text(json.dumps(document))


def _plan_file(folder: Path) -> None:
    document = json.loads((folder / "plan.json").read_text())
    document["experiments"][0]["file"] = "../../outside.csv"
    (folder / "plan.json").write_text(json.dumps(document))


RIG_REFUSALS = {
    "negative seed": (None, None, ["--seed", "-1"], "--seed"),
    "bad truth": (None, lambda p: p.write_text(REFERENCE.read_text().replace("R_m = 0.6 ", 'R_m = "0,6 ohm"')), [],
                  "motor.R_m"),
    "truth samples otherwise": (None, lambda p: p.write_text(REFERENCE.read_text().replace("T_s = 1.0e-3",
                                                                                             "T_s = 0.5e-3")), [],
                                "the plan's sample time"),
    "hostile start": (_plan_start, None, [], "start_counts_from_open_stop"),
    "file outside the plan": (_plan_file, None, [], "<name>.csv"),
    "logs over the plan": (None, None, ["--out", "PLAN"], "a folder other than the plan's"),
}


@pytest.mark.parametrize("case", list(RIG_REFUSALS))
def test_rig_refusals_are_one_line_and_write_nothing(plan_folder: Path, tmp_path: Path, case: str) -> None:
    break_plan, break_truth, extra, named = RIG_REFUSALS[case]
    plan = tmp_path / "plan"
    shutil.copytree(plan_folder, plan)
    if break_plan is not None:
        break_plan(plan)
    truth = tmp_path / "truth.toml"
    truth.write_bytes(REFERENCE.read_bytes())
    if break_truth is not None:
        break_truth(truth)
    extra = [str(plan) if argument == "PLAN" else argument for argument in extra]
    before = {p.name: p.read_bytes() for p in plan.iterdir()}
    result = seca("identify", "rig", "--hardware", str(truth), "--plan", str(plan), "--out", str(tmp_path / "logs"),
                  *extra)
    assert {p.name: p.read_bytes() for p in plan.iterdir()} == before
    assert result.returncode == 2, result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0] and "(rule: " in lines[0], result.stderr
    assert not (tmp_path / "logs").exists()


def reduced_model_angles(model, voltage: np.ndarray, damping: float, substeps: int = 50) -> np.ndarray:
    """The reduced model (18) in free space, J_bar w' + q' w + phi_1 tanh(w / 0.01) = p u, by RK4 under ZOH:
    the motor angle at each sample instant (an independent integration of the plan's voltages)."""
    dt = model.T_s / substeps

    def rate(x: np.ndarray, u: float) -> np.ndarray:
        return np.array([x[1], (model.p * u - damping * x[1] - model.phi_coulomb * np.tanh(x[1] / 0.01))
                         / model.J_bar])

    x, angles = np.zeros(2), []
    for u in voltage:
        angles.append(x[0])
        for _ in range(substeps):
            k1 = rate(x, u)
            k2 = rate(x + dt / 2 * k1, u)
            k3 = rate(x + dt / 2 * k2, u)
            k4 = rate(x + dt * k3, u)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(angles)


def test_the_rig_is_the_plant_of_the_truth(plan_folder: Path) -> None:
    """With the [plant] effects and the hysteresis off, the rig's encoder follows the reduced model (18) of the
    truth in free space (within 8 % of the excursion: the inductance, the plate's compliance and Karnopp stiction
    are the difference; a model with p 20 % off misses by more), and the force ramp's top force is the stall
    relation F_n = (N_g / beta)(p U - phi_1)."""
    import dataclasses

    from seca.identification.design import DraftModel
    from seca.identification.logs import read_csv_columns
    from seca.identification.rig import rig_plant_parameters, run_experiment

    values = load_hardware(REFERENCE).values
    model = DraftModel.from_values(values)
    plant = rig_plant_parameters(values, effects={}, hysteresis=0.0)
    quiet = RigNoise(current_a=0.0, force_n=0.0)
    damping = model.q + values["b_viscous_a"] / values["N_g"] ** 2
    for entry in json.loads((plan_folder / "plan.json").read_text())["experiments"]:
        path = plan_folder / entry["file"]
        voltage = read_csv_columns(path, path.read_bytes(), ("time_s", "voltage_v"), ())["voltage_v"]
        run = run_experiment(plant, entry, voltage, values["encoder_resolution"], quiet, np.random.default_rng(0))
        if entry["kind"] in ("voltage_pulses", "chirp"):
            rig = run.columns["encoder_counts"] * values["encoder_resolution"]
            reduced = reduced_model_angles(model, voltage, damping)
            assert np.max(np.abs(reduced - rig)) < 0.08 * np.max(np.abs(rig)), entry["name"]
            wrong = reduced_model_angles(dataclasses.replace(model, p=1.2 * model.p), voltage, damping)
            assert np.max(np.abs(wrong - rig)) > 0.08 * np.max(np.abs(rig)), entry["name"]
        elif entry["kind"] == "force_ramp":
            force = run.columns["force_n"]
            top = voltage[int(np.argmax(force))]
            stall = model.N_g / model.beta * (model.p * top - model.phi_coulomb)
            assert force.max() == pytest.approx(stall, rel=0.02)


@pytest.mark.parametrize("hardware", ["seca_compact.toml", "seca_heavy_duty.toml"])
def test_the_other_example_files_plan_and_run_without_abort(tmp_path: Path, hardware: str) -> None:
    """The plan fits other hardware (a 0.5 ms loop, a 24 V drive): no abort on the file itself, and every
    experiment but heavy-duty's weakest pulses moves the motor (there the drive's dead-time loss, 0.48 V,
    swallows most of a 0.57 V pulse: docs/identify.md)."""
    path = REPO / "examples" / "hardware" / hardware
    write_plan(plan_from_hardware(path), tmp_path / "plan")
    runs = run_rig(tmp_path / "plan", path, tmp_path / "logs", seed=0)
    for name, run in runs.items():
        assert run.aborted_at is None, name
        moved = np.ptp(run.columns["encoder_counts"])
        assert moved > 20 or (hardware, name) == ("seca_heavy_duty.toml", "steps_low"), (name, moved)
