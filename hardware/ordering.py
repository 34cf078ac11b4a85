"""The ordering rules of the hardware file's keys (mu_min < mu_0 < mu_max, alpha < 90 deg, T_static >= T_coulomb,
gear efficiencies at most 1): cross-key rules that need no model."""

from __future__ import annotations

import math

from seca.errors import HardwareError
from seca.hardware.checks import Check


def ordering_checks(v: dict[str, float]) -> list[Check]:
    checks = []
    range_ok = v["mu_min"] < v["mu_max"]
    checks.append(Check("mu bounds", "clutch.mu_min", "mu_min < mu_max", v["mu_min"], v["mu_max"], range_ok,
                        f"the admissible range is empty: mu_min = {v['mu_min']} >= mu_max = {v['mu_max']}", "1"))
    order_ok = v["mu_min"] < v["mu_0"] < v["mu_max"]
    checks.append(Check("mu range", "clutch.mu_0", "mu_min < mu_0 < mu_max", v["mu_0"], v["mu_max"], order_ok,
                        f"need mu_min < mu_0 < mu_max, got {v['mu_min']} < {v['mu_0']} < {v['mu_max']}"))
    alpha_ok = v["alpha"] < math.pi / 2
    checks.append(Check("wedge angle", "plate.alpha", "0 < alpha < 90 deg", math.degrees(v["alpha"]), 90.0,
                        alpha_ok,
                        f"the inclined surface angle must be below 90 deg, got {math.degrees(v['alpha']):.6g} deg",
                        "deg"))
    static_ok = v["T_static_m"] >= v["T_coulomb_m"]
    checks.append(Check("static friction", "motor.T_static", "T_static >= T_coulomb", v["T_static_m"],
                        v["T_coulomb_m"], static_ok,
                        f"static (breakaway) friction {v['T_static_m']} N m is below the Coulomb level "
                        f"{v['T_coulomb_m']} N m", "N*m"))
    for field, key in (("eta_forward", "efficiency_forward"), ("eta_back", "efficiency_back")):
        checks.append(Check(f"gear {key.replace('_', ' ')}", f"transmission.{key}", f"{key} <= 1", v[field], 1.0,
                            v[field] <= 1.0, f"a gear's efficiency is at most 1 (it would create energy), got "
                                             f"{v[field]!r}", "1"))
    return checks


def ordering_error(values: dict[str, float]) -> HardwareError | None:
    """The first broken ordering rule (mu bounds, alpha, T_static >= T_coulomb, efficiencies <= 1) of the hardware
    keys, if any."""
    for check in ordering_checks(values):
        if not check.passed:
            return HardwareError(check.key, check.rule, check.detail)
    return None
