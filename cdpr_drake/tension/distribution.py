"""Tension distribution (seed paper, eq. 9 and Section III): admissible cable tensions t with W t = f.

``W t = wrench`` with W of `kinematics.wrench_matrix` (W = -J^T) and finite bounds ``t_min <= t
<= t_max``. `distribute` offers ``"polygon"`` (m = n + 2, the paper's ref. [7]: the edge walk of
the feasible polygon in the null space and its centroid, compiled in `_polygon`), ``"qp"`` (any
m, a solver shipped with Drake) and ``"brute_force"`` (the tests' reference); an infeasible
wrench gets a flagged best effort minimising the largest bound violation, W t = f still exact.
`PolygonDistribution.into` is the control loop's entry point (one compiled call a sample).
Derived, with the start, the degenerate cases and the tolerance, in
docs/theory/tension_distribution.md, (T1)-(T6); measured speeds in benchmarks/README.md.
"""

from __future__ import annotations

import math
import numbers
import operator
import typing

import numpy as np

from .. import _kernels
from . import _polygon
from ._polygon import _PARALLEL
from .problem import TensionResult, check_bounds, max_violation, prepare
from .qp import qp_for

METHODS = ("polygon", "qp", "brute_force")


# --- the null-space parametrisation t = t_p + N lambda ----------------------------------------

_COLS: dict = {}


def _cable_order(m: int, free_cables):
    """`_polygon`'s ``cols`` for the free cables (a, b), default the last two: the other cables
    in order, then a, b (an int64 array, cached per (m, a, b))."""
    a, b = (m - 2, m - 1) if free_cables is None else (int(free_cables[0]), int(free_cables[1]))
    key = (m, a, b)
    cols = _COLS.get(key)
    if cols is None:
        if not (0 <= a < m and 0 <= b < m and a != b):
            raise ValueError(f"free_cables: ({a}, {b}) given; two distinct cables in [0, {m}) required")
        cols = np.array([i for i in range(m) if i != a and i != b] + [a, b], dtype=np.int64)
        _COLS[key] = cols
    return cols


def _svd_basis(W, f):
    """(t_p, N) from the SVD; None when rank W < n."""
    n, m = W.shape
    U, S, Vt = np.linalg.svd(W)
    if S[-1] <= 1e-12 * S[0]:
        return None
    tp = Vt[:n].T @ ((U.T @ f) / S)
    return tp, Vt[n:].T


def particular_and_null_space(W, wrench, free_cables=None):
    """(t_p, N): a particular solution W t_p = wrench and a basis N (m x (m - n)) of ker W.

    For m = n + 2 this is the partition basis `distribute` uses (one n x n solve,
    `_polygon.partition_into`; the rows of N for ``free_cables``, default the last two cables,
    are -I), else the SVD basis. Raises ValueError when rank W < n.
    """
    W = np.asarray(W, dtype=float)
    f = np.asarray(wrench, dtype=float)
    n, m = W.shape
    if m == n + 2:
        work = np.empty((m, 5))
        usable, _, _, _ = _polygon.partition_into(_kernels.as_f64(W), _kernels.as_f64(f),
                                                  _cable_order(m, free_cables), np.zeros((2, m)),
                                                  work)
        if usable:
            return work[:, 4].copy(), work[:, :2].copy()
    got = _svd_basis(W, f)
    if got is None:
        raise ValueError("W has rank < n: no exact solution of W t = wrench in general")
    return got


def _basis_into(basis, bounds, work):
    """Fills ``work`` (`_polygon`'s layout) from an explicit (t_p, N); returns (nx, ny, lo) as
    lists for the start."""
    m = work.shape[0]
    tp, N = basis
    tp = np.asarray(tp, dtype=float)
    N = np.asarray(N, dtype=float)
    if tp.shape != (m,) or N.shape != (m, 2):
        raise ValueError(f"basis: t_p {tp.shape} and N {N.shape} given; ({m},) and ({m}, 2) required")
    work[:, 0:2] = N
    work[:, 2] = bounds[0] - tp
    work[:, 3] = bounds[1] - tp
    work[:, 4] = tp
    return N[:, 0].tolist(), N[:, 1].tolist(), work[:, 2].tolist()


def _start_pair(nx, ny):
    """Two rows of N far from parallel: the largest row, then the most perpendicular to it."""
    m = len(nx)
    a = max(range(m), key=lambda i: abs(nx[i]) + abs(ny[i]))
    b = max(range(m), key=lambda j: abs(nx[a] * ny[j] - ny[a] * nx[j]))
    return a, b


