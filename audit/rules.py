"""The cross-key rules of the hardware file (docs/hardware.md), checked before anything is generated.

Each rule is a :class:`Check` with the key it blames, the rule, the measured value and its limit in the unit the
rule is stated in; the report is written into the manifest and the generated headers, and
:meth:`ValidationReport.raise_for_failures` refuses a file that breaks one (with a
:class:`~seca.errors.HardwareError` naming the key and the rule). Physical rules (the mu ordering, no
self-locking (15b), A1/A2, the sampling rules) and the representability of every parameter in the target
precision always refuse; the plausibility rules (ranges, k_t = k_m, the width of the mu range, some friction, a
given gain near its default) are warnings under ``--allow-implausible``. ``validate``, ``generate`` and
``audit`` all decide with :func:`validate`.
"""

from __future__ import annotations

import math
from functools import cache

import mpmath
import numpy as np
import sympy as sp

from seca.derivation import evaluation, exports, reduction, time_scales
from seca.derivation import symbols as s
from seca.derivation.defaults import default_values, distance_from_reference
from seca.errors import HardwareError
from seca.hardware.checks import Check, ValidationReport
from seca.hardware.fields import ALLOW_IMPLAUSIBLE, FIELDS, GAIN_FIELDS, PLAUSIBLE
from seca.hardware.file import Hardware
from seca.hardware.ordering import ordering_checks
from seca.hardware.plausible import in_range_unit, plausibility_error

#: A1 / A2: the fast time scale must be at least this factor faster than the slow one (a decade).
TIME_SCALE_MARGIN = 0.1
#: The Q-filter time constant must span at least this many samples for its discretization to keep its band.
Q_FILTER_SAMPLES = 5.0


def _ratio(numerator: float, denominator: float) -> float:
    """numerator / denominator without an exception: +-inf for a zero denominator, nan for 0/0."""
    try:
        return numerator / denominator
    except ZeroDivisionError:
        return math.copysign(math.inf, numerator) if numerator else math.nan


@cache
def _compiled(expression: sp.Expr) -> tuple[tuple[str, ...], object]:
    """An expression in hardware symbols only, as an mpmath function of the fields it uses (built once)."""
    full = evaluation.in_hardware_symbols(expression)
    arguments = tuple(sorted(full.free_symbols, key=str))
    return tuple(map(str, arguments)), sp.lambdify(arguments, full, "mpmath")


def numeric(expression: sp.Expr, hardware: Hardware) -> float:
    """Evaluate an expression of hardware symbols and derived constants on the hardware (53 bits, from 30 digits).

    Never raises: a division by zero, a complex or otherwise non-real result is nan (and fails its rule).
    """
    names, function = _compiled(expression)
    with mpmath.workdps(30):
        try:
            result = function(*(mpmath.mpf(hardware.values[name]) for name in names))  # type: ignore[operator]
        except (ZeroDivisionError, ValueError, OverflowError):
            return math.nan
    return float(result) if isinstance(result, mpmath.mpf | int | float) else math.nan


@cache
def _model_expressions() -> dict[str, sp.Expr]:
    """The symbolic quantities the rules evaluate (derived once per process)."""
    xi = reduction.xi(s.mu)
    if sp.diff(xi, s.mu, 2) != 0:
        raise AssertionError("xi(mu) is not affine in mu; the end-point argument does not apply")
    return {"xi(mu_min)": xi.subs(s.mu, s.mu_min), "xi(mu_max)": xi.subs(s.mu, s.mu_max),
            "electrical": time_scales.electrical_pole_rate(), "mechanical": time_scales.mechanical_pole_rate(),
            "plate": time_scales.plate_mode_rate(), "J_bar": reduction.reduced_model().J_bar}


def _no_self_locking(hardware: Hardware) -> Check:
    """xi(mu) > 0 on [mu_min, mu_max] (15b): xi is affine in mu (checked), so its minimum is at an end point."""
    model = _model_expressions()
    ends = [numeric(model[end], hardware) for end in ("xi(mu_min)", "xi(mu_max)")]
    smallest = min(ends)
    beta = numeric(s.beta, hardware)
    mu_lock = beta / hardware["R_c"]
    return Check("no self-locking", "clutch.mu_max", "xi(mu) = 2 r_p tan(alpha) - mu R_c > 0 on [mu_min, mu_max]",
                 smallest, 0.0, smallest > 0.0,
                 f"the wedge self-locks: xi(mu_max) = {smallest:.6g} m/rad <= 0; the clutch sticks for "
                 f"mu >= 2 r_p tan(alpha) / R_c = {mu_lock:.6g} (reduce mu_max, or increase r_p or alpha)", "m/rad")


