"""Figures of `seca simulate --plot DIR` (matplotlib, Agg backend), in the layout of the paper's Figs 6-9."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from seca.simulation.simulate import Run

LABELS = {"pd": "PD", "smc": "SMC", "asmc": "ASMC", "asmc_dob": "ASMC+DOB"}


def free_space_figures(runs: dict[str, Run], folder: Path) -> list[Path]:
    """Fig. 6: stroke tracking and error for the four controllers; speeds; voltage."""
    folder.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    first = next(iter(runs.values()))
    axes[0].plot(first.time, first.stroke_desired * 1e3, "k--", label="desired")
    for name, run in runs.items():
        axes[0].plot(run.time, run.stroke * 1e3, label=LABELS.get(name, name))
        axes[1].plot(run.time, run.stroke_error * 1e3, label=LABELS.get(name, name))
        axes[2].plot(run.time, run.voltage, label=LABELS.get(name, name))
    axes[0].set_ylabel("stroke x_p (mm)")
    axes[1].set_ylabel("stroke error (mm)")
    axes[2].set_ylabel("voltage u (V)")
    axes[2].set_xlabel("time (s)")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8, loc="best")
    figure.suptitle("Free-space position tracking (cf. Fig. 6, Table I)")
    figure.tight_layout()
    paths = [folder / "free_space_tracking.png"]
    figure.savefig(paths[0], dpi=110)
    plt.close(figure)
    figure, axis = plt.subplots(figsize=(8, 3.5))
    for name, run in runs.items():
        axis.plot(run.time, run.omega_m, label=LABELS.get(name, name))
    axis.set_xlabel("time (s)")
    axis.set_ylabel("motor speed (rad/s)")
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    paths.append(folder / "free_space_speed.png")
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)
    return paths


def engagement_figures(runs: dict[str, Run], mu_values: dict[str, float], folder: Path) -> list[Path]:
    """Figs 8-9: stroke, normal force, mu_hat, phi1_hat, phi2_hat, voltage for each true mu."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, run in runs.items():
        figure, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
        axes[0, 0].plot(run.time, run.stroke_desired * 1e3, "k--", label="desired, beta theta_md / N_g")
        axes[0, 0].plot(run.time, run.motor_stroke * 1e3, label="motor, beta theta_m / N_g")
        axes[0, 0].plot(run.time, run.stroke * 1e3, color="0.5", linewidth=0.8,
                        label="plate x_p (gear train wound up under load)")
        axes[0, 0].set_ylabel("motor position as stroke (mm)")
        axes[0, 1].plot(run.time, run.force_desired, "k--", label="desired F_nd")
        axes[0, 1].plot(run.time, run.normal_force, label="F_n")
        axes[0, 1].set_ylabel("normal force (N)")
        axes[1, 0].plot(run.time, run.mu_hat, label="mu_hat")
        axes[1, 0].axhline(mu_values[name], color="k", linestyle="--", label="true mu")
        axes[1, 0].set_ylabel("friction coefficient")
        axes[1, 1].plot(run.time, run.phi1_hat)
        axes[1, 1].set_ylabel("phi1_hat (N m)")
        axes[2, 0].plot(run.time, run.phi2_hat)
        axes[2, 0].set_ylabel("phi2_hat (N m s/rad)")
        axes[2, 1].plot(run.time, run.voltage)
        axes[2, 1].set_ylabel("voltage u (V)")
        for axis in axes.flat:
            axis.grid(True, alpha=0.3)
        for axis in axes[2]:
            axis.set_xlabel("time (s)")
        axes[0, 0].legend(fontsize=8)
        axes[0, 1].legend(fontsize=8)
        axes[1, 0].legend(fontsize=8)
        figure.suptitle(f"Engagement with ASMC-DOB, {name} (cf. Figs 8-9)")
        figure.tight_layout()
        path = folder / f"engagement_{name.replace('=', '_')}.png"
        figure.savefig(path, dpi=110)
        plt.close(figure)
        paths.append(path)
    return paths


def lyapunov_figures(runs: dict[str, Run], folder: Path) -> list[Path]:
    """V(t) of (34) along each monitored run, and the per-sample excess dV - T_s (-K z^2) of (37) (<= 0: the
    bound holds)."""
    folder.mkdir(parents=True, exist_ok=True)
    monitored = {name: run for name, run in runs.items() if run.lyapunov is not None}
    if not monitored:
        return []
    figure, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name, run in monitored.items():
        values, bounds = run.lyapunov
        sample_time = run.time[1] - run.time[0]
        axes[0].plot(run.time, values, label=LABELS.get(name, name))
        axes[1].plot(run.time[1:], values[1:] - values[:-1] - sample_time * bounds[1:], label=LABELS.get(name, name))
    axes[0].set_ylabel("V (J)")
    axes[1].set_ylabel("dV - T_s (-K z^2) (J)")
    axes[1].axhline(0.0, color="k", linewidth=0.8)
    axes[1].set_xlabel("time (s)")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8)
    figure.suptitle("Lyapunov monitor: V (34) and the bound of (37) per sample")
    figure.tight_layout()
    path = folder / "lyapunov.png"
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return [path]
