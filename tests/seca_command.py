"""The `seca` console script of the running interpreter, run as a user would."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

CLI_TIMEOUT_S = 120


def seca_executable() -> str:
    """The `seca` console script of the running interpreter (falls back to the one on PATH)."""
    beside_python = Path(sys.executable).with_name("seca")
    return str(beside_python) if beside_python.exists() else "seca"


def as_from_a_terminal() -> None:
    """``preexec_fn`` of a child that must see Ctrl-C as a terminal's command does: SIGINT at its default
    disposition. A child inherits an ignored SIGINT (and Python then keeps it ignored); the process running the
    tests may hold it ignored for a moment (Dask's workers are started so, simulation/sweep/cluster.py), and a
    Ctrl-C test started then would see its signal ignored and the command run to its end (exit 0)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_seca(*arguments: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([seca_executable(), *map(str, arguments)], capture_output=True, text=True,
                          timeout=CLI_TIMEOUT_S, check=False)
