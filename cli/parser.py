"""The command line's options: every command's arguments and help (no command module is imported here)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from seca.files import paths
from seca.files.version import version_text


class _VersionAction(argparse.Action):
    """``--version``: computed only when asked (it runs git), printed, exit 0."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the versions of seca and of SymPy, CasADi, jinja2, and the git commit of a "
                              "checkout, then exit")

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: str | None = None) -> None:
        print(version_text(paths.REPO_ROOT))
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="seca",
        description="Derive, check and generate C99 / NumPy code for the SECA clutch actuator (ASMC-DOB).",
    )
    parser.add_argument("--version", action=_VersionAction)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    hardware_help = f"hardware file (TOML); default: {paths.REFERENCE_HARDWARE.relative_to(paths.REPO_ROOT)}"

    generate = commands.add_parser(
        "generate", help="generate C and NumPy code for a hardware file",
        description="Validate a hardware file, derive the SECA relations and write C99 + NumPy code, build "
                    "files and manifest.json. Nothing is written when a rule fails.")
    generate.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help=hardware_help)
    generate.add_argument("--out", type=Path, default=paths.GENERATED_DIR,
                          help="output folder, replaced as a whole (default: the repository's generated/)")
    generate.add_argument("--precision", choices=("double", "float"), default="double",
                          help="C real type seca_real_t (default: double)")
    generate.add_argument("--allow-implausible", action="store_true",
                        help="accept values outside their plausible range (docs/hardware.md) with a warning")
    generate.add_argument("--unaudited", action="store_true",
                          help="generate even when a hardware-dependent proof obligation fails; the manifest "
                               "then records the failures and the verdict 'unaudited'")
    generate.add_argument("--force", action="store_true",
                          help="replace the output folder even when it holds files seca did not write or changed "
                               "(never a symlink, a non-folder, /, the home folder or the current folder)")

    audit = commands.add_parser(
        "audit", help="re-derive every step of the paper, prove its inequalities, compare print and derivation",
        description="Run every proof obligation (identities, inequalities proved for all reals with z3, limits, "
                    "checks on the hardware's numbers) and compare every numbered equation as printed with the "
                    "derived one. Exit 0 only when every obligation passes.")
    audit.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help=hardware_help)
    audit.add_argument("--allow-implausible", action="store_true",
                        help="accept values outside their plausible range (docs/hardware.md) with a warning")
    audit.add_argument("--json", action="store_true",
                       help='print the result as JSON on stdout: {"obligations": [...], "print_vs_derivation": [...]}')
    audit.add_argument("--report", type=Path, metavar="FILE",
                       help="write a readable report: Markdown with LaTeX math (.md) or HTML with MathML (.html); an "
                            "existing FILE is replaced only when seca wrote it (its first line, a banner with the "
                            "sha256 of the rest)")
    audit.add_argument("--force", action="store_true", help="replace an existing --report FILE seca did not write")

    simulate = commands.add_parser(
        "simulate", help="run the generated controller on the full-order plant (the paper's experiments)",
        description="Simulate the full-order plant (1)-(10) with the generated controller in the loop: "
                    "free-space (Table I: PD, PD+FF, SMC, ASMC, ASMC+DOB) or engagement (Figs 7-9, mu_hat adaptation).")
    simulate.add_argument("experiment", choices=("free-space", "engagement", "tune"),
                          help="free-space (Table I), engagement (Figs 7-9), or tune: every free-space controller "
                               "tuned by the same search under the same bandwidth and voltage bounds, then "
                               "evaluated on the scenario's trajectory over mismatch draws (numpy backend)")
    simulate.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help=hardware_help)
    simulate.add_argument("--allow-implausible", action="store_true",
                        help="accept values outside their plausible range (docs/hardware.md) with a warning")
    simulate.add_argument("--scenario", type=Path, default=None,
                          help="scenario file (TOML); default: examples/scenarios/<experiment>.toml")
    simulate.add_argument("--backend", choices=("numpy", "c"), default="numpy",
                          help="run the generated NumPy module or the generated C (compiled on the fly)")
    simulate.add_argument("--json", action="store_true", help="print the results as JSON")
    simulate.add_argument("--plot", type=Path, metavar="DIR",
                          help="write the figures (the paper's Figs 6, 8, 9) as PNG, SVG and PDF into DIR")
    simulate.add_argument("--monitor", action="store_true",
                          help="check the Lyapunov bound (37) with the generated V along every run and summarize")
    simulate.add_argument("--gains", type=Path, metavar="FILE", default=Path("seca-tuned-gains.json"),
                          help="tune: the tuned gains (JSON), reused when it matches the hardware, scenario and "
                               "procedure, written otherwise (default: seca-tuned-gains.json)")
    simulate.add_argument("--retune", action="store_true", help="tune: search again even if FILE matches")

    _sweep_parser(commands)

    validate = commands.add_parser(
        "validate", help="check a hardware file against the rules of docs/hardware.md and print the report",
        description="Parse a hardware file and evaluate every physical rule (units, positivity, mu range, "
                    "no self-locking, A1/A2 time-scale separation), the plausible range of every key and the "
                    "representability of every generated constant (docs/hardware.md); exit 0 when all hold.")
    validate.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help=hardware_help)
    validate.add_argument("--precision", choices=("double", "float"), default="double",
                          help="check that every parameter fits this C real type (default: double)")
    validate.add_argument("--allow-implausible", action="store_true",
                        help="accept values outside their plausible range (docs/hardware.md) with a warning")
    _identify_parser(commands, hardware_help)
    return parser


