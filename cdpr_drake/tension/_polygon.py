"""Compiled kernels of the polygon tension distribution (`tension`, eq. 9 by the method of the
paper's ref. [7]): the partition basis, the edge walk, the centroid and the tensions, and the
best effort of an empty polygon (the min-max violation LP, `lp3_into`, which also gives the
workspace's capacity margin and largest payload).

docs/theory/tension_distribution.md holds the method's description (the walk, the start, the
degenerate cases, the best effort); `tension.distribution` the numpy reference paths (brute
force, the min-max violation LP over every vertex); this module is the one implementation of the common path,
called by `tension.distribute`, `tension.distribute_many`, `workspace` and, as one compiled
call per sample, by `tension.PolygonDistribution.into`.

Layout. Per cable j, ``work[j] = (n_jx, n_jy, lo_j, hi_j, t_p,j)``: N's row, the strip
``lo_j <= n_j . lambda <= hi_j`` in lambda space and the particular solution.
``cols = (the n cables of W1 in order, a, b)``, a and b the free cables (rows -e1, -e2 of N).
``bounds = (t_min, t_max)`` as a (2, m) array. The walk writes its vertices into ``verts``, a
(`vertex_capacity`, 2) buffer.

Floating point. No fast-math, ``error_model="numpy"``, no fused multiply-add (LLVM contracts
nothing without fast-math flags), so each result is the IEEE-754 value of the operations as
written, the same on every machine; `_hypot` is CPython 3.11's ``math.hypot`` (not libm's),
so the segment midpoint is the one `math.hypot` gives.

Caching. These kernels compile in `_kernels`' (`partition_solve_into` and its LU):
`_kernels.COMPILED_SOURCES` lists this module, and `_cache.invalidate_stale` recompiles all of
them when any listed source changes.
"""

from __future__ import annotations

import math

import numpy as np

from .._kernels import _jit, partition_solve_into

# status codes of polygon_into
OK = 0            # feasible: out holds the tensions, verts[:k] the polygon
EMPTY = 1         # the walk found no polygon (the caller solves the min-max violation LP)
WALK_FAILED = 2   # the walk hit its step bound (the caller falls back to brute force)
UNUSABLE = 3      # W1 singular or ill-conditioned (the caller uses the SVD basis)
SCREENED = 4      # W or the wrench non-finite, or so large that the caller's finiteness test
#                   might overflow where this one did not: the caller decides
SHAPE = 5         # arrays of inconsistent shapes: nothing computed
UNSOLVED = 6      # empty, and the best-effort LP gave no certificate (the caller solves it)
BAD_BOUNDS = 7    # distribute_polygon: non-finite bounds (the caller reports them)

_TWO_PI = 2.0 * math.pi
_TURN_DONE = _TWO_PI - 1e-9          # a full turn, with room for rounding
_PARALLEL = 1e-13                    # |n_j . d| below this times max|n|_1 |d|_1: parallel lines
_DEGENERATE_AREA = 1e-9              # 2|A| below this times extent^2: segment or point
_ILL_CONDITIONED = 1e8               # trace N^T N above this (|N| ~ 1e4): W1 unusable
_SCREEN = 1e300                      # sum |W| + sum |f| below this: no sum of them overflows
_T27 = 134217729.0                   # 2^27 + 1, Veltkamp's splitting constant


def vertex_capacity(m: int) -> int:
    """Rows of the vertex buffer: the walk's step bound 4 m^2 + 8, plus its first vertex."""
    return 4 * m * m + 9


