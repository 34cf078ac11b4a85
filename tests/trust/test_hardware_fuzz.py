"""A fuzzer of hardware files (hypothesis): mutations of the reference file through the whole trust boundary.

Each example applies one to three mutations to the reference text (a value replaced by a huge, tiny, negative,
zero, NaN or infinite number, a huge integer, a quantity string with a random or hostile unit, a decimal comma,
an exponent tower, a long or random string, a wrong type, a deeply nested array; a key removed; an unknown key or
section added) and runs ``parse_hardware`` + ``validate`` (double and float). The properties:

- nothing but a :class:`HardwareError` escapes, and its message is one line that starts with the key it names
  and echoes at most :data:`ECHO_LIMIT` characters of any input string;
- no file takes longer than :data:`PER_FILE_S` (parse + both validations);
- an accepted file has finite hardware values and finite derived constants, computed independently of the
  validation by the code generator's own 50-digit evaluation (``derived_constant_values``), and a file accepted
  for ``float`` fits float32 (no overflow, no subnormal);
- for a bounded subset, the full ``generate_files`` either generates (and then no C literal is inf or NaN) or
  refuses with a HardwareError.

The budget (max_examples) keeps the module under a minute on the 2-core CI machine; docs/hardware.md has the
counts of the last run.
"""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from hardware_text import REFERENCE, REFERENCE_TEXT, add_line, remove_key, set_value
from seca.audit.rules import validate
from seca.codegen.context import derived_constant_values
from seca.derivation.defaults import parse_hardware
from seca.errors import HardwareError
from seca.hardware.fields import FIELDS, PLAUSIBLE, implausible_allowed
from seca.hardware.file import Hardware
from seca.hardware.plausible import in_range_unit
from seca.pipeline.generate import generate_files

#: wall time allowed for one file (parse + validate in double and float); typical is 0.2-0.3 s
PER_FILE_S = 3.0
#: a refusal may echo a few more characters than seca.hardware.file.ECHO_CHARS (the quotes of its repr)
ECHO_LIMIT = 62
KEYS = tuple((spec.section, spec.key) for spec in FIELDS)
GAIN_KEYS = ("lambda", "K", "M", "sigma", "tau_omega", "epsilon", "delta_2_dob")
FLOAT32 = np.finfo(np.float32)

EXTREME_NUMBERS = ("0.0", "-0.0", "5e-324", "1e-308", "1e-300", "1e-30", "1e30", "1e300", "1e308",
                   "1.7976931348623157e308", "-1e308", "-1.0", "nan", "inf", "-inf", "1" + "0" * 400,
                   "-" + "9" * 30, "0")
NUMBER_TEXTS = ("1", "0.6", "1,5", "2,5", "10**400", "9**9**9", "1e400", "1e-400", ".5", "-0", "5e-324", "1e308",
                "1_000", "0x10", "1e99999", "", "nan", "inf", "(1", "1/0")
UNIT_TEXTS = ("ohm", "mH", "kg", "deg", "rad", "kN/mm", "N m/rad", "kg m^2", "V s/rad", "ms", "mm", "furlongz",
              "m^9^9", "m**99", "(((m)))", "((m))", "/ s", "1/s", "", "N*m*s/rad", "µs", "m**-2", "kg m**2/s**2/rad")


