"""`seca sweep`'s orchestration (simulation/sweep/: run.py, store.py, cluster.py, progress.py): chunks on a Dask
LocalCluster, Parquet per chunk, resume, refusals of folders that are not this sweep's, the progress line, and the
command line's refusals.

The chunk mechanics are checked with a tiny synthetic runner (:func:`synthetic_units`, a closed-form function of
each unit's own random numbers, which also logs every chunk it computes), so that "the done chunks were not
recomputed" is seen from the runner's side, not only from the orchestrator's report. The real batched simulation
is checked in the tests at the end (marked slow).
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from seca.cli.main import main
from seca.cli.parser import build_parser
from seca.cli.sweep import _sweep_options
from seca.errors import OptionError
from seca.files.output import OutputError
from seca.simulation.sweep.cluster import dask_client
from seca.simulation.sweep.export import export_unit
from seca.simulation.sweep.identity import Chunking, Identity, input_digests
from seca.simulation.sweep.progress import Progress
from seca.simulation.sweep.run import SweepInterrupted, SweepRun, run_sweep
from seca.simulation.sweep.store import open_folder

# --- a stand-in for the batched simulation (the tests' own; importable by the workers through sys.path) ----------


@dataclass(frozen=True)
class SyntheticSpec:
    samples: int
    seed: int
    log: str  # a file each computed chunk appends "start stop" to
    hardware: None = None

    def parameter_names(self) -> tuple[str, ...]:
        return ("k_p", "R_m")


def synthetic_units(spec: SyntheticSpec, indices: np.ndarray) -> dict[str, np.ndarray]:
    """Per unit: two normal draws from default_rng([seed, unit]) and a metric of them; the chunk is logged."""
    draws = np.array([np.random.default_rng([spec.seed, int(i)]).normal(size=2) for i in indices]).reshape(-1, 2)
    with open(spec.log, "a", encoding="utf-8") as stream:
        stream.write(f"{int(indices[0])} {int(indices[-1]) + 1}\n")
    metric = np.exp(0.3 * draws[:, 0]) + 0.01 * draws[:, 1] ** 2
    return {"unit": np.asarray(indices, dtype=np.int64), "k_p": 1 + 0.1 * draws[:, 0], "R_m": 1 + 0.05 * draws[:, 1],
            "free_space.stroke_rms_mm": metric, "passed": metric < 1.4}


def logged_chunks(spec: SyntheticSpec) -> list[tuple[int, int]]:
    if not os.path.exists(spec.log):
        return []
    lines = Path(spec.log).read_text(encoding="utf-8").split()
    return sorted((int(a), int(b)) for a, b in zip(lines[::2], lines[1::2], strict=True))


@pytest.fixture
def sweep_file(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text("samples = 23\nseed = 7\n", encoding="utf-8")
    return path


def make_spec(tmp_path: Path, samples: int = 23, seed: int = 7, name: str = "log") -> SyntheticSpec:
    return SyntheticSpec(samples, seed, str(tmp_path / f"{name}.txt"))


def run(sweep_path: Path, spec: SyntheticSpec, out: Path, **options) -> SweepRun:
    options.setdefault("workers", 1)
    return run_sweep(sweep_path, spec, out, runner=synthetic_units, quiet=True, **options)


def assert_same_table(first: dict[str, np.ndarray], second: dict[str, np.ndarray]) -> None:
    assert list(first) == list(second)
    for name in first:
        assert first[name].dtype == second[name].dtype, name
        assert np.array_equal(first[name], second[name], equal_nan=first[name].dtype.kind == "f"), name


# --- chunking ------------------------------------------------------------------------------------------------------

def test_chunks_cover_every_unit_once_in_order() -> None:
    assert Chunking(10, 3).ranges() == [(0, 3), (3, 6), (6, 9), (9, 10)]
    assert Chunking(6, 3).ranges() == [(0, 3), (3, 6)]
    assert Chunking(2, 200).ranges() == [(0, 2)]


# --- on a LocalCluster ---------------------------------------------------------------------------------------------

def test_same_table_for_one_and_two_workers_and_any_chunk_size(tmp_path: Path, sweep_file: Path) -> None:
    spec = make_spec(tmp_path)
    one = run(sweep_file, spec, tmp_path / "one", workers=1, chunk_size=23)
    two = run(sweep_file, spec, tmp_path / "two", workers=2, chunk_size=4)
    assert len(two.computed) == 6 and len(one.computed) == 1
    assert_same_table(one.table, two.table)
    direct = synthetic_units(spec, np.arange(23))  # the runner on every unit at once, no Dask, no Parquet
    assert_same_table(one.table, {name: np.asarray(values) for name, values in direct.items()})


def test_an_interrupted_sweep_resumes_without_recomputing_the_done_chunks(tmp_path: Path, sweep_file: Path) -> None:
    spec = make_spec(tmp_path)
    reference = run(sweep_file, make_spec(tmp_path, name="reference"), tmp_path / "reference", chunk_size=5)
    out = tmp_path / "out"
    written: list[int] = []

    def stop_after_two(index: int) -> None:
        written.append(index)
        if len(written) == 2:
            raise SweepInterrupted("test: stop after two chunks")

    with pytest.raises(SweepInterrupted):
        run(sweep_file, spec, out, chunk_size=5, on_chunk=stop_after_two)
    done = sorted(p.name for p in (out / "chunks").iterdir())
    assert done == [f"chunk-{i:05d}.parquet" for i in sorted(written)]
    before = {name: (os.stat(out / "chunks" / name).st_ino, os.stat(out / "chunks" / name).st_mtime_ns)
              for name in done}
    computed_first = logged_chunks(spec)
    Path(spec.log).unlink()

    resumed = run(sweep_file, spec, out)  # no --chunk-size: the folder's chunking (5) is kept
    assert resumed.reused == sorted(written)
    assert sorted(resumed.computed) == sorted(set(range(5)) - set(written))
    assert not set(logged_chunks(spec)) & {(5 * i, min(5 * i + 5, 23)) for i in written}  # the runner's own log
    assert len(logged_chunks(spec)) == 3 and len(computed_first) >= 2
    for name, stamp in before.items():  # the done chunks were not rewritten
        assert (os.stat(out / "chunks" / name).st_ino, os.stat(out / "chunks" / name).st_mtime_ns) == stamp
    assert_same_table(resumed.table, reference.table)


def test_a_killed_write_is_recovered_and_recomputed(tmp_path: Path, sweep_file: Path) -> None:
    """The two states a kill inside a chunk's write can leave: a hidden temporary, and a chunk listed as pending
    whose rename never happened. The next run deletes the first and computes the chunk again."""
    spec = make_spec(tmp_path)
    out = tmp_path / "out"
    first = run(sweep_file, spec, out, chunk_size=10)
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    lost = "chunks/chunk-00001.parquet"
    manifest["pending"] = {lost: manifest["files"].pop(lost)}
    (out / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    os.replace(out / lost, out / "chunks" / ".chunk-00001.parquet.part-abc123")
    Path(spec.log).unlink()
    again = run(sweep_file, spec, out)
    assert again.computed == [1] and again.reused == [0, 2]
    assert logged_chunks(spec) == [(10, 20)]
    assert not (out / "chunks" / ".chunk-00001.parquet.part-abc123").exists()
    assert_same_table(again.table, first.table)


def failing_units(spec: SyntheticSpec, indices: np.ndarray) -> dict[str, np.ndarray]:
    from seca.errors import HardwareError

    raise HardwareError("test: plant", "a test rule", "this runner always fails")


def test_a_failed_first_run_leaves_no_folder_behind(tmp_path: Path, sweep_file: Path) -> None:
    from seca.errors import HardwareError

    with pytest.raises(HardwareError, match="always fails"):
        run_sweep(sweep_file, make_spec(tmp_path), tmp_path / "new", workers=1, runner=failing_units,
                        quiet=True)
    assert not (tmp_path / "new").exists()


# --- refusals (no cluster is started: the folder is checked first) ------------------------------------------------

def finished_folder(tmp_path: Path, sweep_file: Path) -> Path:
    out = tmp_path / "out"
    run(sweep_file, make_spec(tmp_path), out, chunk_size=12)
    return out


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_folder_of_another_sweep_file_is_refused_and_left_as_it_was(tmp_path: Path, sweep_file: Path) -> None:
    out = finished_folder(tmp_path, sweep_file)
    before = snapshot(out)
    other = tmp_path / "other.toml"
    other.write_text("samples = 23\nseed = 8\n", encoding="utf-8")
    with pytest.raises(OutputError, match="another sweep") as refusal:
        run(other, make_spec(tmp_path, seed=8), out)
    assert "\n" not in str(refusal.value)
    assert snapshot(out) == before


def test_a_foreign_chunk_is_refused_not_mixed(tmp_path: Path, sweep_file: Path) -> None:
    """A chunk copied in from another sweep's folder is not this sweep's: unlisted (refused), or, over a listed
    one, modified (refused)."""
    out = finished_folder(tmp_path, sweep_file)
    other = tmp_path / "other.toml"
    other.write_text("samples = 23\nseed = 8\n", encoding="utf-8")
    foreign = tmp_path / "foreign"
    run(other, make_spec(tmp_path, seed=8, name="foreign"), foreign, chunk_size=12)
    shutil.copy(foreign / "chunks" / "chunk-00000.parquet", out / "chunks" / "chunk-00000.parquet")
    with pytest.raises(OutputError, match=re.escape("changed since seca wrote them: chunks/chunk-00000.parquet")):
        run(sweep_file, make_spec(tmp_path), out)
    shutil.copy(foreign / "chunks" / "chunk-00000.parquet", out / "chunks" / "chunk-00007.parquet")
    with pytest.raises(OutputError, match=re.escape("did not write there: chunks/chunk-00007.parquet")):
        run(sweep_file, make_spec(tmp_path), out)


def test_a_folder_seca_did_not_write_is_never_touched(tmp_path: Path, sweep_file: Path) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(OutputError, match="not a seca sweep folder"):
        run(sweep_file, make_spec(tmp_path), out)
    assert snapshot(out) == {"notes.txt": b"mine"}
    link = tmp_path / "link"
    link.symlink_to(out)
    with pytest.raises(OutputError, match="symlink"):
        run(sweep_file, make_spec(tmp_path), link)


def test_a_user_file_added_to_a_sweep_folder_is_refused(tmp_path: Path, sweep_file: Path) -> None:
    out = finished_folder(tmp_path, sweep_file)
    (out / "chunks" / "my-analysis.csv").write_text("1,2\n", encoding="utf-8")
    with pytest.raises(OutputError, match=re.escape("my-analysis.csv")):
        run(sweep_file, make_spec(tmp_path), out)
    assert (out / "chunks" / "my-analysis.csv").read_text(encoding="utf-8") == "1,2\n"


def test_another_chunk_size_is_refused_when_asked_for(tmp_path: Path, sweep_file: Path) -> None:
    out = finished_folder(tmp_path, sweep_file)
    with pytest.raises(OutputError, match="chunk_size"):
        run(sweep_file, make_spec(tmp_path), out, chunk_size=5)


def test_a_changed_hardware_file_makes_the_folder_another_sweeps(tmp_path: Path, sweep_file: Path) -> None:
    """The chunks depend on the hardware file the sweep names: the manifest holds its sha256 too."""
    hardware = tmp_path / "hw.toml"
    hardware.write_text("a = 1\n", encoding="utf-8")
    spec = make_spec(tmp_path)
    identity = Identity(input_digests(sweep_file, _WithHardware(hardware)), "1", Chunking(23, 5))
    open_folder(tmp_path / "out", identity).save_manifest()
    hardware.write_text("a = 2\n", encoding="utf-8")
    changed = Identity(input_digests(sweep_file, _WithHardware(hardware)), "1", Chunking(23, 5))
    with pytest.raises(OutputError, match="hardware"):
        open_folder(tmp_path / "out", changed)
    del spec


@dataclass(frozen=True)
class _WithHardware:
    hardware: Path


# --- progress ------------------------------------------------------------------------------------------------------

def test_progress_line_shows_units_rate_and_eta() -> None:
    stream = io.StringIO()
    progress = Progress(total=100, done=20, enabled=True, stream=stream)
    progress.start -= 2.0  # 2 s ago
    progress.advance(40)
    line = stream.getvalue().rsplit("\r", 1)[-1]
    assert "60/100 units (60 %)" in line
    rate = float(line.split("units/s")[0].rsplit(",", 1)[-1])
    assert 15.0 < rate <= 20.0  # the 40 computed units over ~2 s; the 20 resumed ones do not count
    assert "ETA 2 s" in line or "ETA 3 s" in line
    quiet = io.StringIO()
    silent = Progress(total=10, done=0, enabled=False, stream=quiet)
    silent.advance(10)
    silent.close()
    assert quiet.getvalue() == ""


# --- the command line's refusals: one line, exit 2, no cluster started ---------------------------------------------

@pytest.mark.parametrize(("arguments", "field"), [
    (("--workers", "0"), "--workers"),
    (("--workers", "two"), "--workers"),
    (("--chunk-size", "-3"), "--chunk-size"),
    (("--chunk-size", "1e3"), "--chunk-size"),
    (("--sobol", "1"), "--sobol"),
    (("--sobol", "100"), "--sobol"),
    (("--scheduler", "http://example:8786"), "--scheduler"),
    (("--scheduler", "tcp://host:8786\n; rm -rf /"), "--scheduler"),
    (("--scheduler", "tcp://host:8786", "--workers", "2"), "--workers"),
    (("--unit", "3"), "--export"),
    (("--unit", "-1", "--export", "x"), "--unit"),
])
def test_bad_options_are_one_line_and_exit_2(arguments: tuple[str, ...], field: str, sweep_file: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(sweep_file), *arguments]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"seca sweep: error: {field}: "), captured.err
    assert "Traceback" not in captured.err and captured.out == ""


@pytest.mark.parametrize(("arguments", "field"), [
    (("--workers", "0"), "--workers"),
    (("--sobol", "100"), "--sobol"),
    (("--scheduler", "http://example:8786"), "--scheduler"),
    (("--scheduler", "tcp://host:8786", "--workers", "2"), "--workers"),
    (("--unit", "3"), "--export"),
])
def test_bad_options_are_option_errors(arguments: tuple[str, ...], field: str, sweep_file: Path) -> None:
    """A flag's refusal is an OptionError (a sweep file's is a SweepError: tests/simulation/test_sweep_file.py)."""
    with pytest.raises(OptionError) as refusal:
        _sweep_options(build_parser().parse_args(["sweep", str(sweep_file), *arguments]))
    assert refusal.value.key == field


def test_an_exported_unit_outside_the_sweep_is_an_option_error(tmp_path: Path) -> None:
    with pytest.raises(OptionError, match="a unit of the sweep, 0 to 22"):
        export_unit(make_spec(tmp_path), 23, tmp_path / "unit")
    assert not (tmp_path / "unit").exists()


# --- the real batched simulation on a LocalCluster (slow: each worker loads the generated controller) -------------

@pytest.fixture(scope="module")
def real_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """8 units of the reference hardware on a 0.5 s free-space trajectory (tests/small_sweep.py)."""
    from small_sweep import make_sweep

    return make_sweep(tmp_path_factory.mktemp("real"))


@pytest.mark.slow
def test_real_sweep_is_the_same_for_any_workers_and_chunking(real_sweep: Path, tmp_path: Path) -> None:
    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep.file import load_sweep

    spec = load_sweep(real_sweep)
    one = run_sweep(real_sweep, spec, tmp_path / "one", workers=1, chunk_size=8, quiet=True)
    two = run_sweep(real_sweep, spec, tmp_path / "two", workers=2, chunk_size=3, quiet=True)
    assert len(one.computed) == 1 and len(two.computed) == 3
    direct = run_units(spec, range(8))  # in this process, one batch, no Dask, no Parquet
    for table in (two.table, direct):
        assert list(table) == list(one.table)
        for name in one.table:
            values = np.asarray(table[name])
            assert np.array_equal(one.table[name], values, equal_nan=values.dtype.kind == "f"), name


@pytest.mark.slow
def test_seca_sweep_command_runs_resumes_and_exports_a_unit(real_sweep: Path, tmp_path: Path) -> None:
    from seca_command import run_seca

    out = tmp_path / "out"
    first = run_seca("sweep", real_sweep, "--out", out, "--workers", "2", "--chunk-size", "4")
    assert first.returncode == 0, first.stderr
    assert "8 units (chunks: 2 computed, 0 resumed)" in first.stdout and "yield " in first.stdout
    assert first.stderr == ""  # not a terminal: no progress line, and no log lines of Dask
    for name in ("summary.json", "report.md", "report.html", "tornado.svg", "tornado.png", "distributions.svg"):
        assert (out / name).is_file(), name
    document = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    again = run_seca("sweep", real_sweep, "--out", out, "--json")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout) == document  # resumed: the same answer from the same chunks
    worst = document["worst"]["free_space.stroke_rms_mm"][0]
    export = tmp_path / "unit"
    exported = run_seca("sweep", real_sweep, "--unit", str(worst["unit"]), "--export", export)
    assert exported.returncode == 0, exported.stderr
    command = exported.stdout.split("rerun: ", 1)[1].split()
    assert command[:3] == ["seca", "simulate", "free-space"]
    rerun = run_seca(*command[1:], "--json")
    assert rerun.returncode == 0, rerun.stderr
    rms = json.loads(rerun.stdout)["controllers"]["asmc_dob"]["rms_mm"]
    assert rms == pytest.approx(worst["value"], rel=1e-12)


def test_the_sobol_design_maps_uniform_numbers_as_the_draw_does(real_sweep: Path) -> None:
    """At a unit's own uniform numbers the design's mapping gives that unit's draw (sweep_file.draw_unit)."""
    from seca.files.paths import REPO_ROOT
    from seca.simulation.sweep import sobol as sweep_sobol
    from seca.simulation.sweep.file import CONDITIONS, TOLERANCES, draw_unit, load_sweep, uniform_numbers

    slots = {name: k for k, name in enumerate((*TOLERANCES, *CONDITIONS, *(f"{n}_measurement" for n in TOLERANCES)))}
    per_unit = load_sweep(REPO_ROOT / "examples" / "sweeps" / "reference_per_unit.toml")  # measurement errors too
    assert any(name.endswith("_measurement") for name in per_unit.parameter_names())
    for spec in (load_sweep(real_sweep), per_unit):
        names = list(spec.parameter_names())
        for index in (0, 5, 123):
            u = uniform_numbers(spec.seed, index)
            drawn = sweep_sobol.drawn_values(spec, names, np.array([u[slots[n]] for n in names]))
            assert drawn == draw_unit(spec, index)
    assert "mu" not in sweep_sobol.design_parameters(load_sweep(real_sweep))  # free space: the clutch's mu is unused