@_jit
def _hypot(x, y):
    """CPython 3.11's ``math.hypot(x, y)`` (Modules/mathmodule.c, vector_norm: power-of-two
    scaling, Veltkamp-Dekker squaring, compensated sum, a corrected square root), operation for
    operation, so that the segment midpoint of `centroid` is bitwise `math.hypot`'s."""
    x = abs(x)
    y = abs(y)
    big = 0.0
    if x > big:
        big = x
    if y > big:
        big = y
    if math.isinf(big):
        return big
    if math.isnan(x) or math.isnan(y):
        return math.nan
    if big == 0.0:
        return big
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    frac3 = 0.0
    max_e = math.frexp(big)[1]
    if max_e < -1023:                # subnormal: divide by the largest instead of scaling
        for v in (x, y):
            v /= big
            v = v * v
            old = csum
            csum += v
            frac1 += (old - csum) + v
        return big * math.sqrt(csum - 1.0 + frac1)
    scale = math.ldexp(1.0, -max_e)
    for v in (x, y):
        v *= scale
        t = v * _T27
        hi = t - (t - v)
        lo = v - hi
        v = hi * hi
        old = csum
        csum += v
        frac1 += (old - csum) + v
        v = 2.0 * hi * lo
        old = csum
        csum += v
        frac2 += (old - csum) + v
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    v = h
    t = v * _T27
    hi = t - (t - v)
    lo = v - hi
    v = -hi * hi
    old = csum
    csum += v
    frac1 += (old - csum) + v
    v = -2.0 * hi * lo
    old = csum
    csum += v
    frac2 += (old - csum) + v
    v = -lo * lo
    old = csum
    csum += v
    frac3 += (old - csum) + v
    v = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + v / (2.0 * h)) / scale


# --- the null-space parametrisation t = t_p + N lambda ----------------------------------------

@_jit
def partition_into(W, f, cols, bounds, work):
    """Eq. 9's t = t_p + N lambda by the partition basis (ref. [7] Section 3;
    `tension.particular_and_null_space`), and the strips of the bounds.

    W = [W1 W2] with W1 the columns cols[:n] and W2 those of the free cables a = cols[n],
    b = cols[n + 1]: ONE n x n solve X = W1^-1 [f, W_a, W_b]
    (`_kernels.partition_solve_into`) gives t_p = [W1^-1 f; 0] and N = [W1^-1 W2; -I]
    (rows a, b = -e1, -e2). Writes ``work`` (the module docstring's layout; lo, hi from
    ``bounds``). Returns (usable, x0, y0, scale): lambda_0 minimising ||t_p + N lambda||
    (the paper's W^+ f) from the Gram matrix X^T X (N^T N = X^T X + I), and
    scale = sqrt(2 trace N^T N) >= max_i |n_i|_1; usable is False when W1 is singular or
    N's entries exceed ~1e4 (trace N^T N >= 1e8), and ``work`` is then not written.
    """
    n = W.shape[0]
    m = n + 2
    a = cols[n]
    b = cols[n + 1]
    xt = np.empty((3, n))
    gram = np.empty((3, 3))
    if not partition_solve_into(W, f, cols, a, b, xt, gram):
        return False, 0.0, 0.0, 0.0
    g01 = gram[0, 1]
    g02 = gram[0, 2]
    g11 = gram[1, 1] + 1.0             # N^T N = X^T X + I (the two rows -e1, -e2)
    g12 = gram[1, 2]
    g22 = gram[2, 2] + 1.0
    det = g11 * g22 - g12 * g12
    if not (math.isfinite(det + g01 + g02) and g11 + g22 < _ILL_CONDITIONED and det > 0.0):
        return False, 0.0, 0.0, 0.0
    x0 = (g12 * g02 - g22 * g01) / det
    y0 = (g12 * g01 - g11 * g02) / det
    scale = math.sqrt(2.0 * (g11 + g22))
    for k in range(n):
        i = cols[k]
        work[i, 0] = xt[1, k]
        work[i, 1] = xt[2, k]
        work[i, 4] = xt[0, k]
    work[a, 0] = -1.0
    work[a, 1] = 0.0
    work[a, 4] = 0.0
    work[b, 0] = 0.0
    work[b, 1] = -1.0
    work[b, 4] = 0.0
    for j in range(m):
        work[j, 2] = bounds[0, j] - work[j, 4]
        work[j, 3] = bounds[1, j] - work[j, 4]
    return True, x0, y0, scale


# --- the polygon -----------------------------------------------------------------------------

@_jit
def _edge_direction(work, j, upper):
    """The direction along line j (its upper bound if ``upper``) that keeps strip j on the
    left: the walk's next edge (ref. [7], Section 3)."""
    if upper:
        return -work[j, 1], work[j, 0]
    return work[j, 1], -work[j, 0]


