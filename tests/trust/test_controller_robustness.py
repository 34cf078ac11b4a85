"""The generated controller at its trust boundary (issue 10, "Generated controller"): recovery from implausible
samples, refusal of bad modes and arguments, and the r(mu) / mu(r) round trip at both ends of the admissible
range on any valid hardware file.

Each reproducer of the issue is a test here, in C (double and float) and NumPy; C = NumPy step by step through a
re-acquisition. The expected re-acquisition state is written out below from docs/controller.md (every filter at
its fixed point on the track), not taken from the derivation that generates it.
"""

from __future__ import annotations

import ctypes
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

import support
from seca.audit.rules import validate
from seca.codegen.context import CONSTANT_DIGITS, parameter_values
from seca.derivation import evaluation, exports
from seca.derivation.defaults import parse_hardware
from seca.errors import HardwareError
from seca.simulation.backends import VARIANT_CODES

HARDWARE = "seca_reference.toml"
OK, HOLDING, OPEN, REACQUIRED = 0, 1, 2, 3
#: every field the NumPy and C controllers hold, compared step by step
COMPARED = ("theta_prev", "omega_hat", "r_hat", "mu_hat", "phi1_hat", "phi2_hat", "phi0_hat", "d_hat", "omega_f",
            "g_f", "theta_c_f", "s_omega_f", "u_prev", "u_prev2", "u_path", "theta_c_path", "v_prev",
            "s_omega_path", "z", "theta_track", "v_track", "fault_count", "track_count", "status",
            "reacquired_count")


@pytest.fixture(scope="module")
def numpy_module(generated):
    return support.load_module(generated(HARDWARE) / "numpy" / "seca_controller.py")


class CWithStatus(support.CController):
    """The strict-flag C controller with the status and checked-mode entry points of the header."""

    def __init__(self, folder: Path, precision: str, variant: str = "asmc_dob") -> None:
        super().__init__(folder, precision, variant)
        self.lib.seca_ctrl_status.restype = ctypes.c_int
        self.lib.seca_ctrl_status.argtypes = [ctypes.c_void_p]
        self.lib.seca_ctrl_set_mode_checked.restype = ctypes.c_int
        self.lib.seca_ctrl_set_mode_checked.argtypes = [ctypes.c_void_p, ctypes.c_int]

    @property
    def status(self) -> int:
        return int(self.lib.seca_ctrl_status(ctypes.byref(self.state)))

    def set_mode_checked(self, mode: int) -> int:
        return int(self.lib.seca_ctrl_set_mode_checked(ctypes.byref(self.state), mode))


def controller_factory(folder: Path, precision: str):
    """make(variant="asmc_dob") -> a fresh C controller; the library is built once."""
    first = CWithStatus(folder, precision)

    def make(variant: str = "asmc_dob") -> CWithStatus:
        controller = CWithStatus.__new__(CWithStatus)
        controller.__dict__.update(first.__dict__)
        controller.state = type(first.state)()
        controller.lib.seca_ctrl_init_variant(ctypes.byref(controller.state), ctypes.addressof(controller.params),
                                              VARIANT_CODES[variant])
        return controller

    make.precision = precision
    return make


@pytest.fixture(scope="module", params=["double", "float"])
def c_controller(request, generated):
    """A factory of C controllers of one precision."""
    return controller_factory(generated(HARDWARE, request.param), request.param)


@pytest.fixture(scope="module")
def c_double(generated):
    return controller_factory(generated(HARDWARE, "double"), "double")


def samples_of_implausible_first_sample(params: object, count: int) -> list[tuple[float, ...]]:
    """theta_m = 1e10 once, then a plausible slow ramp in contact with its reference (the issue's reproducer)."""
    start = 1.5 * params.theta_m_contact
    speed = 0.05 * params.jump_max / params.T_s  # 5 % of the consistency window per sample
    rows = [(1e10, start, 0.0, 0.0)]
    rows += [(start + speed * params.T_s * k, start + speed * params.T_s * k, speed, 0.0) for k in range(count)]
    return rows


def samples_of_long_fault(params: object, good: int, fault: int, after: int) -> list[tuple[float, ...]]:
    """Tracking at rest, a long sensor fault (NaN), then the angle reappears moved by twice what the jump rule
    allows after the fault (2 (fault + 1) jump_max) and stays there."""
    start = 1.2 * params.theta_m_contact
    moved = start + 2 * (fault + 1) * params.jump_max
    return ([(start, start, 0.0, 0.0)] * good + [(math.nan, start, 0.0, 0.0)] * fault
            + [(moved, moved, 0.0, 0.0)] * after)