def _vertex_start(nx, ny, lo, a, b):
    """The walk's start for an explicit basis: the crossing of the lower lines of cables a and
    b, along line a (strip a on the left): (x, y, dx, dy)."""
    det = nx[a] * ny[b] - ny[a] * nx[b]
    return ((lo[a] * ny[b] - ny[a] * lo[b]) / det, (nx[a] * lo[b] - lo[a] * nx[b]) / det,
            ny[a], -nx[a])


# --- the reference and rare paths (numpy) -------------------------------------------------------

_PAIRS: dict = {}
_TRIPLES: dict = {}


def _brute_vertices(work, eps):
    """All feasible crossings of the 2m bound lines, ordered by angle around their mean: a
    (k, 2) array, or None; and the number of line pairs tried."""
    nx, ny, lo, hi = work[:, 0], work[:, 1], work[:, 2], work[:, 3]
    m = len(nx)
    pairs = _PAIRS.get(m)
    if pairs is None:
        i, j = np.triu_indices(2 * m, 1)
        keep = (i % m) != (j % m)          # the two lines of one cable are parallel
        _PAIRS[m] = pairs = (i[keep], j[keep])
    i, j = pairs
    A = np.array([np.concatenate((nx, nx)), np.concatenate((ny, ny))])  # lower, then upper lines
    c = np.concatenate((lo, hi))
    ax, ay = A[0][i], A[1][i]
    bx, by = A[0][j], A[1][j]
    det = ax * by - ay * bx
    na = np.abs(ax) + np.abs(ay)
    nb = np.abs(bx) + np.abs(by)
    ok = np.abs(det) > _PARALLEL * na.max() * np.maximum(na, nb)   # as in the walk
    det = np.where(ok, det, 1.0)
    px = (c[i] * by - ay * c[j]) / det
    py = (ax * c[j] - c[i] * bx) / det
    g = np.outer(px, nx) + np.outer(py, ny)
    feas = ok & np.all((g >= lo - eps) & (g <= hi + eps), axis=1)
    px, py = px[feas], py[feas]
    if px.size == 0:
        return None, len(i)
    order = np.argsort(np.arctan2(py - py.mean(), px - px.mean()), kind="stable")
    return np.ascontiguousarray(np.column_stack((px[order], py[order]))), len(i)


def _min_max_violation(work):
    """lambda minimising max_i max(lo_i - n_i.lambda, n_i.lambda - hi_i): (lambda_x, lambda_y, s).

    An LP in (lambda, s) whose optimum is a vertex of 3 active constraints; all triples of the
    2m constraints are solved at once: the reference of brute_force and the tests, and the
    fallback of the compiled LP."""
    nx, ny, lo, hi = work[:, 0], work[:, 1], work[:, 2], work[:, 3]
    m = len(nx)
    A = np.empty((2 * m, 3))                # rows a.(lambda, s) <= r
    A[:m, 0] = -nx
    A[:m, 1] = -ny
    A[m:, 0] = nx
    A[m:, 1] = ny
    A[:, 2] = -1.0
    r = np.concatenate((-lo, hi))
    tri = _TRIPLES.get(m)
    if tri is None:
        k = np.array([(p, q, s) for p in range(2 * m) for q in range(p + 1, 2 * m)
                      for s in range(q + 1, 2 * m)])
        _TRIPLES[m] = tri = k
    M = A[tri]                               # (T, 3, 3)
    rhs = r[tri]
    det = np.linalg.det(M)
    scale = np.abs(M).sum(axis=2).prod(axis=1)
    good = np.abs(det) > 1e-12 * scale
    M, rhs = M[good], rhs[good]
    x = np.linalg.solve(M, rhs[..., None])[..., 0]
    viol = x[:, :2] @ A[:, :2].T - r         # a.lambda - r for every constraint
    s_needed = viol.max(axis=1)              # the s that makes lambda feasible
    best = int(np.argmin(s_needed))
    return float(x[best, 0]), float(x[best, 1]), float(s_needed[best])


