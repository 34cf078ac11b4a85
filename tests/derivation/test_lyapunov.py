"""Generated Lyapunov monitors (34), (37), (50): equal to their symbolic forms, and V decreasing along an
idealized continuous-time loop, increasing when the adaptation law has the wrong sign."""

from __future__ import annotations

import ctypes
import dataclasses

import mpmath
import numpy as np
import pytest
import sympy as sp

import support
from seca.derivation.lyapunov import monitor_functions

HARDWARE = "seca_reference.toml"


@pytest.fixture(scope="module")
def module(generated):
    return support.load_module(generated(HARDWARE) / "numpy" / "seca_controller.py")


class TruthStruct(ctypes.Structure):
    _fields_ = [("r", ctypes.c_double), ("phi1", ctypes.c_double), ("phi2", ctypes.c_double),
                ("d_l", ctypes.c_double), ("phi0", ctypes.c_double)]


def reference(function, params, state: dict[str, float], truth: dict[str, float]) -> mpmath.mpf:
    mpmath.mp.dps = 50
    values = {}
    for symbol in function.expression.free_symbols:
        name = symbol.name
        if name.startswith("state_"):
            values[symbol] = sp.Float(state[name[6:]], 50)
        elif name.startswith("truth_"):
            values[symbol] = sp.Float(truth[name[6:]], 50)
        else:
            values[symbol] = sp.Float(getattr(params, name), 50)
    return mpmath.mpf(str(sp.N(function.expression.subs(values), 50)))


@pytest.mark.slow
def test_monitors_equal_their_symbolic_forms_in_c_and_numpy(generated, module) -> None:
    """At random states and truths, C and NumPy equal the 50-digit V, -K z^2, W and W's bound to 8 eps relative:
    V and W are sums of non-negative terms, and the bound's difference 1/tau_q - 1/tau_q* is well conditioned
    (tau_q* is ~100 tau_q here), so rounding stays at a few ulp."""
    params = module.DEFAULT_PARAMS
    c_ctrl = support.CController(generated(HARDWARE), "double")
    lib = c_ctrl.lib
    py_ctrl = module.Controller()
    rng = np.random.default_rng(3)
    for _ in range(200):
        state = {"z": rng.normal(0, 5), "r_hat": rng.uniform(params.r_min, params.r_max),
                 "phi1_hat": rng.uniform(params.phi1_min, params.phi1_max),
                 "phi2_hat": rng.uniform(params.phi2_min, params.phi2_max), "d_hat": rng.normal(0, 1),
                 "phi0_hat": rng.uniform(-params.phi0_max, params.phi0_max)}
        truth = {"r": rng.uniform(params.r_min, params.r_max), "phi1": rng.uniform(0, params.phi1_max),
                 "phi2": rng.uniform(params.phi2_min, params.phi2_max), "d_l": rng.normal(0, 1),
                 "phi0": rng.uniform(-params.phi0_max, params.phi0_max)}
        for name, value in state.items():
            setattr(c_ctrl.state, name, value)
            setattr(py_ctrl.state, name, np.float64(value))
        c_truth = TruthStruct(**truth)
        py_truth = module.Truth(**truth)
        for function in monitor_functions():
            c_function = getattr(lib, f"seca_{function.name}")
            c_function.restype = ctypes.c_double
            arguments = [ctypes.addressof(c_ctrl.params), ctypes.byref(c_ctrl.state)]
            truth_pointer = [ctypes.c_void_p] if function.uses_truth else []
            c_function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, *truth_pointer]
            if function.uses_truth:
                arguments.append(ctypes.byref(c_truth))
            c_value = c_function(*arguments)
            py_function = getattr(module, function.name)
            py_value = float(py_function(py_ctrl, py_truth) if function.uses_truth else py_function(py_ctrl))
            exact = reference(function, params, state, truth)
            for value in (c_value, py_value):
                assert abs(mpmath.mpf(value) - exact) <= 8 * 2.0**-52 * abs(exact), function.name


