"""Benchmark and processor-in-the-loop (PIL) harness for ``seca_ctrl_step``.

One recorded input sequence drives every build. It comes from a closed-loop run of the generated NumPy controller
on the reduced plant (18) (tests/reduced_plant.py): approach (mode APPROACH), the contact point (SLIP_READY), then
an engagement (ENGAGE) with a varying force demand, per sample T_s the measured theta_m, the reference theta_md,
dtheta_md, ddtheta_md of (21) and the mode; a NaN sample and an encoder jump are injected so that the rejection
paths run too. The inputs are stored as C99 hexadecimal literals, exact in the build's precision.

- ``host``: the generated C built with gcc for the machine running this script;
- ``target``: the float C cross-compiled for Cortex-M4F (arm-none-eabi-gcc, FPv4-SP, hard-float ABI, newlib with
  semihosting) and run in ``qemu-system-arm -M mps2-an386``; semihosting prints the results;
- instruction counts on the target: qemu translates one instruction per block (``-singlestep``) and logs each
  executed block (``-d exec,nochain``); the instructions of ``seca_ctrl_step`` and its callees (seca's step calls
  no library function; CasADi's calls libm's fabs, fmin, fmax, ...) between two marker calls are one step's count
  (qemu 7.2 of Debian 12 ships no TCG plugins, and the DWT cycle counter is not emulated);
- the CasADi baseline (CodeGenerator of the same stage expressions) on x86 with callgrind and ns per step;
- code and stack of the step on Cortex-M4F at -O2 and -Os (nm, gcc -fstack-usage).

Every build prints, per sample, the bytes of u, of mu_hat and the status, so results compare bit for bit. The last
lines are the goals of issue 14 (x86 instructions <= 0.5x CasADi's; on Cortex-M4F <= 1536 B of code and <= 128 B
of stack), each with its measured value and whether it is met.

The C sources are the files beside this one: pil_main.c (seca's driver), casadi_main.c (the baseline's),
pil_common.c (what both share), pil_startup.c and pil.ld (the Cortex-M4F reset and memory map).

    python bench/bench_step.py [--samples 3000] [--no-target] [--no-casadi]
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "examples" / "hardware" / "seca_reference.toml"
CORTEX_M4F = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
#: the flags that make host and target agree bit for bit: ISO C99 (no GNU extensions), no contraction of a*b+c
#: into a fused multiply-add (the M4F has VFMA; x86-64 without -mfma has none), no fast-math
EXACT_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math")
STRICT = ("-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion")
QEMU = ("qemu-system-arm", "-M", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-semihosting")
#: the goals of issue 14: x86 instructions per step as a fraction of CasADi's; Cortex-M4F code and stack bytes
GOAL_RATIO, GOAL_CODE, GOAL_STACK = 0.5, 1536, 128
MODES = {"approach": 0, "slip_ready": 1, "engage": 2}

# --- the recorded sequence ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sequence:
    """Per sample k: theta_m, theta_md, dtheta_md, ddtheta_md (rad, rad/s, rad/s^2) and the mode (0, 1, 2)."""

    theta_m: np.ndarray
    theta_md: np.ndarray
    dtheta_md: np.ndarray
    ddtheta_md: np.ndarray
    mode: np.ndarray

    def __len__(self) -> int:
        return len(self.mode)


def record_sequence(module, samples: int = 3000) -> Sequence:
    """Closed loop of the NumPy controller ``module`` on the reduced plant (18): approach until 0.5 s, slip-ready
    until 1 s, then ENGAGE with F_nd = 1500 + 800 sin(2 pi 1.5 t) N through (16b)/(19d) at mu_hat.

    A NaN angle at 40 % and a one-sample spike of 3 jump_max at 70 % of the run exercise the rejection paths."""
    sys.path.insert(0, str(REPO / "tests"))
    from reduced_plant import ReducedPlant, SecondOrderReference

    p = module.DEFAULT_PARAMS
    mu = 0.5 * (p.mu_min + p.mu_max)
    plant = ReducedPlant(p, mu=mu, phi1=1.5 * p.phi1_0, phi2=1.3 * p.phi2_0, r=float(module.reaction_stiffness(mu)))
    controller = module.Controller(params=p)
    reference = SecondOrderReference(30.0, p.T_s)
    rows = []
    for k in range(samples):
        t = k * p.T_s
        mode = MODES["approach"] if t < 0.5 else MODES["slip_ready"] if t < 1.0 else MODES["engage"]
        controller.set_mode(mode)
        force = 1500.0 + 800.0 * math.sin(2 * math.pi * 1.5 * t)
        target = (float(module.motor_angle_for_force(float(controller.mu_hat), force)) if t >= 1.0
                  else float(p.theta_m_contact) * min(1.0, t / 0.5))
        theta_md, dtheta_md, ddtheta_md = reference.next(target)
        theta_m = plant.measure()
        if k == int(0.4 * samples):
            theta_m = math.nan
        elif k == int(0.7 * samples):
            theta_m += 3.0 * p.jump_max
        plant.advance(float(controller.step(theta_m, theta_md, dtheta_md, ddtheta_md)))
        rows.append((theta_m, theta_md, dtheta_md, ddtheta_md, mode))
    columns = np.array(rows).T
    return Sequence(*columns[:4], columns[4].astype(int))


def c_literal(value: float, precision: str) -> str:
    """``value`` rounded to the build's precision, as an exact C99 hexadecimal literal (NaN as 0.0/0.0)."""
    if math.isnan(value):
        return "((seca_real_t)NAN)"
    if precision == "float":
        return float(np.float32(value)).hex() + "F"
    return float(value).hex()


