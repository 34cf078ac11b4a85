"""The plant's effects beyond the controller's model (simulation/plant.py, the scenario's [plant] table): each
changes the response the way its physics says, by numbers computed here from the stated values, and each switched
off gives back the plant of eqs (1)-(10) bit for bit (tests/baseline_plant.py, a frozen copy)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
from pathlib import Path

import baseline_plant
import numpy as np
import pytest

import support
from seca.errors import ScenarioError
from seca.simulation.backends import Backend
from seca.simulation.plant import ALPHA_COPPER, Plant, PlantParameters, friction_coefficient, rate_function
from seca.simulation.scenario import PLANT_KEYS, load_scenario, plant_parameters
from seca_command import seca_executable

REFERENCE = support.hardware_path("seca_reference.toml")
SCENARIOS = support.paths.REPO_ROOT / "examples" / "scenarios"


@pytest.fixture(scope="module")
def params() -> object:
    return Backend(REFERENCE).params


def _plant(params: object, effects: dict, mismatch: dict | None = None, **changes: float) -> Plant:
    base = plant_parameters(params, mismatch or {}, mu=0.3, effects=effects)
    return Plant(PlantParameters({**base.values, **changes}, base.substeps, base.sample_time, base.delay_fraction,
                                 base.pwm_levels, base.V_bus, base.initial_temperature))


def _locked(params: object, effects: dict, **changes: float) -> Plant:
    """The rotor held by a static friction far above the motor's torque (a locked-rotor test)."""
    return _plant(params, effects, T_static_m=1e3, T_coulomb_m=1e3, **changes)


def _frictionless(params: object, effects: dict, **changes: float) -> Plant:
    return _plant(params, effects, {"coulomb_factor": 0.0, "hysteresis": 0.0}, T_static_m=0.0, T_static_a=0.0,
                  omega_stick_m=1e-9, omega_stick_a=1e-9, **changes)


def _voltages(n: int) -> np.ndarray:
    """A rich drive: the stroke goes into contact and back (both current signs, stick and slip)."""
    t = np.arange(n) * 1e-3
    return 6.0 + 6.0 * np.sin(2 * np.pi * 2.0 * t) + 2.0 * np.sin(2 * np.pi * 17.0 * t)


@pytest.mark.parametrize("scenario", ["free_space.toml", "engagement.toml"])
def test_every_effect_off_gives_back_the_plant_of_the_model_bit_for_bit(params: object, scenario: str) -> None:
    mismatch = load_scenario(SCENARIOS / scenario)["mismatch"]
    plant = _plant(params, {}, mismatch)
    old = baseline_plant._step_function(20)
    old_vector = np.array([plant.parameters.values[name] for name in baseline_plant.PLANT_PARAMETERS])
    state, reached_contact = np.zeros(5), False
    for u in _voltages(800):
        plant.advance(float(u))
        state = np.asarray(old(state, float(u), plant._h, old_vector)).reshape(5)
        assert np.array_equal(plant.state[:5], state)
        reached_contact |= plant.normal_force > 0.0
    assert reached_contact


def test_the_realistic_set_changes_the_response(params: object) -> None:
    """The other half of the check above: with the scenario's [plant] table the trajectory is not the model's."""
    scenario = load_scenario(SCENARIOS / "engagement.toml")
    plants = [_plant(params, effects, scenario["mismatch"]) for effects in ({}, scenario["plant"])]
    for u in _voltages(300):
        for plant in plants:
            plant.advance(float(u))
    assert not np.array_equal(plants[0].state[:5], plants[1].state[:5])


def test_delay_applies_each_voltage_one_sample_later(params: object) -> None:
    delayed, prompt = _plant(params, {"delay": 1.0}), _plant(params, {})
    voltages = _voltages(200)
    applied = []
    for k, u in enumerate(voltages):
        delayed.advance(float(u))
        prompt.advance(float(voltages[k - 1]) if k else 0.0)
        applied.append(delayed.applied)
        assert np.array_equal(delayed.state, prompt.state)
    assert applied[0] == 0.0 and np.array_equal(applied[1:], voltages[:-1])


def test_half_sample_delay_lies_between_none_and_one(params: object) -> None:
    angles = []
    for delay in (0.0, 0.5, 1.0):
        plant = _plant(params, {"delay": delay})
        for u in _voltages(40):
            plant.advance(float(u))
        angles.append(plant.theta_m)
    assert angles[0] > angles[1] > angles[2]  # a rising voltage: the later it acts, the less the motor has turned


