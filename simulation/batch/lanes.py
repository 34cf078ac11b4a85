"""The C of the plant's RK4 step (1)-(10) for blocks of units: CasADi's generated statements of one unit
rewritten with each variable an array over a block of :data:`LANES` units, so that the compiler vectorizes them,
and the flags it is built with (no FMA contraction, no fast-math: the IEEE operations of CasADi's virtual machine,
in its order)."""

from __future__ import annotations

import re

#: the flags the plant's C is compiled with: no FMA contraction and no fast-math, so that every operation is the
#: IEEE operation CasADi's virtual machine performs, in its order (checked bit for bit before use); the host's
#: vector instructions (the library is built per process, never moved to another machine)
PLANT_C_FLAGS = ("-std=c99", "-O2", "-march=native", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")


#: units per vector block of the compiled plant (AVX-512: one register of doubles)
LANES = 8


_LANES_HEADER = """#include <math.h>
#define LANES %d
/* CasADi's helpers, branch-free so that a block of units vectorizes. fmax/fmin return x on a tie (+0, -0) and
   the other argument where one is NaN: what CasADi's virtual machine returns (checked at load). */
static double casadi_fmax(double x, double y) { return (x >= y || y != y) ? x : y; }
static double casadi_fmin(double x, double y) { return (x <= y || y != y) ? x : y; }
static double casadi_sq(double x) { return x * x; }
static double casadi_fabs(double x) { return fabs(x); }
static double casadi_sign(double x) { return x < 0 ? -1 : x > 0 ? 1 : x; }
void seca_plant_lanes(long n, const double *in0, const double *in1, const double *in2, const double *in3,
                      double *out0) {
  long j0, index[LANES];
  int l;
"""


def lanes_source(casadi_c: str, lanes: int = LANES) -> str:
    """The plant step's C for blocks of ``lanes`` units: CasADi's generated statements of one unit, each variable
    an array over the block, the statements grouped into loops over the block between the tanh calls (the
    dead-time term; the rest vectorizes), inputs and outputs (dimension, unit) row-major over n units."""
    body = casadi_c[casadi_c.index("static int casadi_f0("):]
    body = body[body.index("{") + 1:body.index("  return 0;\n}")]
    head, segments, current = [_LANES_HEADER % lanes], [], []

    def close() -> None:
        if current:
            segments.append("    for (l = 0; l < LANES; l++) {\n" + "".join(current) + "    }\n")
            current.clear()

    for line in (raw.strip() for raw in body.splitlines()):
        if not line:
            continue
        if line.startswith("casadi_real "):
            names = [name.strip() for name in line[len("casadi_real "):].rstrip(";").split(",")]
            head.append("  double " + ", ".join(f"{name}[LANES]" for name in names) + ";\n")
        elif match := re.fullmatch(r"(a\d+)=arg\[(\d)\]\? arg\[\d\]\[(\d+)\] : 0;", line):
            current.append(f"      {match[1]}[l] = in{match[2]}[{match[3]} * n + index[l]];\n")
        elif match := re.fullmatch(r"if \(res\[0\]!=0\) res\[0\]\[(\d+)\]=(a\d+);", line):
            close()
            segments.append(f"    for (l = 0; l < LANES; l++) if (j0 + l < n) out0[{match[1]} * n + j0 + l] = "
                            f"{match[2]}[l];\n")
        elif (match := re.fullmatch(r"(a\d+)=([^;]*);", line)) and _arithmetic(match[2]):
            statement = f"{match[1]}[l] = " + re.sub(r"\b(a\d+)\b", r"\1[l]", match[2]) + ";\n"
            if "tanh" in statement:
                close()
                segments.append("    for (l = 0; l < LANES; l++) " + statement)
            else:
                current.append("      " + statement)
        else:
            raise ValueError(f"the plant's generated C has an unexpected line: {line[:80]!r}")
    close()
    return "".join([*head, "  for (j0 = 0; j0 < n; j0 += LANES) {\n",
                    "    for (l = 0; l < LANES; l++) index[l] = j0 + l < n ? j0 + l : n - 1;\n", *segments,
                    "  }\n}\n"])


def _arithmetic(expression: str) -> bool:
    """True for CasADi's statement right-hand sides: variables a<k>, numbers, operators and its helpers."""
    bare = re.sub(r"\b(casadi_fmax|casadi_fmin|casadi_sq|casadi_fabs|casadi_sign|tanh)\(", "(", expression)
    return re.fullmatch(r"(a\d+|[0-9.eE]+|[-+*/()?:<>!=,\s])*", bare) is not None
