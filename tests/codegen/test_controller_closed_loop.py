"""The generated controller on the reduced model (18) with true parameters unlike the initial estimates."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from reduced_plant import ReducedPlant, closed_loop

import support
from inertia_mismatch import InertiaMismatchPlant, first_order_zoh

MU_TRUE = 0.38


@pytest.fixture(scope="module")
def module(generated):
    return support.load_module(generated("seca_reference.toml") / "numpy" / "seca_controller.py")


@pytest.fixture(scope="module", params=support.VALID_HARDWARE)
def any_hardware_module(generated, request: pytest.FixtureRequest):
    return support.load_module(generated(request.param) / "numpy" / "seca_controller.py")


def mismatched_plant(module, mu: float = MU_TRUE, disturbance: float = 0.0) -> ReducedPlant:
    p = module.DEFAULT_PARAMS
    return ReducedPlant(p, mu=mu, phi1=1.5 * p.phi1_0, phi2=1.3 * p.phi2_0, r=float(module.reaction_stiffness(mu)),
                        disturbance=disturbance)


@pytest.mark.parametrize("variant", ["asmc_dob", "asmc", "smc"])
def test_z_converges_in_free_space(any_hardware_module, variant: str) -> None:
    """After a free-space move over 3/4 of the free stroke, z decays below the friction regressor's linear band
    omega_eps (two encoder counts per sample), and the angle error to a few counts."""
    module = any_hardware_module
    p = module.DEFAULT_PARAMS
    target_angle = 0.75 * p.theta_m_contact
    trace = closed_loop(module, variant, mismatched_plant(module), 1.5, lambda t, c: target_angle * (t >= 0.05))
    late = trace.time > 1.0
    rms_z = np.sqrt(np.mean(trace.z[late] ** 2))
    assert np.all(np.abs(trace.u) <= p.V_max)
    assert rms_z < p.omega_eps, f"rms z = {rms_z:.3g} rad/s"
    assert np.max(np.abs(trace.theta_md[late] - trace.theta[late])) < 20 * p.encoder_resolution


def engagement(module, variant: str, mu: float, params=None, disturbance: float = 0.0):
    """Approach the contact point, engage at 1 s, then a persistently exciting force profile."""
    p = params or module.DEFAULT_PARAMS

    def target(t: float, controller) -> float:
        force = 1500.0 + 800.0 * np.sin(2 * np.pi * 1.5 * t)  # N, slip phase with a varying force demand
        return float(module.motor_angle_for_force(float(controller.mu_hat), force)) if t >= 1.0 else \
            float(p.theta_m_contact) * min(1.0, t / 0.5)

    return closed_loop(module, variant, mismatched_plant(module, mu, disturbance), 8.0, target, engage_at=1.0,
                       params=p)


@pytest.mark.parametrize("where", ["low", "middle", "high"])
@pytest.mark.parametrize("variant", ["asmc", "asmc_dob"])
@pytest.mark.slow
def test_mu_hat_converges_in_a_persistently_excited_engagement(any_hardware_module, variant: str,
                                                               where: str) -> None:
    """mu_hat within 5 % of the true mu after 7 s of engagement, for three true values across each hardware's
    range (measured: within 1 % on the reference hardware, within 3 % on the others)."""
    module = any_hardware_module
    p = module.DEFAULT_PARAMS
    mu = {"low": p.mu_min + 0.04, "middle": (p.mu_min + p.mu_max) / 2, "high": p.mu_max - 0.02}[where]
    trace = engagement(module, variant, mu)
    time, mu_hat = trace.time, trace.mu_hat
    assert np.all(mu_hat >= p.mu_min) and np.all(mu_hat <= p.mu_max)
    # before ENGAGE r_hat is frozen at r(mu_0); mu_hat = mu(r_hat) is mu_0 to the inverse's rounding (few ulp)
    assert np.max(np.abs(mu_hat[time < 1.0] - p.mu_0)) <= 8 * np.finfo(float).eps, "mu_hat adapted before ENGAGE"
    final = mu_hat[-1]
    print(f"{variant} mu_true {mu}: mu_hat(8 s) = {final:.4f}")
    assert abs(final - mu) <= 0.05 * mu


def test_dob_without_attribution_stops_mu_learning(module) -> None:
    """The design tension of the issue, measured: with epsilon_dob = 0 the DOB absorbs (r - r_hat) theta_c and
    mu_hat stays near mu_0; with the attribution term it converges (previous test)."""
    no_attribution = dataclasses.replace(module.DEFAULT_PARAMS, epsilon_dob=0.0, delta_1_dob=0.0, delta_2_dob=0.0)
    mu_hat = engagement(module, "asmc_dob", MU_TRUE, params=no_attribution).mu_hat
    p = module.DEFAULT_PARAMS
    assert abs(mu_hat[-1] - MU_TRUE) > 0.5 * abs(p.mu_0 - MU_TRUE)


def test_dob_estimates_a_constant_input_disturbance(module) -> None:
    """With the true parameters as the estimates, d_hat -> d_l (unit DC gain of Q, (47))."""
    p = module.DEFAULT_PARAMS
    plant = ReducedPlant(p, mu=p.mu_0, phi1=p.phi1_0, phi2=p.phi2_0, r=p.r_0, disturbance=0.8)
    controller = module.Controller()
    for _ in range(2000):
        u = float(controller.step(plant.measure(), 5.0, 0.0, 0.0))
        plant.advance(u)
    assert float(controller.state.d_hat) == pytest.approx(0.8, rel=0.03)


def test_mode_change_does_not_make_u_jump(module) -> None:
    """Switching to ENGAGE changes only the adaptation of the next state: u at the switching sample is the
    same, bit for bit, as without the switch."""
    p = module.DEFAULT_PARAMS
    runs = []
    for switch in (True, False):
        plant = mismatched_plant(module)
        controller = module.Controller()
        us = []
        for k in range(1500):
            if switch and k == 1000:
                controller.set_mode(2)
            theta_md = float(p.theta_m_contact) + 2.0
            us.append(float(controller.step(plant.measure(), theta_md * min(1.0, k / 500), 0.0, 0.0)))
            plant.advance(us[-1])
        runs.append(us)
    assert runs[0][1000] == runs[1][1000]
    assert runs[0][999] == runs[1][999]


@pytest.mark.parametrize("case", ["free space", "in contact", "coulomb friction"])
def test_dob_estimates_an_inertia_error_in_phase(generated, case: str) -> None:
    """(45)-(47) on a plant whose inertia is 20 % above J_bar, every other term known and frozen at the truth, no
    quantization; in free space, in contact (the contact term r theta_c), and with Coulomb friction of the
    controller's regressor shape (the friction sign path). The disturbance in volts is d = -(J - J_bar)
    domega/dt / p. Over ZOH samples the backward-difference speed obeys J (v_k - v_k-1) / T_s = p (u_k-1 +
    u_k-2) / 2 (audit obligation dob.sample_alignment), and the speed estimate is that speed through a ZOH
    low-pass (a_omega), so d_hat must equal Q[LPF[(d_k-1 + d_k-2) / 2]] with d_k the mean over sample k and Q
    the exact ZOH filter (a_q). Measured: 0.16 % (free space, in contact) and 0.5 % (Coulomb: the sign of a mean
    speed is not the mean of the sign) rms residual. Wrong pairings measured: u_k-1 alone with the low-passed
    speed 93 %, the contact term at theta_k 4.5 %, the sign of the low-passed speed 5.5 %; the bound is 2 %."""
    module = support.load_module(generated("seca_heavy_duty.toml") / "numpy" / "seca_controller.py")
    p0 = module.DEFAULT_PARAMS
    coulomb = p0.phi1_0 if case == "coulomb friction" else 0.0
    p = dataclasses.replace(p0, phi1_0=coulomb, delta_1=0.0, delta_2=0.0, delta_1_dob=0.0, delta_2_dob=0.0)
    plant = InertiaMismatchPlant(p, mu=p.mu_0, phi1=coulomb, phi2=p.phi2_0, r=p.r_0, quantize=False)
    start = p.theta_m_contact + 0.02 if case == "in contact" else 0.0
    plant.x[0] = start
    controller = module.Controller(params=p, variant="asmc_dob")
    n, w, amplitude = 1500, 2 * np.pi * 4.0, 0.5
    d_hat, disturbance = np.zeros(n), np.zeros(n)
    for k in range(n):
        t = k * p.T_s
        speed_before = plant.x[1]
        u = float(controller.step(plant.measure(), start + amplitude * np.sin(w * t) ** 2,
                                  amplitude * w * np.sin(2 * w * t), 2 * amplitude * w**2 * np.cos(2 * w * t)))
        plant.advance(u)
        d_hat[k] = float(controller.state.d_hat)
        disturbance[k] = -plant.excess * p.J_m_bar * (plant.x[1] - speed_before) / p.T_s / p.p_gain
    paired = np.concatenate([[0.0, 0.0], (disturbance[1:-1] + disturbance[:-2]) / 2])
    expected = first_order_zoh(first_order_zoh(paired, float(p.a_omega)), float(p.a_q))
    late = slice(500, None)
    relative = np.sqrt(np.mean((d_hat[late] - expected[late]) ** 2) / np.mean(expected[late] ** 2))
    print(f"{case}: d_hat residual {relative:.4f} of the expected rms")
    assert relative < 0.02
