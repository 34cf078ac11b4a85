"""``seca identify fit --hardware draft.toml --logs logs/ --out identified.toml``: the hardware file, measured.

The pipeline: the log folder (:func:`seca.identification.logs.read_logs`, hostile input refused) -> one
:class:`.model.Record` per experiment (the plan's start position and mu) -> the estimator (:mod:`.estimator`:
simulation-error minimization on the full-order plant, secant Jacobian) -> the uncertainty (:mod:`.uncertainty`:
sigma^2 (J^T J)^-1, correlations, identifiability; optionally the block bootstrap) -> the identified hardware
file (:mod:`.identified_file`) and the report (:mod:`.report`), written by :mod:`.writer`.

The drive (:func:`.drive.read_drive`: the log folder's ``drive.toml``, hostile input refused) is simulated as the rig
applies it (PWM, delay, dead time, current limit, gear efficiency), and with it the Coulomb hysteresis h and the
backlash are fitted. What the model still lacks (docs/identify.md) shows as a stated bias: the progressive disk
pack makes the fitted k_p the best straight line (secant) over the force ramp's compressions; the winding's
temperature makes R_m the value at the experiments' temperatures (the log does not hold the winding's
temperature).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from seca.derivation.defaults import load_hardware
from seca.errors import HardwareError, IdentificationError
from seca.files.escape import ascii_literal
from seca.files.inputs import input_text, read_input
from seca.files.terminal import show
from seca.hardware.fields import FIELDS
from seca.hardware.file import MAX_FILE_BYTES

from .drive import DRIVE_FILE, Drive, read_drive
from .estimator import Fit, bootstrap, estimate
from .logs import read_logs
from .model import BY_DESIGN, FIT_KEYS, MODEL_EFFECTS, TIED, ExperimentModel, Record, scaled_values
from .plan_file import read_plan
from .result import Estimate, FitResult
from .writer import check_targets, report_folder_of, write_outputs


def records_from_logs(logs: dict[str, Any]) -> list[Record]:
    """The logs as records: the start angle from the plan's counts from the open stop, mu from its conditions."""
    records = []
    for name, log in logs.items():
        conditions = log.entry.get("conditions", {})
        start = float(conditions.get("start_counts_from_open_stop", 0)) * log.resolution
        if len(log.voltage) < 2:
            raise IdentificationError(f"{name}", "at least 2 samples", "the log holds fewer than 2 rows")
        records.append(Record(name, log.sample_time, np.asarray(log.voltage, float), np.asarray(log.counts, float),
                              start, float(conditions.get("mu", 0.0)), str(log.entry.get("kind", "")),
                              None if log.current is None else np.asarray(log.current, float),
                              None if log.force is None else np.asarray(log.force, float)))
    if not records:
        raise IdentificationError("--logs", "at least one experiment's log", "the log folder holds no log")
    return records


def _derived(values: dict[str, float], fields: tuple[str, ...], cov: np.ndarray) -> dict[str, tuple[float, float]]:
    """The lumped parameters of the reduced model (19): p = k_t/R_m (19b), J_bar = J_m + J_a/N_g^2 (19a),
    phi_1 = T_cm + T_ca/N_g and q = k_t k_m/R_m + b_m + b_a/N_g^2 (19c), with sigma by the delta method
    (numerical gradient in the log-factors; the held values count as exact)."""
    def lumps(v: dict[str, float]) -> np.ndarray:
        n = v["N_g"]
        return np.array([v["k_t"] / v["R_m"], v["J_m"] + v["J_a"] / n**2, v["T_coulomb_m"] + v["T_coulomb_a"] / n,
                         v["k_t"] * v["k_m"] / v["R_m"] + v["b_viscous_m"] + v["b_viscous_a"] / n**2])

    centre = lumps(values)
    gradient = np.zeros((4, len(fields)))
    for j, field in enumerate(fields):
        moved = dict(values)
        moved[field] = values[field] * np.exp(1e-6)
        for tied, follows in TIED.items():
            if follows == field:
                moved[tied] = values[tied] * np.exp(1e-6)
        gradient[:, j] = (lumps(moved) - centre) / 1e-6
    finite = np.where(np.isfinite(cov), cov, 0.0)
    sigma = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", gradient, finite, gradient), 0.0))
    names = ("p = k_t/R_m (N m/V)", "J_bar = J_m + J_a/N_g^2 (kg m^2)", "phi_1 = T_cm + T_ca/N_g (N m)",
             "q = k_t k_m/R_m + b_m + b_a/N_g^2 (N m s/rad)")
    return {name: (float(c), float(s)) for name, c, s in zip(names, centre, sigma, strict=True)}


