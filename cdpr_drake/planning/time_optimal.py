"""The time-optimal bound along a segment: the least time from rest to rest under the limits.

Two independent formulations of the same discretised problem (grid s_0 < ... < s_N, x_i =
s_dot^2 at s_i, u_i = s_ddot on [s_i, s_i+1], x_i+1 = x_i + 2 (s_i+1 - s_i) u_i, the limits
imposed on (u_i, x_i) at s_i for i < N, x_0 = x_N = 0; the time of a profile is
T = sum 2 (s_i+1 - s_i) / (sqrt x_i + sqrt x_i+1), eq. P8 of docs/studies/planning.md):

* `time_optimal` (the planner's): TOPP-RA (Pham and Pham, IEEE T-RO 2018) by the `toppra`
  library with its seidel solver (a 2-D LP per stage and pass), on the rows of
  `path_constraints`, i.e. the tension box projected onto (s_ddot, s_dot^2) through the
  zonotope's facets. Chosen because it is the maintained implementation of the algorithm,
  needs no tension variables (each stage's LP is 2-D, a few microseconds), and gives the
  maximum velocity curve of the phase plane as a by-product.
* `time_optimal_convex` (the check): the convex program of Verscheure et al. (IEEE T-AC
  2009) in Drake's MathematicalProgram, solved by Clarabel: the tensions are decision
  variables (W t_i = A u_i + B x_i + G, the box, the torque rows of (P4) written on t_i
  directly), y_i^2 <= x_i and tau_i (y_i + y_i+1) >= 2 (s_i+1 - s_i) as rotated Lorentz
  cones, minimise sum tau_i: it shares neither the facets, nor the algorithm, nor the solver.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from .path_constraints import PathRows, SegmentPath
from .retiming import PlanError, check_at_rest


def profile_time(s, x) -> float:
    """T of a profile x = s_dot^2 on the grid s (eq. P8)."""
    v = np.sqrt(np.maximum(np.asarray(x, dtype=float), 0.0))
    return float(np.sum(2.0 * np.diff(s) / (v[:-1] + v[1:])))


@dataclasses.dataclass(frozen=True)
class TimeOptimal:
    """The time-optimal profile of one segment.

    Attributes:
        duration: T [s] (eq. P8).
        s, x, u: the grid, s_dot^2 at its points, s_ddot on its intervals.
        x_limit: the maximum velocity curve, the largest feasible s_dot^2 at each point (NaN
            where the solver did not give it).
        binding: per interval i, the row of `path_constraints` tightest at (u_i, x_i)
            (-1: the speed bound), and ``describe`` its words.
        rows: the `PathRows` of the grid.
    """

    duration: float
    s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    x_limit: np.ndarray
    binding: np.ndarray
    rows: PathRows

    def describe(self, i: int) -> str:
        k = int(self.binding[i])
        if k < 0:
            return f"motor {int(self.rows.x_max_motor[i]) + 1} speed limit"
        return self.rows.describe(i, k)

    def phases(self) -> list[tuple[float, float, str]]:
        """[(s_from, s_to, what binds)]: the runs of intervals with the same binding words."""
        out = []
        for i in range(len(self.u)):
            words = self.describe(i)
            if out and out[-1][2] == words:
                out[-1] = (out[-1][0], float(self.s[i + 1]), words)
            else:
                out.append((float(self.s[i]), float(self.s[i + 1]), words))
        return out


def _tightest(rows: PathRows, u, x) -> np.ndarray:
    """Per stage, the row with the least slack (rows scaled by their |(a, b)|), or -1 for the
    speed bound when it is tighter (relative slack)."""
    a, b, c = rows.a[:-1], rows.b[:-1], rows.c[:-1]
    scale = np.hypot(a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        slack = np.where(scale > 0, (c - a * u[:, None] - b * x[:, None]) / np.maximum(
            np.abs(c), 1e-9), np.inf)
        speed = (rows.x_max[:-1] - x) / rows.x_max[:-1]
    k = slack.argmin(axis=1)
    return np.where(speed < slack[np.arange(len(u)), k], -1, k)


def grid_points(grid: int) -> np.ndarray:
    """The ``grid`` + 1 equally spaced path parameters of [0, 1] (``grid`` >= 4 intervals)."""
    if not (isinstance(grid, int) and grid >= 4):
        raise ValueError(f"grid: {grid!r} given; an integer >= 4 required")
    return np.linspace(0.0, 1.0, grid + 1)


def time_optimal(path: SegmentPath, grid: int, *, name: str = "segment") -> TimeOptimal:
    """TOPP-RA by `toppra` on ``grid`` intervals of s (module docstring)."""
    import toppra
    from toppra.constraint import DiscretizationType, LinearConstraint
    from toppra.interpolator import AbstractGeometricPath

    class Rows(LinearConstraint):
        """The rows as toppra's canonical linear constraint: v = (u, x), F_i v <= g_i."""

        def __init__(self, rows):
            super().__init__()
            self.rows = rows
            self.discretization_type = DiscretizationType.Collocation

        def compute_constraint_params(self, path_, gridpoints, *args, **kwargs):
            n = len(gridpoints)
            a = np.tile([1.0, 0.0], (n, 1))
            b = np.tile([0.0, 1.0], (n, 1))
            c = np.zeros((n, 2))
            F = np.stack((self.rows.a, self.rows.b), axis=-1)
            xbound = np.column_stack((np.zeros(n), np.minimum(self.rows.x_max, 1e12)))
            return a, b, c, F, self.rows.c, None, xbound

    class Line(AbstractGeometricPath):
        """The segment's poses (toppra reads only the interval here: the rows hold the rest)."""

        def __call__(self, ss, order=0):
            ss = np.atleast_1d(ss)
            return path.pose(ss) if order == 0 else np.tile(path.delta if order == 1 else
                                                            0.0 * path.delta, (len(ss), 1))

        @property
        def dof(self):
            return 6

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

    s = grid_points(grid)
    rows = path.rows(s)
    check_at_rest(path, rows, name)
    logging.getLogger("toppra").setLevel(logging.ERROR)
    instance = toppra.algorithm.TOPPRA([Rows(rows)], Line(), gridpoints=s, solver_wrapper="seidel")
    u, sd, _, _ = instance.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None or not np.all(np.isfinite(sd)):
        raise PlanError(f"{name}: TOPP-RA found no rest-to-rest profile (the path is not "
                        "controllable on this grid)")
    x = sd * sd
    limit = instance.compute_feasible_sets()[:, 1]
    return TimeOptimal(profile_time(s, x), s, x, u, limit, _tightest(rows, u, x[:-1]), rows)


