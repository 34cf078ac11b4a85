"""Benchmark: what ``seca --help`` and ``seca --version`` cost, and what they would cost without the one deferred
import per command (cli/main.py), against the interpreter's own start in the same process.

Each round runs, as subprocesses and interleaved so that the load of the machine affects all alike:

- the baseline, ``python -c pass``;
- ``python -m seca.cli.main --help`` and ``--version``;
- ``python -c "import seca.cli.main, seca.cli.generate, seca.cli.simulate, seca.cli.sweep, seca.cli.identify"``:
  the command modules imported up front, as ``seca --help`` would pay if cli/main.py imported them at its top.

It prints the median wall times and the medians of the per-round ratios to the baseline. Not a test: timings
depend on the machine and its load.

    python bench/bench_startup.py [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

EAGER = "import seca.cli.main, seca.cli.generate, seca.cli.audit, seca.cli.simulate, seca.cli.sweep, seca.cli.identify"
RUNS = {
    "baseline (python -c pass)": [sys.executable, "-c", "pass"],
    "seca --help": [sys.executable, "-m", "seca.cli.main", "--help"],
    "seca --version": [sys.executable, "-m", "seca.cli.main", "--version"],
    "every command module imported up front": [sys.executable, "-c", EAGER],
}


def wall_time(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    rounds = parser.parse_args().rounds
    times: dict[str, list[float]] = {name: [] for name in RUNS}
    for _ in range(rounds):
        for name, command in RUNS.items():
            times[name].append(wall_time(command))
    baseline = times["baseline (python -c pass)"]
    for name, values in times.items():
        ratio = statistics.median(v / b for v, b in zip(values, baseline, strict=True))
        print(f"{name:<42} median {statistics.median(values):6.3f} s  ratio to baseline {ratio:6.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
