"""Tension-feasible planning along a fixed path (docs/studies/planning.md): the limits as rows
(`path_constraints`), the minimum-jerk retiming (`retiming`), the time-optimal bound
(`time_optimal`, needs the ``plan`` extra: toppra), the re-evaluation in time (`verification`)."""

from .path_constraints import KIND_NAMES, Limits, PathRows, SegmentPath
from .retiming import PlanError, Retiming, check_at_rest, minimum_jerk_profile, shortest_minimum_jerk
from .time_optimal import TimeOptimal, profile_time, time_optimal, time_optimal_convex
from .verification import Verification, verify

__all__ = ["KIND_NAMES", "Limits", "PathRows", "PlanError", "Retiming", "SegmentPath",
           "TimeOptimal", "Verification", "check_at_rest", "minimum_jerk_profile",
           "profile_time", "shortest_minimum_jerk", "time_optimal", "time_optimal_convex",
           "verify"]
