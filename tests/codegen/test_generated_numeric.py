"""Generated C (double, float) and NumPy against the registered SymPy relations evaluated at 50 digits.

Points are drawn across the admissible mu range and the stroke for three hardware files. Two bounds are
asserted per point (see tests/support.py): the first-order forward-error bound, and the tighter "few ulp"
bound (1 + kappa) eps, kappa the relation's condition number at that point.
"""

from __future__ import annotations

from collections.abc import Callable

import mpmath
import numpy as np
import pytest

import support
from seca.codegen.cse import common_subexpressions
from seca.derivation import exports

FUNCTIONS = {f.name: f for f in exports.static_functions()}
POINTS = 150


def sampler(params: object, rng: np.random.Generator) -> dict[str, Callable[[], float]]:
    """Draws for each argument name: uniform over the admissible interval, log-uniform for signed ones."""
    p = params

    def signed_log(low_exponent: float, high: float) -> float:
        return float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(low_exponent, np.log10(high)))

    full_force = float(p.k_p * p.beta * p.gap * 3)  # three free strokes' worth of plate compression
    return {
        "mu": lambda: float(rng.uniform(p.mu_min, p.mu_max)),
        "mu_hat": lambda: float(rng.uniform(p.mu_min, p.mu_max)),
        "theta_m": lambda: signed_log(-4, 2 * p.theta_m_contact),
        "r_hat": lambda: float(rng.uniform(p.r_min, p.r_max)),
        "r_hat_rate": lambda: signed_log(-6, 1.0),
        "F_nd": lambda: float(rng.uniform(0.0, full_force)),
    }


def draw_points(function: exports.ExportedFunction, params: object, precision: str) -> list[tuple[float, ...]]:
    """POINTS argument tuples; the first two put every bounded argument on its lower, then its upper bound."""
    rng = np.random.default_rng(20261213)
    draws = sampler(params, rng)
    points = []
    for index in range(POINTS):
        point = []
        for argument in function.arguments:
            value = draws[argument.name]()
            bound = {0: argument.lower, 1: argument.upper}.get(index)
            if bound is not None and argument.lower is not None and argument.upper is not None:
                value = float(getattr(params, str(bound)))
            point.append(value)
        if precision == "float":  # the code receives float32 values; the reference gets the same values
            point = [float(np.float32(v)) for v in point]
        points.append(tuple(point))
    return points


def relative_error(value: float, reference: mpmath.mpf) -> float:
    return float(abs((mpmath.mpf(value) - reference) / reference))


def check_against_reference(evaluate: Callable[..., float], function: exports.ExportedFunction,
                            hardware: str, precision: str, params: object) -> float:
    reference_of = support.HighPrecisionReference(function, hardware)
    operations = common_subexpressions(function.expression).operations
    worst_ulps = 0.0
    for point in draw_points(function, params, precision):
        reference = reference_of(*point)
        value = evaluate(*point)
        error = relative_error(value, reference.value)
        bound = support.first_order_bound(reference, operations, precision)
        tight = support.few_ulp_bound(reference, precision)
        assert error <= bound, f"{function.name}{point}: error {error:.3g} > first-order bound {bound:.3g}"
        assert error <= tight, f"{function.name}{point}: error {error:.3g} > (1 + kappa) eps = {tight:.3g}"
        worst_ulps = max(worst_ulps, error / (2 * support.UNIT_ROUNDOFF[precision]))
    return worst_ulps


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
@pytest.mark.parametrize("precision", ["double", "float"])
def test_generated_c_matches_sympy(generated, hardware: str, precision: str) -> None:
    folder = generated(hardware, precision)
    library = support.CLibrary(support.compile_shared(folder / "c"), precision)
    params = support.load_module(folder / "numpy" / "seca_controller.py").DEFAULT_PARAMS
    for name, function in FUNCTIONS.items():
        worst = check_against_reference(lambda *a, n=name: library.call(n, *a), function, hardware, precision,
                                        params)
        print(f"{hardware} {precision} seca_{name}: worst {worst:.2f} ulp")


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_generated_numpy_matches_sympy(generated, hardware: str) -> None:
    module = support.load_module(generated(hardware, "double") / "numpy" / "seca_controller.py")
    for name, function in FUNCTIONS.items():
        worst = check_against_reference(lambda *a, n=name: float(getattr(module, n)(*a)), function, hardware,
                                        "double", module.DEFAULT_PARAMS)
        print(f"{hardware} numpy {name}: worst {worst:.2f} ulp")


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_numpy_broadcasts_like_pointwise_calls(generated, hardware: str) -> None:
    """A vectorized call equals the scalar calls element by element, bit for bit."""
    module = support.load_module(generated(hardware, "double") / "numpy" / "seca_controller.py")
    for name, function in FUNCTIONS.items():
        points = np.array(draw_points(function, module.DEFAULT_PARAMS, "double"))
        vectorized = getattr(module, name)(*points.T)
        scalar = np.array([getattr(module, name)(*row) for row in points])
        assert vectorized.shape == (POINTS,)
        np.testing.assert_array_equal(vectorized, scalar)


def test_derived_fields_are_correctly_rounded(generated) -> None:
    """Every derived constant in seca_params_default is its 50-digit value rounded to the nearest double."""
    from seca.codegen.context import derived_constant_values
    from seca.derivation.defaults import load_hardware

    for hardware in support.VALID_HARDWARE:
        params = support.load_module(generated(hardware) / "numpy" / "seca_controller.py").DEFAULT_PARAMS
        exact = derived_constant_values(load_hardware(support.hardware_path(hardware)))
        for name, value in exact.items():
            stored = getattr(params, name)
            assert abs(mpmath.mpf(stored) - value) <= abs(value) * 2.0**-53, name
