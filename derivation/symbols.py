"""The symbols of the SECA model (paper section II), with sympy assumptions.

Parameter symbols are named like the fields of the generated ``seca_params_t`` so that a printer can map them
to ``p->name``; the paper's symbol is given beside each.
"""

from __future__ import annotations

import sympy as sp

_positive = {"positive": True, "real": True}
_nonnegative = {"nonnegative": True, "real": True}


def real(name: str) -> sp.Symbol:
    """A real symbol: a signal, estimate or derived constant of the controller (its name is its field name)."""
    return sp.Symbol(name, real=True)


# --- motor, (1a)-(2)
R_m = sp.Symbol("R_m", **_positive)  # R_m, armature resistance
L_m = sp.Symbol("L_m", **_positive)  # L_m, armature inductance
k_m = sp.Symbol("k_m", **_positive)  # k_m, back-EMF constant
k_t = sp.Symbol("k_t", **_positive)  # k_t, torque constant
J_m = sp.Symbol("J_m", **_positive)  # J_m, motor inertia
T_coulomb_m = sp.Symbol("T_coulomb_m", **_nonnegative)  # T_cm
T_static_m = sp.Symbol("T_static_m", **_nonnegative)  # T_fsm
b_viscous_m = sp.Symbol("b_viscous_m", **_nonnegative)  # b_m
# --- transmission, (4)
N_g = sp.Symbol("N_g", **_positive)  # N_g, gear ratio
k_a = sp.Symbol("k_a", **_positive)  # k_a, torsional stiffness
# the gear's efficiencies (seca's extension: the paper's gear (1b) is ideal, 1): motor driving, load driving back
eta_forward = sp.Symbol("eta_forward", **_positive)  # eta_f
eta_back = sp.Symbol("eta_back", **_positive)  # eta_b
# --- actuation plate and wedge, (3)-(9)
J_a = sp.Symbol("J_a", **_positive)  # J_a
T_coulomb_a = sp.Symbol("T_coulomb_a", **_nonnegative)  # T_ca
b_viscous_a = sp.Symbol("b_viscous_a", **_nonnegative)  # b_a
r_p = sp.Symbol("r_p", **_positive)  # r_p, pinion radius
alpha = sp.Symbol("alpha", **_positive)  # alpha, wedge angle
k_p = sp.Symbol("k_p", **_positive)  # k_p, plate / disk-pack stiffness
gap = sp.Symbol("gap", **_nonnegative)  # free stroke of x_p before contact
# --- clutch, (6)
R_c = sp.Symbol("R_c", **_positive)  # R_c
mu_min = sp.Symbol("mu_min", **_positive)
mu_max = sp.Symbol("mu_max", **_positive)
mu_0 = sp.Symbol("mu_0", **_positive)
# --- drive and controller
V_max = sp.Symbol("V_max", **_positive)
encoder_resolution = sp.Symbol("encoder_resolution", **_positive)
T_s = sp.Symbol("T_s", **_positive)
tau_q = sp.Symbol("tau_q", **_positive)

#: The hardware-file parameters by field name (the keys of :data:`seca.hardware.file.FIELDS`).
HARDWARE_SYMBOLS: dict[str, sp.Symbol] = {
    s.name: s
    for s in (R_m, L_m, k_m, k_t, J_m, T_coulomb_m, T_static_m, b_viscous_m, N_g, k_a, eta_forward, eta_back, J_a,
              T_coulomb_a, b_viscous_a, r_p, alpha, k_p, gap, R_c, mu_min, mu_max, mu_0, V_max, encoder_resolution,
              T_s, tau_q)
}

# --- derived constants: symbols standing for definitions made in the derivation
beta = sp.Symbol("beta", **_positive)  # beta = 2 r_p tan(alpha), (8)
w = sp.Symbol("w", **_positive)  # w = k_a / N_g^2, (19a)

# --- static variables (paper convention: theta_m, theta_a from the contact point)
mu = sp.Symbol("mu", **_positive)  # dry friction coefficient of the disk, (6)
mu_hat = sp.Symbol("mu_hat", **_positive)  # its estimate
theta_m = sp.Symbol("theta_m", real=True)  # motor angle
theta_a = sp.Symbol("theta_a", real=True)  # actuation-plate angle
F_n = sp.Symbol("F_n", real=True)  # clutch normal force, (9)
F_nd = sp.Symbol("F_nd", nonnegative=True, real=True)  # desired normal force
r_hat = sp.Symbol("r_hat", positive=True, real=True)  # estimate of the reaction stiffness r, (25)
r_hat_rate = sp.Symbol("r_hat_rate", real=True)  # d r_hat / dt, (30)
u = sp.Symbol("u", real=True)  # motor voltage, (1a)

# --- time and trajectories of the full model
t = sp.Symbol("t", real=True)
