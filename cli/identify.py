"""`seca identify plan | rig | fit | check`: the rig experiments, the virtual rig, the fit and the log check."""

from __future__ import annotations

import argparse
import sys

from seca.files.terminal import show
from seca.identification.design import identifiability, plan_from_hardware
from seca.identification.fit import run_fit
from seca.identification.logs import read_logs
from seca.identification.plan_file import write_plan
from seca.identification.rig import RigNoise, run_rig


def _run_identify_plan(args: argparse.Namespace) -> int:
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

    for line in identifiability(model):
        print(f"  note: {line}")
    for name in sorted(files):
        print(f"  wrote {show(args.out / name)}")
    return 0


def _run_identify_rig(args: argparse.Namespace) -> int:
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
    for line in run_fit(args.hardware, args.logs, args.out, args.report, args.bootstrap, args.seed, args.substeps,
                        args.force, args.draft_changed, args.accept_misfit):
        print(line, file=sys.stderr if line.startswith("warning:") else sys.stdout)
    return 0


def _run_identify_check(args: argparse.Namespace) -> int:
    logs = read_logs(args.logs)
    print(f"seca identify check: {show(args.logs)}: {len(logs)} logs")
    for name, log in logs.items():
        channels = ", ".join(c for c, v in (("current_a", log.current), ("force_n", log.force)) if v is not None)
        status = "ABORTED by the firmware" if log.aborted else "complete"
        print(f"  {name:<11} {len(log.time)} of {log.entry['samples']} samples, counts {log.counts.min()}.."
              f"{log.counts.max()}, {channels or 'no optional channels'}: {status}")
    return 0


def run(args: argparse.Namespace) -> int:
    runners = {"plan": _run_identify_plan, "rig": _run_identify_rig, "fit": _run_identify_fit,
               "check": _run_identify_check}
    return runners[args.identify_command](args)
