"""The fault state machine (seca.codegen.fault_machine) as NumPy, for ``seca_controller.py.jinja``: the state's
fields as arrays (``np.zeros(shape, dtype=np.int64)``), an action on the controllers of a mask as
``st.open_count = np.where(entering, np.minimum(st.open_count + 1, _COUNTER_MAX), st.open_count)``.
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
    Field,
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

BACKEND = "numpy"
#: where a generated list of names wraps (short of the 120 columns of a line, as the module was laid out by hand)
WRAP_AT = 110


def code(value: Code) -> str:
    """The module constant: ``STATUS_OPEN``."""
    return f"{value.enumeration.upper()}_{value.member}"


def value_of(value: Value, field: str) -> str:
    """A value as NumPy, for ``field``: codes by name, a number as a float for a real field."""
    if isinstance(value, Code):
        return code(value)
    if isinstance(value, Argument):
        return value.name
    if isinstance(value, Param):
        return f"{'-' if value.negated else ''}params.{value.name}"
    return f"{float(value)!r}" if machine.FIELDS[field].kind == "real" else str(value)


def comparison(test: Compare) -> str:
    return f"st.{test.field} {test.op} {value_of(test.value, test.field)}"


def operand(item: object) -> str:
    """A term as the operand of an operator: an arithmetic one in parentheses (``a * (b + c)``)."""
    text = term(item)
    return f"({text})" if isinstance(item, Binary) else text


def term(item: object) -> str:
    """A term or condition of :data:`~seca.codegen.fault_machine.CONDITIONS` as NumPy (elementwise ``~ | &``)."""
    if isinstance(item, StateOf):
        return f"st.{item.name}"
    if isinstance(item, Param):
        return value_of(item, "")
    if isinstance(item, Local):
        return item.name
    if isinstance(item, Literal):
        return item.numpy
    if isinstance(item, Abs):
        return f"np.abs({term(item.term)})"
    if isinstance(item, Binary):
        return f"{operand(item.left)} {item.op} {operand(item.right)}"
    if isinstance(item, Relation):
        return f"{term(item.left)} {item.op} {'0' if item.right == 0 else term(item.right)}"
    if isinstance(item, Not):
        return f"~({term(item.relation)})"
    if isinstance(item, AnyOf | AllOf):
        joint = " | " if isinstance(item, AnyOf) else " & "
        return joint.join(f"({term(relation)})" for relation in item.relations)
    raise TypeError(f"not a term of the fault machine: {item!r}")


def wrapped(indent: int, opener: str, items: list[str], closer: str) -> list[str]:
    """``opener`` + the items joined by ", " + ``closer``, broken before an item that would pass WRAP_AT (at
    ``indent``); a continuation starts under the first item. Lines without the indentation."""
    lines, current, fresh = [], opener, True
    for index, item in enumerate(items):
        piece = item + ("," if index < len(items) - 1 else closer)
        candidate = current + ("" if fresh else " ") + piece
        if not fresh and indent + len(candidate) > WRAP_AT:
            lines.append(current)
            candidate = " " * len(opener) + piece
        current, fresh = candidate, False
    lines.append(current)
    return lines


def constants(enumeration: str) -> list[str]:
    """The module constants of an enumeration, one line (``A, B = 0, 1``) where it fits, else ``(A, B) = range(n)``."""
    names = [code(Code(enumeration, member)) for member in machine.CODES[enumeration]]
    line = f"{', '.join(names)} = {', '.join(str(value) for value in range(len(names)))}"
    return [line] if len(line) <= WRAP_AT else wrapped(0, "(", names, f") = range({len(names)})")


def masked(item: Statement, mask: str) -> list[str]:
    """One statement on the controllers of ``mask`` (the others keep their value), its note as a comment."""
    def where(value: str) -> str:
        return f"st.{item.field} = np.where({mask}, {value}, st.{item.field})"

    if isinstance(item, Count):
        lines = [where(f"np.minimum(st.{item.field} + 1, _COUNTER_MAX)")]
    elif isinstance(item, Choose):
        lines = [f"{item.local} = np.where({comparison(item.test)}, {value_of(item.then, item.field)}, "
                 f"{value_of(item.otherwise, item.field)})", where(item.local)]
    else:
        lines = [where(value_of(item.value, item.field))]
    comment = machine.note(item, BACKEND)
    return [*lines[:-1], f"{lines[-1]}  # {comment}"] if comment else lines


def action(items: tuple[Statement, ...], mask: str) -> list[str]:
    return [line for item in machine.for_backend(items, BACKEND) for line in masked(item, mask)]


def _rest_value(item: Set) -> int:
    """The number a reset sets (a code's value); an unmasked reset sets nothing but a number or a code."""
    if isinstance(item.value, Code):
        return item.value.value
    if not isinstance(item.value, int):
        raise TypeError(f"{item.field}: an array is reset to a number or a code, not {item.value!r}")
    return item.value


def _integer_zero(item: Set) -> bool:
    """A reset to the integer 0 (a counter, or a code not spelled by name): one of the zeros of a loop."""
    field: Field = machine.FIELDS[item.field]
    return field.kind in ("count", "status", "reason") and not field.named_in_numpy and _rest_value(item) == 0


def _array(item: Set, shape: str) -> str:
    """The array a reset sets: zeros of the field's type, or the code by name."""
    field = machine.FIELDS[item.field]
    if _rest_value(item) != 0:
        raise ValueError(f"{item.field}: the state is reset to zeros or a code, not {item.value!r}")
    if field.kind == "real":
        return f"np.zeros({shape})"
    if field.kind == "flag":
        return f"np.zeros({shape}, dtype=bool)"
    if isinstance(item.value, Code) and field.named_in_numpy:
        return f"np.full({shape}, {code(item.value)}, dtype=np.int64)"
    return f"np.zeros({shape}, dtype=np.int64)"


def _loop(names: list[str], owner: str, shape: str, indent: int) -> list[str]:
    quoted = [f'"{name}"' for name in names]
    return [*wrapped(indent, "for name in (", quoted, "):"),
            f"    setattr({owner}, name, np.zeros({shape}, dtype=np.int64))"]


def resets(items: tuple[Set, ...], owner: str, shape: str, indent: int, zeros_first: bool) -> list[str]:
    """Unmasked resets of fields of ``owner`` to arrays of ``shape``. The integer zeros go through one loop:
    ``zeros_first``, all of them before the other fields; else each run of two or more where it stands."""
    kept = [item for item in machine.for_backend(items, BACKEND) if isinstance(item, Set)]

    def single(item: Set) -> str:
        return f"{owner}.{item.field} = {_array(item, shape)}"

    if zeros_first:
        zeros = [item.field for item in kept if _integer_zero(item)]
        return [*_loop(zeros, owner, shape, indent), *(single(item) for item in kept if not _integer_zero(item))]
    lines: list[str] = []
    run: list[Set] = []
    for item in [*kept, None]:
        if item is not None and _integer_zero(item):
            run.append(item)
            continue
        lines += _loop([r.field for r in run], owner, shape, indent) if len(run) > 1 else [single(r) for r in run]
        run = []
        if item is not None:
            lines.append(single(item))
    return lines


def health_lines() -> list[str]:
    """The body of Controller.health: a mask per health, the first that holds wins, else the last health."""
    tested = [(member, checks) for member, checks in machine.HEALTH if checks]
    lines = [f"{member.lower()} = {' | '.join(f'({comparison(test)})' for test in checks)}"
             for member, checks in tested]
    nested = code(Code("health", next(member for member, checks in machine.HEALTH if not checks)))
    for member, _ in reversed(tested):
        nested = f"np.where({member.lower()}, {code(Code('health', member))}, {nested})"
    return [*lines, f"return {nested}[()]"]


def printed() -> dict[str, Any]:
    """Every action of the fault machine as NumPy lines (the template indents them)."""
    holding: Set = machine.HOLDING
    return {
        "constants": [line for name in machine.CODES for line in constants(name)],
        "init": resets(machine.INIT, "self", "shape", 8, zeros_first=False),
        "clear_fault": resets(machine.CLEAR_FAULT, "st", "self._shape", 8, zeros_first=True),
        "safe": action(machine.SAFE, "entering"),
        "reject": action(machine.REJECT, "rejected"),
        "latch": action(machine.LATCH, "frozen"),
        "hold_runs_out": comparison(machine.HOLD_RUNS_OUT),
        "holding": value_of(holding.value, holding.field),
        "health": health_lines(),
        "counter_max": f"0x{machine.COUNTER_MAX:X}",
        "conditions": {name: term(item) for name, item in machine.CONDITIONS.items()},
    }