@_jit
def walk_into(work, eps, scale, vx, vy, dx, dy, on_line, line, verts):
    """Edge walk of the feasible polygon of eq. 9 in lambda space (ref. [7] Section 3; the
    docs/theory/tension_distribution.md, "The walk").

    ``work``: the strips, rows (n_jx, n_jy, lo_j, hi_j, ...). ``scale``: max_j |n_j|_1 (or a
    bound of it). Start: the point (vx, vy) and the direction (dx, dy); on_line=True: a point on
    the lower line of cable ``line``, whose strip is on the left of (dx, dy); on_line=False: a
    point inside the strips of two non-parallel cables (a first step along (dx, dy), a ray that
    is no edge, lands on a line).

    Writes the polygon's vertices, counter-clockwise, into verts[:k] (the first one may be a
    point inside an edge when the start is inside the polygon) and returns (k, steps, ok):
    k = 0 for an empty polygon, steps the passes over the m cables, ok False if the step bound
    was reached or no crossing was found (not expected; the caller then falls back to brute
    force, and k means nothing).

    Parallel lines: |n_j . d| <= 1e-13 scale |d|_1 counts as parallel (no crossing); this also
    makes a row of N that is zero up to rounding (a cable whose tension the wrench fixes) a
    pure in/out test. On line i, n_i . d is exactly 0.0 anyway (the same two products,
    negated). The turn at an exit has the sign of n_j . d by construction, so exits always
    turn left and the 2 pi count is exact.
    """
    m = work.shape[0]
    virtual = not on_line
    line_j = line if on_line else -1    # the current line: cable, upper?
    line_up = False
    cap = 4 * m * m + 8
    step = 0
    par = _PARALLEL * scale
    amin = math.inf
    jmin = -1
    upper = False
    # Phase 1: into the polygon (one step when the start is in it).
    best_in = -1
    turn = 0.0
    fresh = True
    carried = True             # phase 2 starts with the event of phase 1's last step
    while True:
        if step == cap:
            return 0, step, False
        step += 1
        amin = math.inf
        jmin = -1
        upper = False
        n_in = 0
        cp = par * (abs(dx) + abs(dy))
        cn = -cp
        for j in range(m):
            u = work[j, 0]
            v = work[j, 1]
            lo = work[j, 2]
            hi = work[j, 3]
            g = u * vx + v * vy
            if g < lo - eps:                 # below strip j: its lower line is ahead if c > 0
                c = u * dx + v * dy
                if c > cp:
                    al = (lo - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = False
            elif g > hi + eps:               # above strip j
                c = u * dx + v * dy
                if c < cn:
                    al = (hi - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = True
            else:                            # in strip j: the line ahead is the one we leave by
                n_in += 1
                c = u * dx + v * dy
                if c > cp:
                    al = (hi - g) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = True
                elif c < cn:
                    al = (lo - g) / c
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
            return 0, step, False
        if amin > 0.0:
            vx += amin * dx
            vy += amin * dy
            if fresh:          # count the turns from the first edge walked: a loop is 2 pi
                turn = 0.0
                fresh = False
        # (amin <= 0: a line through the point, left at once: zero-length step)
        ex, ey = _edge_direction(work, jmin, upper)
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
            turn += math.atan2(dx * ey - dy * ex, dx * ex + dy * ey)
            if turn >= _TURN_DONE:
                return 0, step, True         # around the satisfied region, no new strip: empty
            dx = ex
            dy = ey
    # Phase 2: around the polygon from its boundary point (x0, y0) on line (line_j, line_up);
    # every strip is satisfied, so only exits occur. Ends when the walk takes that line again
    # after having moved: a line holds one edge of the convex polygon, so the walk is then at
    # the start of the edge through (x0, y0), whose rest is the closing edge. A turn of 2 pi
    # ends it too (a polygon reduced to a point, or a twin line taken instead).
    x0 = vx
    y0 = vy
    verts[0, 0] = vx
    verts[0, 1] = vy
    k = 1
    turn = 0.0
    fresh = True
    tol0 = 1e-12 * (1.0 + abs(x0) + abs(y0))   # rounding: a sliver's vertices stay
    while True:
        if carried:
            carried = False
        else:
            if step == cap:
                return k, step, False
            step += 1
            amin = math.inf
            jmin = -1
            upper = False
            cp = par * (abs(dx) + abs(dy))
            cn = -cp
            for j in range(m):
                u = work[j, 0]
                v = work[j, 1]
                c = u * dx + v * dy
                if c > cp:
                    al = (work[j, 3] - u * vx - v * vy) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = True
                elif c < cn:
                    al = (work[j, 2] - u * vx - v * vy) / c
                    if al < amin:
                        amin = al
                        jmin = j
                        upper = False
        if jmin < 0:
            return k, step, False
        if amin > 0.0:
            vx += amin * dx
            vy += amin * dy
            verts[k, 0] = vx
            verts[k, 1] = vy
            k += 1
            if fresh:
                turn = 0.0
                fresh = False
        ex, ey = _edge_direction(work, jmin, upper)
        turn += math.atan2(dx * ey - dy * ex, dx * ex + dy * ey)
        if turn >= _TURN_DONE or (jmin == line_j and upper == line_up and not fresh):
            if k > 1 and abs(vx - x0) + abs(vy - y0) <= tol0:
                k -= 1         # back at the first vertex
            return k, step, True
        dx = ex
        dy = ey


@_jit
def centroid(verts, k):
    """The tensions' point of ref. [7] (Section 3): the area centroid of the closed polygon
    verts[:k] (shoelace over every edge, the closing one included), relative to its first
    vertex for accuracy; the boundary's centroid when twice the area is below 1e-9 times the
    squared extent (a segment gives its midpoint), the vertex for a single point. Returns
    (lambda_x, lambda_y)."""
    x0 = verts[0, 0]
    y0 = verts[0, 1]
    if k == 1:
        return x0, y0
    a2 = 0.0
    cx = 0.0
    cy = 0.0
    ext = 0.0
    px = verts[k - 1, 0] - x0      # closing edge: last vertex -> first vertex
    py = verts[k - 1, 1] - y0
    for i in range(k):
        x = verts[i, 0] - x0
        y = verts[i, 1] - y0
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
    px = verts[k - 1, 0]
    py = verts[k - 1, 1]
    for i in range(k):
        x = verts[i, 0]
        y = verts[i, 1]
        ln = _hypot(x - px, y - py)
        sl += ln
        sx += ln * (x + px)
        sy += ln * (y + py)
        px = x
        py = y
    if sl <= 0.0:
        return x0, y0
    return 0.5 * sx / sl, 0.5 * sy / sl


@_jit
def tensions_into(work, bounds, lx, ly, out):
    """Eq. 9's t = t_p + N lambda into ``out``; returns its largest bound violation (>= 0)."""
    worst = 0.0
    for j in range(work.shape[0]):
        x = work[j, 4] + work[j, 0] * lx + work[j, 1] * ly
        out[j] = x
        a = bounds[0, j]
        b = bounds[1, j]
        if a - x > worst:
            worst = a - x
        elif x - b > worst:
            worst = x - b
    return worst


@_jit
def finish_into(work, bounds, verts, k, out):
    """Eq. 9's tensions for a feasible polygon verts[:k]: t at its centroid (`centroid`), put on the
    bounds where it exceeds them by rounding (feasible means t_min <= t <= t_max)."""
    lx, ly = centroid(verts, k)
    if tensions_into(work, bounds, lx, ly, out) > 0.0:
        for j in range(out.shape[0]):
            x = out[j]
            if x < bounds[0, j]:
                out[j] = bounds[0, j]
            elif x > bounds[1, j]:
                out[j] = bounds[1, j]


# --- the best effort of an empty polygon: a 3-variable LP ----------------------------------------

LP_OPTIMAL = 0       # x holds an optimal vertex
LP_INFEASIBLE = 1    # the primal has no feasible point (its dual is unbounded)
LP_FAILED = 2        # no certificate within the pivot bound (not expected; the caller falls back)


@_jit
def _inverse3(M, out):
    """out = M^-1 (3 x 3) by cofactors; False when |det M| is below 1e-13 of the product of
    its rows' 1-norms (singular within rounding)."""
    c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
    c01 = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
    c02 = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
    det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
    size = 1.0
    for i in range(3):
        size *= abs(M[i, 0]) + abs(M[i, 1]) + abs(M[i, 2])
    if not abs(det) > 1e-13 * size:
        return False
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]) * inv
    out[1, 1] = (M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]) * inv
    out[2, 1] = (M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]) * inv
    out[0, 2] = (M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]) * inv
    out[1, 2] = (M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]) * inv
    out[2, 2] = (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]) * inv
    return True


