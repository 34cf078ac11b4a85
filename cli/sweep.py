"""`seca sweep`: the Monte Carlo over production tolerances, its summary and report, or one unit's files."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from typing import Any

from seca.errors import OptionError
from seca.files.terminal import show
from seca.simulation.sweep.cluster import TlsFiles, check_scheduler, check_tls_files, dask_client
from seca.simulation.sweep.export import export_unit
from seca.simulation.sweep.file import SPEC_ITEMS, load_sweep, sobol_base_samples
from seca.simulation.sweep.identity import MAX_CHUNK_SIZE
from seca.simulation.sweep.report import write_report
from seca.simulation.sweep.run import SweepRun, run_sweep
from seca.simulation.sweep.sobol import sobol_analysis
from seca.simulation.sweep.summary import dumps, summarize, terminal_lines


def _count(option: str, text: str | None, lowest: int = 1, highest: int | None = None) -> int | None:
    """An integer option given as text: None when absent, one-line refusal (exit 2) when not an integer in
    [lowest, highest]."""
    if text is None:
        return None

    try:
        value = int(text, 10)
    except ValueError:
        value = None
    if value is None or value < lowest or (highest is not None and value > highest):
        rule = f"an integer >= {lowest}" if highest is None else f"an integer from {lowest} to {highest}"
        raise OptionError(option, rule, f"got {show(text)[:40]!r}")
    return value


#: the most worker processes --workers starts on this machine (each one a Python process with NumPy and CasADi)
MAX_WORKERS = 64


def _sweep_options(args: argparse.Namespace) -> dict[str, Any]:
    """The options, each checked before anything is read or started: the integers, the scheduler, TLS files."""
    options: dict[str, Any] = {"workers": _count("--workers", args.workers, 1, MAX_WORKERS),
               "chunk_size": _count("--chunk-size", args.chunk_size, 1, MAX_CHUNK_SIZE),
               "sobol": _count("--sobol", args.sobol, 2), "unit": _count("--unit", args.unit, 0)}
    if options["sobol"] is not None:
        # a power of 2 (the Sobol sequence's balance), bounded
        sobol_base_samples("--sobol", options["sobol"], OptionError)
    tls = check_tls_files(args.tls_ca_file, args.tls_cert, args.tls_key)
    if tls is not None and args.scheduler is None:
        raise OptionError("--tls-ca-file", "with --scheduler tls://...", "the local cluster makes its own "
                          "certificate for each run")
    if args.scheduler is not None:
        check_scheduler(args.scheduler, tls)
        if options["workers"] is not None:
            raise OptionError("--workers", "not with --scheduler", "the existing cluster has its own workers")
    options["tls"] = tls
    if (options["unit"] is None) != (args.export is None):
        raise OptionError("--unit" if options["unit"] is None else "--export", "--unit and --export go together",
                          "give both to export one unit")
    return options


def _interrupted(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    options = _sweep_options(args)  # before anything is read or started

    spec = load_sweep(args.sweep)
    if options["unit"] is not None:
        return _export_unit(args, spec, options["unit"])
    out = args.out if args.out is not None else Path(f"sweep-{args.sweep.stem}")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    workers = options["workers"] or cores or 1
    sobol = options["sobol"] if options["sobol"] is not None else spec.sobol  # the flag overrides [sensitivity]
    documents: list[dict] = []

    def finish(run: SweepRun) -> None:  # the report, written under the folder's lock
        documents.append(_sweep_document(args, spec, run, sobol, workers, options["tls"]))

    previous = signal.signal(signal.SIGTERM, _interrupted)  # a kill stops the cluster as Ctrl-C does
    try:
        run = run_sweep(args.sweep, spec, out, workers=workers, scheduler=args.scheduler,
                        tls=options["tls"], chunk_size=options["chunk_size"], quiet=args.quiet or args.json,
                        finish=finish)
    except KeyboardInterrupt:
        print(f"seca sweep: interrupted; the chunks written are kept in {show(out)}: the same command resumes",
              file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    document = documents[0]
    if args.json:
        sys.stdout.write(dumps(document))
        return 0

    where = args.scheduler or f"{workers} local worker{'s' if workers != 1 else ''}"
    print(f"seca sweep: {show(args.sweep.name)}: {document['units']} units (chunks: {len(run.computed)} computed, "
          f"{len(run.reused)} resumed) in {run.seconds:.1f} s on {show(where)} -> {show(out)}")
    for line in terminal_lines(document):
        print(line)
    print(f"  report: {show(out / 'report.html')}, {show(out / 'report.md')}, {show(out / 'summary.json')}")
    return 0


def _sweep_document(args: argparse.Namespace, spec: object, run: SweepRun, sobol: int | None, workers: int,
                    tls: TlsFiles | None) -> dict:
    """The summary of the sweep's table (and of a Saltelli design with --sobol), written as the report."""

    limits = {SPEC_ITEMS[item][1]: limit for item, limit in spec.spec.items()}  # type: ignore[attr-defined]
    document = summarize(run.table, spec.parameter_names(), str(args.sweep),  # type: ignore[attr-defined]
                                       limits)
    document["mode"] = spec.mode  # type: ignore[attr-defined]
    if sobol is not None:
        with dask_client(workers, args.scheduler, tls) as client:
            chunk = run.folder.identity.chunking.chunk_size
            document["sobol"] = sobol_analysis(spec, sobol, client, chunk)
    write_report(run.folder, document)
    return document


def _export_unit(args: argparse.Namespace, spec: object, unit: int) -> int:
    commands = export_unit(spec, unit, args.export)
    print(f"seca sweep: unit {unit} of {show(args.sweep.name)}: its hardware file and scenario in {show(args.export)}")
    for command in commands:
        print(f"  rerun: {show(command)}")
    return 0
