"""Controller gains in the hardware file: documented defaults from the hardware, overrides, refusals."""

from __future__ import annotations

import math

import pytest

from seca.derivation import symbols as s
from seca.derivation.defaults import parse_hardware
from seca.derivation.gains import gain_symbol, gains
from seca.errors import HardwareError
from seca.files import paths

REFERENCE = paths.REFERENCE_HARDWARE.read_text()


def with_controller_lines(*lines: str) -> str:
    return REFERENCE.replace("[controller]", "[controller]\n" + "\n".join(lines), 1)


def test_defaults_by_hand() -> None:
    """lambda = min(1/(20 T_s), sqrt(k_a/J_a)/10), K = 4 lambda J_bar, sigma = M/K, and
    M = 1.25 (T_fsm - T_cm + k_t L_m lambda V_max / R_m^2) (stiction excess + armature-lag torque)."""
    h = parse_hardware(REFERENCE).values
    lam = min(1 / (20 * h["T_s"]), math.sqrt(h["k_a"] / h["J_a"]) / 10)
    J_bar = h["J_m"] + h["J_a"] / h["N_g"] ** 2
    K = 4 * lam * J_bar
    M = 1.25 * (h["T_static_m"] - h["T_coulomb_m"] + h["k_t"] * h["L_m"] * lam * h["V_max"] / h["R_m"] ** 2)
    assert h["lambda_z"] == pytest.approx(lam, rel=1e-15)
    assert h["K_z"] == pytest.approx(K, rel=1e-15)
    assert h["M_z"] == pytest.approx(M, rel=1e-15)
    assert h["sigma_z"] == pytest.approx(M / K, rel=1e-15)
    assert h["tau_omega"] == pytest.approx(max(2 * h["T_s"], 1 / (10 * lam)), rel=1e-15)


def test_given_gains_override_and_propagate() -> None:
    """A given lambda changes K (4 lambda J_bar) and everything derived from it; units are converted."""
    hardware = parse_hardware(with_controller_lines('lambda = "30 Hz"', "M = 0.05"))
    h = hardware.values
    assert h["lambda_z"] == pytest.approx(30.0, rel=1e-15)
    J_bar = h["J_m"] + h["J_a"] / h["N_g"] ** 2
    assert h["K_z"] == pytest.approx(4 * 30.0 * J_bar, rel=1e-15)
    assert h["M_z"] == 0.05 and h["sigma_z"] == pytest.approx(0.05 / h["K_z"], rel=1e-15)
    assert "lambda_z" not in hardware.defaulted and "K_z" in hardware.defaulted


@pytest.mark.parametrize(("line", "key", "rule"), [
    ("K = -1.0", "controller.K", "positive"),
    ("lambda = 0", "controller.lambda", "positive"),
    ('tau_omega = "2 kg"', "controller.tau_omega", "unit dimension"),
    ("epsilon_dob = -0.1", "controller.epsilon_dob", "nonnegative"),
    ("lamda = 30", "controller.lamda", "unknown key"),
])
def test_bad_gains_are_refused(line: str, key: str, rule: str) -> None:
    with pytest.raises(HardwareError) as caught:
        parse_hardware(with_controller_lines(line))
    assert caught.value.key == key and caught.value.rule == rule


def test_attribution_can_be_switched_off() -> None:
    assert parse_hardware(with_controller_lines("epsilon_dob = 0")).values["epsilon_dob"] == 0.0


def test_every_default_has_its_declared_unit() -> None:
    """Each default formula, evaluated with pint quantities of the hardware and earlier gains, has the unit the
    hardware file converts that key to (a wrong declared unit would silently mis-convert a user's value)."""
    import numpy as np
    import sympy as sp

    from seca.hardware.fields import FIELDS
    from seca.hardware.units import unit_registry

    ureg = unit_registry()
    units = {spec.field: ureg(spec.unit) for spec in FIELDS}
    for gain in gains():
        variables = sorted(gain.default.free_symbols, key=str)
        functions = {"Min": min, "Max": max, "sqrt": np.sqrt}  # pint quantities through numpy's sqrt
        value = sp.lambdify(variables, gain.default, [functions, "math"])(*(1.7 * units[v.name] for v in variables))
        assert ureg.Quantity(value).dimensionality == ureg(gain.unit).dimensionality, gain.key
        units[gain.field] = ureg(gain.unit)


def test_gains_derived_from_hardware_symbols_only() -> None:
    """Every default gain is a formula of hardware symbols and earlier gains (no free symbol left over)."""
    known = set(s.HARDWARE_SYMBOLS.values())
    for gain in gains():
        assert gain.default.free_symbols <= known, gain.key
        known.add(gain_symbol(gain.field))