def expected_status(params: object, reacquire_at: int, first_rejected: int, count: int) -> list[int]:
    """OK until the first rejected sample, HOLDING for fault_hold_samples, OPEN, REACQUIRED, then OK."""
    hold = int(params.fault_hold_samples)
    statuses = []
    for index in range(count):
        if index < first_rejected or index > reacquire_at:
            statuses.append(OK)
        elif index == reacquire_at:
            statuses.append(REACQUIRED)
        else:
            statuses.append(HOLDING if index - first_rejected < hold else OPEN)
    return statuses


# --- 1. recovery ------------------------------------------------------------------------------------------------

def test_reacquire_samples_is_derived_from_the_speed_filter(numpy_module) -> None:
    """N = 1 + ceil(3 tau_omega / T_s), as the header states: 7 on the reference hardware (tau_omega = 2 T_s)."""
    params = numpy_module.DEFAULT_PARAMS
    assert params.reacquire_samples == 1 + math.ceil(3 * params.tau_omega / params.T_s - 1e-9) == 7
    header = (Path(numpy_module.__file__).parents[1] / "c" / "seca_controller.h").read_text()
    assert "N = 1 + ceil(3 tau_omega / T_s)" in header


def test_numpy_recovers_from_an_implausible_first_sample(numpy_module) -> None:
    params = numpy_module.DEFAULT_PARAMS
    n = int(params.reacquire_samples)
    rows = samples_of_implausible_first_sample(params, 40)
    ctrl = numpy_module.Controller()
    statuses, outputs = [], []
    for row in rows:
        outputs.append(float(ctrl.step(*row)))
        statuses.append(int(ctrl.status))
    assert statuses == expected_status(params, n, 1, len(rows))
    assert ctrl.state.reacquired_count == 1 and ctrl.state.fault_count == 0
    assert float(ctrl.state.theta_prev) == rows[-1][0]  # the controller follows the real angle again
    assert all(math.isfinite(u) and abs(u) <= params.V_max for u in outputs)


def test_numpy_recovers_after_a_long_fault_and_a_large_move(numpy_module) -> None:
    params = numpy_module.DEFAULT_PARAMS
    n = int(params.reacquire_samples)
    rows = samples_of_long_fault(params, 100, 200, 40)
    ctrl = numpy_module.Controller()
    ctrl.set_mode(2)
    kept = {}
    statuses = []
    for index, row in enumerate(rows):
        if index == 100 + 200 + n - 1:
            kept = {name: float(getattr(ctrl.state, name)) for name in ("r_hat", "phi1_hat", "phi2_hat", "phi0_hat")}
        ctrl.step(*row)
        statuses.append(int(ctrl.status))
    # the NaNs are rejected (HOLDING then OPEN), the moved samples are jumps: the track completes after n of them
    reacquire_at = 100 + 200 + n - 1
    assert statuses == expected_status(params, reacquire_at, 100, len(rows))
    assert float(ctrl.state.theta_prev) == rows[-1][0]
    # the adapted estimates are kept through the re-acquisition (they move only by the adaptation of later steps)
    for name, value in kept.items():
        assert abs(float(getattr(ctrl.state, name)) - value) <= 1e-3 * abs(value) + 1e-12, name


def reset_by_hand(params: object, st: object, variant_dob: bool) -> dict[str, float]:
    """The documented re-acquisition state (docs/controller.md), written out: every filter at the value it
    settles to for a standing input equal to the track's last sample (angle theta_track, speed v_track, the
    held voltage u_prev); d_hat the DOB output there, with no acceleration term."""
    theta, v, u_held = float(st.theta_track), float(st.v_track), float(st.u_prev)
    theta_c = max(0.0, theta - params.theta_m_contact)
    sign = v / max(abs(v), params.omega_eps)
    nominal = (float(st.phi1_hat) * sign + float(st.phi2_hat) * v + float(st.phi0_hat)
               + float(st.r_hat) * theta_c) / params.p_gain - u_held
    d_hat = min(max(nominal, -params.V_max), params.V_max) if variant_dob else 0.0
    return {"theta_prev": theta, "v_prev": v, "omega_hat": v, "omega_f": v, "u_prev2": u_held, "u_path": u_held,
            "theta_c_path": theta_c, "theta_c_f": theta_c, "s_omega_path": sign, "s_omega_f": sign,
            "g_f": nominal, "d_hat": d_hat}