def test_pwm_voltage_is_on_the_duty_grid(params: object) -> None:
    """10-bit duty of V_max: the applied voltage is a multiple of V_max / 1024, the nearest one."""
    plant = _plant(params, {"pwm_bits": 10})
    step = params.V_max / 1024
    for u in np.linspace(-params.V_max, params.V_max, 997):
        plant.advance(float(u))
        assert plant.applied / step == pytest.approx(round(plant.applied / step), abs=1e-9)
        assert abs(plant.applied - u) <= step / 2 + 1e-12
    assert len({round(plant.quantize(float(u)) / step) for u in np.linspace(0.0, step * 10, 101)}) == 11


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_dead_time_loses_its_voltage_against_the_current(params: object, sign: float) -> None:
    """Locked rotor: i = (u - V_dt sgn i) / R with V_dt = 2 t_d f_pwm V_max (two legs; 1 us at 20 kHz: 0.48 V)."""
    plant = _locked(params, {"dead_time": 1e-6, "pwm_frequency": 20e3})
    loss = 2 * 1e-6 * 20e3 * params.V_max
    for _ in range(100):  # 100 T_s = 200 L / R
        plant.advance(sign * 3.0)
    assert plant.state[0] == pytest.approx(sign * (3.0 - loss) / params.R_m, rel=1e-6)
    assert loss == pytest.approx(0.48)


def test_current_limit_bounds_the_current(params: object) -> None:
    stall = params.V_max / params.R_m
    plant = _locked(params, {"current_limit_fraction": 0.5})
    currents = []
    for k in range(200):
        plant.advance(params.V_max if k < 100 else -params.V_max)
        currents.append(plant.state[0])
    assert np.max(np.abs(currents)) <= 0.5 * stall * (1 + 1e-3)
    assert currents[99] == pytest.approx(0.5 * stall, rel=1e-3) and currents[-1] == pytest.approx(-0.5 * stall,
                                                                                                  rel=1e-3)
    unlimited = _locked(params, {})
    for _ in range(100):
        unlimited.advance(params.V_max)
    assert unlimited.state[0] == pytest.approx(stall, rel=1e-6)


def _holding_torque(plant: Plant, omega_m: float, twist: float) -> float:
    """The motor torque k_t i that holds omega_m' = 0 with the plate-side twist ``twist`` (rad), motor moving."""
    rate = rate_function(20)
    v = plant.parameters.values
    x = np.array([0.0, v["N_g"] * twist, omega_m, 0.0, 0.0, 25.0])
    accelerations = []
    for i in (0.0, 1.0):
        x[0] = i
        accelerations.append(float(rate(x, 0.0, plant._h, plant._vector)[2]))
    return v["k_t"] * (-accelerations[0] / (accelerations[1] - accelerations[0]))


def test_gear_efficiency_depends_on_the_direction_of_power(params: object) -> None:
    """Against a load torque T_L = k_a twist / N_g: forward (motor drives) the motor gives T_L / eta_f, backward
    (the load drives the motor back) it holds T_L eta_b; no other friction, no viscous term."""
    plant = _frictionless(params, {"gear_efficiency_forward": 0.9, "gear_efficiency_back": 0.8}, b_viscous_m=0.0)
    twist = 1e-3
    load = params.k_a * twist / params.N_g
    assert _holding_torque(plant, 10.0, twist) / load == pytest.approx(1 / 0.9, rel=1e-9)
    assert _holding_torque(plant, -10.0, twist) / load == pytest.approx(0.8, rel=1e-9)
    ideal = _frictionless(params, {}, b_viscous_m=0.0)
    assert _holding_torque(ideal, 10.0, twist) / load == pytest.approx(1.0, rel=1e-12)


def test_backlash_is_a_dead_band_of_the_stated_width(params: object) -> None:
    """T_a is zero for a twist inside +-b/2 and k_a (|twist| - b/2) outside it; driven from the centre, the plate
    starts to move when the motor has turned b/2 N_g."""
    width = math.radians(0.2)
    plant = _frictionless(params, {"backlash_deg": 0.2})
    for twist, expected in ((0.0, 0.0), (0.49 * width, 0.0), (-0.49 * width, 0.0),
                            (width, params.k_a * width / 2), (-width, -params.k_a * width / 2)):
        plant.state = np.array([0.0, params.N_g * twist, 0.0, 0.0, 0.0, 25.0])
        assert plant.outputs()[0] == pytest.approx(expected, abs=1e-9)
    plant.state = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 25.0])
    while plant.state[3] < 1e-9:
        before = plant.theta_m / params.N_g
        plant.advance(0.5)
    assert before <= width / 2 <= plant.theta_m / params.N_g


