"""Parsing the command line imports none of SymPy, z3, CasADi or Dask (issue 11: start-up cost; issue 20: the
one deferral per command).

``seca --help`` and ``seca --version`` must answer without the half second SymPy takes to import (and CasADi's and
Dask's); the command modules import what they need at their top, and :mod:`seca.cli.main` imports the chosen one
only. The ground layers (the errors, the file rules, the hardware file) import none of them either. Each probe runs
in a fresh interpreter, so modules imported by other tests do not count; bench/bench_startup.py measures the time.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("sympy", "z3", "casadi", "distributed", "seca.derivation.exports")
#: modules that must import without the heavy ones
LIGHT_MODULES = ("seca.cli.main", "seca.cli.parser", "seca.errors", "seca.files.output", "seca.files.escape",
                 "seca.files.private", "seca.files.version", "seca.hardware.file", "seca.hardware.ordering")


def heavy_modules_after(code: str) -> list[str]:
    """The heavy modules that running ``code`` in a fresh interpreter loads."""
    probe = f"{code}\nimport sys\nprint('loaded:', *(m for m in {HEAVY!r} if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return result.stdout.splitlines()[-1].split()[1:]


@pytest.mark.parametrize("module", LIGHT_MODULES)
def test_module_imports_without_sympy(module: str) -> None:
    assert heavy_modules_after(f"import {module}") == []


def test_the_probe_sees_sympy_where_it_is_imported() -> None:
    """The probe can fail: the physical rules (seca.audit.rules) evaluate the derivation and import SymPy, and the
    command module of `seca generate` imports the pipeline at its top."""
    assert "sympy" in heavy_modules_after("import seca.audit.rules")
    assert "sympy" in heavy_modules_after("import seca.cli.generate")


@pytest.mark.parametrize("flag", ["--help", "--version"])
def test_help_and_version_run_without_sympy(flag: str) -> None:
    """`seca --help` and `seca --version` do not import SymPy, CasADi or Dask."""
    code = f"from seca.cli.main import main\ntry:\n    main([{flag!r}])\nexcept SystemExit:\n    pass"
    assert heavy_modules_after(code) == []


def test_a_command_help_runs_without_sympy() -> None:
    code = "from seca.cli.main import main\ntry:\n    main(['sweep', '--help'])\nexcept SystemExit:\n    pass"
    assert heavy_modules_after(code) == []