@pytest.mark.parametrize("variant", ["asmc_dob", "asmc"])
def test_reacquisition_is_the_documented_reset_then_an_ordinary_step(numpy_module, variant: str) -> None:
    """Re-acquiring on a moving track equals: set the documented fixed point by hand on a copy of the state just
    before, then run an ordinary step (no fault) on the same sample. Compared field by field, bit for bit."""
    params = numpy_module.DEFAULT_PARAMS
    n = int(params.reacquire_samples)
    speed = 0.3 * params.jump_max / params.T_s
    start = 1.4 * params.theta_m_contact
    ctrl = numpy_module.Controller(variant=variant)
    for _ in range(50):
        ctrl.step(start, start, 0.0, 0.0)
    far = start + 100 * params.jump_max
    track = [far + speed * params.T_s * k for k in range(n)]
    for theta in track[:-1]:
        ctrl.step(theta, theta, speed, 0.0)
        assert int(ctrl.status) in (HOLDING, OPEN)
    assert float(ctrl.state.v_track) == pytest.approx(speed, rel=1e-9)
    by_hand = numpy_module.Controller(variant=variant)
    for name in (*COMPARED, "started"):
        setattr(by_hand.state, name, np.copy(getattr(ctrl.state, name)))
    for name, value in reset_by_hand(params, ctrl.state, variant == "asmc_dob").items():
        setattr(by_hand.state, name, np.float64(value))
    by_hand.state.fault_count = np.int64(0)
    u = float(ctrl.step(track[-1], track[-1], speed, 0.0))
    u_by_hand = float(by_hand.step(track[-1], track[-1], speed, 0.0))
    assert int(ctrl.status) == REACQUIRED and int(by_hand.status) == OK
    assert u == u_by_hand
    for name in COMPARED[:19]:
        assert float(getattr(ctrl.state, name)) == pytest.approx(float(getattr(by_hand.state, name)),
                                                                 rel=1e-12, abs=1e-300), name


def test_an_inconsistent_or_interrupted_track_never_reacquires(numpy_module) -> None:
    """Rejected samples that jump by more than jump_max from each other, or a track cut by a NaN every
    N - 1 samples, never re-acquire: the controller stays on 0 V. (The far value is 1e4 jump_max away: the jump
    rule's window grows by jump_max per rejected sample, so within 600 samples it never admits it.)"""
    params = numpy_module.DEFAULT_PARAMS
    n = int(params.reacquire_samples)
    start = 1.2 * params.theta_m_contact
    rng = np.random.default_rng(3)
    ctrl = numpy_module.Controller()
    for _ in range(20):
        ctrl.step(start, start, 0.0, 0.0)
    for k in range(300):
        far = start + 1e4 * params.jump_max + 3 * params.jump_max * (k % 2)  # alternating: never consistent
        ctrl.step(far + rng.normal(0.0, 0.1 * params.jump_max), start, 0.0, 0.0)
        assert int(ctrl.status) in (HOLDING, OPEN)
    for k in range(300):
        theta = math.nan if k % (n - 1) == 0 else start + 1e4 * params.jump_max
        ctrl.step(theta, start, 0.0, 0.0)
        assert int(ctrl.status) in (HOLDING, OPEN) and int(ctrl.state.track_count) < n
    assert ctrl.state.reacquired_count == 0 and float(ctrl.state.theta_prev) == start


def run_both(c_ctrl: CWithStatus, py_ctrl: object, rows: list[tuple[float, ...]], precision: str) -> list[int]:
    """Step C and NumPy on the same rows; every field and the output equal (double: to 1e-12 relative; float:
    the control flow and the status equal, the values to a float rounding bound). Returns the statuses."""
    statuses = []
    tolerance = 1e-12 if precision == "double" else 2e-4
    for index, row in enumerate(rows):
        if precision == "float":
            row = tuple(float(np.float32(x)) for x in row)
        u_c = c_ctrl.step(*row)
        u_py = float(py_ctrl.step(*row))
        assert c_ctrl.status == int(py_ctrl.status), (index, row)
        statuses.append(c_ctrl.status)
        scale = py_ctrl.params.V_max
        assert abs(u_c - u_py) <= tolerance * scale, (index, u_c, u_py)
        for name in COMPARED:
            c_value, py_value = float(getattr(c_ctrl.state, name)), float(getattr(py_ctrl.state, name))
            assert c_value == pytest.approx(py_value, rel=tolerance, abs=tolerance * max(1.0, abs(py_value))), \
                (index, name, c_value, py_value)
    return statuses


