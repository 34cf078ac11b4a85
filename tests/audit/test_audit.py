"""`seca audit`: every obligation passes on valid hardware, and every obligation can fail."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

import support
from seca.audit.obligations.base import AuditContext
from seca.audit.obligations.registry import OBLIGATIONS, run
from seca.audit.premises import NORMAL_FORCE, Premises
from seca.derivation import controller as c
from seca.derivation import law
from seca.derivation import symbols as s
from seca.derivation.defaults import load_hardware
from seca.files import paths
from seca_command import seca_executable

IDS = [o.id for o in OBLIGATIONS]


@pytest.fixture(scope="module")
def reference_values() -> dict[str, float]:
    return dict(load_hardware(support.hardware_path("seca_reference.toml")).values)


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_every_obligation_passes_on_valid_hardware(hardware: str) -> None:
    values = load_hardware(support.hardware_path(hardware)).values
    failures = {o.id: v.detail for o, v in run(AuditContext(values)) if not v.passed}
    assert failures == {}


c1, c2, p_sym = (sp.Symbol(n, real=True) for n in ("c1", "c2", "p"))
default = Premises()  # derived once: each Premises() re-derives the discrete stages


def premises_with(**changes: object) -> Premises:
    return dataclasses.replace(default, **changes)

def _torque_stage_with(name: str, change) -> Premises:
    """The default premises with one local of the generated torque step changed."""
    stages = tuple(dataclasses.replace(stage, outputs=tuple((local, change(e) if local == name else e)
                                                            for local, e in stage.outputs))
                   for stage in default.torque_stages)
    return premises_with(torque_stages=stages)


def _stage_with(name: str, change) -> Premises:
    """The default premises with one local of the generated step changed."""
    stages = tuple(dataclasses.replace(stage, outputs=tuple((local, change(e) if local == name else e)
                                                            for local, e in stage.outputs))
                   for stage in default.discrete_stages)
    return premises_with(discrete_stages=stages)


#: obligation id -> (what breaks its premise, premises, hardware value changes)
BREAKS: dict[str, tuple[str, Premises | None, dict[str, float]]] = {
    "model.wedge_torque": ("wedge term 2 beta F_n", premises_with(wedge_term=2 * s.beta * NORMAL_FORCE), {}),
    "reduction.a1_limit": ("current without back-EMF", premises_with(reduced_current=s.u / s.R_m), {}),
    "reduction.a2_limit": ("xi with the sign of mu R_c flipped", premises_with(xi=s.beta + s.mu * s.R_c), {}),
    "reduction.time_scales": ("L_m 100x", None, {"L_m": 3e-2}),
    "reduction.trajectories": ("J_bar as printed, J_m + J_a/N_g", premises_with(J_bar=s.J_m + s.J_a / s.N_g), {}),
    "static.relations": ("plate angle doubled", premises_with(plate_angle=2 * default.plate_angle), {}),
    "static.reaction_stiffness": ("r = w", premises_with(reaction_stiffness=s.k_a / s.N_g**2), {}),
    "reduced.constants": ("J_bar as printed", premises_with(J_bar=s.J_m + s.J_a / s.N_g), {}),
    "static.no_self_locking": ("self-locking wedge, mu_max = 0.6", None, {"mu_max": 0.6}),
    "error.system": ("wrong sign of r theta_c",
                     premises_with(error_system=default.error_system - 2 * law.r_true * law.theta_c), {}),
    "control.closed_loop": ("wrong sign of K z in the generated u*", _stage_with(
        "u_star", lambda e: e.subs(law.K, -law.K)), {}),
    "theorem1.identity": ("missing adaptation term of r_hat in the generated step", _stage_with(
        "r_hat_new", lambda e: e.subs(sp.Symbol("epsilon_r", real=True), 0)), {}),
    "theorem1.composite": ("the DOB attribution of r_hat off (H2 broken)", None, {"epsilon_dob": 0.0}),
    "adaptation.projection_lemma": ("phi2_hat's generated upper bound below the true phi2'", premises_with(
        controller_constants=tuple((k[0], k[1] / 8, *k[2:]) if k[0] == "phi2_max" else k
                                   for k in default.controller_constants)), {}),
    "theorem1.inequality": ("generated saturation of the wrong sign", _stage_with("sat_z", lambda e: -e), {}),
    "theorem1.switching_gain": ("M < |p d_h|", None, {"M_z": 0.01}),
    "adaptation.projection": ("self-locking wedge", None, {"mu_max": 0.6}),
    "mu_hat.rate": ("mu_hat rate of the wrong sign", premises_with(mu_hat_rate=-default.mu_hat_rate), {}),
    "mu_hat.inverse": ("mu(r) off by 1 %", premises_with(mu_from_r=1.01 * default.mu_from_r), {}),
    "dob.filter": ("Euler coefficient T_s/tau_q for the ZOH one", premises_with(q_filter_coefficient=s.T_s / s.tau_q),
                   {}),
    "dob.sample_alignment": ("the DOB input path u_k-1 alone (the one-sample pairing seca had before)",
                             premises_with(dob_stage={**default.dob_stage, "u_path_new": default.dob_stage[
                                 "u_path_new"].subs(c.state("u_prev2"), c.state("u_prev"))}), {}),
    "theorem2.young": ("the printed c3 = c1 c2 - p", premises_with(c3=c1 * c2 - p_sym), {}),
    "theorem2.chain": ("Young's split with weight 2 under K > 1/2", premises_with(young_weight=sp.Integer(2)), {}),
    "theorem2.units": ("p = k_t (no /R_m)", premises_with(p=s.k_t), {}),
    "theorem2.tau_q": ("tau_q above tau_q*", None, {"tau_q": 5.0}),
    "units.controller": ("K z + J_bar z in the law (speed added to acceleration)", premises_with(
        control_law=default.control_law + law.J_bar * law.z / law.p_gain), {}),
    "units.discrete_step": ("u_path documented in rad", premises_with(state_descriptions={
        **default.state_descriptions, "u_path": ("rad", "wrong unit")}), {}),
    "units.exports": ("Phi times R_c", premises_with(normal_force_gain=default.normal_force_gain * s.R_c), {}),
    "torque.observer": ("the observer's low-pass coefficient with the Euler T_s / tau_torque", premises_with(
        torque_constants=tuple((k[0], s.T_s / sp.Symbol("tau_torque", real=True), *k[2:]) if k[0] == "a_torque"
                               else k for k in default.torque_constants)), {}),
    "torque.ratio": ("mu of the ratio with R_c doubled", _torque_stage_with("mu_ratio", lambda e: e.subs(
        s.R_c, 2 * s.R_c)), {}),
    "torque.target": ("the target computed with mu_T = 1", _torque_stage_with(
        "theta_target", lambda e: e.subs(sp.Symbol("mu_T", real=True), 1)), {}),
    "torque.regressions": ("the winding fit's back-EMF regressor with k_m doubled", _torque_stage_with(
        "winding_innovation", lambda e: e.subs(s.k_m, 2 * s.k_m)), {}),
}


def test_every_obligation_has_a_break() -> None:
    assert sorted(BREAKS) == sorted(IDS)


@pytest.mark.parametrize("obligation_id", IDS)
def test_every_obligation_can_fail(reference_values: dict[str, float], obligation_id: str) -> None:
    reason, premises, changes = BREAKS[obligation_id]
    values = {**reference_values, **changes}
    context = AuditContext(values, premises or default)
    (obligation,) = [o for o in OBLIGATIONS if o.id == obligation_id]
    verdict = obligation.check(context)
    assert not verdict.passed, f"{obligation_id} passed although broken by: {reason}"
    assert verdict.detail, "a failure must say why"


def test_cli_json_shape_and_exit_status(tmp_path) -> None:
    result = subprocess.run([seca_executable(), "audit", "--json", "--report", str(tmp_path / "audit.md")],
                            capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    assert set(document) >= {"obligations", "print_vs_derivation"}
    for row in document["obligations"]:
        assert set(row) >= {"id", "equations", "kind", "verdict", "detail", "route_a", "route_b", "status"}
        assert row["verdict"] == "pass" and row["route_a"] != row["route_b"]
        assert row["status"] in ("proved", "evidenced", "not covered")
    assert document["not_proved"] and all(set(row) == {"part", "evidence"} for row in document["not_proved"])
    report = (tmp_path / "audit.md").read_text()
    assert "$$" in report and all(f"`{i}`" in report for i in IDS)
    assert "routes compared" in report and "A: " in report and "Not proved" in report


@pytest.mark.slow
def test_cli_html_report_typesets_offline(tmp_path) -> None:
    report = tmp_path / "audit.html"
    result = subprocess.run([seca_executable(), "audit", "--report", str(report)], capture_output=True, text=True,
                            timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    html = report.read_text()
    assert "<math" in html and "<script" not in html and "http://" not in html.replace(
        'xmlns="http://www.w3.org/1998/Math/MathML"', "")


def test_generate_refuses_a_failing_hardware_obligation(tmp_path) -> None:
    """tau_q = 5 s, above tau_q* (and above its plausible range: --allow-implausible), fails theorem2.tau_q:
    refused, nothing written;
    --unaudited writes and marks the manifest."""
    text = support.hardware_path("seca_reference.toml").read_text().replace("tau_q = 0.016", "tau_q = 5.0")
    bad = tmp_path / "slow_q.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    result = subprocess.run([seca_executable(), "generate", "--hardware", str(bad), "--out", str(out),
                             "--allow-implausible"], capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 2 and not out.exists()
    assert "theorem2.tau_q" in result.stderr.splitlines()[0]


def test_print_vs_derivation_table_is_complete_and_finds_the_misprints() -> None:
    from seca.audit import printed
    from seca.audit.print_vs_derivation import compare_all

    rows = {row["equation"]: row for row in compare_all()}
    numbered = [f"({n})" for n in range(1, 58)]
    labels = set(rows)
    for label in numbered:  # every numbered equation of sections II-III has a row (1 -> (1a), (1b), ...)
        assert any(x == label or x.startswith(label[:-1]) for x in labels), label
    assert set(printed.labels()) == labels
    for row in rows.values():
        assert row["verdict"] in ("same", "differs", "not compared") and row["printed"]
    misprints = ("(19a)", "(22)", "(27)", "(29)", "(30)", "(33) initial", "(36)", "(53)", "(57) c3", "(57) c4", "Proj")
    assert [m for m in misprints if rows[m]["verdict"] != "differs"] == []
    correct = ("(4)", "(8)", "(9)", "(12)", "(13)", "(14)", "(15a)", "(15b)", "(16b)", "(19b)", "(19c)", "(19d)",
               "(21)", "(23)", "(25)", "(39)", "(40)", "(42)", "(43)", "(44)", "(47)", "(49)", "(56)", "(57)")
    assert [m for m in correct if rows[m]["verdict"] != "same"] == []


def test_the_comparison_can_tell_a_wrong_print_from_a_right_one() -> None:
    """A printed (16b) with k_b + k_a replaced by k_b - k_a must come out as differs."""
    from seca.audit import printed
    from seca.audit.print_vs_derivation import compare

    original = printed.printed("(16b)")
    broken = dataclasses.replace(original, sympy=original.sympy.replace("k_b + k_a", "k_b - k_a"))
    assert compare(original)["verdict"] == "same"
    assert compare(broken)["verdict"] == "differs"


def test_generate_unaudited_marks_the_manifest(tmp_path) -> None:
    text = support.hardware_path("seca_reference.toml").read_text().replace("tau_q = 0.016", "tau_q = 5.0")
    bad = tmp_path / "slow_q.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    result = subprocess.run([seca_executable(), "generate", "--hardware", str(bad), "--out", str(out), "--unaudited",
                             "--allow-implausible"],
                            capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["audit"]["verdict"] == "unaudited"
    assert "theorem2.tau_q" in manifest["audit"]["failures"]


def test_generate_unaudited_marks_every_generated_file(tmp_path) -> None:
    """--unaudited: every banner (C, header, CMake, make, NumPy) names the failed obligation on one line, the
    header defines SECA_UNAUDITED and SECA_AUDIT_VERDICT "unaudited", the NumPy module UNAUDITED = True; a
    passing file says "passed" and defines no SECA_UNAUDITED."""
    text = support.hardware_path("seca_reference.toml").read_text()
    bad = tmp_path / "slow_q.toml"
    bad.write_text(text.replace("tau_q = 0.016", "tau_q = 5.0"))
    seca = str(Path(sys.executable).with_name("seca")) if Path(sys.executable).with_name("seca").exists() else "seca"
    result = subprocess.run([seca, "generate", "--hardware", str(bad), "--out", str(tmp_path / "out"), "--unaudited",
                             "--allow-implausible"],
                            capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    out = tmp_path / "out"
    for name in ("c/seca_controller.c", "c/seca_controller.h", "c/CMakeLists.txt", "c/seca_controller.mk",
                 "numpy/seca_controller.py"):
        banner = (out / name).read_text().splitlines()[:4]
        marked = [line for line in banner if "UNAUDITED (`seca generate --unaudited`)" in line]
        assert len(marked) == 1 and '"theorem2.tau_q"' in marked[0], (name, banner)
    header = (out / "c" / "seca_controller.h").read_text()
    assert "#define SECA_UNAUDITED 1\n" in header and '#define SECA_AUDIT_VERDICT "unaudited"\n' in header
    module = support.load_module(out / "numpy" / "seca_controller.py", "seca_unaudited")
    assert module.UNAUDITED is True and module.AUDIT_VERDICT == "unaudited"
    passed = (paths.REPO_ROOT / "generated" / "c" / "seca_controller.h").read_text()
    assert "SECA_UNAUDITED" not in passed and '#define SECA_AUDIT_VERDICT "passed"\n' in passed
    assert "UNAUDITED = False" in (paths.REPO_ROOT / "generated" / "numpy" / "seca_controller.py").read_text()


def _dob_stage_with(name: str, change) -> Premises:
    return premises_with(dob_stage={**default.dob_stage, name: change(default.dob_stage[name])})


_theta_m, _t_s = s.theta_m, s.T_s


def _commit_with(field_name: str, local: str) -> Premises:
    return premises_with(state_commit=tuple((f, local if f == field_name else old) for f, old in default.state_commit))

DOB_MISALIGNMENTS = {
    "contact term at theta_k": _dob_stage_with(
        "theta_c_path_new", lambda e: e.subs(c.state("theta_prev"), _theta_m)),
    "viscous term at omega_hat_k": _dob_stage_with(
        "omega_mid", lambda e: e.subs(c.state("omega_hat"), sp.Symbol("omega_hat", real=True))),
    "nominal with the contact regressor of t_k": _dob_stage_with(
        "g_f_new", lambda e: e.subs(sp.Symbol("theta_c_path_new", real=True), sp.Symbol("theta_c", real=True))),
    "friction sign of the low-passed speed": _dob_stage_with(
        "s_omega_path_new", lambda e: e.subs(sp.Symbol("v_raw", real=True), sp.Symbol("omega_hat", real=True))),
    "acceleration over T_s / 2": _dob_stage_with("d_hat_new", lambda e: e.subs(_t_s, _t_s / 2)),
    "no acceleration term": _dob_stage_with("d_hat_new", lambda e: e.subs(law.J_bar, 0)),
    "u_k-2 committed from u": _commit_with("u_prev2", "u"),
    "acceleration against the last speed estimate": _dob_stage_with(
        "d_hat_new", lambda e: e.subs(c.state("omega_f"), c.state("omega_hat"))),
    "acceleration without the previous Q-filtered speed": _dob_stage_with(
        "d_hat_new", lambda e: e.subs(c.state("omega_f"), 0)),
    "d_hat accumulating": _dob_stage_with("d_hat_new", lambda e: e + c.state("d_hat")),
    "speed low-pass from the Q-filtered speed": _dob_stage_with(
        "omega_hat", lambda e: e.subs(c.state("omega_hat"), c.state("omega_f"))),
    "sign path committed from its Q-filtered value": _commit_with("s_omega_path", "s_omega_f_new"),
    "Q-filtered speed committed from the speed estimate": _commit_with("omega_f", "omega_hat"),
    "input path committed from u_k-1": _commit_with("u_path", "u_prev_held"),
}


@pytest.mark.parametrize("mutation", list(DOB_MISALIGNMENTS))
def test_dob_alignment_fails_for_each_misalignment(reference_values: dict[str, float], mutation: str) -> None:
    """Each pairing puts d_hat off (measured for five: 4.5-93 % of an inertia error, test_controller_closed_loop);
    the obligation must catch every one, not only the input path of its BREAKS entry."""
    (obligation,) = [o for o in OBLIGATIONS if o.id == "dob.sample_alignment"]
    verdict = obligation.check(AuditContext(reference_values, DOB_MISALIGNMENTS[mutation]))
    assert not verdict.passed, mutation


def _stages_with(name: str, change) -> tuple:
    stages = []
    for stage in default.discrete_stages:
        outputs = tuple((n, change(e) if n == name else e) for n, e in stage.outputs)
        stages.append(dataclasses.replace(stage, outputs=outputs))
    return tuple(stages)


@pytest.mark.parametrize(("reason", "premises"), [
    ("a speed added to sat(z)'s outside branch only (with every value 1.3, |z| <= sigma: a lambdified "
     "conditional evaluates the inside branch and never sees it)",
     premises_with(discrete_stages=_stages_with("sat_z", lambda e: sp.Piecewise(
         (e.args[0][0], e.args[0][1]), (e.args[1][0] + law.z, True))))),
    ("z documented in rad (consistent sums, wrong committed unit)",
     premises_with(state_descriptions={**default.state_descriptions, "z": ("rad", "wrong unit")})),
    ("an angle compared with a speed, the angle a difference that is 0 at the test values (a computed 0 keeps "
     "its unit)", premises_with(discrete_stages=_stages_with("s_omega", lambda e: law.omega / sp.Max(
         sp.Abs(_theta_m - c.state("theta_prev")), sp.Symbol("omega_eps", real=True))))),
    ("a voltage times a speed added to a speed behind a Piecewise whose first branch is a literal 0",
     premises_with(discrete_stages=_stages_with("omega_mid", lambda e: e + sp.Piecewise(
         (0, law.z > 0), (c.state("u_prev"), True)) * law.omega))),
    ("a rad/V comparison inside a compound Piecewise condition",
     premises_with(discrete_stages=_stages_with("sat_z", lambda e: sp.Piecewise(
         (e.args[0][0], sp.And(e.args[0][1], _theta_m > c.state("u_prev"))), (e.args[1][0], True))))),
])
def test_discrete_step_units_check_every_branch_and_the_commits(reference_values: dict[str, float], reason: str,
                                                                premises: Premises) -> None:
    (obligation,) = [o for o in OBLIGATIONS if o.id == "units.discrete_step"]
    verdict = obligation.check(AuditContext(reference_values, premises))
    assert not verdict.passed, reason
