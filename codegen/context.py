"""The one rendering context: hardware values, derived constants and printed functions (acados-style).

Every template renders from the dictionary :func:`build_context` returns; nothing in a template computes.
The context is plain data (strings, numbers, lists), so it can be hashed and dumped for review.
"""

from __future__ import annotations

import copy
from importlib import metadata
from typing import Any

import mpmath
import sympy as sp

from seca.codegen.backends.c import fault as c_fault
from seca.codegen.backends.c.printer import CConfig, CPrinter
from seca.codegen.backends.numpy import fault as numpy_fault
from seca.codegen.backends.numpy.printer import NumpyPrinter
from seca.codegen.cse import Straightline, common_subexpressions
from seca.codegen.fault_machine import COUNTER_MAX
from seca.codegen.printing import STATE_PREFIX
from seca.derivation import controller, evaluation, exports, torque
from seca.derivation.cache import derived
from seca.derivation.controller import STATE_COMMIT, STATE_DESCRIPTIONS, STATE_FIELDS, reacquisition_stage
from seca.derivation.lyapunov import monitor_functions
from seca.derivation.safety import COUNT_CONSTANTS
from seca.hardware.checks import ValidationReport
from seca.hardware.fields import FIELDS, GAIN_FIELDS
from seca.hardware.file import Hardware

GENERATOR = "seca"
#: Digits used to compute derived constants before rounding them to the target precision.
CONSTANT_DIGITS = 50
#: the largest count of samples a parameter may hold (the C counters saturate there; 16-bit unsigned int)
COUNT_MAX = COUNTER_MAX


def generator_version() -> str:
    return metadata.version("seca-codegen")


def tool_versions() -> dict[str, str]:
    return {name: metadata.version(name) for name in ("sympy", "casadi", "jinja2", "numpy", "pint")}


def derived_constant_values(hardware: Hardware) -> dict[str, mpmath.mpf]:
    """Every derived constant at CONSTANT_DIGITS digits, from the hardware values taken as exact doubles."""
    values: dict[str, mpmath.mpf] = {}
    for constant in exports.derived_constants():
        value = evaluation.evaluate(constant.expression, hardware.values, CONSTANT_DIGITS)
        values[constant.name] = mpmath.mpf(str(value)) if value.is_real else mpmath.nan
    return values


def parameter_values(hardware: Hardware) -> dict[str, float]:
    """Every ``seca_params_t`` field as the double the generated code holds."""
    values = dict(hardware.values)
    values.update({name: float(value) for name, value in derived_constant_values(hardware).items()})
    return values


def _parameter_rows(hardware: Hardware, config: CConfig) -> list[dict[str, Any]]:
    values = parameter_values(hardware)
    rows = [
        {"name": spec.field, "unit": spec.unit, "equations": spec.equations, "kind": "hardware",
         "description": f"{spec.description} [{spec.qualified_key}, paper {spec.symbol}]"}
        for spec in FIELDS
    ]
    rows += [
        {"name": spec.field, "unit": spec.unit, "equations": spec.equations, "kind": "gain",
         "description": f"{spec.description} [controller.{spec.key}"
                        f"{', default' if spec.field in hardware.defaulted else ''}]"}
        for spec in GAIN_FIELDS
    ]
    rows += [
        {"name": c.name, "unit": c.unit, "equations": c.equations, "kind": "derived", "description": c.description}
        for c in exports.derived_constants()
    ]
    for row in rows:
        value = values[row["name"]]
        row["count"] = row["name"] in COUNT_CONSTANTS
        if row["count"]:  # a number of samples: an unsigned integer in C, an int in NumPy
            if not (value == int(value) and 0 <= value <= COUNT_MAX):
                raise ValueError(f"{row['name']}: {value!r} is not a count of samples in [0, {COUNT_MAX}]")
            row["c_type"], row["c_value"], row["py_value"] = "unsigned int", f"{int(value)}U", str(int(value))
        else:
            row["c_type"], row["c_value"], row["py_value"] = "seca_real_t", config.literal(value), repr(float(value))
    return rows


def controller_state_descriptions() -> dict[str, tuple[str, str]]:
    return STATE_DESCRIPTIONS


def controller_state_fields() -> tuple[str, ...]:
    return STATE_FIELDS


