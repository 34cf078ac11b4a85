"""Processor in the loop: the float C on an emulated Cortex-M4F equals the host float build bit for bit.

The recorded sequence (bench/bench_step.py: a closed loop of the NumPy controller on the reduced plant (18), all
three modes, a NaN sample and a spike) drives ``seca_ctrl_step`` built twice with the same flags
(``-std=c99 -O2 -ffp-contract=off``): by gcc for the host, and by arm-none-eabi-gcc for Cortex-M4F (FPv4-SP,
hard-float ABI, newlib with semihosting) run in ``qemu-system-arm -M mps2-an386``. Every sample's u, mu_hat and
status must be identical to the bit. The step uses only +, -, *, /, fabs, fmin, fmax and isfinite, which IEEE 754
rounds identically on both; the one freedom left to a compiler is contracting a*b + c into a fused multiply-add
(the M4F has VFMA), and a build that allows it is shown to differ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import support
from conftest import require_tool

SAMPLES = 2000


def _bench():
    return support.bench_step_module("seca_bench_step")


bench = _bench()


@pytest.fixture(scope="module")
def driver(generated, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, object]:
    """(C folder of the float build, driver folder with the recorded sequence, the sequence)."""
    module = support.load_module(generated("seca_reference.toml", "double") / "numpy" / "seca_controller.py")
    sequence = bench.record_sequence(module, SAMPLES)
    folder = bench.write_driver(tmp_path_factory.mktemp("pil") / "driver", sequence, "float")
    return generated("seca_reference.toml", "float") / "c", folder, sequence


def _target_tools() -> None:
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm"):
        require_tool(tool)


@pytest.fixture(scope="module")
def host_lines(driver, tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    require_tool("gcc")
    c_dir, folder, _ = driver
    return bench.run_host(bench.build_host(c_dir, folder, tmp_path_factory.mktemp("host") / "host"))


def test_sequence_covers_modes_and_rejections(driver, host_lines: list[str]) -> None:
    """The recorded sequence runs every mode, and the host build rejects the NaN and the spike samples."""
    _, _, sequence = driver
    assert set(sequence.mode.tolist()) == {0, 1, 2}
    assert int(np.isnan(sequence.theta_m).sum()) == 1
    u, mu_hat, status = bench.decode(host_lines, "float")
    assert len(u) == SAMPLES and np.all(np.isfinite(u)) and np.all(np.abs(u) <= 12.0)
    assert int((status != 0).sum()) == 2, "the NaN and the spike sample are rejected (HOLDING)"
    assert len(set(mu_hat[sequence.mode == 2].tolist())) > 10, "mu_hat adapts during the engagement"


def test_cortex_m4f_in_qemu_equals_host_bit_for_bit(driver, host_lines: list[str], tmp_path: Path) -> None:
    _target_tools()
    c_dir, folder, _ = driver
    target = bench.run_target(bench.build_target(c_dir, folder, tmp_path / "target.elf"))
    differing = [k for k, (a, b) in enumerate(zip(host_lines, target, strict=True)) if a != b]
    assert not differing, f"{len(differing)} samples differ, first {differing[0]}: {host_lines[differing[0]]} " \
                          f"(host) != {target[differing[0]]} (target)"


def test_bit_comparison_can_fail_with_fused_multiply_add(driver, host_lines: list[str], tmp_path: Path) -> None:
    """GNU C mode contracts a*b + c into VFMA on the target (-ffp-contract=fast): the comparison catches it, so
    -ffp-contract=off (the ISO C default of gcc, stated explicitly) is what makes the results agree."""
    _target_tools()
    c_dir, folder, _ = driver
    image = bench.build_target(c_dir, folder, tmp_path / "fused.elf", flags=("-std=gnu99", "-O2",
                                                                            "-ffp-contract=fast"))
    fused = bench.run_target(image)
    assert sum(a != b for a, b in zip(host_lines, fused, strict=True)) > SAMPLES // 2


def test_instructions_per_step_on_the_target(driver, tmp_path: Path) -> None:
    """qemu's execution log counts every step; a rejected NaN sample (the early exit) costs a small fraction of a
    good one, which shows the count follows the path taken."""
    _target_tools()
    c_dir, folder, sequence = driver
    counts = np.array(bench.count_target_instructions(bench.build_target(c_dir, folder, tmp_path / "count.elf",
                                                                        count=True)))
    assert len(counts) == SAMPLES
    nan_sample = int(np.flatnonzero(np.isnan(sequence.theta_m))[0])
    good = np.delete(counts, nan_sample)
    assert counts[nan_sample] < 0.1 * np.median(good)
    assert 200 < np.median(good) < 5000, f"median {np.median(good)} instructions per step"


def test_step_code_size_and_stack_on_the_target(generated, tmp_path: Path) -> None:
    """Code bytes and stack frame of seca_ctrl_step for Cortex-M4F (-O2), read from nm and -fstack-usage; the
    issue's goal (<= 1536 B, <= 128 B) is for a later optimization: here the numbers are measured and bounded."""
    require_tool("arm-none-eabi-gcc")
    footprint = bench.target_footprint(generated("seca_reference.toml", "float") / "c", tmp_path)
    assert 0 < footprint["step_code"] < footprint["object_text"]
    frame, kind = footprint["step_stack"]
    assert kind == "static" and 0 < frame < 1024