def test_cushion_spring_force_stroke_curve_and_end_stops(params: object) -> None:
    """F_n(d) = k_p d (1 - c + c d / d_c): k_p d_c at d_c, a local stiffness k_p (1 - c) at the kiss point; past
    the solid pack d_solid the end stop adds k_stop (d - d_solid); past the open stop it pushes the plate back."""
    effects = {"cushion_progression": 0.4, "cushion_calibration_force_fraction": 0.25,
               "end_stop_stiffness_factor": 10.0, "solid_compression_fraction": 1.0}  # no force scale: k_p gap
    plant = _frictionless(params, effects)
    d_c, k_p, gap, beta = 0.25 * params.gap, params.k_p, params.gap, params.beta

    def force(d: float) -> float:
        plant.state = np.array([0.0, 0.0, 0.0, (gap + d) / beta, 0.0, 25.0])
        return plant.normal_force

    assert force(d_c) == pytest.approx(k_p * d_c, rel=1e-12)
    assert force(d_c / 2) == pytest.approx(k_p * d_c / 2 * 0.8, rel=1e-12)
    assert force(1e-8) / 1e-8 == pytest.approx(0.6 * k_p, rel=1e-4)  # the kiss point's local stiffness
    solid = gap
    assert force(solid + 1e-5) - k_p * (solid + 1e-5) * (0.6 + 0.4 * (solid + 1e-5) / d_c) == pytest.approx(
        10 * k_p * 1e-5, rel=1e-9)
    plant.state = np.array([0.0, 0.0, 0.0, -1e-5 / beta, 0.0, 25.0])
    plate_acceleration = float(rate_function(20)(plant.state, 0.0, plant._h, plant._vector)[4])
    # the stop's push beta k_stop 1e-5, plus the spring k_a twist of the motor left at theta_m = 0
    assert plate_acceleration * params.J_a == pytest.approx(beta * 10 * k_p * 1e-5 + params.k_a * 1e-5 / beta,
                                                            rel=1e-9)


def test_kiss_point_offset_moves_the_contact(params: object) -> None:
    plant = _frictionless(params, {"kiss_point_offset_fraction": 0.05})
    for stroke, touching in ((1.04 * params.gap, False), (1.06 * params.gap, True)):
        plant.state = np.array([0.0, 0.0, 0.0, stroke / params.beta, 0.0, 25.0])
        assert (plant.normal_force > 0.0) is touching
    assert plant.normal_force == pytest.approx(params.k_p * 0.01 * params.gap, rel=1e-9)


def test_winding_resistance_rises_039_percent_per_kelvin(params: object) -> None:
    """Locked rotor with the winding held at 75 C (a huge heat capacity): i = u / (R_m (1 + 0.0039 * 50))."""
    hot = _locked(params, {"copper_coefficient": ALPHA_COPPER, "winding_temperature": 75.0,
                           "winding_heat_capacity": 1e5})
    cold = _locked(params, {"copper_coefficient": ALPHA_COPPER, "winding_temperature": 25.0,
                            "winding_heat_capacity": 1e5})
    for _ in range(100):
        hot.advance(3.0)
        cold.advance(3.0)
    assert pytest.approx(0.0039) == ALPHA_COPPER
    assert cold.state[0] / hot.state[0] == pytest.approx(1 + 0.0039 * 50, rel=1e-4)
    assert cold.state[0] == pytest.approx(3.0 / params.R_m, rel=1e-4)


def test_winding_heats_by_its_copper_loss(params: object) -> None:
    """C_w T_w' = R i^2 - (T_w - T_amb) / R_th: from ambient, 0.1 s at 5 A in 0.6 ohm warms 30 J/K by 0.05 K."""
    plant = _locked(params, {"copper_coefficient": ALPHA_COPPER, "winding_heat_capacity": 30.0})
    for _ in range(100):
        plant.advance(5.0 * params.R_m)
    expected = params.R_m * 5.0**2 * 0.1 / 30.0
    assert plant.state[5] - 25.0 == pytest.approx(expected, rel=0.02)


def test_friction_coefficient_of_slip_speed_and_temperature() -> None:
    assert friction_coefficient(0.3, 30.0, 25.0, 5e-4, 30.0, -1e-3) == 0.3
    assert friction_coefficient(0.3, 50.0, 25.0, 5e-4, 30.0, -1e-3) == pytest.approx(0.3 * 1.01)
    assert friction_coefficient(0.3, 30.0, 75.0, 5e-4, 30.0, -1e-3) == pytest.approx(0.3 * 0.95)


@pytest.mark.parametrize(("effects", "rule"), [({"backlash": 0.1}, "a known plant effect"),
                                               ({"delay": 2.0}, "[0, 1]"), ({"pwm_bits": "10"}, "a number"),
                                               ({"gear_efficiency_forward": 0.0}, "[0.05, 1]")])