def summarize(draft: dict[str, float], records: list[Record], fit: Fit, candidates: tuple[str, ...],
              keys: dict[str, str]) -> FitResult:
    values = scaled_values(draft, fit.fields, fit.theta)
    sigma_theta = fit.sigma_theta
    boot = None if fit.bootstrap_theta is None else np.std(fit.bootstrap_theta, axis=0, ddof=1)
    jacobian_sigma = np.sqrt(np.diag(fit.cov))
    restart_sigma = np.zeros(len(fit.fields)) if fit.restart_sigma is None else fit.restart_sigma
    estimates: dict[str, Estimate] = {}
    for key, field in FIT_KEYS:
        if field in fit.fields:
            j = fit.fields.index(field)
            estimates[field] = Estimate(key, field, draft[field], values[field], values[field] * sigma_theta[j],
                                        None if boot is None else values[field] * float(boot[j]),
                                        (values[field] * float(jacobian_sigma[j]),
                                         values[field] * float(restart_sigma[j])))
        elif field in BY_DESIGN:
            estimates[field] = Estimate(key, field, draft[field], draft[field], None, held=BY_DESIGN[field])
        elif field not in candidates:
            estimates[field] = Estimate(key, field, draft[field], draft[field], None,
                                        held="the draft's value is 0 (a log-factor of 0 does not exist)")
        else:
            relative = fit.held.get(field, np.inf)
            shown = "infinite" if not np.isfinite(relative) else f"{100 * relative:.0f} %"
            estimates[field] = Estimate(key, field, draft[field], draft[field], None,
                                        held=f"relative sigma {shown} (> 25 %) from these logs")
    for tied, follows in TIED.items():
        base = estimates[follows]
        ratio = base.value / base.draft
        estimates[tied] = Estimate(keys[tied], tied, draft[tied], draft[tied] * ratio,
                                   None if base.sigma is None else draft[tied] * ratio * base.sigma / base.value,
                                   held=base.held, follows=follows)
    rms = {key: float(np.sqrt(np.mean(r**2))) for key, r in fit.residuals.items()}
    derived = _derived(values, fit.fields, fit.total_cov)
    for name, label in (("hysteresis", "h, the direction-dependent Coulomb part of (2)"),
                        ("backlash", "backlash, full width at the plate (rad)"),
                        ("cushion_progression", "c, the disk pack's progression (k_p the secant at d_c)")):
        if name in fit.fields:
            derived[label] = (values[name], values[name] * float(sigma_theta[fit.fields.index(name)]))
    return FitResult(draft, records, fit, estimates, rms, derived)


def fit_records(draft: dict[str, float], records: list[Record], resolution: float, substeps: int = 20,
                replicates: int = 0, seed: int = 0, drive: Drive | None = None, effects: bool = False) -> FitResult:
    """Fit the candidates of :data:`FIT_KEYS` whose draft value is not 0 to the records."""

    keys = {spec.field: spec.qualified_key for spec in FIELDS}
    candidates = tuple(field for _, field in FIT_KEYS if draft[field] != 0.0 and field not in BY_DESIGN)
    drive = Drive() if drive is None else drive
    if effects:
        draft = {**draft, **MODEL_EFFECTS}
        candidates += tuple(MODEL_EFFECTS)
    models = [ExperimentModel(record, draft, resolution, substeps, drive) for record in records]
    fit = estimate(models, candidates)
    if replicates:
        fit.bootstrap_theta = bootstrap(models, fit, replicates, seed)
    return summarize(draft, records, fit, candidates, keys)


#: a channel's rms residual above this many times its sensor's stated level is a misfit, not noise: at the truth
#: the rms is the level (0.20-0.34 counts against the quantizer's 0.29, docs/identify.md); a model that does not fit
#: leaves 30-70 counts; 10 leaves room for the stated model biases and still flags every misfit seen
MISFIT_FACTOR = 10.0
#: the sensors' stated noise levels (1 sigma): the encoder's quantization 1/sqrt(12) count, the rig's current and
#: force noise (:class:`seca.identification.rig.RigNoise`, docs/identify.md)
SENSOR_LEVELS = {"encoder": 1.0 / np.sqrt(12.0), "current": 0.02, "force": 5.0}
_UNITS = {"encoder": "counts", "current": "A", "force": "N"}


def misfits(result: FitResult) -> list[str]:
    """One line per experiment and channel whose rms residual exceeds :data:`MISFIT_FACTOR` times the sensor's
    stated level (:data:`SENSOR_LEVELS`): the noise level sigma of (J^T J)^-1 sigma^2 is taken from the residuals,
    so a misfit would count as noise and the stated sigma would be too small."""

    return [f"{show(name)} {channel}: rms residual {rms:.3g} {_UNITS[channel]} > {MISFIT_FACTOR:g} x the sensor's "
            f"{SENSOR_LEVELS[channel]:.2g}" for (name, channel), rms in result.rms.items()
            if rms > MISFIT_FACTOR * SENSOR_LEVELS[channel]]


MISFIT_NOTE = "the model does not fit these logs: the sigma are not trustworthy"


