"""the cross-key physical rules (docs/hardware.md), checked on a parsed hardware file before anything is generated.

Each rule is a :class:`Check` with the key it blames, the rule, the measured value and its limit; the report is
written into the manifest and the generated headers, and :meth:`ValidationReport.raise_for_failures` refuses a
file that breaks one (with a :class:`~seca.hardware.HardwareError` naming the key and the rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from seca.derivation import exports, reduction, time_scales
from seca.derivation import symbols as s
from seca.hardware import Hardware, HardwareError

#: A1 / A2: the fast time scale must be at least this factor faster than the slow one (a decade).
TIME_SCALE_MARGIN = 0.1
#: The Q-filter time constant must span at least this many samples for its discretization to keep its band.
Q_FILTER_SAMPLES = 5.0


@dataclass(frozen=True)
class Check:
    """One rule evaluated on the hardware: ``passed`` when ``value`` satisfies ``rule`` against ``limit``."""

    name: str
    key: str
    rule: str
    value: float
    limit: float
    passed: bool
    detail: str


@dataclass(frozen=True)
class ValidationReport:
    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        return all(check.passed for check in self.checks)

    def raise_for_failures(self) -> None:
        for check in self.checks:
            if not check.passed:
                raise HardwareError(check.key, check.rule, check.detail)

    def as_dict(self) -> list[dict[str, object]]:
        return [
            {"name": c.name, "key": c.key, "rule": c.rule, "value": c.value, "limit": c.limit, "passed": c.passed}
            for c in self.checks
        ]


def numeric(expression: sp.Expr, hardware: Hardware) -> float:
    """Evaluate an expression of hardware symbols and derived constants on the hardware (53 bits, from 30 digits)."""
    return float(exports.evaluate(expression, hardware.values))


def _ordering(hardware: Hardware) -> list[Check]:
    v = hardware.values
    checks = []
    range_ok = v["mu_min"] < v["mu_max"]
    checks.append(Check("mu bounds", "clutch.mu_min", "mu_min < mu_max", v["mu_min"], v["mu_max"], range_ok,
                        f"the admissible range is empty: mu_min = {v['mu_min']} >= mu_max = {v['mu_max']}"))
    order_ok = v["mu_min"] < v["mu_0"] < v["mu_max"]
    checks.append(Check("mu range", "clutch.mu_0", "mu_min < mu_0 < mu_max", v["mu_0"], v["mu_max"], order_ok,
                        f"need mu_min < mu_0 < mu_max, got {v['mu_min']} < {v['mu_0']} < {v['mu_max']}"))
    alpha_ok = v["alpha"] < math.pi / 2
    checks.append(Check("wedge angle", "plate.alpha", "0 < alpha < 90 deg", v["alpha"], math.pi / 2, alpha_ok,
                        f"the inclined surface angle must be below 90 deg, got {math.degrees(v['alpha']):.6g} deg"))
    static_ok = v["T_static_m"] >= v["T_coulomb_m"]
    checks.append(Check("static friction", "motor.T_static", "T_static >= T_coulomb", v["T_static_m"],
                        v["T_coulomb_m"], static_ok,
                        f"static (breakaway) friction {v['T_static_m']} N m is below the Coulomb level "
                        f"{v['T_coulomb_m']} N m"))
    return checks


def _no_self_locking(hardware: Hardware) -> Check:
    """xi(mu) > 0 on [mu_min, mu_max]: xi is affine in mu (checked), so its minimum is at an end point."""
    xi = reduction.xi(s.mu)
    if sp.diff(xi, s.mu, 2) != 0:
        raise AssertionError("xi(mu) is not affine in mu; the end-point argument does not apply")
    ends = [numeric(xi.subs(s.mu, bound), hardware) for bound in (s.mu_min, s.mu_max)]
    smallest = min(ends)
    beta = numeric(s.beta, hardware)
    mu_lock = beta / hardware["R_c"]
    return Check("no self-locking", "clutch.mu_max", "xi(mu) = 2 r_p tan(alpha) - mu R_c > 0 on [mu_min, mu_max]",
                 smallest, 0.0, smallest > 0.0,
                 f"the wedge self-locks: xi(mu_max) = {smallest:.6g} m/rad <= 0; the clutch sticks for "
                 f"mu >= 2 r_p tan(alpha) / R_c = {mu_lock:.6g} (reduce mu_max, or increase r_p or alpha)")


def _time_scales(hardware: Hardware) -> list[Check]:
    electrical = numeric(time_scales.electrical_pole_rate(), hardware)
    mechanical = numeric(time_scales.mechanical_pole_rate(), hardware)
    plate = numeric(time_scales.plate_mode_rate(), hardware)
    slow = max(mechanical, 1.0 / hardware["tau_q"])
    a1 = mechanical / electrical
    a2 = slow / plate
    return [
        Check("A1 time-scale separation", "motor.L_m",
              f"(q / J_bar) / (R_m / L_m) <= {TIME_SCALE_MARGIN}", a1, TIME_SCALE_MARGIN, a1 <= TIME_SCALE_MARGIN,
              f"A1 fails: the electrical pole R_m/L_m = {electrical:.6g} 1/s is only {1 / a1:.3g} times the "
              f"mechanical pole q/J_bar = {mechanical:.6g} 1/s (need >= {1 / TIME_SCALE_MARGIN:g})"),
        Check("A2 time-scale separation", "plate.J_a",
              f"max(q / J_bar, 1 / tau_q) / sqrt(k_a / J_a) <= {TIME_SCALE_MARGIN}", a2, TIME_SCALE_MARGIN,
              a2 <= TIME_SCALE_MARGIN,
              f"A2 fails: the plate mode sqrt(k_a/J_a) = {plate:.6g} rad/s is only {1 / a2:.3g} times the slow "
              f"motion {slow:.6g} rad/s (need >= {1 / TIME_SCALE_MARGIN:g})"),
    ]


def _sampling(hardware: Hardware) -> Check:
    samples = hardware["tau_q"] / hardware["T_s"]
    return Check("Q-filter sampling", "controller.tau_q", f"tau_q / T_s >= {Q_FILTER_SAMPLES:g}", samples,
                 Q_FILTER_SAMPLES, samples >= Q_FILTER_SAMPLES,
                 f"the Q filter (47) spans only {samples:.3g} samples (tau_q / T_s); need >= {Q_FILTER_SAMPLES:g}")


#: the z-loop pole K / J_bar times T_s: below this the sampled loop is monotone (a fifth of the Euler limit 2)
Z_LOOP_SAMPLING = 0.4


def _controller_sampling(hardware: Hardware) -> list[Check]:
    pole = numeric(sp.Symbol("K_z", real=True) / reduction.reduced_model().J_bar, hardware)
    per_sample = pole * hardware["T_s"]
    filter_samples = hardware["tau_omega"] / hardware["T_s"]
    return [
        Check("z-loop sampling", "controller.K", f"K T_s / J_bar <= {Z_LOOP_SAMPLING:g}", per_sample,
              Z_LOOP_SAMPLING, per_sample <= Z_LOOP_SAMPLING,
              f"the z-loop pole K / J_bar = {pole:.6g} 1/s is {per_sample:.3g} per sample T_s; "
              f"need <= {Z_LOOP_SAMPLING:g} (lower K or lambda, or sample faster)"),
        Check("speed filter sampling", "controller.tau_omega", "tau_omega / T_s >= 1", filter_samples, 1.0,
              filter_samples >= 1.0,
              f"the pseudo-differentiator's time constant spans {filter_samples:.3g} samples; need >= 1"),
    ]


def validate(hardware: Hardware) -> ValidationReport:
    """Evaluate every cross-key rule (docs/hardware.md) that does not need the controller gains."""
    checks = _ordering(hardware)
    if all(c.passed for c in checks if c.key == "plate.alpha"):  # the wedge rules need a meaningful angle
        checks.append(_no_self_locking(hardware))
    checks.extend(_time_scales(hardware))
    checks.append(_sampling(hardware))
    checks.extend(_controller_sampling(hardware))
    return ValidationReport(tuple(checks))
