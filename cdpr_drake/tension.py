"""Tension distribution (seed paper, eq. 9 and Section III): admissible cable tensions t with W t = f.

Convention: ``W t = wrench``, W the n x m wrench matrix of `kinematics.wrench_matrix` (W = -J^T),
so the static-equilibrium wrench is ``wrench = -f_g``. Bounds ``t_min <= t <= t_max`` are scalars
or (m,) arrays and must be finite.

Methods of `distribute`:

``"polygon"`` (the paper's ref. [7]; Gouttefarde, Lamaury, Reichert, Bruckmann, IEEE T-RO 2015,
Section 3), for m = n + 2 cables. t = t_p + N lambda with lambda in R^2; each cable i gives a
strip ``lo_i <= n_i . lambda <= hi_i`` (lo_i = t_min,i - t_p,i, hi_i = t_max,i - t_p,i, n_i row
i of N). The feasible polygon, their intersection, is found by walking its edges and the
tensions are taken at its area centroid (shoelace formula over every edge, the closing one
included). The centroid is affine-invariant, so the answer does not depend on the choice of t_p
and N (tested with other free cables, an SVD basis, a shifted t_p and permuted cables).

    The walk. On a line the walk moves so that the line's own strip lies on its left
    (counter-clockwise). The next vertex is the nearest crossing ahead with another cable's
    *relevant* line: the far line of a strip the point is in (leaving it), or the near line of
    a strip it is outside of (entering it); the walk switches to that line. A zero-length step
    is taken when the point is already on a line it is about to leave (degenerate vertex).
    Along the walk the number of satisfied strips never decreases: a strip is left only at its
    boundary, where the walk turns left and stays in it. Between two increases the walk goes
    around the boundary of the region of the satisfied strips, so it either enters a new strip
    before its accumulated turn reaches 2 pi, or that region misses some strip and the feasible
    set is empty. Once all m strips are satisfied the walk is on the polygon's boundary and
    goes around it once; it stops when it takes again the line it entered the boundary on (a
    line holds one edge of a convex polygon), or after a turn of 2 pi. At most m increases,
    each within O(m) steps of O(m) work: no iteration to convergence, no enumeration of line
    pairs.

    The start: the walk starts from the min-norm solution (the paper's W^+ f, lambda_0 from a
    2 x 2 system), kept inside the strips of the two free cables, with a first ray along
    +lambda_1 onto the boundary. On the CoGiRo cases W^+ f is admissible 99.9 % of the time, so
    the walk takes k + 1 passes over the cables for a k-gon (median 5, p95 6). (With an
    explicit ``basis`` it starts at the crossing of two lower-bound lines instead.)

    Degenerate cases: parallel lines never cross (|n_j . d| below 1e-13 of the scale counts
    as parallel, which also makes a row of N that is zero up to rounding a pure in/out test);
    a vertex on several lines is walked through with zero-length steps; a polygon reduced to a
    segment (t_min = t_max on one cable, or a strip thinner than the tolerance) or to a point
    gives the segment's midpoint or the point (when twice the area is below 1e-9 times the
    squared extent, the length-weighted centroid of the boundary is used instead of the area
    centroid: a segment's midpoint). Should the walk ever exceed its step bound (never
    observed in the tests and the fuzzing), the brute-force polygon answers and
    ``used_fallback`` says so.

``"qp"``: any m. ``min ||t - t_mid||^2 s.t. W t = f, t_min <= t <= t_max`` (t_mid the middle of
the bounds) with a solver shipped with Drake (Clarabel by default, or OSQP), in a program built
once (`QpTensionDistribution`) whose coefficients are updated per call.

``"brute_force"``: m = n + 2; all crossings of the 2m bound lines in lambda space, the feasible
ones ordered by angle around their mean, then the same centroid. The reference of the tests.

Infeasible wrenches: ``feasible=False`` always flags the answer, and ``tensions`` is then a
best effort that still satisfies W t = f exactly: the t minimising the largest bound violation
``max_i max(t_min,i - t_i, t_i - t_max,i)`` (an LP: for polygon/brute_force solved exactly in
lambda space over the vertices of the 3-D problem; for qp a Clarabel LP). ``max_violation``
reports that largest violation (its optimal value is the same for all methods). A wrench matrix
of rank < n gives ``status="rank_deficient"`` and the least-squares tensions clipped to the
bounds (W t = f cannot hold then).

Feasibility tolerance: a bound may be exceeded by ``tolerance`` (default 1e-9 times the largest
bound magnitude, >= 1e-9 N); in particular a polygon whose optimal largest violation is below it
(a point, within rounding) is feasible. The tensions of a feasible polygon/brute_force result are
then put on their bounds (a change below the tolerance), so feasible means t_min <= t <= t_max.

Speed. The paper's point is a TD fast enough for a 2 kHz loop. Target here: a median of at
most 30 us a call in Python for "polygon", everything from (W, f) included; see
``benchmarks/tension_distribution.py`` for the measured numbers (about 20-25 us on this
machine when it is quiet). What it took (numpy on 8-vectors is call-overhead bound):

* No pseudo-inverse and no SVD (30 us and 18 us alone). W = [W1 W2] with W1 the n columns of
  the non-free cables: ONE n x n solve with an n x 3 right-hand side [f, W2] gives
  t_p = [W1^-1 f; 0] and N = [W1^-1 W2; -I], a valid null-space basis. The free cables default
  to the last two, which keeps cond(W1) <= 21 over the CoGiRo test workspace (the worst pairs
  reach 7e4); any pair can be chosen (``free_cables``), and a singular or badly conditioned W1
  falls back to the SVD basis.
* The solve and the 3 x 3 Gram product of its result (which gives the start W^+ f) are one
  compiled call, `_kernels.partition_solve_into` (LU with partial pivoting; ~1 us, where numpy's
  gufunc solve and dot cost ~8 us of call overhead); an exactly singular W1 makes it report
  failure and the SVD basis answers. The ``tolist()`` that follows is the last numpy call
  before the result's array.
* Everything after the solve is plain Python floats: the walk handles each cable with ~10
  scalar operations per pass (a pass costs ~1.7 us for 8 cables), where each numpy call on
  an 8-vector would cost 1-2 us. Starting at W^+ f instead of a corner of the free cables'
  box cut the passes from a mean of 7.0 (p95 11, max 21) to 5.3 (p95 6, max 9); entering the
  polygon does not repeat the pass; the walk ends on line identity instead of walking back to
  the first vertex.
* The vertices are kept as the walk's tuples; ``TensionResult.vertices`` builds the array on
  access.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _kernels

METHODS = ("polygon", "qp", "brute_force")

_TWO_PI = 2.0 * math.pi
_TURN_DONE = _TWO_PI - 1e-9          # a full turn, with room for rounding
_PARALLEL = 1e-13                    # |n_j . d| below this times max|n|_1 |d|_1: parallel lines
_DEGENERATE_AREA = 1e-9              # 2|A| below this times extent^2: segment or point
_ILL_CONDITIONED = 1e8               # trace N^T N above this (|N| ~ 1e4): W1 unusable

@dataclasses.dataclass(frozen=True, eq=False)
class TensionResult:
    """Outcome of `distribute`.

    Attributes:
        tensions: (m,) cable tensions [N]. If ``feasible`` is False, a flagged best effort
            (module docstring): W t = f holds, the bounds do not.
        feasible: whether ``tensions`` satisfies W t = f and the bounds (within ``tolerance``).
        method: "polygon", "qp" or "brute_force".
        status: "ok"; "empty" (no admissible tensions); "rank_deficient" (rank W < n);
            "solver_failed" (qp: the solver stopped without a verdict); "non_finite" (W or
            the wrench has a NaN or an infinity: tensions are NaN, so nothing uses them silently).
        max_violation: largest bound violation of ``tensions`` [N] (<= tolerance when feasible).
        vertices: (k, 2) feasible-polygon vertices in lambda space (t = t_p + N lambda of
            `particular_and_null_space`, or of the ``basis`` given), in walk order
            (counter-clockwise) for polygon, angle order for brute_force; None for qp or when
            the polygon is empty. (A property over the field ``polygon``.)
        iterations: polygon: walk steps (passes over the m cables); qp: solver iterations;
            brute_force: line pairs tried.
        used_fallback: polygon only: the walk hit its step bound and brute force answered.
    """

    tensions: np.ndarray
    feasible: bool
    method: str
    status: str
    max_violation: float
    polygon: tuple | None = dataclasses.field(default=None, repr=False)
    iterations: int | None = None
    used_fallback: bool = False

    @property
    def vertices(self) -> np.ndarray | None:
        """(k, 2) array of the polygon's vertices (built on access from ``polygon``, the
        vertices as a tuple of (x, y) pairs: the walk's own data, kept as it is for speed)."""
        return None if self.polygon is None else np.array(self.polygon, dtype=float).reshape(-1, 2)


