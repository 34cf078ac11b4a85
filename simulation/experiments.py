"""`seca simulate`'s experiments: the generated controller on the full-order plant (1)-(10), the paper's runs.

Free space (Table I): every controller of :data:`~seca.simulation.baselines.FREE_SPACE_CONTROLLERS` follows the
scenario's minimum-jerk stroke and sine (:mod:`seca.simulation.references`). Engagement (Figs 6-8): ASMC+DOB
approaches, holds slip-ready, then follows the requested normal force through Phi(mu_hat) (16), with the clutch's
mu(slip, T) (:func:`~seca.simulation.plant.friction_coefficient`); without adaptation (Fig. 7), SMC. Each run is
the closed loop of :mod:`seca.simulation.loop` on the true plant of the scenario
(:func:`~seca.simulation.scenario.plant_parameters`), with the Lyapunov monitor (:func:`make_monitor`, (25)-(29))
on request, and the metrics of :mod:`seca.simulation.metrics`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from seca.simulation.backends import Backend
from seca.simulation.baselines import FREE_SPACE_CONTROLLERS, VARIANTS, make_controller
from seca.simulation.driveline import (
    OBJECTIVES,
    DrivelineLog,
    Sensors,
    check_integration,
    driveline_settings,
    make_driveline,
    transmitted_mu,
)
from seca.simulation.faults import fault_injection
from seca.simulation.loop import Run, closed_loop
from seca.simulation.metrics import (
    IDENTIFIABLE_BAND_FRACTION,
    driveline_metrics,
    engagement_metrics,
    force_error_parts,
    free_space_metrics,
    mu_settling_time,
)
from seca.simulation.monitor import Monitor
from seca.simulation.plant import Plant, PlantParameters, friction_coefficient
from seca.simulation.references import free_space_reference
from seca.simulation.scenario import (
    clutch_settings,
    force_limit,
    force_target,
    load_scenario,
    move_height,
    plant_effects,
    plant_parameters,
    true_friction_coefficients,
)


def make_monitor(backend: Backend, plant: PlantParameters, mu: float) -> Monitor:
    """The Lyapunov monitor with the truth of this plant: r(mu), lumped Coulomb phi_1, phi_2' = q + phi_2."""
    v, p = plant.values, backend.params
    q_true = v["k_t"] * v["k_m"] / v["R_m"] + v["b_viscous_m"]
    truth = backend.module.Truth(r=float(backend.module.reaction_stiffness(mu)),
                                 phi1=v["T_coulomb_m"] + v["T_coulomb_a"] / v["N_g"],
                                 phi2=q_true + v["b_viscous_a"] / v["N_g"] ** 2,
                                 phi0=v["hysteresis"] * (v["T_coulomb_m"] + v["T_coulomb_a"] / v["N_g"]))
    D = (p.T_static_m - p.T_coulomb_m) + p.k_t * p.L_m * p.lambda_z * p.V_max / p.R_m**2  # gains' |p d_h| estimate
    slack = {"encoder_resolution": p.encoder_resolution, "T_s": p.T_s, "J_m_bar": p.J_m_bar, "sigma": p.sigma_z,
             "delta": p.delta_z, "M": p.M_z, "D": D}
    return Monitor(backend.module, truth, p.T_s, p.V_max, slack)


def simulate_free_space(backend: Backend, scenario: dict[str, Any], variant: str,
                        monitor: Monitor | None = None, params: object | None = None) -> Run:
    """One free-space run of ``variant`` (generated defaults, or ``params``) on the scenario's trajectory."""
    p = backend.params
    t, theta_md, dtheta_md, ddtheta_md = free_space_reference(p, scenario["trajectory"])
    plant = Plant(plant_parameters(p, scenario.get("mismatch", {}), mu=p.mu_0, effects=scenario.get("plant", {}),
                                   force_scale=force_limit(backend, p.mu_min)))
    controller = make_controller(backend, variant, params)
    disturbance = scenario.get("disturbance", {})
    return closed_loop(backend, plant, controller, t, theta_md, dtheta_md, ddtheta_md, disturbance,
                       label=f"free-space {variant}", monitor=monitor, fault=fault_injection(scenario.get("fault")))


