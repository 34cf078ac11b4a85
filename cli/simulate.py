"""`seca simulate free-space | engagement | tune`: the generated controller on the full-order plant."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from seca.errors import OptionError
from seca.files import paths
from seca.files.output import MARKER, check_output_folder, folder_manifest, write_folder
from seca.files.terminal import show
from seca.simulation import plots, tuning
from seca.simulation.experiments import engagement, engagement_without_adaptation, free_space
from seca.simulation.scenario import load_scenario


def _monitor_line(summary: dict) -> str:
    causes = ", ".join(f"{k} {v}" for k, v in summary["violations_by_cause"].items() if v)
    return (f"dV <= -K z^2 T_s in {100 * summary['bound_holds_fraction']:.2f} % of samples, within the stated slack "
            f"in {100 * summary['bound_holds_within_slack_fraction']:.2f} %; worst violation "
            f"{summary['worst_violation']:.3g} J at {summary['worst_time_s']:.3f} s ({summary['worst_cause']})"
            + (f"; violations: {causes}" if causes else ""))


def _objective(row: dict) -> str:
    """`` (torque objective)`` on a driveline's run; nothing for the paper's only run."""
    return f" ({show(row['objective'])} objective)" if "objective" in row else ""


def _driveline_line(metrics: dict) -> str:
    """The clutch engineer's numbers of a run with a driveline, one line."""
    def number(key: str, unit: str, digits: str = ".3g") -> str:
        value = metrics[key]
        return "-" if value is None else f"{value:{digits}} {unit}"

    lock = ("no lock-up within the run" if metrics["engagement_time_s"] is None else
            f"lock-up after {number('engagement_time_s', 's')}, slip rate there "
            f"{number('slip_rate_at_lockup_rad_s2', 'rad/s^2')}, jerk {number('lockup_jerk_rad_s3', 'rad/s^3')}")
    return (f"torque in slip {number('torque_error_rms_percent', '%', '.1f')} rms, "
            f"{number('torque_error_max_percent', '%', '.1f')} max, offset "
            f"{number('torque_offset_percent', '%', '+.1f')} of the request; {lock}; dissipated "
            f"{number('dissipated_energy_J', 'J', '.0f')}; mu_hat {number('mu_error_in_slip_percent', '%', '.2f')} "
            f"off the lining's mu at the end of slip ({metrics['mu_in_slip_end']:.4f})")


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


#: the manifest kind of a --plot folder
FIGURES_KIND = "simulate-figures"


def _check_plot_folder(args: argparse.Namespace) -> None:
    """``--plot DIR`` is an output folder: new, empty or seca's own, checked before anything is simulated."""
    if args.plot is not None:
        check_output_folder(args.plot, kind=FIGURES_KIND)


@contextlib.contextmanager
def _figures_into(folder: Path) -> Iterator[Path]:
    """A private staging folder the figures are drawn into; then written as ``folder`` by the output-folder rule
    (a manifest with every file's sha256; replaced only when new, empty or seca's own; atomically)."""
    with tempfile.TemporaryDirectory(prefix="seca-figures-") as staging:
        yield Path(staging)
        files = {path.name: path.read_bytes() for path in sorted(Path(staging).iterdir())}
    check_output_folder(folder, kind=FIGURES_KIND)  # again: another command may have written there meanwhile
    write_folder(folder, {**files, MARKER: folder_manifest(files, FIGURES_KIND)})


def _draw(args: argparse.Namespace, scenario: Path, document: dict, runs: object, folder: Path) -> list[Path]:
    """The figures of the experiment (the paper's Figs 6, 8, 9, and the Lyapunov function) into ``folder``."""
    if args.experiment == "free-space":
        figures = plots.free_space_figures(runs, folder, document["V_max"])
    else:
        trajectory = load_scenario(scenario)["trajectory"]
        modes = {"SLIP-READY": trajectory["approach_end"], "ENGAGE": trajectory["engage_start"]}
        figures = plots.engagement_figures(runs, {f"mu={r['mu_true']}": r["mu_true"] for r in document["runs"]},
                                           folder, document["V_max"], modes)
        middle = document["runs"][len(document["runs"]) // 2]["mu_true"]  # Fig. 7 at one true mu
        plain = engagement_without_adaptation(args.hardware, scenario, middle)
        figures += plots.without_adaptation_figure(plain, f"mu={middle}", folder, document["V_max"], modes)
    return figures + plots.lyapunov_figures(runs, folder)


def _run_tune(args: argparse.Namespace) -> int:
    if args.backend != "numpy":

        raise OptionError("--backend", "numpy for tune", "the tuned gains run in the generated NumPy controller "
                            "(its Params); run seca simulate free-space --backend c for the generated C")
    scenario = args.scenario or paths.REPO_ROOT / "examples" / "scenarios" / "free_space.toml"
    _check_plot_folder(args)
    document, runs = tuning.tune_command(args.hardware, scenario, args.gains, retune=args.retune)
    if args.plot is not None:
        with _figures_into(args.plot) as staging:
            figures = plots.free_space_figures(runs, staging, document["V_max"], "fig6_free_space_tuned")
        document["figures"] = [str(args.plot / f.name) for f in figures]
    if args.json:
        sys.stdout.write(json.dumps(document, indent=2) + "\n")
    else:
        _print_tuning(document)
    return 0


def run(args: argparse.Namespace) -> int:
    if args.experiment == "tune":
        return _run_tune(args)
    scenario = args.scenario or paths.REPO_ROOT / "examples" / "scenarios" / f"{args.experiment.replace('-', '_')}.toml"
    run = free_space if args.experiment == "free-space" else engagement
    _check_plot_folder(args)
    document, runs = run(args.hardware, scenario, args.backend, monitor=args.monitor)
    if args.plot is not None:
        with _figures_into(args.plot) as staging:
            figures = _draw(args, scenario, document, runs, staging)
        document["figures"] = [str(args.plot / f.name) for f in figures]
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
            print(f"  mu {row['mu_true']:.3f}{_objective(row)}: mu_hat {row['mu_hat_final']:.4f} "
                  f"({row['mu_error_percent']:.1f} %; "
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
            if row.get("safe_state"):
                print("    warning: the controller ended in its safe state (a monitor of the safety layer latched: "
                      "0 V, the clutch opens; the numbers above include it)")
            if "monitor" in row:
                print(f"    monitor: {_monitor_line(row['monitor'])}")
            parts = row["force_error_parts"]
            print(f"    force error against F_nd, of its rms: static offset {parts['static_offset_percent']:+.1f} %, "
                  f"varying part {parts['varying_rms_percent']:.1f} % (reference shaping "
                  f"{parts['reference_shaping_rms_percent']:.1f} %, tracking {parts['tracking_rms_percent']:.1f} %)")
            if "driveline" in row:
                print(f"    driveline: {_driveline_line(row['driveline'])}")
    return 0