def _time_scales(hardware: Hardware) -> list[Check]:
    electrical, mechanical, plate = (numeric(_model_expressions()[name], hardware)
                                     for name in ("electrical", "mechanical", "plate"))
    slow = max(mechanical, 1.0 / hardware["tau_q"])
    a1 = _ratio(mechanical, electrical)
    a2 = _ratio(slow, plate)
    return [
        Check("A1 time-scale separation", "motor.L_m",
              f"(q / J_bar) / (R_m / L_m) <= {TIME_SCALE_MARGIN}", a1, TIME_SCALE_MARGIN, a1 <= TIME_SCALE_MARGIN,
              f"A1 fails: the electrical pole R_m/L_m = {electrical:.6g} 1/s is only {_ratio(1.0, a1):.3g} times the "
              f"mechanical pole q/J_bar = {mechanical:.6g} 1/s (need >= {1 / TIME_SCALE_MARGIN:g})", "1"),
        Check("A2 time-scale separation", "plate.J_a",
              f"max(q / J_bar, 1 / tau_q) / sqrt(k_a / J_a) <= {TIME_SCALE_MARGIN}", a2, TIME_SCALE_MARGIN,
              a2 <= TIME_SCALE_MARGIN,
              f"A2 fails: the plate mode sqrt(k_a/J_a) = {plate:.6g} rad/s is only {_ratio(1.0, a2):.3g} times the "
              f"slow motion {slow:.6g} rad/s (need >= {1 / TIME_SCALE_MARGIN:g})", "1"),
    ]


def _sampling(hardware: Hardware) -> Check:
    samples = _ratio(hardware["tau_q"], hardware["T_s"])
    return Check("Q-filter sampling", "controller.tau_q", f"tau_q / T_s >= {Q_FILTER_SAMPLES:g}", samples,
                 Q_FILTER_SAMPLES, samples >= Q_FILTER_SAMPLES,
                 f"the Q filter (47) spans only {samples:.3g} samples (tau_q / T_s); need >= {Q_FILTER_SAMPLES:g}",
                 "samples")


#: the z-loop pole K / J_bar times T_s: below this the sampled loop is monotone (a fifth of the Euler limit 2)
Z_LOOP_SAMPLING = 0.4


def _controller_sampling(hardware: Hardware) -> list[Check]:
    pole = numeric(sp.Symbol("K_z", real=True) / _model_expressions()["J_bar"], hardware)
    per_sample = pole * hardware["T_s"]
    filter_samples = _ratio(hardware["tau_omega"], hardware["T_s"])
    return [
        Check("z-loop sampling", "controller.K", f"K T_s / J_bar <= {Z_LOOP_SAMPLING:g}", per_sample,
              Z_LOOP_SAMPLING, per_sample <= Z_LOOP_SAMPLING,
              f"the z-loop pole K / J_bar = {pole:.6g} 1/s is {per_sample:.3g} per sample T_s; "
              f"need <= {Z_LOOP_SAMPLING:g} (lower K or lambda, or sample faster)", "1"),
        Check("speed filter sampling", "controller.tau_omega", "tau_omega / T_s >= 1", filter_samples, 1.0,
              filter_samples >= 1.0,
              f"the pseudo-differentiator's time constant spans {filter_samples:.3g} samples; need >= 1",
              "samples"),
    ]


#: |k_t / k_m - 1| above this is implausible: in SI units k_t = k_m for a DC motor (power balance e i = T omega);
#: datasheet values differ by rounding and by the few per cent of manufacturing spread.
KT_KM_TOLERANCE = 0.05
#: The admissible friction range must be at least this wide: the projection (28) and the regressor of mu need room.
MU_RANGE_WIDTH = 0.01
#: Every parameter of the generated code keeps this many decades from the overflow limit and from the smallest
#: normal number of its precision: the generated arithmetic multiplies and divides parameters with headroom.
REPRESENTABLE_DECADES = 3.0
FRICTION_FIELDS = ("T_coulomb_m", "T_static_m", "b_viscous_m", "T_coulomb_a", "b_viscous_a")


