"""The derivation against hand derivations and physical identities (independent of the code printers).

Hand formulas are typed here from the model equations (4), (6)-(9), (12) and (1a)-(1b), not from the derivation
modules; numeric checks solve the static equilibrium of the full model with mpmath at 40 digits.
"""

from __future__ import annotations

import mpmath
import pytest
import sympy as sp

import support
from seca.codegen.context import derived_constant_values
from seca.derivation import engagement, evaluation, exports, friction_estimate, reduction, time_scales
from seca.derivation import full_model as fm
from seca.derivation import symbols as s
from seca.derivation.defaults import load_hardware

mu, theta_m = s.mu, s.theta_m
k_b_hand = (s.beta - mu * s.R_c) * s.k_p * s.beta  # (15a)-(15b)


def is_zero(expression: sp.Expr) -> bool:
    return sp.simplify(expression) == 0


def test_wedge_term_of_5_is_beta_times_normal_force() -> None:
    """(5) -> (10): 2 r_p F_p sin(alpha) with F_p = F_n / cos(alpha) (7) equals beta F_n, beta from (8)."""
    F = sp.Symbol("F", positive=True)
    printed = fm.self_energizing_torque_printed(F)
    assert is_zero(printed - 2 * s.r_p * sp.tan(s.alpha) * F)
    model = fm.full_model()
    difference = model.plate_slip.rhs - model.plate_slip_wedge.rhs
    assert is_zero(difference.subs(s.beta, 2 * s.r_p * sp.tan(s.alpha)))


def test_xi_k_b_and_torque_balance() -> None:
    assert is_zero(reduction.xi(mu) - (s.beta - mu * s.R_c))  # (15b)
    assert is_zero(reduction.k_b(mu) - k_b_hand)  # (15a)
    T_a = sp.Symbol("T_a", real=True)
    balance = reduction.torque_balance(mu)  # (12): beta F_n = T_a + mu R_c F_n
    assert is_zero((balance.rhs - balance.lhs) - (T_a + mu * s.R_c * s.F_n - s.beta * s.F_n))


def test_plate_angle_normal_force_gain_and_reaction_stiffness_by_hand() -> None:
    theta_a_hand = s.k_a * theta_m / (s.N_g * (k_b_hand + s.k_a))  # (14)
    phi_hand = s.k_a / (s.beta - mu * s.R_c) * (k_b_hand / (s.N_g * (k_b_hand + s.k_a)))  # (16b)
    r_hand = s.k_a / s.N_g**2 * k_b_hand / (k_b_hand + s.k_a)  # (19d)
    assert is_zero(reduction.plate_angle(mu, theta_m) - theta_a_hand)
    assert is_zero(reduction.normal_force_gain(mu) - phi_hand)
    assert is_zero(reduction.reaction_stiffness(mu) - r_hand)


def test_static_solution_satisfies_the_model_equations() -> None:
    """Physical identities: (9) F_n = k_p beta theta_a, (12) with (4), and r theta_m = T_a / N_g of (1b)."""
    theta_a = reduction.plate_angle(mu, theta_m)
    force = reduction.normal_force_gain(mu) * theta_m
    T_a = fm.transmission_torque(theta_m, theta_a)
    assert is_zero(force - s.k_p * s.beta * theta_a)
    assert is_zero(s.beta * force - (T_a + mu * s.R_c * force))
    assert is_zero(reduction.reaction_stiffness(mu) * theta_m - T_a / s.N_g)


def test_reaction_stiffness_properties() -> None:
    """r -> w = k_a / N_g^2 for a rigid wedge, 0 < r < w, and (31) dr/dk_b = w k_a / (k_b + k_a)^2 > 0."""
    assert is_zero(reduction.w_definition() - s.k_a / s.N_g**2)
    k_b = sp.Symbol("k_b", positive=True)
    r_of_k_b = s.w * k_b / (k_b + s.k_a)
    assert is_zero(r_of_k_b.subs(s.w, s.k_a / s.N_g**2).subs(k_b, k_b_hand) - reduction.reaction_stiffness(mu))
    slope = sp.diff(r_of_k_b, k_b)
    assert is_zero(slope - s.w * s.k_a / (k_b + s.k_a) ** 2)
    assert sp.factor(slope).is_positive


