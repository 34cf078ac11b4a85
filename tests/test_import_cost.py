"""Importing the command line or the simulator does not import SymPy (issue 11: start-up cost).

SymPy takes about half a second to import; the command line needs it only for the command that derives, and the
simulator only to generate its controller (seca.simulation.backends, imported when a simulation runs). Each probe
runs in a fresh interpreter, so modules imported by other tests do not count.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

#: modules that must import without SymPy
LIGHT_MODULES = ("seca.cli.main", "seca.hardware.file", "seca.simulation", "seca.simulation.simulate",
                 "seca.simulation.plant", "seca.simulation.monitor", "seca.simulation.plots",
                 "seca.simulation.backends", "seca.files.output", "seca.derivation.cache")


def heavy_modules_after_import(module: str) -> list[str]:
    """The top-level packages among sympy, z3 and seca.derivation that importing ``module`` loads."""
    probe = (f"import sys; import {module}; "
             "print(' '.join(m for m in ('sympy', 'z3', 'seca.derivation.exports') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return result.stdout.split()


@pytest.mark.parametrize("module", LIGHT_MODULES)
def test_module_imports_without_sympy(module: str) -> None:
    assert heavy_modules_after_import(module) == []


def test_the_probe_sees_sympy_where_it_is_imported() -> None:
    """The probe can fail: the physical rules (seca.audit.rules) evaluate the derivation and import SymPy."""
    assert "sympy" in heavy_modules_after_import("seca.audit.rules")


def test_cli_help_runs_without_sympy() -> None:
    """Parsing the command line (`seca --help`) does not import SymPy either."""
    probe = ("import sys; from seca.cli.main import main\n"
             "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
             "print('sympy' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines()[-1] == "False"