def design_equals_run_units(sweep_path: Path, units: list[int]) -> None:
    """The design's route at units' own draws gives run_units' metrics for those units, bit for bit."""
    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep import sobol as sweep_sobol
    from seca.simulation.sweep.file import draw_unit, load_sweep

    spec = load_sweep(sweep_path)
    design = sweep_sobol.design_units(spec, [draw_unit(spec, i) for i in units])
    table = run_units(spec, units)
    assert design and set(design) <= set(table)
    for name, values in design.items():
        assert np.array_equal(values, table[name], equal_nan=True), name


def test_the_design_route_equals_run_units_in_free_space(real_sweep: Path) -> None:
    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep import sobol as sweep_sobol
    from seca.simulation.sweep.file import draw_unit, load_sweep

    design_equals_run_units(real_sweep, [0, 3, 6])
    spec = load_sweep(real_sweep)  # the comparison sees another unit's draw
    other = sweep_sobol.design_units(spec, [draw_unit(spec, 1)])["free_space.stroke_rms_mm"]
    assert not np.array_equal(other, run_units(spec, [0])["free_space.stroke_rms_mm"])


@pytest.mark.slow
def test_the_design_route_equals_run_units_in_engagement() -> None:
    from seca.files.paths import REPO_ROOT

    design_equals_run_units(REPO_ROOT / "examples" / "sweeps" / "reference_engagement.toml", [0, 1])