def sorted_equation_labels(labels: list[str]) -> list[str]:
    """Split "(4), (9)" style labels into single ones, dedupe, and sort them by equation number."""
    singles = {part.strip() for label in labels for part in label.split(",") if part.strip().startswith("(")}

    def key(label: str) -> tuple[int, str]:
        digits = "".join(ch for ch in label.split(")")[0] if ch.isdigit())
        return (int(digits) if digits else 0, label)

    return sorted(singles, key=key)


def _c_condition(argument: exports.Argument, printer: CPrinter) -> str:
    terms = [f"isfinite({argument.name})"]
    if argument.lower is not None:
        terms.append(f"{argument.name} >= {printer.doprint(argument.lower)}")
    if argument.upper is not None:
        terms.append(f"{argument.name} <= {printer.doprint(argument.upper)}")
    return " && ".join(terms)


def _rule_text(argument: exports.Argument) -> str:
    lower = "" if argument.lower is None else f"{argument.lower} <= "
    upper = "" if argument.upper is None else f" <= {argument.upper}"
    return f"{lower}{argument.name}{upper}" if (lower or upper) else f"{argument.name} finite"


def _py_bound(bound: sp.Expr | None, printer: NumpyPrinter) -> str:
    return "None" if bound is None else printer.doprint(bound)


def _printed(straight: Straightline, c_printer: CPrinter, py_printer: NumpyPrinter) -> dict[str, Any]:
    """A CSE'd expression as C and NumPy statement text: temporaries in order, then the value."""
    return {
        "operations": straight.operations,
        "c_temporaries": [(str(sym), c_printer.doprint(e)) for sym, e in straight.temporaries],
        "c_value": c_printer.doprint(straight.result),
        "py_temporaries": [(str(sym), py_printer.doprint(e)) for sym, e in straight.temporaries],
        "py_value": py_printer.doprint(straight.result),
    }


def _function_row(function: exports.ExportedFunction, c_printer: CPrinter, py_printer: NumpyPrinter,
                  config: CConfig) -> dict[str, Any]:
    straight: Straightline = common_subexpressions(function.expression)
    real_type = config.real_type
    uses_params = bool(function.expression.free_symbols & set(exports.parameter_symbols().values()))
    arguments = [
        {"name": a.name, "unit": a.unit, "description": a.description, "rule": _rule_text(a),
         "c_condition": _c_condition(a, c_printer),
         "py_lower": _py_bound(a.lower, py_printer), "py_upper": _py_bound(a.upper, py_printer)}
        for a in function.arguments
    ]
    bounded = any(a.lower is not None or a.upper is not None for a in function.arguments)
    return {
        "name": function.name,
        "c_name": f"seca_{function.name}",
        "title": function.title,
        "equations": function.equations,
        "unit": function.unit,
        "description": function.description,
        "arguments": arguments,
        "uses_params": uses_params or bounded,
        **_printed(straight, c_printer, py_printer),
        "real_type": real_type,
    }


def _stage_rows(c_printer: CPrinter, py_printer: NumpyPrinter) -> list[dict[str, Any]]:
    """The discrete controller step, stage by stage, each output CSE'd on its own (outputs use earlier ones)."""

    rows = []
    for stage in controller.discrete_stages():
        outputs = []
        for name, expression in stage.outputs:
            straight = common_subexpressions(expression, prefix=f"{name}_t")
            outputs.append({"name": name, **_printed(straight, c_printer, py_printer)})
        rows.append({"name": stage.name, "equations": stage.equations, "description": stage.description,
                     "outputs": outputs})
    return rows


def _reacquisition_rows(c_printer: CPrinter, py_printer: NumpyPrinter) -> list[dict[str, Any]]:
    """The state a re-acquisition resets (controller.reacquisition_stage), one CSE'd row per field; ``c_local``:
    the C step holds the field in a local ``state_<field>`` (read by the stages, or not committed), else its
    re-acquired value is never seen (the commit replaces it, the stages do not read it) and C skips it."""

    held = _reacquired_locals()
    return [{"name": name, "c_local": name in held,
             **_printed(common_subexpressions(e, prefix=f"{name}_t"), c_printer, py_printer)}
            for name, e in reacquisition_stage().outputs]


def _reacquired_locals() -> frozenset[str]:
    """The re-acquired state fields the C step keeps in locals, so that a re-acquiring sample writes the state
    only when it is accepted (no copy of the state to restore): those the stages read, and those the commit
    does not replace."""

    read = {symbol.name[len(STATE_PREFIX):] for stage in controller.discrete_stages()
            for _, expression in stage.outputs for symbol in expression.free_symbols
            if symbol.name.startswith(STATE_PREFIX)}
    committed = {field for field, _ in STATE_COMMIT}
    return frozenset(name for name, _ in controller.reacquisition_stage().outputs
                     if name in read or name not in committed)


