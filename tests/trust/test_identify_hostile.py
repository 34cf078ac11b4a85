"""Hostile input to `seca identify` and the shared hardware loader: FIFOs, wrapping integers, short logs,
trailing empty lines. Each refusal is one line naming the file (and field) and the rule, exit status 2, never a
hang; every case was first seen to fail (hang, wrap or wrong message) before its fix."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seca.derivation.defaults import load_hardware
from seca.errors import HardwareError, IdentificationError
from seca.identification.design import plan_from_hardware
from seca.identification.logs import log_csv_text, read_logs
from seca.identification.plan_file import read_plan, write_plan

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "examples" / "hardware" / "seca_reference.toml"
TIMEOUT_S = 60


def seca(*arguments: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    executable = Path(sys.executable).with_name("seca")
    return subprocess.run([str(executable) if executable.exists() else "seca", *arguments], capture_output=True,
                          text=True, check=False, timeout=TIMEOUT_S, cwd=cwd)


def refused_once(result: subprocess.CompletedProcess, *words: str) -> str:
    """Exit 2, one line on stderr, no traceback, naming every word."""
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def plan_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("hostile") / "plan"
    write_plan(plan_from_hardware(REFERENCE), folder)
    return folder


def log_folder_with(plan_folder: Path, tmp_path: Path) -> tuple[Path, dict]:
    """A log folder holding plan.json only, and the first experiment of the plan."""
    folder = tmp_path / "logs"
    folder.mkdir()
    shutil.copy(plan_folder / "plan.json", folder / "plan.json")
    return folder, read_plan(folder)["experiments"][0]


def quiet_columns(entry: dict, sample_time: float, rows: int | None = None) -> dict[str, np.ndarray]:
    """A valid log of ``rows`` samples (all of the plan's by default): the motor at rest, zero voltage."""
    n = int(entry["samples"]) if rows is None else rows
    return {"time_s": np.arange(n) * sample_time, "voltage_v": np.zeros(n), "encoder_counts": np.zeros(n, np.int64)}


# --- F3: a FIFO never hangs the reader -----------------------------------------------------------------------------

@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_hardware_fifo_is_refused_not_waited_for(tmp_path: Path) -> None:
    fifo = tmp_path / "hw.fifo"
    os.mkfifo(fifo)
    with pytest.raises(HardwareError, match="regular file"):
        load_hardware(fifo)
    refused_once(seca("validate", "--hardware", str(fifo)), "hw.fifo", "regular file")
    refused_once(seca("identify", "plan", "--hardware", str(fifo), "--out", str(tmp_path / "P")), "hw.fifo")
    assert not (tmp_path / "P").exists()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_plan_json_fifo_is_refused_not_waited_for(plan_folder: Path, tmp_path: Path) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    os.mkfifo(folder / "plan.json")
    with pytest.raises(IdentificationError, match="regular file"):
        read_logs(folder)
    refused_once(seca("identify", "check", "--logs", str(folder)), "plan.json", "regular file")


def test_regular_hardware_file_still_loads() -> None:
    assert load_hardware(REFERENCE) is not None


def test_a_folder_as_hardware_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(HardwareError, match=r"(regular file|readable)"):
        load_hardware(tmp_path)


# --- F5: Parquet unsigned counts do not wrap -----------------------------------------------------------------------

def write_parquet(path: Path, columns: dict[str, np.ndarray], counts_type: str) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {name: pa.array(values, type=pa.float64()) for name, values in columns.items() if name != "encoder_counts"}
    arrays["encoder_counts"] = pa.array(columns["encoder_counts"], type=getattr(pa, counts_type)())
    pq.write_table(pa.table(arrays), path)


def test_parquet_uint64_beyond_int64_is_refused(plan_folder: Path, tmp_path: Path) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    columns = quiet_columns(entry, read_plan(folder)["sample_time_s"])
    counts = np.zeros(len(columns["time_s"]), dtype=np.uint64)
    counts[5] = np.uint64(2**64 - 1)  # became -1 (inside the window) before the fix
    columns["encoder_counts"] = counts
    write_parquet(folder / f"{entry['name']}.parquet", columns, "uint64")
    with pytest.raises(IdentificationError, match="fits int64") as refusal:
        read_logs(folder)
    assert "18446744073709551615" in str(refusal.value) and "record 6" in str(refusal.value)
    refused_once(seca("identify", "check", "--logs", str(folder)), "encoder_counts", "int64")


@pytest.mark.parametrize("counts_type", ["uint64", "int8", "uint32"])
def test_parquet_small_integer_counts_stay_accepted(plan_folder: Path, tmp_path: Path, counts_type: str) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    columns = quiet_columns(entry, read_plan(folder)["sample_time_s"])
    write_parquet(folder / f"{entry['name']}.parquet", columns, counts_type)
    logs = read_logs(folder)
    assert logs[entry["name"]].counts.dtype == np.int64 and not logs[entry["name"]].counts.any()


# --- F9: check applies the fit's rule on the fewest samples ------------------------------------------------------

def test_one_row_log_is_refused_by_check_as_by_fit(plan_folder: Path, tmp_path: Path) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    columns = quiet_columns(entry, read_plan(folder)["sample_time_s"], rows=1)
    (folder / f"{entry['name']}.csv").write_text(log_csv_text(columns))
    with pytest.raises(IdentificationError, match="at least 2 samples"):
        read_logs(folder)
    refused_once(seca("identify", "check", "--logs", str(folder)), entry["name"], "at least 2 samples")


def test_two_row_log_passes_the_check(plan_folder: Path, tmp_path: Path) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    columns = quiet_columns(entry, read_plan(folder)["sample_time_s"], rows=2)
    (folder / f"{entry['name']}.csv").write_text(log_csv_text(columns))
    assert len(read_logs(folder)[entry["name"]].time) == 2


# --- F10: trailing empty lines are ignored, an empty line in the middle is named -------------------------------

@pytest.mark.parametrize("rows", [None, 299])
@pytest.mark.parametrize("tail", ["\n", "\n\n", "\r\n", "  \n"])
def test_trailing_empty_lines_are_ignored(plan_folder: Path, tmp_path: Path, rows: int | None, tail: str) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    columns = quiet_columns(entry, read_plan(folder)["sample_time_s"], rows=rows)
    text = log_csv_text(columns)
    assert text.endswith("\n")
    (folder / f"{entry['name']}.csv").write_text(text + tail, newline="")
    assert len(read_logs(folder)[entry["name"]].time) == len(columns["time_s"])


def test_an_empty_line_in_the_middle_is_named(plan_folder: Path, tmp_path: Path) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    lines = log_csv_text(quiet_columns(entry, read_plan(folder)["sample_time_s"], rows=10)).splitlines()
    lines.insert(5, "")  # the header is row 1: the empty line is row 6
    (folder / f"{entry['name']}.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(IdentificationError, match="empty line in the middle") as refusal:
        read_logs(folder)
    assert "row 6" in str(refusal.value)
    refused_once(seca("identify", "check", "--logs", str(folder)), "row 6", "empty line")


# --- F7: a voltage printed with 8 significant digits is not over its bound ------------------------------------

def voltage_log(plan_folder: Path, tmp_path: Path, logged: str) -> tuple[Path, float]:
    """A log whose row 102 holds ``logged`` (text, as a firmware prints it) and the experiment's bound."""
    folder, entry = log_folder_with(plan_folder, tmp_path)
    bound = float(entry["limits"]["voltage_v"])
    lines = log_csv_text(quiet_columns(entry, read_plan(folder)["sample_time_s"])).splitlines()
    time_s, _, counts = lines[101].split(",")
    lines[101] = f"{time_s},{logged.format(bound=bound)},{counts}"
    (folder / f"{entry['name']}.csv").write_text("\n".join(lines) + "\n")
    return folder, bound


@pytest.mark.parametrize("digits", [8, 6])
def test_bound_printed_with_fewer_digits_is_accepted(plan_folder: Path, tmp_path: Path, digits: int) -> None:
    folder, bound = voltage_log(plan_folder, tmp_path, f"{{bound:.{digits}g}}")
    assert float(f"{bound:.{digits}g}") != bound  # the bound is not exact with these digits
    assert read_logs(folder)


def test_voltage_a_grid_step_over_the_bound_is_refused_in_full(plan_folder: Path, tmp_path: Path) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    over = float(entry["limits"]["voltage_v"]) + 2**-10
    shutil.rmtree(folder)
    folder, bound = voltage_log(plan_folder, tmp_path, repr(over))
    with pytest.raises(IdentificationError, match="too large") as refusal:
        read_logs(folder)
    assert f"row 102 has {over!r} V, the bound is {bound!r} V" in str(refusal.value)


# --- F11: the plan's help, the field named, Parquet record numbers, plan.json contradictions -----------------------

def test_plan_help_shows_a_single_percent_sign() -> None:
    result = seca("identify", "plan", "--help")
    assert result.returncode == 0 and "30 % off" in " ".join(result.stdout.split()) and "%%" not in result.stdout


def edited_plan(plan_folder: Path, tmp_path: Path, edit) -> Path:
    """A log folder whose plan.json is the reference plan changed by ``edit(document)``."""
    import json

    folder = tmp_path / "logs"
    folder.mkdir()
    document = json.loads((plan_folder / "plan.json").read_text())
    edit(document)
    (folder / "plan.json").write_text(json.dumps(document))
    return folder


def set_limit(key: str, value):
    return lambda d: d["experiments"][0]["limits"].__setitem__(key, value)


CONTRADICTIONS = {
    "counts_max": (set_limit("counts_max", -6000), "experiments[0].limits.counts_max", "-6000"),
    "counts_min": (set_limit("counts_min", 12), "experiments[0].limits.counts_min", "12"),
    "V_max": (lambda d: d.__setitem__("V_max", 0.5), "experiments[0].limits.voltage_v", "V_max"),
    "duration": (lambda d: d["experiments"][0].__setitem__("duration_s", 99), "experiments[0].duration_s", "99"),
    "conditions T_s": (lambda d: d["experiments"][0]["conditions"].__setitem__("sample_time_s", 0.002),
                       "experiments[0].conditions.sample_time_s", "0.002"),
    "kind": (lambda d: d["experiments"][0].__setitem__("kind", "nuke"), "experiments[0].kind", "nuke"),
    "columns": (lambda d: d.__setitem__("columns", {}), "columns", "time_s"),
}


@pytest.mark.parametrize("case", list(CONTRADICTIONS))
def test_plan_contradictions_are_refused_naming_the_field(plan_folder: Path, tmp_path: Path, case: str) -> None:
    edit, field, word = CONTRADICTIONS[case]
    folder = edited_plan(plan_folder, tmp_path, edit)
    with pytest.raises(IdentificationError) as refusal:
        read_plan(folder)
    assert field in str(refusal.value) and word in str(refusal.value), str(refusal.value)


def test_reference_plan_is_consistent(plan_folder: Path, tmp_path: Path) -> None:
    assert read_plan(edited_plan(plan_folder, tmp_path, lambda d: None))["experiments"]


def test_parquet_sample_numbers_are_records_from_1(plan_folder: Path, tmp_path: Path) -> None:
    folder, entry = log_folder_with(plan_folder, tmp_path)
    columns = quiet_columns(entry, read_plan(folder)["sample_time_s"])
    columns["voltage_v"][0] = float(entry["limits"]["voltage_v"]) + 1.0  # the first sample, data index 0
    write_parquet(folder / f"{entry['name']}.parquet", columns, "int64")
    with pytest.raises(IdentificationError, match="record 1 has") as refusal:
        read_logs(folder)
    assert "row 2" not in str(refusal.value)
