"""The shortest minimum-jerk duration of a segment under the limits along its path.

The trajectory's segments follow s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T
(`trajectory`), so s_dot = s'(tau) / T and s_ddot = s''(tau) / T^2. With lambda = 1 / T^2,
each row a s_ddot + b s_dot^2 <= c of `path_constraints` reads at the point tau

(P7)    lambda (a s''(tau) + b s'(tau)^2) <= c,    and (P5): lambda s'(tau)^2 <= x_max,

and at rest (lambda = 0) it needs c >= 0: the point holds the platform with tensions in the
box, which the planner requires of every point (`PlanError` otherwise). The feasible lambda at
tau is then [0, lambda_max(tau)], lambda_max = min over the rows with a positive coefficient of
c / coefficient, so every T >= T* = 1 / sqrt(min_tau lambda_max) is feasible (the constraint
is monotone in T) and T* is the shortest. The minimum over tau is taken on the grid, then
refined twice on 33 points between the grid neighbours of the smallest value (a local minimum
of a continuous function: the refinement changes T* by well under 1e-6 relative on CoGiRo).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..trajectory import MINIMUM_JERK_COEFFICIENTS
from .path_constraints import SegmentPath


class PlanError(ValueError):
    """A segment cannot be planned; the message names the segment, the point and the
    constraint."""


def minimum_jerk_profile(tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, s', s'' of the minimum-jerk quintic at tau (arrays; tau in [0, 1])."""
    poly = np.polynomial.Polynomial(MINIMUM_JERK_COEFFICIENTS)
    tau = np.asarray(tau, dtype=float)
    return poly(tau), poly.deriv(1)(tau), poly.deriv(2)(tau)


@dataclasses.dataclass(frozen=True)
class Retiming:
    """The shortest minimum-jerk duration of one segment.

    Attributes:
        duration: T* [s].
        tau, s: where the binding constraint binds (tau = t / T*, s its path parameter).
        binding: what binds there, in words (`PathRows.describe`).
    """

    duration: float
    tau: float
    s: float
    binding: str


def _lambda_max(path: SegmentPath, tau: np.ndarray):
    """(lambda_max (N,), the binding row index (N,), -1 for the speed bound, and the rows)."""
    s, ds, dds = minimum_jerk_profile(tau)
    rows = path.rows(s)
    coef = rows.a * dds[:, None] + rows.b * (ds * ds)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(coef > 0.0, rows.c / coef, np.inf)
        speed = np.where(ds > 0.0, rows.x_max / (ds * ds), np.inf)
    k = ratio.argmin(axis=1)
    lam = ratio[np.arange(len(tau)), k]
    by_speed = speed < lam
    return np.where(by_speed, speed, lam), np.where(by_speed, -1, k), rows


def check_at_rest(path: SegmentPath, rows, name: str) -> None:
    """Raises `PlanError` when some grid point cannot hold the platform at rest with tensions
    in the box (a row with c < 0 at s_ddot = s_dot = 0), naming the point and the row."""
    scale = max(1.0, float(np.max(np.abs(path.limits.hi))))
    bad = rows.c < -1e-9 * scale
    if not bad.any():
        return
    i, k = np.argwhere(bad)[np.argmin(rows.c[bad])]
    pose = path.pose(rows.s[i:i + 1])[0]
    raise PlanError(
        f"{name}: at s = {rows.s[i]:.3f} (pose {np.round(pose, 3).tolist()}) no tensions in "
        f"[{path.limits.lo.min():g}, {path.limits.hi.max():g}] N hold the platform at rest "
        f"(short by {-rows.c[i, k]:.1f} N on the facet with {rows.describe(i, k)})")


def shortest_minimum_jerk(path: SegmentPath, grid: int, *, name: str = "segment") -> Retiming:
    """T* of (P7) on ``grid`` intervals of tau (module docstring); `PlanError` when a point is
    infeasible at rest."""
    if not (isinstance(grid, int) and grid >= 4):
        raise ValueError(f"grid: {grid!r} given; an integer >= 4 required")
    tau = np.linspace(0.0, 1.0, grid + 1)
    lam, k, rows = _lambda_max(path, tau)
    check_at_rest(path, rows, name)
    i = int(np.argmin(lam))
    for _ in range(2):
        lo, hi = tau[max(i - 1, 0)], tau[min(i + 1, len(tau) - 1)]
        tau = np.linspace(lo, hi, 33)
        lam, k, rows = _lambda_max(path, tau)
        check_at_rest(path, rows, name)
        i = int(np.argmin(lam))
    if not math.isfinite(lam[i]):
        raise PlanError(f"{name}: no limit bounds the motion (no row tightens with speed)")
    binding = (f"motor {int(rows.x_max_motor[i]) + 1} speed limit" if k[i] < 0
               else rows.describe(i, int(k[i])))
    return Retiming(1.0 / math.sqrt(lam[i]), float(tau[i]), float(rows.s[i]), binding)
