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

#: the header's comment on each code of the enumerations (seca_controller.h.jinja), a line each; a code without one
#: has none
CODE_DOCS: dict[str, dict[str, tuple[str, ...]]] = {
    "status": {
        "OK": ("the sample was good: u is the control law's",),
        "HOLDING": ("the sample was rejected: u is the last command, held (fault_count <=", "fault_hold_samples)"),
        "OPEN": ("the safe state: -v_open for open_samples samples, then 0 V. Reached when",
                 "the hold has run out, or latched by a plausibility fault"),
        "REACQUIRED": ("the sample was good and re-acquired the position after a consistent track",),
    },
    "health": {
        "OK": ("status OK and no limit active",),
        "DEGRADED": ("still controlling: HOLDING, REACQUIRED, or a limit active (reason says which)",),
        "FAULT": ("the safe state (status OPEN); latched faults need seca_ctrl_clear_fault()",),
    },
    "reason": {
        "MEASUREMENT": ("theta_m not finite: rejected",),
        "REFERENCE": ("the reference not finite (rejected), or beyond its limits (limited:",
                      "theta_m_min..theta_m_max, +-omega_ref_max, +-accel_ref_max)"),
        "JUMP": ("theta_m moved more than jump_max per sample (twice the no-load speed):",
                 "rejected; with status REACQUIRED: the position was re-acquired"),
        "STATE": ("the sample would have made the state non-finite: rejected",),
        "STROKE": ("theta_m at or past a stroke limit: the voltage towards it is cut to 0",),
        "FROZEN": ("no count change for frozen_samples samples while the held voltage moved by",
                   "more than v_frozen: frozen encoder or stuck motor. Latched"),
    },
}


def code(value: Code) -> str:
    """The enumeration constant: ``SECA_STATUS_OPEN``."""
    return f"SECA_{value.enumeration.upper()}_{value.member}"


def value_of(value: Value, field: str) -> str:
    """A value as C, for ``field``: codes stored as unsigned int, a number in the field's type."""
    if isinstance(value, Code):
        return f"(unsigned int){code(value)}"
    if isinstance(value, Argument):
        return f"(unsigned int){value.name}"
    if isinstance(value, Param):
        return f"{'-' if value.negated else ''}p->{value.name}"
    return f"{value}U" if machine.FIELDS[field].kind == "count" else str(value)


def comparison(test: Compare) -> str:
    return f"c->{test.field} {test.op} {value_of(test.value, test.field)}"


def relation_right(item: Relation, precision: str) -> str:
    """The right side of a relation; the number 0 in the type of the field on the left (``0U`` for a counter)."""
    if item.right != 0:
        return operand(item.right, precision)
    return value_of(0, item.left.name) if isinstance(item.left, StateOf) else "0"


def operand(item: object, precision: str) -> str:
    """A term as the operand of an operator: an arithmetic one in parentheses (C's precedence made explicit, and
    right where a sum is a factor: ``a * (b + c)``)."""
    text = term(item, precision)
    return f"({text})" if isinstance(item, Binary) else text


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
        return f"{operand(item.left, precision)} {item.op} {operand(item.right, precision)}"
    if isinstance(item, Relation):
        return f"{operand(item.left, precision)} {item.op} {relation_right(item, precision)}"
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


def enumeration(name: str) -> list[str]:
    """The members of a C enumeration, ``SECA_STATUS_OK = 0,``, each with its comment (CODE_DOCS) in one column."""
    members = machine.CODES[name]
    heads = [f"{code(Code(name, member))} = {value}{',' if value < len(members) - 1 else ''}"
             for value, member in enumerate(members)]
    column = max(len(f"{code(Code(name, member))} = {value},") for value, member in enumerate(members)) + 1
    lines = []
    for head, member in zip(heads, members, strict=True):
        doc = CODE_DOCS[name].get(member, ())
        if not doc:
            lines.append(head)
            continue
        comment = [f"/**< {doc[0]}", *(" " * (column + 5) + line for line in doc[1:])]
        comment[-1] += " */"
        lines += [head.ljust(column) + comment[0], *comment[1:]]
    return lines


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
        "latch": statements(machine.LATCH),
        "hold_runs_out": comparison(machine.HOLD_RUNS_OUT),
        "holding": statement(holding),
        "health": health_lines(),
        "enumerations": {name: enumeration(name) for name in machine.CODES},
        "counter_max": f"0x{machine.COUNTER_MAX:X}U",
        "conditions": {name: term(item, precision) for name, item in machine.CONDITIONS.items()},
    }
