"""Each obligation fails on a wrong *generated* artefact, and exactly the obligations that check it fail.

The mutations change what codegen prints (the stages of the discrete step, the printed constants, the gains a
user supplies), never the audit's own derivation (route B). The registry test checks that route A and route B of
every obligation are different code paths: the declared callables differ and neither calls the other.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import subprocess
from collections.abc import Callable

import pytest
import sympy as sp

import support
from seca.audit import independent
from seca.audit.obligations.base import STATUSES, AuditContext, Obligation
from seca.audit.obligations.registry import OBLIGATIONS
from seca.audit.premises import Premises
from seca.derivation import law
from seca.derivation import symbols as s
from seca.derivation.defaults import load_hardware
from seca_command import seca_executable

#: the one CasADi trajectory check reads J_bar, p, q only (never the stages): left out of the mutation runs
SKIPPED = ("reduction.trajectories",)
#: conditions on the hardware's numbers against a constant bound: no route-B callable
CONDITIONS = ("static.no_self_locking",)


@pytest.fixture(scope="module")
def values() -> dict[str, float]:
    return dict(load_hardware(support.hardware_path("seca_reference.toml")).values)


@pytest.fixture(scope="module")
def correct() -> Premises:
    return Premises()


def failing(premises: Premises, values: dict[str, float]) -> set[str]:
    """The ids of the obligations (but SKIPPED) that fail on these premises and values."""
    context = AuditContext(values, premises)
    failed = set()
    for obligation in OBLIGATIONS:
        if obligation.id in SKIPPED:
            continue
        try:
            passed = obligation.check(context).passed
        except Exception:  # a crash is a failure, as in seca.audit.obligations.registry.run
            passed = False
        if not passed:
            failed.add(obligation.id)
    return failed


def with_output(premises: Premises, name: str, change: Callable[[sp.Expr], sp.Expr]) -> Premises:
    """The premises with one local of the generated step replaced by ``change(local)``."""
    stages, found = [], False
    for stage in premises.discrete_stages:
        outputs = []
        for local, expression in stage.outputs:
            if local == name:
                expression, found = change(expression), True
            outputs.append((local, expression))
        stages.append(dataclasses.replace(stage, outputs=tuple(outputs)))
    assert found, name
    return dataclasses.replace(premises, discrete_stages=tuple(stages))


def with_torque_output(premises: Premises, name: str, change: Callable[[sp.Expr], sp.Expr]) -> Premises:
    """The premises with one local of the generated torque step replaced by ``change(local)``."""
    stages = tuple(dataclasses.replace(stage, outputs=tuple((local, change(e) if local == name else e)
                                                            for local, e in stage.outputs))
                   for stage in premises.torque_stages)
    assert any(local == name for stage in stages for local, _ in stage.outputs), name
    return dataclasses.replace(premises, torque_stages=stages)


def with_constant(premises: Premises, name: str, change: Callable[[sp.Expr], sp.Expr]) -> Premises:
    constants = tuple((k[0], change(k[1]), *k[2:]) if k[0] == name else k for k in premises.controller_constants)
    return dataclasses.replace(premises, controller_constants=constants)


def real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def test_every_obligation_passes_on_the_correct_artefact(correct: Premises, values: dict[str, float]) -> None:
    assert failing(correct, values) == set()


#: mutation -> (what it changes on the generated side, the obligations that must fail and no other)
MUTATIONS: dict[str, tuple[Callable[[Premises], Premises], dict[str, float], set[str]]] = {
    "sign of r_hat's adaptation rate": (
        lambda p: with_output(p, "r_hat_new", lambda e: e.subs(real("epsilon_r"), -real("epsilon_r"))), {},
        {"theorem1.identity", "theorem1.composite"}),
    "sign of phi1_hat's composite (DOB) term": (
        lambda p: with_output(p, "phi1_hat_new", lambda e: e.subs(real("delta_1_dob"), -real("delta_1_dob"))),
        {}, {"theorem1.identity", "theorem1.composite"}),
    "phi0_hat's rate missing (the law without the offset adaptation)": (
        lambda p: with_output(p, "phi0_hat_new", lambda e: e.subs(real("delta_0"), 0)), {},
        {"theorem1.identity", "theorem1.composite"}),
    "a factor 2 on K in the generated law": (
        lambda p: with_output(p, "u_star", lambda e: e.subs(law.K, 2 * law.K)), {},
        {"control.closed_loop", "theorem1.identity", "theorem1.composite"}),
    "the generated sat(z) of the wrong sign": (
        lambda p: with_output(p, "sat_z", lambda e: -e), {}, {"theorem1.inequality"}),
    "a factor 2 in the printed Q coefficient a_q": (
        lambda p: dataclasses.replace(p, q_filter_coefficient=2 * p.q_filter_coefficient), {}, {"dob.filter"}),
    "the Euler coefficient T_s / tau_q for the ZOH one": (
        lambda p: dataclasses.replace(p, q_filter_coefficient=s.T_s / s.tau_q), {}, {"dob.filter"}),
    "the Q stage of omega_f with 1 - a_q": (
        lambda p: with_output(p, "omega_f_new", lambda e: e.subs(real("a_q"), 1 - real("a_q"))), {},
        {"dob.filter"}),
    "the projection bounds of phi0_hat swapped": (
        lambda p: with_output(p, "phi0_hat_new", lambda e: e.xreplace({real("phi0_max"): -real("phi0_max")})),
        {}, {"adaptation.projection_lemma"}),
    "phi2_hat's upper bound below the true phi2'": (
        lambda p: with_constant(p, "phi2_max", lambda e: e / 8), {}, {"adaptation.projection_lemma"}),
    "the generated gamma_w doubled": (
        lambda p: with_constant(p, "gamma_w", lambda e: 2 * e), {}, {"theorem2.tau_q"}),
    "the printed c3 = c1 c2 - p": (
        lambda p: dataclasses.replace(p, c3=real("c1") * real("c2") - real("p")), {}, {"theorem2.young"}),
    "the observer without the input inertia (T1)": (
        lambda p: with_torque_output(p, "T_c_raw", lambda e: e.subs(real("state_input_inertia"), 0)), {},
        {"torque.observer"}),
    "N_g dropped from mu of the torque ratio (T2)": (
        lambda p: with_torque_output(p, "mu_ratio", lambda e: e.subs(s.N_g, 1)), {}, {"torque.ratio"}),
    "the touch step over twice the torque gain (T4)": (
        lambda p: with_torque_output(p, "touch_new", lambda e: e.subs(real("touch_rate"), real("touch_rate") / 2)),
        {}, {"torque.target"}),
    "the touch step before first contact at touch_rate alone (T4)": (
        lambda p: with_torque_output(p, "touch_new", lambda e: e.subs(real("touch_search"), 1)), {},
        {"torque.target"}),
    "(T3)'s current without (T7)'s friction offset": (
        lambda p: with_torque_output(p, "rls_innovation", lambda e: e.subs(real("friction_d_new"), 0)), {},
        {"torque.regressions"}),
    "(T3)'s gear asymmetry of the wrong sign": (
        lambda p: with_torque_output(p, "rls_innovation",
                                     lambda e: e.subs(real("gear_asymmetry"), -real("gear_asymmetry"))), {},
        {"torque.regressions"}),
    "(T7) without its offset regressor": (
        lambda p: with_torque_output(p, "friction_innovation", lambda e: e.subs(real("state_friction_d"), 0)), {},
        {"torque.regressions"}),
    "(T6) without the winding's inductance": (
        lambda p: with_torque_output(p, "winding_y", lambda e: e.subs(s.L_m, 0)), {}, {"torque.regressions"}),
    "a locked pack asked for the request alone, no capacity margin (T5)": (
        lambda p: with_torque_output(p, "T_asked", lambda e: real("T_d")), {}, {"torque.target"}),
    "M below the worst-case friction bound": (lambda p: p, {"M_z": 0.02}, {"theorem1.switching_gain"}),
    "a DOB gain out of proportion (H2 broken)": (lambda p: p, {"epsilon_dob": 0.0}, {"theorem1.composite"}),
    "tau_q above tau_q*": (lambda p: p, {"tau_q": 5.0}, {"theorem2.tau_q"}),
}


@pytest.mark.parametrize("mutation", list(MUTATIONS))
def test_a_wrong_artefact_fails_exactly_its_obligations(correct: Premises, values: dict[str, float],
                                                        mutation: str) -> None:
    change, value_changes, expected = MUTATIONS[mutation]
    assert failing(change(correct), {**values, **value_changes}) == expected


def test_every_obligation_is_failed_by_some_mutation_here_or_in_test_audit() -> None:
    """The mutations above plus the premise breaks of tests/audit/test_audit.py cover every obligation."""
    import test_audit

    covered = set().union(*(expected for _, _, expected in MUTATIONS.values())) | set(test_audit.BREAKS)
    assert covered >= {o.id for o in OBLIGATIONS}


def _called_names(function: Callable[..., object]) -> set[str]:
    """The global names the function's code (and the code nested in it) refers to."""
    function = inspect.unwrap(function)
    code = getattr(function, "__code__", None)
    if code is None:  # a class: its methods
        return set().union(*(_called_names(m) for m in vars(function).values() if inspect.isfunction(m)))
    names, pending = set(), [code]
    while pending:
        current = pending.pop()
        names |= set(current.co_names)
        pending += [k for k in current.co_consts if inspect.iscode(k)]
    return names


