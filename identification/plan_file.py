"""The plan folder of ``seca identify plan``: written from a :class:`.design.Plan`, read back by the rig and the fit.

A plan folder holds ``plan.json`` (the manifest of the experiments: limits exact, derived numbers to 12 digits,
the identifiability notes of :func:`.design.identifiability`), one ``<name>.csv`` per experiment (``time_s,
voltage_v``, the voltages on the 2^-10 V grid), the C arrays ``seca_experiments.h``/``.c`` for the firmware and
``manifest.json`` (sha256 of each file); the same bytes for the same draft. :func:`read_plan` reads ``plan.json``
back (from the plan folder or its copy in a log folder) as outside input: one :class:`IdentificationError`
naming the file and the field for any broken rule. The model behind the experiments is the reduced model (18)-(19)
of the paper (:mod:`.design`).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from seca.codegen.render import template_environment
from seca.errors import IdentificationError
from seca.files.inputs import read_json
from seca.files.output import write_folder
from seca.files.terminal import show, shown
from seca.files.version import installed_version

from .design import (
    FREE_HALF_WINDOW,
    FREE_START,
    HYSTERESIS_MAX,
    TOLERANCE,
    VOLTAGE_GRID,
    Experiment,
    Plan,
    identifiability,
)

PLAN_FORMAT = "seca-identify-plan"
PLAN_FORMAT_VERSION = 1
PLAN_FILE = "plan.json"
C_HEADER = "seca_experiments.h"
C_SOURCE = "seca_experiments.c"
#: the most samples one experiment may hold (a plan.json asking for more is refused: memory and flash)
MAX_SAMPLES = 200_000
#: the log columns beside time and voltage, as plan.json describes them
CHANNELS = {
    "encoder_counts": "required: the motor encoder, integer counts, 0 at the start position",
    "current_a": "optional: the winding current (A); gives R_m and k_m separately (p absolute)",
    "force_n": "optional: the normal force (N) of a force sensor; gives Phi(0), hence p, and its abort bound",
}


def seca_version() -> str:
    return installed_version("seca-codegen") or "unknown"


def _number(value: float) -> float:
    """A float as written to JSON: 12 significant digits (the same bytes on every platform)."""
    return float(f"{value:.12g}")


def _rounded(value: Any) -> Any:
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value


def plan_document(plan: Plan) -> dict[str, Any]:
    """plan.json: the manifest of the experiments (what the rig, the firmware and the fit read). The draft's
    sample time, encoder resolution and V_max as given; the limits exact (integer counts, voltages on the grid,
    the force bound in whole N, so the C holds the same numbers); derived numbers to 12 digits."""
    m = plan.model
    exact = {"sample_time_s": m.T_s, "encoder_resolution_rad": m.resolution, "V_max": m.V_max}  # the draft's own
    return exact | _rounded({
        "format": PLAN_FORMAT, "format_version": PLAN_FORMAT_VERSION, "seca_version": seca_version(),
        "hardware": {"name": plan.hardware_name, "sha256": plan.hardware_sha256},
        "columns": {"time_s": "s from the experiment's first sample, one row per sample T_s",
                    "voltage_v": "the voltage commanded for the sample (held over it)", **CHANNELS},
        "design": {"tolerance": TOLERANCE, "hysteresis_max": HYSTERESIS_MAX, "voltage_grid_v": VOLTAGE_GRID,
                   "free_window": [FREE_START - FREE_HALF_WINDOW, FREE_START + FREE_HALF_WINDOW],
                   "draft": {"beta_m_per_rad": m.beta, "theta_m_contact_rad": m.theta_contact,
                             "J_bar_kg_m2": m.J_bar, "p_N_m_per_V": m.p, "q_N_m_s_per_rad": m.q,
                             "phi_1_N_m": m.phi_coulomb, "phi_s_N_m": m.phi_static, "r0_N_m_per_rad": m.r0,
                             "Phi0_N_per_rad": m.Phi0, "tau_s": m.tau, "breakaway_v": m.breakaway_voltage}},
        "identifiability": identifiability(m),
        "experiments": [{
            "name": e.name, "kind": e.kind, "purpose": e.purpose, "informs": list(e.informs),
            "identifies": list(e.identifies), "file": f"{e.name}.csv", "samples": len(e.voltage),
            "duration_s": e.duration, "limits": e.limits.document(), "conditions": e.conditions,
            "design": e.design} for e in plan.experiments],
    })


def csv_text(voltage: np.ndarray, sample_time: float) -> str:
    """``time_s,voltage_v``, one row per sample; the voltage exact (on the 2^-10 V grid), the time k T_s."""
    rows = ["time_s,voltage_v"]
    rows += [f"{k * sample_time:.9g},{float(u)!r}" for k, u in enumerate(voltage)]
    return "\n".join(rows) + "\n"


def plan_files(plan: Plan) -> dict[str, bytes]:
    """Every file of the plan folder (manifest.json included), as bytes: deterministic for the same draft."""

    document = plan_document(plan)
    files = {PLAN_FILE: (json.dumps(document, indent=2, sort_keys=True) + "\n").encode("utf-8")}
    for experiment in plan.experiments:
        files[f"{experiment.name}.csv"] = csv_text(experiment.voltage, plan.model.T_s).encode("utf-8")
    environment = template_environment()
    context = {"plan": document, "experiments": [_c_experiment(e) for e in plan.experiments],
               "hardware_name": plan.hardware_name, "hardware_sha256": plan.hardware_sha256,
               "seca_version": document["seca_version"], "sample_time_s": repr(plan.model.T_s)}
    for name in (C_HEADER, C_SOURCE):
        files[name] = environment.get_template(f"{name}.jinja").render(ctx=context).encode("utf-8")
    files["manifest.json"] = _manifest(document, files)
    return files


def _c_experiment(experiment: Experiment) -> dict[str, Any]:
    limits = experiment.limits
    values = [repr(float(u)) for u in experiment.voltage]
    return {"name": experiment.name, "upper": experiment.name.upper(), "samples": len(values),
            "rows": [", ".join(f"SECA_EXP_C({v})" for v in values[i:i + 6]) for i in range(0, len(values), 6)],
            "voltage_max": repr(float(limits.voltage_v)), "counts_min": limits.counts_min,
            "counts_max": limits.counts_max,
            "force_max": repr(float(limits.force_n)) if limits.force_n is not None else None,
            "purpose": experiment.purpose}


def _manifest(document: dict[str, Any], files: dict[str, bytes]) -> bytes:
    manifest = {"generator": "seca", "generator_version": document["seca_version"], "kind": "identify-plan",
                "hardware": document["hardware"],
                "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())}}
    return (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")


def write_plan(plan: Plan, out: Path, force: bool = False) -> dict[str, bytes]:
    """Write the plan folder by the output-folder rule (files/output.py: replace only empty or seca's own)."""

    files = plan_files(plan)
    write_folder(out, files, force=force)
    return files


MAX_PLAN_BYTES = 4 * 1024 * 1024
_EXPERIMENT_KEYS = ("name", "kind", "purpose", "informs", "file", "samples", "duration_s", "limits", "conditions")


def _plan_error(where: str, rule: str, detail: str) -> IdentificationError:
    return IdentificationError(show(where), rule, detail)


def read_plan(folder: Path) -> dict[str, Any]:
    """plan.json of a plan or log folder, checked: the format, the sample time, each experiment's fields and
    limits; one :class:`IdentificationError` naming the file and the field otherwise."""
    path = Path(folder) / PLAN_FILE
    where = str(path)

    def refuse(rule: str, detail: str) -> IdentificationError:
        hint = " (copy it from the plan folder)" if rule == "exists" else ""
        return _plan_error(where, rule, detail + hint)

    # the rig's own file: a symlink is refused (it could point anywhere, a FIFO or another plan)
    document = read_json(path, MAX_PLAN_BYTES, refuse, "plan.json", follow_symlinks=False)
    return check_plan(document, where)


def _positive(document: dict[str, Any], key: str, where: str) -> float:
    value = document.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        raise _plan_error(f"{where}: {key}", "a finite positive number", f"got {_short(value)}")
    return float(value)


def _short(value: Any) -> str:
    return shown(repr(value), 40)


def check_plan(document: Any, where: str) -> dict[str, Any]:
    """The checks of :func:`read_plan` on a parsed document."""
    if not isinstance(document, dict) or document.get("format") != PLAN_FORMAT:
        raise _plan_error(where, "plan format", f"not a seca identify plan (\"format\": \"{PLAN_FORMAT}\")")
    if document.get("format_version") != PLAN_FORMAT_VERSION:
        raise _plan_error(f"{where}: format_version", f"version {PLAN_FORMAT_VERSION}",
                          f"got {_short(document.get('format_version'))}")
    for key in ("sample_time_s", "encoder_resolution_rad", "V_max"):
        _positive(document, key, where)
    _check_columns_listed(document.get("columns"), where)
    experiments = document.get("experiments")
    if not isinstance(experiments, list) or not experiments:
        raise _plan_error(f"{where}: experiments", "a non-empty list", "no experiments")
    names: set[str] = set()
    for index, entry in enumerate(experiments):
        _check_experiment(entry, f"{where}: experiments[{index}]", names)
        _check_consistent(entry, document, f"{where}: experiments[{index}]")
    return document


#: the log columns a plan.json must describe (the firmware's contract), and the experiment kinds seca plans
PLAN_COLUMNS = ("time_s", "voltage_v", "encoder_counts")
PLAN_KINDS = ("voltage_pulses", "chirp", "voltage_ramps", "force_ramp")


def _check_columns_listed(columns: Any, where: str) -> None:
    if not isinstance(columns, dict) or any(name not in columns for name in PLAN_COLUMNS):
        raise _plan_error(f"{where}: columns", f"an object describing at least {', '.join(PLAN_COLUMNS)}",
                          f"got {_short(columns)}")


def _check_consistent(entry: dict[str, Any], document: dict[str, Any], where: str) -> None:
    """An experiment agrees with the plan: its kind is one seca plans, its bound |u| <= V_max, its duration
    samples * T_s, its conditions' T_s the plan's."""
    if entry["kind"] not in PLAN_KINDS:
        raise _plan_error(f"{where}.kind", f"one of {', '.join(PLAN_KINDS)}", f"got {_short(entry['kind'])}")
    bound, v_max = float(entry["limits"]["voltage_v"]), float(document["V_max"])
    if bound > v_max:
        raise _plan_error(f"{where}.limits.voltage_v", "at most V_max", f"got {bound!r} V, V_max is {v_max!r} V")
    sample_time = float(document["sample_time_s"])
    duration = entry["duration_s"]
    expected = entry["samples"] * sample_time
    if isinstance(duration, bool) or not isinstance(duration, int | float) or \
            not math.isclose(duration, expected, rel_tol=1e-9):
        raise _plan_error(f"{where}.duration_s", "samples * sample_time_s",
                          f"got {_short(duration)}, {entry['samples']} samples of {sample_time!r} s are {expected!r} s")
    stated = entry["conditions"].get("sample_time_s", sample_time)
    if isinstance(stated, bool) or not isinstance(stated, int | float) or stated != sample_time:
        raise _plan_error(f"{where}.conditions.sample_time_s", "the plan's sample_time_s",
                          f"got {_short(stated)}, the plan's is {sample_time!r} s")


def _check_experiment(entry: Any, where: str, names: set[str]) -> None:
    if not isinstance(entry, dict):
        raise _plan_error(where, "an object", f"got {_short(entry)}")
    missing = [key for key in _EXPERIMENT_KEYS if key not in entry]
    if missing:
        raise _plan_error(f"{where}.{missing[0]}", "required", "missing")
    name = entry["name"]
    if not isinstance(name, str) or not re.fullmatch(r"[a-z][a-z0-9_]{0,39}", name) or name in names:
        raise _plan_error(f"{where}.name", "a unique lower-case identifier ([a-z][a-z0-9_]*, at most 40)",
                          f"got {_short(name)}")
    names.add(name)
    samples = entry["samples"]
    if isinstance(samples, bool) or not isinstance(samples, int) or not 0 < samples <= MAX_SAMPLES:
        raise _plan_error(f"{where}.samples", f"an integer in [1, {MAX_SAMPLES}]", f"got {_short(samples)}")
    limits = entry["limits"]
    if not isinstance(limits, dict):
        raise _plan_error(f"{where}.limits", "an object", f"got {_short(limits)}")
    _positive(limits, "voltage_v", f"{where}.limits")
    for key, sign in (("counts_min", -1), ("counts_max", 1)):
        count = limits.get(key)
        if isinstance(count, bool) or not isinstance(count, int) or not 0 <= sign * count < 2**31:
            rule = "an integer in (-2^31, 0]" if sign < 0 else "an integer in [0, 2^31)"
            raise _plan_error(f"{where}.limits.{key}", f"{rule} (counts_min <= 0 <= counts_max, 32 bits)",
                              f"got {_short(count)}")
    if limits.get("force_n") is not None:
        _positive(limits, "force_n", f"{where}.limits")
    conditions = entry["conditions"]
    start = conditions.get("start_counts_from_open_stop") if isinstance(conditions, dict) else None
    if isinstance(start, bool) or not isinstance(start, int) or not 0 <= start < 2**31:
        raise _plan_error(f"{where}.conditions.start_counts_from_open_stop", "an integer in [0, 2^31)",
                          f"got {_short(start)}")
    for key in ("kind", "purpose"):
        if not isinstance(entry[key], str):
            raise _plan_error(f"{where}.{key}", "a string", f"got {_short(entry[key])}")
