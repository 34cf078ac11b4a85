"""The cost levers of the C step (docs/firmware.md, "Cost per step") keep its results.

- Max / Min print as the template's comparisons (``seca_fmax``, ``_kx``, ``_xk``, and the ``fmin`` twins), not as
  libm calls: each equals C99's fmax / fmin of the host's libm on every pair of special values (NaN, infinities,
  signed zeros, subnormals, the extremes) where its precondition holds (``_kx``: the first argument not NaN,
  ``_xk``: the second), up to the sign of a zero result from +0 against -0, which C99 leaves open; a wrong form
  (the NaN test left out, or on the wrong argument) is shown to be caught.
- A re-acquiring sample keeps the re-acquired state in locals, so one rejected after all (its stages overflow)
  leaves every field of the state as it was, without a copy of seca_ctrl_t to restore; an accepted one changes it.
- The step calls no libm fmin / fmax (gcc's assembly; the C before the levers has 36 such calls) and its stack on
  Cortex-M4F stays within the goal of issue 14 (128 B).

Instruction counts and code size are measured by bench/bench_step.py, not tested (they depend on the compiler).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

import support
from conftest import require_tool

HARDWARE = "seca_reference.toml"
STRICT = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion")
FORMS = ("seca_fmax", "seca_fmin", "seca_fmax_kx", "seca_fmin_kx", "seca_fmax_xk", "seca_fmin_xk")
STACK_GOAL = 128  # bytes, issue 14


def _bench():
    return support.bench_step_module("seca_bench_step_cost")


def _run(command: list[str], cwd: Path | None = None) -> str:
    result = subprocess.run(command, capture_output=True, text=True, check=False, cwd=cwd)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stdout}\n{result.stderr}"
    return result.stdout


# --- min / max as comparisons -------------------------------------------------------------------------------------

#: the special values of each precision (C expressions of seca_real_t)
SPECIALS = {
    "double": ("NAN", "-NAN", "INFINITY", "-INFINITY", "0.0", "-0.0", "1.0", "-1.0", "4.9e-324", "-4.9e-324",
               "2.2250738585072014e-308", "1.7976931348623157e308", "-1.7976931348623157e308", "0.1", "-3.5"),
    "float": ("NAN", "-NAN", "INFINITY", "-INFINITY", "0.0F", "-0.0F", "1.0F", "-1.0F", "1.4e-45F", "-1.4e-45F",
              "1.17549435e-38F", "3.40282347e38F", "-3.40282347e38F", "0.1F", "-3.5F"),
}

#: per form: the libm function it stands for and the argument that must not be NaN (None: no precondition)
REFERENCE = {"seca_fmax": ("fmax", None), "seca_fmin": ("fmin", None), "seca_fmax_kx": ("fmax", "a"),
             "seca_fmin_kx": ("fmin", "a"), "seca_fmax_xk": ("fmax", "b"), "seca_fmin_xk": ("fmin", "b")}


def _minmax_harness(source: str, precision: str) -> str:
    """A C file that includes the generated controller source (the forms are static) and prints one line per
    (form, a, b) that differs from libm: "form i j"; "checked N" at the end."""
    suffix = "f" if precision == "float" else ""
    values = ", ".join(SPECIALS[precision])
    lines = [source, "#include <stdio.h>", "#include <string.h>",
             f"static const seca_real_t v[] = {{{values}}};",
             "static int same(seca_real_t x, seca_real_t y, seca_real_t a, seca_real_t b) {",
             "    if (isnan(x) || isnan(y)) { return isnan(x) && isnan(y); }",
             "    if (x == 0 && y == 0 && a == 0 && b == 0) { return 1; } /* +0 vs -0: either zero */",
             "    return memcmp(&x, &y, sizeof x) == 0;",
             "}",
             "int main(void) {",
             "    size_t i, j, n = sizeof v / sizeof v[0];",
             "    unsigned long checked = 0UL;",
             "    for (i = 0; i < n; ++i) {",
             "        for (j = 0; j < n; ++j) {",
             "            const seca_real_t a = v[i], b = v[j];"]
    for form, (function, known) in REFERENCE.items():
        guard = "1" if known is None else f"!isnan({known})"
        lines.append(f"            if ({guard}) {{ ++checked; if (!same({form}(a, b), {function}{suffix}(a, b), a, b)) "
                     f"{{ printf(\"{form} %u %u\\n\", (unsigned)i, (unsigned)j); }} }}")
    lines += ["        }", "    }", '    printf("checked %lu\\n", checked);', "    return 0;", "}"]
    return "\n".join(lines) + "\n"


def _minmax_mismatches(c_dir: Path, source: str, precision: str, scratch: Path) -> tuple[list[str], int]:
    harness = scratch / f"minmax_{precision}.c"
    harness.write_text(_minmax_harness(source, precision), encoding="ascii")
    binary = scratch / f"minmax_{precision}"
    # the harness's own code is not held to -Werror; the included controller is compiled as part of it
    _run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-I", str(c_dir), str(harness), "-lm", "-o", str(binary)])
    lines = _run([str(binary)]).splitlines()
    checked = int(lines[-1].split()[1])
    return lines[:-1], checked


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_min_max_comparisons_equal_libm_fmax_fmin(generated, tmp_path: Path, precision: str) -> None:
    require_tool("gcc")
    c_dir = generated(HARDWARE, precision) / "c"
    source = (c_dir / "seca_controller.c").read_text(encoding="utf-8")
    for form in FORMS:
        assert f"{form}(" in source, f"{form} is not in the generated C"
    mismatches, checked = _minmax_mismatches(c_dir, source, precision, tmp_path)
    assert checked == 2 * 15 * 15 + 4 * 15 * 13, "every pair of special values, the NaN-free ones for _kx / _xk"
    assert mismatches == []


@pytest.mark.parametrize(("wrong", "right"), [
    ("return isnan(b) ? a : ((a > b) ? a : b);", "return (a > b) ? a : b;"),    # NaN test left out
    ("return isnan(b) ? a : ((a < b) ? a : b);", "return isnan(a) ? b : ((a < b) ? a : b);"),  # the other one
    ("return (b > a) ? b : a;", "return (b >= a) ? a : b;"),                      # _kx, ties and order swapped
])
def test_a_wrong_comparison_is_caught(generated, tmp_path: Path, wrong: str, right: str) -> None:
    """The check above fails for a form that drops or misplaces the NaN test or gets the order wrong."""
    require_tool("gcc")
    c_dir = generated(HARDWARE, "double") / "c"
    source = (c_dir / "seca_controller.c").read_text(encoding="utf-8")
    assert wrong in source
    mismatches, _ = _minmax_mismatches(c_dir, source.replace(wrong, right, 1), "double", tmp_path)
    assert mismatches


#: a call (or tail call) of libm's fmin / fmax in gcc's x86-64 assembly
LIBM_MINMAX_CALL = re.compile(r"^\s+(?:call|jmp)\s+f(?:max|min)f?(?:@PLT)?\s*$", re.M)


def test_the_step_calls_no_libm_min_max(generated, tmp_path: Path) -> None:
    """Neither precision's assembly calls fmin / fmax (a control file that calls fmax does)."""
    require_tool("gcc")
    control = tmp_path / "control.c"
    control.write_text("#include <math.h>\ndouble f(double a, double b);\ndouble f(double a, double b) "
                       "{ return fmax(a, b) + 1.0; }\n", encoding="ascii")
    _run(["gcc", *STRICT, "-S", str(control), "-o", str(tmp_path / "control.s")])
    assert LIBM_MINMAX_CALL.search((tmp_path / "control.s").read_text(encoding="utf-8"))
    for precision in ("double", "float"):
        c_dir = generated(HARDWARE, precision) / "c"
        assembly = tmp_path / f"seca_{precision}.s"
        _run(["gcc", *STRICT, "-S", str(c_dir / "seca_controller.c"), "-o", str(assembly)])
        assert not LIBM_MINMAX_CALL.search(assembly.read_text(encoding="utf-8")), precision


