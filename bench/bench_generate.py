"""Benchmark: `seca generate` after a hardware change and `seca validate`, against the import baseline.

The baseline is ``python -c "import sympy, casadi, jinja2"``: the time any run pays before doing work. Each round
runs, as subprocesses and interleaved so that the load of the machine affects all three alike:

- the baseline,
- ``seca generate --hardware <changed file> --out <tmp>``: the reference hardware with one value changed per
  round (a hardware change: nothing generated before can be reused),
- ``seca validate --hardware <the same file>``,

and prints the median wall times and the median of the per-round ratios to the baseline. Goals (issue 11):
regeneration <= 3x, validate <= 1.5x. Not a test: timings depend on the machine and its load.

    python bench/bench_generate.py [--rounds 7] [--no-derivation-cache] [--seca "COMMAND"]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "examples" / "hardware" / "seca_reference.toml"
GOALS = {"generate": 3.0, "validate": 1.5}


def changed_hardware(folder: Path, round_index: int) -> Path:
    """The reference hardware with the armature resistance R_m changed (a new value each round)."""
    text = REFERENCE.read_text(encoding="utf-8")
    line = next(line for line in text.splitlines() if line.startswith("R_m ="))
    changed = text.replace(line, f"R_m = {0.6 + 0.001 * (round_index + 1):.3f}", 1)
    path = folder / f"hardware_{round_index}.toml"
    path.write_text(changed, encoding="utf-8")
    return path


#: environment of the timed commands (``--no-derivation-cache`` switches seca.derivation.cache off)
ENVIRONMENT = dict(os.environ)


def timed(command: list[str]) -> tuple[float, float]:
    """Seconds of wall time and of CPU time (user + system) of a subprocess, which must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, cwd=REPO, env=ENVIRONMENT)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def default_seca() -> list[str]:
    """The `seca` script of this interpreter's environment (``python -m seca.cli.main`` where there is none)."""
    script = Path(sys.executable).with_name("seca")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "seca.cli.main"]


def commands(seca: list[str], hardware: Path, out: Path) -> dict[str, list[str]]:
    return {
        "baseline": [sys.executable, "-c", "import sympy, casadi, jinja2"],
        "generate": [*seca, "generate", "--hardware", str(hardware), "--out", str(out)],
        "validate": [*seca, "validate", "--hardware", str(hardware)],
    }


Times = dict[str, list[tuple[float, float]]]


def run(rounds: int, seca: list[str]) -> Times:
    """(wall, CPU) seconds of each command in each round. A first, untimed round warms the file cache and
    lets `seca generate` save the derivation cache (seca.derivation.cache), as any earlier run would have."""
    times: Times = {"baseline": [], "generate": [], "validate": []}
    with tempfile.TemporaryDirectory(prefix="seca-bench-") as tmp:
        folder = Path(tmp)
        for command in commands(seca, REFERENCE, folder / "warm").values():
            timed(command)
        for index in range(rounds):
            hardware = changed_hardware(folder, index)
            for name, command in commands(seca, hardware, folder / f"out_{index}").items():
                times[name].append(timed(command))
    return times


def _ratios(times: Times, name: str, which: int) -> list[float]:
    return [t[which] / b[which] for t, b in zip(times[name], times["baseline"], strict=True)]


def report(times: Times) -> bool:
    """Print medians and per-round ratios (wall time, the goal; CPU time beside it, less sensitive to the load of
    a shared machine); True when both goals hold in wall time."""
    wall = [b[0] for b in times["baseline"]]
    cpu = [b[1] for b in times["baseline"]]
    print(f"rounds: {len(wall)}; baseline `python -c \"import sympy, casadi, jinja2\"` median wall "
          f"{statistics.median(wall):.3f} s (min {min(wall):.3f}), CPU {statistics.median(cpu):.3f} s")
    met = True
    for name, goal in GOALS.items():
        ratios = _ratios(times, name, 0)
        ratio = statistics.median(ratios)
        met = met and ratio <= goal
        print(f"{name:<9} median wall {statistics.median(t[0] for t in times[name]):.3f} s, ratio {ratio:.2f} "
              f"(rounds {', '.join(f'{r:.2f}' for r in ratios)}); CPU ratio "
              f"{statistics.median(_ratios(times, name, 1)):.2f}; goal <= {goal:g} (wall): "
              f"{'met' if ratio <= goal else 'NOT met'}")
    return met


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds (default 7)")
    parser.add_argument("--seca", default=None,
                        help="the seca command to time, split at spaces (default: this environment's `seca`)")
    parser.add_argument("--no-derivation-cache", action="store_true",
                        help="time the in-process derivation alone (SECA_DERIVATION_CACHE=off)")
    args = parser.parse_args()
    if args.no_derivation_cache:
        ENVIRONMENT["SECA_DERIVATION_CACHE"] = "off"
    seca = args.seca.split() if args.seca else default_seca()
    return 0 if report(run(args.rounds, seca)) else 1


if __name__ == "__main__":
    sys.exit(main())
