"""TrajectorySource: the desired trajectory in both spaces, x_d and q_d (eq. 1, 3, 4)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from .. import kinematics
from ..model import CdprModel
from ..trajectory import Trajectory


class TrajectorySource(LeafSystem):
    """Desired platform motion and the matching motor motion, as functions of time.

    Output ports: ``pose_desired`` (6) x_d; ``twist_desired`` (6) [p_dot; omega];
    ``accel_desired`` (6) [p_ddot; omega_dot]; ``q_desired`` (m) q_d = (l0 - l(x_d)) / r
    (eq. 1-2); ``qdot_desired`` (m) q_dot_d = -J(x_d) twist_d / r (eq. 3).

    All five are computed together in one cache entry that depends on time only, so one
    evaluation per time serves every port and every reader.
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
        m = model.num_cables
        # Layout of the cached vector: pose, twist, accel (6 each), then q_d and q_dot_d (m each).
        size = 18 + 2 * m
        self._desired = self.DeclareCacheEntry(
            "desired trajectory in both spaces",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(size)), calc=self._calc),
            prerequisites_of_calc={self.time_ticket()})
        tickets = {self._desired.ticket()}
        for port_name, start, stop in (("pose_desired", 0, 6), ("twist_desired", 6, 12),
                                       ("accel_desired", 12, 18), ("q_desired", 18, 18 + m),
                                       ("qdot_desired", 18 + m, size)):
            self.DeclareVectorOutputPort(port_name, stop - start, self._slice(start, stop),
                                         prerequisites_of_calc=tickets)

    @property
    def trajectory(self) -> Trajectory:
        return self._trajectory

    def _calc(self, context, value):
        pose, twist, accel = self._trajectory.evaluate(context.get_time())
        geometry = kinematics.cable_geometry(self._model, pose)
        m = self._model.num_cables
        out = value.get_mutable_value()
        out[0:6] = pose
        out[6:12] = twist
        out[12:18] = accel
        out[18:18 + m] = kinematics.motor_angles(self._model, geometry.lengths)
        out[18 + m:] = -(geometry.jacobian @ twist) / self._model.winch_ratios

    def _slice(self, start: int, stop: int):
        def calc(context, output):
            output.SetFromVector(self._desired.Eval(context)[start:stop])
        return calc