@pytest.mark.slow
def test_sobol_indices_of_a_small_design_on_the_cluster(real_sweep: Path) -> None:
    from seca.simulation.sweep import sobol as sweep_sobol
    from seca.simulation.sweep.file import load_sweep

    spec = load_sweep(real_sweep)
    with dask_client(2, None) as client:
        result = sweep_sobol.sobol_analysis(spec, 4, client, chunk_size=16)
    names = sweep_sobol.design_parameters(spec)
    assert result["points"] == 4 * (len(names) + 2) and result["parameters"] == names
    rows = result["metrics"]["free_space.stroke_rms_mm"]
    assert {r["parameter"] for r in rows} == set(names)
    assert all(math.isfinite(r["ST"]) and math.isfinite(r["ST_conf"]) for r in rows)


def children_of(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc: no procps needed)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


@pytest.mark.slow
def test_a_killed_seca_sweep_stops_its_cluster_and_resumes(real_sweep: Path, tmp_path: Path) -> None:
    """SIGTERM after the first chunk: exit 130 with one line, no worker process left, and the rerun computes only
    the chunks that were not written."""
    import signal
    import subprocess
    import time

    from seca_command import seca_executable

    out = tmp_path / "out"
    process = subprocess.Popen([seca_executable(), "sweep", str(real_sweep), "--out", str(out), "--workers", "1",
                                "--chunk-size", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / "chunks").glob("chunk-*.parquet")):
        time.sleep(0.2)
    workers = children_of(process.pid)
    assert workers  # the LocalCluster's worker process
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert stderr.splitlines() == [f"seca sweep: interrupted; the chunks written are kept in {out}: the same "
                                   "command resumes"]
    deadline = time.monotonic() + 15  # the worker processes end with their nanny's shutdown
    while time.monotonic() < deadline and any(Path(f"/proc/{pid}").exists() for pid in workers):
        time.sleep(0.2)
    assert [pid for pid in workers if Path(f"/proc/{pid}").exists()] == []
    written = len(list((out / "chunks").glob("chunk-*.parquet")))
    assert 1 <= written < 8
    from seca_command import run_seca

    again = run_seca("sweep", real_sweep, "--out", out)
    assert again.returncode == 0, again.stderr
    assert f"8 units (chunks: {8 - written} computed, {written} resumed)" in again.stdout


