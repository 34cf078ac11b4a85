"""Every input file seca takes goes through one reader (seca.files.inputs), and each reader holds against the same
hostile files (issue 27): a FIFO (waited on for ever before), a folder, a symlink to /dev/zero (read until
MemoryError before), a file over the size limit, a 30000-deep nested array that fits the size limit (a 3000-line
RecursionError before), a document nested deeper than the limit, bytes that are not UTF-8, and random bytes
(hypothesis). The property: an InputError of one line, naming the rule, within a few seconds; nothing else.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seca.errors import InputError
from seca.files.inputs import MAX_NESTING
from seca.files.paths import REPO_ROOT
from seca.hardware.file import load_hardware_file
from seca.identification import logs as log_module
from seca.identification.design import plan_from_hardware
from seca.identification.drive import read_drive
from seca.identification.logs import read_logs
from seca.identification.plan_file import MAX_PLAN_BYTES, read_plan, write_plan
from seca.simulation import tuning
from seca.simulation.scenario import load_scenario
from seca.simulation.sweep.file import load_sweep

REFERENCE = REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"
#: a reader that takes longer than this on one file hangs (the slowest, a 64 KiB TOML, takes about 0.1 s)
PER_FILE_S = 20


@pytest.fixture(scope="module")
def plan_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("readers") / "plan"
    write_plan(plan_from_hardware(REFERENCE), folder)
    return folder


@pytest.fixture(autouse=True)
def small_log_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    """The log reader's 64 MiB limit, made 64 KiB here: the same rule without writing 64 MiB per case."""
    monkeypatch.setattr(log_module, "MAX_LOG_BYTES", 64 * 1024)


class Reader:
    """One input file of seca: where it goes in a folder and the function that reads it (the product's own)."""

    def __init__(self, name: str, filename: str, read: Callable[[Path], object], limit: int,
                 structured: bool = True) -> None:
        self.name, self.filename, self.read, self.limit, self.structured = name, filename, read, limit, structured

    def place(self, folder: Path, plan_folder: Path) -> Path:
        """The path of the file in a fresh ``folder`` laid out for the reader (a log folder holds plan.json)."""
        folder.mkdir(parents=True, exist_ok=True)
        if self.name.startswith("log") or self.name == "drive.toml":
            shutil.copy(plan_folder / "plan.json", folder / "plan.json")
        return folder / self.filename


def _first_experiment(plan_folder: Path) -> str:
    return read_plan(plan_folder)["experiments"][0]["name"]


def readers(plan_folder: Path) -> list[Reader]:
    experiment = _first_experiment(plan_folder)
    key = {"hardware_sha256": "x"}
    return [
        Reader("hardware", "hw.toml", load_hardware_file, 64 * 1024),
        Reader("scenario", "scenario.toml", load_scenario, 64 * 1024),
        Reader("sweep", "sweep.toml", load_sweep, 64 * 1024),
        Reader("plan.json", "plan.json", lambda path: read_plan(path.parent), MAX_PLAN_BYTES),
        Reader("drive.toml", "drive.toml", lambda path: read_drive(path.parent, 12.0), 64 * 1024),
        Reader("log.csv", f"{experiment}.csv", lambda path: read_logs(path.parent), 64 * 1024, structured=False),
        Reader("log.parquet", f"{experiment}.parquet", lambda path: read_logs(path.parent), 64 * 1024,
               structured=False),
        Reader("gains", "gains.json", lambda path: tuning.read_gains_file(path, key), tuning.MAX_GAINS_BYTES),
    ]


READER_NAMES = ("hardware", "scenario", "sweep", "plan.json", "drive.toml", "log.csv", "log.parquet", "gains")


def reader_named(name: str, plan_folder: Path) -> Reader:
    return next(r for r in readers(plan_folder) if r.name == name)


class Hang(Exception):  # noqa: N818 (what happened, not an error of seca)
    pass


def _alarm(signum: int, frame: object) -> None:
    raise Hang


