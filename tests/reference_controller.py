"""An independent 50-digit reference of one controller step, composed from the symbolic stages.

The control flow (fault rejection, gates, commit) is written here from the specification in
seca.derivation.controller and SPEC §3, not from the templates; the arithmetic is the registered SymPy
expressions evaluated with mpmath. The tests compare the generated C and NumPy steps with it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mpmath
import sympy as sp

from seca.derivation import controller, exports

STATE_PREFIX = "state_"
MODE_SLIP_READY, MODE_ENGAGE = 1, 2


@dataclass
class ReferenceState:
    values: dict[str, mpmath.mpf]
    mode: int = 0
    fault_count: int = 0
    started: bool = False
    variant: str = "asmc_dob"
    # the safety layer (docs/controller.md, "Safety layer")
    still_count: int = 0
    frozen_count: int = 0
    u_anchor: mpmath.mpf = field(default_factory=lambda: mpmath.mpf(0))
    open_count: int = 0
    latched: bool = False
    trace: dict[str, mpmath.mpf] = field(default_factory=dict)


class ReferenceController:
    def __init__(self, params: object, digits: int = 50) -> None:
        mpmath.mp.dps = digits
        self.params = {name: mpmath.mpf(getattr(params, name)) for name in exports.parameter_symbols()}
        self.stages = []
        for stage in controller.discrete_stages():
            for name, expression in stage.outputs:
                variables = sorted(expression.free_symbols, key=str)
                function = sp.lambdify(variables, expression, modules="mpmath")
                self.stages.append((stage.name, name, [v.name for v in variables], function))

    def initial_state(self, variant: str = "asmc_dob") -> ReferenceState:
        p = self.params
        values = {name: mpmath.mpf(0) for name in controller.STATE_FIELDS}
        values.update(r_hat=p["r_0"], mu_hat=p["mu_0"], phi1_hat=p["phi1_0"], phi2_hat=p["phi2_0"])
        return ReferenceState(values=values, variant=variant)

    def _safe(self, st: ReferenceState) -> mpmath.mpf:
        """The safe state: -v_open for open_samples samples, then 0 V; the motion monitor restarts."""
        st.still_count = st.frozen_count = 0
        st.open_count = min(st.open_count + 1, 0xFFFF)
        st.values["u_prev"] = -self.params["v_open"] if st.open_count <= self.params["open_samples"] else mpmath.mpf(0)
        return st.values["u_prev"]

    def _reject(self, st: ReferenceState) -> mpmath.mpf:
        st.still_count = st.frozen_count = 0
        st.fault_count = min(st.fault_count + 1, 0xFFFF)
        if st.fault_count > self.params["fault_hold_samples"]:
            return self._safe(st)
        return st.values["u_prev"]

    def _frozen(self, st: ReferenceState, theta_m: float, u: mpmath.mpf) -> bool:
        """No count change for frozen_samples samples while the held voltage is more than v_frozen from the one
        chosen at the first sample of the rest."""
        if abs(mpmath.mpf(theta_m) - st.values["theta_prev"]) >= self.params["encoder_resolution"] / 2:
            st.still_count = st.frozen_count = 0
            return False
        if st.still_count == 0:
            st.u_anchor = u
        elif abs(st.values["u_prev"] - st.u_anchor) > self.params["v_frozen"]:
            st.frozen_count = min(st.frozen_count + 1, 0xFFFF)
        else:
            st.frozen_count = 0
        st.still_count = min(st.still_count + 1, 0xFFFF)
        return st.frozen_count >= self.params["frozen_samples"]

    def step(self, st: ReferenceState, theta_m: float, theta_md: float, dtheta_md: float,
             ddtheta_md: float) -> mpmath.mpf:
        inputs = [theta_m, theta_md, dtheta_md, ddtheta_md]
        if st.latched:
            return self._safe(st)
        if not all(mpmath.isfinite(mpmath.mpf(x)) for x in inputs):
            return self._reject(st)
        if not st.started:
            st.values["theta_prev"] = mpmath.mpf(theta_m)
        elapsed = mpmath.mpf(st.fault_count + 1)
        if not abs(mpmath.mpf(theta_m) - st.values["theta_prev"]) <= self.params["jump_max"] * elapsed:
            return self._reject(st)
        locals_ = {name: mpmath.mpf(value) for name, value in zip(
            ("theta_m", "theta_md", "dtheta_md", "ddtheta_md"), inputs, strict=True)}
        locals_.update(elapsed=elapsed, model_on=mpmath.mpf(st.variant != "pd"),
                       dob_on=mpmath.mpf(st.variant == "asmc_dob"))
        adapt_on = st.variant in ("asmc_dob", "asmc")
        for stage_name, name, variables, function in self.stages:
            if stage_name == "adaptation" and "adapt_gate" not in locals_:
                saturated = locals_["u_star"] != locals_["u"]
                locals_["adapt_gate"] = mpmath.mpf(adapt_on and not saturated)
                locals_["engage_gate"] = locals_["adapt_gate"] if st.mode == MODE_ENGAGE else mpmath.mpf(0)
                locals_["offset_gate"] = locals_["adapt_gate"] if st.mode == MODE_SLIP_READY else mpmath.mpf(0)
            arguments = [self._value(v, locals_, st) for v in variables]
            locals_[name] = function(*arguments)
        commit = {"theta_prev": "theta_m", "omega_hat": "omega_hat", "r_hat": "r_hat_new", "mu_hat": "mu_hat_new",
                  "phi1_hat": "phi1_hat_new", "phi2_hat": "phi2_hat_new", "phi0_hat": "phi0_hat_new",
                  "d_hat": "d_hat_new",
                  "omega_f": "omega_f_new", "g_f": "g_f_new", "theta_c_f": "theta_c_f_new",
                  "s_omega_f": "s_omega_f_new", "u_prev": "u", "u_prev2": "u_prev_held",
                  "u_path": "u_path_new",
                  "theta_c_path": "theta_c_path_new", "v_prev": "v_raw", "s_omega_path": "s_omega_path_new",
                  "z": "z"}
        if not all(mpmath.isfinite(locals_[local]) for local in ("u_star", *commit.values())):
            return self._reject(st)
        frozen = self._frozen(st, theta_m, locals_["u"])
        for state_field, local in commit.items():
            st.values[state_field] = locals_[local]
        st.fault_count, st.started, st.trace, st.open_count = 0, True, locals_, 0
        if frozen:
            st.latched = True
            return self._safe(st)
        return locals_["u"]

    def _value(self, name: str, locals_: dict, st: ReferenceState) -> mpmath.mpf:
        if name.startswith(STATE_PREFIX):
            return st.values[name[len(STATE_PREFIX):]]
        if name in locals_:
            return locals_[name]
        return self.params[name]
