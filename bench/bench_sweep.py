"""Benchmark: `seca sweep`'s batched simulation against a loop of single-unit runs, and its scaling on Dask.

Two measurements on one sweep file (default: examples/sweeps/reference.toml, its free-space scenario):

1. In this process: ``batch.run_units_loop`` (each unit alone through the single-unit simulator) on a few units,
   and ``batch.run_units`` (the units integrated at once) on more, after one warm-up call of each (the generated
   controller loaded, CasADi's mapped step built). The rate is units x samples per second (samples: the
   scenario's duration / T_s). Goal (issue 15): the batch >= 100x the loop.
2. On a Dask LocalCluster of 1 and then 2 worker processes (one thread each): the same chunks of units
   (``sweep.run.compute_chunk``), timed from the first submission to the last result, after every worker has run a
   warm-up chunk. Goal: >= 1.7x from 1 to 2 workers.

3. The driveline's cost (issue 21): the batched cost per unit of the rig's engagement (engagement_rig.toml,
   shortened to ``--driveline-seconds``) on its driveline under the paper's law and under the torque layer, each
   as a ratio to the same engagement without the ``[driveline]`` table (the plant and controller alone), in this
   process. Goal: without the driveline nothing runs that did not run before (its ratio is 1 by construction);
   the driveline and the torque layer together at most 2x.

Not a test: the figures depend on the machine and its load (other jobs on a shared machine lower both ratios).

    python bench/bench_sweep.py [--sweep FILE] [--loop-units 3] [--batch-units 200] [--dask-units 400]
                                [--chunk-size 100]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REFERENCE_SWEEP = REPO / "examples" / "sweeps" / "reference.toml"
GOALS = {"batch_over_loop": 100.0, "two_over_one_worker": 1.7, "torque_over_plain": 2.0}
RIG = REPO / "examples" / "scenarios" / "engagement_rig.toml"


def samples_per_unit(spec: object) -> int:
    """Controller samples of one unit over the sweep's scenarios (duration / T_s each)."""
    sample_time = spec.nominal["controller.T_s"]  # type: ignore[attr-defined]
    return sum(round(spec.scenario_tables[name]["trajectory"]["duration"] / sample_time)  # type: ignore[attr-defined]
               for name in spec.scenarios)  # type: ignore[attr-defined]


def timed(function: object, *arguments: object) -> float:
    start = time.perf_counter()
    function(*arguments)  # type: ignore[operator]
    return time.perf_counter() - start


def in_process(spec: object, loop_units: int, batch_units: int) -> tuple[float, float]:
    """Seconds per unit of the loop and of the batch, each after a warm-up call."""
    from seca.simulation.batch.run import run_units, run_units_loop

    run_units_loop(spec, [0])
    run_units(spec, [0, 1])
    loop = timed(run_units_loop, spec, list(range(loop_units))) / loop_units
    batch = timed(run_units, spec, list(range(batch_units))) / batch_units
    return loop, batch


def on_dask(spec: object, workers: int, units: int, chunk_size: int) -> float:
    """Seconds for ``units`` units in chunks on a LocalCluster of ``workers`` processes, warmed up."""
    from distributed import wait

    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep.cluster import dask_client
    from seca.simulation.sweep.run import compute_chunk

    with dask_client(workers, None) as client:
        client.wait_for_workers(workers)
        warm = [client.submit(compute_chunk, run_units, spec, 0, 2, workers=[address], pure=False)
                for address in client.scheduler_info()["workers"]]
        wait(warm)
        start = time.perf_counter()
        futures = [client.submit(compute_chunk, run_units, spec, begin, min(begin + chunk_size, units),
                                 pure=False) for begin in range(0, units, chunk_size)]
        wait(futures)
        for future in futures:
            future.result()
        return time.perf_counter() - start


