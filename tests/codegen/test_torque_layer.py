"""The generated torque layer (T1)-(T7) as a user calls it: against physics written here (the wedge's static
balance, the input shaft's momentum), C against NumPy sample for sample, and refusal of bad input.

Route B of every check is typed in this file from the model, not imported from seca.derivation: the plate's
static torque balance T_a = (beta - mu R_c) F_n with T_c = mu R_c F_n ((6), (10) at rest), the gear's motor-side
torque T_a / N_g, the input shaft's J_in dw/dt = T_src - T_c (D1).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import support
from seca.simulation.backends import CTorqueLayer

HARDWARE = "seca_reference.toml"
J_IN = 0.2  # kg m^2


@pytest.fixture(scope="module")
def module(generated):
    return support.load_module(generated(HARDWARE) / "numpy" / "seca_controller.py", "seca_torque_under_test")


def _armature(p, current: np.ndarray, speed: np.ndarray, resistance: float | None = None,
              back_emf: float | None = None) -> np.ndarray:
    """The voltage of the armature (1a), u = R i + L di/dt + k_e omega (the file's R_m, k_m unless given)."""
    return ((p.R_m if resistance is None else resistance) * current + p.L_m * np.gradient(current, p.T_s)
            + (p.k_m if back_emf is None else back_emf) * speed)


def _rig_signals(p, mu: float, samples: int, gear_loss: tuple[float, float] | None = None, coulomb: float = 0.03,
                 kiss_shift: float = 0.0, seed: int = 1, offset: float = 0.0) -> dict[str, np.ndarray]:
    """A slipping clutch with a dithered force, as its sensors see it: the physics of this module's docstring,
    a motor that moves both ways, a gear that loses ``gear_loss`` = (driving, driven back) of the torque it carries
    against the motion (default: the hardware file's efficiencies, 1 / eta_f - 1 and 1 - eta_b), Coulomb friction
    ``coulomb`` + ``offset`` closing and ``coulomb`` - ``offset`` opening (the +/- levels of (2)), a noisy
    current."""
    forward, back = (1 / p.eta_forward - 1, 1 - p.eta_back) if gear_loss is None else gear_loss
    rng = np.random.default_rng(seed)
    t = np.arange(samples) * p.T_s
    force = 1500.0 + 600.0 * np.sin(2 * np.pi * 1.5 * t)  # N
    T_c = mu * p.R_c * force
    theta = p.theta_m_contact * (1 + kiss_shift) + force / 1000.0  # rad: any stiffness, any kiss point
    speed = np.gradient(theta, p.T_s)
    direction = np.sign(speed)
    reaction = (p.beta - mu * p.R_c) * force / p.N_g  # N m on the motor shaft
    motor_torque = (reaction * (1 + np.where(direction > 0, forward, -back) * np.abs(direction))
                    + coulomb * direction + offset * np.abs(direction))
    current = motor_torque / p.k_t
    voltage = _armature(p, current, speed)
    omega_in = np.full(samples, 150.0)
    return {"theta_m": np.round(theta / p.encoder_resolution) * p.encoder_resolution, "omega_in": omega_in,
            "omega_c": np.full(samples, 60.0), "T_src": T_c.copy(),
            "i_m": current + 0.01 * rng.standard_normal(samples), "u_m": voltage, "T_d": T_c.copy(),
            "engage": np.ones(samples, dtype=bool), "current": current, "speed": speed}


NAMES = ("theta_m", "omega_in", "omega_c", "T_src", "i_m", "u_m", "T_d", "engage")


def _no_load_signals(p, samples: int, coulomb: float, offset: float, seed: int = 2,
                     to: float | None = None) -> dict[str, np.ndarray]:
    """Before ENGAGE, the pack open (no clutch torque): the motor dithered both ways around 0.85 of the kiss point
    at 4 Hz (or, with ``to``, moved there smoothly from 0.85 of it), its torque the Coulomb level of the direction
    it moves, ``coulomb`` +- ``offset`` (closing / opening), a noisy current."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples) * p.T_s
    start = 0.85 * p.theta_m_contact
    if to is None:
        theta = start - 0.05 * p.theta_m_contact * np.sin(2 * np.pi * 4.0 * t)
    else:
        theta = start + (to - start) * (1 - np.cos(np.pi * t / t[-1])) / 2
    speed = np.gradient(theta, p.T_s)
    direction = np.sign(speed)
    current = (coulomb * direction + offset * np.abs(direction)) / p.k_t
    voltage = _armature(p, current, speed)
    zeros = np.zeros(samples)
    return {"theta_m": np.round(theta / p.encoder_resolution) * p.encoder_resolution, "omega_in": zeros + 150.0,
            "omega_c": zeros, "T_src": zeros, "i_m": current + 0.01 * rng.standard_normal(samples),
            "u_m": voltage, "T_d": zeros, "engage": np.zeros(samples, dtype=bool), "current": current,
            "speed": speed}


def _joined(p, first: dict[str, np.ndarray], then: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``first`` then ``then``, the voltage of (1a) over the joined current (its step at the join included)."""
    joined = {name: np.concatenate([first[name], then[name]]) for name in first}
    joined["u_m"] = _armature(p, joined["current"], joined["speed"])
    return joined


def _run(layer, signals: dict[str, np.ndarray]) -> np.ndarray:
    names = NAMES
    return np.array([float(layer.step(*(signals[n][k] for n in names))) for k in range(len(signals["T_d"]))])


@pytest.mark.parametrize("mu", [0.22, 0.3, 0.43])
def test_mu_from_the_torque_ratio_is_free_of_the_kiss_point_and_the_gear_loss(module, mu: float) -> None:
    """mu_T ends within 1 % of the true mu whatever the kiss point (+-10 %), with the gear of the hardware file
    (efficiencies 0.9 driving, 0.8 driven back: an asymmetric load-dependent loss)."""
    p = module.DEFAULT_PARAMS
    assert (p.eta_forward, p.eta_back) == (0.9, 0.8)
    for shift in (-0.1, 0.1):
        layer = module.TorqueLayer(J_IN)
        _run(layer, _rig_signals(p, mu, 4000, kiss_shift=shift))
        assert layer.mu_hat == pytest.approx(mu, rel=0.01)


@pytest.mark.parametrize("mu", [0.22, 0.3, 0.43])
def test_a_gear_other_than_the_file_s_biases_mu_by_its_asymmetry(module, mu: float) -> None:
    """A gear whose losses differ from the file's (symmetric 10 %, against the file's 11.1 / 20 %): the fit's a is
    biased by the difference of the asymmetries, (0.1 - 0.1) / 2 - (0.111 - 0.2) / 2 = +4.4 %, which moves mu_T by
    -4.4 % / (1 + rho), rho = mu R_c / (beta - mu R_c) (T2): within 1 % of that, and outside 1 % of the true mu
    (the test above can fail on a wrong gear)."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    _run(layer, _rig_signals(p, mu, 4000, gear_loss=(0.1, 0.1)))
    asymmetry = (0.1 - 0.1) / 2 - ((1 / p.eta_forward - 1) - (1 - p.eta_back)) / 2
    rho = mu * p.R_c / (p.beta - mu * p.R_c)
    expected = mu * (1 - asymmetry / (1 + rho))
    assert layer.mu_hat == pytest.approx(expected, rel=0.01)
    assert abs(layer.mu_hat - mu) > 0.01 * mu


@pytest.mark.parametrize("mu", [0.22, 0.43])
def test_a_coulomb_level_higher_one_way_is_learnt_before_engage(module, mu: float) -> None:
    """Coulomb friction 20 % higher closing than opening (0.03 N m +- 0.006, the +/- levels of (2)): after 1.5 s of
    SLIP-READY's dither at no load (T7) and ENGAGE's move to the kiss point, mu_T ends within 1 % of the true mu
    and d within 5 % of 0.006 N m; engaged from the start (the offset never seen apart from the clutch torque) it
    is more than 1 % off (the check can fail: the offset taken for reaction torque)."""
    p = module.DEFAULT_PARAMS
    dithered, direct = module.TorqueLayer(J_IN), module.TorqueLayer(J_IN)
    engagement = _rig_signals(p, mu, 4000, offset=0.006)
    approach = {**_no_load_signals(p, 300, 0.03, 0.006, to=float(engagement["theta_m"][0])),
                "engage": np.ones(300, dtype=bool)}  # ENGAGE's first move, to the kiss point and past it
    _run(dithered, _joined(p, _joined(p, _no_load_signals(p, 1500, 0.03, 0.006), approach), engagement))
    _run(direct, engagement)
    assert dithered.mu_hat == pytest.approx(mu, rel=0.01)
    assert float(dithered.state.friction_d) * p.torque_scale == pytest.approx(0.006, rel=0.05)
    assert abs(direct.mu_hat - mu) > 0.01 * mu


def test_a_release_of_the_loaded_pack_is_not_taken_for_friction(module) -> None:
    """Out of ENGAGE with the motor beyond the kiss point (a release: the pack still carries its force, the motor
    backs off against the reaction) the no-load fit (T7) is held: d stays as it was, exactly; the same samples short
    of the kiss point move it (the check can fail)."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    engagement = _rig_signals(p, 0.3, 2000)
    _run(layer, engagement)
    release = {**engagement, "engage": np.zeros(2000, dtype=bool)}
    before = float(layer.state.friction_d)
    _run(layer, release)
    assert float(layer.state.friction_d) == before
    short = {**release, "theta_m": release["theta_m"] - release["theta_m"].max()}
    _run(layer, short)
    assert float(layer.state.friction_d) != before


def test_the_check_can_fail_a_wrong_ratio(module) -> None:
    """The same data through a layer generated for another wedge (R_c 10 % off) gives a mu_T outside 2 %."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN, params=dataclasses.replace(p, R_c=1.1 * p.R_c))
    _run(layer, _rig_signals(p, 0.3, 4000))
    assert abs(layer.mu_hat - 0.3) > 0.02 * 0.3


def test_the_observer_recovers_the_clutch_torque_from_the_input_shaft(module) -> None:
    """A source torque of 120 N m against a clutch torque of 70 N m accelerates J_in at 250 rad/s^2 (D1): the
    observer ends at 70 N m (a stated 1e-9 relative: the ZOH low-pass's fixed point is exact)."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    for k in range(2000):
        omega_in = 100.0 + (120.0 - 70.0) / J_IN * k * p.T_s
        layer.step(p.theta_m_contact, omega_in, 0.0, 120.0, 0.0, 0.0, 70.0, False)
    assert layer.clutch_torque == pytest.approx(70.0, rel=1e-9)


def _winding_signals(p, samples: int, resistance: float, back_emf: float, dead_time_loss: float,
                     speed_amplitude: float) -> dict[str, np.ndarray]:
    """A motor whose winding is not the file's: the armature (1a) typed here, u = R i + L di/dt + k_e omega + V_dt
    sign(i) (the bridge's dead-time loss in the current's direction), the speed a sine of ``speed_amplitude``
    rad/s at 3 Hz and the current one at 1.1 Hz around 2 A (not in step with the speed), 10 mA of noise."""
    rng = np.random.default_rng(3)
    t = np.arange(samples) * p.T_s
    speed = speed_amplitude * np.sin(2 * np.pi * 3.0 * t)
    theta = p.theta_m_contact + np.cumsum(speed) * p.T_s
    current = 2.0 + 3.0 * np.sin(2 * np.pi * 1.1 * t)
    voltage = _armature(p, current, speed, resistance, back_emf) + dead_time_loss * np.sign(current)
    zeros = np.zeros(samples)
    return {"theta_m": np.round(theta / p.encoder_resolution) * p.encoder_resolution, "omega_in": zeros + 150.0,
            "omega_c": zeros + 150.0, "T_src": zeros, "i_m": current + 0.01 * rng.standard_normal(samples),
            "u_m": voltage, "T_d": zeros, "engage": np.zeros(samples, dtype=bool)}


def test_the_winding_fit_finds_the_resistance_and_the_back_emf_constant(module) -> None:
    """(T6) on a winding 30 % above the file's resistance (a hot one) with a back-EMF constant 10 % below it and a
    0.2 V dead-time loss, moving both ways at up to 60 rad/s: R and k_e within 1 % of the truth (the regression of
    (1a) through the same low-pass on both sides: exact for any filter, up to the current's noise and the speed's
    quantization)."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    _run(layer, _winding_signals(p, 6000, 1.3 * p.R_m, 0.9 * p.k_m, 0.2, 60.0))
    assert float(layer.state.winding_R) == pytest.approx(1.3, rel=0.01)
    assert float(layer.state.winding_k) == pytest.approx(0.9, rel=0.01)


def test_a_slow_motor_leaves_the_back_emf_constant_near_its_prior(module) -> None:
    """The same winding moving at 2 rad/s at most (an engagement's hold: k_e omega 0.1 V, below the dead-time
    loss): k_e is not identifiable, the fit stays within 5 % of the file's k_m instead of reaching 0.9 (the check
    above can fail; docs/controller.md, (T6))."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    _run(layer, _winding_signals(p, 6000, 1.3 * p.R_m, 0.9 * p.k_m, 0.2, 2.0))
    assert abs(float(layer.state.winding_k) - 0.9) > 0.04


def _held_torque_and_touch(module, wear: float) -> tuple[float, float]:
    """A pack whose kiss point sits ``wear`` further than the file's and whose curve is progressive (not the
    model's linear k_p), behind an ideal position loop, asked for 60 N m: its torque and the correction."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    target, mu = p.theta_m_contact, 0.3
    for _ in range(8000):
        compression = max(p.beta * target / p.N_g - p.gap - wear, 0.0) * (1 - 0.3 * mu * p.R_c / p.beta)
        torque = mu * p.R_c * p.k_p * compression * (0.7 + 0.3 * compression / 0.4e-3)
        target = float(layer.step(target, 150.0, 60.0, torque, 0.0, 0.0, 60.0, True))
    return torque, float(layer.touch)


def test_the_touch_correction_finds_a_worn_kiss_point(module) -> None:
    """The held torque ends within 0.5 % of the request with and without 0.3 mm of wear, and the wear moves
    the correction by the wear's motor angle N_g x / beta (within 2 %): the rest of the correction is the pack
    curve's difference from the model's at that force."""
    p = module.DEFAULT_PARAMS
    new_torque, new_touch = _held_torque_and_touch(module, 0.0)
    worn_torque, worn_touch = _held_torque_and_touch(module, 0.3e-3)
    assert new_torque == pytest.approx(60.0, rel=0.005) and worn_torque == pytest.approx(60.0, rel=0.005)
    assert worn_touch - new_touch == pytest.approx(p.N_g * 0.3e-3 / p.beta, rel=0.02)


def _asked_torque(module, slip: float) -> float:
    """A pack carrying 50 N m (the source's torque, the input shaft steady) asked for 20 N m at the given slip: the
    torque its target angle asks for, mu_T R_c Phi(mu_T) (theta_target - theta_contact - touch), (6) and (16)."""
    p = module.DEFAULT_PARAMS
    layer = module.TorqueLayer(J_IN)
    for _ in range(3000):
        target = float(layer.step(p.theta_m_contact, 150.0, 150.0 - slip, 50.0, 0.0, 0.0, 20.0, True))
    mu = float(layer.mu_hat)
    return mu * p.R_c * float(module.normal_force_gain(mu)) * (target - p.theta_m_contact - float(layer.touch))


def test_a_locked_pack_keeps_its_capacity_above_the_torque_it_carries(module) -> None:
    """Locked (no slip), the 20 N m request is raised to lockup_margin times the 50 N m the pack carries, 60 N m
    (within 1e-9: the angle is the force's through (16) exactly); slipping at 60 rad/s, the same layer asks for
    the 20 N m requested (the check can fail)."""
    p = module.DEFAULT_PARAMS
    assert p.lockup_margin == pytest.approx(1.2)
    assert _asked_torque(module, 0.0) == pytest.approx(1.2 * 50.0, rel=1e-9)
    assert _asked_torque(module, 60.0) == pytest.approx(20.0, rel=1e-6)


def test_c_equals_numpy_sample_for_sample(module, generated) -> None:
    """The generated C and NumPy layers on the same signals (bad samples among them): equal within 1e-12
    relative (double; the same expressions, printed twice)."""
    p = module.DEFAULT_PARAMS
    folder = generated(HARDWARE)
    signals = _rig_signals(p, 0.33, 3000)
    signals["i_m"][500] = math.nan
    signals["omega_in"][900] = math.inf
    c_layer = CTorqueLayer(folder, J_IN, library=support.compile_shared(folder / "c"))
    py_layer = module.TorqueLayer(J_IN)
    names = NAMES
    for k in range(len(signals["T_d"])):
        row = [signals[n][k] for n in names]
        c_target, py_target = c_layer.step(*row), float(py_layer.step(*row))
        assert c_target == pytest.approx(py_target, rel=1e-12, abs=1e-12), k
        assert c_layer.mu_hat == pytest.approx(float(py_layer.mu_hat), rel=1e-12), k
        assert c_layer.clutch_torque == pytest.approx(float(py_layer.clutch_torque), rel=1e-12, abs=1e-9), k
    assert int(c_layer.state.rejected) == int(py_layer.state.rejected) == 2


def test_a_bad_sample_is_refused_and_the_last_target_kept(module) -> None:
    layer = module.TorqueLayer(J_IN)
    p = module.DEFAULT_PARAMS
    first = float(layer.step(p.theta_m_contact, 150.0, 60.0, 50.0, 1.0, 0.6, 50.0, True))
    assert float(layer.step(math.nan, 150.0, 60.0, 50.0, 1.0, 0.6, 50.0, True)) == first
    with pytest.raises(ValueError, match="input_inertia"):
        module.TorqueLayer(-1.0)
