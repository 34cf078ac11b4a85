"""`seca sweep`: the Monte Carlo sweep split into chunks of units, run on Dask, written per chunk, resumable.

One concept: orchestration. What a unit is (its drawn tolerances, its batched simulation) belongs to
:mod:`seca.simulation.sweep_file` and :mod:`seca.simulation.batch`; this module only

- splits the units 0 .. samples-1 into chunks of ``chunk_size`` consecutive indices (:class:`Chunking`);
- runs each chunk as one task on a ``dask.distributed`` cluster: a :class:`~distributed.LocalCluster` of worker
  processes (one thread each, on the loopback interface, quiet logs) or an existing scheduler
  (``tcp://host:8786``), used as it is;
- writes each finished chunk as one Parquet file ``chunks/chunk-NNNNN.parquet`` into the output folder, through
  a hidden temporary name and a rename, after listing it (with its sha256) in the folder's ``manifest.json``;
- resumes: a rerun reuses every chunk the manifest lists with a matching sha256 when the manifest's identity (the
  sha256 of the sweep, hardware and scenario files, the seca version, the chunking) is this sweep's, and refuses a
  folder of another sweep (chunks are never mixed) or one that holds files seca did not write.

A unit's draw depends only on (seed, unit index) (``draw_unit``) and the batched simulation is element-wise over
units, so the table is the same for any number of workers and any chunk size (tests/test_sweep.py).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
import os
import re
import shlex
import stat
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, TextIO

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import tomli_w
from distributed import Client, KilledWorker, LocalCluster, as_completed

from seca.errors import HardwareError
from seca.files.output import MARKER, OutputError, read_manifest, remove_tree, write_file_atomically, write_folder
from seca.files.output import file_sha256 as sha256_file
from seca.files.sources import update_with_sources
from seca.files.terminal import show
from seca.files.version import DISTRIBUTION, installed_version
from seca.hardware.fields import implausible_allowed
from seca.simulation import backends
from seca.simulation.batch.run import run_units
from seca.simulation.batch.units import single_unit_hardware

#: units per chunk (one Dask task, one Parquet file) unless --chunk-size says otherwise: large enough that the
#: batched plant's per-call cost is spread over many units, small enough that 10^4 units give ~50 tasks to share
#: among workers and a killed run loses little
DEFAULT_CHUNK_SIZE = 200
#: the largest --chunk-size: a batch keeps every unit's trajectories in memory (about 120 kB a unit for 1500
#: samples), so 10^4 units is about 1 GB on a worker
MAX_CHUNK_SIZE = 10_000
CHUNK_FOLDER = "chunks"
MANIFEST_KIND = "sweep"
_CHUNK_NAME = re.compile(r"^chunk-(\d{5,})\.parquet$")
_PART_NAME = re.compile(r"^\.[A-Za-z0-9_.\-]+\.part-[A-Za-z0-9_]+$")
_MANIFEST_TEMPORARY = re.compile(rf"^\.{re.escape(MARKER)}\.[A-Za-z0-9_]+$")
#: the summary's files (seca.simulation.sweep_summary writes them through :meth:`SweepFolder.put`)
REPORT_NAMES = frozenset({"summary.json", "report.md", "report.html", "tornado.png", "tornado.svg", "distributions.png",
                          "distributions.svg"})
#: seconds `--scheduler` waits for the scheduler to answer before one line says it did not
SCHEDULER_TIMEOUT_S = 20
_SCHEDULER = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[A-Za-z0-9_.\-\[\]:]+(:\d{1,5})?$")

Runner = Callable[[Any, np.ndarray], dict[str, np.ndarray]]
Table = dict[str, np.ndarray]


class SweepInterrupted(RuntimeError):  # noqa: N818 (an outcome, not a failure of seca)
    """Raised by an ``on_chunk`` hook to stop a sweep after some chunks (tests; the chunks written stay)."""


# --- chunking and identity -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Chunking:
    """Units 0 .. samples-1 in consecutive chunks of ``chunk_size`` (the last one shorter)."""

    samples: int
    chunk_size: int

    def ranges(self) -> list[tuple[int, int]]:
        """(first unit, one past the last unit) of every chunk, in order."""
        return [(start, min(start + self.chunk_size, self.samples)) for start in range(0, self.samples,
                                                                                        self.chunk_size)]

    def as_json(self) -> dict[str, int]:
        return {"samples": self.samples, "chunk_size": self.chunk_size}


def chunk_name(index: int) -> str:
    """The relative path of chunk ``index`` in the output folder."""
    return f"{CHUNK_FOLDER}/chunk-{index:05d}.parquet"


def seca_version() -> str:

    return installed_version(DISTRIBUTION) or "unknown"


def code_digest() -> str:
    """sha256 of the code that computes a unit's numbers: the generator's sources (``backends.generator_digest``:
    the pipeline and every layer below it) and the simulator's (simulation/, its sub-packages included). A changed
    checkout of the same version number has another digest, so its chunks are never mixed with older ones."""
    digest = hashlib.sha256(backends.generator_digest().encode())
    update_with_sources(digest, ("seca.simulation",))
    return digest.hexdigest()


@dataclass(frozen=True)
class Identity:
    """What a chunk's numbers depend on: the input files' sha256, the seca version and its code's digest, the
    chunking."""

    inputs: dict[str, str]
    version: str
    chunking: Chunking
    code: str = ""

    def as_json(self) -> dict[str, Any]:
        return {"inputs": dict(sorted(self.inputs.items())), "seca_version": self.version,
                "code_sha256": self.code, "chunking": self.chunking.as_json()}


def input_digests(sweep_path: Path, spec: Any) -> dict[str, str]:
    """sha256 of the sweep file and of every file it names that a unit's numbers depend on: the hardware file
    (``spec.hardware``) and the scenario files (``spec.scenario_files``; an inline scenario is in the sweep file)."""
    digests = {"sweep": sha256_file(sweep_path)}
    named: dict[str, Any] = {"hardware": getattr(spec, "hardware", None)}
    scenarios = getattr(spec, "scenario_files", None)
    if isinstance(scenarios, dict):
        named.update({f"scenario.{name}": value for name, value in scenarios.items()})
    for key, value in named.items():
        if isinstance(value, str | Path) and Path(value).is_file():
            digests[key] = sha256_file(Path(value))
    text = getattr(spec, "hardware_text", "")
    if isinstance(text, str) and text:  # the text the workers run (read when the sweep file was loaded)
        digests["hardware"] = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return digests


# --- the output folder ---------------------------------------------------------------------------------------------

@dataclass
class SweepFolder:
    """An output folder that is this sweep's: its manifest's identity and the files it lists (sha256).

    ``pending`` lists a file between its temporary copy being complete and its rename into place: after a kill
    there, the file on disk has either its old listed sha256 or the pending one, and both are seca's.
    """

    root: Path
    identity: Identity
    files: dict[str, str] = field(default_factory=dict)
    pending: dict[str, str] = field(default_factory=dict)

    def manifest_bytes(self) -> bytes:
        document = {"generator": "seca", "kind": MANIFEST_KIND, **self.identity.as_json(),
                    "files": dict(sorted(self.files.items())), "pending": dict(sorted(self.pending.items()))}
        return (json.dumps(document, indent=2) + "\n").encode("utf-8")

    def save_manifest(self) -> None:
        write_file_atomically(self.root / MARKER, self.manifest_bytes())

    def done(self) -> set[int]:
        """Indices of the chunks listed (present, sha256 checked when the folder was opened)."""
        return {int(m.group(1)) for name in self.files
                if name.startswith(f"{CHUNK_FOLDER}/") and (m := _CHUNK_NAME.match(name.split("/", 1)[1]))}

    def put(self, relative: str, write: Callable[[BinaryIO], None]) -> None:
        """Write ``relative`` through a hidden temporary sibling (fsynced), list it as pending in the manifest,
        rename it into place, list it as done. One line (:class:`OutputError`) on any failure."""
        target = self.root / relative
        try:
            target.parent.mkdir(exist_ok=True)
            handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.part-", dir=target.parent)
        except OSError as exc:
            raise _refuse(self.root, f"cannot write {relative}: {exc.strerror or exc}") from None
        try:
            with os.fdopen(handle, "wb") as stream:
                write(stream)
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(temporary, 0o644)
            self.pending[relative] = sha256_file(Path(temporary))
            self.save_manifest()
            os.replace(temporary, target)
            self.files[relative] = self.pending.pop(relative)
            self.save_manifest()
        except OSError as exc:
            raise _refuse(self.root, f"cannot write {relative}: {exc.strerror or exc}") from None
        finally:
            if os.path.exists(temporary):
                os.unlink(temporary)


def _refuse(root: Path, reason: str) -> OutputError:
    return OutputError(f"{show(root)}: {reason}")


def _listing(names: list[str], limit: int = 3) -> str:
    shown = ", ".join(show(n) for n in names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _walk(root: Path) -> tuple[list[str], list[str]]:
    """Regular files and other entries (symlinks, devices, ...) under ``root``, relative; folders are implied."""
    files, others = [], []
    for dirpath, dirnames, filenames in os.walk(root):
        for name in [*dirnames, *filenames]:
            path = Path(dirpath) / name
            mode = os.lstat(path).st_mode
            relative = path.relative_to(root).as_posix()
            if stat.S_ISREG(mode):
                files.append(relative)
            elif not stat.S_ISDIR(mode):
                others.append(relative)
    return sorted(files), sorted(others)


def _read_document(root: Path) -> dict[str, Any] | None:
    if read_manifest(root) is None:
        return None
    document = json.loads((root / MARKER).read_bytes())
    pending = document.get("pending", {})
    if document.get("kind") != MANIFEST_KIND or not isinstance(pending, dict) or not all(
            isinstance(k, str) and k in _allowed(k) and isinstance(v, str) for k, v in pending.items()):
        return None
    return document


def _allowed(name: str) -> set[str]:
    """``{name}`` if seca's sweep writes a file of that name, else the empty set."""
    folder, _, base = name.rpartition("/")
    ours = (folder == CHUNK_FOLDER and _CHUNK_NAME.match(base)) or (folder == "" and base in REPORT_NAMES)
    return {name} if ours else set()