# --- re-acquisition without a copy of the state -------------------------------------------------------------------

def _state_fields(c_dir: Path) -> list[str]:
    header = (c_dir / "seca_controller.h").read_text(encoding="utf-8")
    body = header.split("struct seca_ctrl {", 1)[1].split("};", 1)[0]
    return re.findall(r"seca_real_t (\w+);", body)


def _reacquisition_driver(c_dir: Path, far: str) -> str:
    """Rest at 1.2 theta_m_contact in ENGAGE, then a consistent track at ``far`` (reacquire_samples samples; the
    last one re-acquires); prints every real field's bytes before and after the last sample, its status and
    reason, and the re-acquisition count."""
    fields = _state_fields(c_dir)
    dump = "\n".join(f'    bytes(&c->{name}, sizeof c->{name}); printf(" ");' for name in fields)
    return f"""#include <stdio.h>
#include "seca_controller.h"
static void bytes(const void *x, size_t n) {{
    const unsigned char *b = (const unsigned char *)x;
    size_t i;
    for (i = 0; i < n; ++i) {{ printf("%02x", (unsigned int)b[i]); }}
}}
static void dump(const seca_ctrl_t *c) {{
{dump}
    printf("\\n");
}}
int main(void) {{
    static seca_ctrl_t ctrl;
    const seca_params_t *p = &seca_params_default;
    const seca_real_t rest = 1.2F * p->theta_m_contact, far = {far};
    unsigned int k;
    seca_ctrl_init(&ctrl, p);
    seca_ctrl_set_mode(&ctrl, SECA_MODE_ENGAGE);
    for (k = 0; k < 50U; ++k) {{ (void)seca_ctrl_step(&ctrl, p, rest, rest, 0, 0); }}
    for (k = 0; k + 1U < p->reacquire_samples; ++k) {{ (void)seca_ctrl_step(&ctrl, p, far, rest, 0, 0); }}
    dump(&ctrl);
    (void)seca_ctrl_step(&ctrl, p, far, rest, 0, 0);
    dump(&ctrl);
    printf("%u %u %u\\n", (unsigned int)seca_ctrl_status(&ctrl), (unsigned int)seca_ctrl_reason(&ctrl),
           ctrl.reacquired_count);
    return 0;
}}
"""


