"""Wrench-feasible workspace: the poses where the cables hold a required set of wrenches with
every tension in [t_min, t_max] (eq. 9 at each pose), its capacity margin and largest payload.

Required wrench set. At rest the cables must apply -f_g (Section II-B): for the platform (mass
m_P, COM c_P in the platform frame) and a payload of mass mu at c_L,

    f(x, mu) = g [0, 0, m_P + mu, (m_P c'_P + mu c'_L)_y, -(m_P c'_P + mu c'_L)_x, 0],
    c' = Q(x) c (the COM offsets turned into the base frame),

the gravity wrench of `dynamics.gravity_wrench` with the sign of W t = f (`tension`). A
dynamic part d_k from a box |d_i| <= h_i (the inertial and external wrenches the motion adds)
is added to it. A pose is wrench-feasible for the payload range [mu_lo, mu_hi] and the box
when every wrench f(x, mu) + d is feasible. The wrenches W(x) t for t in the box of bounds form
a convex set (a linear image of a box), and f is affine in (mu, d): the required set is the
convex hull of its corners (mu in {mu_lo, mu_hi}, d in the box's 2^k corners, k the axes with
h_i > 0), so checking the corners checks every wrench of it.

Capacity margin [N]. For one wrench, the margin is how far the best tensions stay from their
bounds, max over W t = f of min_i min(t_i - t_min,i, t_max,i - t_i). It is minus the optimum
of the LP of `tension`'s best effort (min s: lo_i - s <= n_i . lambda <= hi_i + s in the
polygon's lambda space), solved by the same compiled code (`_polygon.min_max_violation`).
Positive: feasible with that much room on every cable; negative: by how much the bounds would
have to widen. The margin of a pose is the least over its required wrenches (and, for a set
of orientations, over them). The pose is feasible when its margin is >= -tolerance (the
tolerance of `tension.distribute`, 1e-9 of the largest bound).

Largest payload [kg]. For a corner d_k, the masses mu with f(x, mu) + d_k feasible form an
interval (convexity again); its upper end is the LP max mu subject to
lo_i <= t_p,i(f(x, 0) + d_k) + mu t_p,i(f(x, 1) - f(x, 0)) + n_i . lambda <= hi_i, in
(lambda, mu) with the partition basis t = t_p + N lambda of `tension`. Its dual starts
feasible on the line of the cable whose tension grows fastest with mu and on the two free
cables' lines (rows -e1, -e2 of N), so `_polygon.lp3_into` needs no phase 1. The pose's
largest payload is the least upper end over the corners (and orientations); NaN when some
corner is infeasible for every mass. It is the largest load at c_L that the pose holds with
the platform: the lower end (a platform too light for t_min) is not reported.

Grid. Positions on a regular grid (step h, centred in the box; default box: the frame's, the
exit points' extent in x and y, from the ground z = 0 to the highest exit point), times a set
of orientations. The volume is that of the feasible points' cells [x - h/2, x + h/2]^3 cut to
the box (a midpoint rule of the feasible set's indicator): its error comes from the cells the
workspace's boundary crosses, O(h) of the boundary's area, and it converges as h shrinks
(`benchmarks/workspace.py` and the README give the figures). Each pose costs one wrench
matrix (eq. 2-3), one 6 x 6 LU and one LP per required wrench, warm-started from the last
optimal basis (a basis stays dual feasible when only the bounds' offsets change: for the
other wrenches of the pose, and often for the next pose); one compiled call per chunk of
poses (`margins_into`); chunks run in this process or in an executor (`workspace_results.run`
uses the sweep's process pool, one process a core). The files and figures of an analysis:
`workspace_results`.

The wrench-feasible workspace is that of Bosscher, Riechel and Ebert-Uphoff (IEEE T-RO 2006);
the margin here is measured in tension space, in newtons, on the paper's eq. 9.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import itertools
import math
import time
from typing import Callable

import numpy as np

from .tension import _polygon
from . import tension
from ._kernels import _jit, lu_factor, lu_substitute, rotation_into, wrench_matrix_into

# per-pose status of margins_into
POSE_OK = 0           # margin and payload computed
POSE_UNUSABLE = 1     # no pair of free cables gives a usable basis (W of rank < 6 there)
POSE_LP_FAILED = 2    # an LP ended without a certificate (not expected)


def cable_orders(m: int) -> np.ndarray:
    """(m (m - 1) / 2, m) int64: `tension`'s cable order (the other cables, then the two free
    ones) for every free pair, the default (the last two) first."""
    pairs = [(m - 2, m - 1)] + [p for p in itertools.combinations(range(m), 2) if p != (m - 2, m - 1)]
    return np.array([[i for i in range(m) if i not in p] + list(p) for p in pairs], dtype=np.int64)


# --- compiled kernels ------------------------------------------------------------------------

@_jit
def feasible_into(b, a, poses, F, orders, bounds, eps, out):
    """Eq. 9's verdict for each pose i and wrench F[i] (F of one row: broadcast): the
    wrench matrix (`_kernels.wrench_matrix_into`) and `_polygon.polygon_into`, whose
    verdict is `tension.distribute`'s (the walk, then the best-effort LP when the walk
    finds no polygon), along the first usable free pair of ``orders``. Writes out[i] = 1
    (feasible), 0 (not) or -1 (unresolved: the caller asks `tension.distribute`)."""
    m = b.shape[0]
    W = np.empty((6, m))
    work = np.empty((m, 5))
    verts = np.empty((4 * m * m + 9, 2))
    t = np.empty(m)
    for i in range(poses.shape[0]):
        wrench_matrix_into(b, a, poses[i], W)
        f = F[i if F.shape[0] > 1 else 0]
        verdict = -1
        for p in range(orders.shape[0]):
            st, _, _, _ = _polygon.polygon_into(W, f, orders[p], bounds, eps, True, work,
                                                verts, t)
            if st == _polygon.UNUSABLE:
                continue
            if st == _polygon.OK:
                verdict = 1
            elif st == _polygon.EMPTY:
                verdict = 0
            elif st == _polygon.WALK_FAILED:
                ok, _, _, s = _polygon.min_max_violation(work, bounds)
                if ok:
                    verdict = 1 if s <= eps else 0
            break
        out[i] = verdict


@_jit
def _largest_load(work, d, bounds, ja, jb, basis):
    """max mu s.t. lo_j <= mu d_j + n_j . lambda <= hi_j (the module docstring's payload LP, in
    the partition basis: the free cables ja, jb have rows -e1, -e2 of N and d = 0), from
    ``basis`` when it is dual feasible (updated to the final one), else from the module
    docstring's start. Returns (status, mu) with `_polygon.lp3_into`'s status."""
    m = work.shape[0]
    A = np.empty((2 * m, 3))
    r = np.empty(2 * m)
    for j in range(m):
        u = work[j, 0]
        v = work[j, 1]
        A[2 * j, 0] = -u
        A[2 * j, 1] = -v
        A[2 * j, 2] = -d[j]
        r[2 * j] = -work[j, 2]
        A[2 * j + 1, 0] = u
        A[2 * j + 1, 1] = v
        A[2 * j + 1, 2] = d[j]
        r[2 * j + 1] = work[j, 3]
    scale = 1.0
    for j in range(m):
        scale = max(scale, abs(bounds[0, j]), abs(bounds[1, j]))
    c = np.array([0.0, 0.0, 1.0])
    x = np.empty(3)
    if basis[0] >= 0:
        status, pivots = _polygon.lp3_into(A, r, c, basis, 1e-12 * scale, x)
        if status != _polygon.LP_FAILED or pivots > 0:
            return status, x[2]
    # the start: c = (0, 0, 1) from the row of the cable with the largest |d_j| (its upper
    # line if d_j > 0), plus the free cables' lines that cancel its lambda part (a free
    # cable's upper line has the gradient (-1, 0) or (0, -1), its lower line (1, 0) or (0, 1))
    jd = 0
    for j in range(m):
        if abs(d[j]) > abs(d[jd]):
            jd = j
    if d[jd] == 0.0:
        return _polygon.LP_FAILED, 0.0
    row = 2 * jd + 1 if d[jd] > 0.0 else 2 * jd
    basis[0] = row
    basis[1] = 2 * ja + 1 if A[row, 0] > 0.0 else 2 * ja
    basis[2] = 2 * jb + 1 if A[row, 1] > 0.0 else 2 * jb
    status, _ = _polygon.lp3_into(A, r, c, basis, 1e-12 * scale, x)
    return status, x[2]


@_jit
def margins_into(b, a, poses, platform, load_com, masses, dynamic, orders, bounds, margin, payload,
                 status):
    """The module docstring's margin and largest payload of each pose i (m = 8 cables).

    ``platform`` = (m_P, c_P x, y, z, g); ``load_com`` c_L (3,); ``masses`` the payload range's
    ends (2,) (or one mass); ``dynamic`` the box corners d_k (K, 6) (one zero row for none). Per pose: W,
    the partition t = t_p + N lambda for the first usable free pair of ``orders`` (ONE
    6 x 6 LU, its right-hand sides the free cables' columns, f(x, 0), f(x, 1) - f(x, 0)
    and the corners), then per corner and mass the min-max LP (margin) and per corner the
    payload LP. Writes `margin[i]` [N], `payload[i]` [kg] (NaN when some corner is infeasible
    for every mass) and status[i] (POSE_*)."""
    m = b.shape[0]
    K = dynamic.shape[0]
    gravity = platform[4]
    W = np.empty((6, m))
    Q = np.empty((3, 3))
    A = np.empty((6, 6))
    piv = np.empty(6, dtype=np.int64)
    X = np.empty((6, 4 + K))
    work = np.empty((m, 5))
    tp0 = np.empty(m)           # t_p of f(x, 0) + d_k
    dmu = np.empty(m)           # t_p of f(x, 1) - f(x, 0)
    mass = platform[0]
    margin_basis = np.full(3, -1, dtype=np.int64)     # warm starts (module docstring)
    load_basis = np.full(3, -1, dtype=np.int64)
    for i in range(poses.shape[0]):
        pose = poses[i]
        wrench_matrix_into(b, a, pose, W)
        rotation_into(pose[3:6], Q)
        cx = mass * (Q[0, 0] * platform[1] + Q[0, 1] * platform[2] + Q[0, 2] * platform[3])
        cy = mass * (Q[1, 0] * platform[1] + Q[1, 1] * platform[2] + Q[1, 2] * platform[3])
        lx = Q[0, 0] * load_com[0] + Q[0, 1] * load_com[1] + Q[0, 2] * load_com[2]
        ly = Q[1, 0] * load_com[0] + Q[1, 1] * load_com[1] + Q[1, 2] * load_com[2]
        usable = False
        cols = orders[0]
        for p in range(orders.shape[0]):
            cols = orders[p]
            for r in range(6):
                for k in range(6):
                    A[r, k] = W[r, cols[k]]
                X[r, 0] = W[r, cols[6]]
                X[r, 1] = W[r, cols[7]]
                for k in range(K):
                    X[r, 4 + k] = dynamic[k, r]
            X[0, 2] = 0.0
            X[1, 2] = 0.0
            X[2, 2] = gravity * mass
            X[3, 2] = gravity * cy
            X[4, 2] = -gravity * cx
            X[5, 2] = 0.0
            X[0, 3] = 0.0
            X[1, 3] = 0.0
            X[2, 3] = gravity
            X[3, 3] = gravity * ly
            X[4, 3] = -gravity * lx
            X[5, 3] = 0.0
            if not lu_factor(A, piv):
                continue
            lu_substitute(A, piv, X)
            trace = 2.0
            for r in range(6):
                trace += X[r, 0] * X[r, 0] + X[r, 1] * X[r, 1]
            if math.isfinite(trace) and trace < _polygon._ILL_CONDITIONED:
                usable = True
                break
        if not usable:
            margin[i] = -math.inf
            payload[i] = math.nan
            status[i] = POSE_UNUSABLE
            continue
        for k in range(6):
            j = cols[k]
            work[j, 0] = X[k, 0]
            work[j, 1] = X[k, 1]
        for k in range(6, m):
            work[cols[k], 0] = -1.0 if k == 6 else 0.0
            work[cols[k], 1] = 0.0 if k == 6 else -1.0
        best = math.inf
        most = math.inf
        failed = False
        for c in range(K):
            for k in range(m):
                tp0[k] = 0.0
                dmu[k] = 0.0
            for k in range(6):
                tp0[cols[k]] = X[k, 2] + X[k, 4 + c]
                dmu[cols[k]] = X[k, 3]
            for e in range(masses.shape[0]):
                mu = masses[e]
                for j in range(m):
                    tj = tp0[j] + mu * dmu[j]
                    work[j, 2] = bounds[0, j] - tj
                    work[j, 3] = bounds[1, j] - tj
                ok, _, _, s = _polygon.min_max_violation_from(work, bounds, margin_basis)
                failed = failed or not ok
                if -s < best:
                    best = -s
            for j in range(m):
                work[j, 2] = bounds[0, j] - tp0[j]
                work[j, 3] = bounds[1, j] - tp0[j]
            st, mu = _largest_load(work, dmu, bounds, cols[6], cols[7], load_basis)
            if st == _polygon.LP_INFEASIBLE:
                most = math.nan
            elif st != _polygon.LP_OPTIMAL:
                failed = True
            elif mu < most:
                most = mu
        margin[i] = best
        payload[i] = most
        status[i] = POSE_LP_FAILED if failed else POSE_OK


# --- the required wrenches and the verdict ----------------------------------------------------

def _finite(name: str, value, shape_text: str, width: int) -> np.ndarray:
    a = np.array(value, dtype=float, ndmin=1)
    if a.ndim == 1 and a.shape[0] == width:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name}: shape {np.shape(value)} given; {shape_text} required")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: non-finite entries given; finite numbers required")
    return np.ascontiguousarray(a)


def _bounds(model, t_min, t_max):
    """((2, m) bounds, tolerance) from the model's limits or the ones given."""
    m = model.num_cables
    lo, hi, eps = tension.check_bounds(model.tension_min if t_min is None else t_min,
                                  model.tension_max if t_max is None else t_max, m, None)
    for j, (x, y) in enumerate(zip(lo, hi)):
        if not x <= y:
            raise ValueError(f"t_min/t_max: {x} and {y} given (cable {j}); t_min <= t_max required")
    return np.array((lo, hi)), eps


