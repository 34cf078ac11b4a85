"""`seca sweep` against a remote cluster and a hostile user: the spec carries what a worker needs by value, the
plausibility rule reaches the workers, the output folder records the code that computed it, ``[sensitivity]`` in
the sweep file, and absurd or hostile inputs refused with one line (the field and the rule), exit 2, nothing
written, never a traceback.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import uuid
from pathlib import Path

import numpy as np
import pytest

from seca.cli.main import main
from seca.errors import HardwareError, SweepError
from seca.files.output import MARKER, OutputError, file_sha256
from seca.files.paths import REPO_ROOT
from seca.hardware.fields import implausible_allowed
from seca.simulation.sweep import cluster
from seca.simulation.sweep.file import load_sweep
from seca.simulation.sweep.identity import (
    DEFAULT_CHUNK_SIZE,
    Chunking,
    Identity,
    code_digest,
    input_digests,
    seca_version,
)
from seca.simulation.sweep.run import compute_chunk, run_sweep
from seca.simulation.sweep.store import SweepFolder, chunk_name, open_folder, read_table, write_chunk

HARDWARE = REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"
FREE_SPACE = REPO_ROOT / "examples" / "scenarios" / "free_space.toml"
SHORT_TRAJECTORY = {"duration": 0.3, "move_start": 0.05, "move_time": 0.15, "stroke_fraction": 0.75}
TOLERANCES = """
[tolerances.k_p]
distribution = "normal"
sigma = 0.05
[tolerances.R_m]
distribution = "uniform"
half_width = 0.08
[temperature]
low = -30.0
high = 110.0
"""


def short_scenario_file(folder: Path) -> Path:
    """The shipped free-space scenario with a 0.3 s trajectory, as a file of its own."""
    import tomllib

    import tomli_w

    document = tomllib.loads(FREE_SPACE.read_text(encoding="utf-8"))
    document["trajectory"] = {**document["trajectory"], **SHORT_TRAJECTORY}
    path = folder / "scenario.toml"
    path.write_text(tomli_w.dumps(document), encoding="utf-8")
    return path


def sweep_with_own_files(folder: Path, hardware_text: str | None = None, samples: int = 3) -> Path:
    """A sweep file whose hardware file and scenario file are copies in ``folder`` (so a test may delete them)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "unit.toml").write_text(hardware_text or HARDWARE.read_text(encoding="utf-8"), encoding="utf-8")
    short_scenario_file(folder)
    path = folder / "sweep.toml"
    path.write_text(f'hardware = "unit.toml"\nsamples = {samples}\nseed = 5\n[scenario.free_space]\n'
                    f'file = "scenario.toml"\n' + TOLERANCES, encoding="utf-8")
    return path


def same_table(first: dict[str, np.ndarray], second: dict[str, np.ndarray]) -> None:
    assert list(first) == list(second)
    for name in first:
        a, b = np.asarray(first[name]), np.asarray(second[name])
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name


# --- 1. a worker never opens the user's files ------------------------------------------------------------------------

def test_a_chunk_runs_the_same_after_the_input_files_are_gone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    """A remote worker has neither the user's files nor the user's working folder: the spec pickled to it carries
    the hardware text and the scenario tables."""
    import pickle

    from seca.simulation.batch.run import run_units

    path = sweep_with_own_files(tmp_path / "inputs")
    spec = load_sweep(path)
    assert spec.hardware_text == (tmp_path / "inputs" / "unit.toml").read_text(encoding="utf-8")
    reference = run_units(spec, [0, 1])
    shipped = pickle.dumps(spec)  # what Dask sends a worker
    shutil.rmtree(tmp_path / "inputs")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    table = compute_chunk(run_units, pickle.loads(shipped), 0, 2)
    same_table(reference, table)
    assert not (tmp_path / "inputs").exists()


# --- 2. --allow-implausible reaches the workers --------------------------------------------------------------------

def implausible_hardware() -> str:
    """The reference hardware with k_m 7 % off k_t: physically fine, implausible (|k_t / k_m - 1| > 5 %); a
    unique comment so that no generation of it is cached (the worker must generate it)."""
    text = HARDWARE.read_text(encoding="utf-8")
    text, count = re.subn(r"(?m)^k_m = 0\.05 ", "k_m = 0.0535 ", text)
    assert count == 1
    return f"# test {uuid.uuid4().hex}\n{text}"