def _lambda_methods(method, W, f, tmin, tmax, eps, free_cables, basis):
    """polygon and brute_force: t = t_p + N lambda, lambda in the feasible polygon (module
    docstring); the partition basis' polygon in one compiled call (`_polygon.polygon_into`)."""
    n, m = W.shape
    if m != n + 2:
        raise ValueError(f"method {method!r}: m = n + 2 cables required (W is {n} x {m}); use 'qp'")
    bounds = np.array((tmin, tmax))
    work = np.empty((m, 5))
    verts = np.empty((_polygon.vertex_capacity(m), 2))
    its = 0
    k = 0
    status = _polygon.OK
    if basis is None:
        cols = _cable_order(m, free_cables)
        Wc = _kernels.as_f64(W)
        fc = _kernels.as_f64(f)
        if method == "polygon":
            t = np.empty(m)
            status, its, k, worst = _polygon.polygon_into(Wc, fc, cols, bounds, eps, False, work,
                                                          verts, t)
            if status == _polygon.OK:
                return TensionResult(t, True, method, "ok", 0.0, verts[:k].copy(), its)
            if status == _polygon.EMPTY:
                return _empty(t, method, worst, tmin, tmax, its, False)
            usable = status != _polygon.UNUSABLE   # WALK_FAILED, UNSOLVED: work is filled
        else:
            usable = _polygon.partition_into(Wc, fc, cols, bounds, work)[0]
        if not usable:
            basis = _svd_basis(W, f)
            if basis is None:
                t = np.clip(np.linalg.lstsq(W, f, rcond=None)[0], tmin, tmax)
                return TensionResult(t, False, method, "rank_deficient",
                                     max_violation(t.tolist(), tmin, tmax))
    if basis is not None:
        nx, ny, lo = _basis_into(basis, bounds, work)
        if method == "polygon":
            scale = max([abs(u) + abs(v) for u, v in zip(nx, ny)])
            a, b = _start_pair(nx, ny)
            x, y, dx, dy = _vertex_start(nx, ny, lo, a, b)
            k, its, ok = _polygon.walk_into(work, eps, scale, x, y, dx, dy, True, a, verts)
            status = _polygon.WALK_FAILED if not ok else (_polygon.OK if k else _polygon.EMPTY)
    fallback = status == _polygon.WALK_FAILED
    if method == "brute_force":
        polygon, its = _brute_vertices(work, eps)
    elif fallback:
        polygon, _ = _brute_vertices(work, eps)
    else:
        polygon = verts[:k].copy() if status == _polygon.OK else None
    if polygon is None:
        lx, ly, s, fallback = _least_violation(method, status, work, bounds, fallback)
        t = np.empty(m)
        if s > eps:
            worst = _polygon.tensions_into(work, bounds, lx, ly, t)
            return _empty(t, method, worst, tmin, tmax, its, fallback)
        polygon = np.array([[lx, ly]])  # a point within rounding: feasible
    t = np.empty(m)
    _polygon.finish_into(work, bounds, polygon, len(polygon), t)
    return TensionResult(t, True, method, "ok", 0.0, polygon, its, fallback)


def _least_violation(method, status, work, bounds, fallback):
    """(lambda_x, lambda_y, s, fallback): the lambda of the least worst violation s, by the
    compiled LP for polygon, the numpy enumeration for brute_force (the reference) and whenever
    the compiled one gives no certificate (then a fallback)."""
    ok = False
    if method == "polygon" and status != _polygon.UNSOLVED:
        ok, lx, ly, s = _polygon.min_max_violation(work, bounds)
    if not ok:
        fallback = fallback or method == "polygon"
        lx, ly, s = _min_max_violation(work)
    return lx, ly, s, fallback


def _empty(t, method, worst, tmin, tmax, its, fallback) -> TensionResult:
    """The flagged best effort of an empty polygon; refuses t_min > t_max, the one input that
    makes every polygon empty."""
    for x, y in zip(tmin, tmax):
        if not x <= y:
            raise ValueError(f"t_min/t_max: {x} and {y} given; t_min <= t_max required")
    return TensionResult(t, False, method, "empty", worst, None, its, fallback)


# --- public entry points ----------------------------------------------------------------------

_FULL: dict = {}
_F8 = np.dtype(np.float64)


def _bound_array(value, m: int):
    """A bound as the (m,) float64 array `_polygon.distribute_polygon` takes: the array itself,
    or a cached one for a Python number; None for anything else (the general path handles it)."""
    if type(value) is np.ndarray:
        if value.dtype == _F8 and value.shape == (m,) and value.flags.c_contiguous:
            return value
        return None
    if type(value) is not float and type(value) is not int:
        return None
    key = (value, m)
    a = _FULL.get(key)
    if a is None:
        if len(_FULL) >= 64:
            _FULL.clear()
        _FULL[key] = a = np.full(m, float(value))
    return a