def route_conflicts(obligation: Obligation) -> list[str]:
    """Why route A and route B of an obligation are not different code paths (empty when they are)."""
    problems = []
    if not obligation.route_a or not obligation.route_b or obligation.status not in STATUSES:
        problems.append("routes or status not stated")
    if not obligation.calls_b and obligation.id not in CONDITIONS:
        problems.append("route B has no callable")
    route_a = {inspect.unwrap(f) for f in obligation.calls_a}
    route_b = {inspect.unwrap(f) for f in obligation.calls_b}
    if route_a & route_b:
        problems.append("the same function on both sides")
    for mine, other, side in ((route_a, route_b, "A"), (route_b, route_a, "B")):
        for function in mine:
            called = {f.__name__ for f in other} & _called_names(function)
            if called:
                problems.append(f"route {side}'s {function.__name__} calls {sorted(called)}")
    return problems


@pytest.mark.parametrize("obligation", OBLIGATIONS, ids=[o.id for o in OBLIGATIONS])
def test_route_a_and_route_b_are_different_code_paths(obligation: Obligation) -> None:
    assert route_conflicts(obligation) == []


def test_the_code_path_check_can_fail() -> None:
    """Declared routes that share a function, or where one calls the other, are caught."""
    (template,) = [o for o in OBLIGATIONS if o.id == "static.reaction_stiffness"]
    calls_other = dataclasses.replace(template, calls_a=(independent.reaction_stiffness_from_layer,),
                                      calls_b=(independent.plate_layer,))
    same = dataclasses.replace(template, calls_b=template.calls_a)
    unstated = dataclasses.replace(template, route_b="")
    assert all(route_conflicts(o) for o in (calls_other, same, unstated))