def idealized_module(generated_root, tmp_path_factory):
    """The reference hardware sampled 10x faster, with the reference's loop gains given explicitly."""
    import tempfile
    from pathlib import Path

    from seca.files.output import write_folder
    from seca.pipeline.generate import generate_files

    text = support.hardware_path(HARDWARE).read_text()
    text = text.replace("T_s = 1.0e-3", "T_s = 1.0e-4").replace(
        "tau_q = 0.016", "tau_q = 0.016\nlambda = 50.0\ntau_omega = 2.0e-4\nadaptation_rate = 2.5")
    folder = Path(tempfile.mkdtemp(dir=tmp_path_factory.getbasetemp()))
    (folder / "fast.toml").write_text(text)
    write_folder(folder / "out", generate_files(folder / "fast.toml").files)
    return support.load_module(folder / "out" / "numpy" / "seca_controller.py")


def run_monitored(module, params, controller_params, steps: int = 4000):
    """ASMC on the reduced model (18) with the regressor's own friction shape, no quantization, no saturation;
    V(k) with the truth after each sample."""
    p = params
    truth = module.Truth(r=float(module.reaction_stiffness(0.38)), phi1=1.5 * p.phi1_0, phi2=1.3 * p.phi2_0)
    controller = module.Controller(params=controller_params, variant="asmc")
    controller.set_mode(2)
    x = np.array([p.theta_m_contact + 0.5, 0.0])
    dt = p.T_s / 10

    def rate(state: np.ndarray, u: float) -> np.ndarray:
        theta, omega = state
        friction = truth.phi1 * omega / max(abs(omega), p.omega_eps) + (truth.phi2 - p.q_damping) * omega
        return np.array([omega, (p.p_gain * u - p.q_damping * omega - friction
                                 - truth.r * max(0.0, theta - p.theta_m_contact)) / p.J_m_bar])

    values, bounds = [], []
    for k in range(steps):
        t = k * p.T_s
        target = p.theta_m_contact + 1.0 + 0.5 * np.sin(2 * np.pi * 2 * t)
        speed = 0.5 * 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t)
        accel = -0.5 * (2 * np.pi * 2) ** 2 * np.sin(2 * np.pi * 2 * t)
        u = float(controller.step(x[0], target, speed, accel))
        assert abs(u) < p.V_max, "the idealization must not saturate"
        for _ in range(10):
            k1 = rate(x, u)
            k2 = rate(x + dt / 2 * k1, u)
            k3 = rate(x + dt / 2 * k2, u)
            k4 = rate(x + dt * k3, u)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        values.append(float(module.lyapunov_V(controller, truth, params)))
        bounds.append(float(module.lyapunov_V_bound(controller, params)))
    return np.array(values), np.array(bounds)


def test_v_is_non_increasing_in_the_continuous_idealization(generated, tmp_path_factory) -> None:
    """dV/dt <= -K z^2 (37): sampled at T_s = 0.1 ms, every increment of V stays below T_s x (-K z^2) (to rounding,
    1e-12 V(0)) in at least 99 % of the samples; measured: all but the first (the speed estimate's start-up)."""
    module = idealized_module(generated, tmp_path_factory)
    params = module.DEFAULT_PARAMS
    values, bounds = run_monitored(module, params, params)
    holds = monitor_holds(values, bounds, params.T_s)
    print(f"V(0) = {values[0]:.4g}, V(end) = {values[-1]:.4g}, bound holds in {holds.mean():.4f} of samples")
    assert values[-1] < 0.5 * values[0]
    assert holds.mean() >= 0.99


def test_a_wrong_adaptation_sign_makes_the_monitor_fail(generated, tmp_path_factory) -> None:
    module = idealized_module(generated, tmp_path_factory)
    params = module.DEFAULT_PARAMS
    broken = dataclasses.replace(params, epsilon_r=-params.epsilon_r)  # r_hat law (30) with the wrong sign
    values, bounds = run_monitored(module, params, broken)
    holds = monitor_holds(values, bounds, params.T_s)
    print(f"broken: V(0) = {values[0]:.4g}, V(end) = {values[-1]:.4g}, bound holds in {holds.mean():.4f}")
    assert holds.mean() < 0.5  # measured: 0.12 (the bound fails in 88 % of the samples)


def monitor_holds(values: np.ndarray, bounds: np.ndarray, sample_time: float) -> np.ndarray:
    """Per sample: V(k+1) - V(k) <= T_s (-K z_k^2), to rounding."""
    return np.diff(values) <= sample_time * bounds[1:] + 1e-12 * values[0]
