"""Property tests (hypothesis): whatever the input sequence, the estimates stay inside their projection bounds,
|u| <= V_max, and no non-finite value enters the state, in the NumPy and the C controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import support

HARDWARE = "seca_reference.toml"
BOUNDS = {"r_hat": ("r_min", "r_max"), "mu_hat": ("mu_min", "mu_max"), "phi1_hat": ("phi1_min", "phi1_max"),
          "phi2_hat": ("phi2_min", "phi2_max"), "d_hat": (None, "V_max")}

anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
    st.sampled_from([0.0, -0.0, 1e-300, -1e300, 1e300]),
)
sample = st.tuples(anything, anything, anything, anything)
plausible = st.tuples(st.floats(0, 30), st.floats(0, 30), st.floats(-200, 200), st.floats(-1e4, 1e4))
sequence = st.lists(st.one_of(sample, plausible), min_size=1, max_size=300)
modes = st.lists(st.sampled_from([0, 1, 2]), min_size=1, max_size=5)


def check_state(state_of, params) -> None:
    for name, (low, high) in BOUNDS.items():
        value = state_of(name)
        assert math.isfinite(value), name
        lower = -params.V_max if low is None else getattr(params, low)
        assert lower <= value <= getattr(params, high), (name, value)
    for name in ("theta_prev", "omega_hat", "omega_f", "g_f", "theta_c_f", "s_omega_f", "u_prev", "z"):
        assert math.isfinite(state_of(name)), name


@pytest.fixture(scope="module")
def module(generated):
    return support.load_module(generated(HARDWARE) / "numpy" / "seca_controller.py")


@pytest.fixture(scope="module")
def c_folder(generated):
    return generated(HARDWARE)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(inputs=sequence, mode_plan=modes, variant=st.sampled_from(["asmc_dob", "asmc", "smc", "pd"]))
def test_numpy_controller_stays_bounded(module, inputs, mode_plan, variant) -> None:
    params = module.DEFAULT_PARAMS
    ctrl = module.Controller(variant=variant)
    for index, row in enumerate(inputs):
        ctrl.set_mode(mode_plan[index % len(mode_plan)])
        with np.errstate(all="raise"):  # the step must not leak floating-point warnings either
            u = float(ctrl.step(*row))
        assert math.isfinite(u) and abs(u) <= params.V_max
        check_state(lambda n: float(getattr(ctrl.state, n)), params)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(inputs=sequence, mode_plan=modes)
def test_c_controller_stays_bounded_and_equals_numpy(module, c_folder, inputs, mode_plan) -> None:
    params = module.DEFAULT_PARAMS
    c_ctrl = support.CController(c_folder, "double")
    py_ctrl = module.Controller()
    for index, row in enumerate(inputs):
        mode = mode_plan[index % len(mode_plan)]
        c_ctrl.set_mode(mode)
        py_ctrl.set_mode(mode)
        u = c_ctrl.step(*row)
        assert math.isfinite(u) and abs(u) <= params.V_max
        check_state(c_ctrl.field, params)
        assert u == pytest.approx(float(py_ctrl.step(*row)), rel=1e-12, abs=1e-12)