def test_route_b_never_imports_the_generated_side() -> None:
    """audit/independent.py imports the model (1)-(10) and the symbols, never the controller, gains or exports."""
    tree = ast.parse(inspect.getsource(independent))
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom | ast.Import)
                for alias in node.names}
    # `derived` is the derivation cache's memo decorator: it computes nothing and shares no derivation code
    assert imported == {"annotations", "sympy", "full_model", "symbols", "derived"}


def _hardware_with(tmp_path, replacement: str):
    text = support.hardware_path("seca_reference.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("tau_q = 0.016", replacement))
    return path


@pytest.mark.slow
@pytest.mark.parametrize(("replacement", "obligation"), [("tau_q = 0.016\nM = 0.02", "theorem1.switching_gain"),
                                                         ("tau_q = 5.0", "theorem2.tau_q")])
def test_a_user_gain_that_breaks_a_condition_fails_audit_and_generate(tmp_path, replacement: str,
                                                                      obligation: str) -> None:
    """tau_q = 5 s is beyond the plausible range as well: --allow-implausible lets the audit see it."""
    hardware = _hardware_with(tmp_path, replacement)
    flags = ["--allow-implausible"]
    audit = subprocess.run([seca_executable(), "audit", "--hardware", str(hardware), *flags], capture_output=True,
                           text=True, timeout=600, check=False)
    assert audit.returncode == 1 and obligation in audit.stderr, audit.stderr
    out = tmp_path / "out"
    generate = subprocess.run([seca_executable(), "generate", "--hardware", str(hardware), "--out", str(out), *flags],
                              capture_output=True, text=True, timeout=600, check=False)
    assert generate.returncode == 2 and not out.exists()
    assert obligation in generate.stderr.splitlines()[0] and "Traceback" not in generate.stderr
