"""The RK4 step of the plant (1)-(10) over a batch of units: the compiled block plant through ctypes, used only if
it gives CasADi's virtual machine's numbers bit for bit (:func:`_agrees`), else the virtual machine mapped over
the columns (``Function.map``, serial)."""

from __future__ import annotations

import ctypes
import os
import shutil
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from seca.simulation.batch.library import lanes_library
from seca.simulation.plant import PlantParameters, _step_function


class _LanesStep:
    """The compiled block plant through ctypes: step(x (6, m), u (m,), h (m,), par (P, m)) -> x (6, m)."""

    def __init__(self, library: Any) -> None:
        self._library = library
        self._function = library.seca_plant_lanes
        pointer = ctypes.POINTER(ctypes.c_double)
        self._function.argtypes = [ctypes.c_long, pointer, pointer, pointer, pointer, pointer]
        self._pointer = pointer

    def __call__(self, state: np.ndarray, voltage: np.ndarray, h: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (state, voltage, h, vectors)]
        out = np.empty((6, state.shape[1]))
        self._function(state.shape[1], *(a.ctypes.data_as(self._pointer) for a in (*arrays, out)))
        return out


class _MappedStep:
    """CasADi's virtual machine over the columns (``Function.map``, serial), the same call signature."""

    def __init__(self, substeps: int) -> None:
        self.substeps = substeps

    def __call__(self, state: np.ndarray, voltage: np.ndarray, h: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        step = mapped_step(self.substeps, state.shape[1])
        return np.asarray(step(state, voltage[None, :], h[None, :], vectors))


@cache
def compiled_step(substeps: int) -> Any:
    """The RK4 step of :mod:`seca.simulation.plant` for a batch of units: CasADi's C of ``_step_function``
    (:func:`lanes_source`) built as a shared library (:func:`lanes_library`: kept in seca's private cache,
    rebuilt where its check fails) and loaded with ctypes, 4x faster than CasADi's virtual machine here (AVX-512,
    8 units a block). Used only if it gives the virtual machine's numbers bit for bit on a test batch
    (:func:`_agrees`); the virtual machine otherwise, without a C compiler, or with ``SECA_SWEEP_PLANT=casadi``."""

    machine = _MappedStep(substeps)
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None or os.environ.get("SECA_SWEEP_PLANT") == "casadi":
        return machine
    try:
        library = lanes_library(_step_function(substeps), compiler)
        compiled = None if library is None else _LanesStep(ctypes.CDLL(str(library)))
    except (OSError, ValueError):
        return machine
    return compiled if compiled is not None and _agrees(compiled, machine) else machine


def _agrees(compiled: Any, machine: Any, units: int = 64) -> bool:
    """Bit-for-bit agreement of two batch plant steps on a spread of states, voltages and plants (seeded), the
    resting state (exact zeros: the ties of fmax/fmin and sign) included."""
    generator = np.random.default_rng(0)
    state = generator.normal(0.0, 1.0, (6, units)) * np.array([[5.0], [3.0], [100.0], [0.01], [0.5], [30.0]])
    state[5] += 25.0
    state[:, :4] = 0.0
    state[5, :4] = 25.0
    vectors = np.column_stack([PlantParameters({"R_m": 0.6, "L_m": 3e-4, "k_m": 0.05, "k_t": 0.05, "J_m": 8e-5,
                                                "T_coulomb_m": 0.02, "T_static_m": 0.026, "b_viscous_m": 1e-5,
                                                "N_g": 250.0, "k_a": 1.5e4, "J_a": 0.02, "T_coulomb_a": 2.0,
                                                "T_static_a": 2.6, "b_viscous_a": 0.05, "beta": 0.058,
                                                "k_p": 4e6, "gap": 2e-3, "R_c": 0.1, "mu": 0.3,
                                                "hysteresis": 0.2, "omega_stick_m": 4.0, "omega_stick_a": 0.8,
                                                "d_torque": 0.01, "V_deadtime": 0.24, "i_deadtime": 0.2,
                                                "i_max": 15.0, "tau_current": 1e-4, "alpha_cu": 0.0039,
                                                "backlash": 8.7e-4, "gear_forward_loss": 0.11,
                                                "gear_back_loss": 0.2, "cushion_progression": 0.4,
                                                "cushion_compression": 4e-4, "k_stop": 4e7,
                                                "solid_compression": 2e-3}).vector()] * units)
    voltage = generator.uniform(-12.0, 12.0, units)
    voltage[:2] = 0.0
    arguments = (state, voltage, np.full(units, 5e-5), vectors)
    first, second = compiled(*arguments), machine(*arguments)
    return bool(np.array_equal(first, second) and np.array_equal(np.signbit(first), np.signbit(second)))


@cache
def mapped_step(substeps: int, units: int) -> ca.Function:
    """The RK4 step of :mod:`seca.simulation.plant` over ``units`` columns in CasADi's virtual machine (map,
    serial: Dask's workers are the parallelism)."""
    return _step_function(substeps).map(units, "serial")