def test_an_allowed_implausible_hardware_file_is_generated_on_the_workers(tmp_path: Path) -> None:
    from seca.simulation.batch.run import run_units

    path = sweep_with_own_files(tmp_path / "inputs", implausible_hardware(), samples=2)
    refused = load_sweep(path)
    assert refused.allow_implausible is False
    with pytest.raises(HardwareError, match=r"motor\.k_t"):
        compute_chunk(run_units, refused, 0, 1)  # the rule applies where the spec says it does
    with implausible_allowed(True):
        spec = load_sweep(path)
    assert spec.allow_implausible is True
    run = run_sweep(path, spec, tmp_path / "out", workers=1, quiet=True)  # a LocalCluster worker
    with implausible_allowed(True):
        same_table(run.table, run_units(spec, [0, 1]))
    assert np.all(np.isfinite(run.table["free_space.stroke_rms_mm"]))


# --- 3. the folder records the code that computed it -----------------------------------------------------------------

def test_the_code_digest_covers_the_simulator_and_the_generator(monkeypatch: pytest.MonkeyPatch) -> None:
    from seca.simulation import backends

    digest = code_digest()
    assert re.fullmatch(r"[0-9a-f]{64}", digest) and code_digest() == digest
    monkeypatch.setattr(backends, "generator_digest", lambda: "another generator")
    assert code_digest() != digest
    monkeypatch.undo()
    original = Path.read_bytes

    def edited(path: Path) -> bytes:  # simulation/plant.py as a changed checkout would have it
        data = original(path)
        return data + b"\n# edited\n" if path.name == "plant.py" and path.parent.name == "simulation" else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    assert code_digest() != digest


def _folder_of(tmp_path: Path, code: str) -> tuple[Path, Path, object]:
    """A sweep folder started by seca code of digest ``code`` (its manifest, no chunk yet) for a real sweep file."""
    path = sweep_with_own_files(tmp_path / "inputs")
    spec = load_sweep(path)
    identity = Identity(input_digests(path, spec), seca_version(),
                              Chunking(spec.samples, DEFAULT_CHUNK_SIZE), code)
    out = tmp_path / "out"
    open_folder(out, identity).save_manifest()
    return path, out, spec


def test_a_folder_of_other_code_is_refused_with_what_to_do(tmp_path: Path) -> None:
    path, out, spec = _folder_of(tmp_path, "0" * 64)
    before = (out / MARKER).read_bytes()
    with pytest.raises(OutputError) as refusal:
        run_sweep(path, spec, out, workers=1, quiet=True)  # refused before any cluster starts
    message = str(refusal.value)
    assert "other seca code" in message and "000000000000" in message and code_digest()[:12] in message
    assert "choose a new --out or delete the folder" in message and "\n" not in message
    assert (out / MARKER).read_bytes() == before  # nothing changed


def test_a_folder_without_a_code_digest_is_refused(tmp_path: Path) -> None:
    path, out, spec = _folder_of(tmp_path, code_digest())
    document = json.loads((out / MARKER).read_text(encoding="utf-8"))
    del document["code_sha256"]  # a folder of the seca before the digest: only the version number
    (out / MARKER).write_text(json.dumps(document), encoding="utf-8")
    with pytest.raises(OutputError, match="code sha256 unrecorded"):
        run_sweep(path, spec, out, workers=1, quiet=True)


def test_the_manifest_records_the_code_digest(tmp_path: Path) -> None:
    _, out, _ = _folder_of(tmp_path, code_digest())
    assert json.loads((out / MARKER).read_text(encoding="utf-8"))["code_sha256"] == code_digest()


# --- 4. [sensitivity] in the sweep file ------------------------------------------------------------------------------

def sweep_text(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'hardware = "{HARDWARE}"\nsamples = 10\nseed = 3\n' + text, encoding="utf-8")
    return path


def test_sensitivity_sobol_in_the_sweep_file(tmp_path: Path) -> None:
    assert load_sweep(sweep_text(tmp_path, "")).sobol is None
    assert load_sweep(sweep_text(tmp_path, '[sensitivity]\nmethod = "rank"\n')).sobol is None
    assert load_sweep(sweep_text(tmp_path, '[sensitivity]\nmethod = "sobol"\nbase_samples = 64\n')).sobol == 64