def test_bad_plant_table_is_refused_naming_the_key(params: object, effects: dict, rule: str) -> None:
    with pytest.raises(ScenarioError) as error:
        plant_parameters(params, {}, mu=0.3, effects=effects, source="s.toml")
    assert f"plant.{next(iter(effects))}" in str(error.value) and rule in str(error.value)


def test_shipped_scenarios_switch_each_effect_by_a_known_key() -> None:
    for name in ("free_space.toml", "engagement.toml"):
        table = load_scenario(SCENARIOS / name)["plant"]
        assert set(table) <= set(PLANT_KEYS)
        assert table["delay"] == 1.0 and table["pwm_bits"] == 10 and table["backlash_deg"] > 0


@pytest.mark.parametrize("delayed", [False, True])
def test_dob_alignment_with_a_one_sample_delay(generated, delayed: bool) -> None:
    """The DOB's alignment (discretization.dob_alignment, audit dob.sample_alignment) on the reduced model with J 20 %
    above J_bar (the setting of test_controller_closed_loop.test_dob_estimates_an_inertia_error_in_phase), with
    u_k applied one sample late. The delay is an input disturbance d = u_k-1 - u_k the DOB cannot tell from any
    other: d_hat still equals Q[LPF[(d_k-1 + d_k-2) / 2]] of the total (the alignment holds; measured 0.16 % rms
    without the delay, 0.11 % with it), but against the inertia disturbance alone it is off by the delay's share
    (measured: 0.16 % without the delay, 55 % with it)."""
    from inertia_mismatch import InertiaMismatchPlant, first_order_zoh

    module = support.load_module(generated("seca_heavy_duty.toml") / "numpy" / "seca_controller.py")
    p0 = module.DEFAULT_PARAMS
    p = dataclasses.replace(p0, phi1_0=0.0, delta_1=0.0, delta_2=0.0, delta_1_dob=0.0, delta_2_dob=0.0)
    plant = InertiaMismatchPlant(p, mu=p.mu_0, phi1=0.0, phi2=p.phi2_0, r=p.r_0, quantize=False)
    controller = module.Controller(params=p, variant="asmc_dob")
    n, w, amplitude = 1500, 2 * np.pi * 4.0, 0.5
    d_hat, inertia, total = np.zeros(n), np.zeros(n), np.zeros(n)
    held = 0.0
    for k in range(n):
        t = k * p.T_s
        speed_before = plant.x[1]
        u = float(controller.step(plant.measure(), amplitude * np.sin(w * t) ** 2, amplitude * w * np.sin(2 * w * t),
                                  2 * amplitude * w**2 * np.cos(2 * w * t)))
        applied = held if delayed else u
        plant.advance(applied)
        held = u
        d_hat[k] = float(controller.state.d_hat)
        inertia[k] = -plant.excess * p.J_m_bar * (plant.x[1] - speed_before) / p.T_s / p.p_gain
        total[k] = inertia[k] + applied - u

    def expected(disturbance: np.ndarray) -> np.ndarray:
        paired = np.concatenate([[0.0, 0.0], (disturbance[1:-1] + disturbance[:-2]) / 2])
        return first_order_zoh(first_order_zoh(paired, float(p.a_omega)), float(p.a_q))

    late = slice(500, None)

    def residual(reference: np.ndarray) -> float:
        return float(np.sqrt(np.mean((d_hat[late] - reference[late]) ** 2) / np.mean(reference[late] ** 2)))

    of_total, of_inertia = residual(expected(total)), residual(expected(inertia))
    print(f"delay {delayed}: d_hat residual {of_total:.4f} of the total disturbance, {of_inertia:.4f} of the "
          f"inertia disturbance alone")
    assert of_total < 0.02
    assert (of_inertia > 0.1) is delayed


@pytest.mark.parametrize(("table", "field"), [("[plant]\ndelay = -1.0\n", "plant.delay"),
                                              ("[plant]\nbacklash = 0.1\n", "plant.backlash"),
                                              ("plant = 3\n", "plant")])
def test_cli_refuses_a_bad_plant_table_in_one_line(tmp_path: Path, table: str, field: str) -> None:
    text = (SCENARIOS / "free_space.toml").read_text()
    path = tmp_path / "bad plant.toml"
    path.write_text(table + text[:text.index("\n[plant]") + 1] if table.startswith("plant") else
                    text[:text.index("\n[plant]") + 1] + table)
    result = subprocess.run([seca_executable(), "simulate", "free-space", "--scenario", str(path)], capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and f"bad plant.toml: {field}" in result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