def toml_string(text: str) -> str:
    """A TOML basic string holding ``text`` (JSON's escapes are TOML's; TOML also escapes DEL)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_float(value: float) -> str:
    return {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan" if math.isnan(value) else repr(value))


#: text without lone surrogates (which TOML cannot hold: a few are kept through EXTREME strings below)
texts = st.text(alphabet=st.characters(exclude_categories=["Cs"]), max_size=200)
quantity_strings = st.builds(lambda number, sep, unit: toml_string(f"{number}{sep}{unit}"),
                             st.sampled_from(NUMBER_TEXTS) | st.floats().map(repr), st.sampled_from((" ", "", "  ")),
                             st.sampled_from(UNIT_TEXTS))
values = st.one_of(
    st.sampled_from(EXTREME_NUMBERS),
    st.floats(allow_nan=True, allow_infinity=True).map(toml_float),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    quantity_strings,
    texts.map(toml_string),
    st.integers(min_value=61, max_value=5000).map(lambda n: toml_string("1" * n + " mm")),
    st.integers(min_value=1, max_value=3000).map(lambda n: "[" * n + "]" * n),
    st.sampled_from(("true", "[1.0, 2.0]", "{ a = 1.0 }", "1979-05-27", '""', "'0.6 ohm'", '"0.6 ohm"', '"\\ud800"',
                     '"1\\u00a0ohm"', '"0.6 ohm\\n[motor]"')),
)


def scaled(reference: float | str, factor: str) -> str:
    """The reference value (a number, or a string "number unit") times ``factor``, as TOML."""
    if isinstance(reference, str):
        number, unit = reference.split(maxsplit=1)
        return toml_string(f"{float(number) * float(factor)!r} {unit}")
    return repr(reference * float(factor))


@dataclass(frozen=True)
class Mutation:
    kind: str
    section: str
    key: str
    value: str

    def apply(self, text: str) -> str:
        if self.kind == "set":
            return set_value(text, self.section, self.key, self.value)
        if self.kind == "scale":  # a plausible edit: the reference value times a factor
            return set_value(text, self.section, self.key, scaled(REFERENCE[self.section][self.key], self.value))
        if self.kind == "gain":
            return add_line(text, "controller", f"{self.key} = {self.value}")
        if self.kind == "remove":
            return remove_key(text, self.section, self.key)
        if self.kind == "extra key":
            return add_line(text, self.section, f"{toml_string(self.key)} = {self.value}")
        return text + f"\n[{toml_string(self.key)}]\nx = {self.value}\n"  # extra section


mutations = st.one_of(
    st.builds(lambda sk, v: Mutation("set", *sk, v), st.sampled_from(KEYS), values),
    st.builds(lambda sk, f: Mutation("scale", *sk, repr(f)), st.sampled_from(KEYS), st.floats(0.3, 3.0)),
    st.builds(lambda k, v: Mutation("gain", "controller", k, v), st.sampled_from(GAIN_KEYS), values),
    st.builds(lambda sk: Mutation("remove", *sk, ""), st.sampled_from(KEYS)),
    st.one_of(  # one branch for both, so that unknown names are not most of the examples
        st.builds(lambda s, k, v: Mutation("extra key", s, k, v), st.sampled_from(("motor", "plate", "controller")),
                  texts.filter(bool), values),
        st.builds(lambda k, v: Mutation("extra section", "", k, v), texts.filter(bool), values)),
)


def mutated_file(chosen: list[Mutation]) -> str:
    text = REFERENCE_TEXT
    for mutation in chosen:
        try:
            text = mutation.apply(text)
        except AssertionError:  # the key was removed by an earlier mutation: skip this one
            continue
    return text


def long_inputs(chosen: list[Mutation]) -> list[str]:
    """The strings of the file that a refusal must not echo whole (longer than the echo limit)."""
    pieces = [m.key for m in chosen] + [m.value for m in chosen]
    return [piece for piece in pieces if len(piece) > ECHO_LIMIT + 2]


def assert_finite_and_representable(hardware: Hardware, float_passed: bool) -> None:
    """The independent check of an accepted file: the generator's own 50-digit derived constants."""
    derived = {name: float(value) for name, value in derived_constant_values(hardware).items()}
    for name, value in {**hardware.values, **derived}.items():
        assert math.isfinite(value), f"accepted file with non-finite {name} = {value}"
        if float_passed and value != 0.0:
            assert FLOAT32.tiny <= abs(value) <= FLOAT32.max, f"accepted for float with {name} = {value}"