def _ranges(hardware: Hardware) -> list[Check]:
    """The plausible range of every key (seca.hardware.file.PLAUSIBLE), in the unit the range is stated in."""
    checks = []
    for spec in FIELDS:
        plausible = PLAUSIBLE[spec.qualified_key]
        error = plausibility_error(spec, hardware[spec.field])
        value = in_range_unit(spec, hardware[spec.field])
        limit = plausible.low if value < plausible.low else plausible.high
        unit = "" if plausible.unit == "1" else f" {plausible.unit}"
        checks.append(Check(spec.qualified_key, spec.qualified_key,
                            f"{plausible.low:g}{unit} <= {spec.key} <= {plausible.high:g}{unit}", value, limit,
                            error is None,
                            str(error).removeprefix(f"{spec.qualified_key}: ").rsplit(" (rule: ", 1)[0],
                            plausible.unit, "implausible"))
    return checks


#: A given gain more than this factor from the default its hardware implies is implausible (a unit slip).
GAIN_DECADES = 3.0


def _gain_ranges(hardware: Hardware) -> list[Check]:
    """Each gain given in [controller] lies within GAIN_DECADES decades of its hardware-derived default."""

    given = {spec.field: hardware[spec.field] for spec in GAIN_FIELDS if spec.field not in hardware.defaulted}
    checks = []
    for spec in GAIN_FIELDS:
        value = given.get(spec.field)
        if value is None or value == 0.0:  # a default, or a DOB term switched off
            continue
        try:
            default = default_values(hardware.values, {k: v for k, v in given.items() if k != spec.field})
        except HardwareError:  # no finite default on this hardware to compare with
            continue
        decades = abs(math.log10(value) - math.log10(default[spec.field]))
        checks.append(Check(f"controller.{spec.key}", f"controller.{spec.key}",
                            f"within 10^{GAIN_DECADES:g} of the default", decades, GAIN_DECADES,
                            decades <= GAIN_DECADES,
                            f"{value:.6g} {spec.unit} is {decades:.3g} decades from the default "
                            f"{default[spec.field]:.6g} {spec.unit} this hardware implies (a unit slip?); pass "
                            "--allow-implausible to accept it with a warning", "decades", "implausible"))
    return checks


def _cross_key_plausibility(hardware: Hardware) -> list[Check]:
    v = hardware.values
    torque_ratio = _ratio(v["k_t"], v["k_m"])
    mismatch = abs(torque_ratio - 1.0)
    width = v["mu_max"] - v["mu_min"]
    friction_terms = sum(1 for field in FRICTION_FIELDS if v[field] > 0.0)
    return [
        Check("k_t = k_m (SI)", "motor.k_t", f"|k_t / k_m - 1| <= {KT_KM_TOLERANCE:g}", mismatch, KT_KM_TOLERANCE,
              mismatch <= KT_KM_TOLERANCE,
              f"k_t / k_m = {torque_ratio:.6g}, but in SI units the torque constant (N m/A) equals the back-EMF "
              f"constant (V s/rad) of a DC motor within {100 * KT_KM_TOLERANCE:g} %; check the units of both",
              "1", "implausible"),
        Check("mu range width", "clutch.mu_max", f"mu_max - mu_min >= {MU_RANGE_WIDTH:g}", width, MU_RANGE_WIDTH,
              width >= MU_RANGE_WIDTH,
              f"the admissible friction range [mu_min, mu_max] is only {width:.3g} wide; a lining's mu varies "
              f"by more than {MU_RANGE_WIDTH:g} with temperature and wear", "1", "implausible"),
        Check("some friction", "motor.T_coulomb", "at least one friction term > 0", friction_terms, 1.0,
              friction_terms >= 1,
              "every friction term of the motor and the plate is zero; a real worm and plate have friction "
              "(left out by mistake?)", "terms", "implausible"),
    ]


def _key_names() -> dict[str, str]:
    """Parameter field -> the hardware-file key that sets it."""
    return {spec.field: spec.qualified_key for spec in (*FIELDS, *GAIN_FIELDS)}


def _drivers(expression: sp.Expr, values: dict[str, float]) -> list[str]:
    """The fields an expression depends on, the one furthest (in decades) from the reference hardware first."""
    fields = {str(sym) for sym in evaluation.in_hardware_symbols(expression).free_symbols} & set(values)
    return sorted(fields, key=lambda f: (-distance_from_reference(f, values[f]), f))


