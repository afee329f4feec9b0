"""WinchFriction: the winch friction torques of eq. 10, tau_f = F_v q_dot + F_s tanh(mu q_dot)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .. import _kernels, dynamics
from ..dynamics import FRICTION_MU
from ..model import per_cable
from .ports import port_getters


@port_getters(inputs=("motor_speeds",), outputs=("friction",))
class WinchFriction(LeafSystem):
    """The true winch friction of eq. 10, per winch.

    Input port ``motor_speeds`` (m). Output port ``friction`` (2m): [tau_f; d tau_f / d q_dot],
    the torques and their slope, which the discrete CdprPlant uses to treat the stiff
    dry-friction term implicitly. One port for both, computed by one compiled call
    (`_kernels.friction_into`: `dynamics.friction_torque` and `dynamics.friction_slope` with one
    tanh each): the plant reads it at 2 kHz, and each port read costs more than the arithmetic.

    ``drift_per_s`` (a fault, `config.faults.FaultConfig.friction_drift_per_s`): both coefficients
    scale as max(0, 1 + drift_per_s t); the output then also depends on time. 0: constant.
    """

    def __init__(self, num_cables: int, *, viscous, dry, mu: float = FRICTION_MU,
                 drift_per_s: float = 0.0, name: str = "winch_friction"):
        super().__init__()
        dynamics.check_friction_mu(mu)
        self.viscous = per_cable("viscous", viscous, num_cables)
        self.dry = per_cable("dry", dry, num_cables)
        self._viscous = _kernels.as_f64(self.viscous.copy())
        self._dry = _kernels.as_f64(self.dry.copy())
        self.mu = float(mu)
        if not np.isfinite(drift_per_s):
            raise ValueError(f"drift_per_s: {drift_per_s!r} given; a finite rate [1/s] required")
        self.drift_per_s = float(drift_per_s)
        self.set_name(name)
        self._port = self.DeclareVectorInputPort("motor_speeds", num_cables)
        tickets = {self._port.ticket()}
        if self.drift_per_s:
            tickets.add(self.time_ticket())
        self.DeclareVectorOutputPort("friction", 2 * num_cables, self._calc,
                                     prerequisites_of_calc=tickets)

    def scale(self, t: float) -> float:
        """The factor of both coefficients at time t (1 without drift)."""
        return max(0.0, 1.0 + self.drift_per_s * t) if self.drift_per_s else 1.0

    def _calc(self, context, output):
        out = output.get_mutable_value()
        _kernels.friction_into(self._port.Eval(context), self._viscous, self._dry, self.mu, out)
        if self.drift_per_s:
            out *= self.scale(context.get_time())