def driveline_cost(units: int, seconds: float) -> dict[str, float]:
    """Seconds per unit of the batched engagement of the reference hardware on the rig's scenario shortened to
    ``seconds``: without its driveline, with it under the paper's law, with it under the torque layer."""
    import dataclasses
    import tempfile
    import tomllib

    from seca.simulation.batch.run import run_units
    from seca.simulation.sweep.file import load_sweep

    document = tomllib.loads(RIG.read_text(encoding="utf-8"))
    document["trajectory"].update({"duration": seconds, "approach_end": 0.3, "engage_start": 0.8})
    with tempfile.TemporaryDirectory(prefix="seca-bench-") as folder:
        lines = [f'hardware = "{REPO / "examples" / "hardware" / "seca_reference.toml"}"',
                 f"samples = {units}", "seed = 1", 'scenarios = ["engagement"]', "[mu]", "low = 0.25", "high = 0.4"]
        for table in ("trajectory", "mismatch", "disturbance", "plant", "driveline"):
            lines.append(f"[scenario.engagement.{table}]")
            lines += [f"{key} = {value!r}".replace("'", '"') for key, value in document[table].items()]
        path = Path(folder) / "rig.toml"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        with_shafts = load_sweep(path)
    tables = dict(with_shafts.scenario_tables)
    tables["engagement"] = {k: v for k, v in tables["engagement"].items() if k != "driveline"}
    cases = {"plain": dataclasses.replace(with_shafts, scenario_tables=tables),
             "paper": with_shafts, "torque": dataclasses.replace(with_shafts, objective="torque")}
    result = {}
    for name, spec in cases.items():
        run_units(spec, [0, 1])  # warm-up
        result[name] = timed(run_units, spec, list(range(units))) / units
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sweep", type=Path, default=REFERENCE_SWEEP)
    parser.add_argument("--loop-units", type=int, default=3)
    parser.add_argument("--batch-units", type=int, default=200)
    parser.add_argument("--dask-units", type=int, default=400)
    parser.add_argument("--chunk-size", type=int, default=100)
    parser.add_argument("--driveline-units", type=int, default=50)
    parser.add_argument("--driveline-seconds", type=float, default=2.0)
    args = parser.parse_args(argv)
    from seca.simulation.sweep.file import load_sweep

    spec = load_sweep(args.sweep)
    samples = samples_per_unit(spec)
    print(f"bench_sweep: {args.sweep.name}, scenarios {', '.join(spec.scenarios)}, {samples} samples per unit, "
          f"{os.cpu_count()} cores")
    loop, batch = in_process(spec, args.loop_units, args.batch_units)
    ratio = loop / batch
    print(f"  loop  ({args.loop_units} units): {1 / loop:8.2f} units/s  {samples / loop:12.0f} unit-samples/s")
    print(f"  batch ({args.batch_units} units): {1 / batch:8.2f} units/s  {samples / batch:12.0f} unit-samples/s")
    print(f"  batch / loop: {ratio:.1f}x (goal >= {GOALS['batch_over_loop']:.0f}x: "
          f"{'met' if ratio >= GOALS['batch_over_loop'] else 'NOT met'})")
    one = on_dask(spec, 1, args.dask_units, args.chunk_size)
    two = on_dask(spec, 2, args.dask_units, args.chunk_size)
    scaling = one / two
    print(f"  Dask, {args.dask_units} units in chunks of {args.chunk_size}: 1 worker {one:.1f} s "
          f"({args.dask_units / one:.1f} units/s), 2 workers {two:.1f} s ({args.dask_units / two:.1f} units/s)")
    print(f"  2 workers / 1 worker: {scaling:.2f}x (goal >= {GOALS['two_over_one_worker']}x: "
          f"{'met' if scaling >= GOALS['two_over_one_worker'] else 'NOT met'})")
    cost = driveline_cost(args.driveline_units, args.driveline_seconds)
    print(f"  engagement on the rig, {args.driveline_units} units batched, {args.driveline_seconds:g} s: without the "
          f"driveline {1 / cost['plain']:.1f} units/s; with it, paper's law {cost['paper'] / cost['plain']:.2f}x the "
          f"cost, torque layer {cost['torque'] / cost['plain']:.2f}x (goal <= {GOALS['torque_over_plain']:g}x: "
          f"{'met' if cost['torque'] / cost['plain'] <= GOALS['torque_over_plain'] else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