def refused(reader: Reader, path: Path) -> InputError:
    """The reader on ``path``: it raises an InputError of one line within :data:`PER_FILE_S`, nothing else."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(PER_FILE_S)
    try:
        reader.read(path)
    except InputError as error:
        assert "\n" not in str(error), str(error)
        return error
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    raise AssertionError(f"{reader.name}: {path.name} was accepted")


def deep(kind: str, depth: int) -> bytes:
    if kind == "json":
        return ("[" * depth + "]" * depth).encode()
    return ("a = " + "[" * depth + "]" * depth + "\n").encode()


def _format(reader: Reader) -> str:
    return "json" if reader.filename.endswith(".json") else "toml"


CASES = ("fifo", "folder", "dev-zero", "oversize", "30000 deep", "nested past the limit", "not UTF-8")


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", READER_NAMES)
def test_every_reader_refuses_every_hostile_file_in_one_line(plan_folder: Path, tmp_path: Path, name: str,
                                                             case: str) -> None:
    reader = reader_named(name, plan_folder)
    path = reader.place(tmp_path / "in", plan_folder)
    rules = {"fifo": "a regular file", "folder": "a regular file", "dev-zero": "a regular file", "oversize": "size",
             "not UTF-8": "UTF-8"}
    if case == "fifo":
        os.mkfifo(path)
    elif case == "folder":
        path.mkdir()
    elif case == "dev-zero":
        path.symlink_to("/dev/zero")
    elif case == "oversize":
        path.write_bytes(b"#" * (reader.limit + 1) if reader.structured else b"x" * (reader.limit + 1))
    elif case == "30000 deep":
        path.write_bytes(deep(_format(reader), 30000))
    elif case == "nested past the limit":
        path.write_bytes(deep(_format(reader), MAX_NESTING + 1))
    else:
        path.write_bytes(b"\xff\xfe\x00not text")
    error = refused(reader, path)
    if case in rules and not (reader.name == "log.parquet" and case == "not UTF-8"):
        assert rules[case] in error.rule, (error.rule, str(error))
    if case in ("30000 deep", "nested past the limit") and reader.structured:
        assert "nest" in str(error), str(error)


@pytest.mark.parametrize("name", READER_NAMES)
def test_random_bytes_are_refused_in_one_line_by_every_reader(plan_folder: Path, name: str,
                                                              tmp_path_factory: pytest.TempPathFactory) -> None:
    reader = reader_named(name, plan_folder)

    @settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.binary(max_size=512) | st.text(alphabet="[]{}=,\"'a1. \n#:", max_size=400).map(str.encode))
    def check(data: bytes) -> None:
        path = reader.place(tmp_path_factory.mktemp(reader.name.replace(".", "-")), plan_folder)
        path.write_bytes(data)
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.alarm(PER_FILE_S)
        try:
            reader.read(path)
        except InputError as error:
            assert "\n" not in str(error)
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, previous)

    check()


def test_the_shipped_files_still_read(plan_folder: Path) -> None:
    """The readers accept what they should: the reference hardware, the shipped scenarios and sweep, a plan."""
    assert load_hardware_file(REFERENCE).values
    assert load_scenario(REPO_ROOT / "examples" / "scenarios" / "engagement.toml")["trajectory"]
    assert load_sweep(REPO_ROOT / "examples" / "sweeps" / "reference.toml").samples > 0
    assert read_plan(plan_folder)["experiments"]


def test_a_symlinked_plan_json_is_refused(plan_folder: Path, tmp_path: Path) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    (folder / "plan.json").symlink_to(plan_folder / "plan.json")
    with pytest.raises(InputError, match="symlink"):
        read_plan(folder)


# --- Parquet: the footer is checked before any column is read ----------------------------------------------------

def dictionary_bomb(path: Path, column: str, rows: int = 3000, width: int = 1_000_000) -> None:
    """A Parquet log whose column ``column`` is one ``width``-byte string repeated ``rows`` times, dictionary
    encoded and compressed, without the Arrow schema (so a reader decodes it dense): about 11 KB on disk,
    rows x width bytes (3 GB) when read. Built from its dictionary: the test itself never holds the 3 GB."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    bomb = pa.DictionaryArray.from_arrays(pa.array(np.zeros(rows, np.int32)), pa.array(["A" * width]))
    table = pa.table({"time_s": pa.array(np.arange(rows) * 1e-3), "voltage_v": pa.array(np.zeros(rows)),
                      "encoder_counts": pa.array(np.zeros(rows, np.int64)), column: bomb})
    pq.write_table(table, path, compression="zstd", store_schema=False)