def test_c_equals_numpy_through_recovery_from_an_implausible_first_sample(c_controller, numpy_module) -> None:
    params = numpy_module.DEFAULT_PARAMS
    rows = samples_of_implausible_first_sample(params, 60)
    statuses = run_both(c_controller(), numpy_module.Controller(), rows, c_controller.precision)
    assert statuses == expected_status(params, int(params.reacquire_samples), 1, len(rows))


def test_c_equals_numpy_through_recovery_after_a_long_fault(c_controller, numpy_module) -> None:
    params = numpy_module.DEFAULT_PARAMS
    rows = samples_of_long_fault(params, 100, 200, 60)
    c_ctrl, py_ctrl = c_controller(), numpy_module.Controller()
    c_ctrl.set_mode(2)
    py_ctrl.set_mode(2)
    statuses = run_both(c_ctrl, py_ctrl, rows, c_controller.precision)
    assert statuses == expected_status(params, 100 + 200 + int(params.reacquire_samples) - 1, 100, len(rows))
    assert c_ctrl.state.reacquired_count == 1


def test_numpy_batch_recovers_element_by_element(numpy_module) -> None:
    """A batch of three: one recovers from 1e10, one from a long fault, one never faults; each equals its scalar
    controller bit for bit."""
    params = numpy_module.DEFAULT_PARAMS
    sequences = [samples_of_implausible_first_sample(params, 319), samples_of_long_fault(params, 100, 200, 20),
                 samples_of_long_fault(params, 320, 0, 0)]
    batch = numpy_module.Controller(batch=3)
    scalars = [numpy_module.Controller() for _ in range(3)]
    for step in range(320):
        rows = np.array([sequence[step] for sequence in sequences])
        u = batch.step(*rows.T)
        np.testing.assert_array_equal(u, [c.step(*row) for c, row in zip(scalars, rows, strict=True)])
        np.testing.assert_array_equal(batch.status, [c.status for c in scalars])
    np.testing.assert_array_equal(batch.state.reacquired_count, [1, 1, 0])


# --- 2. mode and argument validation ----------------------------------------------------------------------------

def test_c_set_mode_refuses_values_outside_the_enum(c_controller) -> None:
    ctrl = c_controller()
    ctrl.set_mode(1)
    for bad in (7, 3, -1, 2**31 - 1):
        ctrl.set_mode(bad)
        assert ctrl.state.mode == 1, bad
    assert ctrl.state.mode_rejections == 4
    assert ctrl.set_mode_checked(9) == -1 and ctrl.state.mode == 1 and ctrl.state.mode_rejections == 5
    assert ctrl.set_mode_checked(2) == 0 and ctrl.state.mode == 2 and ctrl.state.mode_rejections == 5
    # the refused mode changes nothing in the step either: same output as a controller that never saw it
    other = c_controller()
    other.set_mode(2)
    assert ctrl.step(9.0, 9.1, 0.0, 0.0) == other.step(9.0, 9.1, 0.0, 0.0)


@pytest.mark.parametrize(("call", "error", "message"), [
    (lambda m: m.Controller().set_mode(1.5), TypeError, "mode: must be an integer"),
    (lambda m: m.Controller().set_mode(True), TypeError, "mode: must be an integer"),
    (lambda m: m.Controller().set_mode("1"), TypeError, "mode: must be an integer"),
    (lambda m: m.Controller().set_mode(np.array([1.0])), TypeError, "mode: must be an integer"),
    (lambda m: m.Controller().set_mode(3), ValueError, "mode: must be MODE_APPROACH"),
    (lambda m: m.Controller(batch=3).set_mode(np.array([0, 1])), ValueError, "mode: shape (2,)"),
    (lambda m: m.Controller(batch=True), TypeError, "batch: must be a positive integer"),
    (lambda m: m.Controller(batch=2.0), TypeError, "batch: must be a positive integer"),
    (lambda m: m.Controller(batch="2"), TypeError, "batch: must be a positive integer"),
    (lambda m: m.Controller(batch=0), ValueError, "batch: must be a positive integer"),
    (lambda m: m.Controller(batch=-4), ValueError, "batch: must be a positive integer"),
    (lambda m: m.Controller(variant=["pd"]), ValueError, "variant:"),
    (lambda m: m.Controller().step("1.0", 0.0, 0.0, 0.0), TypeError, "theta_m: must be a real number"),
    (lambda m: m.Controller().step(1.0, b"0", 0.0, 0.0), TypeError, "theta_md: must be a real number"),
    (lambda m: m.Controller().step(1.0, 0.0, True, 0.0), TypeError, "dtheta_md: must be a real number"),
    (lambda m: m.Controller().step(1.0, 0.0, 0.0, 1j), TypeError, "ddtheta_md: must be a real number"),
    (lambda m: m.Controller().step(np.zeros(2), 0.0, 0.0, 0.0), ValueError, "theta_m: shape (2,)"),
    (lambda m: m.Controller(batch=5).step(np.zeros(3), 0.0, 0.0, 0.0), ValueError, "theta_m: shape (3,)"),
    (lambda m: m.Controller(batch=5).step(0.0, np.zeros((5, 1)), 0.0, 0.0), ValueError, "theta_md: shape (5, 1)"),
])
def test_numpy_refuses_bad_arguments_naming_them(numpy_module, call, error, message: str) -> None:
    with pytest.raises(error) as raised:
        call(numpy_module)
    assert str(raised.value).startswith(message), str(raised.value)