def free_space(hardware: Path, scenario_path: Path, backend_kind: str = "numpy",
               monitor: bool = False) -> tuple[dict[str, Any], dict]:
    """``seca simulate free-space``: Table I's metrics of every free-space controller on the scenario (and the
    Lyapunov monitor's summary with ``monitor``), and the runs by controller; the scenario is checked first."""
    scenario = load_scenario(scenario_path, "free_space")
    backend = Backend(hardware, backend_kind)
    trajectory = scenario["trajectory"]
    p = backend.params
    move_stroke = p.beta * move_height(p, trajectory, scenario_path.name) / p.N_g  # refuses before any run
    plant_effects(p, scenario.get("plant", {}), scenario_path.name)
    truth_plant = plant_parameters(p, scenario.get("mismatch", {}), mu=p.mu_0, effects=scenario.get("plant", {}),
                                   force_scale=force_limit(backend, p.mu_min)) if monitor else None
    fault_injection(scenario.get("fault"), scenario_path.name)
    monitors: dict[str, Monitor] = {}
    runs = {}
    for variant in FREE_SPACE_CONTROLLERS:
        if truth_plant is not None and variant in VARIANTS:  # the monitor reads the generated controller's V
            monitors[variant] = make_monitor(backend, truth_plant, p.mu_0)
        runs[variant] = simulate_free_space(backend, scenario, variant, monitors.get(variant))
    results = {variant: free_space_metrics(run, trajectory, move_stroke) for variant, run in runs.items()}
    document = {"scenario": str(scenario_path), "hardware": str(hardware), "backend": backend_kind,
                "V_max": float(p.V_max), "controllers": results,
                "ordering_rms": " > ".join(sorted(results, key=lambda v: -results[v]["rms_mm"])),
                "ordering_max": " > ".join(sorted(results, key=lambda v: -results[v]["max_mm"]))}
    if monitor:
        document["monitor"] = {v: m.summary(runs[v].time) for v, m in monitors.items()}
        for variant, m in monitors.items():
            runs[variant].lyapunov = (np.array(m.values), np.array(m.bounds))
    return document, runs


def engagement(hardware: Path, scenario_path: Path, backend_kind: str = "numpy",
               monitor: bool = False) -> tuple[dict[str, Any], dict]:
    """``seca simulate engagement``: ASMC+DOB at each true mu of the scenario, the force, torque and mu_hat
    metrics over the second half of ENGAGE per run, and the runs by mu; the scenario is checked first."""
    scenario = load_scenario(scenario_path, "engagement")
    backend = Backend(hardware, backend_kind)
    traj = scenario["trajectory"]
    mus = true_friction_coefficients(backend.params, scenario.get("truth", {}), scenario_path.name)
    fault_injection(scenario.get("fault"), scenario_path.name)  # refuses a bad [fault] table before any run
    for mu in mus:  # refuse before the first run, not after the others
        force_target(backend, traj, mu, scenario_path.name)
    plant_effects(backend.params, scenario.get("plant", {}), scenario_path.name)
    shafts = driveline_settings(scenario["driveline"], scenario_path.name) if "driveline" in scenario else None
    if shafts is not None:
        check_integration(shafts, backend.params.T_s, source=scenario_path.name)
    runs = {}
    rows = []
    objectives = OBJECTIVES if shafts is not None else ("paper",)
    for mu, objective in ((mu, objective) for mu in mus for objective in objectives):
        truth_plant = plant_parameters(backend.params, scenario.get("mismatch", {}), mu=float(mu),
                                       effects=scenario.get("plant", {}),
                                       force_scale=force_limit(backend, backend.params.mu_min))
        watcher = make_monitor(backend, truth_plant, float(mu)) if monitor else None
        run = simulate_engagement(backend, scenario, float(mu), watcher, objective=objective)
        if watcher is not None:
            run.lyapunov = (np.array(watcher.values), np.array(watcher.bounds))
        runs[f"mu={mu}" if objective == "paper" else f"mu={mu} {objective}"] = run
        engaged = run.time >= traj["engage_start"] + 0.5 * (traj["duration"] - traj["engage_start"])
        # the force the filtered reference angle asks for, through the true Phi(mu) of (16): tracking + mu_hat error
        reference_force = float(backend.module.normal_force_gain(float(mu))) * np.maximum(
            run.theta_md - backend.params.theta_m_contact, 0.0)
        force_error = reference_force - run.normal_force
        in_band = float(np.mean(np.abs(run.omega_m[engaged]) < backend.params.omega_eps))
        rows.append({
            **({"objective": objective} if shafts is not None else {}),
            "mu_true": float(mu), "mu_hat_final": float(run.mu_hat[-1]),
            "mu_error_percent": float(100 * abs(run.mu_hat[-1] - mu) / mu),
            **engagement_metrics(run, float(mu), backend.params.R_c, engaged),
            "normal_force_rms_error_N": float(np.sqrt(np.mean(force_error[engaged] ** 2))),
            "force_error_parts": force_error_parts(run.force_desired, reference_force, run.normal_force, engaged),
            "settling_s": mu_settling_time(run, float(mu), traj["engage_start"]),
            # mu_hat is identified from sliding motion: inside |omega| < omega_eps the friction regressor is
            # linear and stick-slip friction is taken for r (docs/simulation.md); a simulator diagnostic, from
            # the plant's motor speed over the second half of ENGAGE
            "friction_band_fraction": in_band,
            "mu_identifiable": in_band <= IDENTIFIABLE_BAND_FRACTION,
            # a monitor of the safety layer latched (0 V: the clutch opens); docs/controller.md, the safety layer
            "safe_state": bool(run.safe_state),
            **({"monitor": watcher.summary(run.time)} if watcher is not None else {}),
            **({"driveline": driveline_metrics(run, float(mu), backend.params.R_c, shafts["friction_surfaces"],
                                               traj["engage_start"], traj["reference_bandwidth"])}
               if shafts is not None else {}),
        })
    document = {"scenario": str(scenario_path), "hardware": str(hardware), "backend": backend_kind,
                "V_max": float(backend.params.V_max), "runs": rows}
    if len(rows) == 1:
        document.update(rows[0])
    return document, runs