def inputs_header(sequence: Sequence, precision: str) -> str:
    """The sequence as a C header of const arrays (``pil_inputs.h``)."""
    lines = ["/* recorded input sequence of bench/bench_step.py */", f"#define SECA_PIL_SAMPLES {len(sequence)}"]
    for name in ("theta_m", "theta_md", "dtheta_md", "ddtheta_md"):
        values = ", ".join(c_literal(float(v), precision) for v in getattr(sequence, name))
        lines.append(f"static const seca_real_t pil_{name}[SECA_PIL_SAMPLES] = {{{values}}};")
    lines.append(f"static const unsigned char pil_mode[SECA_PIL_SAMPLES] = {{{', '.join(map(str, sequence.mode))}}};")
    return "\n".join(lines) + "\n"


#: the C sources beside this file, written into the build folder: the drivers of seca's step (pil_main.c) and of
#: the CasADi baseline (casadi_main.c) hold ``@COMMON@`` where what both share goes (pil_common.c: the byte printer,
#: the timing and counting switches and the markers between which one step's instructions are counted; its real
#: type is ``@REAL@``); pil_startup.c and pil.ld are the Cortex-M4F reset and the mps2-an386 memory map
BENCH = Path(__file__).resolve().parent


def c_source(name: str, real: str | None = None) -> str:
    """The C file ``name`` of bench/, with the shared driver code (pil_common.c in the real type ``real``) in place
    of its ``@COMMON@`` line."""
    text = (BENCH / name).read_text(encoding="ascii")
    if real is None:
        return text
    return text.replace("@COMMON@\n", (BENCH / "pil_common.c").read_text(encoding="ascii").replace("@REAL@", real))