@_jit
def lp3_into(A, r, c, basis, tol, x):
    """max c.x s.t. A x <= r for x in R^3 (A (K, 3)) by the simplex method on the dual,
    min r.y s.t. A^T y = c, y >= 0, from a dual-feasible ``basis`` (3 rows of A whose
    y = B^-1 c >= 0, B = A[basis]^T; overwritten with the final one).

    Each pivot works from the basis alone (a fresh inverse of the 3 x 3 B^T and one step of
    refinement, no updates that accumulate rounding): x = B^-T r_B solves a_k . x = r_k on
    the basis rows, and the reduced cost of a row k off the basis is its primal slack
    r_k - a_k . x. Optimal when every such slack is >= -tol (x is then feasible and, with
    y >= 0, complementary: optimal by LP duality). Otherwise the most violated row enters
    (Dantzig; Bland's smallest index after a degenerate pivot, against cycling) and the ratio
    test on y keeps the dual feasible; no ratio means the dual is unbounded, the primal
    infeasible. A start with some y < 0 is refused (LP_FAILED at pivot 0: the caller starts
    elsewhere). Returns (status, pivots); x is the final vertex."""
    K = A.shape[0]
    Bt = np.empty((3, 3))        # rows a_k of the basis: B^T
    inv = np.empty((3, 3))       # (B^T)^-1
    y = np.empty(3)
    d = np.empty(3)
    bland = False
    for it in range(8 * K + 16):
        for i in range(3):
            for j in range(3):
                Bt[i, j] = A[basis[i], j]
        if not _inverse3(Bt, inv):
            return LP_FAILED, it
        r0 = r[basis[0]]
        r1 = r[basis[1]]
        r2 = r[basis[2]]
        for j in range(3):
            x[j] = inv[j, 0] * r0 + inv[j, 1] * r1 + inv[j, 2] * r2
            y[j] = inv[0, j] * c[0] + inv[1, j] * c[1] + inv[2, j] * c[2]
        # one step of iterative refinement: the cofactor inverse alone leaves residuals of
        # cond(B) x rounding on the basis rows
        e0 = r0 - (Bt[0, 0] * x[0] + Bt[0, 1] * x[1] + Bt[0, 2] * x[2])
        e1 = r1 - (Bt[1, 0] * x[0] + Bt[1, 1] * x[1] + Bt[1, 2] * x[2])
        e2 = r2 - (Bt[2, 0] * x[0] + Bt[2, 1] * x[1] + Bt[2, 2] * x[2])
        for j in range(3):
            x[j] += inv[j, 0] * e0 + inv[j, 1] * e1 + inv[j, 2] * e2
        if it == 0:
            ymax = max(abs(y[0]), abs(y[1]), abs(y[2]))
            if min(y[0], y[1], y[2]) < -1e-12 * ymax:
                return LP_FAILED, 0
        enter = -1
        worst = -tol
        for k in range(K):
            if k == basis[0] or k == basis[1] or k == basis[2]:
                continue                 # reduced cost 0 (its slack is rounding)
            slack = r[k] - (A[k, 0] * x[0] + A[k, 1] * x[1] + A[k, 2] * x[2])
            if slack < worst:
                enter = k
                if bland:
                    break
                worst = slack
        if enter < 0:
            return LP_OPTIMAL, it
        for j in range(3):
            d[j] = inv[0, j] * A[enter, 0] + inv[1, j] * A[enter, 1] + inv[2, j] * A[enter, 2]
        dmax = max(abs(d[0]), abs(d[1]), abs(d[2]))
        leave = -1
        ratio = math.inf
        for i in range(3):
            if d[i] > 1e-12 * dmax:
                q = max(y[i], 0.0) / d[i]
                if q < ratio or (q == ratio and basis[i] < basis[leave]):
                    ratio = q
                    leave = i
        if leave < 0:
            return LP_INFEASIBLE, it
        bland = ratio <= 0.0
        basis[leave] = enter
    return LP_FAILED, 8 * K + 16