def test_reduced_model_constants() -> None:
    """(19a)-(19c) from (1a), (1b), (3): p, q as printed; J_bar = J_m + J_a / N_g^2 (the print has J_a / N_g)."""
    model = reduction.reduced_model()
    assert is_zero(model.p - s.k_t / s.R_m)
    assert is_zero(model.q - (s.k_t * s.k_m / s.R_m + s.b_viscous_m))
    # kinetic energy 1/2 J_m w^2 + 1/2 J_a (w / N_g)^2 = 1/2 J_bar w^2
    assert is_zero(model.J_bar - (s.J_m + s.J_a / s.N_g**2))
    assert not is_zero(model.J_bar - (s.J_m + s.J_a / s.N_g))
    assert is_zero(model.coulomb_friction - (s.T_coulomb_m + s.T_coulomb_a / s.N_g))


def test_mu_from_reaction_stiffness_inverts_r() -> None:
    inverse = friction_estimate.mu_from_reaction_stiffness()
    assert is_zero(inverse.subs(s.r_hat, reduction.reaction_stiffness(mu)) - mu)


def test_mu_hat_rate_is_43_and_the_chain_rule() -> None:
    """(43): d mu_hat/dt = -(k_b + k_a)^2 / (w k_a k_p R_c beta) d r_hat/dt, with w = k_a / N_g^2."""
    k_b = k_b_hand.subs(mu, s.mu_hat)
    printed_43 = -((k_b + s.k_a) ** 2) / (s.k_a / s.N_g**2 * s.k_a * s.k_p * s.R_c * s.beta) * s.r_hat_rate
    assert is_zero(friction_estimate.mu_hat_rate() - printed_43)


@pytest.fixture(params=support.VALID_HARDWARE)
def hardware_numbers(request: pytest.FixtureRequest) -> dict[str, mpmath.mpf]:
    mpmath.mp.dps = 40
    hardware = load_hardware(support.hardware_path(request.param))
    return {name: mpmath.mpf(value) for name, value in hardware.values.items()}


def evaluate(expression: sp.Expr, numbers: dict[str, mpmath.mpf], **variables: object) -> mpmath.mpf:
    values = {sym: sp.Float(numbers[name], 40) for name, sym in s.HARDWARE_SYMBOLS.items()}
    values.update({getattr(s, name): sp.Float(value, 40) for name, value in variables.items()})
    return mpmath.mpf(sp.N(evaluation.in_hardware_symbols(expression).subs(values), 40))


def test_motor_angle_for_force_solves_the_full_static_equilibrium(hardware_numbers: dict) -> None:
    """At rest (omega = 0, no friction) the plate equation (10) with the free stroke must give F_n = F_nd."""
    h = hardware_numbers
    beta = 2 * h["r_p"] * mpmath.tan(h["alpha"])
    for mu_value in (h["mu_min"], (h["mu_min"] + h["mu_max"]) / 2, h["mu_max"]):
        for force in (mpmath.mpf(0), mpmath.mpf(150), mpmath.mpf(4000)):
            theta_md = evaluate(engagement.motor_angle_for_force(), h, mu=mu_value, F_nd=force)

            def normal_force(theta_a: mpmath.mpf) -> mpmath.mpf:
                return h["k_p"] * (beta * theta_a - h["gap"])  # (9), open-position convention

            def plate_balance(theta_a: mpmath.mpf, theta_md: mpmath.mpf = theta_md, mu_value=mu_value):
                transmission = h["k_a"] * (theta_md / h["N_g"] - theta_a)  # (4)
                return mu_value * h["R_c"] * normal_force(theta_a) + transmission - beta * normal_force(theta_a)

            theta_a = mpmath.findroot(plate_balance, h["gap"] / beta)
            assert abs(normal_force(theta_a) - force) <= mpmath.mpf(10) ** -25 * max(1, force)


def test_mu_hat_rate_matches_numerical_differentiation(hardware_numbers: dict) -> None:
    """d/dt mu(r_hat(t)) at t = 0 for r_hat(t) = r(mu_0) + rate t, mu(.) by root finding on the hand r(mu)."""
    h = hardware_numbers
    beta = 2 * h["r_p"] * mpmath.tan(h["alpha"])

    def r_of(mu_value: mpmath.mpf) -> mpmath.mpf:
        k_b = (beta - mu_value * h["R_c"]) * h["k_p"] * beta
        return h["k_a"] / h["N_g"] ** 2 * k_b / (k_b + h["k_a"])

    rate = mpmath.mpf("1e-3")
    r0 = r_of(h["mu_0"])

    def mu_of_time(time: mpmath.mpf) -> mpmath.mpf:
        return mpmath.findroot(lambda m: r_of(m) - (r0 + rate * time), h["mu_0"])

    numerical = mpmath.diff(mu_of_time, 0)
    derived = evaluate(friction_estimate.mu_hat_rate(), h, mu_hat=h["mu_0"], r_hat_rate=rate)
    assert abs(derived - numerical) <= mpmath.mpf(10) ** -20 * abs(numerical)