def write_driver(folder: Path, sequence: Sequence, precision: str) -> Path:
    """The driver, the inputs header, the startup file and the linker script in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "pil_inputs.h").write_text(inputs_header(sequence, precision), encoding="ascii")
    (folder / "pil_main.c").write_text(c_source("pil_main.c", "seca_real_t"), encoding="ascii")
    (folder / "pil_startup.c").write_text(c_source("pil_startup.c"), encoding="ascii")
    (folder / "pil.ld").write_text(c_source("pil.ld"), encoding="ascii")
    return folder


def _run(command: list[str], **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}")
    return result


def build_host(c_dir: Path, driver: Path, output: Path, flags: tuple[str, ...] = EXACT_FLAGS) -> Path:
    """The driver and the generated C for this machine (gcc)."""
    _run(["gcc", *flags, *STRICT, "-I", str(c_dir), "-I", str(driver), str(driver / "pil_main.c"),
          str(c_dir / "seca_controller.c"), "-lm", "-o", str(output)])
    return output


def build_target(c_dir: Path, driver: Path, output: Path, flags: tuple[str, ...] = EXACT_FLAGS,
                 count: bool = False) -> Path:
    """The driver and the generated C for Cortex-M4F, linked with newlib and rdimon (semihosting)."""
    _run(["arm-none-eabi-gcc", *CORTEX_M4F, *flags, *STRICT, *(("-DSECA_PIL_COUNT",) if count else ()),
          "-I", str(c_dir), "-I", str(driver), "--specs=rdimon.specs", "-T", str(driver / "pil.ld"),
          str(driver / "pil_startup.c"), str(driver / "pil_main.c"), str(c_dir / "seca_controller.c"), "-lm",
          "-o", str(output)])
    return output


def run_host(binary: Path) -> list[str]:
    return _checked_lines(_run([str(binary)], timeout=120).stdout)


def run_target(image: Path, timeout: float = 300.0) -> list[str]:
    """The image in qemu; its semihosting output, one line per sample."""
    return _checked_lines(_run([*QEMU, "-kernel", str(image)], timeout=timeout).stdout)


def _checked_lines(text: str) -> list[str]:
    lines = text.splitlines()
    if not lines or not re.fullmatch(r"end \d+", lines[-1]) or int(lines[-1].split()[1]) != len(lines) - 1:
        raise RuntimeError(f"incomplete output ({len(lines)} lines; last: {lines[-1:]!r})")
    return lines[:-1]


def decode(lines: list[str], precision: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, mu_hat (as numbers) and the status per sample from the printed bytes."""
    code = ">f" if precision == "float" else ">d"
    u, mu_hat, status = [], [], []
    for line in lines:
        first, second, third = line.split()
        u.append(struct.unpack(code, bytes.fromhex(first))[0])
        mu_hat.append(struct.unpack(code, bytes.fromhex(second))[0])
        status.append(int(third))
    return np.array(u), np.array(mu_hat), np.array(status)


# --- instructions per step on the target -------------------------------------------------------------------------

TRACE_LINE = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] (\S*)")


def one_instruction_per_block() -> tuple[str, ...]:
    """qemu's option for one guest instruction per translated block: ``-singlestep`` up to 8.0 (Debian 12 has
    7.2), ``-accel tcg,one-insn-per-tb=on`` from 8.1 on."""
    version = re.search(r"version (\d+)\.(\d+)", _run([QEMU[0], "--version"]).stdout)
    if version and (int(version.group(1)), int(version.group(2))) >= (8, 1):
        return ("-accel", "tcg,one-insn-per-tb=on")
    return ("-singlestep",)


def count_target_instructions(image: Path, timeout: float = 600.0) -> list[int]:
    """Instructions executed per ``seca_ctrl_step`` call (its callees included, the caller's argument set-up
    and branch excluded) on the emulated Cortex-M4, from qemu's execution log with one instruction per block."""
    with tempfile.TemporaryDirectory() as scratch:
        log = Path(scratch) / "exec.log"
        _run([*QEMU, "-kernel", str(image), *one_instruction_per_block(), "-d", "exec,nochain", "-D", str(log)],
             timeout=timeout)
        counts: list[int] = []
        inside, count = False, 0
        with log.open(encoding="ascii", errors="replace") as trace:
            for line in trace:
                match = TRACE_LINE.match(line)
                if match is None:
                    continue
                symbol = match.group(2)
                if symbol == "seca_pil_begin":
                    inside, count = True, 0
                elif symbol == "seca_pil_end":
                    if inside:
                        counts.append(count)
                    inside = False
                elif inside and symbol != "main":
                    count += 1
    return counts


def symbol_sizes(nm: str, obj: Path) -> dict[str, int]:
    """Code size of each function in ``obj`` (nm --size)."""
    output = _run([nm, "--size-sort", "-S", str(obj)]).stdout
    return {fields[3]: int(fields[1], 16) for fields in (line.split() for line in output.splitlines())
            if len(fields) == 4 and fields[2] in "tT"}


#: the functions one seca_ctrl_step can run (the static helpers of the generated step included; inlined ones are
#: simply absent from the object)
STEP_CALL_TREE = ("seca_ctrl_step", "seca_ctrl_update", "seca_ctrl_safe", "seca_ctrl_reject", "seca_ctrl_frozen",
                  "seca_ctrl_track", "seca_ctrl_count")


