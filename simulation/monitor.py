"""The Lyapunov monitor of `seca simulate --monitor`: the generated V (34) and its bound -K z^2 (37) along a run.

Per sample the monitor checks the discrete form of (37), V(k+1) - V(k) <= T_s (-K z_k^2), with the truth the
simulation knows: r = r(mu_true) (19d), phi_1 = the plant's lumped Coulomb friction, phi_2' = q + the plant's
lumped viscous friction. The continuous-time theorem assumes no saturation, exact speed, the sign law and d = 0;
where the sampled, quantized, saturated loop breaks the bound the monitor names the likely cause: ``saturation``
(|u| = V_max), ``contact`` (the plate touched or left the disks within the last 50 ms: the impact is beyond the
DOB band, the paper's Fig. 8(d)), ``mode change`` (within 50 ms), else ``mismatch or sampling``: the theorem's
d = 0 broken by the plant's friction and parameter mismatch, or quantization, the speed estimate's lag, the
boundary layer, a step in the reference's acceleration.

It also states the slack the implementation introduces, estimated per sample, and reports the fraction of
samples where the bound holds within it:

- quantization: the speed estimate is off by up to one encoder count per sample, dz = res / T_s, so V computed
  from z is off by up to J_bar |z| dz + J_bar dz^2 / 2 at each end of the increment;
- boundary layer (29): inside it M z sat(z) < M |z|, and the high-frequency disturbance D = |p d_h| (the gains'
  estimate) is no longer dominated: T_s max(0, D |z| - M z sat(z));
- saturation: no slack can be stated (the law is not applied); those samples are counted apart.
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
    slack_parameters: dict[str, float] = field(default_factory=dict)
    values: list[float] = field(default_factory=list)
    z: list[float] = field(default_factory=list)
    bounds: list[float] = field(default_factory=list)
    voltages: list[float] = field(default_factory=list)
    contact: list[bool] = field(default_factory=list)
    modes: list[int] = field(default_factory=list)

    def record(self, controller: object, voltage: float, in_contact: bool, mode: int) -> None:
        self.values.append(float(self.module.lyapunov_V(controller, self.truth)))
        self.z.append(float(controller.state.z))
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
        slack = self.slack()[1:] if self.slack_parameters else np.zeros_like(excess)
        saturated = np.abs(np.array(self.voltages[1:])) >= self.v_max * (1 - 1e-12)
        within = (excess <= slack) | saturated
        return {
            "bound_holds_within_slack_fraction": float(within.mean()) if len(excess) else 1.0,
            "saturated_fraction": float(saturated.mean()) if len(excess) else 0.0,
            "samples": len(excess),
            "bound_holds_fraction": float(1 - violated.mean()) if len(excess) else 1.0,
            "worst_violation": float(max(excess.max(), 0.0)) if len(excess) else 0.0,
            "worst_time_s": float(time[worst + 1]) if len(excess) else 0.0,
            "worst_cause": self._cause(worst + 1) if len(excess) and excess[worst] > 0 else None,
            "violations_by_cause": counts,
            "V_start": float(values[0]), "V_end": float(values[-1]),
        }

    def slack(self) -> np.ndarray:
        """Per-sample slack of the increment (J): quantization of z and the boundary layer (module docstring)."""
        s = self.slack_parameters
        z = np.abs(np.array(self.z))
        dz = s["encoder_resolution"] / s["T_s"]
        quantization = 2 * (s["J_m_bar"] * z * dz + s["J_m_bar"] * dz**2 / 2)
        inside = z <= s["sigma"]
        sat_times_z = np.where(inside, z**2 / (s["sigma"] + s["delta"]), z**2 / (z + s["delta"]))
        boundary = s["T_s"] * np.maximum(0.0, s["D"] * z - s["M"] * sat_times_z)
        return quantization + boundary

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
