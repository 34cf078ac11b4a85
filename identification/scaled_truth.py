"""A hardware file of given values, and a truth that differs from a draft by a stated amount.

The true actuator a virtual rig (:mod:`.rig`) runs is a hardware file: :func:`hardware_toml` writes one for
values in SI by parameter field (every key of :data:`seca.hardware.fields.FIELDS`, the gains left to their
defaults), :func:`scaled_hardware_text` the draft's with the keys a draft may have wrong (:data:`UNCERTAIN_KEYS`)
scaled (docs/identify.md: the truths the plan and the fit are measured on).
"""

from __future__ import annotations

from seca.hardware.fields import FIELDS, SECTIONS

#: the keys a draft may have wrong (scaled by :func:`scaled_hardware_text`): motor, friction, stiffness, inertia,
#: free stroke; the gear ratio, the geometry, the clutch, the drive and the sampling are taken as known
UNCERTAIN_KEYS = ("R_m", "L_m", "k_m", "k_t", "J_m", "T_coulomb_m", "T_static_m", "b_viscous_m", "k_a", "J_a",
                  "T_coulomb_a", "b_viscous_a", "k_p", "gap")


def hardware_toml(values: dict[str, float], comment: str = "") -> str:
    """A hardware file holding ``values`` (SI, by parameter field) for every key of :data:`seca.hardware.file.FIELDS`
    (the gains left to their defaults); numbers as shortest round-trip reprs."""

    lines = [f"# {line}" for line in comment.splitlines()]
    for section in SECTIONS:
        lines += ["", f"[{section}]"]
        lines += [f"{spec.key} = {float(values[spec.field])!r}" for spec in FIELDS if spec.section == section]
    return "\n".join(lines).lstrip("\n") + "\n"


def scaled_hardware_text(values: dict[str, float], factor: float | dict[str, float]) -> str:
    """The hardware file of ``values`` with the :data:`UNCERTAIN_KEYS` multiplied by ``factor`` (one number for
    all, or {field: factor}): a truth that differs from a draft by a stated amount."""
    factors = {key: factor for key in UNCERTAIN_KEYS} if isinstance(factor, int | float) else factor
    scaled = {field: value * factors.get(field, 1.0) for field, value in values.items()}
    return hardware_toml(scaled, f"the draft with {', '.join(f'{k} x {v:g}' for k, v in factors.items())}")
