"""The `seca` console script of the running interpreter, run as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

CLI_TIMEOUT_S = 120


def seca_executable() -> str:
    """The `seca` console script of the running interpreter (falls back to the one on PATH)."""
    beside_python = Path(sys.executable).with_name("seca")
    return str(beside_python) if beside_python.exists() else "seca"


def run_seca(*arguments: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([seca_executable(), *map(str, arguments)], capture_output=True, text=True,
                          timeout=CLI_TIMEOUT_S, check=False)
