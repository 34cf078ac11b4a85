"""Figures of `seca simulate --plot DIR` (matplotlib, Agg backend), in the layout of the paper's Figs 6, 8, 9.

Every figure is written three times, as PNG (for a quick look), SVG and PDF (vector, for a report), with the same
base name. Symbols are matplotlib mathtext (theta_m as $\\theta_m$, mu_hat as $\\hat\\mu$); the voltage panels draw
the saturation +-V_max; the engagement figures mark the mode changes (SLIP-READY, ENGAGE); each figure has one
legend. Output is deterministic: no timestamps in the SVG and PDF metadata, a fixed SVG hash salt.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from seca.simulation.loop import Run

LABELS = {"pd": "PD", "pd_ff": "PD+FF (Python)", "smc": "SMC", "asmc": "ASMC", "asmc_dob": "ASMC+DOB"}
FORMATS = ("png", "svg", "pdf")
#: the same colour for a controller in every figure
COLOURS = {"pd": "tab:red", "pd_ff": "tab:purple", "smc": "tab:orange", "asmc": "tab:green", "asmc_dob": "tab:blue"}
_METADATA = {"svg": {"Date": None}, "pdf": {"CreationDate": None, "ModDate": None}, "png": {}}
STYLE = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8, "lines.linewidth": 1.1,
         "svg.hashsalt": "seca", "svg.fonttype": "path", "pdf.fonttype": 42}


def save(figure: Figure, folder: Path, name: str) -> list[Path]:
    """Write ``figure`` as ``name``.png, .svg and .pdf into ``folder``; close it; the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for extension in FORMATS:
        path = folder / f"{name}.{extension}"
        figure.savefig(path, dpi=150, metadata=_METADATA[extension])
        paths.append(path)
    plt.close(figure)
    return paths


def _voltage_limits(axis: Axes, v_max: float | None) -> None:
    if v_max:
        for sign in (1.0, -1.0):
            axis.axhline(sign * v_max, color="0.3", linestyle=":", linewidth=0.9,
                         label=r"$\pm V_{\max}$" if sign > 0 else None)


def _mark_modes(axes: Sequence[Axes], modes: dict[str, float] | None) -> None:
    """A vertical line at each mode change on every axis, named on the first."""
    for order, (name, time) in enumerate((modes or {}).items()):
        for index, axis in enumerate(axes):
            axis.axvline(time, color="0.45", linestyle="-.", linewidth=0.8)
            if index == 0:  # above the frame, clear of the curves; staggered when close in time
                axis.annotate(name, (time, 1.0), xycoords=("data", "axes fraction"), xytext=(0, 2 + 8 * (order % 2)),
                              textcoords="offset points", fontsize=7, color="0.3", ha="center", va="bottom")