@pytest.mark.parametrize(("text", "field", "rule"), [
    ('method = "morris"\n', "sensitivity.method", "one of rank, sobol"),
    ('method = "sobol"\n', "sensitivity.base_samples", "required with method"),
    ('method = "sobol"\nbase_samples = 100\n', "sensitivity.base_samples", "a power of 2"),
    ('method = "sobol"\nbase_samples = 1\n', "sensitivity.base_samples", "a power of 2"),
    ('method = "sobol"\nbase_samples = 1073741824\n', "sensitivity.base_samples", "a power of 2 from 2 to 65536"),
    ('method = "sobol"\nbase_samples = 6.4e1\n', "sensitivity.base_samples", "a power of 2"),
    ('method = "sobol"\nbase_samples = true\n', "sensitivity.base_samples", "a power of 2"),
    ('method = "rank"\nbase_samples = 64\n', "sensitivity.base_samples", "only with method"),
    ('samples = 64\n', "sensitivity.samples", "a key of"),
])
def test_sensitivity_refusals(tmp_path: Path, text: str, field: str, rule: str) -> None:
    with pytest.raises(SweepError) as refusal:
        load_sweep(sweep_text(tmp_path, "[sensitivity]\n" + text))
    assert refusal.value.key.endswith(field) and rule in refusal.value.rule


def _captured_sobol(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, *flags: str) -> int | None:
    """The base sample count `seca sweep` passes on to its summary (the sweep itself stubbed out)."""
    import seca.cli.sweep

    seen: list[int | None] = []

    class DoneError(Exception):
        pass

    def summary(args: object, spec: object, run: object, sobol: int | None, workers: int, tls: object) -> dict:
        seen.append(sobol)
        raise DoneError

    monkeypatch.setattr(seca.cli.sweep, "run_sweep", lambda *args, finish, **kwargs: finish(None))
    monkeypatch.setattr(seca.cli.sweep, "_sweep_document", summary)
    path = sweep_text(tmp_path, '[sensitivity]\nmethod = "sobol"\nbase_samples = 32\n')
    with pytest.raises(DoneError):
        main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet", *flags])
    return seen[0]


def test_the_sweep_file_asks_for_sobol_and_the_flag_overrides(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    assert _captured_sobol(tmp_path, monkeypatch) == 32
    assert _captured_sobol(tmp_path, monkeypatch, "--sobol", "8") == 8


# --- the hostile pass: absurd values, one line each ------------------------------------------------------------------

def refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """`seca sweep argv`: exit 2 and exactly one line on stderr (returned), nothing on stdout."""
    status = main(["sweep", *argv])
    captured = capsys.readouterr()
    assert status == 2, captured
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("seca sweep: error: "), captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    return lines[0]


@pytest.mark.parametrize(("option", "value", "rule"), [
    ("--workers", "0", "an integer from 1 to 64"),
    ("--workers", "1000000", "an integer from 1 to 64"),
    ("--workers", "two", "an integer from 1 to 64"),
    ("--chunk-size", "0", "an integer from 1 to 10000"),
    ("--chunk-size", "1000000000", "an integer from 1 to 10000"),
    ("--chunk-size", "-3", "an integer from 1 to 10000"),
    ("--sobol", "3", "a power of 2"),
    ("--sobol", "1048576", "a power of 2 from 2 to 65536"),
    ("--scheduler", "host:8786", "a Dask scheduler address"),
    ("--scheduler", "tcp://h$(touch x):1", "a Dask scheduler address"),
    ("--scheduler", "tcp://host:8786\nX", "a Dask scheduler address"),
])
def test_absurd_options_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str,
                                     rule: str) -> None:
    out = tmp_path / "out"
    line = refused(capsys, str(sweep_text(tmp_path, "")), "--out", str(out), option, value)
    assert option in line and rule in line
    assert not out.exists() and not (tmp_path / "x").exists()