def _check_identity(root: Path, document: dict[str, Any], identity: Identity, chunk_size_given: bool) -> Identity:
    """The identity the folder continues with; refuses another sweep's folder (never mixed)."""
    if document.get("inputs") != identity.as_json()["inputs"]:
        theirs = document.get("inputs", {})
        theirs = theirs if isinstance(theirs, dict) else {}
        changed = sorted(k for k in set(theirs) | set(identity.inputs) if theirs.get(k) != identity.inputs.get(k))
        raise _refuse(root, f"holds the chunks of another sweep (the sha256 of {', '.join(map(show, changed))} "
                            "differ from this sweep's); two sweeps are never mixed: choose another --out or remove it")
    if document.get("seca_version") != identity.version:
        raise _refuse(root, f"its chunks were computed by seca {show(document.get('seca_version'))}, this is "
                            f"{identity.version}; choose a new --out or delete the folder")
    if document.get("code_sha256") != identity.code:
        theirs = document.get("code_sha256")
        theirs = show(theirs)[:12] if isinstance(theirs, str) else "unrecorded"
        raise _refuse(root, f"its chunks were computed by other seca code (code sha256 {theirs}, this checkout's is "
                            f"{identity.code[:12]}): its numbers may differ; choose a new --out or delete the folder")
    chunking = document.get("chunking", {})
    if chunking == identity.chunking.as_json():
        return identity
    if not chunk_size_given and isinstance(chunking, dict) and chunking.get("samples") == identity.chunking.samples \
            and isinstance(chunking.get("chunk_size"), int) and not isinstance(chunking["chunk_size"], bool) \
            and 1 <= chunking["chunk_size"] <= MAX_CHUNK_SIZE:
        return Identity(identity.inputs, identity.version, Chunking(identity.chunking.samples,
                                                                    chunking["chunk_size"]), identity.code)
    raise _refuse(root, f"its chunks were cut as {show(chunking)}, this run asks for "
                        f"{identity.chunking.as_json()}; rerun without --chunk-size, or choose another --out")


