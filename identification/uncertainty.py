"""The uncertainty of ``seca identify fit``: standard errors, correlations and identifiability from the Jacobian.

The statistical model: the weighted residual of every sample, w (measured - simulated) / sigma_c, is independent
and zero-mean with unit variance, where sigma_c is one noise level per experiment and channel (encoder counts,
current, force), estimated from that channel's residuals at the optimum, s_c^2 = sum w^2 r^2 / (n_c - n_p n_c / n)
with n_c = sum w^2 (the degrees of freedom shared out by count), and w = 1/sqrt(m) for each of m samples of one
held encoder reading (:meth:`.model.Record.weights`), else 1. Then, to first order in the log-factors theta,

    Cov(theta) = (J_w^T J_w)^-1,     J_w = the Jacobian of the weighted residuals,

and a value v = v_draft exp(theta) has the standard error sigma_v = v sigma_theta (the delta method). The
quantization of the encoder (uniform, 1/12 count^2) and white noise fit that model; residuals that are
correlated in time (a plant effect the model does not have) make these errors too small. The cost is also rough
(the friction's switching): :func:`.estimator.restarted` measures that optimization floor and adds it.

**Identifiability**: a parameter whose log-factor's standard error exceeds :data:`IDENTIFIABLE_RELATIVE_SIGMA`
is not identifiable from these experiments (its direction lies near the null space of J_w: a small singular
value). Such parameters are taken out one at a time (:func:`unidentifiable`), in the order of
:data:`FIX_FIRST` where several qualify (the value a datasheet gives well, or that barely acts, goes first), and
keep the draft's value; the rest are fitted with them held.
"""

from __future__ import annotations

import numpy as np

#: the largest 1-sigma relative standard error (of ln value) of a parameter reported as identified: 25 %, the
#: uncertainty a rough draft value already has
IDENTIFIABLE_RELATIVE_SIGMA = 0.25
#: where several parameters are not identifiable, the one first in this order is held at its draft value first:
#: the inductance (its pole is far above the sample rate), the gear stiffness and the plate inertia (they act
#: through the fast plate mode), the viscous terms (small beside the back-EMF damping k_t k_m / R_m), the plate's
#: Coulomb level (in free space only T_cm + T_ca / N_g acts), then the torque constant (with R_m, only p = k_t /
#: R_m acts when no current is logged; R_m is the one the winding's temperature moves)
FIX_FIRST: tuple[str, ...] = ("L_m", "k_a", "J_a", "b_viscous_a", "b_viscous_m", "T_coulomb_a", "k_t")
#: singular values below this fraction of the largest count as zero in the pseudo-inverse
RCOND = 1e-10


def covariance(jacobian: np.ndarray) -> np.ndarray:
    """(J^T J)^-1 by the SVD; a direction with a zero singular value gets an infinite variance."""
    n = jacobian.shape[1]
    if n == 0:
        return np.zeros((0, 0))
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    keep = singular > RCOND * max(singular.max(initial=0.0), np.finfo(float).tiny)
    cov = (vt[keep].T / singular[keep] ** 2) @ vt[keep]
    if not keep.all():  # the null directions: infinite variance along them
        null = vt[~keep]
        weight = np.sum(null**2, axis=0)
        cov[np.diag_indices(n)] = np.where(weight > 1e-12, np.inf, np.diag(cov))
    return cov


def standard_errors(jacobian: np.ndarray) -> np.ndarray:
    return np.sqrt(np.diag(covariance(jacobian)))


def correlation(cov: np.ndarray) -> np.ndarray:
    sigma = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        result = cov / np.outer(sigma, sigma)
    result[~np.isfinite(result)] = np.nan
    np.fill_diagonal(result, 1.0)
    return result


def singular_values(jacobian: np.ndarray) -> np.ndarray:
    return np.linalg.svd(jacobian, compute_uv=False) if jacobian.size else np.zeros(0)


def unidentifiable(jacobian: np.ndarray, fields: tuple[str, ...],
                   threshold: float = IDENTIFIABLE_RELATIVE_SIGMA) -> dict[str, float]:
    """The parameters to hold at their draft values, each with its relative standard error when it was taken out:
    repeatedly, of those above ``threshold``, the first in :data:`FIX_FIRST`, else the least certain."""
    free = list(range(len(fields)))
    held: dict[str, float] = {}
    while free:
        sigma = standard_errors(jacobian[:, free])
        bad = [(index, s) for index, s in zip(free, sigma, strict=True) if not s <= threshold]
        if not bad:
            break
        ranked = [item for name in FIX_FIRST for item in bad if fields[item[0]] == name]
        index, s = ranked[0] if ranked else max(bad, key=lambda item: item[1])
        held[fields[index]] = float(s)
        free.remove(index)
    return held