def test_numpy_refusals_leave_the_controller_unchanged_and_valid_calls_pass(numpy_module) -> None:
    ctrl = numpy_module.Controller(batch=2)
    ctrl.set_mode(np.array([1, 2]))
    ctrl.step(np.array([9.0, 9.2]), 9.1, 0.0, 0.0)
    before = {name: np.copy(getattr(ctrl.state, name)) for name in COMPARED}
    for bad in (lambda: ctrl.set_mode(1.5), lambda: ctrl.step("9", 9.1, 0.0, 0.0),
                lambda: ctrl.step(np.zeros(3), 9.1, 0.0, 0.0)):
        with pytest.raises((TypeError, ValueError)):
            bad()
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(ctrl.state, name), value)
    np.testing.assert_array_equal(ctrl.mode, [1, 2])
    ctrl.set_mode(np.int32(0))  # NumPy integers and ints are modes
    ctrl.step(np.float32(9.0), 9, np.int64(0), np.array([0.0, 0.0]))
    assert numpy_module.Controller(batch=np.int64(3)).step(0.0, 0.0, 0.0, 0.0).shape == (3,)


def test_nan_is_still_accepted_and_never_corrupts_the_estimates(numpy_module, c_controller) -> None:
    params = numpy_module.DEFAULT_PARAMS
    for ctrl in (numpy_module.Controller(), c_controller()):
        for _ in range(30):
            ctrl.step(9.0, 9.05, 0.0, 0.0)
        kept = {name: float(getattr(ctrl.state, name)) for name in ("r_hat", "phi1_hat", "d_hat", "omega_hat")}
        for bad in ((math.nan, 9.0, 0.0, 0.0), (9.0, math.inf, 0.0, 0.0), (9.0, 9.0, -math.inf, 0.0),
                    (9.0, 9.0, 0.0, math.nan)):
            u = float(ctrl.step(*bad))
            assert math.isfinite(u) and abs(u) <= params.V_max
        assert kept == {name: float(getattr(ctrl.state, name)) for name in kept}
        assert int(ctrl.state.fault_count) == 4 and int(ctrl.state.track_count) == 0


# --- 3. the round trip mu(r(mu)) at both ends of the admissible range -------------------------------------------

REFERENCE_TEXT = support.hardware_path(HARDWARE).read_text()
REFERENCE = tomllib.loads(REFERENCE_TEXT)
#: (section, key) -> the factor range it is varied over: the keys r(mu) and its range [r(mu_max), r(mu_min)]
#: depend on (the wedge angle is drawn on its own)
VARIED = {("transmission", "N_g"): (0.5, 2.0), ("transmission", "k_a"): (0.5, 2.0), ("plate", "r_p"): (0.5, 2.0),
          ("plate", "k_p"): (0.5, 2.0), ("clutch", "R_c"): (0.5, 2.0), ("clutch", "mu_min"): (0.5, 1.5),
          ("clutch", "mu_max"): (0.75, 1.25)}
#: the derived fields the two functions read (with the hardware keys); the others keep the reference values
ROUND_TRIP_FIELDS = ("beta", "r_min", "r_max")


def toml_value(value: object) -> str:
    return f'"{value}"' if isinstance(value, str) else repr(value)


def varied_file(factors: dict[tuple[str, str], float], alpha_deg: float) -> str:
    """The reference file with the VARIED keys scaled and the wedge angle set; every other key as it is."""
    lines = []
    for section, table in REFERENCE.items():
        lines.append(f"[{section}]")
        for key, value in table.items():
            if (section, key) in factors:
                value = value * factors[(section, key)]
            if (section, key) == ("plate", "alpha"):
                value = f"{alpha_deg!r} deg"
            lines.append(f"{key} = {toml_value(value)}")
    return "\n".join(lines) + "\n"