def _leftover(name: str) -> bool:
    """A temporary file a killed run left (hidden, seca's name patterns): deleted by the next run."""
    folder, _, base = name.rpartition("/")
    if folder not in ("", CHUNK_FOLDER):
        return False
    return bool(_PART_NAME.match(base)) or (folder == "" and bool(_MANIFEST_TEMPORARY.match(base)))


def open_folder(root: Path, identity: Identity, chunk_size_given: bool = False) -> SweepFolder:
    """The output folder for this sweep: created if missing, adopted if empty, resumed if it is this sweep's.

    Refused (:class:`OutputError`, one line, nothing changed) when it is a symlink or not a folder, holds files seca
    did not write there (no seca sweep manifest, unlisted files) or changed (a listed file whose sha256 differs),
    or is another sweep's (:func:`_check_identity`). A listed chunk that is missing is computed again.
    """
    root = Path(root).absolute()
    if os.path.islink(root):
        raise _refuse(root, "is a symlink; give the real folder")
    if os.path.lexists(root) and not root.is_dir():
        raise _refuse(root, "exists and is not a folder")
    folder = SweepFolder(root, identity)
    if not root.exists():
        try:
            root.mkdir(parents=True)
        except OSError as exc:
            raise _refuse(root, f"cannot create the folder: {exc.strerror or exc}") from None
        return folder
    try:
        files, others = _walk(root)
    except OSError as exc:
        raise _refuse(root, f"cannot read it: {exc.strerror or exc}") from None
    if others:
        raise _refuse(root, f"holds entries seca does not write ({_listing(others)}: symlinks or special files); "
                            "choose another --out")
    if not files:
        return folder
    document = _read_document(root)
    if document is None:
        raise _refuse(root, f"is not a seca sweep folder (no seca sweep {MARKER}; it holds {_listing(files)}); "
                            "seca never deletes files it did not write: choose another --out")
    folder.identity = _check_identity(root, document, identity, chunk_size_given)
    listed, pending = document["files"], document.get("pending", {})
    known = set(listed) | set(pending)
    unexpected = [n for n in files if n != MARKER and n not in known and not _leftover(n)]
    if unexpected:
        raise _refuse(root, f"holds files seca did not write there: {_listing(unexpected)}; move them away")
    digests = {n: sha256_file(root / n) for n in files if n in known}
    modified = [n for n, digest in digests.items() if digest not in (listed.get(n), pending.get(n))]
    if modified:
        raise _refuse(root, f"files changed since seca wrote them: {_listing(modified)}; move them away")
    for name in files:
        if _leftover(name):
            os.unlink(root / name)
    folder.files = dict(digests)
    return folder