def _finish(figure: Figure, axes: Sequence[Axes], title: str, columns: int) -> None:
    """One legend for the figure (every labelled line of every axis, once), grids, the title."""
    handles, labels = [], []
    for axis in axes:
        axis.grid(True, alpha=0.3)
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    figure.suptitle(title)
    figure.legend(handles, labels, loc="lower center", ncol=columns, frameon=False)
    figure.tight_layout(rect=(0.0, 0.03 + 0.02 * ((len(labels) - 1) // columns), 1.0, 1.0))


def free_space_figures(runs: dict[str, Run], folder: Path, v_max: float | None = None,
                       name: str = "fig6_free_space") -> list[Path]:
    """Fig. 6: (a) stroke tracking, (b) stroke error x_p,d - x_p (Table I's quantity), (c) voltage with +-V_max,
    (d) motor speed, for every free-space controller."""
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(4, 1, figsize=(7.0, 8.5), sharex=True)
        first = next(iter(runs.values()))
        axes[0].plot(first.time, first.stroke_desired * 1e3, "k--", label=r"desired $x_{p,d}$")
        for variant, run in runs.items():
            style = {"color": COLOURS.get(variant), "label": LABELS.get(variant, variant)}
            axes[0].plot(run.time, run.stroke * 1e3, **style)
            axes[1].plot(run.time, run.stroke_error * 1e3, **{**style, "label": None})
            axes[2].plot(run.time, run.voltage, **{**style, "label": None})
            axes[3].plot(run.time, run.omega_m, **{**style, "label": None})
        _voltage_limits(axes[2], v_max)
        axes[0].set_ylabel(r"(a) stroke $x_p$ (mm)")
        axes[1].set_ylabel(r"(b) error $x_{p,d} - x_p$ (mm)")
        axes[2].set_ylabel(r"(c) voltage $u$ (V)")
        axes[3].set_ylabel(r"(d) speed $\omega_m$ (rad/s)")
        axes[3].set_xlabel(r"time $t$ (s)")
        _finish(figure, axes, "Free-space position tracking (cf. the paper's Fig. 6 and Table I)", 4)
        return save(figure, folder, name)


def engagement_figures(runs: dict[str, Run], mu_values: dict[str, float], folder: Path,
                       v_max: float | None = None, modes: dict[str, float] | None = None) -> list[Path]:
    """For each true mu: Fig. 8 (position, force, zooms at slip-ready and at contact, voltage, speed) and Fig. 9
    (mu_hat, phi1_hat, phi2_hat) of the ASMC-DOB engagement, mode changes marked."""
    paths = []
    for key, run in runs.items():
        suffix = key.replace("=", "_").replace(".", "p")
        paths += _engagement_figure(run, folder, f"fig8_engagement_{suffix}", key, v_max, modes)
        paths += _adaptation_figure(run, mu_values[key], folder, f"fig9_adaptation_{suffix}", key, modes)
        if run.driveline is not None:
            paths += _shaft_figure(run, folder, f"fig8b_shafts_{suffix}", key, modes)
    return paths


def _shaft_figure(run: Run, folder: Path, name: str, key: str, modes: dict[str, float] | None) -> list[Path]:
    """The shafts of a run with a ``[driveline]`` in the layout of the paper's Fig. 8(b): input, clutch-output and
    output speeds (slip between the first two, lock-up where they meet), the pack's torque against the requested
    one, the output side's acceleration (the lock-up jerk is its slope)."""
    shafts = run.driveline
    assert shafts is not None
    with plt.rc_context(STYLE):
        figure, (speeds, torque, acceleration) = plt.subplots(3, 1, figsize=(7.0, 7.5), sharex=True)
        speeds.plot(run.time, shafts["omega_in"], color="tab:red", label=r"input $\omega_{in}$")
        speeds.plot(run.time, shafts["omega_c"], color="tab:blue", label=r"clutch output $\omega_c$")
        speeds.plot(run.time, shafts["omega_out"], color="0.4", linewidth=0.8, label=r"output $\omega_{out}$")
        speeds.set_ylabel("speed (rad/s)")
        torque.plot(run.time, shafts["clutch_torque"], color="tab:blue", label=r"pack torque $T_c$")
        torque.set_ylabel("torque (N m)")
        acceleration.plot(run.time, shafts["output_acceleration"], color="0.3",
                          label=r"output $\dot\omega_{out}$")
        acceleration.set_ylabel(r"acceleration (rad/s$^2$)")
        acceleration.set_xlabel("time (s)")
        _mark_modes((speeds, torque, acceleration), modes)
        for axis in (speeds, torque, acceleration):
            axis.legend(loc="best")
        speeds.set_title(f"Shaft speeds, true {_mu_text(key)} (cf. Fig. 8(b))")
        figure.tight_layout()
    return save(figure, folder, name)


def _position_lines(axis: Axes, run: Run, window: slice | None = None) -> None:
    part = window or slice(None)
    t = run.time[part]
    axis.plot(t, run.stroke_desired[part] * 1e3, "k--", label=r"desired $\beta\theta_{md}/N_g$")
    axis.plot(t, run.motor_stroke[part] * 1e3, color="tab:blue", label=r"motor $\beta\theta_m/N_g$")
    axis.plot(t, run.stroke[part] * 1e3, color="0.55", linewidth=0.8, label=r"plate $x_p$ (gear train wound up)")


def _window(run: Run, start: float, stop: float) -> slice:
    inside = (run.time >= start) & (run.time <= stop)
    indices = inside.nonzero()[0]
    return slice(int(indices[0]), int(indices[-1]) + 1) if len(indices) else slice(None)


def without_adaptation_figure(run: Run, key: str, folder: Path, v_max: float | None = None,
                              modes: dict[str, float] | None = None) -> list[Path]:
    """Fig. 7: the engagement without adaptation (SMC, r_hat = r(mu_0)), in Fig. 8's layout."""
    suffix = key.replace("=", "_").replace(".", "p")
    title = f"Engagement without adaptation (SMC, $\\hat\\mu$ held at $\\mu_0$), true {_mu_text(key)} (cf. Fig. 7)"
    return _engagement_figure(run, folder, f"fig7_without_adaptation_{suffix}", key, v_max, modes, title)


def _engagement_figure(run: Run, folder: Path, name: str, key: str, v_max: float | None,
                       modes: dict[str, float] | None, title: str | None = None) -> list[Path]:
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(3, 2, figsize=(9.0, 8.0))
        (position, force), (slip, contact), (voltage, speed) = axes
        _position_lines(position, run)
        force.plot(run.time, run.force_desired, color="darkred", linestyle="--", label=r"desired $F_{nd}$")
        force.plot(run.time, run.normal_force, color="tab:red", label=r"normal force $F_n$")
        times = dict(modes or {})
        slip_start, engage = times.get("SLIP-READY", run.time[0]), times.get("ENGAGE", run.time[-1])
        _position_lines(slip, run, _window(run, slip_start, engage))
        _position_lines(contact, run, _window(run, engage - 0.1, engage + 0.6))
        voltage.plot(run.time, run.voltage, color="tab:blue")
        _voltage_limits(voltage, v_max)
        speed.plot(run.time, run.omega_m, color="tab:blue")
        position.set_ylabel("(a) position as stroke (mm)")
        force.set_ylabel("(b) normal force (N)")
        slip.set_ylabel("(c) slip-ready, zoom (mm)")
        contact.set_ylabel("(d) contact, zoom (mm)")
        voltage.set_ylabel(r"(e) voltage $u$ (V)")
        speed.set_ylabel(r"(f) motor speed $\omega_m$ (rad/s)")
        for axis in axes[-1]:
            axis.set_xlabel(r"time $t$ (s)")
        _mark_modes([position, force, voltage, speed], modes)
        _mark_modes([contact], {k: v for k, v in times.items() if k == "ENGAGE"})
        _finish(figure, list(axes.flat),
                title or f"Engagement with ASMC-DOB, true {_mu_text(key)} (cf. the paper's Fig. 8)", 3)
        return save(figure, folder, name)


def _mu_text(key: str) -> str:
    return key.replace("mu=", r"$\mu$ = ")


def _adaptation_figure(run: Run, mu: float, folder: Path, name: str, key: str,
                       modes: dict[str, float] | None) -> list[Path]:
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(3, 1, figsize=(7.0, 7.0), sharex=True)
        axes[0].plot(run.time, run.mu_hat, color="tab:blue", label=r"estimate $\hat\mu$")
        axes[0].axhline(mu, color="k", linestyle="--", label=r"true $\mu$")
        axes[1].plot(run.time, run.phi1_hat, color="tab:blue")
        axes[2].plot(run.time, run.phi2_hat, color="tab:blue")
        axes[0].set_ylabel(r"(a) $\hat\mu$ (-)")
        axes[1].set_ylabel(r"(b) $\hat\phi_1$ (N m)")
        axes[2].set_ylabel(r"(c) $\hat\phi_2$ (N m s/rad)")
        axes[2].set_xlabel(r"time $t$ (s)")
        _mark_modes(axes, modes)
        _finish(figure, axes, f"Adaptation of ASMC-DOB, true {_mu_text(key)} (cf. the paper's Fig. 9)", 2)
        return save(figure, folder, name)


def lyapunov_figures(runs: dict[str, Run], folder: Path) -> list[Path]:
    """V(t) of (34) along each monitored run, and the per-sample excess dV - T_s (-K z^2) of (37) (<= 0: the
    bound holds)."""
    monitored = {name: run for name, run in runs.items() if run.lyapunov is not None}
    if not monitored:
        return []
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(2, 1, figsize=(7.0, 5.5), sharex=True)
        for name, run in monitored.items():
            values, bounds = run.lyapunov
            sample_time = run.time[1] - run.time[0]
            style = {"color": COLOURS.get(name), "label": LABELS.get(name, _mu_text(name))}
            axes[0].plot(run.time, values, **style)
            axes[1].plot(run.time[1:], values[1:] - values[:-1] - sample_time * bounds[1:], **{**style, "label": None})
        axes[0].set_ylabel(r"$V$ (J)")
        axes[1].set_ylabel(r"$\Delta V + T_s K z^2$ (J)")
        axes[1].axhline(0.0, color="k", linewidth=0.8)
        axes[1].set_xlabel(r"time $t$ (s)")
        _finish(figure, axes, "Lyapunov monitor: V (34) and the bound of (37) per sample", 4)
        return save(figure, folder, "lyapunov")