def params_tuple(module: object, values: dict[str, float]) -> object:
    return module.Params(**{name: float(values[name]) for name in module.Params.__dataclass_fields__})


class CStatic:
    """seca_reaction_stiffness and seca_mu_from_reaction_stiffness of a compiled build, with a params struct
    filled from any hardware's values (the struct is the fields of the NumPy Params in order: seca_real_t, and
    unsigned int for the counts of samples, ``counts``)."""

    def __init__(self, library: Path, precision: str, field_names: tuple[str, ...],
                 counts: frozenset[str] = frozenset()) -> None:
        self._lib = ctypes.CDLL(str(library))
        self.real = ctypes.c_double if precision == "double" else ctypes.c_float
        self._fields = field_names
        self._type = type("SecaParams", (ctypes.Structure,), {"_fields_": [
            (name, ctypes.c_uint if name in counts else self.real) for name in field_names]})
        for name in ("reaction_stiffness", "mu_from_reaction_stiffness"):
            function = getattr(self._lib, f"seca_{name}")
            function.restype = self.real
            function.argtypes = [ctypes.c_void_p, self.real]

    def struct(self, values: dict[str, float]) -> ctypes.Structure:
        return self._type(*(int(values[name]) if kind is ctypes.c_uint else float(values[name])
                            for name, kind in self._type._fields_))

    def call(self, name: str, struct: ctypes.Structure, argument: float) -> float:
        return float(getattr(self._lib, f"seca_{name}")(ctypes.addressof(struct), argument))


@pytest.fixture(scope="module")
def c_static(generated, numpy_module):
    fields = tuple(numpy_module.Params.__dataclass_fields__)
    builds = {}
    for precision in ("double", "float"):
        folder = generated(HARDWARE, precision)
        header = (folder / "c" / "seca_controller.h").read_text()
        body = header.split("struct seca_params {", 1)[1].split("};", 1)[0]
        declared = re.findall(r"(seca_real_t|unsigned int) (\w+);", body)  # counts are unsigned int
        assert tuple(name for _, name in declared) == fields, "the struct is the Params fields in order"
        counts = frozenset(name for kind, name in declared if kind == "unsigned int")
        builds[precision] = CStatic(support.compile_shared(folder / "c"), precision, fields, counts)
    return builds


def check_round_trip(module: object, c_static: dict[str, CStatic], values: dict[str, float]) -> None:
    """At mu_min and mu_max, in NumPy and in C double and float: r(mu) lies in [r_min, r_max] and mu(r(mu)) is
    defined and within a few ulps of mu, amplified by the round trip's condition; just outside [r_min, r_max]
    mu(r) is still refused (the domain is not widened)."""
    params = params_tuple(module, values)
    for end in ("mu_min", "mu_max"):
        mu = values[end]
        r = float(module.reaction_stiffness(mu, params=params))
        assert values["r_min"] <= r <= values["r_max"]
        assert float(module.mu_from_reaction_stiffness(r, params=params)) == pytest.approx(mu, rel=1e-11)
    with pytest.raises(ValueError, match="r_hat"):
        module.mu_from_reaction_stiffness(np.nextafter(values["r_min"], 0.0), params=params)
    with pytest.raises(ValueError, match="r_hat"):
        module.mu_from_reaction_stiffness(np.nextafter(values["r_max"], np.inf), params=params)
    for precision, build in c_static.items():
        struct = build.struct(values)
        tolerance = 1e-11 if precision == "double" else 2e-3
        stored = {name: float(build.real(values[name]).value) for name in ("mu_min", "mu_max", "r_min", "r_max")}
        for end in ("mu_min", "mu_max"):
            r = build.call("reaction_stiffness", struct, stored[end])
            assert stored["r_min"] <= r <= stored["r_max"], (precision, end)
            mu = build.call("mu_from_reaction_stiffness", struct, r)
            assert stored["mu_min"] <= mu <= stored["mu_max"], (precision, end, mu)
            assert mu == pytest.approx(stored[end], rel=tolerance), (precision, end)
        below = float(np.nextafter(np.array(stored["r_min"], dtype=np.dtype(build.real)), np.dtype(build.real).type(0)))
        assert math.isnan(build.call("mu_from_reaction_stiffness", struct, below)), precision


