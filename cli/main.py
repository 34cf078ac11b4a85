"""The `seca` command line: `seca generate`, `seca audit`, `seca validate`, `seca simulate`, `seca sweep`,
`seca identify`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from seca.files import paths
from seca.files.terminal import show


class _VersionAction(argparse.Action):
    """``--version``: computed only when asked (it runs git), printed, exit 0."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the versions of seca and of SymPy, CasADi, jinja2, and the git commit of a "
                              "checkout, then exit")

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: str | None = None) -> None:
        from seca.files.version import version_text

        print(version_text(paths.REPO_ROOT))
        parser.exit()


def _parser() -> argparse.ArgumentParser:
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
                       help="write a readable report: Markdown with LaTeX math (.md) or HTML with MathML (.html)")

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
                       help="run on an existing Dask cluster instead (tcp://host:8786); it is left running")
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


def _print_checks(report: object) -> None:
    """One line per check: the verdict, the rule and the value in the unit the rule is stated in."""
    warnings = report.warnings  # type: ignore[attr-defined]
    for check in report.checks:  # type: ignore[attr-defined]
        mark = "ok  " if check.passed else ("warn" if check in warnings else "FAIL")
        unit = "" if check.unit == "1" else f" {check.unit}"
        print(f"  {mark} {check.name:<28} {check.rule}  (value {check.value:.6g}{unit})")
    for check in warnings:
        print(f"seca: warning: {check.key}: {check.detail} (rule: {check.rule}; accepted by --allow-implausible)",
              file=sys.stderr)


def _run_generate(args: argparse.Namespace) -> int:
    from seca.pipeline.generate import generate

    generation = generate(args.hardware, args.out, args.precision, unaudited=args.unaudited, force=args.force)
    print(f"seca generate: {show(args.hardware.name)} -> {show(args.out)} ({args.precision})")
    _print_checks(generation.report)
    for path in sorted(generation.files):
        print(f"  wrote {show(args.out / path)}")
    return 0