def _identify_parser(commands: argparse._SubParsersAction, hardware_help: str) -> None:
    """`seca identify plan | rig` (issue 16); `fit` is added beside them (the fit's own parser)."""
    identify = commands.add_parser(
        "identify", help="measure the hardware file on a rig: plan the experiments, run them on a virtual rig, fit",
        description="Identification of the hardware file from rig logs: `plan` derives the excitation "
                    "experiments from a draft hardware file (CSV and C arrays with their safety limits), `rig` runs "
                    "a plan on seca's full-order plant of a 'true' hardware file and writes the logs a real rig "
                    "would (a rehearsal of the workflow).")
    steps = identify.add_subparsers(dest="identify_command", required=True, metavar="STEP")
    plan = steps.add_parser(
        "plan", help="derive the experiments from a draft hardware file",
        description="Write a plan folder: plan.json (every experiment's purpose, the parameters it informs, its "
                    "duration, limits and conditions), one <name>.csv of time_s,voltage_v per experiment, and "
                    "seca_experiments.h/.c (the voltages as C99 arrays, the limits, the abort check "
                    "seca_exp_limits_ok). The draft may be 30 % off; the experiments stay inside their windows.")
    plan.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help="the draft " + hardware_help)
    plan.add_argument("--out", type=Path, required=True, help="plan folder, replaced as a whole (only when empty "
                                                              "or seca's own)")
    plan.add_argument("--force", action="store_true", help="replace the plan folder even when it holds files seca "
                                                           "did not write")
    plan.add_argument("--allow-implausible", action="store_true",
                      help="accept values outside their plausible range (docs/hardware.md) with a warning")
    rig = steps.add_parser(
        "rig", help="run a plan on a virtual rig (seca's full-order plant) and write the logs",
        description="Run every experiment of a plan open-loop on the full-order plant of a 'true' hardware file "
                    "(with the plant effects of docs/identify.md), with encoder quantization, noisy current and "
                    "force, and the plan's abort limits applied as the firmware would; write the log folder "
                    "(plan.json, one log per experiment, rig.json). Deterministic for a seed.")
    rig.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help="the true " + hardware_help)
    rig.add_argument("--plan", type=Path, required=True, help="plan folder written by seca identify plan")
    rig.add_argument("--out", type=Path, required=True, help="log folder, replaced as a whole (only when empty "
                                                             "or seca's own)")
    rig.add_argument("--seed", type=int, default=0, help="seed of the measurement noise (default: 0)")
    rig.add_argument("--format", choices=("csv", "parquet"), default="csv", help="log file format (default: csv)")
    rig.add_argument("--no-current", action="store_true", help="do not log the winding current")
    rig.add_argument("--no-force-sensor", action="store_true", help="do not log the normal force")
    rig.add_argument("--force", action="store_true", help="replace the log folder even when it holds files seca "
                                                          "did not write")
    rig.add_argument("--allow-implausible", action="store_true",
                     help="accept values outside their plausible range (docs/hardware.md) with a warning")
    check = steps.add_parser(
        "check", help="read a log folder as the fit does and summarize it",
        description="Read every log of a log folder against its plan.json (the rules of docs/identify.md) and "
                    "print per experiment its samples, channels and whether the firmware aborted it.")
    check.add_argument("--logs", type=Path, required=True, help="log folder (plan.json and <name>.csv/.parquet)")
    check.add_argument("--allow-implausible", action="store_true", help=argparse.SUPPRESS)
    fit = steps.add_parser(
        "fit", help="fit the hardware file's values to rig logs, with uncertainties",
        description="Fit the draft's motor, friction, disk-pack and free-stroke values to the logs by "
                    "simulation-error minimization on the full-order plant (1)-(10); write the draft's text with "
                    "each identified value replaced and commented (estimate +- 1 sigma, from which experiments; "
                    "'not identified' values keep the draft's), and a fit report (Markdown, HTML, residual PNGs). "
                    "An optional drive.toml in the log folder states the ECU's and gearbox's known values (delay, "
                    "PWM, dead time, current limit, gear efficiencies, the winding's thermal data); with it the fit "
                    "simulates them and also fits the Coulomb hysteresis, the backlash and the disk pack's "
                    "progression (docs/identify.md).")
    fit.add_argument("--hardware", type=Path, default=paths.REFERENCE_HARDWARE, help="the draft " + hardware_help)
    fit.add_argument("--logs", type=Path, required=True,
                     help="log folder (plan.json, one log per experiment, optionally drive.toml)")
    fit.add_argument("--out", type=Path, required=True, help="the identified hardware file (TOML) to write")
    fit.add_argument("--report", type=Path, metavar="DIR",
                     help="write the report as DIR/report.md, report.html, PNGs and manifest.json, only when DIR is "
                          "new, empty or seca's own (default: <--out's stem>-report beside --out)")
    fit.add_argument("--force", action="store_true",
                     help="replace an existing --out or report folder seca did not write (never the draft or a log)")
    fit.add_argument("--draft-changed", action="store_true",
                     help="fit a draft whose sha256 is not plan.json's (noted in the outputs); better: re-plan")
    fit.add_argument("--accept-misfit", action="store_true",
                     help="write the result even when a residual is far above its sensor's noise (marked: the sigma "
                          "are not trustworthy)")
    fit.add_argument("--bootstrap", type=int, default=0, metavar="N",
                     help="also estimate sigma by N refits on block-resampled residuals (default: 0, none)")
    fit.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (default: 0)")
    fit.add_argument("--substeps", type=int, default=20,
                     help="RK4 steps per sample of the fit's plant (default: 20, the simulator's and the rig's)")
    fit.add_argument("--allow-implausible", action="store_true",
                     help="accept values outside their plausible range (docs/hardware.md) with a warning")