def valid_values(factors: dict[tuple[str, str], float], alpha_deg: float, defaults: object) -> dict | None:
    """The fields of a varied file that `seca validate` accepts (None otherwise): its hardware values, the
    derived fields the round trip reads at 50 digits, the rest of Params from ``defaults`` (not read)."""
    try:
        hardware = parse_hardware(varied_file(factors, alpha_deg), "varied.toml")
    except HardwareError:
        return None
    if not validate(hardware).passed:
        return None
    values = {name: getattr(defaults, name) for name in defaults.__dataclass_fields__}
    values.update(hardware.values)
    derived = {c.name: c for c in exports.derived_constants()}
    for name in ROUND_TRIP_FIELDS:
        values[name] = float(evaluation.evaluate(derived[name].expression, hardware.values, CONSTANT_DIGITS))
    return values


def test_round_trip_on_the_example_files(numpy_module, c_static) -> None:
    """Also the concrete check the issue asks for, on the three files that ship."""
    from seca.derivation.defaults import load_hardware

    for name in support.VALID_HARDWARE:
        check_round_trip(numpy_module, c_static, parameter_values(load_hardware(support.hardware_path(name))))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                   HealthCheck.filter_too_much])
@given(factors=st.fixed_dictionaries({key: st.floats(low, high) for key, (low, high) in VARIED.items()}),
       alpha_deg=st.floats(min_value=10.0, max_value=35.0))
@example(factors={key: 1.0 for key in VARIED}, alpha_deg=20.0)
def test_round_trip_holds_at_both_ends_on_generated_valid_files(numpy_module, c_static, factors, alpha_deg) -> None:
    """Hypothesis over valid hardware files: the reference file's r-related numbers each scaled within VARIED
    and the wedge angle 10-35 deg, keeping the files `seca validate` accepts. 25 files, about 15-25 s."""
    values = valid_values(factors, alpha_deg, numpy_module.DEFAULT_PARAMS)
    assume(values is not None)
    check_round_trip(numpy_module, c_static, values)


# --- recovery in closed loop -------------------------------------------------------------------------------------

def run_on_reduced_plant(module: object, first_sample: float | None, seconds: float = 1.5) -> tuple[np.ndarray, ...]:
    """The generated NumPy controller on the reduced model (18) following a 4 Hz move in free space; with
    ``first_sample`` the controller's first measurement is replaced by it (the issue's theta_m = 1e10)."""
    from reduced_plant import ReducedPlant, SecondOrderReference

    params = module.DEFAULT_PARAMS
    plant = ReducedPlant(params, mu=0.3, phi1=float(params.phi1_0), phi2=float(params.phi2_0), r=0.0)
    start = 0.4 * params.theta_m_contact
    plant.x = np.array([start, 0.0])
    reference = SecondOrderReference(30.0, params.T_s)
    reference.position = start
    controller = module.Controller()
    errors, statuses = [], []
    for k in range(round(seconds / params.T_s)):
        t = k * params.T_s
        target = start + 0.2 * params.theta_m_contact * math.sin(2 * math.pi * 4.0 * t)
        theta_md, dtheta_md, ddtheta_md = reference.next(target)
        measured = first_sample if (k == 0 and first_sample is not None) else plant.measure()
        errors.append(theta_md - plant.x[0])
        plant.advance(float(controller.step(measured, theta_md, dtheta_md, ddtheta_md)))
        statuses.append(int(controller.status))
    return np.array(errors), np.array(statuses)