def target_footprint(c_dir: Path, scratch: Path, optimization: str = "-O2") -> dict[str, object]:
    """``seca_ctrl_step`` on Cortex-M4F: code bytes (nm), its own stack frame and the deepest path through its
    callees in the translation unit (gcc -fstack-usage, -fcallgraph-info=su)."""
    obj = scratch / "seca_controller.o"
    _run(["arm-none-eabi-gcc", *CORTEX_M4F, "-std=c99", optimization, "-ffp-contract=off", *STRICT,
          "-fstack-usage", "-I", str(c_dir), "-c", str(c_dir / "seca_controller.c"), "-o", str(obj)], cwd=scratch)
    sizes = symbol_sizes("arm-none-eabi-nm", obj)
    stack = {}
    for line in (scratch / "seca_controller.su").read_text().splitlines():
        where, size, kind = line.split("\t")
        stack[where.rsplit(":", 1)[-1]] = (int(size), kind)
    text = _run(["arm-none-eabi-size", str(obj)]).stdout.splitlines()[1].split()
    tree = [name for name in STEP_CALL_TREE if name in sizes]
    frames = [stack[name] for name in tree if name in stack]
    kind = "static" if all(k == "static" for _, k in frames) else "dynamic"
    # code: every function a step can run (seca_ctrl_step tail-calls the static seca_ctrl_update since the safety
    # layer); stack: the sum of their frames, an upper bound on the deepest path (no recursion)
    return {"step_code": sum(sizes[name] for name in tree), "step_stack": (sum(f for f, _ in frames), kind),
            "step_functions": tree, "object_text": int(text[0]), "functions": sizes, "stacks": stack}


# --- the CasADi baseline ----------------------------------------------------------------------------------------

#: the controller state the baseline carries, in the order of its state vector (the fields of seca_ctrl_t the step
#: reads or writes, fault_count and started as reals); the re-acquisition's track is not modelled
BASELINE_STATE = ("theta_prev", "omega_hat", "r_hat", "mu_hat", "phi1_hat", "phi2_hat", "phi0_hat", "d_hat",
                  "omega_f", "g_f", "theta_c_f", "s_omega_f", "u_prev", "u_prev2", "u_path", "theta_c_path", "v_prev",
                  "s_omega_path", "z", "fault_count", "started")
#: state field -> the stage output that replaces it after a good sample (as in the C template)
BASELINE_UPDATE = {"theta_prev": "theta_m", "omega_hat": "omega_hat", "r_hat": "r_hat_new", "mu_hat": "mu_hat_new",
                   "phi1_hat": "phi1_hat_new", "phi2_hat": "phi2_hat_new", "phi0_hat": "phi0_hat_new",
                   "d_hat": "d_hat_new", "omega_f": "omega_f_new", "g_f": "g_f_new", "theta_c_f": "theta_c_f_new",
                   "s_omega_f": "s_omega_f_new", "u_prev": "u", "u_prev2": "u_prev_held", "u_path": "u_path_new",
                   "theta_c_path": "theta_c_path_new", "v_prev": "v_raw", "s_omega_path": "s_omega_path_new",
                   "z": "z"}
#: the values whose finiteness the step checks before it commits a sample (the C template's list)
BASELINE_FINITE = ("u_star", "theta_m", "omega_hat", "r_hat_new", "mu_hat_new", "phi1_hat_new", "phi2_hat_new",
                   "phi0_hat_new", "d_hat_new", "omega_f_new", "g_f_new", "theta_c_f_new", "s_omega_f_new", "u",
                   "u_prev_held", "u_path_new", "theta_c_path_new", "v_raw", "s_omega_path_new", "z")
BASELINE_INPUTS = ("theta_m", "theta_md", "dtheta_md", "ddtheta_md", "mode")
BASELINE_FLAGS = ("model_on", "dob_on", "adapt_on")  # per-controller constants of the variant, in the p vector
COUNTER_MAX = 65535.0