def check_plan_draft(draft: Any, logs_folder: Path, draft_changed: bool) -> str | None:
    """Refuse a draft whose sha256 is not plan.json's hardware.sha256 (the plan's start positions and windows were
    designed for that draft) unless ``draft_changed``; then return the note written into the outputs."""

    planned = read_plan(Path(logs_folder)).get("hardware", {}).get("sha256")
    if planned == draft.source_sha256:
        return None
    note = (f"the draft {ascii_literal(draft.source_name)} (sha256 {draft.source_sha256[:12]}...) is not the plan's "
            f"(plan.json hardware.sha256 {ascii_literal(str(planned)[:12])}...): fitted with --draft-changed")
    if draft_changed:
        return note
    raise IdentificationError(f"{show(Path(logs_folder) / 'plan.json')}: hardware.sha256",
                              "the sha256 of the --hardware draft",
                              f"the draft {show(draft.source_name)} changed since the plan; re-plan with seca "
                              "identify plan, or pass --draft-changed to fit anyway (noted in the outputs)")


def fit_folder(draft_path: Path, logs_folder: Path, substeps: int = 20, replicates: int = 0,
               seed: int = 0, draft_changed: bool = False) -> tuple[FitResult, Any, str, str | None]:
    """Read the draft and the logs, fit. Returns the result, the parsed draft, the draft's text and the note of a
    changed draft (:func:`check_plan_draft`)."""

    draft = load_hardware(draft_path)
    def refuse(rule: str, detail: str) -> HardwareError:
        return HardwareError(show(draft_path), rule, detail)

    text = input_text(read_input(draft_path, MAX_FILE_BYTES, refuse, "the draft"), refuse, "the draft")
    note = check_plan_draft(draft, logs_folder, draft_changed) if Path(logs_folder).is_dir() else None
    logs = read_logs(Path(logs_folder))  # checked before the logs are read: a wrong plan explains their refusals
    resolution = draft["encoder_resolution"]
    for name, log in logs.items():
        if abs(log.resolution - resolution) > 1e-9 * resolution:
            raise IdentificationError(f"{name}: encoder_resolution", "the draft's encoder resolution",
                                      f"the plan's encoder has {log.resolution:g} rad per count, the draft "
                                      f"{resolution:g}")
    drive = read_drive(Path(logs_folder), draft["V_max"])
    result = fit_records(dict(draft.values), records_from_logs(logs), resolution, substeps, replicates, seed, drive,
                         effects=(Path(logs_folder) / DRIVE_FILE).exists())
    return result, draft, text, note


def _check_options(out: Path, replicates: int, substeps: int) -> None:
    if not 0 <= replicates <= 1000:
        raise IdentificationError("--bootstrap", "0 <= N <= 1000", f"got {replicates}")
    if not 1 <= substeps <= 200:
        raise IdentificationError("--substeps", "1 <= N <= 200", f"got {substeps}")
    if out.is_dir():

        raise IdentificationError(show(out), "a file", "--out names a folder; give the hardware file to write")


def run_fit(draft_path: Path, logs_folder: Path, out: Path, report: Path | None = None, replicates: int = 0,
            seed: int = 0, substeps: int = 20, force: bool = False, draft_changed: bool = False,
            accept_misfit: bool = False) -> list[str]:
    """The command: check every target, fit, check the fit, write (the report folder first, the hardware file last,
    each atomically), return the lines to print (a ``warning:`` line per misfit, accepted by ``accept_misfit``)."""

    _check_options(Path(out), replicates, substeps)
    check_targets(Path(out), report_folder_of(Path(out), report), Path(draft_path), Path(logs_folder), force)
    result, draft, text, note = fit_folder(draft_path, logs_folder, substeps, replicates, seed, draft_changed)
    bad = misfits(result)
    if bad and not accept_misfit:
        raise IdentificationError("the fit", f"rms residuals within {MISFIT_FACTOR:g} x the sensors' levels",
                                  f"{'; '.join(bad)}: {MISFIT_NOTE}; nothing written (--accept-misfit writes "
                                  "the result, marked)")
    notes = tuple(n for n in (note, MISFIT_NOTE if bad else None) if n is not None)
    written = write_outputs(Path(out), None if report is None else Path(report), text, result, notes, force)
    lines = [f"seca identify fit: {show(draft.source_name)} + {len(result.records)} logs of {show(logs_folder)} -> "
             f"{show(out)}"]
    lines += [f"warning: {line}: {MISFIT_NOTE}" for line in bad]
    lines += [f"warning: {note}"] if note else []
    for e in result.estimates.values():
        if e.held is None:
            lines.append(f"  {e.key:<20} {e.value:.6g} +- {e.sigma:.2g} (1 sigma; draft {e.draft:.6g})")
        else:
            lines.append(f"  {e.key:<20} not identified from these logs: draft value {e.draft:.6g} kept")
    for (name, channel), rms in result.rms.items():
        lines.append(f"  rms residual {show(name)} {channel}: {rms:.4g}")
    lines += [f"  wrote {show(path)}" for path in written]
    return lines