@contextlib.contextmanager
def locked(root: Path) -> Iterator[None]:
    """An exclusive ``flock`` on the output folder for the whole run: a second sweep into it is refused."""
    handle = os.open(root, os.O_RDONLY | os.O_DIRECTORY)
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _refuse(root, "another seca sweep is writing into this folder") from None
        yield
    finally:
        os.close(handle)


def write_chunk(folder: SweepFolder, index: int, chunk: tuple[int, int], table: Table) -> None:
    """Chunk ``index`` as Parquet (zstd), its identity in the schema metadata, through :meth:`SweepFolder.put`:
    a killed run leaves no half-written chunk, at worst a hidden temporary the next run deletes."""

    _check_table(table, chunk)
    arrow = pa.table({name: pa.array(values) for name, values in table.items()})
    arrow = arrow.replace_schema_metadata({"seca.sweep": json.dumps(
        {**folder.identity.as_json(), "chunk": index, "units": list(chunk)}, sort_keys=True)})
    folder.put(chunk_name(index), lambda stream: pq.write_table(arrow, stream, compression="zstd"))


def _check_table(table: Table, chunk: tuple[int, int]) -> None:
    if "unit" not in table:
        raise OutputError(f"chunk of units {chunk[0]}..{chunk[1] - 1}: no column `unit`; expected exactly these "
                          "units in order")
    units = np.atleast_1d(np.asarray(table["unit"]))
    if units.shape != (chunk[1] - chunk[0],) or not np.array_equal(units, np.arange(*chunk)):
        raise OutputError(f"chunk of units {chunk[0]}..{chunk[1] - 1}: it holds units "
                          f"{show(units[:3].tolist())[:60]}...; expected exactly these units in order")
    for name, values in table.items():
        if np.asarray(values).shape != units.shape:
            raise OutputError(f"chunk of units {chunk[0]}..{chunk[1] - 1}: column {show(name)} has "
                              f"{np.asarray(values).shape} values for {units.size} units")