def _polygon_model(model):
    if model.num_cables != 8:
        raise ValueError(f"model: {model.num_cables} cables given; the workspace analysis uses the "
                         "polygon tension distribution, m = n + 2 = 8 cables required")


def static_wrench(model, poses, mass: float = 0.0, com=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(N, 6) wrenches the cables apply to hold the platform and a payload of ``mass`` [kg] at
    ``com`` (platform frame [m]) at rest at ``poses`` (N, 6): -f_g of Section II-B (the module
    docstring's f(x, mu))."""
    from .kinematics import rotation
    P = _finite("poses", poses, "(N, 6) or (6,)", 6)
    c = np.asarray(com, dtype=float)
    g = model.gravity
    out = np.zeros((len(P), 6))
    for i, pose in enumerate(P):
        Q = rotation(pose[3:6])
        moment = model.platform_mass * (Q @ model.platform_com) + mass * (Q @ c)
        out[i] = g * np.array([0.0, 0.0, model.platform_mass + mass, moment[1], -moment[0], 0.0])
    return out


def feasible(model, poses, wrenches, t_min=None, t_max=None) -> np.ndarray:
    """(N,) bool: whether the cables can apply wrenches[i] at poses[i] with tensions in
    [t_min, t_max] (eq. 9; the verdict of `tension.distribute`, polygon method).

    Args:
        model: an 8-cable `CdprModel`.
        poses: (N, 6) poses [x y z phi theta psi] (or one (6,)).
        wrenches: (N, 6) wrenches the cables must apply (W t = f), or one (6,) for all poses.
        t_min, t_max: scalars or (m,) bounds [N]; default the model's limits.
    One compiled call for all the cases (`feasible_into`, ~2 us a case); a case it cannot
    settle (W of rank < 6 for every free pair) is `tension.distribute`'s.
    """
    _polygon_model(model)
    P = _finite("poses", poses, "(N, 6) or (6,)", 6)
    F = _finite("wrenches", wrenches, "(N, 6) or (6,)", 6)
    if F.shape[0] not in (1, P.shape[0]):
        raise ValueError(f"wrenches: {F.shape[0]} given for {P.shape[0]} poses; one per pose or "
                         "a single (6,) wrench required")
    bounds, eps = _bounds(model, t_min, t_max)
    out = np.empty(P.shape[0], dtype=np.int64)
    feasible_into(model.attachment_points, model.exit_points, P, F, cable_orders(8), bounds, eps,
                  out)
    from .kinematics import wrench_matrix
    for i in np.flatnonzero(out < 0):
        f = F[i if len(F) > 1 else 0]
        out[i] = tension.distribute(wrench_matrix(model, P[i]), f, bounds[0], bounds[1]).feasible
    return out == 1


# --- the grid ---------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class RequiredWrenches:
    """The wrench set every pose of the workspace must hold (module docstring).

    Attributes:
        masses: (mu_lo, mu_hi) the payload's mass range [kg] (both ends are checked).
        payload_com: the payload's COM c_L in the platform frame [m].
        dynamic: (6,) half-widths h of the box of dynamic wrenches [N, N m], base frame
            (all its corners are checked; 0 for an axis without).
    """

    masses: tuple = (0.0, 0.0)
    payload_com: tuple = (0.0, 0.0, 0.0)
    dynamic: tuple = (0.0,) * 6

    def __post_init__(self):
        try:
            lo, hi = (float(x) for x in self.masses)
        except (TypeError, ValueError):
            lo = hi = math.nan                   # refused just below, naming the field
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
            raise ValueError(f"masses: {self.masses!r} given; 0 <= mu_lo <= mu_hi [kg] required")
        com = np.asarray(self.payload_com, dtype=float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError(f"payload_com: {self.payload_com!r} given; 3 finite numbers [m] "
                             "required")
        h = np.asarray(self.dynamic, dtype=float)
        if h.shape != (6,) or not np.all(np.isfinite(h)) or np.any(h < 0):
            raise ValueError(f"dynamic: {self.dynamic!r} given; 6 half-widths >= 0 [N, N m] "
                             "required")

    def corners(self) -> np.ndarray:
        """(2^k, 6) the corners of the dynamic box (one zero row when it is empty)."""
        h = np.asarray(self.dynamic, dtype=float)
        axes = [(-x, x) if x > 0 else (0.0,) for x in h]
        return np.array(list(itertools.product(*axes)), dtype=float)

    @property
    def count(self) -> int:
        """Wrenches checked per pose: 2 masses (1 if equal) times the box's corners."""
        return (1 if self.masses[0] == self.masses[1] else 2) * len(self.corners())


def frame_box(model) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) [m] of the default grid: the exit points' extent in x and y, from the
    ground (z = 0, or the lowest exit point if below) to the highest exit point."""
    a = model.exit_points
    low = np.array([a[:, 0].min(), a[:, 1].min(), min(0.0, a[:, 2].min())])
    high = np.array([a[:, 0].max(), a[:, 1].max(), a[:, 2].max()])
    return low, high


def grid_axes(low, high, step: float) -> list[np.ndarray]:
    """The grid's x, y, z coordinates: per axis floor((high - low) / step) + 1 points ``step``
    apart, centred in [low, high]."""
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise ValueError(f"step: {step!r} given; a positive length [m] required")
    axes = []
    for lo, hi, name in zip(low, high, "xyz"):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"box {name}: [{lo}, {hi}] given; finite low <= high required")
        n = int(math.floor((hi - lo) / step + 1e-9)) + 1
        start = 0.5 * (lo + hi) - 0.5 * (n - 1) * step
        axes.append(start + step * np.arange(n))
    return axes


@dataclasses.dataclass
class WorkspaceResult:
    """A grid workspace (module docstring). Per position (nx, ny, nz) the least over the
    orientations; ``done`` False where an interrupted analysis did not get to."""

    axes: list                  # x, y, z grid coordinates [m]
    orientations: np.ndarray    # (O, 3) [phi theta psi] [rad]
    required: RequiredWrenches
    margin: np.ndarray          # (nx, ny, nz) capacity margin [N]
    payload: np.ndarray         # (nx, ny, nz) largest payload [kg] (NaN: none)
    margin_by_orientation: np.ndarray   # (nx, ny, nz, O)
    payload_by_orientation: np.ndarray  # (nx, ny, nz, O)
    done: np.ndarray            # (nx, ny, nz) bool
    tolerance: float            # [N]: feasible means margin >= -tolerance
    step: float
    box: tuple                  # (low, high) corners of the analysed box [m]
    unusable: int               # poses with no usable free pair (counted infeasible)
    lp_failures: int            # poses where an LP ended without a certificate
    wall_time_s: float
    interrupted: bool

    @property
    def feasible(self) -> np.ndarray:
        return self.done & (self.margin >= -self.tolerance)

    def cell_widths(self) -> list[np.ndarray]:
        """Per axis, the width of each grid point's cell [x - h/2, x + h/2] within the box."""
        return [np.minimum(x + 0.5 * self.step, hi) - np.maximum(x - 0.5 * self.step, lo)
                for x, lo, hi in zip(self.axes, *self.box)]

    @property
    def volume(self) -> float:
        """[m^3]: the volume of the feasible grid points' cells (within the box)."""
        wx, wy, wz = self.cell_widths()
        return float(np.einsum("ijk,i,j,k->", self.feasible, wx, wy, wz))

    def area(self, k: int = 0) -> float:
        """[m^2]: the area of the feasible points' cells in the horizontal slice k."""
        wx, wy, _ = self.cell_widths()
        return float(np.einsum("ij,i,j->", self.feasible[:, :, k], wx, wy))

    @property
    def checks(self) -> int:
        """Pose-wrench checks done (positions x orientations x required wrenches)."""
        return int(self.done.sum()) * len(self.orientations) * self.required.count


def _chunk_task(b, a, poses, platform, load_com, masses, corners, bounds):
    """One chunk of `margins_into` (a top-level function: it runs in pool workers too)."""
    margin = np.empty(len(poses))
    payload = np.empty(len(poses))
    status = np.empty(len(poses), dtype=np.int64)
    margins_into(b, a, poses, platform, load_com, masses, corners, cable_orders(8), bounds, margin, payload,
                 status)
    return margin, payload, status


def _chunk_constants(model, required: RequiredWrenches, bounds) -> tuple:
    """The arguments of `_chunk_task` after the poses: the platform's mass, COM and g, the
    payload's COM, the payload masses, the dynamic box's corners and the tension bounds."""
    masses = np.unique(np.array([float(x) for x in required.masses]))
    return (np.r_[model.platform_mass, model.platform_com, model.gravity],
            np.asarray(required.payload_com, dtype=float), masses, required.corners(), bounds)


def run_chunks(task, tasks, keep, executor: cf.Executor | None) -> bool:
    """Runs ``task(*args)`` for each (key, args) of ``tasks``, here (``executor`` None) or on
    ``executor``, handing each result to ``keep(key, result)`` as it comes; returns whether
    Ctrl-C stopped it (the tasks not started are then cancelled)."""
    futures = {}
    try:
        if executor is None:
            for key, args in tasks:
                keep(key, task(*args))
        else:
            futures = {executor.submit(task, *args): key for key, args in tasks}
            for future in cf.as_completed(futures):
                keep(futures[future], future.result())
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        return True
    return False


def analyze(model, *, step: float = 0.25, box=None, orientations=((0.0, 0.0, 0.0),),
            required: RequiredWrenches = RequiredWrenches(), t_min=None, t_max=None,
            executor: cf.Executor | None = None, chunk: int = 2000,
            progress: Callable[[int, int], None] | None = None) -> WorkspaceResult:
    """The wrench-feasible workspace of ``model`` on a grid (module docstring).

    Args:
        model: an 8-cable `CdprModel` (its platform, exit and attachment points, limits).
        step: grid step [m]. box: (low, high) corners [m]; default `frame_box`.
        orientations: (O, 3) Euler angles [rad]; a position counts when every one is feasible.
        required: the payload range, COM and dynamic box (`RequiredWrenches`); bounds t_min,
            t_max [N], default the model's.
        executor: where the chunks run (e.g. the sweep's process pool, one process a core;
            left open); None: here. chunk: positions per compiled call (and per task).
        progress: called with (positions done, positions in all) as chunks finish.
    Ctrl-C stops it: the result keeps what was done (``interrupted``, ``done``; the chunks
    not started are cancelled, the caller stops its executor's running ones).
    """
    _polygon_model(model)
    bounds, eps = _bounds(model, t_min, t_max)
    low, high = frame_box(model) if box is None else (np.asarray(b, dtype=float) for b in box)
    axes = grid_axes(low, high, step)
    O = _finite("orientations", orientations, "(O, 3) or (3,)", 3)
    shape = tuple(len(x) for x in axes)
    positions = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    total = len(positions)
    margin, payload = np.full((total, len(O)), np.nan), np.full((total, len(O)), np.nan)
    done, counts = np.zeros(total, dtype=bool), np.zeros(3, dtype=np.int64)
    args = (model.attachment_points, model.exit_points)
    fixed = _chunk_constants(model, required, bounds)

    def poses_of(start):
        p = positions[start:start + chunk]
        return np.ascontiguousarray(np.column_stack((np.repeat(p, len(O), axis=0),
                                                     np.tile(O, (len(p), 1)))))

    def keep(start, result):
        stop = min(start + chunk, total)
        mg, pl, st = result
        margin[start:stop] = mg.reshape(-1, len(O))
        payload[start:stop] = pl.reshape(-1, len(O))
        done[start:stop] = True
        counts[:] += np.bincount(st, minlength=3)[:3]
        if progress is not None:
            progress(int(done.sum()), total)

    t0 = time.perf_counter()
    tasks = ((start, (*args, poses_of(start), *fixed)) for start in range(0, total, chunk))
    interrupted = run_chunks(_chunk_task, tasks, keep, executor)
    by_orientation = margin.reshape(*shape, len(O))
    with np.errstate(invalid="ignore"):
        return WorkspaceResult(
            axes=axes, orientations=O, required=required,
            margin=np.where(done.reshape(shape), by_orientation.min(axis=-1), np.nan),
            payload=np.min(payload, axis=-1).reshape(shape),
            margin_by_orientation=by_orientation,
            payload_by_orientation=payload.reshape(*shape, len(O)), done=done.reshape(shape),
            tolerance=eps, step=float(step), box=(low, high), unusable=int(counts[POSE_UNUSABLE]),
            lp_failures=int(counts[POSE_LP_FAILED]), wall_time_s=time.perf_counter() - t0,
            interrupted=interrupted)