def test_derived_constants_by_hand(hardware_numbers: dict) -> None:
    h = hardware_numbers
    beta = 2 * h["r_p"] * mpmath.tan(h["alpha"])
    k_b_max = (beta - h["mu_max"] * h["R_c"]) * h["k_p"] * beta
    k_b_min = (beta - h["mu_min"] * h["R_c"]) * h["k_p"] * beta
    w = h["k_a"] / h["N_g"] ** 2
    hand = {
        "beta": beta, "w": w, "J_m_bar": h["J_m"] + h["J_a"] / h["N_g"] ** 2, "p_gain": h["k_t"] / h["R_m"],
        "q_damping": h["k_t"] * h["k_m"] / h["R_m"] + h["b_viscous_m"],
        "theta_m_contact": h["N_g"] * h["gap"] / beta, "xi_min": beta - h["mu_max"] * h["R_c"],
        "r_min": w * k_b_max / (k_b_max + h["k_a"]), "r_max": w * k_b_min / (k_b_min + h["k_a"]),
    }
    k_b_0 = (beta - h["mu_0"] * h["R_c"]) * h["k_p"] * beta
    phi2_0 = hand["q_damping"] + h["b_viscous_a"] / h["N_g"] ** 2
    no_load_speed = h["V_max"] * hand["p_gain"] / hand["q_damping"]
    hand |= {
        "a_omega": 1 - mpmath.exp(-h["T_s"] / h["tau_omega"]), "a_q": 1 - mpmath.exp(-h["T_s"] / h["tau_q"]),
        "omega_eps": 2 * h["encoder_resolution"] / h["T_s"],
        "jump_max": 2 * no_load_speed * h["T_s"] + 2 * h["encoder_resolution"], "fault_hold_samples": 5,
        "r_0": w * k_b_0 / (k_b_0 + h["k_a"]), "phi1_0": h["T_coulomb_m"] + h["T_coulomb_a"] / h["N_g"],
        "phi1_min": 0, "phi1_max": 4 * (h["T_static_m"] + h["T_coulomb_a"] / h["N_g"]),
        "phi2_0": phi2_0, "phi2_min": phi2_0 / 4, "phi2_max": 4 * phi2_0,
        "phi0_max": h["T_static_m"] + h["T_coulomb_a"] / h["N_g"],
        "reacquire_samples": 1 + mpmath.ceil(3 * h["tau_omega"] / h["T_s"]),  # three tau_omega, Sec. IV-A
    }
    # the safety layer (docs/controller.md, "Safety layer"), each limit written out from its definition there
    tau_e, count, p = h["L_m"] / h["R_m"], h["encoder_resolution"], hand["p_gain"]
    theta_m_max = hand["theta_m_contact"] + (p * h["V_max"] + hand["phi1_max"]) / hand["r_min"]
    v_open = min(h["V_max"], 2 * hand["phi1_max"] / p + h["V_max"] / 4)
    hand |= {
        "omega_ref_max": no_load_speed, "accel_ref_max": p * h["V_max"] / hand["J_m_bar"],
        "theta_m_min": -(hand["theta_m_contact"] / 10 + 2 * count), "theta_m_max": theta_m_max,
        "theta_md_max": hand["theta_m_contact"] + max(0, p * h["V_max"] - hand["phi1_0"]) / hand["r_max"],
        "du_max": h["V_max"] * h["T_s"] / (h["T_s"] + tau_e),
        "v_frozen": 4 * hand["phi0_max"] / p + h["V_max"] / 32,
        # forward loss 1/eta_f - 1 plus back loss 1 - eta_b, per the back efficiency
        "hold_band_fraction": ((1 / h["eta_forward"] - 1) + (1 - h["eta_back"])) / h["eta_back"],
        "frozen_samples": min(0xFFFE, 1 + mpmath.ceil(
            (2 * mpmath.sqrt(2 * count * hand["J_m_bar"] / (p * h["V_max"] / 32)) + 3 * tau_e) / h["T_s"])),
        "v_open": v_open,
        "open_samples": min(0xFFFE, mpmath.ceil((theta_m_max * 2 * phi2_0 / (p * v_open) + 3 * tau_e
                                                 + 3 * hand["J_m_bar"] / hand["phi2_min"]) / h["T_s"])),
        # Phi(mu_max) = beta k_a k_p / (N_g (k_b + k_a)), (16b)
        "force_open_residual": beta * h["k_a"] * h["k_p"] / (h["N_g"] * (k_b_max + h["k_a"])) * hand["phi1_max"]
        / hand["r_min"],
    }
    c1 = (h["K_z"] + h["M_z"] / (h["sigma_z"] + h["delta_z"])) / hand["J_m_bar"]
    c2 = (h["b_viscous_m"] + h["b_viscous_a"] / h["N_g"] ** 2) / hand["p_gain"]
    hand["gamma_w"] = hand["p_gain"] / (c1 * c2)  # W's weight, the unit-consistent (50)
    # the torque layer (docs/controller.md, "The torque layer"): a(mu) = (beta - mu R_c) / (N_g mu R_c), the
    # plate's static balance T_a = (beta - mu R_c) F_n over T_c = mu R_c F_n, motor side
    ratio = {m: (beta - h[m] * h["R_c"]) / (h["N_g"] * h[m] * h["R_c"]) for m in ("mu_0", "mu_min")}
    scale = h["k_t"] * h["V_max"] / (100 * h["R_m"])
    hand.update({
        "a_torque": 1 - mpmath.exp(-h["T_s"] / h["tau_torque"]), "forgetting": mpmath.exp(-h["T_s"] / h["mu_memory"]),
        "ratio_0": ratio["mu_0"], "torque_scale": scale, "P_a_0": (ratio["mu_min"] / ratio["mu_0"]) ** 2,
        "P_b_0": (ratio["mu_min"] / ratio["mu_0"]) ** 2 / 25,
        "P_c_0": 1 + (2 * (h["T_static_m"] + h["T_coulomb_a"] / h["N_g"]) / scale) ** 2,
        "F_d_0": ((h["T_static_m"] + h["T_coulomb_a"] / h["N_g"]) / 2 / scale) ** 2,
        "mu_T_step": h["T_s"] * (h["mu_max"] - h["mu_min"]) / h["mu_memory"],
        "omega_motion": 4 * h["encoder_resolution"] / h["tau_torque"],
        # the mean of the forward loss 1/eta_f - 1 and the negated back loss -(1 - eta_b)
        "gear_asymmetry": ((1 / h["eta_forward"] - 1) - (1 - h["eta_back"])) / 2,
        # (T6): the priors (1/2, 1/5, 1/10)^2 and 1 % of the stall current V_max / R_m
        "Q_R_0": mpmath.mpf(1) / 4, "Q_k_0": mpmath.mpf(1) / 25, "Q_v_0": mpmath.mpf(1) / 100,
        "current_small": h["V_max"] / h["R_m"] / 100,
        "touch_max": h["N_g"] * h["gap"] / (2 * beta),
    })
    hardware = load_hardware_from_numbers(h)
    derived = derived_constant_values(hardware)
    assert set(derived) == set(hand)
    for name, value in hand.items():
        assert abs(mpmath.mpf(derived[name]) - value) <= mpmath.mpf(10) ** -35 * abs(value), name
    assert hand["phi1_min"] <= hand["phi1_0"] <= hand["phi1_max"] and hand["r_min"] < hand["r_0"] < hand["r_max"]


