"""A small sweep file (8 units of the reference hardware on a 0.5 s free-space trajectory)."""

from __future__ import annotations

import tomllib
from pathlib import Path

from seca.files.paths import REPO_ROOT

HARDWARE = REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"


FREE_SPACE = REPO_ROOT / "examples" / "scenarios" / "free_space.toml"


#: a shorter free-space trajectory than Table I's (0.5 s: the move, then the sine starts), to keep tests short
SHORT = {"duration": 0.5, "move_start": 0.05, "move_time": 0.2, "stroke_fraction": 0.75,
         "sine_amplitude_fraction": 0.15, "sine_frequency": 4.0, "sine_start": 0.3, "sine_fade_in": 0.1}


TOLERANCES = """
[tolerances.k_p]
distribution = "normal"
sigma = 0.05
[tolerances.k_a]
distribution = "normal"
sigma = 0.05
[tolerances.gap]
distribution = "truncated_normal"
relative = false
sigma = 5.0e-5
low = -1.5e-4
high = 1.5e-4
[tolerances.R_m]
distribution = "uniform"
half_width = 0.08
[tolerances.k_t]
distribution = "normal"
sigma = 0.03
[tolerances.J_m]
distribution = "normal"
sigma = 0.05
[tolerances.friction_m]
distribution = "choice"
values = [-0.3, 0.0, 0.5]
[tolerances.friction_a]
distribution = "normal"
sigma = 0.2
[temperature]
low = -30.0
high = 110.0
[spec]
stroke_rms_max_mm = 0.035
"""


def short_scenario() -> str:
    """The shipped free-space scenario with the short trajectory, as inline tables of a sweep file."""
    document = tomllib.loads(FREE_SPACE.read_text(encoding="utf-8"))
    lines = []
    for table in ("mismatch", "disturbance", "plant"):
        lines.append(f"[scenario.free_space.{table}]")
        lines += [f"{key} = {value!r}" for key, value in document[table].items()]
    lines.append("[scenario.free_space.trajectory]")
    lines += [f"{key} = {value!r}" for key, value in SHORT.items()]
    return "\n".join(lines) + "\n"


def make_sweep(folder: Path, mode: str = "shared", extra: str = "") -> Path:
    path = folder / f"sweep-{mode}.toml"
    path.write_text(f'hardware = "{HARDWARE}"\nsamples = 8\nseed = 11\nmode = "{mode}"\n{extra}' + TOLERANCES
                    + short_scenario(), encoding="utf-8")
    return path