def sympy_to_casadi(expr, env: dict):
    """A SymPy expression of the derivation as a CasADi SX: + * ** abs Max Min Piecewise and relations map to
    their CasADi operations (fmax, fmin, if_else), symbols to ``env``."""
    import casadi as ca
    import sympy as sp

    def walk(e):
        if e.is_Symbol:
            return env[e.name]
        if e is sp.true:
            return ca.SX(1)
        if e.is_Number:
            return ca.SX(float(e))
        args = [walk(a) for a in e.args] if not isinstance(e, sp.Piecewise) else None
        if isinstance(e, sp.Add):
            return _reduce(args, lambda a, b: a + b)
        if isinstance(e, sp.Mul):
            return _reduce(args, lambda a, b: a * b)
        if isinstance(e, sp.Pow):
            return args[0] ** args[1]
        if isinstance(e, sp.Abs):
            return ca.fabs(args[0])
        if isinstance(e, sp.Max):
            return _reduce(args, ca.fmax)
        if isinstance(e, sp.Min):
            return _reduce(args, ca.fmin)
        relations = {sp.GreaterThan: lambda a, b: a >= b, sp.StrictGreaterThan: lambda a, b: a > b,
                     sp.LessThan: lambda a, b: a <= b, sp.StrictLessThan: lambda a, b: a < b}
        if type(e) in relations:
            return relations[type(e)](*args)
        if isinstance(e, sp.Piecewise):
            result = None
            for value, condition in reversed(e.args):
                branch = walk(value)
                result = branch if result is None or condition is sp.true else ca.if_else(walk(condition), branch,
                                                                                         result)
            return result
        raise NotImplementedError(f"no CasADi form for {type(e).__name__}: {e}")

    return walk(expr)


def _reduce(values: list, operation):
    result = values[0]
    for value in values[1:]:
        result = operation(result, value)
    return result


def baseline_function(name: str = "seca_casadi_step"):
    """The step as one CasADi Function (inputs x = theta_m, theta_md, dtheta_md, ddtheta_md, mode; state s; the
    parameters p) -> (u, s_new, status, mu_hat): the stages of seca.derivation.controller.discrete_stages()
    translated to SX, with the C template's guards as if_else: non-finite input, the jump rule
    |theta_m - theta_prev| <= jump_max (fault_count + 1), non-finite results; a rejected sample keeps the state
    and holds u_prev for fault_hold_samples samples, then 0 V (status 1 HOLDING, 2 OPEN)."""
    import casadi as ca

    from seca.derivation import controller

    stages = controller.discrete_stages()
    parameters = sorted({symbol.name for stage in stages for _, expr in stage.outputs for symbol in expr.free_symbols}
                        - {n for stage in stages for n, _ in stage.outputs} - set(BASELINE_INPUTS)
                        - {f"state_{field}" for field in BASELINE_STATE}
                        - {"model_on", "dob_on", "adapt_gate", "engage_gate", "offset_gate", "elapsed"})
    parameters += ["jump_max", "fault_hold_samples", *BASELINE_FLAGS]
    x, s, p = ca.SX.sym("x", len(BASELINE_INPUTS)), ca.SX.sym("s", len(BASELINE_STATE)), ca.SX.sym("p", len(parameters))
    env = {n: x[i] for i, n in enumerate(BASELINE_INPUTS)} | {n: p[i] for i, n in enumerate(parameters)}
    state = {n: s[i] for i, n in enumerate(BASELINE_STATE)}
    finite = _reduce([ca.fabs(x[i]) < ca.inf for i in range(4)], ca.logic_and)
    theta_prev = ca.if_else(state["started"] > 0, state["theta_prev"], env["theta_m"])
    env |= {f"state_{n}": v for n, v in state.items()} | {"state_theta_prev": theta_prev}
    env["elapsed"] = state["fault_count"] + 1
    for stage in stages:
        for output, expr in stage.outputs:
            env[output] = sympy_to_casadi(expr, env)
            if output == "u":
                gate = ca.if_else(ca.logic_and(env["adapt_on"] > 0, env["u_star"] == env["u"]), 1, 0)
                env["adapt_gate"] = gate
                env["engage_gate"] = ca.if_else(env["mode"] == 2, gate, 0)
                env["offset_gate"] = ca.if_else(env["mode"] == 1, gate, 0)
    jump = ca.logic_not(ca.fabs(env["theta_m"] - theta_prev) <= env["jump_max"] * env["elapsed"])
    good = ca.logic_and(ca.logic_and(finite, ca.logic_not(jump)),
                        _reduce([ca.fabs(env[n]) < ca.inf for n in BASELINE_FINITE], ca.logic_and))
    faults = ca.fmin(state["fault_count"] + 1, COUNTER_MAX)
    opened = faults > env["fault_hold_samples"]
    held = ca.if_else(opened, 0, state["u_prev"])
    rejected = dict(state, fault_count=faults, u_prev=held,
                    theta_prev=ca.if_else(finite, theta_prev, state["theta_prev"]))
    accepted = {n: env[BASELINE_UPDATE[n]] for n in BASELINE_UPDATE} | {"fault_count": ca.SX(0), "started": ca.SX(1)}
    new_state = ca.vertcat(*[ca.if_else(good, accepted[n], rejected[n]) for n in BASELINE_STATE])
    u = ca.if_else(good, env["u"], held)
    status = ca.if_else(good, 0, ca.if_else(opened, 2, 1))
    mu_hat = ca.if_else(good, env["mu_hat_new"], state["mu_hat"])
    function = ca.Function(name, [x, s, p], [u, new_state, status, mu_hat], ["x", "s", "p"],
                           ["u", "s_new", "status", "mu_hat"])
    return function, parameters


