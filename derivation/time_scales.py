"""Time scales behind assumptions A1 and A2 (paper section II-B), as functions of the hardware.

- A1: the electrical pole of (1a) at frozen speed, -R_m / L_m, against the mechanical pole of the reduced
  model (18) in free space (r = 0, friction linearized to q), -q / J_bar. Their ratio is the singular
  perturbation parameter of L_m -> 0.
- A2: the plate mode of (3)-(10) with the motor held, omega_a = sqrt((k_a + k_b(mu)) / J_a) (lowest in free
  space, k_b = 0), against the fastest slow motion the control design relies on: the mechanical pole and the
  Q-filter band 1 / tau_q of (47). Their ratio is the parameter of J_a -> 0.
"""

from __future__ import annotations

import sympy as sp

from . import full_model as fm
from . import reduction
from . import symbols as s
from .cache import derived


@derived
def electrical_pole_rate() -> sp.Expr:
    """R_m / L_m: the decay rate of i_m in (1a) with omega_m frozen (root of L_m lambda + R_m = 0)."""
    decay = sp.Symbol("lambda_e", positive=True)
    # i_m = exp(-decay t) in L_m di/dt + R_m i = 0
    (root,) = sp.solve(-s.L_m * decay + s.R_m, decay)
    return root


@derived
def mechanical_pole_rate() -> sp.Expr:
    """q / J_bar: the decay rate of omega_m in the free-space reduced model (18), friction linearized."""
    model = reduction.reduced_model()
    return sp.simplify(model.q / model.J_bar)


@derived
def plate_mode_rate() -> sp.Expr:
    """sqrt(k_a / J_a): the plate's natural frequency on the gear-train stiffness, motor held, free space.

    Obtained from (3) with (4) at theta_m = 0: J_a theta_a'' = -k_a theta_a.
    """
    model = fm.full_model()
    plate = model.plate_open.rhs.subs({fm.theta_m_t: 0, fm.T_fa(fm.omega_a_t): 0})
    stiffness = -sp.diff(plate, fm.theta_a_t)
    return sp.sqrt(stiffness / s.J_a)
