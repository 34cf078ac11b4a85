"""The fault state machine (seca.codegen.fault_machine) as C statements on the controller ``c`` and the
parameters ``p``, for ``seca_controller.c.jinja``: ``c->status = (unsigned int)SECA_STATUS_OPEN;``, a count as
``seca_ctrl_count(&c->open_count);`` (saturating), a choice as a conditional expression.
"""

from __future__ import annotations

from typing import Any

from seca.codegen import fault_machine as machine
from seca.codegen.fault_machine import (
    Abs,
    AllOf,
    AnyOf,
    Argument,
    Binary,
    Choose,
    Code,
    Compare,
    Count,
    Literal,
    Local,
    Not,
    Param,
    Relation,
    Set,
    Statement,
    StateOf,
    Value,
)

BACKEND = "c"


def code(value: Code) -> str:
    """The enumeration constant: ``SECA_STATUS_OPEN``."""
    return f"SECA_{value.enumeration.upper()}_{value.member}"


def value_of(value: Value, field: str) -> str:
    """A value as C, for ``field``: codes stored as unsigned int, the number 0 in the field's type."""
    if isinstance(value, Code):
        return f"(unsigned int){code(value)}"
    if isinstance(value, Argument):
        return f"(unsigned int){value.name}"
    if isinstance(value, Param):
        return f"{'-' if value.negated else ''}p->{value.name}"
    if value != 0:
        raise ValueError(f"{field}: only 0 is a number the fault machine sets")
    return "0U" if machine.FIELDS[field].kind == "count" else "0"


def comparison(test: Compare) -> str:
    return f"c->{test.field} {test.op} {value_of(test.value, test.field)}"


def term(item: object, precision: str) -> str:
    """A term or condition of :data:`~seca.codegen.fault_machine.CONDITIONS` as C (``fabsf`` in float)."""
    if isinstance(item, StateOf):
        return f"c->{item.name}"
    if isinstance(item, Param):
        return value_of(item, "")
    if isinstance(item, Local):
        return item.name
    if isinstance(item, Literal):
        return item.c
    if isinstance(item, Abs):
        return f"fabs{'f' if precision == 'float' else ''}({term(item.term, precision)})"
    if isinstance(item, Binary):
        return f"{term(item.left, precision)} {item.op} {term(item.right, precision)}"
    if isinstance(item, Relation):
        right = (value_of(0, item.left.name) if isinstance(item.left, StateOf) else "0") if item.right == 0 \
            else term(item.right, precision)
        return f"{term(item.left, precision)} {item.op} {right}"
    if isinstance(item, Not):
        return f"!({term(item.relation, precision)})"
    if isinstance(item, AnyOf | AllOf):
        joint = " || " if isinstance(item, AnyOf) else " && "
        return joint.join(term(relation, precision) for relation in item.relations)
    raise TypeError(f"not a term of the fault machine: {item!r}")


def statement(item: Statement) -> str:
    """One statement as a C line (no indentation), its note as a comment after it."""
    if isinstance(item, Count):
        text = f"seca_ctrl_count(&c->{item.field});"
    elif isinstance(item, Choose):
        text = (f"c->{item.field} = ({comparison(item.test)}) ? {value_of(item.then, item.field)} : "
                f"{value_of(item.otherwise, item.field)};")
    else:
        text = f"c->{item.field} = {value_of(item.value, item.field)};"
    comment = machine.note(item, BACKEND)
    return f"{text} /* {comment} */" if comment else text


def statements(items: tuple[Statement, ...]) -> list[str]:
    return [statement(item) for item in machine.for_backend(items, BACKEND)]


def health_lines() -> list[str]:
    """The body of seca_ctrl_health: a test per health, the first that holds wins, else the last health."""
    lines: list[str] = []
    for member, tests in machine.HEALTH:
        result = f"return {code(Code('health', member))};"
        if not tests:
            lines.append(result)
            continue
        lines += [f"if ({' || '.join(comparison(test) for test in tests)}) {{", f"    {result}", "}"]
    return lines


def printed(precision: str) -> dict[str, Any]:
    """Every action of the fault machine as C lines (the template indents them), its conditions as C expressions."""
    holding: Set = machine.HOLDING
    return {
        "init": statements(machine.INIT),
        "clear_fault": statements(machine.CLEAR_FAULT),
        "safe": statements(machine.SAFE),
        "reject": statements(machine.REJECT),
        "hold_runs_out": comparison(machine.HOLD_RUNS_OUT),
        "holding": statement(holding),
        "health": health_lines(),
        "counter_max": f"0x{machine.COUNTER_MAX:X}U",
        "conditions": {name: term(item, precision) for name, item in machine.CONDITIONS.items()},
    }
