"""The generated NumPy module as a user calls it (SPEC §3, NumPy API)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import support


@pytest.fixture(scope="module")
def module(generated):
    return support.load_module(generated("seca_reference.toml") / "numpy" / "seca_controller.py")


def test_scalar_in_scalar_out(module) -> None:
    value = module.xi(0.3)
    assert np.ndim(value) == 0 and isinstance(value, float)
    p = module.DEFAULT_PARAMS
    assert value == pytest.approx(2 * p.r_p * math.tan(p.alpha) - 0.3 * p.R_c, rel=1e-15)  # (15b) by hand


def test_broadcasting(module) -> None:
    mu = np.linspace(0.2, 0.45, 5)[:, None]
    theta = np.linspace(-1.0, 1.0, 7)[None, :]
    assert module.plate_angle(mu, theta).shape == (5, 7)
    assert module.motor_angle_for_force(mu, np.array([0.0, 10.0, 100.0])).shape == (5, 3)


@pytest.mark.parametrize(
    ("call", "argument", "rule"),
    [
        (lambda m: m.xi(0.5), "mu", "mu_min <= mu <= mu_max"),
        (lambda m: m.normal_force_gain([0.3, np.nan]), "mu", "mu_min <= mu <= mu_max"),
        (lambda m: m.plate_angle(0.3, np.inf), "theta_m", "theta_m finite"),
        (lambda m: m.motor_angle_for_force(0.3, -1.0), "F_nd", "0 <= F_nd"),
        (lambda m: m.mu_from_reaction_stiffness(1.0), "r_hat", "r_min <= r_hat <= r_max"),
        (lambda m: m.mu_hat_rate(0.3, np.nan), "r_hat_rate", "r_hat_rate finite"),
    ],
)
def test_bad_arguments_raise_naming_the_argument_and_rule(module, call, argument: str, rule: str) -> None:
    with pytest.raises(ValueError) as excinfo:
        call(module)
    assert str(excinfo.value).startswith(f"{argument}:")
    assert rule in str(excinfo.value)


def test_params_argument_overrides_the_default(module) -> None:
    p = module.DEFAULT_PARAMS
    wider = dataclasses.replace(p, R_c=p.R_c * 1.1)
    assert module.xi(0.3, params=wider) == pytest.approx(p.beta - 0.3 * p.R_c * 1.1, rel=1e-15)


def test_round_trip_mu_r_mu(module) -> None:
    """mu(r(mu)) = mu across the admissible range: the inverse of (25) inverts (19d) to a few ulp."""
    mu = np.linspace(module.DEFAULT_PARAMS.mu_min, module.DEFAULT_PARAMS.mu_max, 101)
    back = module.mu_from_reaction_stiffness(np.clip(module.reaction_stiffness(mu), module.DEFAULT_PARAMS.r_min,
                                                     module.DEFAULT_PARAMS.r_max))
    np.testing.assert_allclose(back, mu, rtol=64 * np.finfo(float).eps)