def _polygon_fast(W, wrench, t_min, t_max, free_cables, tolerance):
    """`distribute(..., "polygon")` in one compiled call (`_polygon.distribute_polygon`) for
    float arrays and Python or float64 bounds; None when the general path must answer (other
    argument types, a bad argument to report, or a rare outcome: UNUSABLE, WALK_FAILED,
    UNSOLVED, non-finite input, t_min > t_max)."""
    if tolerance is not None and not (type(tolerance) is float and tolerance >= 0.0):
        return None
    W = _kernels.as_f64(W)
    f = _kernels.as_f64(wrench)
    if W.ndim != 2 or f.ndim != 1:
        return None
    m = W.shape[1]
    lo = _bound_array(t_min, m)
    hi = _bound_array(t_max, m)
    if lo is None or hi is None or m < 3:
        return None
    status, its, worst, t, polygon = _polygon.distribute_polygon(
        W, f, _cable_order(m, free_cables), lo, hi, -1.0 if tolerance is None else tolerance)
    if status == 0:          # _polygon.OK
        return TensionResult(t, True, "polygon", "ok", 0.0, polygon, its)
    if status == _polygon.EMPTY:
        return TensionResult(t, False, "polygon", "empty", worst, None, its)
    return None



def distribute(W, wrench, t_min, t_max, method: str = "polygon", *, free_cables=None, basis=None,
               tolerance: float | None = None) -> TensionResult:
    """Tension distribution of eq. 9: admissible t with ``W t = wrench`` (docs/theory/tension_distribution.md).

    Args:
        W: (n, m) wrench matrix (`kinematics.wrench_matrix`).
        wrench: (n,) wrench the cables must apply (e.g. -f_g for static equilibrium).
        t_min, t_max: scalars or (m,) arrays of finite bounds [N].
        method: "polygon" (m = n + 2, the paper's ref. [7]), "qp" (any m; a cached
            `QpTensionDistribution` per (n, m)) or "brute_force" (m = n + 2, reference).
        free_cables: polygon/brute_force: the two cables whose tensions are lambda (default
            the last two); the other n columns of W must be well conditioned.
        basis: polygon/brute_force: an explicit (t_p, N), W t_p = wrench, W N = 0, N (m, 2) of
            rank 2, used instead of the partition (the result does not depend on it).
        tolerance: admissible bound excess [N] (default 1e-9 times the largest bound, >= 1e-9).
    Returns:
        A `TensionResult`; ``feasible=False`` flags a best effort, never an exception for an
        infeasible or degenerate polygon.
    """
    if method == "polygon" and basis is None:
        fast = _polygon_fast(W, wrench, t_min, t_max, free_cables, tolerance)
        if fast is not None:
            return fast
    W = np.asarray(W, dtype=float)
    if not math.isfinite(W.sum() + np.sum(wrench)):
        # garbage in: flagged and counted, and NaN so that nothing downstream uses it silently
        # (Drake's solvers abort the process on non-finite coefficients)
        return TensionResult(np.full(W.shape[1], np.nan), False, method, "non_finite", math.inf)
    if method == "qp":
        return qp_for(*W.shape).solve(W, wrench, t_min, t_max, tolerance=tolerance)
    if method not in METHODS:
        raise ValueError(f"method: {method!r} given; one of {METHODS} required")
    W, f, tmin, tmax, eps = prepare(W, wrench, t_min, t_max, tolerance)
    return _lambda_methods(method, W, f, tmin, tmax, eps, free_cables, basis)


class TensionBatch(typing.NamedTuple):
    """Outcome of `distribute_many`: what `distribute` gives per case, stacked."""

    tensions: np.ndarray        # (N, m) [N]; a flagged best effort where not feasible
    feasible: np.ndarray        # (N,) bool
    max_violation: np.ndarray   # (N,) [N], <= tolerance where feasible (polygon: 0)


def _stack(name: str, value, ndim: int) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == ndim - 1:
        a = a[None]
    if a.ndim != ndim:
        shape = "(N, n, m) or (n, m)" if ndim == 3 else "(N, n) or (n,)"
        raise ValueError(f"{name}: shape {a.shape} given; {shape} required")
    return np.ascontiguousarray(a)


