"""The tension distribution problem (eq. 9): W t = f with t_min <= t <= t_max, its inputs checked
once and its outcome, `TensionResult`, shared by every method and by the workspace analysis."""

from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True, eq=False)
class TensionResult:
    """Outcome of `distribute`.

    Attributes:
        tensions: (m,) cable tensions [N]. If ``feasible`` is False, a flagged best effort
            ((T6) of docs/theory/tension_distribution.md): W t = f holds, the bounds do not.
        feasible: whether ``tensions`` satisfies W t = f and the bounds (within ``tolerance``).
        method: "polygon", "qp" or "brute_force".
        status: "ok"; "empty" (no admissible tensions); "rank_deficient" (rank W < n);
            "solver_failed" (qp: the solver stopped without a verdict); "non_finite" (W or
            the wrench has a NaN or an infinity: tensions are NaN, so nothing uses them silently).
        max_violation: largest bound violation of ``tensions`` [N] (<= tolerance when feasible).
        vertices: (k, 2) feasible-polygon vertices in lambda space (t = t_p + N lambda of
            `particular_and_null_space`, or of the ``basis`` given), in walk order
            (counter-clockwise) for polygon, angle order for brute_force; None for qp or when
            the polygon is empty. (A property over the field ``polygon``, the same array.)
        iterations: polygon: walk steps (passes over the m cables); qp: solver iterations;
            brute_force: line pairs tried.
        used_fallback: polygon only: the walk hit its step bound and brute force answered, or
            the compiled best-effort LP ended without a certificate and the numpy one answered.
    """

    tensions: np.ndarray
    feasible: bool
    method: str
    status: str
    max_violation: float
    polygon: np.ndarray | None = dataclasses.field(default=None, repr=False)
    iterations: int | None = None
    used_fallback: bool = False

    @property
    def vertices(self) -> np.ndarray | None:
        """(k, 2) array of the polygon's vertices (the field ``polygon``)."""
        return self.polygon


# --- inputs -----------------------------------------------------------------------------------

def bound_list(name: str, value, m: int) -> list:
    """A bound (a scalar or m values) as a list of m floats; refuses other shapes, naming ``name``."""
    if isinstance(value, np.ndarray) and value.shape == (m,):
        return value.tolist() if value.dtype == float else value.astype(float).tolist()
    if isinstance(value, (float, int)):
        return [float(value)] * m
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return [float(a)] * m
    if a.shape != (m,):
        raise ValueError(f"{name}: shape {a.shape} given; a scalar or ({m},) required")
    return a.tolist()


def check_bounds(t_min, t_max, m: int, tolerance):
    """(lo, hi, eps): the bounds as lists of m floats and the feasibility tolerance."""
    lo = t_min.tolist() if type(t_min) is np.ndarray and t_min.shape == (m,) and \
        t_min.dtype == float else bound_list("t_min", t_min, m)
    hi = t_max.tolist() if type(t_max) is np.ndarray and t_max.shape == (m,) and \
        t_max.dtype == float else bound_list("t_max", t_max, m)
    if not math.isfinite(sum(lo) + sum(hi)):
        raise ValueError("t_min/t_max: non-finite bounds given; finite bounds required")
    big = max(1.0, -min(lo), max(hi))
    # (t_min <= t_max is checked when the result is infeasible, the only case it can cause)
    eps = 1e-9 * big if tolerance is None else float(tolerance)
    return lo, hi, eps


def prepare(W, wrench, t_min, t_max, tolerance):
    """(W, f, lo, hi, eps): eq. 9's W (n, m) and wrench f (n,) as float arrays, the bounds and the
    tolerance of `check_bounds`; refuses shapes that do not match."""
    W = np.asarray(W, dtype=float)
    f = np.asarray(wrench, dtype=float)
    if W.ndim != 2 or f.shape != (W.shape[0],):
        raise ValueError(f"W {W.shape} and wrench {f.shape} given; W (n, m) and wrench (n,) required")
    lo, hi, eps = check_bounds(t_min, t_max, W.shape[1], tolerance)
    return W, f, lo, hi, eps


def max_violation(t, lo_b, hi_b):
    """The largest bound violation max_i max(t_min,i - t_i, t_i - t_max,i, 0) [N]."""
    worst = 0.0
    for x, a, b in zip(t, lo_b, hi_b):
        worst = max(worst, a - x, x - b)
    return worst