@pytest.mark.parametrize(("text", "field", "rule"), [
    ("samples = 0\n", "samples", "an integer in [1, 1000000]"),
    ("samples = 1000000000\n", "samples", "an integer in [1, 1000000]"),
    ("samples = -5\n", "samples", "an integer in [1, 1000000]"),
    ("[tolerances.k_p]\ndistribution = 'normal'\nsigma = -0.1\n", "tolerances.k_p.sigma", "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'normal'\nsigma = nan\n", "tolerances.k_p.sigma", "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'normal'\nsigma = inf\n", "tolerances.k_p.sigma", "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'uniform'\nhalf_width = 0.1\nmean = -inf\n", "tolerances.k_p.mean",
     "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'choice'\nvalues = [0.05]\n", "tolerances.k_p.values",
     "a list of 2 to 1000"),
    ("[tolerances.k_p]\ndistribution = 'choice'\nvalues = [0.05, nan]\n", "tolerances.k_p.values",
     "a finite number"),
    ("[tolerances.k_p]\ndistribution = 'truncated_normal'\nsigma = 0.1\nlow = 0.1\nhigh = 0.2\n",
     "tolerances.k_p.low", "low < mean < high"),
    ("[tolerances.k_p]\ndistribution = 'truncated_normal'\nsigma = 0.1\nlow = -0.2\nhigh = -0.1\n",
     "tolerances.k_p.low", "low < mean < high"),
    ("[temperature]\nlow = nan\nhigh = 20.0\n", "temperature.low", "a finite number"),
    ("[mu]\nlow = 0.3\nhigh = inf\n", "mu.high", "a finite number"),
    ("[spec]\nstroke_rms_max_mm = -1.0\n", "spec.stroke_rms_max_mm", "a finite number"),
])
def test_absurd_sweep_values_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, field: str,
                                          rule: str) -> None:
    body = text if text.startswith("samples") else "samples = 10\n" + text
    path = tmp_path / "sweep.toml"
    path.write_text(f'hardware = "{HARDWARE}"\nseed = 3\n' + body, encoding="utf-8")
    out = tmp_path / "out"
    line = refused(capsys, str(path), "--out", str(out))
    assert f"{field}:" in line or f"{field} " in line, line
    assert rule in line
    assert not out.exists()


