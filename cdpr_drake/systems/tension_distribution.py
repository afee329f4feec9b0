"""The tension distribution block of Fig. 3 and 4 (eq. 9, 12): cable tensions from a wrench.

Input ports:
    ``wrench`` (6)   f, the wrench the cables must apply to the platform (W t = f)
    ``pose`` (6)     the pose at which W = -J^T is evaluated (the controller's pose estimate)
Output ports:
    ``tensions`` (m)   t of `tension.distribute` (a flagged best effort when infeasible)
    ``feasible`` (1)   1.0 if t is admissible, else 0.0
    ``failures`` (1)   running count of control periods whose result was infeasible

Inside (the block runs at 2 kHz, and each Python callback Drake makes costs more than the
polygon method itself, benchmarks/drake_call_costs.py): ONE Python output port of a leaf system
computes [t; feasible] from the two inputs, and only from them (its prerequisites), so the distribution is computed
once per change of its inputs (once per control period behind the discrete controller), not
at every integrator stage, nor when time or state change. Drake's C++ Demultiplexer splits it
into ``tensions`` and ``feasible``; the failure count (the paper's "TD failure") is the
discrete state of a C++ AffineSystem, n_{k+1} = n_k + 1 - feasible_k, updated every
``period``: in the Context, so reset/replay/parallel runs are clean.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, Demultiplexer

from .. import _kernels, tension
from ..tension import qp as tension_qp
from ..model import CONTROL_PERIOD, CdprModel
from .ports import port_getters


class _Distribute(LeafSystem):
    """One output ``distribution`` (m + 1): [t; feasible] of the inputs ``wrench`` and ``pose``."""

    def __init__(self, owner: "TensionDistribution", num_cables: int):
        super().__init__()
        self.set_name("distribute")
        self._owner = owner
        self._wrench_port = self.DeclareVectorInputPort("wrench", 6)
        self._pose_port = self.DeclareVectorInputPort("pose", 6)
        self._m = num_cables
        self.DeclareVectorOutputPort(
            "distribution", num_cables + 1, self._calc,
            prerequisites_of_calc={self._wrench_port.ticket(), self._pose_port.ticket()})

    def inputs(self, context):
        return self._wrench_port.Eval(context), self._pose_port.Eval(context)

    def _calc(self, context, output):
        out = output.get_mutable_value()
        m = self._m
        feasible = self._owner.distribute_into(self._wrench_port.Eval(context),
                                               self._pose_port.Eval(context), out[:m])
        out[m] = 1.0 if feasible else 0.0


@port_getters(inputs=("wrench", "pose"), outputs=("tensions", "feasible", "failures"))
class TensionDistribution(Diagram):
    """Eq. 9 as a block: t = distribute(W(pose), wrench, t_min, t_max, method).

    Args:
        model: the robot (its tension limits are the bounds).
        method: "polygon" (the paper's ref. [7], m = 8 for 6 DOF), "qp" or "brute_force".
        period: period [s] of the failure count's update (default 0.5 ms, the paper's 2 kHz).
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
        self.model = model
        self.method = method
        self.period = float(period)
        self._free_cables = free_cables
        self._t_min = model.tension_min.copy()
        self._t_max = model.tension_max.copy()
        self._b = _kernels.as_f64(model.attachment_points)
        self._a = _kernels.as_f64(model.exit_points)
        self._W = np.empty((6, m))
        # solver workspaces (no state): the polygon's buffers, or the prebuilt QP program
        self._polygon = (tension.PolygonDistribution(self._t_min, self._t_max, free_cables=free_cables)
                         if method == "polygon" else None)
        self._qp = tension_qp.QpTensionDistribution(m, 6) if method == "qp" else None

        builder = DiagramBuilder()
        self._leaf = leaf = builder.AddSystem(_Distribute(self, m))
        split = builder.AddNamedSystem("split", Demultiplexer([m, 1]))
        # n_{k+1} = n_k + 1 - feasible_k, output n_k: no feedthrough from the inputs; it reads
        # [t; feasible] itself (B picks the flag), one Demultiplexer output less per period
        pick = np.zeros((1, m + 1))
        pick[0, m] = -1.0
        counter = builder.AddNamedSystem("failure_count", AffineSystem(
            A=np.ones((1, 1)), B=pick, f0=np.ones(1), C=np.ones((1, 1)),
            D=np.zeros((1, m + 1)), y0=np.zeros(1), time_period=self.period))
        builder.Connect(leaf.get_output_port(), split.get_input_port())
        builder.Connect(leaf.get_output_port(), counter.get_input_port())
        builder.ExportInput(leaf.GetInputPort("wrench"), "wrench")
        builder.ExportInput(leaf.GetInputPort("pose"), "pose")
        builder.ExportOutput(split.get_output_port(0), "tensions")
        builder.ExportOutput(split.get_output_port(1), "feasible")
        builder.ExportOutput(counter.get_output_port(), "failures")
        builder.BuildInto(self)
        self.set_name(name)

    def wrench_matrix(self, pose) -> np.ndarray:
        """W = -J^T at ``pose`` (eq. 9), in the block's buffer."""
        _kernels.wrench_matrix_into(self._b, self._a, _kernels.as_f64(pose), self._W)
        return self._W

    def distribute(self, wrench, pose) -> tension.TensionResult:
        """The block's computation as a `tension.TensionResult`, callable without a Context."""
        W = self.wrench_matrix(pose)
        if self._qp is not None:
            return self._qp.solve(W, wrench, self._t_min, self._t_max)
        if self._polygon is not None:
            return self._polygon.result(W, wrench)
        return tension.distribute(W, wrench, self._t_min, self._t_max, self.method,
                                  free_cables=self._free_cables)

    def distribute_into(self, wrench, pose, out) -> bool:
        """What the block computes: the tensions of `distribute` written into ``out``, and
        their feasibility (for the polygon, one compiled call: `tension.PolygonDistribution`)."""
        if self._polygon is not None:
            return self._polygon.into(self.wrench_matrix(pose), _kernels.as_f64(wrench), out)
        result = self.distribute(wrench, pose)
        out[:] = result.tensions
        return result.feasible

    def result(self, context) -> tension.TensionResult:
        """The `tension.TensionResult` for the inputs in ``context`` (a context of this block)."""
        return self.distribute(*self._leaf.inputs(self.GetSubsystemContext(self._leaf, context)))