def load_hardware_from_numbers(numbers: dict) -> object:
    from seca.hardware.file import Hardware

    return Hardware(values={k: float(v) for k, v in numbers.items()}, source_name="t", source_sha256="0")


def test_time_scales() -> None:
    """A1: the pole of (1a) is -R_m/L_m; the free-space reduced model (18) has its pole at -q/J_bar."""
    assert is_zero(time_scales.electrical_pole_rate() - s.R_m / s.L_m)
    model = reduction.reduced_model()
    assert is_zero(time_scales.mechanical_pole_rate() - model.q / model.J_bar)
    assert is_zero(time_scales.plate_mode_rate() - sp.sqrt(s.k_a / s.J_a))


def test_every_exported_function_is_dimensionally_consistent() -> None:
    """Each registered expression has the unit it declares (pint, with the hardware units of every symbol)."""
    from seca.hardware.fields import FIELDS
    from seca.hardware.units import unit_registry

    ureg = unit_registry()
    units = {spec.field: ureg(spec.unit) for spec in FIELDS}
    units.update({c.name: ureg(c.unit) for c in exports.derived_constants()})
    for function in exports.static_functions():
        for argument in function.arguments:
            units[argument.name] = ureg(argument.unit)
        variables = sorted(function.expression.free_symbols, key=str)
        probe = sp.lambdify(variables, function.expression, "math")
        quantity = probe(*(1.3 * units[v.name] for v in variables))
        assert quantity.dimensionality == ureg(function.unit).dimensionality, function.name
