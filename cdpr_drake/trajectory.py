"""The desired platform trajectory x_d(t) (seed paper, Section V-B and Fig. 5).

A `Trajectory` joins consecutive `Waypoint`s by quintic minimum-jerk segments, each with zero
velocity and acceleration at both ends: the whole is C^2, and two equal consecutive poses give
a rest. Each pose coordinate, the Euler angles included, follows the quintic; the twist and
acceleration returned speak the paper's convention, omega = S(o) o_dot and
omega_dot = S_dot o_dot + S o_ddot (eq. 4). `pick_and_place()` is the task of Fig. 5 (the paper
prints no coordinates or timing; those here fit CoGiRo's workspace and Section V-B's events).
The evaluation is the compiled kernel `_kernels.trajectory_into`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _kernels
from .model import COGIRO_HOME_POSE

#: Coefficients of the minimum-jerk quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, lowest
#: power first (what `minimum_jerk` evaluates in Horner form).
MINIMUM_JERK_COEFFICIENTS = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)
#: max |d^2 s / d tau^2| of the minimum-jerk quintic, reached at tau = (3 -+ sqrt 3) / 6.
MINIMUM_JERK_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)


def minimum_jerk(tau: float) -> tuple[float, float, float]:
    """s, ds/dtau, d2s/dtau2 of s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (not from the paper).

    ``tau`` outside [0, 1] is clamped: s holds at 0 before and at 1 after, with zero rates.
    (The kernel `_kernels.minimum_jerk`.)
    """
    return _kernels.minimum_jerk(float(tau))


@dataclasses.dataclass(frozen=True, eq=False)
class Waypoint:
    """A pose of the platform to be reached at a time (not from the paper).

    Attributes:
        time: [s], finite.
        pose: [x y z phi theta psi] in the base frame [m, rad], stored read-only.
    """

    time: float
    pose: np.ndarray

    def __post_init__(self):
        try:
            time = float(self.time)
            pose = np.array(self.pose, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"waypoint: time {self.time!r} / pose {self.pose!r} is not numeric "
                             f"({e})") from None
        if not math.isfinite(time):
            raise ValueError(f"time: {self.time!r} given; a finite time required")
        if pose.shape != (6,):
            raise ValueError(f"pose: shape {pose.shape} given; 6 entries [x y z phi theta psi] "
                             "required")
        if not np.all(np.isfinite(pose)):
            raise ValueError(f"pose: {pose.tolist()} has non-finite entries; finite numbers "
                             "required")
        pose.flags.writeable = False
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "pose", pose)


class Trajectory:
    """Minimum-jerk segments through waypoints, holding the end poses outside their times.

    Args:
        waypoints: `Waypoint`s (or ``(time, pose)`` pairs) with strictly increasing times; at
            least one.
    """

    def __init__(self, waypoints):
        points = []
        for i, w in enumerate(waypoints):
            try:
                points.append(w if isinstance(w, Waypoint) else Waypoint(*w))
            except (TypeError, ValueError) as e:
                raise ValueError(f"waypoints[{i}]: {e}") from None
        if not points:
            raise ValueError("waypoints: none given; at least one waypoint required")
        for i in range(1, len(points)):
            if points[i].time <= points[i - 1].time:
                raise ValueError(
                    f"waypoints[{i}].time: {points[i].time} given after waypoints[{i - 1}].time = "
                    f"{points[i - 1].time}; strictly increasing times required")
        self._waypoints = tuple(points)
        # The kernel's arrays: waypoint times and poses, per segment the pose change and
        # whether it rotates (S(o) is skipped where omega = 0).
        self._times = np.array([w.time for w in points])
        self._starts = np.array([w.pose for w in points])
        self._deltas = np.diff(self._starts, axis=0).reshape(-1, 6)
        self._durations = np.diff(self._times)
        self._rotates = np.any(self._deltas[:, 3:6] != 0.0, axis=1)

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        return self._waypoints

    @property
    def start_time(self) -> float:
        return float(self._times[0])

    @property
    def end_time(self) -> float:
        return float(self._times[-1])

    def segments(self) -> tuple:
        """(times, poses, deltas, rotates): the arrays of `_kernels.trajectory_into`."""
        return self._times, self._starts, self._deltas, self._rotates

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pose x_d, twist [p_dot; omega], acceleration [p_ddot; omega_dot]) at time t (eq. 4).

        The pose coordinates follow the quintic; omega = S(o) o_dot and
        omega_dot = S_dot o_dot + S o_ddot convert the Euler-angle rates to the paper's twist.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t: {t!r} given; a finite time required")
        pose, twist, accel = np.empty(6), np.empty(6), np.empty(6)
        _kernels.trajectory_into(self._times, self._starts, self._deltas, self._rotates, t, pose,
                                 twist, accel)
        return pose, twist, accel

    def max_acceleration(self) -> np.ndarray:
        """Peak |second derivative| of each pose coordinate (not from the paper).

        Analytic for the quintic: 10/sqrt(3) |delta| / T^2 per segment. The first three entries
        bound p_ddot [m/s^2]; the last three bound the Euler-angle accelerations o_ddot
        [rad/s^2], not omega_dot (which adds S_dot o_dot).
        """
        peak = np.zeros(6)
        for delta, duration in zip(self._deltas, self._durations):
            peak = np.maximum(peak, MINIMUM_JERK_PEAK_ACCELERATION * np.abs(delta)
                              / (duration * duration))
        return peak


#: Event times of the pick-and-place (Section V-B): pallet picked at t1, dropped at t2 [s].
PICK_TIME = 19.0
DROP_TIME = 40.0


def pick_and_place(*, home=COGIRO_HOME_POSE[0:3], a=(-3.0, -1.5, 1.5), b=(-1.5, -1.5, 1.5),
                   c=(2.5, 1.5, 2.0), d=(1.0, 1.5, 2.0)) -> Trajectory:
    """The pick-and-place task of Fig. 5 (Section V-B), orientation held at 0.

    Points are positions of P in the base frame [m]: ``home`` = 0, then A, B (forward move
    along +x to the pallet), C (a 5 m transfer), D (backward move along -x). Timing [s]:
    rest at 0 until 2; 0->A 2-8; rest 8-9; A->B 9-14; rest at B 14-21 (pick at t1 = 19,
    lift over 19-20); B->C 21-31; rest at C 31-42 (drop at t2 = 40, over 40-41); C->D 42-46;
    rest 46-47; D->0 47-55; rest until 60.
    """
    positions = {}
    for name, value in (("home", home), ("a", a), ("b", b), ("c", c), ("d", d)):
        try:
            position = np.array(value, dtype=float)
        except (TypeError, ValueError):
            position = np.full(0, np.nan)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"{name}: {value!r} given; a finite position (x, y, z) required")
        positions[name] = np.concatenate((position, np.zeros(3)))
    schedule = ((0.0, "home"), (2.0, "home"), (8.0, "a"), (9.0, "a"), (14.0, "b"), (21.0, "b"),
                (31.0, "c"), (42.0, "c"), (46.0, "d"), (47.0, "d"), (55.0, "home"), (60.0, "home"))
    return Trajectory([Waypoint(time, positions[name]) for time, name in schedule])
