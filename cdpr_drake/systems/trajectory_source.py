"""TrajectorySource: the desired trajectory in both spaces, x_d and q_d (eq. 1, 3, 4)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer

from .. import _kernels
from ..model import CdprModel
from ..trajectory import Trajectory

#: The output ports, in the order of the stacked vector [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d].
PORTS = ("pose_desired", "twist_desired", "accel_desired", "q_desired", "qdot_desired")


class _StackedTrajectory(LeafSystem):
    """One output ``desired`` (18 + 2m): [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d] at the time."""

    def __init__(self, model: CdprModel, trajectory: Trajectory):
        super().__init__()
        self.set_name("desired")
        self._segments = trajectory.segments()
        f64 = _kernels.as_f64
        self._b, self._a = f64(model.attachment_points), f64(model.exit_points)
        self._l0, self._r = f64(model.reference_lengths), f64(model.winch_ratios)
        m = model.num_cables
        self.DeclareVectorOutputPort("desired", 18 + 2 * m, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        times, poses, deltas, rotates = self._segments
        _kernels.desired_into(times, poses, deltas, rotates, context.get_time(), self._b, self._a,
                              self._l0, self._r, output.get_mutable_value())


class TrajectorySource(Diagram):
    """Desired platform motion and the matching motor motion, as functions of time.

    Output ports: ``pose_desired`` (6) x_d; ``twist_desired`` (6) [p_dot; omega];
    ``accel_desired`` (6) [p_ddot; omega_dot]; ``q_desired`` (m) q_d = (l0 - l(x_d)) / r
    (eq. 1-2); ``qdot_desired`` (m) q_dot_d = -J(x_d) twist_d / r (eq. 3).

    All five are computed together, in ONE Python output port of a leaf system that depends on
    time only (one compiled call per time, `_kernels.desired_into`: the trajectory's segment
    and the joint references), split into the five ports by Drake's C++ Demultiplexer: a Python output
    callback costs ~3 us a port, the split almost nothing. One evaluation per time serves every
    port and every reader.
    """

    def __init__(self, model: CdprModel, trajectory: Trajectory, *, name: str = "trajectory"):
        super().__init__()
        if not isinstance(model, CdprModel):
            raise ValueError(f"model: {type(model).__name__} given; a CdprModel required")
        if not isinstance(trajectory, Trajectory):
            raise ValueError(f"trajectory: {type(trajectory).__name__} given; a Trajectory "
                             "required")
        self._model = model
        self._trajectory = trajectory
        m = model.num_cables
        builder = DiagramBuilder()
        stacked = builder.AddSystem(_StackedTrajectory(model, trajectory))
        split = builder.AddNamedSystem("split", Demultiplexer([6, 6, 6, m, m]))
        builder.Connect(stacked.get_output_port(), split.get_input_port())
        for i, port_name in enumerate(PORTS):
            builder.ExportOutput(split.get_output_port(i), port_name)
        builder.BuildInto(self)
        self.set_name(name)

    @property
    def trajectory(self) -> Trajectory:
        return self._trajectory