@pytest.mark.parametrize(("column", "words"), [("notes", ("notes", "unknown column")),
                                               ("force_n", ("force_n", "a numeric column"))])
def test_a_parquet_dictionary_bomb_is_refused_before_it_is_read(plan_folder: Path, tmp_path: Path, column: str,
                                                                words: tuple[str, ...]) -> None:
    """`seca identify check` on an 11 KB Parquet log that decodes to 3 GB (the peak was 3.3 GB RSS before):
    refused on its footer (an unknown column, or a known one that holds text), the process's peak memory what its
    start-up takes."""
    folder = tmp_path / "logs"
    folder.mkdir()
    shutil.copy(plan_folder / "plan.json", folder / "plan.json")
    path = folder / f"{_first_experiment(plan_folder)}.parquet"
    dictionary_bomb(path, column)
    assert path.stat().st_size < 100_000
    probe = ("import resource, sys\nfrom seca.cli.main import main\nstatus = main(sys.argv[1:])\n"
             "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\nsys.exit(status)\n")
    done = subprocess.run([sys.executable, "-c", probe, "identify", "check", "--logs", str(folder)],
                          capture_output=True, text=True, timeout=120, check=False)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 2, done.stderr
    assert all(word in lines[0] for word in words), lines[0]
    assert int(lines[1]) < 600_000, f"peak RSS {int(lines[1]) // 1024} MB"  # kB: start-up is about 200 MB