def distribute_many(W, wrenches, t_min, t_max, method: str = "polygon", *, free_cables=None,
                    tolerance: float | None = None) -> TensionBatch:
    """Eq. 9 for a stack of cases: ``distribute(W[i], wrenches[i], t_min, t_max, method)`` for
    each i, as arrays.

    Args:
        W: (N, n, m) wrench matrices, or one (n, m) for every case.
        wrenches: (N, n) wrenches, or one (n,) for every case.
        t_min, t_max, method, free_cables, tolerance: as in `distribute` (one set of bounds).
    Returns:
        A `TensionBatch` (tensions (N, m), feasible (N,), max_violation (N,)). For polygon
        (m = n + 2) the cases run in one compiled loop (`_polygon.distribute_many_into`), and
        its tensions are bitwise those of `distribute`; the rare outcomes
        (docs/theory/tension_distribution.md) are `distribute`'s own. Other methods call
        `distribute` case by case (qp for m != n + 2).
    """
    Ws = _stack("W", W, 3)
    F = _stack("wrenches", wrenches, 2)
    count = max(Ws.shape[0], F.shape[0])
    _, n, m = Ws.shape
    if F.shape[1] != n or Ws.shape[0] not in (1, count) or F.shape[0] not in (1, count):
        raise ValueError(f"W {Ws.shape} and wrenches {F.shape} given; (N, n, m) and (N, n) with "
                         "the same N (or one of them unstacked) required")
    if method not in METHODS:
        raise ValueError(f"method: {method!r} given; one of {METHODS} required")
    tensions = np.empty((count, m))
    worst = np.zeros(count)
    if method == "polygon" and m == n + 2:
        lo, hi, eps = check_bounds(t_min, t_max, m, tolerance)
        status = np.empty(count, dtype=np.int64)
        _polygon.distribute_many_into(Ws, F, _cable_order(m, free_cables), np.array((lo, hi)),
                                      eps, tensions, worst, status)
        feasible = status == _polygon.OK
        if not feasible.all():
            _empty(None, method, 0.0, lo, hi, 0, False)      # refuses t_min > t_max
        todo = np.flatnonzero((status != _polygon.OK) & (status != _polygon.EMPTY))
    else:
        feasible = np.zeros(count, dtype=bool)
        todo = range(count)
    for i in todo:
        r = distribute(Ws[i if len(Ws) > 1 else 0], F[i if len(F) > 1 else 0], t_min, t_max,
                       method, free_cables=free_cables, tolerance=tolerance)
        tensions[i] = r.tensions
        feasible[i] = r.feasible
        worst[i] = r.max_violation
    return TensionBatch(tensions, feasible, worst)


# --- the control-loop entry point ---------------------------------------------------------------