@_jit
def _strip_rows(work, A, r):
    """The rows of the min-max violation LP in (lambda, s): cable j's lower line as row 2j,
    -n_j . lambda - s <= -lo_j, its upper line as row 2j + 1, n_j . lambda - s <= hi_j."""
    for j in range(work.shape[0]):
        u = work[j, 0]
        v = work[j, 1]
        A[2 * j, 0] = -u
        A[2 * j, 1] = -v
        A[2 * j, 2] = -1.0
        r[2 * j] = -work[j, 2]
        A[2 * j + 1, 0] = u
        A[2 * j + 1, 1] = v
        A[2 * j + 1, 2] = -1.0
        r[2 * j + 1] = work[j, 3]


@_jit
def min_max_violation_from(work, bounds, basis):
    """The best effort of an empty polygon ((T6) of docs/theory/tension_distribution.md): lambda
    minimising the largest bound violation s = max_j max(lo_j - n_j . lambda, n_j . lambda - hi_j), an LP in
    (lambda, s) (rows: `_strip_rows`) solved by `lp3_into`, from ``basis`` (3 rows; updated
    to the optimal one: any basis is dual feasible again for other lo, hi with the same N).
    When it is not dual feasible (basis[0] < 0, or refused), the dual starts at y = 1/2 on the
    two lines of the largest row j of N (their gradients (-n_j, -1) and (n_j, -1) sum to
    (0, 0, -2)), the upper line of the row most perpendicular to it as the third, zero, basic
    row. Returns (ok, lambda_x, lambda_y, s)."""
    m = work.shape[0]
    A = np.empty((2 * m, 3))
    r = np.empty(2 * m)
    _strip_rows(work, A, r)
    scale = 1.0
    for j in range(m):
        scale = max(scale, abs(bounds[0, j]), abs(bounds[1, j]))
    c = np.array([0.0, 0.0, -1.0])
    x = np.empty(3)
    if basis[0] >= 0:
        status, pivots = lp3_into(A, r, c, basis, 1e-12 * scale, x)
        if status != LP_FAILED or pivots > 0:
            return status == LP_OPTIMAL, x[0], x[1], x[2]
    ja = 0
    best = -1.0
    for j in range(m):
        e = abs(work[j, 0]) + abs(work[j, 1])
        if e > best:
            best = e
            ja = j
    jb = 0
    best = -1.0
    for j in range(m):
        e = abs(work[ja, 0] * work[j, 1] - work[ja, 1] * work[j, 0])
        if e > best:
            best = e
            jb = j
    basis[0] = 2 * ja
    basis[1] = 2 * ja + 1
    basis[2] = 2 * jb + 1
    status, _ = lp3_into(A, r, c, basis, 1e-12 * scale, x)
    return status == LP_OPTIMAL, x[0], x[1], x[2]