def _check_columns(where: str, part: Any, first: Any) -> None:
    """A chunk's columns are numbers or booleans, flat, with the names and types of the first chunk's."""

    for name, kind in zip(part.column_names, part.schema.types, strict=True):
        if not (pa.types.is_integer(kind) or pa.types.is_floating(kind) or pa.types.is_boolean(kind)):
            raise OutputError(f"{where}: not a chunk of this sweep: its columns are numbers and booleans, column "
                              f"{show(name)[:40]} holds {show(kind)[:40]}; delete it and rerun the same command")
    if first is not None and part.schema.remove_metadata() != first.schema.remove_metadata():
        raise OutputError(f"{where}: not a chunk of this sweep: its columns differ from the first chunk's; delete it "
                          "and rerun the same command")


def read_table(folder: SweepFolder) -> Table:
    """Every chunk of the sweep, in unit order, as one table {column: array}; checked: each chunk's units."""

    parts = []
    for index, chunk in enumerate(folder.identity.chunking.ranges()):
        where = show(folder.root / chunk_name(index))
        try:
            part = pq.read_table(folder.root / chunk_name(index))
        except (pa.ArrowException, OSError) as exc:
            raise OutputError(f"{where}: not a Parquet chunk of this sweep ({show(exc)[:80]}); delete it and rerun "
                              "the same command: it is computed again") from None
        _check_columns(where, part, parts[0] if parts else None)
        _check_table({name: part.column(name).to_numpy() for name in part.column_names}, chunk)
        parts.append(part.replace_schema_metadata(None))
    table = pa.concat_tables(parts)
    return {name: table.column(name).to_numpy() for name in table.column_names}


# --- progress ------------------------------------------------------------------------------------------------------

def _duration(seconds: float) -> str:
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Progress:
    """``units done / total, units per second, ETA`` on one line of stderr that rewrites itself (a terminal only,
    and not with --quiet). The rate counts the units computed by this run, not the chunks resumed."""

    def __init__(self, total: int, done: int, enabled: bool, stream: TextIO | None = None) -> None:
        self.total, self.done, self.resumed = total, done, done
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.start = time.monotonic()
        self._show()

    def line(self) -> str:
        elapsed = max(time.monotonic() - self.start, 1e-9)
        rate = (self.done - self.resumed) / elapsed
        eta = "-" if rate <= 0 else _duration((self.total - self.done) / rate)
        percent = 100.0 * self.done / max(self.total, 1)
        return f"seca sweep: {self.done}/{self.total} units ({percent:.0f} %), {rate:.1f} units/s, ETA {eta}"

    def advance(self, units: int) -> None:
        self.done += units
        self._show()

    def _show(self) -> None:
        if self.enabled:
            self.stream.write("\r\x1b[K" + self.line())
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