# --- inputs -----------------------------------------------------------------------------------

def _bound_list(name: str, value, m: int) -> list:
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


def _prepare(W, wrench, t_min, t_max, tolerance):
    W = np.asarray(W, dtype=float)
    f = np.asarray(wrench, dtype=float)
    if W.ndim != 2 or f.shape != (W.shape[0],):
        raise ValueError(f"W {W.shape} and wrench {f.shape} given; W (n, m) and wrench (n,) required")
    m = W.shape[1]
    lo = t_min.tolist() if type(t_min) is np.ndarray and t_min.shape == (m,) and \
        t_min.dtype == float else _bound_list("t_min", t_min, m)
    hi = t_max.tolist() if type(t_max) is np.ndarray and t_max.shape == (m,) and \
        t_max.dtype == float else _bound_list("t_max", t_max, m)
    if not math.isfinite(sum(lo) + sum(hi)):
        raise ValueError("t_min/t_max: non-finite bounds given; finite bounds required")
    big = max(1.0, -min(lo), max(hi))
    # (t_min <= t_max is checked when the result is infeasible, the only case it can cause)
    eps = 1e-9 * big if tolerance is None else float(tolerance)
    return W, f, lo, hi, eps


# --- the null-space parametrisation t = t_p + N lambda ----------------------------------------

