"""The fast paths of issue 11 give the answers of the slow ones: evaluation.evaluate by lambdify (against
substitution + evalf and against hand formulas at 120 digits), the gains' keys without the derivation, and the
once-per-process results (callers get copies where the result is mutable)."""

from __future__ import annotations

import os
import subprocess
import sys

import mpmath
import pytest
import sympy as sp

import support
from seca.derivation import evaluation, exports, gains, law, reduction, time_scales
from seca.derivation import symbols as s
from seca.derivation.defaults import load_hardware


def validation_expressions() -> list[sp.Expr]:
    """What seca.audit.rules and the audit gate evaluate besides the derived constants."""
    return [time_scales.electrical_pole_rate(), time_scales.mechanical_pole_rate(), time_scales.plate_mode_rate(),
            reduction.xi(s.mu_max), reduction.xi(s.mu_min), s.beta, gains.high_frequency_disturbance(),
            sp.Symbol("K_z", real=True) / reduction.reduced_model().J_bar]


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
@pytest.mark.parametrize("digits", [30, 50])
def test_evaluate_agrees_with_substitution(hardware: str, digits: int) -> None:
    """Within one unit of the last digit of substitution + evalf, and the same double."""
    values = load_hardware(support.hardware_path(hardware)).values
    expressions = [c.expression for c in exports.derived_constants()] + validation_expressions()
    for expression in expressions:
        fast = evaluation.evaluate(expression, values, digits)
        slow = evaluation._evaluate_by_substitution(expression, values, digits)
        assert type(fast) is type(slow), expression  # a Float of the same precision, or both exactly 0
        assert not isinstance(slow, sp.Float) or fast._prec == slow._prec, expression
        assert abs(fast - slow) <= abs(slow) * sp.Float(10, digits) ** (1 - digits), expression
        assert float(fast) == float(slow), expression


def correctly_rounded(value: mpmath.mpf, digits: int) -> str:
    return mpmath.nstr(value, digits, strip_zeros=False)


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_evaluate_is_correctly_rounded_at_50_digits(hardware: str) -> None:
    """beta = 2 r_p tan(alpha) (8), a_q = 1 - exp(-T_s / tau_q) (47), J_bar = J_m + J_a / N_g^2 (19a) by hand at
    120 digits, rounded to 50: evaluate gives these digits (evalf misses the last one for beta on the reference)."""
    h = load_hardware(support.hardware_path(hardware)).values
    constants = {c.name: c.expression for c in exports.derived_constants()}
    with mpmath.workdps(120):
        v = {name: mpmath.mpf(value) for name, value in h.items()}
        hand = {"beta": 2 * v["r_p"] * mpmath.tan(v["alpha"]), "a_q": 1 - mpmath.exp(-v["T_s"] / v["tau_q"]),
                "J_m_bar": v["J_m"] + v["J_a"] / v["N_g"] ** 2}
    for name, value in hand.items():
        with mpmath.workdps(60):
            fast = mpmath.mpf(str(evaluation.evaluate(constants[name], h, 50)))
            assert correctly_rounded(fast, 50) == correctly_rounded(value, 50), name


def test_a_wrong_value_is_seen() -> None:
    """The comparisons above can fail: a value off in the 45th digit is outside one unit of the 50th."""
    values = load_hardware(support.hardware_path("seca_reference.toml")).values
    value = evaluation.evaluate(s.beta, values, 50)
    assert abs(value * (1 + sp.Float("1e-45", 50)) - value) > abs(value) * sp.Float(10, 50) ** -49


@pytest.mark.parametrize("expression", [sp.sqrt(-s.R_m), sp.log(s.gap), 1 / s.gap, s.R_m * sp.Symbol("unknown")])
def test_non_finite_values_take_the_slow_path(expression: sp.Expr) -> None:
    """A complex, infinite or unknown-symbol value gives exactly what substitution + evalf gives."""
    values = dict(load_hardware(support.hardware_path("seca_reference.toml")).values, gap=0.0)
    assert evaluation.evaluate(expression, values) == evaluation._evaluate_by_substitution(expression, values, 30)


def test_gain_names_need_no_derivation() -> None:
    """The keys of [controller] (seca.hardware.fields.GAIN_FIELDS) need no derived builder: the store is never
    touched."""
    probe = ("from seca.hardware.fields import GAIN_FIELDS; from seca.derivation import cache; "
             "assert len(GAIN_FIELDS) == 21; print(cache._store is None)")
    environment = {**os.environ, "SECA_DERIVATION_CACHE": "off"}
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True,
                            env=environment)
    assert result.stdout.strip() == "True"


def test_adaptation_rates_are_a_new_dict_per_call() -> None:
    rates = law.adaptation_rates()
    rates["r_hat"] = sp.Integer(0)
    assert law.adaptation_rates()["r_hat"] != 0


def test_context_rows_are_copies() -> None:
    """Changing one rendering context does not change the next one (the printed rows are derived once)."""
    from seca.audit.rules import validate
    from seca.codegen.context import build_context

    hardware = load_hardware(support.hardware_path("seca_reference.toml"))
    report = validate(hardware)
    first = build_context(hardware, report, "double")
    name = first["functions"][0]["name"]
    first["functions"][0]["name"] = "changed"
    first["stages"][0]["outputs"].clear()
    second = build_context(hardware, report, "double")
    assert second["functions"][0]["name"] == name and second["stages"][0]["outputs"]