def run_boundary(text: str, chosen: list[Mutation], allow_implausible: bool) -> str:
    """parse + validate in both precisions under the properties of the module docstring; the outcome."""
    start = time.perf_counter()
    try:
        with implausible_allowed(allow_implausible):
            hardware = parse_hardware(text, "fuzz.toml")
            reports = {precision: validate(hardware, precision) for precision in ("double", "float")}
    except HardwareError as error:
        message = str(error)
        assert "\n" not in message and "\r" not in message
        assert message.startswith(f"{error.key}: ") and f"(rule: {error.rule})" in message
        for piece in long_inputs(chosen):
            assert piece[: ECHO_LIMIT + 1] not in message, f"the refusal echoes {len(piece)} characters"
        outcome = f"refused: {error.rule}"
    else:
        double = reports["double"]
        outcome = "accepted" if double.passed else f"refused by validate: {double.blocking()[0].rule}"
        if double.passed:
            assert_finite_and_representable(hardware, reports["float"].passed)
    elapsed = time.perf_counter() - start
    assert elapsed < PER_FILE_S, f"{elapsed:.2f} s for one file"
    return outcome


FUZZ_SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ_SETTINGS
@given(st.lists(mutations, min_size=1, max_size=3))
def test_mutated_files_are_accepted_or_refused_in_one_line(chosen: list[Mutation]) -> None:
    event(run_boundary(mutated_file(chosen), chosen, allow_implausible=False))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.builds(lambda sk, v: Mutation("set", *sk, v), st.sampled_from(KEYS),
                          st.sampled_from(EXTREME_NUMBERS) | st.floats(min_value=1e-320, max_value=1e308).map(repr)),
                min_size=1, max_size=2))
def test_extreme_values_with_implausible_allowed_never_give_a_non_finite_constant(chosen: list[Mutation]) -> None:
    """With --allow-implausible the ranges do not stop extremes: the representability rule must."""
    event(run_boundary(mutated_file(chosen), chosen, allow_implausible=True))


NON_FINITE_LITERAL = re.compile(r"\b(inf|nan|INFINITY)\b|1e\+?[34]\d\d")


def edge_values() -> list[tuple[str, str, str]]:
    """(section, key, TOML value) at each end of each plausible range and one decade beyond it (0 stays 0)."""
    cases = []
    for spec in FIELDS:
        plausible = PLAUSIBLE[spec.qualified_key]
        per_si = in_range_unit(spec, 1.0)
        for edge in (plausible.low / 10, plausible.low, plausible.high, plausible.high * 10):
            cases.append((spec.section, spec.key, repr(edge / per_si)))
    return cases


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=st.sampled_from(edge_values()))
def test_generate_files_at_and_beyond_the_range_edges_generates_or_refuses(
        case: tuple[str, str, str], tmp_path_factory: pytest.TempPathFactory) -> None:
    """A bounded subset through the whole pipeline: no exception but HardwareError, no non-finite literal."""
    section, key, value = case
    path = Path(tmp_path_factory.mktemp("fuzz")) / "fuzz.toml"
    path.write_text(set_value(REFERENCE_TEXT, section, key, value), encoding="utf-8")
    try:
        with implausible_allowed(True):
            generation = generate_files(path, "double", unaudited=True)
    except HardwareError as error:
        assert "\n" not in str(error)
        event(f"refused: {error.rule}")
        return
    event("generated")
    source = generation.files["c/seca_controller.c"].decode()
    literals = [line for line in source.splitlines() if NON_FINITE_LITERAL.search(line) and "NAN)" not in line]
    assert literals == []


def test_the_independent_check_can_fail() -> None:
    """Controls: the property's check rejects a NaN derived constant and a float-subnormal value, not the reference."""
    reference = parse_hardware(REFERENCE_TEXT)
    assert_finite_and_representable(reference, float_passed=True)
    no_viscous = Hardware({**reference.values, "b_viscous_m": 0.0, "b_viscous_a": 0.0}, "x", "0")  # gamma_w = NaN
    with pytest.raises(AssertionError, match="non-finite gamma_w"):
        assert_finite_and_representable(no_viscous, float_passed=False)
    tiny = Hardware({**reference.values, "R_c": 1e-308}, "x", "0")
    assert_finite_and_representable(tiny, float_passed=False)
    with pytest.raises(AssertionError, match="accepted for float with R_c"):
        assert_finite_and_representable(tiny, float_passed=True)
    assert long_inputs([Mutation("set", "motor", "R_m", '"' + "8" * 100 + '"')]) != []