def write_baseline(folder: Path, precision: str) -> Path:
    """CasADi's CodeGenerator C of the baseline (casadi_real = the precision) and a driver like pil_main.c."""
    import casadi as ca

    function, parameters = baseline_function()
    real = "float" if precision == "float" else "double"
    generator = ca.CodeGenerator("seca_casadi_step.c", {"casadi_real": real, "casadi_int": "int",
                                                         "with_header": True})
    generator.add(function)
    generator.generate(str(folder) + "/")
    fields = ", ".join(f"(casadi_real)(p->{n})" if n not in BASELINE_FLAGS else "1" for n in parameters)
    state = ", ".join(f"(casadi_real)c.{n}" for n in BASELINE_STATE)
    driver = c_source("casadi_main.c", "casadi_real")
    driver = driver.replace("@PARAMS@", fields).replace("@STATE@", state).replace("@NS@", str(len(BASELINE_STATE)))
    (folder / "casadi_main.c").write_text(driver, encoding="ascii")
    return folder


def build_casadi(c_dir: Path, driver: Path, baseline: Path, output: Path, target: bool = False,
                 count: bool = False, flags: tuple[str, ...] = EXACT_FLAGS) -> Path:
    """The CasADi driver and step (CasADi's code is not held to seca's warning flags) with seca's parameters."""
    compiler = ["arm-none-eabi-gcc", *CORTEX_M4F] if target else ["gcc"]
    link = ["--specs=rdimon.specs", "-T", str(driver / "pil.ld"), str(driver / "pil_startup.c")] if target else []
    _run([*compiler, *flags, *(("-DSECA_PIL_COUNT",) if count else ()), "-I", str(c_dir), "-I", str(driver),
          "-I", str(baseline), *link, str(baseline / "casadi_main.c"), str(baseline / "seca_casadi_step.c"),
          str(c_dir / "seca_controller.c"), "-lm", "-o", str(output)])
    return output


# --- x86 measurements -------------------------------------------------------------------------------------------


def callgrind_per_call(binary: Path, function: str, calls: int) -> float:
    """Instructions (callgrind Ir) per call of ``function``, its callees included (--toggle-collect)."""
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "callgrind.out"
        _run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={function}",
              str(binary)], timeout=600)
        totals = re.search(r"^(?:summary|totals): (\d+)", out.read_text(), re.M)
    if totals is None:
        raise RuntimeError(f"no callgrind totals for {function}")
    return int(totals.group(1)) / calls


def ns_per_step(binary: Path) -> float:
    """Wall time per step of a SECA_PIL_TIME build (the sequence repeated), the best of three runs."""
    times = []
    for _ in range(3):
        line = next(li for li in _run([str(binary)], timeout=600).stdout.splitlines() if li.startswith("ns "))
        times.append(float(line.split()[1]))
    return min(times)