# --- the cluster ---------------------------------------------------------------------------------------------------

def check_scheduler(address: str) -> str:
    """A scheduler address as Dask takes it (``tcp://host:8786``); refused with one line otherwise."""

    if not _SCHEDULER.match(address):
        raise HardwareError("--scheduler", "a Dask scheduler address such as tcp://host:8786",
                            f"got {show(address)!r}")
    return address


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None) -> Iterator[Any]:
    """A ``distributed.Client``: on an existing scheduler (used as it is, left running), or on a LocalCluster of
    ``workers`` processes with one thread each on the loopback interface, only errors logged (closed afterwards)."""

    if scheduler is not None:
        client = _connect(check_scheduler(scheduler))
        try:
            yield client
        finally:
            client.close()
        return
    with _quiet_dask():
        # loopback only; the scheduler's HTTP server (health, metrics) on a free port: the default 8787 may be taken
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()


def _connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` within :data:`SCHEDULER_TIMEOUT_S`, else one line.

    Dask's own ``timeout`` covers a refused connection, not a peer that accepts and never answers (its handshake
    waits for ever): the client is made in a daemon thread that is abandoned after the deadline."""

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except Exception as exc:
            box["error"] = exc

    thread = threading.Thread(target=connect, name="seca-sweep-connect", daemon=True)
    thread.start()
    thread.join(SCHEDULER_TIMEOUT_S + 2.0)
    if "client" in box:
        return box["client"]
    reason = f"{type(box['error']).__name__}: {show(box['error'])[:120]}" if "error" in box else "no answer"
    raise OutputError(f"--scheduler {show(address)}: cannot connect after {SCHEDULER_TIMEOUT_S} s ({reason}); is a "
                      "Dask scheduler listening there?")


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Only errors from distributed's loggers in this process (start-up and shut-down chatter stays out)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)


def compute_chunk(runner: Runner, spec: Any, start: int, stop: int) -> Table:
    """One task: units start .. stop-1 through the batched simulation (on a worker), under the plausibility rule
    the sweep file was loaded with (``--allow-implausible`` is a context of the client process, not of a worker)."""

    with implausible_allowed(bool(getattr(spec, "allow_implausible", False))):
        return {name: np.asarray(values) for name, values in runner(spec, np.arange(start, stop)).items()}


# --- the sweep -----------------------------------------------------------------------------------------------------

@dataclass
class SweepRun:
    """What a run did: the folder, the chunks it computed and those it found done, the final table."""

    folder: SweepFolder
    computed: list[int]
    reused: list[int]
    table: Table
    seconds: float


def default_runner() -> Runner:

    return run_units


def run_sweep(sweep_path: Path, spec: Any, out_dir: Path, *, workers: int = 2, scheduler: str | None = None,
              chunk_size: int | None = None, quiet: bool = False, runner: Runner | None = None,
              on_chunk: Callable[[int], None] | None = None) -> SweepRun:
    """Run (or resume) the sweep of ``spec`` (loaded from ``sweep_path``) into ``out_dir``.

    ``on_chunk(index)`` is called after each chunk is written (raise :class:`SweepInterrupted` to stop: a test
    hook for an interruption). ``runner`` is the batched simulation (default: ``batch.run_units``).
    """
    runner = runner or default_runner()
    chunking = Chunking(int(spec.samples), chunk_size or DEFAULT_CHUNK_SIZE)
    identity = Identity(input_digests(Path(sweep_path), spec), seca_version(), chunking, code_digest())
    created = not os.path.lexists(out_dir)
    folder = open_folder(Path(out_dir), identity, chunk_size_given=chunk_size is not None)
    try:
        return _run_locked(folder, spec, runner, workers, scheduler, quiet, on_chunk)
    except BaseException:
        if created and not folder.files:  # a folder this run made and wrote no chunk into: not left behind
            with contextlib.suppress(OSError):
                remove_tree(folder.root)
        raise


def _run_locked(folder: SweepFolder, spec: Any, runner: Runner, workers: int, scheduler: str | None, quiet: bool,
                on_chunk: Callable[[int], None] | None) -> SweepRun:
    chunking = folder.identity.chunking
    begin = time.monotonic()
    with locked(folder.root):
        ranges = folder.identity.chunking.ranges()
        done = folder.done() & set(range(len(ranges)))
        todo = [i for i in range(len(ranges)) if i not in done]
        folder.save_manifest()
        progress = Progress(chunking.samples, sum(ranges[i][1] - ranges[i][0] for i in done),
                            enabled=not quiet and sys.stderr.isatty())
        computed: list[int] = []
        try:
            if todo:
                _run_chunks(folder, ranges, todo, runner, spec, workers, scheduler, progress, computed, on_chunk)
        finally:
            progress.close()
        table = read_table(folder)
    return SweepRun(folder, computed, sorted(done), table, time.monotonic() - begin)


def _result(future: Any, chunk: tuple[int, int]) -> Table:
    """A chunk's table; a worker that died or a lost connection is one line (the chunks written are kept)."""

    try:
        return future.result()
    except (KilledWorker, OSError) as exc:
        raise OutputError(f"units {chunk[0]}..{chunk[1] - 1}: the cluster lost the task ({type(exc).__name__}: "
                          f"{show(exc)}); the chunks written are kept and the same command resumes") from None


def _run_chunks(folder: SweepFolder, ranges: list[tuple[int, int]], todo: list[int], runner: Runner, spec: Any,
                workers: int, scheduler: str | None, progress: Progress, computed: list[int],
                on_chunk: Callable[[int], None] | None) -> None:

    token = uuid.uuid4().hex[:12]  # task names unique on a shared scheduler
    with dask_client(workers, scheduler) as client:
        futures = {client.submit(compute_chunk, runner, spec, *ranges[i], key=f"seca-sweep-chunk-{i}-{token}",
                                 pure=False): i for i in todo}
        try:
            for future in as_completed(futures):
                index = futures[future]
                write_chunk(folder, index, ranges[index], _result(future, ranges[index]))
                computed.append(index)
                progress.advance(ranges[index][1] - ranges[index][0])
                if on_chunk is not None:
                    on_chunk(index)
        finally:
            client.cancel(list(futures))


# --- one unit, to rerun alone ----------------------------------------------------------------------------------------

#: scenario name in a sweep file -> the experiment of `seca simulate` that runs it
EXPERIMENTS = {"free_space": "free-space", "engagement": "engagement"}


def export_unit(spec: Any, unit: int, folder: Path) -> list[str]:
    """Write unit ``unit``'s hardware file and scenario files (``batch.single_unit_hardware``) into ``folder``,
    which follows the rule of every seca output folder (replaced only when new, empty or seca's own, atomically:
    :func:`seca.files.output.write_folder`); the ``seca simulate`` commands that rerun it (shell-quoted)."""

    if not 0 <= unit < int(spec.samples):
        raise HardwareError("--unit", f"a unit of the sweep, 0 to {int(spec.samples) - 1}", f"got {unit}")
    text, scenarios = single_unit_hardware(spec, unit)
    hardware = f"unit-{unit}.toml"
    files = {hardware: text.encode("utf-8")}
    files.update({f"unit-{unit}-{name}.toml": tomli_w.dumps(document).encode("utf-8")
                  for name, document in scenarios.items()})
    manifest = {"generator": "seca", "kind": "sweep-unit", "unit": unit,
                "sweep_sha256": sha256_file(Path(spec.source)) if hasattr(spec, "source") else None,
                "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())}}
    files[MARKER] = (json.dumps(manifest, indent=2) + "\n").encode("utf-8")
    write_folder(folder, files)
    return [" ".join(shlex.quote(part) for part in (
        "seca", "simulate", EXPERIMENTS[name], "--hardware", str(folder / hardware), "--scenario",
        str(folder / f"unit-{unit}-{name}.toml"))) for name in scenarios]
