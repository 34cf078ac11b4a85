"""The keys of the hardware file: section, key, parameter field, SI unit, sign rule, the paper's symbol and
equations (docs/hardware.md), the optional gains of ``[controller]``, and each key's plausible range.

A value outside its plausible range (:data:`PLAUSIBLE`) is refused unless ``--allow-implausible``
(:func:`implausible_allowed`) makes it a warning.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass


@dataclass(frozen=True)
class FieldSpec:
    """One key of the hardware file.

    ``field`` is the name of the parameter in the generated code (``seca_params_t``), ``unit`` the SI unit the
    value is converted to, ``sign`` the positivity rule (``"positive"`` or ``"nonnegative"``), ``symbol`` the
    paper's symbol and ``equations`` where it enters the model. ``default``: the value a file that leaves the key
    out takes (None: the key is required); seca's extensions of the paper's model are optional, at the value that
    is the paper's model (an ideal gear, efficiency 1).
    """

    section: str
    key: str
    field: str
    unit: str
    sign: str
    symbol: str
    equations: str
    description: str
    default: float | None = None

    @property
    def qualified_key(self) -> str:
        return f"{self.section}.{self.key}"


def _spec(section: str, key: str, field: str, unit: str, sign: str, symbol: str, eqs: str, text: str) -> FieldSpec:
    return FieldSpec(section, key, field, unit, sign, symbol, eqs, text)


def _gain(key: str, field: str, unit: str, eqs: str, text: str, sign: str = "positive") -> FieldSpec:
    return FieldSpec("controller", key, field, unit, sign, key, eqs, text)


#: Every key of the hardware file, in the order of the generated parameter struct.
FIELDS: tuple[FieldSpec, ...] = (
    _spec("motor", "R_m", "R_m", "ohm", "positive", "R_m", "(1a)", "armature resistance"),
    _spec("motor", "L_m", "L_m", "H", "positive", "L_m", "(1a)", "armature inductance"),
    _spec("motor", "k_m", "k_m", "V*s/rad", "positive", "k_m", "(1a)", "back-EMF constant"),
    _spec("motor", "k_t", "k_t", "N*m/A", "positive", "k_t", "(1b)", "torque constant"),
    _spec("motor", "J_m", "J_m", "kg*m**2", "positive", "J_m", "(1b)", "rotor + worm + encoder inertia"),
    _spec("motor", "T_coulomb", "T_coulomb_m", "N*m", "nonnegative", "T_cm", "(2)", "motor Coulomb friction"),
    _spec("motor", "T_static", "T_static_m", "N*m", "nonnegative", "T_fsm", "(2)", "motor static friction"),
    _spec("motor", "b_viscous", "b_viscous_m", "N*m*s/rad", "nonnegative", "b_m", "(2), (19c)",
          "motor viscous friction"),
    _spec("transmission", "N_g", "N_g", "dimensionless", "positive", "N_g", "(1b), (4)",
          "gear ratio motor -> actuation plate"),
    _spec("transmission", "k_a", "k_a", "N*m/rad", "positive", "k_a", "(4)", "equivalent torsional stiffness"),
    FieldSpec("transmission", "efficiency_forward", "eta_forward", "dimensionless", "positive", "eta_f", "(1b)",
              "gear efficiency when the motor drives the load (1: no load-dependent friction)", default=1.0),
    FieldSpec("transmission", "efficiency_back", "eta_back", "dimensionless", "positive", "eta_b", "(1b)",
              "gear efficiency when the load drives the motor back (1: no load-dependent friction)", default=1.0),
    _spec("plate", "J_a", "J_a", "kg*m**2", "positive", "J_a", "(3), (5)", "actuation plate inertia"),
    _spec("plate", "T_coulomb", "T_coulomb_a", "N*m", "nonnegative", "T_ca", "(3)", "plate Coulomb friction"),
    _spec("plate", "b_viscous", "b_viscous_a", "N*m*s/rad", "nonnegative", "b_a", "(3)", "plate viscous friction"),
    _spec("plate", "r_p", "r_p", "m", "positive", "r_p", "(5), (8)", "radius of the bevel-gear (pinion) position"),
    _spec("plate", "alpha", "alpha", "rad", "positive", "alpha", "(5), (7), (8)", "inclined surface angle"),
    _spec("plate", "k_p", "k_p", "N/m", "positive", "k_p", "(9)", "stiffness of the actuation plate / disk pack"),
    _spec("plate", "gap", "gap", "m", "nonnegative", "x_p0", "(9)", "free stroke x_p before the disks touch"),
    _spec("clutch", "R_c", "R_c", "m", "positive", "R_c", "(6)", "effective clutch radius"),
    _spec("clutch", "mu_min", "mu_min", "dimensionless", "positive", "mu_min", "(28), (30)",
          "lower bound of the disk friction coefficient"),
    _spec("clutch", "mu_max", "mu_max", "dimensionless", "positive", "mu_max", "(28), (30)",
          "upper bound of the disk friction coefficient"),
    _spec("clutch", "mu_0", "mu_0", "dimensionless", "positive", "mu_hat(0)", "(30)",
          "initial estimate of the disk friction coefficient"),
    _spec("drive", "V_max", "V_max", "V", "positive", "V_max", "(1a), (23)", "H-bridge supply, |u| <= V_max"),
    _spec("drive", "encoder_resolution", "encoder_resolution", "rad", "positive", "-", "Sec. IV-A",
          "motor-shaft angle per encoder count"),
    _spec("controller", "T_s", "T_s", "s", "positive", "T_s", "Sec. IV", "controller sample time"),
    _spec("controller", "tau_q", "tau_q", "s", "positive", "tau_q", "(47), (48)", "Q-filter time constant"),
)


SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(spec.section for spec in FIELDS))


@dataclass(frozen=True)
class Plausible:
    """The plausible range of a key for a TCU clutch actuator, in ``unit`` (the unit the range is stated in)."""

    low: float
    high: float
    unit: str
    reason: str


def _range(low: float, high: float, unit: str, reason: str) -> Plausible:
    return Plausible(low, high, unit, reason)


_FRICTION_COEFFICIENT = "dry and wet clutch linings run at 0.05-0.6"


#: Plausible range of every hardware key (docs/hardware.md gives the reasoning in full).
PLAUSIBLE: dict[str, Plausible] = {
    "motor.R_m": _range(1e-3, 100.0, "ohm", "DC motors of 12-48 V actuators: tens of mOhm to tens of Ohm"),
    "motor.L_m": _range(1e-3, 100.0, "mH", "armature inductances of small DC motors: 1 uH to 100 mH"),
    "motor.k_m": _range(1e-4, 1.0, "V*s/rad", "10-500 W actuator motors: 0.1 mV s/rad to 1 V s/rad"),
    "motor.k_t": _range(1e-4, 1.0, "N*m/A", "equal to k_m in SI units for a DC motor"),
    "motor.J_m": _range(1e-8, 1e-2, "kg*m**2", "rotor + worm + encoder: 0.1 g cm^2 to 100 kg cm^2"),
    "motor.T_coulomb": _range(0.0, 1.0, "N*m", "below the stall torque of the motor (0.1-2 N m)"),
    "motor.T_static": _range(0.0, 1.0, "N*m", "below the stall torque of the motor (0.1-2 N m)"),
    "motor.b_viscous": _range(0.0, 1e-2, "N*m*s/rad", "bearing and brush drag, well below k_t k_m / R_m"),
    "transmission.N_g": _range(1.0, 1e4, "1", "worm and bevel stages: a reduction of 1 to 10^4"),
    "transmission.k_a": _range(10.0, 1e7, "N*m/rad", "shafts and gear meshes of an actuator: 10 to 10^7 N m/rad"),
    "transmission.efficiency_forward": _range(0.3, 1.0, "1", "spur, bevel and screw stages 0.7-0.98; a worm 0.3-0.9"),
    "transmission.efficiency_back": _range(0.1, 1.0, "1", "back-driven: lower than forward; near 0 a gear self-locks"),
    "plate.J_a": _range(1e-5, 10.0, "kg*m**2", "an actuation plate of 0.1-5 kg at 5-30 cm radius"),
    "plate.T_coulomb": _range(0.0, 100.0, "N*m", "bearing and seal friction of the plate"),
    "plate.b_viscous": _range(0.0, 10.0, "N*m*s/rad", "oil drag of the plate"),
    "plate.r_p": _range(5.0, 500.0, "mm", "inside a transmission housing: 5 mm to 0.5 m"),
    "plate.alpha": _range(1.0, 80.0, "deg", "ramp angles of self-energizing wedges: a few to 45 deg"),
    "plate.k_p": _range(0.01, 1e3, "kN/mm", "disk packs and plates: 10 N/mm to 1000 kN/mm"),
    "plate.gap": _range(0.1, 20.0, "mm", "a released clutch needs clearance against drag torque; a few mm"),
    "clutch.R_c": _range(10.0, 500.0, "mm", "effective radii of vehicle clutches: 1-50 cm"),
    "clutch.mu_min": _range(0.01, 1.0, "1", _FRICTION_COEFFICIENT),
    "clutch.mu_max": _range(0.01, 1.0, "1", _FRICTION_COEFFICIENT),
    "clutch.mu_0": _range(0.01, 1.0, "1", _FRICTION_COEFFICIENT),
    "drive.V_max": _range(1.0, 100.0, "V", "vehicle supplies: 12, 24 and 48 V boards"),
    "drive.encoder_resolution": _range(1e-6, 0.1, "rad", "encoders and Hall sensors: 6 to 10^6 counts per turn"),
    "controller.T_s": _range(0.01, 100.0, "ms", "TCU control loops run at 10 Hz to 100 kHz"),
    "controller.tau_q": _range(0.1, 1000.0, "ms", "a Q filter between 0.16 Hz and 1.6 kHz"),
}


#: When set (``--allow-implausible``), a value outside its plausible range is a warning, not a refusal.
ALLOW_IMPLAUSIBLE: ContextVar[bool] = ContextVar("seca_allow_implausible", default=False)


@contextmanager
def implausible_allowed(allowed: bool = True) -> Iterator[None]:
    """Within the block, values outside their plausible range are warnings (``--allow-implausible``)."""
    token = ALLOW_IMPLAUSIBLE.set(allowed)
    try:
        yield
    finally:
        ALLOW_IMPLAUSIBLE.reset(token)


#: The optional keys of ``[controller]``: the gains of :mod:`seca.derivation.gains`, each defaulting when absent to
#: its formula there (in this order, the dependency order of the defaults). What parsing needs to know of them,
#: without building the derivation.
GAIN_FIELDS: tuple[FieldSpec, ...] = (
    _gain("lambda", "lambda_z", "1/s", "(21)", "bandwidth of the filtered error z = de + lambda e"),
    _gain("K", "K_z", "N*m*s/rad", "(24b)", "feedback gain on z"),
    _gain("M", "M_z", "N*m", "(23), (36)", "switching gain, M >= |p d_h|"),
    _gain("sigma", "sigma_z", "rad/s", "(29)", "boundary-layer width of sat(z)"),
    _gain("delta", "delta_z", "rad/s", "(29)", "approximation margin of sat(z)"),
    _gain("tau_omega", "tau_omega", "s", "Sec. IV-A",
             "time constant of the pseudo-differentiation that estimates the motor speed"),
    _gain("adaptation_rate", "rho_adapt", "1/s", "(30)-(33)",
             "target convergence rate of the estimates, used by the default adaptation gains"),
    _gain("epsilon", "epsilon_r", "N*m/rad**3", "(30)", "adaptation gain of r_hat"),
    _gain("delta_1", "delta_1", "N*m/rad", "(32)", "adaptation gain of phi_1_hat"),
    _gain("delta_2", "delta_2", "N*m*s**2/rad**3", "(33)", "adaptation gain of phi_2_hat"),
    _gain("delta_0", "delta_0", "N*m/rad", "(2), (32)", "adaptation gain of the friction offset phi0_hat"),
    _gain("epsilon_dob", "epsilon_dob", "1/(rad**2*s)", "(30), (46)",
             "gain of the DOB attribution term in r_hat's law (0 disables it)", "nonnegative"),
    _gain("delta_1_dob", "delta_1_dob", "1/s", "(32), (46)",
             "gain of the DOB attribution term in phi1_hat's law (0 disables it)", "nonnegative"),
    _gain("delta_2_dob", "delta_2_dob", "s/rad**2", "(33), (46)",
             "gain of the DOB attribution term in phi2_hat's law (0 disables it)", "nonnegative"),
    _gain("delta_0_dob", "delta_0_dob", "1/s", "(2), (46)",
             "gain of the DOB attribution term in phi0_hat's law (0 disables it)", "nonnegative"),
    _gain("tau_torque", "tau_torque", "s", "(T1)", "time constant of the torque layer's clutch-torque observer"),
    _gain("mu_memory", "mu_memory", "s", "(T3)", "memory (forgetting time) of the torque layer's torque-ratio fit"),
    _gain("touch_rate", "touch_rate", "1/s", "(T4)",
             "bandwidth of the torque layer's touch-point correction (0 disables it)", "nonnegative"),
    _gain("slip_min", "slip_min", "rad/s", "(T3), (T4)",
             "slip speed above which the torque layer adapts (the pack slips: T_c = mu R_c F_n)"),
    _gain("touch_search", "touch_search", "1", "(T4)",
             "the touch-point correction runs this many times touch_rate until the pack first carries a quarter of the "
             "request in an ENGAGE"),
    _gain("lockup_margin", "lockup_margin", "1", "(T5)",
             "once the pack is locked, its capacity is held at least this many times the torque it carries"),
)