def time_optimal_convex(path: SegmentPath, grid: int, *, name: str = "segment") -> TimeOptimal:
    """The same bound from the convex program with the tensions as variables (module
    docstring), in Drake's MathematicalProgram with Clarabel."""
    import scipy.sparse as sp
    from pydrake.solvers import ClarabelSolver, MathematicalProgram

    s = grid_points(grid)
    rows = path.rows(s)
    check_at_rest(path, rows, name)
    N = grid
    m = path.model.num_cables
    lim = path.limits
    kilo = 1e3                                # tensions in kN: the cone solver's scaling
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(N + 1, "x")
    u = prog.NewContinuousVariables(N, "u")
    t = prog.NewContinuousVariables(N, m, "t")
    y = prog.NewContinuousVariables(N + 1, "y")
    tau = prog.NewContinuousVariables(N, "tau")
    d = np.diff(s)
    # x_i+1 - x_i - 2 d_i u_i = 0, x_0 = x_N = 0
    rows_eq = sp.hstack((sp.diags([-np.ones(N), np.ones(N)], [0, 1], shape=(N, N + 1)),
                         sp.diags(-2.0 * d)))
    prog.AddLinearEqualityConstraint(rows_eq.tocsc(), np.zeros(N), np.concatenate((x, u)))
    prog.AddBoundingBoxConstraint(0.0, 0.0, [x[0], x[N]])
    prog.AddBoundingBoxConstraint(np.zeros(N + 1), rows.x_max, x)
    k = lim.inertia_ratio
    for i in range(N):
        # W t = A u + B x + G (eq. P2), in kN
        prog.AddLinearEqualityConstraint(
            np.hstack((rows.W[i] * kilo, -rows.A[i][:, None], -rows.B[i][:, None])),
            rows.G[i], np.concatenate((t[i], [u[i], x[i]])))
        prog.AddBoundingBoxConstraint(lim.lo / kilo, lim.hi / kilo, t[i])
        finite = np.isfinite(lim.torque_cap)
        if finite.any():
            # (P4): |kilo t_j - k_j (l'_j u + l''_j x)| <= cap_j
            J = np.flatnonzero(finite)
            A = np.zeros((len(J), m + 2))
            A[np.arange(len(J)), J] = kilo
            A[:, m] = -k[J] * rows.lp[i, J]
            A[:, m + 1] = -k[J] * rows.lpp[i, J]
            prog.AddLinearConstraint(A, -lim.torque_cap[J], lim.torque_cap[J],
                                     np.concatenate((t[i], [u[i], x[i]])))
    for i in range(N + 1):
        prog.AddRotatedLorentzConeConstraint(np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]]),
                                             np.array([0.0, 1.0, 0.0]), [x[i], y[i]])
    for i in range(N):
        prog.AddRotatedLorentzConeConstraint(
            np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 0.0]]),
            np.array([0.0, 0.0, np.sqrt(2.0 * d[i])]), [tau[i], y[i], y[i + 1]])
    prog.AddLinearCost(np.ones(N), 0.0, tau)
    result = ClarabelSolver().Solve(prog)
    if not result.is_success():
        raise PlanError(f"{name}: the convex program failed ({result.get_solution_result()})")
    xs = np.maximum(result.GetSolution(x), 0.0)
    us = result.GetSolution(u)
    return TimeOptimal(profile_time(s, xs), s, xs, us, np.full(N + 1, np.nan),
                       _tightest(rows, us, xs[:-1]), rows)