_REST: dict = {}


def _rest_columns(m: int, a: int, b: int):
    key = (m, a, b)
    rest = _REST.get(key)
    if rest is None:
        if not (0 <= a < m and 0 <= b < m and a != b):
            raise ValueError(f"free_cables: ({a}, {b}) given; two distinct cables in [0, {m}) required")
        rest = [i for i in range(m) if i != a and i != b]
        _REST[key] = rest = (np.array(rest), rest)
    return rest


def _partition_basis(W, f, a: int, b: int):
    """(t_p, NX, NY, lambda_0, scale) as Python lists from one solve, or None if W1 is unusable.

    N = [W1^-1 W2; -I] (rows a, b = -e1, -e2), t_p = [W1^-1 f; 0]. lambda_0 minimises
    ||t_p + N lambda|| (the paper's W^+ f), from the Gram matrix of [W1^-1 f, W1^-1 W2] (one
    3x3 product); scale = sqrt(2 trace N^T N) >= max_i |n_i|_1.
    """
    n, m = W.shape
    default = a == m - 2 and b == m - 1
    idx, rest = _rest_columns(m, a, b)
    # one compiled call: the n x n solve with [f, W_a, W_b] and the 3 x 3 Gram product (numpy's
    # solve and dot on these sizes cost ~8 us of call overhead, the kernel ~1 us)
    xt = np.empty((3, n))
    gram = np.empty((3, 3))
    if not _kernels.partition_solve_into(_kernels.as_f64(W), _kernels.as_f64(f), idx, a, b, xt, gram):
        return None                # W1 singular
    (_, g01, g02), (_, g11, g12), (_, _, g22) = gram.tolist()
    xp, xa, xb = xt.tolist()
    g11 += 1.0                     # N^T N = X^T X + I (the two rows -e1, -e2)
    g22 += 1.0
    det = g11 * g22 - g12 * g12
    if not (math.isfinite(det + g01 + g02) and g11 + g22 < _ILL_CONDITIONED and det > 0.0):
        return None
    start = ((g12 * g02 - g22 * g01) / det, (g12 * g01 - g11 * g02) / det)
    scale = math.sqrt(2.0 * (g11 + g22))
    if default:
        xp += [0.0, 0.0]
        xa += [-1.0, 0.0]
        xb += [0.0, -1.0]
        return xp, xa, xb, start, scale
    tp = [0.0] * m
    nx = [0.0] * m
    ny = [0.0] * m
    for k, i in enumerate(rest):
        tp[i] = xp[k]
        nx[i] = xa[k]
        ny[i] = xb[k]
    nx[a] = -1.0
    ny[b] = -1.0
    return tp, nx, ny, start, scale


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

    For m = n + 2 this is the partition basis `distribute` uses (one n x n solve; the rows of
    N for ``free_cables``, default the last two cables, are the identity), else the SVD basis.
    Raises ValueError when rank W < n.
    """
    W = np.asarray(W, dtype=float)
    f = np.asarray(wrench, dtype=float)
    n, m = W.shape
    if m == n + 2:
        a, b = (m - 2, m - 1) if free_cables is None else free_cables
        got = _partition_basis(W, f, int(a), int(b))
        if got is not None:
            tp, nx, ny, _, _ = got
            return np.array(tp), np.column_stack((nx, ny))
    got = _svd_basis(W, f)
    if got is None:
        raise ValueError("W has rank < n: no exact solution of W t = wrench in general")
    return got


def _lists_from_basis(basis, m):
    tp, N = basis
    tp = np.asarray(tp, dtype=float)
    N = np.asarray(N, dtype=float)
    if tp.shape != (m,) or N.shape != (m, 2):
        raise ValueError(f"basis: t_p {tp.shape} and N {N.shape} given; ({m},) and ({m}, 2) required")
    return tp.tolist(), N[:, 0].tolist(), N[:, 1].tolist()


def _start_pair(nx, ny):
    """Two rows of N far from parallel: the largest row, then the most perpendicular to it."""
    m = len(nx)
    a = max(range(m), key=lambda i: abs(nx[i]) + abs(ny[i]))
    b = max(range(m), key=lambda j: abs(nx[a] * ny[j] - ny[a] * nx[j]))
    return a, b


# --- the polygon -----------------------------------------------------------------------------

def _vertex_start(nx, ny, lo, a, b):
    """Start on the crossing of the lower lines of cables a and b, along line a (strip a on
    the left): (x, y, dx, dy, on_line=True, a)."""
    det = nx[a] * ny[b] - ny[a] * nx[b]
    return ((lo[a] * ny[b] - ny[a] * lo[b]) / det, (nx[a] * lo[b] - lo[a] * nx[b]) / det,
            ny[a], -nx[a], True, a)


def _walk(rows, eps, scale, start):
    """Edge walk of the feasible polygon (module docstring).

    ``rows``: per cable (j, n_jx, n_jy, lo_j, hi_j). ``scale``: max_j |n_j|_1 (or a bound of
    it). ``start``: (x, y, dx, dy, on_line[, a]): a point and a direction; on_line=True: a
    point on the lower line of cable a, whose strip is on the left of (dx, dy);
    on_line=False: a point inside the strips of two non-parallel cables (a first step along
    (dx, dy), a ray that is no edge, lands on a line).

    Returns (vertices or None, steps, ok): the polygon's vertices as (x, y) tuples in
    counter-clockwise order (None: empty; the first one may be a point inside an edge when the
    start is inside the polygon), the number of steps (passes over the m cables), and False if
    the step bound was reached or no crossing was found (not expected; the caller then falls
    back to brute force).

    Parallel lines: |n_j . d| <= 1e-13 scale |d|_1 counts as parallel (no crossing); this also
    makes a row of N that is zero up to rounding (a cable whose tension the wrench fixes) a
    pure in/out test. On line i, n_i . d is exactly 0.0 anyway (the same two products,
    negated). The turn at an exit has the sign of n_j . d by construction, so exits always
    turn left and the 2 pi count is exact.
    """
    m = len(rows)
    vx, vy, dx, dy, on_line = start[:5]
    virtual = not on_line
    line_j = start[5] if on_line else -1    # the current line: cable, upper?
    line_up = False
    inf = math.inf
    atan2 = math.atan2
    cap = 4 * m * m + 8
    step = 0
    par = _PARALLEL * scale
    # Phase 1: into the polygon (one step when the start is in it).
    best_in = -1
    turn = 0.0
    fresh = True
    carried = True             # phase 2 starts with the event of phase 1's last step
    while True:
        if step == cap:
            return None, step, False
        step += 1
        amin = inf
        jmin = -1
        upper = False
        n_in = 0
        cp = par * (abs(dx) + abs(dy))
        cn = -cp
        for j, u, v, l, h in rows:
            g = u * vx + v * vy
            if g < l - eps:                  # below strip j: its lower line is ahead if c > 0
                c = u * dx + v * dy
                if c > cp:
                    al = (l - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = False
            elif g > h + eps:                # above strip j
                c = u * dx + v * dy
                if c < cn:
                    al = (h - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = True
            else:                            # in strip j: the line ahead is the one we leave by
                n_in += 1
                c = u * dx + v * dy
                if c > cp:
                    al = (h - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = True
                elif c < cn:
                    al = (l - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = False
        if n_in == m and not virtual:
            break                            # on the polygon's boundary: this event is an exit
        if n_in > best_in:
            best_in = n_in
            turn = 0.0
            fresh = True
        if jmin < 0:
            return None, step, False
        if amin > 0.0:
            vx += amin * dx
            vy += amin * dy
            if fresh:          # count the turns from the first edge walked: a loop is 2 pi
                turn = 0.0
                fresh = False
        # (amin <= 0: a line through the point, left at once: zero-length step)
        r = rows[jmin]
        if upper:
            ex = -r[2]
            ey = r[1]
        else:
            ex = r[2]
            ey = -r[1]
        line_j = jmin
        line_up = upper
        if virtual:            # the first ray is no edge: count turns from the next edge
            virtual = False
            turn = 0.0
            fresh = True
            dx = ex
            dy = ey
            if n_in == m:      # it left the polygon's interior: now on its boundary
                carried = False
                break
        else:
            turn += atan2(dx * ey - dy * ex, dx * ex + dy * ey)
            if turn >= _TURN_DONE:
                return None, step, True      # around the satisfied region, no new strip: empty
            dx = ex
            dy = ey
    # Phase 2: around the polygon from its boundary point (x0, y0) on line (line_j, line_up);
    # every strip is satisfied, so only exits occur. Ends when the walk takes that line again
    # after having moved: a line holds one edge of the convex polygon, so the walk is then at
    # the start of the edge through (x0, y0), whose rest is the closing edge. A turn of 2 pi
    # ends it too (a polygon reduced to a point, or a twin line taken instead).
    x0 = vx
    y0 = vy
    verts = [(vx, vy)]
    turn = 0.0
    fresh = True
    tol0 = 1e-12 * (1.0 + abs(x0) + abs(y0))   # rounding: a sliver's vertices stay
    while True:
        if carried:
            carried = False
        else:
            if step == cap:
                return verts, step, False
            step += 1
            amin = inf
            jmin = -1
            upper = False
            cp = par * (abs(dx) + abs(dy))
            cn = -cp
            for j, u, v, l, h in rows:
                c = u * dx + v * dy
                if c > cp:
                    al = (h - u * vx - v * vy) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = True
                elif c < cn:
                    al = (l - u * vx - v * vy) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = False
        if jmin < 0:
            return verts, step, False
        if amin > 0.0:
            vx += amin * dx
            vy += amin * dy
            verts.append((vx, vy))
            if fresh:
                turn = 0.0
                fresh = False
        r = rows[jmin]
        if upper:
            ex = -r[2]
            ey = r[1]
        else:
            ex = r[2]
            ey = -r[1]
        turn += atan2(dx * ey - dy * ex, dx * ex + dy * ey)
        if turn >= _TURN_DONE or (jmin == line_j and upper == line_up and not fresh):
            if len(verts) > 1 and abs(vx - x0) + abs(vy - y0) <= tol0:
                verts.pop()    # back at the first vertex
            return verts, step, True
        dx = ex
        dy = ey


def _centroid(verts):
    """Area centroid of a closed polygon (shoelace over every edge, the closing one included),
    relative to its first vertex for accuracy; the boundary's centroid when the area vanishes
    (a segment gives its midpoint), the vertex for a single point."""
    x0, y0 = verts[0]
    if len(verts) == 1:
        return x0, y0
    a2 = 0.0
    cx = 0.0
    cy = 0.0
    ext = 0.0
    px = verts[-1][0] - x0      # closing edge: last vertex -> first vertex
    py = verts[-1][1] - y0
    for x, y in verts:
        x -= x0
        y -= y0
        cr = px * y - x * py
        a2 += cr
        cx += (px + x) * cr
        cy += (py + y) * cr
        e = abs(x) + abs(y)
        if e > ext:
            ext = e
        px = x
        py = y
    if abs(a2) > _DEGENERATE_AREA * ext * ext:
        a2 *= 3.0
        return x0 + cx / a2, y0 + cy / a2
    # segment or point: length-weighted edge midpoints
    sl = 0.0
    sx = 0.0
    sy = 0.0
    px, py = verts[-1]
    for x, y in verts:
        ln = math.hypot(x - px, y - py)
        sl += ln
        sx += ln * (x + px)
        sy += ln * (y + py)
        px = x
        py = y
    if sl <= 0.0:
        return x0, y0
    return 0.5 * sx / sl, 0.5 * sy / sl


_PAIRS: dict = {}
_TRIPLES: dict = {}


def _brute_vertices(rows, eps):
    """All feasible crossings of the 2m bound lines, ordered by angle around their mean."""
    _, nx, ny, lo, hi = (list(c) for c in zip(*rows))
    m = len(nx)
    pairs = _PAIRS.get(m)
    if pairs is None:
        i, j = np.triu_indices(2 * m, 1)
        keep = (i % m) != (j % m)          # the two lines of one cable are parallel
        _PAIRS[m] = pairs = (i[keep], j[keep])
    i, j = pairs
    A = np.array([nx + nx, ny + ny])       # (2, 2m): normals of lower then upper lines
    c = np.array(lo + hi)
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
    feas = ok & np.all((g >= np.array(lo) - eps) & (g <= np.array(hi) + eps), axis=1)
    px, py = px[feas], py[feas]
    if px.size == 0:
        return None, len(i)
    order = np.argsort(np.arctan2(py - py.mean(), px - px.mean()), kind="stable")
    return list(zip(px[order].tolist(), py[order].tolist())), len(i)


def _min_max_violation(rows):
    """lambda minimising max_i max(lo_i - n_i.lambda, n_i.lambda - hi_i): (lambda_x, lambda_y, s).

    An LP in (lambda, s) whose optimum is a vertex of 3 active constraints; all triples of the
    2m constraints are solved at once (used for infeasible cases only)."""
    _, nx, ny, lo, hi = (list(c) for c in zip(*rows))
    m = len(nx)
    A = np.empty((2 * m, 3))                # rows a.(lambda, s) <= r
    A[:m, 0] = -np.asarray(nx)
    A[:m, 1] = -np.asarray(ny)
    A[m:, 0] = nx
    A[m:, 1] = ny
    A[:, 2] = -1.0
    r = np.concatenate((-np.asarray(lo), np.asarray(hi)))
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


def _tensions(tp, nx, ny, lx, ly, tmin, tmax):
    """t = t_p + N lambda and its largest bound violation (>= 0)."""
    t = []
    worst = 0.0
    for p, u, v, a, b in zip(tp, nx, ny, tmin, tmax):
        x = p + u * lx + v * ly
        t.append(x)
        if a - x > worst:
            worst = a - x
        elif x - b > worst:
            worst = x - b
    return t, worst


def _max_violation(t, lo_b, hi_b):
    worst = 0.0
    for x, a, b in zip(t, lo_b, hi_b):
        worst = max(worst, a - x, x - b)
    return worst


def _lambda_methods(method, W, f, tmin, tmax, eps, free_cables, basis):
    n, m = W.shape
    if m != n + 2:
        raise ValueError(f"method {method!r}: m = n + 2 cables required (W is {n} x {m}); use 'qp'")
    got = None
    if basis is None:
        a, b = (m - 2, m - 1) if free_cables is None else (int(free_cables[0]), int(free_cables[1]))
        got = _partition_basis(W, f, a, b)
        if got is None:
            basis = _svd_basis(W, f)
            if basis is None:
                t = np.clip(np.linalg.lstsq(W, f, rcond=None)[0], tmin, tmax)
                return TensionResult(t, False, method, "rank_deficient",
                                     _max_violation(t.tolist(), tmin, tmax))
    if got is None:
        tp, nx, ny = _lists_from_basis(basis, m)
        scale = max([abs(u) + abs(v) for u, v in zip(nx, ny)])
    else:
        tp, nx, ny, (sx, sy), scale = got
    rows = [(j, u, v, x - p, y - p) for j, u, v, x, y, p in zip(range(m), nx, ny, tmin, tmax, tp)]
    fallback = False
    if method == "polygon":
        if got is None:
            a, b = _start_pair(nx, ny)
            start = _vertex_start(nx, ny, [r[3] for r in rows], a, b)
        else:
            # the min-norm point W^+ f, kept inside the strips of the free cables (whose rows
            # are -e1, -e2), so that two non-parallel strips are satisfied from the start
            ra = rows[a]
            rb = rows[b]
            sx = -ra[4] if sx < -ra[4] else (-ra[3] if sx > -ra[3] else sx)
            sy = -rb[4] if sy < -rb[4] else (-rb[3] if sy > -rb[3] else sy)
            start = (sx, sy, 1.0, 0.0, False)
        verts, its, ok = _walk(rows, eps, scale, start)
        if not ok:
            fallback = True
            verts, _ = _brute_vertices(rows, eps)
    else:
        verts, its = _brute_vertices(rows, eps)
    if verts is None:
        for x, y in zip(tmin, tmax):
            if not x <= y:
                raise ValueError(f"t_min/t_max: {x} and {y} given; t_min <= t_max required")
        lx, ly, s = _min_max_violation(rows)
        if s > eps:
            t, worst = _tensions(tp, nx, ny, lx, ly, tmin, tmax)
            return TensionResult(np.array(t), False, method, "empty", worst, None, its, fallback)
        verts = [(lx, ly)]          # a point within rounding: feasible
    lx, ly = _centroid(verts)
    t, worst = _tensions(tp, nx, ny, lx, ly, tmin, tmax)
    if worst > 0.0:   # feasible, so within the tolerance (rounding): put t on its bounds
        t = [a if x < a else (b if x > b else x) for x, a, b in zip(t, tmin, tmax)]
        worst = 0.0
    return TensionResult(np.array(t), True, method, "ok", worst, tuple(verts), its, fallback)


# --- the QP baseline -------------------------------------------------------------------------

class QpTensionDistribution:
    """The QP ``min ||t - t_mid||^2 s.t. W t = f, t_min <= t <= t_max``, built once and reused.

    The MathematicalProgram and its bindings are created in the constructor; `solve` only
    updates coefficients (``UpdateCoefficients`` of the equality constraint and of the cost,
    ``set_bounds`` of the box) and calls the solver, so repeated calls cost the solve alone.
    ``solver``: "clarabel" (default; an interior-point method with an infeasibility
    certificate) or "osqp". Infeasible problems get the best effort of the module docstring
    from a second prebuilt program (an LP, Clarabel).
    """

    def __init__(self, num_cables: int, num_dofs: int = 6, *, solver: str = "clarabel"):
        from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver

        self.num_cables = m = int(num_cables)
        self.num_dofs = n = int(num_dofs)
        if solver not in ("clarabel", "osqp"):
            raise ValueError(f"solver: {solver!r} given; 'clarabel' or 'osqp' required")
        self.solver_name = solver
        self._solver = ClarabelSolver() if solver == "clarabel" else OsqpSolver()
        if not self._solver.available():
            raise RuntimeError(f"{solver} is not available in this Drake build")
        prog = MathematicalProgram()
        t = prog.NewContinuousVariables(m, "t")
        self._t = t
        self._mid = np.zeros(m)
        self._cost = prog.AddQuadraticCost(2.0 * np.eye(m), np.zeros(m), t, is_convex=True)
        self._eq = prog.AddLinearEqualityConstraint(np.ones((n, m)), np.zeros(n), t)
        self._box = prog.AddBoundingBoxConstraint(np.zeros(m), np.ones(m), t)
        self.prog = prog
        # best effort: min s s.t. W t = f, t - s <= t_max, t_min <= t + s
        lp = MathematicalProgram()
        ts = lp.NewContinuousVariables(m + 1, "ts")
        lp.AddLinearCost(np.r_[np.zeros(m), 1.0], 0.0, ts)
        self._lp_eq = lp.AddLinearEqualityConstraint(np.ones((n, m + 1)), np.zeros(n), ts)
        A = np.zeros((2 * m, m + 1))
        A[:m, :m] = np.eye(m)
        A[m:, :m] = np.eye(m)
        A[:m, m] = -1.0
        A[m:, m] = 1.0
        self._lp_A = A
        self._lp_in = lp.AddLinearConstraint(A, np.full(2 * m, -np.inf), np.full(2 * m, np.inf), ts)
        self._lp_ts = ts
        self._lp = lp
        self._lp_solver = ClarabelSolver()

    def solve(self, W, wrench, t_min, t_max, *, tolerance=None) -> TensionResult:
        """One call of the reused program; returns a `TensionResult` (method "qp")."""
        from pydrake.solvers import SolutionResult

        W, f, tmin, tmax, eps = _prepare(W, wrench, t_min, t_max, tolerance)
        if W.shape != (self.num_dofs, self.num_cables):
            raise ValueError(f"W {W.shape} given; ({self.num_dofs}, {self.num_cables}) required")
        lb = np.array(tmin)
        ub = np.array(tmax)
        mid = 0.5 * (lb + ub)
        if not np.array_equal(mid, self._mid):
            self._cost.evaluator().UpdateCoefficients(2.0 * np.eye(self.num_cables), -2.0 * mid,
                                                      0.0, True)
            self._mid = mid
        self._eq.evaluator().UpdateCoefficients(W, f)
        self._box.evaluator().set_bounds(lb, ub)
        result = self._solver.Solve(self.prog)
        details = result.get_solver_details()
        its = int(getattr(details, "iterations", getattr(details, "iter", -1)))
        if result.is_success():
            t = result.GetSolution(self._t)
            viol = _max_violation(t.tolist(), tmin, tmax)
            resid = float(np.abs(W @ t - f).max())
            if viol <= max(eps, 1e-6 * max(1.0, float(np.abs(ub).max()))) and \
                    resid <= 1e-6 * max(1.0, float(np.abs(f).max())):
                return TensionResult(t, True, "qp", "ok", viol, None, its)
        sr = result.get_solution_result()
        status = "empty" if sr in (SolutionResult.kInfeasibleConstraints,
                                   SolutionResult.kInfeasibleOrUnbounded) else "solver_failed"
        t = self._best_effort(W, f, lb, ub)
        return TensionResult(t, False, "qp", status, _max_violation(t.tolist(), tmin, tmax),
                             None, its)

    def _best_effort(self, W, f, lb, ub):
        m = self.num_cables
        self._lp_eq.evaluator().UpdateCoefficients(np.c_[W, np.zeros(W.shape[0])], f)
        self._lp_in.evaluator().UpdateCoefficients(self._lp_A, np.r_[np.full(m, -np.inf), lb],
                                                   np.r_[ub, np.full(m, np.inf)])
        result = self._lp_solver.Solve(self._lp)
        if result.is_success():
            return result.GetSolution(self._lp_ts)[:m]
        return np.clip(np.linalg.lstsq(W, f, rcond=None)[0], lb, ub)


_QP_CACHE: dict = {}


def _qp_for(n: int, m: int) -> QpTensionDistribution:
    qp = _QP_CACHE.get((n, m))
    if qp is None:
        _QP_CACHE[(n, m)] = qp = QpTensionDistribution(m, n)
    return qp


# --- public entry point -----------------------------------------------------------------------

def distribute(W, wrench, t_min, t_max, method: str = "polygon", *, free_cables=None, basis=None,
               tolerance: float | None = None) -> TensionResult:
    """Tension distribution of eq. 9: admissible t with ``W t = wrench`` (module docstring).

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
    W = np.asarray(W, dtype=float)
    if not np.isfinite(W.sum() + np.sum(wrench)):
        # garbage in: flagged and counted, and NaN so that nothing downstream uses it silently
        # (Drake's solvers abort the process on non-finite coefficients)
        return TensionResult(np.full(W.shape[1], np.nan), False, method, "non_finite", math.inf)
    if method == "qp":
        return _qp_for(*W.shape).solve(W, wrench, t_min, t_max, tolerance=tolerance)
    if method not in METHODS:
        raise ValueError(f"method: {method!r} given; one of {METHODS} required")
    W, f, tmin, tmax, eps = _prepare(W, wrench, t_min, t_max, tolerance)
    return _lambda_methods(method, W, f, tmin, tmax, eps, free_cables, basis)