def _torque_rows(c_printer: CPrinter, py_printer: NumpyPrinter) -> dict[str, Any]:
    """The torque layer (:mod:`seca.derivation.torque`): its stages, state, commit and initial state, printed."""
    stages = []
    for stage in torque.torque_stages():
        outputs = [{"name": name, **_printed(common_subexpressions(e, prefix=f"{name}_t"), c_printer, py_printer)}
                   for name, e in stage.outputs]
        stages.append({"name": stage.name, "equations": stage.equations, "description": stage.description,
                       "outputs": outputs})
    initial = [{"name": name, "c_value": c_printer.doprint(e), "py_value": py_printer.doprint(e)}
               for name, e in torque.torque_initial_state().items()]
    return {"stages": stages, "initial": initial,
            "fields": [{"name": name, "unit": unit, "description": text}
                       for name, (unit, text) in torque.TORQUE_STATE.items()],
            "inputs": [{"name": name, "unit": unit, "description": text}
                       for name, (unit, text) in torque.TORQUE_INPUTS.items()],
            "commit": [list(pair) for pair in torque.TORQUE_COMMIT]}


def _monitor_rows(c_printer: CPrinter, py_printer: NumpyPrinter) -> list[dict[str, Any]]:
    rows = []
    for function in monitor_functions():
        straight = common_subexpressions(function.expression, prefix="m")
        rows.append({"name": function.name, "equations": function.equations, "description": function.description,
                     "uses_truth": function.uses_truth, **_printed(straight, c_printer, py_printer)})
    return rows


@derived
def printed_relations(precision: str) -> tuple[list[dict[str, Any]], ...]:
    """The static functions, the stages of the step, the re-acquisition reset and the monitors, CSE'd and printed
    as C and NumPy text.

    Independent of the hardware (its numbers are parameters), so derived once and kept in the derivation cache
    (:mod:`seca.derivation.cache`); :func:`build_context` takes a copy.
    """
    names = frozenset(exports.parameter_symbols())
    config = CConfig(precision=precision, params=names)
    c_printer = CPrinter(config)
    stage_printer = CPrinter(CConfig(precision=precision, params=names, state_locals=_reacquired_locals()))
    py_printer = NumpyPrinter(names)
    functions = [_function_row(f, c_printer, py_printer, config) for f in exports.static_functions()]
    return (functions, _stage_rows(stage_printer, py_printer), _reacquisition_rows(c_printer, py_printer),
            _monitor_rows(c_printer, py_printer), _torque_rows(c_printer, py_printer))


def build_context(hardware: Hardware, report: ValidationReport, precision: str) -> dict[str, Any]:
    """Everything the templates need, as plain data."""
    names = frozenset(exports.parameter_symbols())
    config = CConfig(precision=precision, params=names)
    functions, stages, reacquisition, monitors, torque_layer = copy.deepcopy(printed_relations(precision))
    labels = ([f["equations"] for f in functions] + [c.equations for c in exports.derived_constants()]
              + [stage["equations"] for stage in stages])
    return {
        "generator": GENERATOR,
        "generator_version": generator_version(),
        "tools": tool_versions(),
        "hardware_name": hardware.source_name,
        "hardware_sha256": hardware.source_sha256,
        "precision": precision,
        "real_type": config.real_type,
        "nan": f"(({config.real_type})NAN)",
        "parameters": _parameter_rows(hardware, config),
        "functions": functions,
        "stages": stages,
        "reacquisition": reacquisition,
        "monitors": monitors,
        "torque": torque_layer,
        "state_fields": list(controller_state_fields()),
        "state_descriptions": {name: f"{text} [{unit}]" for name, (unit, text) in
                               controller_state_descriptions().items()},
        "commit": [list(pair) for pair in STATE_COMMIT],
        "fault": {"c": c_fault.printed(precision), "numpy": numpy_fault.printed()},
        "committed": ["u_star", *(local for _, local in STATE_COMMIT)],
        "equations": ", ".join(sorted_equation_labels(labels)),
        "checks": [
            {"name": c.name, "rule": c.rule, "value": f"{c.value:.6g}{'' if c.unit == '1' else ' ' + c.unit}",
             "passed": c.passed} for c in report.checks
        ],
    }