def engagement_without_adaptation(hardware: Path, scenario_path: Path, mu: float) -> Run:
    """The paper's Fig. 7 run: the engagement scenario with SMC, the same z loop with the estimates held at their
    initial values (r_hat = r(mu_0), so Phi(mu_0) in (16)) and no DOB; one true mu."""
    return simulate_engagement(Backend(hardware, "numpy"), load_scenario(scenario_path), mu, variant="smc")


def simulate_engagement(backend: Backend, scenario: dict[str, Any], mu: float,
                        monitor: Monitor | None = None,
                        variant: str = "asmc_dob", objective: str = "paper") -> Run:
    """One engagement run at true ``mu``: the approach ramp, the dithered slip-ready hold, then from ENGAGE the
    angle of the requested force through Phi(mu_hat) (16) (``objective="paper"``) or the torque layer's target for
    the requested torque T_d = n mu R_c F_nd (``"torque"``, with a ``[driveline]``), each through a 2nd-order
    filter of the scenario's ``reference_bandwidth``; the clutch's mu(slip, T) and its adiabatic heating."""
    if objective not in OBJECTIVES or (objective == "torque" and "driveline" not in scenario):
        raise ValueError(f"objective: {objective!r} is not one of {OBJECTIVES} (torque needs a [driveline])")
    p = backend.params
    module = backend.module
    traj = scenario["trajectory"]
    n = round(traj["duration"] / p.T_s)
    t = np.arange(n) * p.T_s
    mean_force, variation = force_target(backend, traj, mu)
    force = mean_force + variation * np.sin(2 * np.pi * traj["force_frequency"] * t)
    force = np.where(t >= traj["engage_start"], force, 0.0)
    effects = scenario.get("plant", {})
    plant = Plant(plant_parameters(p, scenario.get("mismatch", {}), mu=mu, effects=effects,
                                   force_scale=force_limit(backend, p.mu_min)))
    controller = backend.controller(variant)  # "smc": the paper's Fig. 7, without adaptation
    clutch = clutch_settings(effects)
    heat = [0.0]  # J dissipated in the clutch so far
    driveline = None if "driveline" not in scenario else make_driveline(scenario["driveline"], p.R_c)
    shafts = DrivelineLog(n) if driveline is not None else None
    sensors = Sensors(driveline.settings) if driveline is not None else None
    sensed = [(0.0, 0.0, 0.0)]  # the shafts' signals at t_k, before the driveline advances over the sample
    layer = backend.torque_layer(driveline.settings["input_inertia"]) if objective == "torque" else None
    layer_log = {name: np.zeros(n) for name in ("mu_hat_torque", "clutch_torque_estimate", "touch_offset",
                                               "mu_hat_position")}

    def clutch_state(k: int, plant_now: Plant) -> float:
        """The true mu at t_k: the slip speed's linear profile over ENGAGE and the lining's adiabatic heating
        by the dissipated power T_c slip (the previous sample's), through :func:`friction_coefficient`."""
        share = min(max((t[k] - traj["engage_start"]) / (traj["duration"] - traj["engage_start"]), 0.0), 1.0)
        slip = clutch["slip_speed_start"] + share * (clutch["slip_speed_end"] - clutch["slip_speed_start"])
        temperature = clutch["lining_start"] + heat[0] / clutch["clutch_heat_capacity"]
        mu_now = friction_coefficient(mu, slip, temperature, clutch["mu_slip_gradient"],
                                      clutch["slip_speed_reference"], clutch["mu_temperature_gradient"])
        plant_now.set("mu", mu_now)
        heat[0] += mu_now * p.R_c * plant_now.normal_force * slip * p.T_s
        return mu_now

    def driveline_state(k: int, plant_now: Plant) -> float:
        """With a ``[driveline]``: the slip is the shafts' (D1)-(D6), mu(slip, T) of the lining heated by what
        the pack dissipated; the wedge feels the friction the pack transmits, mu_eff = |T_c| / (n R_c F_n) (mu in
        slip, less when locked and carrying less than its capacity), the previous sample's."""
        assert driveline is not None and shafts is not None
        temperature = clutch["lining_start"] + driveline.energy.clutch / clutch["clutch_heat_capacity"]
        mu_now = friction_coefficient(mu, abs(driveline.slip), temperature, clutch["mu_slip_gradient"],
                                      clutch["slip_speed_reference"], clutch["mu_temperature_gradient"])
        force = plant_now.normal_force
        assert sensors is not None
        sensed[0] = sensors.read(driveline)
        plant_now.set("mu", transmitted_mu(driveline, mu_now, force))
        driveline.advance(force, mu_now, p.T_s)
        shafts.record(k, driveline, mu_now)
        return mu_now

    def torque_step(k: int, engaged: bool, last_voltage: float) -> float:
        """The torque layer on the sensors at t_k: the quantized motor angle, the shafts, the current, and the
        voltage the position step returned at the last sample."""
        assert layer is not None and sensors is not None and driveline is not None
        measured = round(plant.theta_m / p.encoder_resolution) * p.encoder_resolution
        omega_in, omega_c, source = sensed[0]
        requested = driveline.settings["friction_surfaces"] * mu * p.R_c * force[k]
        target = float(layer.step(measured, omega_in, omega_c, source, sensors.current(float(plant.state[0])),
                                  last_voltage, requested, engaged))
        layer_log["mu_hat_torque"][k], layer_log["clutch_torque_estimate"][k] = (float(layer.mu_hat),
                                                                                float(layer.clutch_torque))
        layer_log["touch_offset"][k] = float(layer.touch)
        return target

    wn = traj["reference_bandwidth"]
    filtered = np.zeros(3)
    ready = traj["slip_ready_fraction"] * p.theta_m_contact

    def reference(k: int, ctrl: object) -> tuple[float, float, float]:
        time = t[k]
        if time < traj["approach_end"]:
            target = ready * time / traj["approach_end"]
        elif time < traj["engage_start"]:  # slip-ready: hold short of contact, dithered both ways (phi_0 learns)
            dither = traj.get("slip_ready_dither", 0.0) * p.theta_m_contact
            phase = 2 * np.pi * traj.get("dither_frequency", 4.0) * (time - traj["approach_end"])
            target = ready + dither * np.sin(phase)
        else:  # the desired angle follows the desired force through Phi(mu_hat), (16): adapted online
            target = float(module.motor_angle_for_force(float(ctrl.mu_hat), force[k]))
        if layer is not None:  # every sample (its filters run from the start); its target from ENGAGE
            torque_target = torque_step(k, time >= traj["engage_start"], float(ctrl.state.u_prev))
            target = torque_target if time >= traj["engage_start"] else target
        accel = wn**2 * (target - filtered[0]) - 2 * wn * filtered[1]
        filtered[0] += p.T_s * filtered[1]
        filtered[1] += p.T_s * accel
        filtered[2] = accel
        return float(filtered[0]), float(filtered[1]), float(filtered[2])

    run = closed_loop(backend, plant, controller, t, t, t, t, scenario.get("disturbance", {}),
                      f"engagement mu={mu}", force_desired=force, engage_at=traj["engage_start"],
                      slip_ready_at=traj["approach_end"], reference_update=reference, monitor=monitor,
                      plant_update=clutch_state if driveline is None else driveline_state,
                      fault=fault_injection(scenario.get("fault")))
    if shafts is not None:
        run.driveline = shafts.arrays()
    if layer is not None and run.driveline is not None:  # mu_hat of this objective is mu_T; r_hat's is kept
        layer_log["mu_hat_position"] = run.mu_hat.copy()
        run.driveline.update(layer_log)
        run.mu_hat = layer_log["mu_hat_torque"].copy()
    return run
