"""Benchmark: `seca generate` after a hardware change and `seca validate`, against the import baseline.

The baseline is ``python -c "import sympy, casadi, jinja2"``: the time any run pays before doing work. Each round
runs, as subprocesses and interleaved so that the load of the machine affects all three alike:

- the baseline,
- ``seca generate --hardware <changed file> --out <tmp>``: the reference hardware with one value changed per
  round (a hardware change: nothing generated before can be reused),
- ``seca validate --hardware <the same file>``,

and prints the median wall times and the median of the per-round ratios to the baseline. Goals (issue 11):
regeneration <= 3x, validate <= 1.5x. Not a test: timings depend on the machine and its load.

    python bench/bench_generate.py [--rounds 7]
"""

from __future__ import annotations

import argparse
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


def wall_time(command: list[str]) -> float:
    """Seconds of wall time of a subprocess, which must succeed."""
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, cwd=REPO)
    return time.perf_counter() - start


def default_seca() -> list[str]:
    """The `seca` script of this interpreter's environment (``python -m seca.cli`` where there is none)."""
    script = Path(sys.executable).with_name("seca")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "seca.cli"]


def commands(seca: list[str], hardware: Path, out: Path) -> dict[str, list[str]]:
    return {
        "baseline": [sys.executable, "-c", "import sympy, casadi, jinja2"],
        "generate": [*seca, "generate", "--hardware", str(hardware), "--out", str(out)],
        "validate": [*seca, "validate", "--hardware", str(hardware)],
    }


def run(rounds: int, seca: list[str]) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {"baseline": [], "generate": [], "validate": []}
    with tempfile.TemporaryDirectory(prefix="seca-bench-") as tmp:
        folder = Path(tmp)
        for command in commands(seca, REFERENCE, folder / "warm").values():  # warm the file cache once
            wall_time(command)
        for index in range(rounds):
            hardware = changed_hardware(folder, index)
            for name, command in commands(seca, hardware, folder / f"out_{index}").items():
                times[name].append(wall_time(command))
    return times


def report(times: dict[str, list[float]]) -> bool:
    """Print medians and per-round ratios; True when both goals hold."""
    baseline = times["baseline"]
    print(f"rounds: {len(baseline)}; baseline `python -c \"import sympy, casadi, jinja2\"` median "
          f"{statistics.median(baseline):.3f} s (min {min(baseline):.3f})")
    met = True
    for name, goal in GOALS.items():
        ratios = [t / b for t, b in zip(times[name], baseline, strict=True)]
        ratio = statistics.median(ratios)
        met = met and ratio <= goal
        print(f"{name:<9} median {statistics.median(times[name]):.3f} s; ratio to baseline median {ratio:.2f} "
              f"(rounds {', '.join(f'{r:.2f}' for r in ratios)}; goal <= {goal:g}: "
              f"{'met' if ratio <= goal else 'NOT met'})")
    return met


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds (default 7)")
    parser.add_argument("--seca", default=None,
                        help="the seca command to time, split at spaces (default: this environment's `seca`)")
    args = parser.parse_args()
    seca = args.seca.split() if args.seca else default_seca()
    return 0 if report(run(args.rounds, seca)) else 1


if __name__ == "__main__":
    sys.exit(main())