# --- command line ------------------------------------------------------------------------------------------------


def generate(folder: Path, precision: str) -> Path:
    """``seca generate`` of the reference hardware into ``folder``; the C folder."""
    seca = shutil.which("seca") or str(Path(sys.executable).with_name("seca"))
    _run([seca, "generate", "--hardware", str(REFERENCE), "--out", str(folder), "--precision", precision])
    return folder


def load_numpy(folder: Path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("seca_bench_controller", folder / "numpy" / "seca_controller.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def pil_report(scratch: Path, samples: int, target: bool, casadi: bool) -> None:
    """Host float vs Cortex-M4F float on the recorded sequence; seca against the CasADi baseline on x86
    (callgrind, ns) and on the target (qemu instruction counts, code size, stack)."""
    double = generate(scratch / "double", "double")
    generate(scratch / "float", "float")
    sequence = record_sequence(load_numpy(double), samples)
    rows = []
    for precision in ("double", "float"):
        c_dir = scratch / precision / "c"
        driver = write_driver(scratch / f"driver-{precision}", sequence, precision)
        host = run_host(build_host(c_dir, driver, scratch / f"host-{precision}"))
        seca_ir = callgrind_per_call(scratch / f"host-{precision}", "seca_ctrl_step", samples)
        seca_ns = ns_per_step(build_host(c_dir, driver, scratch / f"time-{precision}",
                                         (*EXACT_FLAGS, "-DSECA_PIL_TIME", "-DSECA_PIL_REPEAT=200")))
        row = {"precision": precision, "seca_ir": seca_ir, "seca_ns": seca_ns}
        if casadi:
            baseline = write_baseline(scratch / f"casadi-{precision}", precision)
            results = run_host(build_casadi(c_dir, driver, baseline, scratch / f"casadi-{precision}.bin"))
            (u, mu, status), (u_c, mu_c, status_c) = decode(host, precision), decode(results, precision)
            row |= {"same_status": bool(np.all(status == status_c)), "max_du": float(np.max(np.abs(u - u_c))),
                    "max_dmu": float(np.max(np.abs(mu - mu_c))),
                    "casadi_ir": callgrind_per_call(scratch / f"casadi-{precision}.bin", "seca_casadi_step", samples),
                    "casadi_ns": ns_per_step(build_casadi(c_dir, driver, baseline, scratch / f"ctime-{precision}",
                                                          flags=(*EXACT_FLAGS, "-DSECA_PIL_TIME",
                                                                 "-DSECA_PIL_REPEAT=200")))}
        rows.append(row)
    for row in rows:
        line = f"x86-64 -O2 {row['precision']:6s}: seca {row['seca_ir']:.0f} instructions/step, {row['seca_ns']:.1f} ns"
        if casadi:
            line += (f"; CasADi {row['casadi_ir']:.0f}, {row['casadi_ns']:.1f} ns; ratio seca/CasADi "
                     f"{row['seca_ir'] / row['casadi_ir']:.2f} (instructions, goal <= 0.5), "
                     f"{row['seca_ns'] / row['casadi_ns']:.2f} (ns); same status {row['same_status']}, "
                     f"max |du| {row['max_du']:.2g} V, max |dmu_hat| {row['max_dmu']:.2g}")
        print(line)
    footprints = target_report(scratch, sequence, casadi) if target else {}
    for line in goal_lines(rows if casadi else [], footprints):
        print(line)


def goal_status(value: float, goal: float, text: str) -> str:
    """``text`` (the measured value) against an upper goal: met, or not met and by how much (percent)."""
    if value <= goal:
        return f"{text}: met"
    return f"{text}: not met (+{100 * (value / goal - 1):.0f} % over)"


def goal_lines(rows: list[dict], footprints: dict[str, dict]) -> list[str]:
    """The goals of issue 14 with the measured values: x86 ratio per precision (with CasADi), M4F code and stack
    per optimization level (with the target)."""
    lines = []
    for row in rows:
        ratio = row["seca_ir"] / row["casadi_ir"]
        lines.append("goal x86 instructions <= 0.5x CasADi, " + goal_status(
            ratio, GOAL_RATIO, f"{row['precision']} {ratio:.2f}x ({row['seca_ir']:.0f} vs {row['casadi_ir']:.0f})"))
    for optimization, footprint in footprints.items():
        lines.append(f"goal M4F code <= {GOAL_CODE} B, " + goal_status(
            footprint["step_code"], GOAL_CODE, f"{optimization} {footprint['step_code']} B"))
        lines.append(f"goal M4F stack <= {GOAL_STACK} B, " + goal_status(
            footprint["step_stack"][0], GOAL_STACK, f"{optimization} {footprint['step_stack'][0]} B"))
    return lines


def target_report(scratch: Path, sequence: Sequence, casadi: bool) -> dict[str, dict]:
    """Cortex-M4F (qemu): bit-exactness of the float build, instructions per step, code and stack; returns the
    footprints of the step at -O2 and -Os."""
    c_dir, driver = scratch / "float" / "c", scratch / "driver-float"
    host = run_host(scratch / "host-float")
    target = run_target(build_target(c_dir, driver, scratch / "target.elf"))
    same = sum(a == b for a, b in zip(host, target, strict=True))
    print(f"PIL: {same} of {len(host)} samples bit-identical (u, mu_hat, status), x86-64 float vs qemu Cortex-M4F")
    counts = count_target_instructions(build_target(c_dir, driver, scratch / "count.elf", count=True))
    print(f"M4F -O2 float: seca {np.mean(counts):.1f} instructions/step (min {min(counts)}, max {max(counts)})")
    footprint = target_footprint(c_dir, scratch)
    small = target_footprint(c_dir, scratch, "-Os")
    print(f"M4F seca_ctrl_step: {footprint['step_code']} B code (-Os {small['step_code']} B, goal <= 1536), "
          f"stack frame {footprint['step_stack'][0]} B (-Os {small['step_stack'][0]} B, goal <= 128)")
    if casadi:
        baseline = scratch / "casadi-float"
        image = build_casadi(c_dir, driver, baseline, scratch / "casadi-count.elf", target=True, count=True)
        casadi_counts = count_target_instructions(image)
        print(f"M4F -O2 float: CasADi {np.mean(casadi_counts):.1f} instructions/step; ratio seca/CasADi "
              f"{np.mean(counts) / np.mean(casadi_counts):.2f}")
        obj = scratch / "casadi.o"
        _run(["arm-none-eabi-gcc", *CORTEX_M4F, *EXACT_FLAGS, "-fstack-usage", "-c",
              str(baseline / "seca_casadi_step.c"), "-o", str(obj)], cwd=scratch)
        sizes = symbol_sizes("arm-none-eabi-nm", obj)
        frames = {line.split("\t")[0].rsplit(":", 1)[-1]: int(line.split("\t")[1])
                  for line in (scratch / "casadi.su").read_text().splitlines()}
        print(f"M4F CasADi seca_casadi_step (casadi_f0 inlined): {sizes.get('seca_casadi_step')} B code, "
              f"stack frame {frames.get('seca_casadi_step')} B; ratio seca/CasADi code "
              f"{footprint['step_code'] / sizes['seca_casadi_step']:.2f}, stack "
              f"{footprint['step_stack'][0] / frames['seca_casadi_step']:.2f}")
    return {"-O2": footprint, "-Os": small}


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line naming the argument and the rule, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"bench_step: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=sample_count, default=3000,
                        help="length of the recorded sequence (100 to 100000 samples of T_s)")
    parser.add_argument("--no-target", action="store_true", help="skip the Cortex-M4F part (qemu)")
    parser.add_argument("--no-casadi", action="store_true", help="skip the CasADi baseline")
    arguments = parser.parse_args(argv)
    try:
        with tempfile.TemporaryDirectory() as scratch:
            pil_report(Path(scratch), arguments.samples, not arguments.no_target, not arguments.no_casadi)
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as error:
        print(f"bench_step: {str(error).splitlines()[0]}", file=sys.stderr)
        return 1
    return 0


def sample_count(text: str) -> int:
    """--samples: an integer from 100 (the injected faults need room) to 100000."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 100 <= value <= 100_000:
        raise argparse.ArgumentTypeError(f"{value} is outside 100..100000")
    return value


if __name__ == "__main__":
    sys.exit(main())
