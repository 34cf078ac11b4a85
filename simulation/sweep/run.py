"""Running a sweep: its units in chunks, one Dask task each, every finished chunk written, a rerun resuming.

One concept: orchestration. What a unit is (its drawn tolerances, its batched simulation of the plant (1)-(10))
belongs to :mod:`seca.simulation.sweep.file` and :mod:`seca.simulation.batch`; the output folder and its chunks to
:mod:`seca.simulation.sweep.store`; the cluster to :mod:`seca.simulation.sweep.cluster`. This module

- splits the units 0 .. samples-1 into chunks of ``chunk_size`` consecutive indices
  (:class:`~seca.simulation.sweep.identity.Chunking`);
- runs each chunk as one task (:func:`compute_chunk`) on the cluster and writes each finished chunk as it comes
  (:func:`~seca.simulation.sweep.store.write_chunk`), the progress line advancing;
- resumes: the chunks the folder already holds (this sweep's, their sha256 checked) are not computed again.

A unit's draw depends only on (seed, unit index) (``draw_unit``) and the batched simulation is element-wise over
units, so the table is the same for any number of workers and any chunk size (tests/simulation/test_sweep.py).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from distributed import KilledWorker, as_completed

from seca.files.output import OutputError, remove_tree
from seca.files.terminal import show
from seca.hardware.fields import implausible_allowed
from seca.simulation.batch.run import run_units
from seca.simulation.sweep.cluster import TlsFiles, dask_client
from seca.simulation.sweep.identity import (
    DEFAULT_CHUNK_SIZE,
    Chunking,
    Identity,
    code_digest,
    input_digests,
    seca_version,
)
from seca.simulation.sweep.progress import Progress
from seca.simulation.sweep.store import SweepFolder, Table, locked, make_folder, open_folder, read_table, write_chunk

Runner = Callable[[Any, np.ndarray], dict[str, np.ndarray]]
#: where the tasks run: (local workers, an existing scheduler's address or None, its TLS files or None)
Cluster = tuple[int, str | None, TlsFiles | None]


class SweepInterrupted(RuntimeError):  # noqa: N818 (an outcome, not a failure of seca)
    """Raised by an ``on_chunk`` hook to stop a sweep after some chunks (tests; the chunks written stay)."""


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
              tls: TlsFiles | None = None, chunk_size: int | None = None, quiet: bool = False,
              runner: Runner | None = None, on_chunk: Callable[[int], None] | None = None,
              finish: Callable[[SweepRun], None] | None = None) -> SweepRun:
    """Run (or resume) the sweep of ``spec`` (loaded from ``sweep_path``) into ``out_dir``.

    The folder's lock is taken before anything in it is read, deleted or written, and held until ``finish(run)``
    (the report) has returned: a second run into the same folder is refused before it touches the first's files.
    ``on_chunk(index)`` is called after each chunk is written (raise :class:`SweepInterrupted` to stop: a test
    hook for an interruption). ``runner`` is the batched simulation (default: ``batch.run_units``). ``scheduler``
    and ``tls``: an existing cluster (:func:`~seca.simulation.sweep.cluster.dask_client`), else a local one.
    """
    runner = runner or default_runner()
    chunking = Chunking(int(spec.samples), chunk_size or DEFAULT_CHUNK_SIZE)
    identity = Identity(input_digests(Path(sweep_path), spec), seca_version(), chunking, code_digest())
    created = not os.path.lexists(out_dir)
    root = make_folder(Path(out_dir))
    with locked(root):
        folder = None
        try:
            folder = open_folder(root, identity, chunk_size_given=chunk_size is not None)
            run = _run_locked(folder, spec, runner, (workers, scheduler, tls), quiet, on_chunk)
            if finish is not None:
                finish(run)
            return run
        except BaseException:
            if created and (folder is None or not folder.files):  # made by this run, no chunk written: removed
                with contextlib.suppress(OSError):
                    remove_tree(root)
            raise


def _run_locked(folder: SweepFolder, spec: Any, runner: Runner, cluster: Cluster, quiet: bool,
                on_chunk: Callable[[int], None] | None) -> SweepRun:
    """The chunks not yet done, computed and written; the whole table read back (under the folder's lock)."""
    chunking = folder.identity.chunking
    begin = time.monotonic()
    ranges = folder.identity.chunking.ranges()
    done = folder.done() & set(range(len(ranges)))
    todo = [i for i in range(len(ranges)) if i not in done]
    folder.save_manifest()
    progress = Progress(chunking.samples, sum(ranges[i][1] - ranges[i][0] for i in done),
                        enabled=not quiet and sys.stderr.isatty())
    computed: list[int] = []
    try:
        if todo:
            _run_chunks(folder, ranges, todo, runner, spec, cluster, progress, computed, on_chunk)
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
                cluster: Cluster, progress: Progress, computed: list[int],
                on_chunk: Callable[[int], None] | None) -> None:
    token = uuid.uuid4().hex[:12]  # task names unique on a shared scheduler
    with dask_client(*cluster) as client:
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
