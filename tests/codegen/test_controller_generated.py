"""The generated controller (C double and float, NumPy) against the 50-digit reference step, and C vs NumPy."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from reference_controller import ReferenceController

import support
from seca.derivation import controller

HARDWARE = "seca_reference.toml"


@pytest.fixture(scope="module")
def numpy_module(generated):
    return support.load_module(generated(HARDWARE) / "numpy" / "seca_controller.py")


def random_walk_inputs(params: object, steps: int, seed: int, faults: bool) -> np.ndarray:
    """Measured angles as a plausible random walk through free space and contact, references around them,
    and (with ``faults``) NaN, +-Inf and angle jumps injected in about 3 % of the samples."""
    rng = np.random.default_rng(seed)
    top = 2.5 * params.theta_m_contact
    theta = np.clip(np.cumsum(rng.normal(0.0, 0.3 * params.jump_max, steps)) + params.theta_m_contact, 0.0, top)
    rows = np.column_stack([
        theta,
        theta + rng.normal(0.0, 0.01, steps),
        rng.normal(0.0, 2.0, steps),
        rng.normal(0.0, 50.0, steps),
    ])
    if faults:
        for index in np.flatnonzero(rng.random(steps) < 0.03):
            column = rng.integers(0, 4)
            rows[index, column] = rng.choice([np.nan, np.inf, -np.inf, rows[index, column] + 50 * params.jump_max])
    return rows


@pytest.mark.parametrize("variant", ["asmc_dob", "asmc", "smc", "pd"])
def test_c_step_equals_the_50_digit_reference(generated, numpy_module, variant: str) -> None:
    """Every stage output of seca_ctrl_step equals the symbolic stage evaluated at 50 digits, step by step.

    Each step starts from the C state (copied into the reference), so errors do not accumulate; the bound is
    2^-40 of each quantity's scale (about 4500 ulp): far above rounding (the step's condition is at most
    ~|theta| / (jump T_s)), far below any formula or control-flow error (an O(1) relative change).
    """
    params = numpy_module.DEFAULT_PARAMS
    c_ctrl = support.CController(generated(HARDWARE), "double", variant)
    reference = ReferenceController(params)
    st = reference.initial_state(variant)
    angle, speed, volts = 2 * params.theta_m_contact, 100.0, params.V_max
    scales = {"theta_prev": angle, "omega_hat": speed, "r_hat": params.r_max, "mu_hat": params.mu_max,
              "phi1_hat": params.phi1_max, "phi2_hat": params.phi2_max, "phi0_hat": params.phi0_max, "d_hat": volts,
              "omega_f": speed, "g_f": volts, "theta_c_f": angle, "s_omega_f": 1.0, "u_prev": volts, "u_prev2": volts,
              "u_path": volts, "theta_c_path": angle, "v_prev": speed, "s_omega_path": 1.0, "z": speed}
    assert set(scales) == set(controller.STATE_FIELDS), "every state field is compared with the reference"
    for index, row in enumerate(random_walk_inputs(params, 600, 7, faults=True)):
        if index == 300:
            c_ctrl.set_mode(2)
            st.mode = 2
        for name in st.values:  # start the reference from the C state
            st.values[name] = mpmath.mpf(c_ctrl.field(name))
        st.fault_count, st.started = c_ctrl.state.fault_count, bool(c_ctrl.state.started)
        st.still_count, st.frozen_count, st.open_count = (c_ctrl.state.still_count, c_ctrl.state.frozen_count,
                                                          c_ctrl.state.open_count)
        st.u_anchor, st.latched = mpmath.mpf(c_ctrl.state.u_anchor), bool(c_ctrl.state.latched)
        u_c = c_ctrl.step(*row)
        u_ref = reference.step(st, *row)
        assert abs(mpmath.mpf(u_c) - u_ref) <= 2.0**-40 * params.V_max, (index, row, u_c, u_ref)
        for name, scale in scales.items():
            assert abs(mpmath.mpf(c_ctrl.field(name)) - st.values[name]) <= 2.0**-40 * scale, (index, name)
        assert c_ctrl.state.fault_count == st.fault_count


def run_c_and_numpy(generated, numpy_module, variant: str, rows: np.ndarray, precision: str = "double"):
    c_ctrl = support.CController(generated(HARDWARE, precision), precision, variant)
    py_ctrl = numpy_module.Controller(variant=variant)
    u_c, u_py, states = [], [], []
    for index, row in enumerate(rows):
        if index == len(rows) // 2:
            c_ctrl.set_mode(2)
            py_ctrl.set_mode(2)
        u_c.append(c_ctrl.step(*row))
        u_py.append(float(py_ctrl.step(*row)))
        states.append([(c_ctrl.field(n), float(getattr(py_ctrl.state, n))) for n in ("r_hat", "phi1_hat", "d_hat")])
    return np.array(u_c), np.array(u_py), np.array(states)


@pytest.mark.parametrize("variant", ["asmc_dob", "pd"])
def test_c_and_numpy_agree_over_ten_thousand_steps_with_faults(generated, numpy_module, variant: str) -> None:
    """C and NumPy print the same expressions in the same order: they agree to 1e-12 relative (seen: exactly)."""
    rows = random_walk_inputs(numpy_module.DEFAULT_PARAMS, 10_000, 11, faults=True)
    u_c, u_py, states = run_c_and_numpy(generated, numpy_module, variant, rows)
    assert np.all(np.isfinite(u_c)) and np.all(np.abs(u_c) <= numpy_module.DEFAULT_PARAMS.V_max)
    np.testing.assert_allclose(u_py, u_c, rtol=1e-12, atol=1e-12 * numpy_module.DEFAULT_PARAMS.V_max)
    np.testing.assert_allclose(states[:, :, 1], states[:, :, 0], rtol=1e-12, atol=1e-300)


def test_numpy_batch_equals_independent_scalar_controllers(numpy_module) -> None:
    params = numpy_module.DEFAULT_PARAMS
    batch = [random_walk_inputs(params, 400, seed, faults=True) for seed in range(5)]
    vectorized = numpy_module.Controller(batch=5)
    scalars = [numpy_module.Controller() for _ in range(5)]
    modes = np.array([0, 1, 2, 2, 0])
    vectorized.set_mode(modes)
    for ctrl, mode in zip(scalars, modes, strict=True):
        ctrl.set_mode(mode)
    for step in range(400):
        rows = np.array([b[step] for b in batch])
        u = vectorized.step(*rows.T)
        assert u.shape == (5,)
        expected = [ctrl.step(*row) for ctrl, row in zip(scalars, rows, strict=True)]
        np.testing.assert_array_equal(u, expected)
    np.testing.assert_array_equal(vectorized.mu_hat, [c.mu_hat for c in scalars])


def test_float_build_tracks_the_double_build(generated, numpy_module) -> None:
    """Replaying one input sequence (float32-representable, so both builds see the same inputs), the float
    command stays within a rounding bound of the double one.

    Per step, u is a sum of terms whose magnitudes add up to S = (K|z| + J_bar|domega_mr| + M + r_hat theta_c
    + phi1_hat + phi2_hat|omega|) / p + |d_hat|, plus the DOB's derivative of the Q-filtered speed,
    J_bar (|omega_f| + |omega|) / (p T_s) + |g_f|, which cancels two nearby values; the roughly 30 operations
    on the way to u (fields rounded to float included) each add at most u32 = 2^-24 of S, so the instantaneous
    error is <= 32 u32 S. The estimates integrate their own rounding: their float-double differences enter u
    through the regressors, (theta_c |dr| + |dphi1| + |omega| |dphi2|) / p + |dd_hat|; the drift of each
    estimate is bounded by u32 x (steps) of its range.
    """
    params = numpy_module.DEFAULT_PARAMS
    rows = random_walk_inputs(params, 3000, 5, faults=False).astype(np.float32).astype(np.float64)
    single = support.CController(generated(HARDWARE, "float"), "float")
    double = numpy_module.Controller()
    u32 = 2.0**-24
    worst_ratio = 0.0
    for index, row in enumerate(rows):
        if index == 1500:
            single.set_mode(2)
            double.set_mode(2)
        st = double.state
        theta_c = max(0.0, row[0] - params.theta_m_contact)
        omega_f_before = abs(float(st.omega_f))
        u_double = float(double.step(*row))
        u_float = single.step(*row)
        omega = float(st.omega_hat)
        domega = abs(row[3]) + params.lambda_z * abs(row[2] - omega)
        size = ((params.K_z * abs(float(st.z)) + params.J_m_bar * domega + params.M_z + float(st.r_hat) * theta_c
                 + float(st.phi1_hat) + float(st.phi2_hat) * abs(omega)) / params.p_gain + abs(float(st.d_hat))
                + params.J_m_bar * (omega_f_before + abs(omega)) / (params.p_gain * params.T_s) + abs(float(st.g_f)))
        drift = {n: abs(single.field(n) - float(getattr(st, n))) for n in ("r_hat", "phi1_hat", "phi2_hat", "d_hat")}
        assert drift["r_hat"] <= (index + 1) * u32 * params.r_max
        assert drift["phi1_hat"] <= (index + 1) * u32 * params.phi1_max
        assert drift["phi2_hat"] <= (index + 1) * u32 * params.phi2_max
        state_effect = (theta_c * drift["r_hat"] + drift["phi1_hat"] + abs(omega) * drift["phi2_hat"]) / params.p_gain \
            + drift["d_hat"]
        bound = 32 * u32 * size + 2 * state_effect
        assert abs(u_float - u_double) <= bound, (index, u_float, u_double, bound)
        worst_ratio = max(worst_ratio, abs(u_float - u_double) / bound)
    print(f"float vs double: worst |du| / bound = {worst_ratio:.3g}")


def test_constant_input_rejection_and_recovery(generated, numpy_module) -> None:
    """A NaN holds the last command for fault_hold_samples samples, then the safe state (-v_open for
    open_samples samples, then 0 V); a good sample resumes control."""
    params = numpy_module.DEFAULT_PARAMS
    ctrl = numpy_module.Controller()
    for _ in range(50):
        u_last = ctrl.step(0.0, 1.0, 0.0, 0.0)
    frozen = {n: float(getattr(ctrl.state, n)) for n in ("r_hat", "phi1_hat", "phi2_hat", "d_hat", "omega_hat")}
    held = [float(ctrl.step(math.nan, 1.0, 0.0, 0.0))
            for _ in range(int(params.fault_hold_samples) + int(params.open_samples) + 3)]
    assert held[: int(params.fault_hold_samples)] == [float(u_last)] * int(params.fault_hold_samples)
    assert held[int(params.fault_hold_samples)] == -params.v_open and held[-1] == 0.0
    assert frozen == {n: float(getattr(ctrl.state, n)) for n in frozen}
    assert math.isfinite(float(ctrl.step(0.0, 1.0, 0.0, 0.0))) and ctrl.state.fault_count == 0
