"""The batched controller's parameters: the ``Params`` ``seca generate`` writes into a unit's generated module
(the unit's hardware values, the default gains and the derived constants exactly as ``seca generate`` computes
them), stacked into one ``Params`` of arrays over the units, which every stage of the batch NumPy controller
(``Controller(params, batch=N)``, the control law (20)-(33)) broadcasts; and a backend-like view of one unit."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from seca.audit.rules import validate
from seca.codegen.context import parameter_values
from seca.derivation.defaults import parse_hardware
from seca.derivation.safety import COUNT_CONSTANTS
from seca.pipeline.generate import audit_verdict


def unit_params(module: Any, hardware_text: str, audit: bool = True) -> Any:
    """The ``Params`` ``seca generate`` writes into the unit's generated module, from its hardware text:
    :func:`seca.derivation.defaults.parse_hardware` (per-key rules, default gains), the physical rules of ``seca
    validate``, with ``audit`` the hardware-dependent proof obligations (``seca generate``'s gate, about 0.2 s a unit),
    and the derived constants of :func:`seca.codegen.context.parameter_values`; counts as ints, as the template prints
    them. Raises :class:`HardwareError` or ``AuditFailedError`` where ``seca generate`` would refuse the unit."""

    hardware = parse_hardware(hardware_text, "unit.toml")
    validate(hardware).raise_for_failures()
    if audit:
        audit_verdict(hardware, unaudited=False)
    values = parameter_values(hardware)
    fields = {f.name for f in dataclasses.fields(module.Params)}
    return module.Params(**{name: int(value) if name in COUNT_CONSTANTS else float(value)
                            for name, value in values.items() if name in fields})


def stacked_params(module: Any, params: Sequence[Any]) -> Any:
    """One ``Params`` whose fields are arrays over the units (the batch controller broadcasts them); the shared
    object itself when every unit has the same."""
    if all(p is params[0] for p in params):
        return params[0]
    return module.Params(**{f.name: np.array([getattr(p, f.name) for p in params])
                            for f in dataclasses.fields(module.Params)})


def module_view(module: Any, params: Any) -> SimpleNamespace:
    """A backend-like view of the unit's generated module: the nominal module's functions with the unit's
    ``Params`` as their default (what the unit's own module does), for :func:`force_limit` and the references."""
    names = ("reaction_stiffness", "normal_force_gain", "motor_angle_for_force", "mu_from_reaction_stiffness")
    functions = {name: _bound(getattr(module, name), params) for name in names}
    return SimpleNamespace(params=params, module=SimpleNamespace(**functions, Params=module.Params))


def _bound(function: Any, params: Any) -> Any:
    def call(*arguments: Any) -> Any:
        return function(*arguments, params=params)

    return call
