"""Tension-feasible planning along a fixed path (docs/studies/planning.md).

- `path_constraints`: the limits along a straight move as rows a s_ddot + b s_dot^2 <= c
  (the platform's and the winches' dynamics, the tension box projected through the zonotope
  of feasible wrenches, the motors' torque and speed limits);
- `retiming`: the shortest duration of the trajectory's minimum-jerk quintic under them;
- `time_optimal`: the time-optimal bound, TOPP-RA (toppra) and a convex program in Drake;
- `verification`: the planned trajectory re-evaluated in time, with the polygon distribution.

`time_optimal` needs the ``plan`` extra (``pip install 'cdpr-drake[plan]'``: toppra, scipy).
"""

from .path_constraints import KIND_NAMES, Limits, PathRows, SegmentPath
from .retiming import PlanError, Retiming, check_at_rest, minimum_jerk_profile, shortest_minimum_jerk
from .time_optimal import TimeOptimal, profile_time, time_optimal, time_optimal_convex
from .verification import Verification, verify

__all__ = ["KIND_NAMES", "Limits", "PathRows", "PlanError", "Retiming", "SegmentPath",
           "TimeOptimal", "Verification", "check_at_rest", "minimum_jerk_profile",
           "profile_time", "shortest_minimum_jerk", "time_optimal", "time_optimal_convex",
           "verify"]
