"""WinchFriction: the winch friction torques of eq. 10, tau_f = F_v q_dot + F_s tanh(mu q_dot)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from .. import _kernels


def _per_winch(name: str, value, m: int) -> np.ndarray:
    a = np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy() if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    if a.shape != (m,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: {np.asarray(value).tolist()} given; {m} finite values >= 0 required")
    return a


class _StackedFriction(LeafSystem):
    """One output ``friction`` (2m): [tau_f, d tau_f / d q_dot] of ``motor_speeds``."""

    def __init__(self, owner: "WinchFriction", num_cables: int):
        super().__init__()
        self.set_name("torque_and_slope")
        self._owner = owner
        port = self.DeclareVectorInputPort("motor_speeds", num_cables)
        self._port = port
        tickets = {port.ticket()}
        if owner.drift_per_s:
            tickets.add(self.time_ticket())
        self.DeclareVectorOutputPort("friction", 2 * num_cables, self._calc,
                                     prerequisites_of_calc=tickets)

    def _calc(self, context, output):
        o = self._owner
        qdot = self._port.Eval(context)
        out = output.get_mutable_value()
        _kernels.friction_into(qdot, o._viscous, o._dry, o.mu, out)
        if o.drift_per_s:
            out *= o.scale(context.get_time())


class WinchFriction(Diagram):
    """The true winch friction of eq. 10, per winch.

    Input port ``motor_speeds`` (m). Output ports ``friction_torque`` (m) and
    ``friction_slope`` (m) = d tau_f / d q_dot, which the discrete CdprPlant uses to treat the
    stiff dry-friction term implicitly.

    ``drift_per_s`` (a fault, `faults.FaultConfig.friction_drift_per_s`): both coefficients
    scale as max(0, 1 + drift_per_s t); the outputs then also depend on time. 0: constant.

    Both are computed in ONE Python output port (one compiled call, `_kernels.friction_into`:
    `dynamics.friction_torque` and `dynamics.friction_slope` with one tanh each) and split by Drake's C++ Demultiplexer: a Python output
    callback costs ~3 us, more than the arithmetic.
    """

    def __init__(self, num_cables: int, *, viscous, dry, mu: float = 1000.0,
                 drift_per_s: float = 0.0, name: str = "winch_friction"):
        super().__init__()
        if not (np.isfinite(mu) and mu > 0):
            raise ValueError(f"mu: {mu!r} given; a positive number required (the paper uses 1000)")
        self.viscous = _per_winch("viscous", viscous, num_cables)
        self.dry = _per_winch("dry", dry, num_cables)
        self._viscous = _kernels.as_f64(self.viscous.copy())
        self._dry = _kernels.as_f64(self.dry.copy())
        self.mu = float(mu)
        if not np.isfinite(drift_per_s):
            raise ValueError(f"drift_per_s: {drift_per_s!r} given; a finite rate [1/s] required")
        self.drift_per_s = float(drift_per_s)
        builder = DiagramBuilder()
        stacked = builder.AddSystem(_StackedFriction(self, num_cables))
        split = builder.AddNamedSystem("split", Demultiplexer([num_cables, num_cables]))
        builder.Connect(stacked.get_output_port(), split.get_input_port())
        builder.ExportInput(stacked.get_input_port(), "motor_speeds")
        builder.ExportOutput(split.get_output_port(0), "friction_torque")
        builder.ExportOutput(split.get_output_port(1), "friction_slope")
        builder.BuildInto(self)
        self.set_name(name)

    def scale(self, t: float) -> float:
        """The factor of both coefficients at time t (1 without drift)."""
        return max(0.0, 1.0 + self.drift_per_s * t) if self.drift_per_s else 1.0