@_jit
def min_max_violation(work, bounds):
    """`min_max_violation_from` from its own start: (ok, lambda_x, lambda_y, s)."""
    return min_max_violation_from(work, bounds, np.full(3, -1, dtype=np.int64))


# --- the whole common path in one call ---------------------------------------------------------

@_jit
def polygon_into(W, f, cols, bounds, eps, screen, work, verts, out):
    """Eq. 9 by the polygon method along the partition basis, from (W, f) to the tensions.

    W (n, m), m = n + 2, and f (n,); cols, bounds, work, verts: the module docstring's;
    eps: the feasibility tolerance; screen: first test W and f for non-finite (or huge)
    entries. Does `partition_into`, keeps the min-norm start inside the strips of the free
    cables, `walk_into` from it (first ray along +lambda_1), `finish_into`; an empty
    polygon gets the best effort of `min_max_violation` (feasible, a one-vertex polygon,
    when its largest violation is <= eps). Returns (status, steps, k, worst); status OK:
    ``out`` holds the tensions (feasible) and verts[:k] the polygon; EMPTY: ``out`` holds
    the best effort, ``worst`` its largest bound violation, ``work`` the strips;
    WALK_FAILED / UNSOLVED: ``work`` holds the strips for the caller's reference paths;
    UNUSABLE / SCREENED / SHAPE: nothing usable is written.
    """
    n = W.shape[0]
    m = W.shape[1]
    if (m != n + 2 or f.shape[0] != n or cols.shape[0] != m or bounds.shape[0] != 2
            or bounds.shape[1] != m or work.shape[0] != m or work.shape[1] != 5
            or verts.shape[0] < 4 * m * m + 9 or verts.shape[1] != 2 or out.shape[0] != m):
        return SHAPE, 0, 0, math.inf
    if screen:
        # not s < 1e300 for a NaN or an infinity, and below it no order of summation
        # overflows: passing it, distribute's test of W.sum() + sum(f) passes too
        s = 0.0
        for i in range(n):
            s += abs(f[i])
            for j in range(m):
                s += abs(W[i, j])
        if not s < _SCREEN:
            return SCREENED, 0, 0, math.inf
    usable, x0, y0, scale = partition_into(W, f, cols, bounds, work)
    if not usable:
        return UNUSABLE, 0, 0, math.inf
    # the min-norm point W^+ f, kept inside the strips of the free cables (whose rows are
    # -e1, -e2), so that two non-parallel strips are satisfied from the start
    a = cols[n]
    b = cols[n + 1]
    lo = -work[a, 3]
    hi = -work[a, 2]
    x0 = lo if x0 < lo else (hi if x0 > hi else x0)
    lo = -work[b, 3]
    hi = -work[b, 2]
    y0 = lo if y0 < lo else (hi if y0 > hi else y0)
    k, steps, ok = walk_into(work, eps, scale, x0, y0, 1.0, 0.0, False, -1, verts)
    if not ok:
        return WALK_FAILED, steps, k, math.inf
    if k == 0:
        ok, lx, ly, s = min_max_violation(work, bounds)
        if not ok:
            return UNSOLVED, steps, 0, math.inf
        if s > eps:
            return EMPTY, steps, 0, tensions_into(work, bounds, lx, ly, out)
        verts[0, 0] = lx           # a point within rounding: feasible
        verts[0, 1] = ly
        k = 1
    finish_into(work, bounds, verts, k, out)
    return OK, steps, k, 0.0


