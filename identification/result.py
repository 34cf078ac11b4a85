"""What a fit found: each hardware value's estimate and sigma (or why it kept the draft's), the residuals and the
lumped parameters of the reduced model; what :mod:`.identified_file` turns into the identified file and
:mod:`.report` into the report."""

from __future__ import annotations

from dataclasses import dataclass

from .estimator import Fit
from .model import Record


@dataclass
class Estimate:
    """One hardware value after the fit: identified (estimate, sigma) or held at the draft (``held`` says why)."""

    key: str
    field: str
    draft: float
    value: float
    sigma: float | None  # 1 sigma, in SI; None when held
    sigma_bootstrap: float | None = None
    sigma_parts: tuple[float, float] | None = None  # (the Jacobian's, the restarts' spread), in SI
    held: str | None = None  # why it kept the draft's value
    follows: str | None = None  # a tied value: the field it follows


@dataclass
class FitResult:
    draft_values: dict[str, float]
    records: list[Record]
    fit: Fit
    estimates: dict[str, Estimate]  # by field
    rms: dict[tuple[str, str], float]  # (experiment, channel) -> rms residual (counts, A, N)
    derived: dict[str, tuple[float, float]]  # lumped parameters of the reduced model: (value, sigma)

    @property
    def values(self) -> dict[str, float]:
        return {**self.draft_values, **{f: e.value for f, e in self.estimates.items()}}
