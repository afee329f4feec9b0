"""WinchFriction: the winch friction torques of eq. 10, tau_f = F_v q_dot + F_s tanh(mu q_dot)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .. import dynamics


def _per_winch(name: str, value, m: int) -> np.ndarray:
    a = np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy() if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    if a.shape != (m,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: {np.asarray(value).tolist()} given; {m} finite values >= 0 required")
    return a


class WinchFriction(LeafSystem):
    """The true winch friction of eq. 10, per winch.

    Input port ``motor_speeds`` (m). Output ports ``friction_torque`` (m) and
    ``friction_slope`` (m) = d tau_f / d q_dot, which the discrete CdprPlant uses to treat the
    stiff dry-friction term implicitly.

    ``drift_per_s`` (a fault, `faults.FaultConfig.friction_drift_per_s`): both coefficients
    scale as max(0, 1 + drift_per_s t); the outputs then also depend on time. 0: constant.
    """

    def __init__(self, num_cables: int, *, viscous, dry, mu: float = 1000.0,
                 drift_per_s: float = 0.0, name: str = "winch_friction"):
        super().__init__()
        self.set_name(name)
        if not (np.isfinite(mu) and mu > 0):
            raise ValueError(f"mu: {mu!r} given; a positive number required (the paper uses 1000)")
        self.viscous = _per_winch("viscous", viscous, num_cables)
        self.dry = _per_winch("dry", dry, num_cables)
        self.mu = float(mu)
        if not np.isfinite(drift_per_s):
            raise ValueError(f"drift_per_s: {drift_per_s!r} given; a finite rate [1/s] required")
        self.drift_per_s = float(drift_per_s)
        port = self.DeclareVectorInputPort("motor_speeds", num_cables)
        tickets = {port.ticket()}
        if self.drift_per_s:
            tickets.add(self.time_ticket())
        self.DeclareVectorOutputPort("friction_torque", num_cables, self._calc_torque,
                                     prerequisites_of_calc=tickets)
        self.DeclareVectorOutputPort("friction_slope", num_cables, self._calc_slope,
                                     prerequisites_of_calc=tickets)

    def scale(self, t: float) -> float:
        """The factor of both coefficients at time t (1 without drift)."""
        return max(0.0, 1.0 + self.drift_per_s * t) if self.drift_per_s else 1.0

    def _calc_torque(self, context, out):
        qdot = self.get_input_port(0).Eval(context)
        torque = dynamics.friction_torque(qdot, self.viscous, self.dry, self.mu)
        out.SetFromVector(torque * self.scale(context.get_time()) if self.drift_per_s else torque)

    def _calc_slope(self, context, out):
        qdot = self.get_input_port(0).Eval(context)
        slope = dynamics.friction_slope(qdot, self.viscous, self.dry, self.mu)
        out.SetFromVector(slope * self.scale(context.get_time()) if self.drift_per_s else slope)
