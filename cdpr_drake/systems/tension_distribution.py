"""The tension distribution block of Fig. 3 and 4 (eq. 9, 12): cable tensions from a wrench.

Input ports:
    ``wrench`` (6)   f, the wrench the cables must apply to the platform (W t = f)
    ``pose`` (6)     the pose at which W = -J^T is evaluated (the controller's pose estimate)
Output ports:
    ``tensions`` (m)   t of `tension.distribute` (a flagged best effort when infeasible)
    ``feasible`` (1)   1.0 if t is admissible, else 0.0
    ``failures`` (1)   running count of control periods whose result was infeasible

The result is computed in ONE cache entry whose prerequisites are the two input ports, and the
``tensions`` / ``feasible`` ports depend on that entry only: the distribution is computed once
per change of its inputs (once per control period behind the discrete controller), not at
every integrator stage, and changing time or state does not recompute it. The failure count is
discrete state (in the Context, so reset/replay/parallel runs are clean), updated by a periodic
discrete event that adds 1 when the cached result is infeasible (the paper's "TD failure").
"""

from __future__ import annotations

from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from .. import kinematics, tension
from ..model import CdprModel

CONTROL_PERIOD = 5e-4  # s, the paper's 2 kHz


class TensionDistribution(LeafSystem):
    """Eq. 9 as a LeafSystem: t = distribute(W(pose), wrench, t_min, t_max, method).

    Args:
        model: the robot (its tension limits are the bounds).
        method: "polygon" (the paper's ref. [7], m = 8 for 6 DOF), "qp" or "brute_force".
        period: period [s] of the failure-counting update (default 0.5 ms, the paper's 2 kHz).
        name: the system's name.
        free_cables: see `tension.distribute` (polygon/brute_force).
    """

    def __init__(self, model: CdprModel, method: str = "polygon", *, period: float = CONTROL_PERIOD,
                 name: str = "tension_distribution", free_cables=None):
        super().__init__()
        if method not in tension.METHODS:
            raise ValueError(f"method: {method!r} given; one of {tension.METHODS} required")
        m = model.num_cables
        if method != "qp" and m != 8:
            raise ValueError(f"method {method!r}: 8 cables (n + 2) required, the model has {m}; "
                             "use 'qp'")
        if not period > 0:
            raise ValueError(f"period: {period!r} given; a positive period [s] required")
        self.set_name(name)
        self.model = model
        self.method = method
        self.period = float(period)
        self._free_cables = free_cables
        self._t_min = model.tension_min.copy()
        self._t_max = model.tension_max.copy()
        # a solver workspace (no state): the prebuilt QP program, reused between calls
        self._qp = tension.QpTensionDistribution(m, 6) if method == "qp" else None

        self._wrench_port = self.DeclareVectorInputPort("wrench", 6)
        self._pose_port = self.DeclareVectorInputPort("pose", 6)
        self._result = self.DeclareCacheEntry(
            "tension distribution result",
            ValueProducer(allocate=Value[object](None).Clone, calc=self._calc_result),
            prerequisites_of_calc={self.input_port_ticket(self._wrench_port.get_index()),
                                   self.input_port_ticket(self._pose_port.get_index())})
        result_ticket = {self._result.ticket()}
        self.DeclareVectorOutputPort("tensions", m, self._calc_tensions,
                                     prerequisites_of_calc=result_ticket)
        self.DeclareVectorOutputPort("feasible", 1, self._calc_feasible,
                                     prerequisites_of_calc=result_ticket)
        self._failures = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._count_failure)
        self.DeclareStateOutputPort("failures", self._failures)

    def distribute(self, wrench, pose) -> tension.TensionResult:
        """The computation of the cache entry, callable without a Context."""
        W = kinematics.wrench_matrix(self.model, pose)
        if self._qp is not None:
            return self._qp.solve(W, wrench, self._t_min, self._t_max)
        return tension.distribute(W, wrench, self._t_min, self._t_max, self.method,
                                  free_cables=self._free_cables)

    def _calc_result(self, context, value):
        value.set_value(self.distribute(self._wrench_port.Eval(context),
                                        self._pose_port.Eval(context)))

    def result(self, context) -> tension.TensionResult:
        """The cached `tension.TensionResult` for the inputs in ``context``."""
        return self._result.Eval(context)

    def _calc_tensions(self, context, output):
        output.SetFromVector(self._result.Eval(context).tensions)

    def _calc_feasible(self, context, output):
        output.SetAtIndex(0, 1.0 if self._result.Eval(context).feasible else 0.0)

    def _count_failure(self, context, discrete_state):
        count = context.get_discrete_state(self._failures).GetAtIndex(0)
        if not self._result.Eval(context).feasible:
            count += 1.0
        discrete_state.get_mutable_vector(self._failures).SetAtIndex(0, count)