#: largest |u_seca - u_CasADi| on the recorded sequence: the two evaluate the same expressions in different
#: operation orders, and the filters and adaptation carry the rounding differences from sample to sample
BASELINE_TOLERANCE_V = {"double": 1e-9, "float": 1e-3}


def casadi_results(generated, driver, precision: str, scratch: Path, perturb: str | None = None):
    """(u, mu_hat, status) of seca's C and of the CasADi baseline on the recorded sequence."""
    sequence = driver[2]
    folder = bench.write_driver(scratch / "driver", sequence, precision)
    baseline = bench.write_baseline(scratch / "casadi", precision)
    if perturb:
        main = baseline / "casadi_main.c"
        main.write_text(main.read_text().replace(f"(casadi_real)(p->{perturb})", f"(casadi_real)(1.01 * p->{perturb})"))
    c_dir = generated("seca_reference.toml", precision) / "c"
    host = bench.run_host(bench.build_host(c_dir, folder, scratch / "host"))
    casadi = bench.run_host(bench.build_casadi(c_dir, folder, baseline, scratch / "casadi.bin"))
    return bench.decode(host, precision), bench.decode(casadi, precision)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_casadi_baseline_gives_the_same_results(generated, driver, precision: str, tmp_path: Path) -> None:
    """The benchmark's baseline (CasADi's CodeGenerator of the same stage expressions and guards) computes what
    seca's C computes on the recorded sequence: the same status per sample, u within rounding."""
    require_tool("gcc")
    (u, mu_hat, status), (u_c, mu_hat_c, status_c) = casadi_results(generated, driver, precision, tmp_path)
    assert np.array_equal(status, status_c)
    assert np.max(np.abs(u - u_c)) <= BASELINE_TOLERANCE_V[precision]
    assert np.max(np.abs(mu_hat - mu_hat_c)) <= BASELINE_TOLERANCE_V[precision]


def test_casadi_baseline_comparison_can_fail(generated, driver, tmp_path: Path) -> None:
    """A baseline with the feedback gain K off by 1 % is caught by the same tolerance."""
    require_tool("gcc")
    (u, _, _), (u_c, _, _) = casadi_results(generated, driver, "double", tmp_path, perturb="K_z")
    assert np.max(np.abs(u - u_c)) > 1e3 * BASELINE_TOLERANCE_V["double"]


def test_callgrind_counts_instructions_per_step(driver, tmp_path: Path) -> None:
    """The benchmark's x86 measure: callgrind's inclusive count of seca_ctrl_step over the sequence, per call,
    is of the order of the target's count; a function never called counts nothing (the toggle is real)."""
    require_tool("valgrind")
    c_dir, folder, _ = driver
    binary = bench.build_host(c_dir, folder, tmp_path / "host", (*bench.EXACT_FLAGS, "-DSECA_PIL_COUNT"))
    assert 200 < bench.callgrind_per_call(binary, "seca_ctrl_step", SAMPLES) < 5000
    assert bench.callgrind_per_call(binary, "seca_lyapunov_V", SAMPLES) == 0
