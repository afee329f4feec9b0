"""Eq. 9 as a quadratic program on Drake's MathematicalProgram: the baseline the polygon method
is measured against and the method for cable counts other than n + 2 (`tension.distribute`
with ``method="qp"``)."""

from __future__ import annotations

import numpy as np

from .problem import TensionResult, max_violation, prepare


class QpTensionDistribution:
    """The QP ``min ||t - t_mid||^2 s.t. W t = f, t_min <= t <= t_max``, built once and reused.

    The MathematicalProgram and its bindings are created in the constructor; `solve` only
    updates coefficients (``UpdateCoefficients`` of the equality constraint and of the cost,
    ``set_bounds`` of the box) and calls the solver, so repeated calls cost the solve alone.
    ``solver``: "clarabel" (default; an interior-point method with an infeasibility
    certificate) or "osqp". Infeasible problems get the best effort (T6) of
    docs/theory/tension_distribution.md from a second prebuilt program (an LP, Clarabel).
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

        W, f, tmin, tmax, eps = prepare(W, wrench, t_min, t_max, tolerance)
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
            viol = max_violation(t.tolist(), tmin, tmax)
            resid = float(np.abs(W @ t - f).max())
            if viol <= max(eps, 1e-6 * max(1.0, float(np.abs(ub).max()))) and \
                    resid <= 1e-6 * max(1.0, float(np.abs(f).max())):
                return TensionResult(t, True, "qp", "ok", viol, None, its)
        sr = result.get_solution_result()
        status = "empty" if sr in (SolutionResult.kInfeasibleConstraints,
                                   SolutionResult.kInfeasibleOrUnbounded) else "solver_failed"
        t = self._best_effort(W, f, lb, ub)
        return TensionResult(t, False, "qp", status, max_violation(t.tolist(), tmin, tmax),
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


def qp_for(n: int, m: int) -> QpTensionDistribution:
    """The reused `QpTensionDistribution` for n dofs and m cables (built at the first call)."""
    qp = _QP_CACHE.get((n, m))
    if qp is None:
        _QP_CACHE[(n, m)] = qp = QpTensionDistribution(m, n)
    return qp