def _reacquire(c_dir: Path, far: str, scratch: Path) -> tuple[str, str, list[int]]:
    driver = scratch / "reacquire.c"
    driver.write_text(_reacquisition_driver(c_dir, far), encoding="ascii")
    binary = scratch / "reacquire"
    _run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-I", str(c_dir), str(driver),
          str(c_dir / "seca_controller.c"), "-lm", "-o", str(binary)])
    before, after, verdict = _run([str(binary)]).splitlines()
    return before, after, [int(x) for x in verdict.split()]


#: a finite angle whose stages overflow (the control law's K_z z and r_hat theta_c), per precision
OVERFLOWING = {"double": "1.0e308", "float": "3.0e38F"}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_a_reacquiring_sample_rejected_after_all_leaves_the_state_as_it_was(generated, tmp_path: Path,
                                                                          precision: str) -> None:
    require_tool("gcc")
    c_dir = generated(HARDWARE, precision) / "c"
    before, after, (status, reason, reacquired) = _reacquire(c_dir, OVERFLOWING[precision], tmp_path)
    assert (status, reason, reacquired) in ((1, 4, 0), (2, 4, 0)), "HOLDING or OPEN, SECA_REASON_STATE"
    assert after == before, "every real field of the state unchanged"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_an_accepted_reacquisition_changes_the_state(generated, tmp_path: Path, precision: str) -> None:
    """The control of the test above: a track within reach is re-acquired, and the fields change."""
    require_tool("gcc")
    c_dir = generated(HARDWARE, precision) / "c"
    before, after, verdict = _reacquire(c_dir, "rest + 20 * p->jump_max", tmp_path)
    assert verdict == [3, 3, 1], "SECA_STATUS_REACQUIRED, SECA_REASON_JUMP, one re-acquisition"
    assert after != before


# --- Cortex-M4F stack ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("optimization", ["-O2", "-Os"])
def test_the_m4f_step_stack_is_within_the_goal(generated, tmp_path: Path, optimization: str) -> None:
    """seca_ctrl_step and every function it can run (gcc -fstack-usage, static frames): at most 128 B."""
    require_tool("arm-none-eabi-gcc")
    footprint = _bench().target_footprint(generated(HARDWARE, "float") / "c", tmp_path, optimization)
    stack, kind = footprint["step_stack"]
    assert kind == "static"
    assert "seca_ctrl_update" in footprint["step_functions"]
    assert stack <= STACK_GOAL, (stack, footprint["stacks"])


def test_the_benchmark_states_each_goal_as_met_or_not() -> None:
    bench = _bench()
    rows = [{"precision": "double", "seca_ir": 521.0, "casadi_ir": 977.0},
            {"precision": "float", "seca_ir": 525.0, "casadi_ir": 1340.0}]
    footprints = {"-O2": {"step_code": 2680, "step_stack": (112, "static")},
                  "-Os": {"step_code": 1536, "step_stack": (129, "static")}}
    assert bench.goal_lines(rows, footprints) == [
        "goal x86 instructions <= 0.5x CasADi, double 0.53x (521 vs 977): not met (+7 % over)",
        "goal x86 instructions <= 0.5x CasADi, float 0.39x (525 vs 1340): met",
        "goal M4F code <= 1536 B, -O2 2680 B: not met (+74 % over)",
        "goal M4F stack <= 128 B, -O2 112 B: met",
        "goal M4F code <= 1536 B, -Os 1536 B: met",
        "goal M4F stack <= 128 B, -Os 129 B: not met (+1 % over)",
    ]