def _run_audit(args: argparse.Namespace) -> int:
    from seca.audit import audit_file, dumps

    result = audit_file(args.hardware)
    if args.report is not None:
        from seca.codegen.report import render_report
        from seca.files.output import write_file_atomically

        write_file_atomically(args.report, render_report(result, args.report).encode("utf-8"))
    if args.json:
        sys.stdout.write(dumps(result))
    else:
        failed = result.failures
        print(f"seca audit: {show(args.hardware.name)}: {len(result.obligations) - len(failed)} of "
              f"{len(result.obligations)} obligations pass" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
        for obligation, verdict in result.obligations:
            print(f"  {'ok  ' if verdict.passed else 'FAIL'} {obligation.id:<28} {obligation.status:<10} "
                  f"{obligation.equations}: {obligation.route_a} vs {obligation.route_b}")
        from seca.audit.runner import not_proved

        for part, evidence in not_proved():
            print(f"  not proved: {part} ({evidence})")
        differs = sum(1 for row in result.comparisons if row["verdict"] == "differs")
        kinds = {k: sum(1 for row in result.comparisons if row.get("category") == k)
                 for k in ("extraction damage", "notation", "not compared")}
        print(f"  print vs derivation: {differs} of {len(result.comparisons)} equations differ (misprints); "
              + ", ".join(f"{n} {k}" for k, n in kinds.items()))
        if args.report is not None:
            print(f"  report: {show(args.report)}")
    if not result.passed:
        print(f"seca audit: error: obligations failed: {', '.join(result.failures)}", file=sys.stderr)
        return 1
    return 0


def _monitor_line(summary: dict) -> str:
    causes = ", ".join(f"{k} {v}" for k, v in summary["violations_by_cause"].items() if v)
    return (f"dV <= -K z^2 T_s in {100 * summary['bound_holds_fraction']:.2f} % of samples, within the stated slack "
            f"in {100 * summary['bound_holds_within_slack_fraction']:.2f} %; worst violation "
            f"{summary['worst_violation']:.3g} J at {summary['worst_time_s']:.3f} s ({summary['worst_cause']})"
            + (f"; violations: {causes}" if causes else ""))


def _print_tuning(document: dict) -> None:
    procedure = document["procedure"]
    print(f"seca simulate tune: {show(Path(document['hardware']).name)}, gains in {show(document['gains_file'])}")
    print(f"  bound: fastest nominal pole <= {procedure['bandwidth_bound_rad_s']:.0f} rad/s, peak |u| <= "
          f"{procedure['voltage_budget_V']:.2f} V; {procedure['evaluations_per_gain']} evaluations per gain")
    for label, key in (("tuned", "evaluation_tuned"), ("default gains", "evaluation_default")):
        evaluation = document[key]
        print(f"  {label}: stroke rms (mm), the scenario and {evaluation['draws']} mismatch draws (mean [min, max])")
        for name, row in evaluation["spread"].items():
            nominal = evaluation["nominal"][name]
            print(f"    {name:<9} {nominal['rms_mm']:.4f}  {row['rms_mm_mean']:.4f} [{row['rms_mm_min']:.4f}, "
                  f"{row['rms_mm_max']:.4f}]  peak {row['peak_voltage_max']:.2f} V")
        for ordering, count in evaluation["orderings_rms"].items():
            print(f"    ordering {ordering}: {count} of {evaluation['draws'] + 1}")
    for name, row in document["tuned"].items():
        if not row.get("within_bounds", True):
            print(f"  warning: no gains of {name} met the bandwidth and voltage bounds; its defaults are reported")


def _run_tune(args: argparse.Namespace) -> int:
    import json

    from seca.simulation import tuning

    if args.backend != "numpy":
        from seca.errors import HardwareError

        raise HardwareError("--backend", "numpy for tune", "the tuned gains run in the generated NumPy controller "
                            "(its Params); run seca simulate free-space --backend c for the generated C")
    scenario = args.scenario or paths.REPO_ROOT / "examples" / "scenarios" / "free_space.toml"
    document, runs = tuning.tune_command(args.hardware, scenario, args.gains, retune=args.retune)
    if args.plot is not None:
        from seca.simulation import plots

        document["figures"] = [str(f) for f in plots.free_space_figures(runs, args.plot, document["V_max"],
                                                                        "fig6_free_space_tuned")]
    if args.json:
        sys.stdout.write(json.dumps(document, indent=2) + "\n")
    else:
        _print_tuning(document)
    return 0


def _run_simulate(args: argparse.Namespace) -> int:
    import json

    from seca.simulation import simulate

    if args.experiment == "tune":
        return _run_tune(args)
    scenario = args.scenario or paths.REPO_ROOT / "examples" / "scenarios" / f"{args.experiment.replace('-', '_')}.toml"
    run = simulate.free_space if args.experiment == "free-space" else simulate.engagement
    document, runs = run(args.hardware, scenario, args.backend, monitor=args.monitor)
    if args.plot is not None:
        from seca.simulation import plots

        if args.experiment == "free-space":
            figures = plots.free_space_figures(runs, args.plot, document["V_max"])
        else:
            trajectory = simulate.load_scenario(scenario)["trajectory"]
            modes = {"SLIP-READY": trajectory["approach_end"], "ENGAGE": trajectory["engage_start"]}
            figures = plots.engagement_figures(runs, {f"mu={r['mu_true']}": r["mu_true"] for r in document["runs"]},
                                               args.plot, document["V_max"], modes)
            middle = document["runs"][len(document["runs"]) // 2]["mu_true"]  # Fig. 7 at one true mu
            plain = simulate.engagement_without_adaptation(args.hardware, scenario, middle)
            figures += plots.without_adaptation_figure(plain, f"mu={middle}", args.plot, document["V_max"], modes)
        figures += plots.lyapunov_figures(runs, args.plot)
        document["figures"] = [str(f) for f in figures]
    if args.json:
        sys.stdout.write(json.dumps(document, indent=2) + "\n")
    elif args.experiment == "free-space":
        print(f"seca simulate free-space: {show(args.hardware.name)}, backend {args.backend}")
        for name, row in document["controllers"].items():
            settle = "-" if row["settling_s"] is None else f"{row['settling_s']:.3f} s"
            print(f"  {name:<9} rms {row['rms_mm']:.4f} mm  max {row['max_mm']:.4f} mm  settling {settle}  "
                  f"peak {row['peak_voltage']:.2f} V  (encoder side: rms {row['motor_rms_mm']:.4f} mm, "
                  f"max {row['motor_max_mm']:.4f} mm)")
        print(f"  stroke error ordering (rms): {document['ordering_rms']}; (max): {document['ordering_max']}")
        for name, summary in document.get("monitor", {}).items():
            print(f"  monitor {name:<9} {_monitor_line(summary)}")
    else:
        print(f"seca simulate engagement: {show(args.hardware.name)}, backend {args.backend}")
        for row in document["runs"]:
            print(f"  mu {row['mu_true']:.3f}: mu_hat {row['mu_hat_final']:.4f} ({row['mu_error_percent']:.1f} %; "
                  f"{row['mu_hat_error_vs_final_percent']:.1f} % off the true {row['mu_true_final']:.4f} at the end), "
                  f"force rms error {row['requested_force_rms_error_N']:.0f} N "
                  f"({row['requested_force_rms_error_percent']:.1f} %) against the requested F_nd, clutch torque "
                  f"{row['clutch_torque_rms_error_Nm']:.1f} N m ({row['clutch_torque_rms_error_percent']:.1f} %), "
                  f"{row['normal_force_rms_error_N']:.0f} N against the filtered reference")
            if not row["mu_identifiable"]:
                print(f"    warning: the motor moves slower than the friction band omega_eps (two encoder counts "
                      f"per sample) in {100 * row['friction_band_fraction']:.0f} % of the late ENGAGE samples: "
                      f"stick-slip friction is taken for r and mu_hat is not identifiable here (a finer encoder "
                      f"widens what is; docs/simulation.md)")
            if "monitor" in row:
                print(f"    monitor: {_monitor_line(row['monitor'])}")
    return 0


def _count(option: str, text: str | None, lowest: int = 1, highest: int | None = None) -> int | None:
    """An integer option given as text: None when absent, one-line refusal (exit 2) when not an integer in
    [lowest, highest]."""
    if text is None:
        return None
    from seca.errors import HardwareError

    try:
        value = int(text, 10)
    except ValueError:
        value = None
    if value is None or value < lowest or (highest is not None and value > highest):
        rule = f"an integer >= {lowest}" if highest is None else f"an integer from {lowest} to {highest}"
        raise HardwareError(option, rule, f"got {show(text)[:40]!r}")
    return value


#: the most worker processes --workers starts on this machine (each one a Python process with NumPy and CasADi)
MAX_WORKERS = 64


def _sweep_options(args: argparse.Namespace) -> dict[str, int | None]:
    from seca.errors import HardwareError
    from seca.simulation.sweep import MAX_CHUNK_SIZE, check_scheduler
    from seca.simulation.sweep_file import sobol_base_samples

    options = {"workers": _count("--workers", args.workers, 1, MAX_WORKERS),
               "chunk_size": _count("--chunk-size", args.chunk_size, 1, MAX_CHUNK_SIZE),
               "sobol": _count("--sobol", args.sobol, 2), "unit": _count("--unit", args.unit, 0)}
    if options["sobol"] is not None:
        sobol_base_samples("--sobol", options["sobol"])  # a power of 2 (the Sobol sequence's balance), bounded
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
        if options["workers"] is not None:
            raise HardwareError("--workers", "not with --scheduler", "the existing cluster has its own workers")
    if (options["unit"] is None) != (args.export is None):
        raise HardwareError("--unit" if options["unit"] is None else "--export", "--unit and --export go together",
                            "give both to export one unit")
    return options


def _interrupted(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _run_sweep(args: argparse.Namespace) -> int:
    import os
    import signal

    options = _sweep_options(args)  # before anything is read or started
    from seca.simulation import sweep
    from seca.simulation.sweep_file import load_sweep

    spec = load_sweep(args.sweep)
    if options["unit"] is not None:
        return _export_unit(args, spec, options["unit"])
    out = args.out if args.out is not None else Path(f"sweep-{args.sweep.stem}")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    workers = options["workers"] or cores or 1
    previous = signal.signal(signal.SIGTERM, _interrupted)  # a kill stops the cluster as Ctrl-C does
    try:
        run = sweep.run_sweep(args.sweep, spec, out, workers=workers, scheduler=args.scheduler,
                              chunk_size=options["chunk_size"], quiet=args.quiet or args.json)
    except KeyboardInterrupt:
        print(f"seca sweep: interrupted; the chunks written are kept in {show(out)}: the same command resumes",
              file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    sobol = options["sobol"] if options["sobol"] is not None else spec.sobol  # the flag overrides [sensitivity]
    document = _sweep_document(args, spec, run, sobol, workers)
    if args.json:
        from seca.simulation.sweep_summary import dumps

        sys.stdout.write(dumps(document))
        return 0
    from seca.simulation.sweep_summary import terminal_lines

    where = args.scheduler or f"{workers} local worker{'s' if workers != 1 else ''}"
    print(f"seca sweep: {show(args.sweep.name)}: {document['units']} units (chunks: {len(run.computed)} computed, "
          f"{len(run.reused)} resumed) in {run.seconds:.1f} s on {show(where)} -> {show(out)}")
    for line in terminal_lines(document):
        print(line)
    print(f"  report: {show(out / 'report.html')}, {show(out / 'report.md')}, {show(out / 'summary.json')}")
    return 0


def _sweep_document(args: argparse.Namespace, spec: object, run: object, sobol: int | None, workers: int) -> dict:
    """The summary of the sweep's table (and of a Saltelli design with --sobol), written as the report."""
    from seca.simulation import sweep, sweep_report, sweep_summary
    from seca.simulation.sweep_file import SPEC_ITEMS

    limits = {SPEC_ITEMS[item][1]: limit for item, limit in spec.spec.items()}  # type: ignore[attr-defined]
    document = sweep_summary.summarize(run.table, spec.parameter_names(), str(args.sweep),  # type: ignore[attr-defined]
                                       limits)
    document["mode"] = spec.mode  # type: ignore[attr-defined]
    if sobol is not None:
        from seca.simulation.sweep_sobol import sobol_analysis

        with sweep.dask_client(workers, args.scheduler) as client:
            chunk = run.folder.identity.chunking.chunk_size  # type: ignore[attr-defined]
            document["sobol"] = sobol_analysis(spec, sobol, client, chunk)
    sweep_report.write_report(run.folder, document)  # type: ignore[attr-defined]
    return document


def _export_unit(args: argparse.Namespace, spec: object, unit: int) -> int:
    from seca.simulation.sweep import export_unit

    commands = export_unit(spec, unit, args.export)
    print(f"seca sweep: unit {unit} of {show(args.sweep.name)}: its hardware file and scenario in {show(args.export)}")
    for command in commands:
        print(f"  rerun: {show(command)}")
    return 0


def _run_validate(args: argparse.Namespace) -> int:
    from seca.audit.rules import validate
    from seca.derivation.defaults import load_hardware

    report = validate(load_hardware(args.hardware), args.precision)
    print(f"seca validate: {show(args.hardware)}")
    _print_checks(report)
    report.raise_for_failures()
    return 0


def _run_identify_plan(args: argparse.Namespace) -> int:
    from seca.identification.experiments import plan_from_hardware, write_plan

    plan = plan_from_hardware(args.hardware)
    files = write_plan(plan, args.out, force=args.force)
    model = plan.model
    print(f"seca identify plan: {show(args.hardware.name)} -> {show(args.out)}: {len(plan.experiments)} experiments "
          f"at T_s = {model.T_s:g} s, sized for the draft 30 % off either way")
    for e in plan.experiments:
        limits = e.limits
        force = "" if limits.force_n is None else f", |F_n| <= {limits.force_n:.0f} N if measured"
        print(f"  {e.name:<11} {e.duration:6.2f} s  {e.purpose}")
        print(f"  {'':<11} informs {', '.join(e.informs)}; limits |u| <= {limits.voltage_v:.3g} V, counts in "
              f"[{limits.counts_min}, {limits.counts_max}] from the start at "
              f"{e.conditions['start_counts_from_open_stop']} counts from the open stop{force}")
    from seca.identification.experiments import identifiability

    for line in identifiability(model):
        print(f"  note: {line}")
    for name in sorted(files):
        print(f"  wrote {show(args.out / name)}")
    return 0


def _run_identify_rig(args: argparse.Namespace) -> int:
    from seca.identification.rig import RigNoise, run_rig

    noise = RigNoise(log_current=not args.no_current, log_force=not args.no_force_sensor)
    runs = run_rig(args.plan, args.hardware, args.out, seed=args.seed, noise=noise, log_format=args.format,
                   force=args.force)
    print(f"seca identify rig: {show(args.hardware.name)}, plan {show(args.plan)} -> {show(args.out)} "
          f"(seed {args.seed})")
    for name, run in runs.items():
        counts = run.columns["encoder_counts"]
        status = "ran to the end" if run.aborted_at is None else \
            f"ABORTED at sample {run.aborted_at} ({run.reason}; 0 V, log ends there)"
        print(f"  {name:<11} {len(counts)} samples, counts {counts.min()}..{counts.max()}: {status}")
    return 0


def _run_identify_fit(args: argparse.Namespace) -> int:
    from seca.identification.fit import run_fit

    for line in run_fit(args.hardware, args.logs, args.out, args.report, args.bootstrap, args.seed, args.substeps,
                        args.force, args.draft_changed, args.accept_misfit):
        print(line, file=sys.stderr if line.startswith("warning:") else sys.stdout)
    return 0


def _run_identify_check(args: argparse.Namespace) -> int:
    from seca.identification.logs import read_logs

    logs = read_logs(args.logs)
    print(f"seca identify check: {show(args.logs)}: {len(logs)} logs")
    for name, log in logs.items():
        channels = ", ".join(c for c, v in (("current_a", log.current), ("force_n", log.force)) if v is not None)
        status = "ABORTED by the firmware" if log.aborted else "complete"
        print(f"  {name:<11} {len(log.time)} of {log.entry['samples']} samples, counts {log.counts.min()}.."
              f"{log.counts.max()}, {channels or 'no optional channels'}: {status}")
    return 0


def _run_identify(args: argparse.Namespace) -> int:
    runners = {"plan": _run_identify_plan, "rig": _run_identify_rig, "fit": _run_identify_fit,
               "check": _run_identify_check}
    return runners[args.identify_command](args)


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from seca.audit import AuditFailedError
    from seca.errors import HardwareError
    from seca.files.output import OutputError
    from seca.hardware.fields import implausible_allowed

    runners = {"generate": _run_generate, "validate": _run_validate, "audit": _run_audit,
               "simulate": _run_simulate, "sweep": _run_sweep, "identify": _run_identify}
    try:
        with implausible_allowed(args.allow_implausible):
            return runners[args.command](args)
    except (HardwareError, OutputError, AuditFailedError) as exc:
        message = show(" ".join(str(exc).split()))  # one printable line, whatever the input held
        print(f"seca {args.command}: error: {message}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file seca writes or reads outside the checked paths: one line, never a traceback
        where = show(exc.filename) if exc.filename else "output"
        print(f"seca {args.command}: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line and the shell's status for SIGINT; outputs are written atomically
        print(f"seca {args.command}: interrupted", file=sys.stderr)
        return 130
    except SystemError as exc:  # Ctrl-C inside CasADi's C code surfaces as a SystemError caused by the interrupt
        if not isinstance(exc.__cause__ or exc.__context__, KeyboardInterrupt):
            raise
        print(f"seca {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
