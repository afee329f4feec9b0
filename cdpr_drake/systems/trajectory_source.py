"""TrajectorySource: the desired trajectory in both spaces, x_d and q_d (eq. 1, 3, 4).

Its one output, ``desired`` (`layouts.desired_layout`), stacks the five references every
controller reads: x_d = [x y z phi theta psi], x_dot_d = [p_dot; omega], x_ddot_d =
[p_ddot; omega_dot], q_d = (l0 - l(x_d)) / r (eq. 1-2) and q_dot_d = -J(x_d) x_dot_d / r
(eq. 3). One port rather than five, as Drake's own controllers take one ``desired_state``:
the vector is read at 2 kHz, and each port a controller reads costs it a call into Drake
(more than the arithmetic behind it: benchmarks/drake_call_costs.py).
"""

from __future__ import annotations

from pydrake.systems.framework import LeafSystem

from .. import _kernels, layouts
from ..model import CdprModel
from ..trajectory import Trajectory
from .ports import port_getters


@port_getters(outputs=("desired",))
class TrajectorySource(LeafSystem):
    """Desired platform motion and the matching motor motion, as functions of time.

    Output port ``desired`` (`layouts.desired_layout`): [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d],
    computed in one compiled call per time (`_kernels.desired_into`: the trajectory's segment
    and the joint references); it depends on time only, so one evaluation per time serves
    every reader.
    """

    def __init__(self, model: CdprModel, trajectory: Trajectory, *, name: str = "trajectory"):
        super().__init__()
        if not isinstance(model, CdprModel):
            raise ValueError(f"model: {type(model).__name__} given; a CdprModel required")
        if not isinstance(trajectory, Trajectory):
            raise ValueError(f"trajectory: {type(trajectory).__name__} given; a Trajectory "
                             "required")
        self.set_name(name)
        self._model = model
        self._trajectory = trajectory
        self._segments = trajectory.segments()
        f64 = _kernels.as_f64
        self._b, self._a = f64(model.attachment_points), f64(model.exit_points)
        self._l0, self._r = f64(model.reference_lengths), f64(model.winch_ratios)
        layout = layouts.desired_layout(model.num_cables)
        self._rows = layout.offsets(layouts.DESIRED_FIELDS)
        self.DeclareVectorOutputPort("desired", layout.size, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def trajectory(self) -> Trajectory:
        return self._trajectory

    def _calc(self, context, output):
        times, poses, deltas, rotates = self._segments
        _kernels.desired_into(times, poses, deltas, rotates, context.get_time(), self._b, self._a,
                              self._l0, self._r, self._rows, output.get_mutable_value())