@cache
def _derived_functions() -> tuple[tuple[exports.DerivedConstant, tuple[str, ...], object], ...]:
    """Each derived constant as an mpmath function of the fields and the constants before it (built once)."""
    rows = []
    for constant in exports.derived_constants():
        arguments = tuple(sorted(constant.expression.free_symbols, key=str))
        function = sp.lambdify(arguments, constant.expression, "mpmath")
        rows.append((constant, tuple(map(str, arguments)), function))
    return tuple(rows)


def _derived_values(hardware: Hardware) -> dict[str, tuple[float, exports.DerivedConstant]]:
    """Every derived constant at 30 digits, in dependency order; nan where it is not a finite real."""
    known: dict[str, mpmath.mpf] = {name: mpmath.mpf(value) for name, value in hardware.values.items()}
    values = {}
    with mpmath.workdps(30):
        for constant, arguments, function in _derived_functions():
            try:
                result = function(*(known[name] for name in arguments))
            except (ZeroDivisionError, ValueError, OverflowError):
                result = mpmath.nan
            number = float(result) if isinstance(result, mpmath.mpf | int | float) else math.nan
            known[constant.name] = result if isinstance(result, mpmath.mpf) else mpmath.mpf(number)
            values[constant.name] = (number, constant)
    return values


def _headroom(value: float, precision: str) -> float:
    """Decades between |value| and the nearer end of the normal range of ``precision`` (inf for 0)."""
    if value == 0.0:
        return math.inf
    if not math.isfinite(value):
        return -math.inf
    info = np.finfo(np.float64 if precision == "double" else np.float32)
    return min(math.log10(abs(value) / float(info.tiny)), math.log10(float(info.max) / abs(value)))


def _representable(hardware: Hardware, precision: str) -> Check:
    """Every hardware value, gain and derived constant of ``seca_params_t`` is finite and fits ``precision``."""
    keys = _key_names()
    derived = _derived_values(hardware)
    rows = [(field, value, None) for field, value in hardware.values.items()]
    rows += [(name, value, constant) for name, (value, constant) in derived.items()]
    field, value, constant = min(rows, key=lambda row: _headroom(row[1], precision))
    headroom = _headroom(value, precision)
    rule = f"every parameter finite, >= 10^{REPRESENTABLE_DECADES:g} from the {precision} overflow and normal limits"
    if constant is None:
        key, what, cause = keys.get(field, field), f"{field} = {value:.6g}", ""
    else:
        drivers = _drivers(constant.expression, hardware.values)
        key = keys.get(drivers[0], drivers[0]) if drivers else "-"
        what = (f"the derived constant {field} = {value:.6g} {constant.unit} ({constant.description}, "
                f"{constant.equations})")
        cause = "; it is driven by " + ", ".join(f"{keys.get(d, d)} = {hardware[d]:.6g}" for d in drivers[:3])
    return Check(f"representable in {precision}", key, rule, headroom, REPRESENTABLE_DECADES,
                 headroom >= REPRESENTABLE_DECADES,
                 f"{what} is not a finite {precision} at least 10^{REPRESENTABLE_DECADES:g} inside the overflow "
                 f"and smallest-normal limits{cause}", "decades")


def validate(hardware: Hardware, precision: str = "double", allow_implausible: bool | None = None
             ) -> ValidationReport:
    """Evaluate every cross-key rule, the plausibility ranges and the representability of the parameters.

    One rule set for ``validate``, ``generate`` and ``audit``: a file this accepts is one that generates.
    ``allow_implausible`` (default: :data:`seca.hardware.file.ALLOW_IMPLAUSIBLE`) makes plausibility a warning.
    """
    allowed = ALLOW_IMPLAUSIBLE.get() if allow_implausible is None else allow_implausible
    checks = ordering_checks(hardware.values)
    checks.extend(_ranges(hardware))
    checks.extend(_gain_ranges(hardware))
    checks.extend(_cross_key_plausibility(hardware))
    checks.append(_representable(hardware, precision))
    if all(c.passed for c in checks if c.key == "plate.alpha" and c.severity == "error"):
        checks.append(_no_self_locking(hardware))  # the wedge rules need a meaningful angle
    checks.extend(_time_scales(hardware))
    checks.append(_sampling(hardware))
    checks.extend(_controller_sampling(hardware))
    return ValidationReport(tuple(checks), allowed)
