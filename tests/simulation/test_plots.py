"""The report figures (seca.simulation.plots) on synthetic runs: formats, one legend, +-V_max, mode marks,
mathtext symbols, deterministic vector files. No simulation: the runs are made here."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seca.simulation import plots
from seca.simulation.loop import Run

V_MAX = 12.0
MODES = {"SLIP-READY": 0.3, "ENGAGE": 0.6}


def _run(offset: float = 0.0) -> Run:
    t = np.arange(1000) * 1e-3
    wave = np.sin(2 * np.pi * 2 * t)
    return Run(t, wave + offset, wave, 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t), 1e-3 * (wave + offset), 1e-3 * wave,
               6 * wave, 0.3 + 0.01 * t, 0.03 + 0 * t, 0.004 + 0 * t, 1000 * np.maximum(t - 0.6, 0),
               800 * (t > 0.6), stroke_per_motor_angle=1e-3)


@pytest.fixture
def figures(monkeypatch) -> list:
    """Every figure plots.save writes, kept open for inspection (and still written)."""
    kept = []

    def spy(figure, folder, name):
        kept.append(figure)
        folder.mkdir(parents=True, exist_ok=True)
        figure.canvas.draw()
        for extension in plots.FORMATS:
            figure.savefig(folder / f"{name}.{extension}", dpi=60, metadata=plots._METADATA[extension])
        return [folder / f"{name}.{extension}" for extension in plots.FORMATS]

    monkeypatch.setattr(plots, "save", spy)
    return kept


def _lines_at(axis, value: float, horizontal: bool) -> bool:
    for line in axis.get_lines():
        data = line.get_ydata() if horizontal else line.get_xdata()
        if len(data) == 2 and np.allclose(np.asarray(data, dtype=float), value):
            return True
    return False


def test_free_space_figure_has_vector_files_one_legend_and_vmax(tmp_path: Path) -> None:
    runs = {"pd": _run(0.1), "asmc_dob": _run()}
    paths = plots.free_space_figures(runs, tmp_path, V_MAX)
    assert sorted(p.suffix for p in paths) == [".pdf", ".png", ".svg"]
    assert paths[0].read_bytes().startswith(b"\x89PNG")
    assert b"<svg" in (tmp_path / "fig6_free_space.svg").read_bytes()
    assert (tmp_path / "fig6_free_space.pdf").read_bytes().startswith(b"%PDF")


def test_free_space_layout(tmp_path: Path, figures: list) -> None:
    plots.free_space_figures({"pd": _run(0.1), "smc": _run(0.05), "asmc_dob": _run()}, tmp_path, V_MAX)
    (figure,) = figures
    assert len(figure.legends) == 1 and all(axis.get_legend() is None for axis in figure.axes)
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert labels == [r"desired $x_{p,d}$", "PD", "SMC", "ASMC+DOB", r"$\pm V_{\max}$"]
    voltage = figure.axes[2]
    assert _lines_at(voltage, V_MAX, True) and _lines_at(voltage, -V_MAX, True)
    assert not _lines_at(figure.axes[1], V_MAX, True)  # the check can fail: no such line on the error axis
    assert "$" in figure.axes[3].get_ylabel()


def test_engagement_figures_mark_modes_and_use_mathtext(tmp_path: Path, figures: list) -> None:
    paths = plots.engagement_figures({"mu=0.33": _run()}, {"mu=0.33": 0.33}, tmp_path, V_MAX, MODES)
    assert {p.name for p in paths} >= {"fig8_engagement_mu_0p33.svg", "fig9_adaptation_mu_0p33.pdf"}
    engagement, adaptation = figures
    for figure in figures:
        assert len(figure.legends) == 1 and all(axis.get_legend() is None for axis in figure.axes)
    position, voltage = engagement.axes[0], engagement.axes[4]
    for time in MODES.values():
        assert _lines_at(position, time, False) and _lines_at(adaptation.axes[2], time, False)
    assert _lines_at(voltage, V_MAX, True) and _lines_at(voltage, -V_MAX, True)
    ylabels = [axis.get_ylabel() for axis in adaptation.axes]
    assert ylabels[0].startswith(r"(a) $\hat\mu$") and r"$\hat\phi_1$" in ylabels[1] and r"$\hat\phi_2$" in ylabels[2]
    assert "SLIP-READY" in [text.get_text() for text in position.texts]


def test_vector_files_are_byte_identical_across_writes(tmp_path: Path) -> None:
    runs = {"pd": _run(0.1), "asmc_dob": _run()}
    plots.free_space_figures(runs, tmp_path / "a", V_MAX)
    plots.free_space_figures(runs, tmp_path / "b", V_MAX)
    for extension in plots.FORMATS:
        name = f"fig6_free_space.{extension}"
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), extension


def test_fig7_without_adaptation_in_fig8_layout(tmp_path: Path, figures: list) -> None:
    paths = plots.without_adaptation_figure(_run(), "mu=0.33", tmp_path, V_MAX, MODES)
    assert [p.name for p in paths] == [f"fig7_without_adaptation_mu_0p33.{e}" for e in plots.FORMATS]
    (figure,) = figures
    assert "without adaptation" in figure._suptitle.get_text() and len(figure.legends) == 1
    assert _lines_at(figure.axes[4], -V_MAX, True)


def test_a_run_with_a_driveline_gets_the_shaft_figure(tmp_path: Path, figures: list) -> None:
    """With a [driveline], the engagement figures add the shafts in Fig. 8(b)'s layout: three speeds (slip between
    input and clutch output, lock-up where they meet), the pack torque, the output's acceleration; modes marked."""
    from seca.simulation.driveline import LOGGED

    run = _run()
    t = run.time
    slip_end = np.minimum(t / 0.8, 1.0)
    run.driveline = {name: np.zeros(len(t)) for name in LOGGED}
    run.driveline.update({"omega_in": 150 + 0 * t, "omega_c": 150 * slip_end, "omega_out": 150 * slip_end,
                          "clutch_torque": 50 + 0 * t, "output_acceleration": 150 / 0.8 * (t < 0.8)})
    paths = plots.engagement_figures({"mu=0.33": run}, {"mu=0.33": 0.33}, tmp_path, V_MAX, MODES)
    names = {p.name for p in paths}
    assert {"fig8b_shafts_mu_0p33.png", "fig8b_shafts_mu_0p33.svg", "fig8b_shafts_mu_0p33.pdf"} <= names
    shaft = figures[-1]
    speeds, torque, acceleration = shaft.axes
    assert "torque" in torque.get_ylabel() and "acceleration" in acceleration.get_ylabel()
    assert len(speeds.get_lines()) >= 3 and "8(b)" in speeds.get_title()
    assert all(_lines_at(axis, MODES["ENGAGE"], horizontal=False) for axis in shaft.axes)
    for axis in shaft.axes:
        assert axis.get_legend() is not None
