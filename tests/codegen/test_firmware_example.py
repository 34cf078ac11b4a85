"""The worked firmware example (examples/firmware/): it builds with the strict flags for the host and for the
Cortex-M4F (float), and on the host its main loop homes to the fully open stop, engages a 1000 N target and stays
healthy (hal_host.c checks the outcome)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

import support
from conftest import require_tool

EXAMPLE = support.paths.REPO_ROOT / "examples" / "firmware"
CORTEX_M4F = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
SOURCES = ("main.c", "seca_app.c")


def build(compiler: str, folder: Path, hal: str, output: Path, extra: tuple[str, ...] = ()) -> None:
    command = [compiler, *extra, *support.STRICT_FLAGS, "-O2", "-I", str(folder), "-I", str(EXAMPLE),
               *(str(EXAMPLE / name) for name in (*SOURCES, hal)), str(folder / "seca_controller.c"), "-lm",
               "-o", str(output)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stderr}"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_example_runs_on_the_host(generated, precision: str, tmp_path: Path) -> None:
    folder = generated("seca_reference.toml", precision) / "c"
    program = tmp_path / "example"
    build(require_tool("gcc"), folder, "hal_host.c", program)
    result = subprocess.run([str(program)], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    force = float(re.search(r"force (\d+) N", result.stdout).group(1))
    assert abs(force - 1000.0) < 300.0 and "home count 12345" in result.stdout


def test_the_example_links_for_cortex_m4f_in_single_precision(generated, tmp_path: Path) -> None:
    folder = generated("seca_reference.toml", "float") / "c"
    image = tmp_path / "example.elf"
    build(require_tool("arm-none-eabi-gcc"), folder, "hal_cortex_m4.c", image, (*CORTEX_M4F, "--specs=nosys.specs"))
    symbols = subprocess.run([require_tool("arm-none-eabi-nm"), str(image)], capture_output=True, text=True,
                             check=True).stdout
    assert re.search(r"\bseca_app_step\b", symbols) and re.search(r"\bseca_ctrl_step_status\b", symbols)
    assert not re.search(r"\b__aeabi_d(add|sub|mul|div)\b", symbols), "the float build computes in double"


def test_the_header_states_what_a_firmware_engineer_needs() -> None:
    """Reentrancy, the call rate, the parameters rule, the mode rules, the unit of every step argument, the status
    entry points; and the monitors in their own header, not in the production one."""
    folder = support.paths.REPO_ROOT / "generated" / "c"
    header = (folder / "seca_controller.h").read_text(encoding="utf-8")
    for phrase in ("Reentrancy: no global or static mutable data", "one context at a time",
                   "call seca_ctrl_step exactly once per sample T_s", "pass the same seca_params_t",
                   "APPROACH from init", "SLIP_READY once", "ENGAGE when", "@param theta_m measured motor angle [rad]",
                   "@param dtheta_md its time derivative [rad/s]", "@param ddtheta_md its second time derivative "
                   "[rad/s^2]", "seca_ctrl_step_status(", "seca_ctrl_clear_fault(", "#define SECA_VERSION ",
                   "#define SECA_HARDWARE_SHA256 "):
        assert phrase in header, phrase
    assert "seca_truth_t" not in header and "seca_lyapunov" not in header
    monitors = (folder / "seca_monitors.h").read_text(encoding="utf-8")
    assert '#include "seca_controller.h"' in monitors and "seca_truth_t;" in monitors
    assert "seca_lyapunov_W_bound(" in monitors