@_jit
def distribute_polygon(W, f, cols, t_min, t_max, tolerance):
    """`tension.distribute(W, f, t_min, t_max, "polygon")` along the partition basis in one
    call: the bounds' finiteness and the tolerance (1e-9 max(1, -min t_min, max t_max) when
    ``tolerance`` < 0), fresh arrays, `polygon_into` with the finiteness screen. Returns
    (status, steps, worst, t, polygon): `polygon_into`'s status and worst, the tensions
    (m,) and the polygon's vertices (k, 2), both fresh; BAD_BOUNDS for non-finite bounds, or
    an empty polygon with t_min > t_max somewhere.
    """
    m = W.shape[1]
    out = np.empty(m)
    if t_min.shape[0] != m or t_max.shape[0] != m:
        return SHAPE, 0, math.inf, out, np.empty((0, 2))
    bounds = np.empty((2, m))
    big = 1.0
    ordered = True
    for j in range(m):
        a = t_min[j]
        b = t_max[j]
        if not (math.isfinite(a) and math.isfinite(b)):
            return BAD_BOUNDS, 0, math.inf, out, np.empty((0, 2))
        big = max(big, -a, b)
        ordered = ordered and a <= b
        bounds[0, j] = a
        bounds[1, j] = b
    eps = 1e-9 * big if tolerance < 0.0 else tolerance
    work = np.empty((m, 5))
    verts = np.empty((4 * m * m + 9, 2))
    status, steps, k, worst = polygon_into(W, f, cols, bounds, eps, True, work, verts, out)
    if status == EMPTY and not ordered:     # the caller refuses t_min > t_max
        return BAD_BOUNDS, steps, worst, out, np.empty((0, 2))
    return status, steps, worst, out, verts[:k].copy()


@_jit
def distribute_many_into(W, F, cols, bounds, eps, out, worst, status):
    """`polygon_into` (with the finiteness screen) for each case i of a stack: W (N or 1,
    n, m), F (N or 1, n) (a stack of one is broadcast); writes the tensions out[i], the
    largest violation worst[i] (0 when feasible) and the status[i]. Returns the number of
    cases neither OK nor EMPTY (the caller answers those)."""
    count = out.shape[0]
    m = out.shape[1]
    work = np.empty((m, 5))
    verts = np.empty((4 * m * m + 9, 2))
    rare = 0
    for i in range(count):
        Wi = W[i if W.shape[0] > 1 else 0]
        fi = F[i if F.shape[0] > 1 else 0]
        st, _, _, w = polygon_into(Wi, fi, cols, bounds, eps, True, work, verts, out[i])
        status[i] = st
        worst[i] = w
        if st != OK and st != EMPTY:
            rare += 1
    return rare