def test_after_reacquisition_the_loop_tracks_as_well_as_a_clean_start(numpy_module) -> None:
    """Closed loop: a controller whose first sample was 1e10 re-acquires after N samples and then tracks the
    move like one that started clean (rms error over the last second within 5 % + 2 encoder counts of it);
    without re-acquisition it would hold 0 V and the error would be the whole move."""
    params = numpy_module.DEFAULT_PARAMS
    clean, clean_status = run_on_reduced_plant(numpy_module, None)
    recovered, status = run_on_reduced_plant(numpy_module, 1e10)
    n = int(params.reacquire_samples)
    assert set(clean_status) == {OK}
    assert list(status[: n + 2]) == expected_status(params, n, 1, n + 2) and set(status[n + 1:]) == {OK}
    tail = slice(len(clean) // 3, None)
    rms_clean, rms_recovered = (float(np.sqrt(np.mean(e[tail] ** 2))) for e in (clean, recovered))
    move = 0.2 * params.theta_m_contact
    print(f"rms tracking error, last second: clean {rms_clean:.3g} rad, recovered {rms_recovered:.3g} rad, "
          f"move amplitude {move:.3g} rad")
    assert rms_recovered <= 1.05 * rms_clean + 2 * params.encoder_resolution
    assert rms_recovered < 0.05 * move


def test_every_reset_value_has_the_unit_of_its_field() -> None:
    """The re-acquisition stage on pint quantities (the audit's unit evaluator, every Max/Min argument checked):
    each reset value has the dimension the header documents for its field; a wrong reset would fail here
    (checked: theta_prev <- v_track is refused)."""
    from pint import DimensionalityError

    from seca.audit.obligations import units as obligations
    from seca.derivation import controller
    from seca.hardware.units import unit_registry

    ureg = unit_registry()
    units = obligations._units()
    units.update({name: ureg(unit) for name, unit in obligations.STEP_INPUT_UNITS.items()})
    units.update({f"state_{name}": ureg(unit) for name, (unit, _) in controller.STATE_DESCRIPTIONS.items()})
    units.update(state_theta_track=ureg("rad"), state_v_track=ureg("rad/s"))

    def dimension(expression):
        arguments = {v: 1.3 * units[v.name] for v in expression.free_symbols}
        return ureg.Quantity(obligations._pint_value(expression, arguments)).dimensionality

    stage = controller.reacquisition_stage()
    assert tuple(name for name, _ in stage.outputs) == controller.REACQUIRED_FIELDS
    for name, expression in stage.outputs:
        assert dimension(expression) == ureg(controller.STATE_DESCRIPTIONS[name][0]).dimensionality, name
    wrong = controller.state("v_track")
    assert dimension(wrong) != ureg(controller.STATE_DESCRIPTIONS["theta_prev"][0]).dimensionality
    with pytest.raises(DimensionalityError):
        dimension(controller.state("theta_track") + controller.state("v_track"))


# --- hostile sequences built to form tracks -----------------------------------------------------------------------

#: a segment: (kind, length, offset in units of jump_max or an absolute far value, per-sample drift in jump_max)
SEGMENT = st.tuples(st.sampled_from(["plain", "nan", "far"]), st.integers(1, 25),
                    st.one_of(st.floats(-1e4, 1e4), st.sampled_from([1e10, -1e10, 1e300, -1e300, 1e308])),
                    st.floats(-1.2, 1.2))


def track_rows(params: object, segments: list[tuple]) -> list[tuple[float, ...]]:
    """Samples that hold still, drop out (NaN), or sit far away drifting by up to 1.2 jump_max per sample (so
    some tracks are consistent and some are not), with a reference next to the measured angle."""
    base = 1.2 * params.theta_m_contact
    rows = []
    for kind, length, offset, drift in segments:
        for k in range(length):
            if kind == "nan":
                theta = math.nan
            elif kind == "far":
                far = offset if abs(offset) >= 1e10 else base + offset * params.jump_max
                theta = far + drift * params.jump_max * k
            else:
                theta = base
            rows.append((theta, base, 0.0, 0.0))
    return rows


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(segments=st.lists(SEGMENT, min_size=1, max_size=12), variant=st.sampled_from(["asmc_dob", "pd"]))
def test_tracks_keep_the_controller_bounded_and_c_equal_to_numpy(c_double, numpy_module, segments, variant) -> None:
    """Whatever tracks form (consistent or not, near or at 1e300), |u| <= V_max, the estimates stay in their
    projection bounds, every state value stays finite, and C double equals NumPy (status, u, every field)."""
    params = numpy_module.DEFAULT_PARAMS
    c_ctrl = c_double(variant)
    py_ctrl = numpy_module.Controller(variant=variant)
    py_ctrl.set_mode(2)
    c_ctrl.set_mode(2)
    bounds = {"r_hat": ("r_min", "r_max"), "mu_hat": ("mu_min", "mu_max"), "phi1_hat": ("phi1_min", "phi1_max"),
              "phi2_hat": ("phi2_min", "phi2_max")}
    for row in track_rows(params, segments):
        with np.errstate(all="raise"):
            u = float(py_ctrl.step(*row))
        u_c = c_ctrl.step(*row)
        assert c_ctrl.status == int(py_ctrl.status)
        assert abs(u) <= params.V_max and u_c == pytest.approx(u, rel=1e-12, abs=1e-12 * params.V_max)
        assert abs(float(py_ctrl.state.d_hat)) <= params.V_max
        for name, (low, high) in bounds.items():
            assert getattr(params, low) <= float(py_ctrl.state.__dict__[name]) <= getattr(params, high), name
        for name in COMPARED:
            value = float(getattr(py_ctrl.state, name))
            assert math.isfinite(value), name
            assert float(getattr(c_ctrl.state, name)) == pytest.approx(value, rel=1e-12, abs=1e-300), name
    count = int(py_ctrl.state.reacquired_count)
    event(f"re-acquisitions: {count if count < 3 else '3 or more'}")  # about 2/3 of the sequences re-acquire
