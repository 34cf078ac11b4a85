"""The fault state machine described once (seca.codegen.fault_machine) and printed by both backends: every action
and condition reaches both, on the fields each backend keeps, and the printed forms are the ones the templates
expect (the generated files themselves are compared byte for byte by tests/pipeline)."""

from __future__ import annotations

import pytest

from seca.codegen import fault_machine as machine
from seca.codegen.backends.c import fault as c_fault
from seca.codegen.backends.numpy import fault as numpy_fault


def test_every_statement_and_condition_names_a_known_field() -> None:
    statements = [*machine.INIT, *machine.CLEAR_FAULT, *machine.SAFE, *machine.REJECT, *machine.LATCH,
                  machine.HOLDING]
    assert {s.field for s in statements} <= set(machine.FIELDS)
    for _, tests in machine.HEALTH:
        assert {t.field for t in tests} <= set(machine.FIELDS)


def test_init_sets_every_field_but_the_derivations() -> None:
    assert [s.field for s in machine.INIT] == [name for name in machine.FIELDS if name != "u_prev"]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_both_backends_print_every_action_and_condition(precision: str) -> None:
    c, numpy = c_fault.printed(precision), numpy_fault.printed()
    shared = {"init", "clear_fault", "safe", "reject", "latch", "hold_runs_out", "holding", "health", "counter_max",
              "conditions"}
    assert shared <= set(c) and shared <= set(numpy)
    assert set(c["conditions"]) == set(numpy["conditions"]) == set(machine.CONDITIONS)
    assert ("fabsf(" in c["conditions"]["jump"]) == (precision == "float")


def test_a_c_only_field_stays_out_of_numpy() -> None:
    numpy_text = "\n".join(numpy_fault.printed()["init"])
    assert "mode_rejections" in "\n".join(c_fault.printed("double")["init"])
    assert "mode_rejections" not in numpy_text


def test_the_health_tests_the_same_fields_in_both() -> None:
    c_lines, numpy_lines = c_fault.printed("double")["health"], numpy_fault.printed()["health"]
    for _, tests in machine.HEALTH:
        for test in tests:
            assert any(f"c->{test.field} {test.op}" in line for line in c_lines)
            assert any(f"st.{test.field} {test.op}" in line for line in numpy_lines)


def test_every_code_has_one_c_constant_and_one_numpy_constant() -> None:
    numpy_constants = "\n".join(numpy_fault.printed()["constants"])
    for enumeration, members in machine.CODES.items():
        c_lines = c_fault.enumeration(enumeration)
        for value, member in enumerate(members):
            assert any(line.startswith(f"SECA_{enumeration.upper()}_{member} = {value}") for line in c_lines)
            assert f"{enumeration.upper()}_{member}" in numpy_constants


def test_a_long_list_wraps_before_the_limit() -> None:
    names = [f"NAME_{i}" for i in range(40)]
    lines = numpy_fault.wrapped(8, "(", names, ") = range(40)")
    assert len(lines) > 1 and all(8 + len(line) <= numpy_fault.WRAP_AT for line in lines)
    assert " ".join(line.strip() for line in lines) == "(" + ", ".join(names) + ") = range(40)"


def test_an_unknown_code_or_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="no member"):
        machine.Code("status", "BROKEN")
    with pytest.raises(ValueError, match="kind"):
        machine.Field("x", "complex")