def test_a_numeric_column_that_decodes_larger_than_its_rows_is_refused(plan_folder: Path, tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """The footer's decoded sizes are checked against the rows: an honest log passes with the margins of
    :data:`PARQUET_BYTES_PER_ROW`; with the allowance cut to 1 byte a row and no overhead, the same file's columns
    are refused, naming the first, before any column is read."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = tmp_path / "logs"
    folder.mkdir()
    shutil.copy(plan_folder / "plan.json", folder / "plan.json")
    path = folder / f"{_first_experiment(plan_folder)}.parquet"
    n = 100
    pq.write_table(pa.table({"time_s": pa.array(np.arange(n) * 1e-3), "voltage_v": pa.array(np.zeros(n)),
                             "encoder_counts": pa.array(np.zeros(n, np.int64))}), path)
    assert read_logs(folder)
    monkeypatch.setattr(log_module, "PARQUET_BYTES_PER_ROW", 1)
    monkeypatch.setattr(log_module, "PARQUET_CHUNK_OVERHEAD", 0)
    read = []
    monkeypatch.setattr(pq.ParquetFile, "read", lambda self, *a, **k: read.append(1))
    with pytest.raises(InputError, match=r"time_s.*decoded size within the rows"):
        read_logs(folder)
    assert not read


# --- the command line: one line, exit 2 -------------------------------------------------------------------------------

def seca(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "seca.cli.main", *arguments], capture_output=True, text=True,
                          timeout=120, check=False)


@pytest.fixture
def deep_files(tmp_path: Path) -> Iterator[Path]:
    yield tmp_path


@pytest.mark.parametrize("which", ["sweep", "scenario"])
def test_a_deeply_nested_sweep_or_scenario_file_is_one_line(deep_files: Path, which: str) -> None:
    """The reproducer of issue 27: a 30000-deep array that fits the 64 KiB limit, in a sweep file or in the
    scenario file of `seca simulate`: one line, exit 2 (a 3002-line RecursionError traceback before)."""
    path = deep_files / f"{which}.toml"
    path.write_bytes(deep("toml", 30000))
    command = ("sweep", str(path), "--out", str(deep_files / "out")) if which == "sweep" else (
        "simulate", "free-space", "--scenario", str(path))
    done = seca(*command)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert "nested" in lines[0]
    assert not (deep_files / "out").exists()


def test_a_fifo_drive_toml_is_refused_by_identify_fit(plan_folder: Path, tmp_path: Path) -> None:
    """`seca identify fit` with drive.toml a FIFO: one line (it waited for ever before)."""
    folder = tmp_path / "logs"
    folder.mkdir()
    shutil.copy(plan_folder / "plan.json", folder / "plan.json")
    os.mkfifo(folder / "drive.toml")
    with pytest.raises(InputError, match="regular file"):
        read_drive(folder, 12.0)
    assert json.loads((folder / "plan.json").read_text())


@pytest.mark.parametrize(("name", "text"), [
    ("sweep", 'hardware = "x.toml"\nsamples = 10\nseed = 1\n[tolerances.k_p]\ndistribution = "normal"\nsigma = 1'
              + "0" * 400 + "\n"),
    ("plan.json", '{"format": "seca-identify-plan", "V_max": 1' + "0" * 400 + "}"),
    ("scenario", "[trajectory]\nduration = 1" + "0" * 400 + "\n"),
])
def test_an_integer_beyond_64_bits_is_one_line(plan_folder: Path, tmp_path: Path, name: str, text: str) -> None:
    """A 400-digit integer where a float is expected: one line (an OverflowError traceback before, in the sweep
    file's and plan.json's number rules)."""
    reader = reader_named(name, plan_folder)
    path = reader.place(tmp_path / "in", plan_folder)
    path.write_text(text, encoding="utf-8")
    assert "64-bit integer" in refused(reader, path).rule


# --- seca simulate checks a scenario's contents before any run ------------------------------------------------------

@pytest.mark.parametrize(("edit", "key"), [
    (("duration = ", 'duration = "1.5"  #'), "trajectory.duration"),
    (("duration = ", "duration = nan  #"), "trajectory.duration"),
    (("duration = ", "duration = 1e7  #"), "trajectory.duration"),
    (("duration = ", "duration = 0  #"), "trajectory.duration"),
    (("duration = ", "duration = -1.0  #"), "trajectory.duration"),
    (("coulomb_factor = ", 'coulomb_factor = "x"  #'), "mismatch.coulomb_factor"),
    (("[disturbance]\ntorque = ", "[disturbance]\ntorque = [1]  #"), "disturbance.torque"),
])
def test_simulate_refuses_a_scenario_value_outside_its_rule(tmp_path: Path, edit: tuple[str, str], key: str) -> None:
    """The hostile review's rows: each gave a traceback or a 74.5 GiB allocation in `seca simulate` (only the
    sweep checked a scenario's contents)."""
    from seca.errors import ScenarioError

    text = (REPO_ROOT / "examples" / "scenarios" / "free_space.toml").read_text(encoding="utf-8")
    assert edit[0] in text
    path = tmp_path / "x.toml"
    path.write_text(text.replace(edit[0], edit[1], 1), encoding="utf-8")
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario(path, "free_space")
    done = seca("simulate", "free-space", "--scenario", str(path))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and key in lines[0], done.stderr[-1500:]


def test_a_scenario_without_a_trajectory_is_one_line(tmp_path: Path) -> None:
    from seca.errors import ScenarioError

    path = tmp_path / "y.toml"
    path.write_text("[mismatch]\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="trajectory"):
        load_scenario(path, "free_space")


@pytest.mark.parametrize("name", ["free_space", "engagement", "engagement_rig", "engagement_launch",
                                  "engagement_shift"])
def test_the_shipped_scenarios_pass_the_check(name: str) -> None:
    experiment = "free_space" if name == "free_space" else "engagement"
    assert load_scenario(REPO_ROOT / "examples" / "scenarios" / f"{name}.toml", experiment)["trajectory"]