def _sweep_parser(commands: argparse._SubParsersAction) -> None:
    sweep = commands.add_parser(
        "sweep", help="Monte Carlo over production tolerances: yield against a spec and which tolerance hurts most",
        description="Draw units from the tolerances of a sweep file (TOML: the nominal hardware file, a "
                    "distribution per parameter, scenarios, samples, seed, the spec), simulate them in batches on a "
                    "Dask cluster (a local one by default), write each chunk of units as Parquet into the output "
                    "folder (a rerun resumes; a folder of another sweep is refused), and summarize: percentiles, "
                    "yield with its confidence interval, worst units, rank correlation (and Sobol indices) of each "
                    "metric with each tolerance; summary.json, report.md, report.html and a tornado chart.")
    sweep.add_argument("sweep", type=Path, help="the sweep file (TOML)")
    sweep.add_argument("--out", type=Path, metavar="DIR",
                       help="output folder for the chunks and the report (default: sweep-<file name>); written only "
                            "when it is new, empty or this sweep's own")
    sweep.add_argument("--workers", metavar="N", default=None,
                       help="worker processes of the local cluster, one thread each (default: the cores this process "
                            "may run on)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing Dask cluster instead (tcp://host:8786, or tls://host:8786 with the "
                            "--tls options); it is left running. It is trusted fully: seca sends it pickles and "
                            "unpickles its answers, so whoever controls it runs code as you (docs/sweep.md)")
    for option, what in (("--tls-ca-file", "the CA certificate that signed the scheduler's certificate"),
                         ("--tls-cert", "this client's certificate"), ("--tls-key", "this client's private key")):
        sweep.add_argument(option, type=Path, metavar="PEM", help=f"with --scheduler tls://...: {what} (PEM)")
    sweep.add_argument("--chunk-size", metavar="N", default=None,
                       help="units per task and per Parquet file (default: 200, or what the folder was started with)")
    sweep.add_argument("--sobol", metavar="N", default=None,
                       help="after the sweep, also run a Saltelli design of N base samples, a power of 2 (N x "
                            "(parameters + 2) units on the sweep's scenarios), and report Sobol indices S1 and ST "
                            "(SALib)")
    sweep.add_argument("--unit", metavar="INDEX", default=None,
                       help="with --export: write one unit's hardware file and scenario, and print the seca simulate "
                            "command that reruns it (no sweep is run)")
    sweep.add_argument("--export", type=Path, metavar="DIR", help="the folder --unit writes into")
    sweep.add_argument("--json", action="store_true", help="print summary.json on stdout instead of the summary")
    sweep.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    sweep.add_argument("--allow-implausible", action="store_true",
                       help="accept hardware values outside their plausible range (docs/hardware.md) with a warning")