def test_a_scheduler_that_does_not_answer_is_one_line_after_a_time_out(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    import socket
    import time

    monkeypatch.setattr(cluster, "SCHEDULER_TIMEOUT_S", 3)
    with socket.socket() as listener:  # a port that accepts connections and never speaks Dask's protocol
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        port = listener.getsockname()[1]
        out = tmp_path / "out"
        start = time.monotonic()
        line = refused(capsys, str(sweep_with_own_files(tmp_path / "in")), "--out", str(out), "--scheduler",
                       f"tcp://127.0.0.1:{port}")
    assert time.monotonic() - start < 30
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot connect" in line and "after 3 s" in line
    assert not out.exists()


def test_a_closed_scheduler_port_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    monkeypatch.setattr(cluster, "SCHEDULER_TIMEOUT_S", 3)
    with socket.socket() as probe:  # a free port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    out = tmp_path / "out"
    line = refused(capsys, str(sweep_with_own_files(tmp_path / "in")), "--out", str(out), "--scheduler",
                   f"tcp://127.0.0.1:{port}")
    assert "cannot connect" in line and not out.exists()


# --- the hostile pass: a tampered folder -----------------------------------------------------------------------------

def _synthetic_folder(tmp_path: Path) -> tuple[SweepFolder, Path]:
    """A finished one-chunk sweep folder, written by the folder's own functions (no cluster)."""
    identity = Identity({"sweep": "1" * 64}, "t", Chunking(4, 4), code_digest())
    root = tmp_path / "out"
    folder = open_folder(root, identity)
    folder.save_manifest()
    write_chunk(folder, 0, (0, 4), {"unit": np.arange(4), "k_p": np.ones(4), "passed": np.ones(4, bool)})
    return folder, root


def _relist(root: Path, relative: str) -> None:
    """A hostile user who also rewrites the manifest's sha256 of the file they replaced."""
    document = json.loads((root / MARKER).read_text(encoding="utf-8"))
    document["files"][relative] = file_sha256(root / relative)
    (root / MARKER).write_text(json.dumps(document), encoding="utf-8")


def test_a_chunk_replaced_by_garbage_is_refused(tmp_path: Path) -> None:
    folder, root = _synthetic_folder(tmp_path)
    (root / chunk_name(0)).write_bytes(b"PAR1 not a parquet file at all PAR1")
    with pytest.raises(OutputError, match="files changed since seca wrote them"):
        open_folder(root, folder.identity)
    _relist(root, chunk_name(0))
    reopened = open_folder(root, folder.identity)
    with pytest.raises(OutputError) as refusal:
        read_table(reopened)
    assert "chunk-00000.parquet" in str(refusal.value) and "not a Parquet chunk" in str(refusal.value)


def test_a_valid_parquet_file_of_other_columns_is_refused(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder, root = _synthetic_folder(tmp_path)
    pq.write_table(pa.table({"colour": [1.0, 2.0]}), root / chunk_name(0))
    _relist(root, chunk_name(0))
    with pytest.raises(OutputError, match="not a chunk of this sweep"):
        read_table(open_folder(root, folder.identity))
    metadata = {"seca.sweep": json.dumps({**folder.identity.as_json(), "chunk": 0, "units": [0, 4]})}
    pq.write_table(pa.table({"unit": np.arange(4), "k_p": ["a", "b", "c", "d"]}).replace_schema_metadata(metadata),
                   root / chunk_name(0))
    _relist(root, chunk_name(0))  # the right identity and units, a column of text
    other = open_folder(root, folder.identity)
    with pytest.raises(OutputError, match="columns"):
        read_table(other)


@pytest.mark.parametrize("change", ["another sweep", "another code", "another index", "other units", "no identity"])
def test_a_chunk_of_another_sweep_with_the_manifest_edited_is_refused(tmp_path: Path, change: str) -> None:
    """A valid chunk with this sweep's columns and units but other numbers, copied from another sweep's folder (or
    rewritten) with the manifest's sha256 edited to match, is refused by its recorded identity (before, it was read
    and the yield changed)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder, root = _synthetic_folder(tmp_path)
    recorded = {**folder.identity.as_json(), "chunk": 0, "units": [0, 4]}
    if change == "another sweep":
        recorded["inputs"] = {"sweep": "2" * 64}
    elif change == "another code":
        recorded["code_sha256"] = "0" * 64
    elif change == "another index":
        recorded["chunk"] = 1
    elif change == "other units":
        recorded["units"] = [4, 8]
    table = pa.table({"unit": np.arange(4), "k_p": np.ones(4), "passed": np.array([True, False, False, True])})
    if change != "no identity":
        table = table.replace_schema_metadata({"seca.sweep": json.dumps(recorded, sort_keys=True)})
    pq.write_table(table, root / chunk_name(0))
    _relist(root, chunk_name(0))
    with pytest.raises(OutputError, match="not a chunk of this sweep") as refusal:
        read_table(open_folder(root, folder.identity))
    assert "\n" not in str(refusal.value)


def test_the_chunk_of_this_sweep_is_read(tmp_path: Path) -> None:
    """The identity check passes the chunks seca wrote (the refusals above are the identity's, not any chunk's)."""
    folder, root = _synthetic_folder(tmp_path)
    table = read_table(open_folder(root, folder.identity))
    assert table["unit"].tolist() == [0, 1, 2, 3] and table["passed"].all()


# --- the hostile pass: names -----------------------------------------------------------------------------------------

HOSTILE = "a\nb $(touch PWNED) `id` 'q\" <script>x<i> | *e* [l](j:x)"


def test_hostile_names_reach_the_terminal_as_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / HOSTILE
    folder.mkdir()
    path = folder / f"{HOSTILE}.toml"
    path.write_text(f'hardware = "{HARDWARE}"\nseed = 3\nsamples = 0\n', encoding="utf-8")
    out = tmp_path / f"out {HOSTILE}"
    line = refused(capsys, str(path), "--out", str(out))  # one line: the newline of the name is shown escaped
    assert "samples" in line and "an integer in [1, 1000000]" in line and "\\n" in line
    assert not out.exists() and not list(tmp_path.glob("**/PWNED")) and not os.path.exists("PWNED")


def test_an_exported_unit_of_a_hostile_folder_prints_a_quoted_command(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    import shlex

    folder = tmp_path / "s p"
    path = sweep_with_own_files(folder)
    export = tmp_path / "exp $(touch PWNED) 'x'"
    assert main(["sweep", str(path), "--unit", "1", "--export", str(export)]) == 0
    captured = capsys.readouterr().out.splitlines()
    command = next(line for line in captured if "rerun:" in line).split("rerun: ", 1)[1]
    words = shlex.split(command)
    assert words[:3] == ["seca", "simulate", "free-space"] and Path(words[4]) == export / "unit-1.toml"
    assert (export / "unit-1.toml").is_file() and not list(tmp_path.glob("**/PWNED"))
    tab = tmp_path / "exp\ttab"
    assert main(["sweep", str(path), "--unit", "1", "--export", str(tab)]) == 0
    assert "\t" not in capsys.readouterr().out.replace("\n", "")


def test_a_sweep_of_hostile_names_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A sweep file and an --out folder whose names hold a newline, quotes, `$(...)` and markup: the terminal gets
    them shown escaped on single lines, report.md and report.html escaped for their language, the rerun command
    shell-quoted, and nothing runs."""
    import shlex

    name = "s\n$(touch PWNED) <b>x<i> |c| `q'"
    inputs = tmp_path / "in"
    path = sweep_with_own_files(inputs, samples=2)
    hostile = path.parent / f"{name}.toml"
    path.rename(hostile)
    out = tmp_path / f"out {name}"
    assert main(["sweep", str(hostile), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    for line in captured.out.splitlines():
        assert line.isprintable(), line
    assert captured.out.count("\\n") >= 2  # the names' newline, shown as \n
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<b>x<i>" not in html and "touch PWNED" in html  # the name is there, escaped
    markdown = (out / "report.md").read_text(encoding="utf-8")
    assert "<b>x<i>" not in markdown and "touch PWNED" in markdown and "s\n$(" not in markdown
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    command = summary["worst"][next(iter(summary["worst"]))][0]["command"]
    assert shlex.split(command)[2] == str(hostile)
    assert not list(tmp_path.glob("**/PWNED")) and not os.path.exists("PWNED")


@pytest.mark.parametrize("which", ["sweep", "scenario"])
def test_a_fifo_for_a_file_is_refused_not_waited_on(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    which: str) -> None:
    path = sweep_with_own_files(tmp_path)
    target = path if which == "sweep" else tmp_path / "scenario.toml"
    if which == "sweep":
        path = tmp_path / "fifo.toml"
        target = path
    target.unlink(missing_ok=True)
    os.mkfifo(target)  # opening it for reading would wait for a writer for ever
    line = refused(capsys, str(path), "--out", str(tmp_path / "out"))
    assert "regular file" in line and not (tmp_path / "out").exists()


@pytest.mark.parametrize(("trajectory", "field", "rule"), [
    ("duration = 1e9\nmove_start = 0.1\nmove_time = 0.2\nstroke_fraction = 0.5\n", "trajectory.duration",
     "a finite number in [0.001, 60]"),
    ("duration = nan\nmove_start = 0.1\nmove_time = 0.2\nstroke_fraction = 0.5\n", "trajectory.duration",
     "a finite number"),
    ("duration = 1.0\nmove_start = 0.1\nmove_time = 0.0\nstroke_fraction = 0.5\n", "trajectory.move_time",
     "0 < move_time"),
    ("duration = 1.0\nmove_start = 0.9\nmove_time = 0.2\nstroke_fraction = 0.5\n", "trajectory.move_time",
     "move_start + move_time <= duration"),
    ("duration = 1.0\nmove_start = 0.1\nstroke_fraction = 0.5\n", "trajectory.move_time", "required"),
    ("duration = 1.0\nmove_start = 0.1\nmove_time = 0.2\n", "trajectory.stroke_fraction", "stroke or"),
    ("duration = 1.0\nmove_start = 0.1\nmove_time = 0.2\nstroke_fraction = 'x'\n", "trajectory.stroke_fraction",
     "a finite number"),
    ("duration = 1.0\nmove_start = -0.1\nmove_time = 0.2\nstroke_fraction = 0.5\n", "trajectory.move_start",
     "a finite number in [0"),
    ("duration = 1.0\nmove_start = 0.1\nmove_time = 0.2\nstroke_fraction = 0.5\nspeed = 3\n",
     "trajectory.speed", "a key of"),
])
def test_a_hostile_trajectory_is_refused_before_any_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                        trajectory: str, field: str, rule: str) -> None:
    """A unit integrates duration / T_s samples: 10^9 s would never end; a zero move time divides by zero."""
    path = sweep_text(tmp_path, "[scenario.free_space.trajectory]\n" + trajectory)
    line = refused(capsys, str(path), "--out", str(tmp_path / "out"))
    assert f"scenario.free_space.{field}" in line and rule in line, line
    assert not (tmp_path / "out").exists()


def test_an_engagement_whose_engage_phase_is_empty_is_refused(tmp_path: Path) -> None:
    path = sweep_text(tmp_path, 'scenarios = ["engagement"]\n[scenario.engagement.trajectory]\nduration = 2.0\n'
                                "approach_end = 1.0\nslip_ready_fraction = 0.8\nengage_start = 2.0\n"
                                "force_frequency = 1.0\nreference_bandwidth = 30.0\nforce_fraction = 0.2\n")
    with pytest.raises(SweepError) as refusal:
        load_sweep(path)
    assert refusal.value.key.endswith("scenario.engagement.trajectory.engage_start")
    assert "engage_start < duration" in refusal.value.rule


@pytest.mark.parametrize(("mismatch", "rule"), [
    ("L_m_factor = 0.0", "> 0"), ("k_p_factor = 0.0", "> 0"), ("R_m_factor = -1.0", "a finite number in [0, 100]"),
    ("hysteresis = 1.5", "a finite number in [0, 0.9]"), ("J_m_factor = inf", "a finite number"),
])
def test_a_mismatch_that_breaks_the_plant_is_refused(tmp_path: Path, mismatch: str, rule: str) -> None:
    path = sweep_text(tmp_path, "[scenario.free_space.trajectory]\nduration = 1.0\nmove_start = 0.1\nmove_time = 0.2\n"
                                f"stroke_fraction = 0.5\n[scenario.free_space.mismatch]\n{mismatch}\n")
    with pytest.raises(SweepError) as refusal:
        load_sweep(path)
    assert refusal.value.key.endswith(f"mismatch.{mismatch.split()[0]}") and rule in refusal.value.rule


def test_a_zero_friction_factor_is_a_plant_without_that_friction(tmp_path: Path) -> None:
    path = sweep_text(tmp_path, "[scenario.free_space.trajectory]\nduration = 1.0\nmove_start = 0.1\nmove_time = 0.2\n"
                                "stroke_fraction = 0.5\n[scenario.free_space.mismatch]\ncoulomb_factor = 0.0\n")
    assert load_sweep(path).scenario_tables["free_space"]["mismatch"] == {"coulomb_factor": 0.0}


def test_an_implausible_hardware_file_without_the_flag_is_one_line_from_the_worker(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The worker refuses what `seca generate` refuses; the refusal comes back as one line, exit 2, and the folder
    this run made is not left behind."""
    path = sweep_with_own_files(tmp_path / "inputs", implausible_hardware(), samples=2)
    out = tmp_path / "out"
    line = refused(capsys, str(path), "--out", str(out), "--workers", "1", "--quiet")
    assert "motor.k_t" in line and "k_t / k_m" in line, line
    assert not out.exists()


def test_a_unit_whose_drawn_parameter_changes_sign_is_refused_by_both_routes(tmp_path: Path) -> None:
    """k_p = 4e6 N/m nominal, an absolute deviation of -5e6 N/m: a negative stiffness is not a unit; it is refused
    (NaN metrics, not passed) by the batch and by the loop of single-unit runs; the other units run."""
    from seca.simulation.batch.run import run_units, run_units_loop

    path = sweep_text(tmp_path, "[tolerances.k_p]\ndistribution = 'choice'\nrelative = false\n"
                                "values = [-5.0e6, 0.0]\n[scenario.free_space.trajectory]\nduration = 0.3\n"
                                "move_start = 0.05\nmove_time = 0.15\nstroke_fraction = 0.75\n")
    spec = load_sweep(path)
    batch = run_units(spec, range(10))
    assert np.array_equal(batch["refused"], batch["k_p"] <= 0.0)
    assert batch["refused"].any() and not batch["refused"].all()
    assert np.all(np.isnan(batch["free_space.stroke_rms_mm"][batch["refused"]]))
    assert np.all(np.isfinite(batch["free_space.stroke_rms_mm"][~batch["refused"]]))
    same_table(batch, run_units_loop(spec, range(10)))


def test_a_sobol_design_of_a_metric_that_does_not_vary_says_so() -> None:
    """Sobol indices of a constant output are 0/0 (None in summary.json): the terminal says why, not an empty list."""
    from seca.simulation.sweep import summary as sweep_summary

    rng = np.random.default_rng(1)
    table = {"unit": np.arange(20), "k_p": 1 + 0.05 * rng.normal(size=20),
             "free_space.stroke_rms_mm": np.full(20, 0.01), "passed": np.ones(20, bool)}
    document = sweep_summary.summarize(table, ["k_p"], "s.toml")
    document["sobol"] = {"metrics": {"free_space.stroke_rms_mm": [
        {"parameter": "k_p", "S1": None, "S1_conf": None, "ST": None, "ST_conf": None}]}}
    line = next(line for line in sweep_summary.terminal_lines(document) if "Sobol ST" in line)
    assert line == "    Sobol ST: - (the metric does not vary)"
    document["sobol"]["metrics"]["free_space.stroke_rms_mm"][0].update(ST=0.5, ST_conf=0.1)
    line = next(line for line in sweep_summary.terminal_lines(document) if "Sobol ST" in line)
    assert line == "    Sobol ST: k_p 0.50+-0.10"


# --- impossible draws are refused units, never a failed chunk ---------------------------------------------------------

@pytest.mark.parametrize("mode", ["shared", "per_unit"])
def test_a_kiss_point_drawn_past_its_range_is_a_refused_unit_not_a_failed_chunk(tmp_path: Path, mode: str) -> None:
    """``[tolerances.gap]`` normal with sigma 0.3 (the docs allow up to 0.9) draws units past the plant's +-50 %
    kiss-point offset: each is ``refused`` (NaN metrics, it fails), the others are simulated, and the chunk is
    written (before, the plant refused the unit and the whole chunk, and the sweep, failed with exit 2)."""
    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep.file import draw_unit

    path = sweep_with_own_files(tmp_path / "inputs")
    calibrated = ('[per_unit]\ncalibrated = ["gap"]\n[per_unit.measurement_error]\ngap = 0.3\n'
                  if mode == "per_unit" else "")
    path.write_text(path.read_text(encoding="utf-8").replace("samples = 3", f'samples = 40\nmode = "{mode}"')
                    + '[tolerances.gap]\ndistribution = "normal"\nsigma = 0.3\n' + calibrated, encoding="utf-8")
    spec = load_sweep(path)

    def offset(index: int) -> float:  # 1 + the plant's kiss-point offset (units.unit_scenario): true / file
        drawn = draw_unit(spec, index)
        return 1.0 / drawn["gap_measurement"] if mode == "per_unit" else drawn["gap"]

    outside = next(i for i in range(40) if abs(offset(i) - 1.0) > 0.5)
    inside = next(i for i in range(40) if abs(offset(i) - 1.0) < 0.1)
    table = run_units(spec, [outside, inside])
    assert table["refused"].tolist() == [True, False]
    assert not table["passed"][0] and np.isnan(table["free_space.stroke_rms_mm"][0])
    assert np.isfinite(table["free_space.stroke_rms_mm"][1])


def test_a_unit_whose_kiss_point_is_shorter_than_the_move_is_a_refused_unit(tmp_path: Path) -> None:
    """per_unit mode, a calibrated kiss point drawn short of an absolute free-space stroke: the unit's own
    controller cannot make the move inside its free stroke, so it is refused (an end-of-line reject); before, its
    ScenarioError failed the chunk and the sweep (the hostile review's reproducer)."""
    import tomllib

    import tomli_w

    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep.file import draw_unit

    inputs = tmp_path / "inputs"
    path = sweep_with_own_files(inputs)
    scenario = tomllib.loads((inputs / "scenario.toml").read_text(encoding="utf-8"))
    scenario["trajectory"].pop("stroke_fraction", None)
    scenario["trajectory"].update({"stroke": 1.9e-3, "sine_amplitude_fraction": 0.0})
    (inputs / "scenario.toml").write_text(tomli_w.dumps(scenario), encoding="utf-8")
    path.write_text(path.read_text(encoding="utf-8").replace("samples = 3", 'samples = 6\nmode = "per_unit"')
                    + '[per_unit]\ncalibrated = ["gap"]\naudit = false\n[tolerances.gap]\ndistribution = "uniform"\n'
                      'relative = false\nhalf_width = 3.0e-4\nmean = -2.0e-4\n', encoding="utf-8")
    spec = load_sweep(path)
    gaps = [spec.nominal["plate.gap"] * draw_unit(spec, i)["gap"] for i in range(6)]  # each unit's true gap
    assert min(gaps) < 1.9e-3 < max(gaps)  # some units cannot make the move, some can
    table = run_units(spec, list(range(6)))
    for gap, refused_unit in zip(gaps, table["refused"], strict=True):
        assert bool(refused_unit) == (gap <= 1.9e-3), (gap, refused_unit)
