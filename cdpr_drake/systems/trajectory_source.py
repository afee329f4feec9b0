"""TrajectorySource: the desired trajectory in both spaces, x_d and q_d (eq. 1, 3, 4).

Its one output, ``desired`` (18 + 2m), stacks the five references every controller reads:

    part             rows             meaning
    pose_desired     0:6              x_d = [x y z phi theta psi]
    twist_desired    6:12             x_dot_d = [p_dot; omega]
    accel_desired    12:18            x_ddot_d = [p_ddot; omega_dot]
    q_desired        18:18+m          q_d = (l0 - l(x_d)) / r (eq. 1-2)
    qdot_desired     18+m:18+2m       q_dot_d = -J(x_d) x_dot_d / r (eq. 3)

`desired_slices` gives these rows, `stack_desired` builds the vector (tests, pinned contexts).
One port rather than five, as Drake's own controllers take one ``desired_state``: the vector is
read at 2 kHz, and each port a controller reads costs it a call into Drake (~0.6 us, more
than the arithmetic behind it).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .. import _kernels
from ..model import CdprModel
from ..trajectory import Trajectory

#: The parts of ``desired``, in order (module docstring).
PARTS = ("pose_desired", "twist_desired", "accel_desired", "q_desired", "qdot_desired")


def desired_slices(num_cables: int) -> dict:
    """part name -> its rows (a slice) in the ``desired`` vector of a robot with m cables."""
    m = int(num_cables)
    return {"pose_desired": slice(0, 6), "twist_desired": slice(6, 12),
            "accel_desired": slice(12, 18), "q_desired": slice(18, 18 + m),
            "qdot_desired": slice(18 + m, 18 + 2 * m)}


def stack_desired(num_cables: int, **parts) -> np.ndarray:
    """The ``desired`` vector from its parts (keyword names of `PARTS`); missing parts are 0."""
    rows = desired_slices(num_cables)
    out = np.zeros(18 + 2 * int(num_cables))
    for name, value in parts.items():
        if name not in rows:
            raise ValueError(f"{name}: not a part of 'desired'; one of {PARTS} allowed")
        out[rows[name]] = value
    return out


class TrajectorySource(LeafSystem):
    """Desired platform motion and the matching motor motion, as functions of time.

    Output port ``desired`` (18 + 2m): [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d] (module docstring),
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
        self.DeclareVectorOutputPort("desired", 18 + 2 * model.num_cables, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def trajectory(self) -> Trajectory:
        return self._trajectory

    def _calc(self, context, output):
        times, poses, deltas, rotates = self._segments
        _kernels.desired_into(times, poses, deltas, rotates, context.get_time(), self._b, self._a,
                              self._l0, self._r, output.get_mutable_value())
