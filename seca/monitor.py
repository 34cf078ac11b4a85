"""The Lyapunov monitor of `seca simulate --monitor`: the generated V (34) and its bound -K z^2 (37) along a run.

Per sample the monitor checks the discrete form of (37), V(k+1) - V(k) <= T_s (-K z_k^2), with the truth the
simulation knows: r = r(mu_true) (19d), phi_1 = the plant's lumped Coulomb friction, phi_2' = q + the plant's
lumped viscous friction. The continuous-time theorem assumes no saturation, exact speed, the sign law and d = 0;
where the sampled, quantized, saturated loop breaks the bound the monitor names the likely cause: ``saturation``
(|u| = V_max), ``contact`` (the plate touched or left the disks within the last 50 ms: the impact is beyond the
DOB band, the paper's Fig. 8(d)), ``mode change`` (within 50 ms), else ``mismatch or sampling``: the theorem's
d = 0 broken by the plant's friction and parameter mismatch, or quantization, the speed estimate's lag, the
boundary layer, a step in the reference's acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CAUSE_WINDOW_S = 0.05
CAUSES = ("saturation", "contact", "mode change", "mismatch or sampling")


@dataclass
class Monitor:
    module: object
    truth: object
    sample_time: float
    v_max: float
    values: list[float] = field(default_factory=list)
    bounds: list[float] = field(default_factory=list)
    voltages: list[float] = field(default_factory=list)
    contact: list[bool] = field(default_factory=list)
    modes: list[int] = field(default_factory=list)

    def record(self, controller: object, voltage: float, in_contact: bool, mode: int) -> None:
        self.values.append(float(self.module.lyapunov_V(controller, self.truth)))
        self.bounds.append(float(self.module.lyapunov_V_bound(controller)))
        self.voltages.append(voltage)
        self.contact.append(in_contact)
        self.modes.append(mode)

    def summary(self, time: np.ndarray) -> dict[str, object]:
        values, bounds = np.array(self.values), np.array(self.bounds)
        excess = np.diff(values) - self.sample_time * bounds[1:]
        violated = excess > 1e-12 * max(abs(values[0]), 1e-30)
        causes = [self._cause(k + 1) for k in np.flatnonzero(violated)]
        counts = {cause: causes.count(cause) for cause in CAUSES}
        worst = int(np.argmax(excess)) if len(excess) else 0
        return {
            "samples": len(excess),
            "bound_holds_fraction": float(1 - violated.mean()) if len(excess) else 1.0,
            "worst_violation": float(max(excess.max(), 0.0)) if len(excess) else 0.0,
            "worst_time_s": float(time[worst + 1]) if len(excess) else 0.0,
            "worst_cause": self._cause(worst + 1) if len(excess) and excess[worst] > 0 else None,
            "violations_by_cause": counts,
            "V_start": float(values[0]), "V_end": float(values[-1]),
        }

    def _cause(self, k: int) -> str:
        window = max(1, round(CAUSE_WINDOW_S / self.sample_time))
        start = max(0, k - window)
        if abs(self.voltages[k]) >= self.v_max * (1 - 1e-12):
            return "saturation"
        if len(set(self.contact[start:k + 1])) > 1:
            return "contact"
        if len(set(self.modes[start:k + 1])) > 1:
            return "mode change"
        return "mismatch or sampling"