def _bound_argument(name: str, value):
    """A bound of `PolygonDistribution`: a float, or a float array of one per cable; finite."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {value!r} given; a number or an array of one number per "
                         "cable required") from None
    if a.ndim > 1:
        raise ValueError(f"{name}: shape {a.shape} given; a scalar or (m,) required")
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: {value!r} given; finite bounds required")
    if a.ndim == 0:
        return float(a)
    if a.shape[0] < 3:
        raise ValueError(f"{name}: {a.shape[0]} cables given; m = n + 2 >= 3 required")
    return a


class PolygonDistribution:
    """Eq. 9 by the polygon method for fixed bounds; reusable buffers, for a control loop.

    ``into(W, wrench, out)`` gives bitwise the tensions (and the ``feasible``) of
    ``distribute(W, wrench, t_min, t_max, "polygon", free_cables=..., tolerance=...)``: its
    common path (a finite wrench, a usable partition basis, a non-empty polygon or the best
    effort of an empty one) is one compiled call, `_polygon.polygon_into`, which `distribute`
    runs too; the rare outcomes (walk fallback, SVD basis, rank deficient, non-finite input)
    are `distribute` itself.

    The arguments are checked here, not per call: ``into`` expects W as an (n, m) and the
    wrench as an (n,) C-contiguous float64 array (other array types work but compile another
    specialisation of the kernel at first use), m = n + 2, and writes into ``out``, (m,)
    float64. Scalar bounds fit any m (the buffers are sized at the first call). One instance
    per loop or thread: the buffers are shared between its calls.

    Args:
        t_min, t_max: finite bounds [N], scalars or one per cable, t_min <= t_max.
        free_cables: the two cables whose tensions are lambda (default the last two), as in
            `distribute`.
        tolerance: admissible bound excess [N] >= 0 (default 1e-9 times the largest bound,
            >= 1e-9), as in `distribute`.
    """

    def __init__(self, t_min, t_max, *, free_cables=None, tolerance=None):
        lo = _bound_argument("t_min", t_min)
        hi = _bound_argument("t_max", t_max)
        sizes = {len(a) for a in (lo, hi) if isinstance(a, np.ndarray)}
        if len(sizes) > 1:
            raise ValueError(f"t_min/t_max: {len(lo)} and {len(hi)} cables given; one bound per "
                             "cable for both (or scalars) required")
        m = sizes.pop() if sizes else None
        below = np.broadcast_to(lo, (m or 1,)) > np.broadcast_to(hi, (m or 1,))
        if below.any():
            j = int(np.argmax(below))
            raise ValueError(f"t_min/t_max: {np.broadcast_to(lo, below.shape)[j]} and "
                             f"{np.broadcast_to(hi, below.shape)[j]} given (cable {j}); "
                             "t_min <= t_max required")
        if free_cables is not None:
            try:
                a, b = (operator.index(c) for c in free_cables)
            except (TypeError, ValueError):
                raise ValueError(f"free_cables: {free_cables!r} given; a pair of cable indices "
                                 "or None required") from None
            if a == b or min(a, b) < 0 or (m is not None and max(a, b) >= m):
                raise ValueError(f"free_cables: ({a}, {b}) given; two distinct cables in "
                                 f"[0, {m if m is not None else 'm'}) required")
            free_cables = (a, b)
        if tolerance is not None:
            if isinstance(tolerance, bool) or not isinstance(tolerance, numbers.Real) or \
                    not (math.isfinite(tolerance) and tolerance >= 0.0):
                raise ValueError(f"tolerance: {tolerance!r} given; a finite number >= 0 [N] or "
                                 "None required")
            tolerance = float(tolerance)
        self._t_min = lo
        self._t_max = hi
        self._free_cables = free_cables
        self._tolerance = tolerance
        self._fixed_m = m
        self._setup(0 if m is None else m)

    def _setup(self, m: int) -> None:
        """The kernel's arguments for m cables (m = 0: none yet, the kernel answers SHAPE)."""
        if m == 0:
            self._bounds = np.zeros((2, 0))
            self._eps = 0.0
            self._cols = np.zeros(0, dtype=np.int64)
        else:
            if self._free_cables is not None and max(self._free_cables) >= m:
                raise ValueError(f"free_cables: {self._free_cables} given; two distinct cables "
                                 f"in [0, {m}) required")
            lo, hi, self._eps = check_bounds(self._t_min, self._t_max, m, self._tolerance)
            self._bounds = np.array((lo, hi))
            self._cols = _cable_order(m, self._free_cables)
        self._m = m
        self._work = np.empty((m, 5))
        self._verts = np.empty((_polygon.vertex_capacity(m), 2))

    def into(self, W, wrench, out) -> bool:
        """Writes the tensions of distribute(W, wrench, t_min, t_max, "polygon", free_cables=...,
        tolerance=...) into out ((m,) float64) and returns its `feasible`. Bitwise the same
        tensions as distribute."""
        status, _, _, _ = _polygon.polygon_into(W, wrench, self._cols, self._bounds, self._eps,
                                                True, self._work, self._verts, out)
        if status == 0:        # _polygon.OK, feasible (literals: one global lookup less)
            return True
        if status == 1:        # _polygon.EMPTY: out holds the best effort
            return False
        return self._rare(status, W, wrench, out)

    def _rare(self, status, W, wrench, out) -> bool:
        if status == _polygon.SHAPE:
            W = np.asarray(W)
            n, m = W.shape if W.ndim == 2 else (-1, -1)
            if m != n + 2:
                raise ValueError(f"W: shape {W.shape} given; (n, m) with m = n + 2 required")
            if np.shape(wrench) != (n,) or np.shape(out) != (m,):
                raise ValueError(f"wrench {np.shape(wrench)} and out {np.shape(out)} given; "
                                 f"({n},) and ({m},) required for W {W.shape}")
            if self._fixed_m is not None and m != self._fixed_m:
                raise ValueError(f"W: {m} cables given; {self._fixed_m} (the bounds') required")
            if m == self._m:
                raise ValueError("W, wrench, out: (n, m), (n,) and (m,) arrays required")
            self._setup(m)
            return self.into(W, wrench, out)
        r = self.result(W, wrench)
        out[:] = r.tensions
        return r.feasible

    def result(self, W, wrench) -> TensionResult:
        """distribute(W, wrench, t_min, t_max, "polygon", free_cables=..., tolerance=...): the
        whole `TensionResult`, fresh arrays (not the control-loop path)."""
        return distribute(W, wrench, self._t_min, self._t_max, "polygon",
                          free_cables=self._free_cables, tolerance=self._tolerance)