def test_sweep_help_stands_alone(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_status:
        main(["sweep", "--help"])
    assert exit_status.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for word in ("usage: seca sweep", "--workers", "--scheduler", "--chunk-size", "--sobol", "--unit", "--export",
                 "resumes", "yield"):
        assert word in text, word
    assert "shared/" not in text and "SPEC.md" not in text


def test_a_second_run_into_the_folder_is_refused_before_it_touches_the_first(tmp_path: Path,
                                                                             sweep_file: Path) -> None:
    """A second identical sweep into a folder a first one is writing is refused by the folder's lock before it reads
    or cleans anything: the first's hidden temporary stays and the first finishes (before, the second deleted the
    first's temporaries, then was refused, and the first failed writing its next chunk)."""
    spec = make_spec(tmp_path)
    out = tmp_path / "out"
    seen: list[bool] = []

    def second_run(index: int) -> None:
        if seen:
            return
        temporary = out / "chunks" / ".chunk-00004.parquet.part-inflight"  # what the first is writing next
        temporary.write_bytes(b"half a chunk")
        with pytest.raises(OutputError, match="another seca sweep is writing into this folder"):
            run(sweep_file, spec, out, chunk_size=5)
        seen.append(temporary.exists())
        temporary.unlink()

    first = run(sweep_file, spec, out, chunk_size=5, on_chunk=second_run)
    assert seen == [True]
    assert sorted(first.computed) == [0, 1, 2, 3, 4] and len(first.table["unit"]) == 23


def test_ctrl_c_in_a_terminal_is_one_line_though_the_workers_get_it_too(real_sweep: Path, tmp_path: Path) -> None:
    """A terminal sends SIGINT to the whole process group, the cluster's worker processes included: seca prints
    one line and exits 130; the workers, started with SIGINT ignored, print no traceback of their own."""
    import signal
    import subprocess
    import time

    from seca_command import as_from_a_terminal, seca_executable

    out = tmp_path / "out"
    process = subprocess.Popen([seca_executable(), "sweep", str(real_sweep), "--out", str(out), "--workers", "2",
                                "--chunk-size", "2", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True, preexec_fn=as_from_a_terminal)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / "chunks").glob("chunk-*.parquet")):
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr[-2000:]
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr[-2000:]
