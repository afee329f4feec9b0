"""The controller port contract and the joint-space measurement processing they all share.

Every controller of this package is a `CdprController` around a `ControlLaw`: its state is
discrete, updated every ``period`` seconds (0.5 ms, the paper's 2 kHz), and its outputs are
that state (one zero-order hold, like the real control loop; no algebraic loop).

Input ports (what the real robot measures and plans):
    ``motor_angles`` (m), ``motor_speeds`` (m)       encoder readings q, q_dot
    ``desired`` (18 + 2m)                            [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d], the
                                                     `systems.trajectory_source` vector (rows:
                                                     `layouts.desired_layout`)
Output ports:
    ``wrench_command`` (6)      f = f_PD + f_ff, handed to the tension distribution (eq. 12)
    ``joint_feedforward`` (m)   tau_ff; motor torque tau_m = tau_ff + R t_TD (eq. 11)
    ``pose_estimate`` (6)       forward kinematics of the encoders, where W is evaluated
    ``fk_failures`` (1)         samples whose forward kinematics did not converge
A user's own controller with these ports can replace any of them in
`experiment.diagram.make_diagram`.

Inside, a controller is a small Diagram: a C++ Multiplexer stacks the three inputs into the
one input of a leaf system (``control_law``), whose one discrete state group
(`layouts.controller_layout`, rows `CdprController.state_rows`) holds the outputs and the
law's own state, split into the output ports by a C++ Demultiplexer. At 2 kHz every Python
call into Drake costs more than the arithmetic behind it (benchmarks/drake_call_costs.py); this
way an update reads one input and opens one writable view.

The extension point is a `ControlLaw`, handed to `CdprController` complete (composition: the
controller reads it once, in its constructor, so nothing depends on the order attributes are
set in): its `feedforward` on a `Sample` (the generic path, any law), optionally its own
discrete state (`ControlLaw.initial_state`), extra input ports (`ControlLaw.extra_inputs`) and
a compiled update (`ControlLaw.compiled_update`). The shipped laws have one: ONE
compiled call per sample (`_kernels.joint_pd_update_into` and the like: FK, geometry, J^+,
the feedforward or adaptive law, the PD wrench) writing straight into the discrete state,
which Drake hands to the update holding the current values; it computes what their
`feedforward` computes, with the same kernels (bitwise-equal outputs, tests/test_controllers.py).
A law class that overrides `feedforward` without `compiled_update` gets the generic path.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from .. import _kernels, dynamics, kinematics, layouts
from ..model import CONTROL_PERIOD, CdprModel, per_cable
from .ports import port_getters
from .tension_damping import TensionDamping

#: The outputs of the controller port contract (module docstring), every controller's.
CONTRACT_OUTPUTS = tuple(f for f in layouts.CONTROLLER_FIELDS if f not in layouts.CONTROLLER_INTERNAL)

#: The RMS length residual [m] up to which the controllers take the least-squares forward
#: kinematics as their pose estimate (the other settings: `kinematics.forward_kinematics`'s). A
#: real robot's encoder lengths never fit its model exactly (cable stretch, calibration errors:
#: the residuals of `scenarios/cogiro_realistic.yaml` are in benchmarks/README.md, far above
#: `kinematics.FK_RESIDUAL_TOLERANCE`). Above it (lengths no pose comes near) the last estimate is
#: held and the failure counted.
FK_RESIDUAL_TOLERANCE = 1e-2


@dataclasses.dataclass(frozen=True)
class PdGains:
    """Joint-space PD gains of f_PD = W R^-1 (K_p e_q + K_d e_q_dot) (eq. 12), one value or one
    per motor (the paper's, Section V-C: the scenario's controller entries' defaults)."""

    kp: float | tuple   # N m / rad
    kd: float | tuple   # N m s / rad


@dataclasses.dataclass(frozen=True)
class Sample:
    """One control sample: measurements, references and the estimated platform state."""

    q: np.ndarray
    qdot: np.ndarray
    pose_d: np.ndarray
    twist_d: np.ndarray
    accel_d: np.ndarray
    q_d: np.ndarray
    qdot_d: np.ndarray
    pose: np.ndarray            # forward kinematics of q
    geometry: kinematics.CableGeometry
    wrench_matrix: np.ndarray   # W = -J^T at `pose`
    e_q: np.ndarray             # q_d - q
    edot_q: np.ndarray          # q_dot_d - q_dot
    # the law's extra inputs by name (`ControlLaw.extra_inputs`), and the controller's state
    # before this sample by name (`layouts.CONTROLLER_FIELDS`: held outputs, pose estimates)
    inputs: dict = dataclasses.field(default_factory=dict)
    held: dict = dataclasses.field(default_factory=dict)

    def jacobian_pinv_r(self, r) -> np.ndarray:
        """-J^+ R (6 x m): maps joint errors to operational errors, e_x = -J^+ R e_q (Section V-B
        with the winding sign of eq. 1); J^+ = (J^T J)^-1 J^T for a full-rank m x 6 J."""
        J = self.geometry.jacobian
        out = np.empty((6, J.shape[0]))
        if not _kernels.pinv_r_into(J, _kernels.as_f64(np.broadcast_to(r, J.shape[0:1])), out):
            raise np.linalg.LinAlgError("Singular matrix: J^T J at the pose estimate")
        return out


@dataclasses.dataclass(frozen=True)
class UpdateConstants:
    """What a compiled update needs from its controller (`ControlLaw.compiled_update`).

    ``cables`` (m, 11) = [b (3), a (3), l0, r, 1/r, K_p, K_d] per cable; ``fk`` = (step
    tolerance, residual tolerance, max iterations) of the forward kinematics; ``inputs`` and
    ``state``: the layouts of the stacked input and of the one state group (their
    `Layout.offsets` are the kernels' row arguments); ``generic``: the controller's generic
    update(measured, state), for a compiled update to fall back on.
    """

    cables: np.ndarray
    fk: np.ndarray
    inputs: layouts.Layout
    state: layouts.Layout
    period: float
    generic: Callable


class ControlLaw:
    """The extension point of `CdprController`: what one controller computes every sample.

    Implement `feedforward`; optionally name the law's own discrete state (`initial_state`),
    its input ports beyond the contract's three (`extra_inputs`) and a compiled update
    (`compiled_update`). A law is complete when it is constructed: `CdprController` reads it
    once, in its own constructor. Its state lives in the Context (never in the law), so one law
    may serve several controllers.
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # a compiled update computes a class's own feedforward: a subclass that changes that
        # and not the compiled update is updated on the generic path
        if "feedforward" in cls.__dict__ and "compiled_update" not in cls.__dict__:
            cls.compiled_update = ControlLaw.compiled_update

    def initial_state(self) -> dict:
        """The law's own discrete state, name -> initial values (each also an output port of
        that name); `feedforward` receives it, holding the current values. None here."""
        return {}

    def extra_inputs(self) -> dict:
        """Input ports after the contract's three, name -> size, stacked after ``desired`` in
        the leaf's input (parts of `CdprController.inputs_layout`). None here."""
        return {}

    def feedforward(self, sample: Sample, state: dict):
        """(f_ff, tau_ff) for this sample; writes the new values of the law's own state into the
        arrays of ``state`` (`initial_state`'s names, holding the current values)."""
        raise NotImplementedError

    def compiled_update(self, constants: UpdateConstants):
        """A compiled update(measured, state) doing what the generic update does (measure,
        `feedforward`, the PD wrench) in place on the stacked state, or None (here): the
        generic update."""
        return None


@port_getters(inputs=layouts.CONTROLLER_INPUTS, outputs=CONTRACT_OUTPUTS)
class CdprController(Diagram):
    """A joint-space controller (Fig. 3 and 4): FK, errors, f_PD, held outputs, and the
    feedforward of its `ControlLaw` ``law`` (module docstring). ``compiled=False`` runs the
    generic update even when the law has a compiled one. ``damping`` (a
    `systems.tension_damping.TensionDamping`; None: none) closes the active damping of eq.
    D2-D4 in the same update, before the law's, on the law's input with its desired motor
    angles shifted: extra input ``measured_tensions`` (shared with a law that reads it), extra
    outputs ``damping_torque`` (added to the motor torques) and the other parts of
    `layouts.damping_parts`."""

    def __init__(self, model: CdprModel, law: ControlLaw, *, gains: PdGains,
                 period: float = CONTROL_PERIOD, initial_pose=None, name: str = "controller",
                 compiled: bool = True, damping: TensionDamping | None = None):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period: {period!r} given; a positive period in seconds required")
        if not isinstance(law, ControlLaw):
            raise ValueError(f"law: {type(law).__name__} given; a ControlLaw required")
        self.model = model
        self.law = law
        self.period = float(period)
        m = model.num_cables
        self.kp = per_cable("gains.kp", gains.kp, m)
        self.kd = per_cable("gains.kd", gains.kd, m)
        pose0 = np.array(model.reference_pose if initial_pose is None else initial_pose, dtype=float)
        # constants of the compiled updates, one row a cable
        self._cables = layouts.CONTROLLER_CABLES.columns(
            m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths,
            r=model.winch_ratios, inv_r=1.0 / model.winch_ratios, kp=self.kp, kd=self.kd)
        self._fk = np.array([kinematics.FK_STEP_TOLERANCE, FK_RESIDUAL_TOLERANCE,
                             kinematics.FK_MAX_ITERATIONS], dtype=np.float64)
        extra_inputs = self._extra_inputs_of(law, damping)
        self._extra_inputs = tuple(extra_inputs)
        self.inputs_layout = inputs = layouts.measured_layout(m).extended(*extra_inputs.items())
        initial, own, self._own = self._initial_state(law, pose0, damping)
        self.layout = layout = layouts.controller_layout(m, ((key, value.size) for key, value in own.items()))
        self.state_rows = layout.rows
        update = law.compiled_update(UpdateConstants(self._cables, self._fk, inputs, layout, self.period,
                                                     self._update)) if compiled else None
        self.compiled = update is not None
        update = update or self._update
        if damping is not None:
            update = damping.wrap(update, model, self.kp, self.period, inputs, layout)

        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("inputs", Multiplexer(
            [m, m, layouts.desired_layout(m).size] + list(extra_inputs.values())))
        self._leaf = leaf = builder.AddNamedSystem("control_law", _ControlLaw(
            inputs.size, layout.stack(**initial), self.period, update))
        split = builder.AddNamedSystem("outputs", Demultiplexer(layout.sizes))
        builder.Connect(mux.get_output_port(), leaf.get_input_port())
        builder.Connect(leaf.get_output_port(), split.get_input_port())
        for i, port_name in enumerate(layouts.CONTROLLER_INPUTS + tuple(extra_inputs)):
            builder.ExportInput(mux.get_input_port(i), port_name)
        for i, key in enumerate(layout.names):
            if key not in layouts.CONTROLLER_INTERNAL:
                builder.ExportOutput(split.get_output_port(i), key)
        builder.BuildInto(self)
        self.set_name(name)
        for port_name in extra_inputs:       # the law's own ports: getters of this instance
            setattr(self, f"get_{port_name}_input_port", functools.partial(self.GetInputPort, port_name))
        for key in own:
            setattr(self, f"get_{key}_output_port", functools.partial(self.GetOutputPort, key))

    def _extra_inputs_of(self, law: ControlLaw, damping) -> dict:
        """The input ports after the contract's, name -> size: the law's (`ControlLaw.extra_inputs`)
        and, with ``damping``, ``measured_tensions`` (shared with a law that reads it)."""
        m = self.model.num_cables
        extra_inputs = law.extra_inputs()
        if damping is None:
            return extra_inputs
        if not isinstance(damping, TensionDamping):
            raise ValueError(f"damping: {type(damping).__name__} given; a TensionDamping or None required")
        damping.checked(m)
        if extra_inputs.get("measured_tensions", m) != m:
            raise ValueError(f"extra_inputs: measured_tensions of size {extra_inputs['measured_tensions']}; "
                             f"{m} with damping")
        return {**extra_inputs, "measured_tensions": m}

    def _initial_state(self, law: ControlLaw, pose0, damping) -> tuple[dict, dict, tuple]:
        """(the one state group's initial values by name, its parts after the contract's by name,
        the law's own of them (handed to its feedforward)): the outputs, the sample before's
        estimate (the FK warm start), then the law's own state and the damping's
        (`layouts.controller_layout`)."""
        model = self.model
        # Before the first sample the robot is taken to be holding its (CAD) platform at rest.
        theta0 = dynamics.to_base_frame(dynamics.body_parameters(
            model.platform_mass, model.platform_com, model.platform_inertia), kinematics.rotation(pose0[3:6]))
        initial = {"wrench_command": -dynamics.gravity_wrench(theta0, model.gravity),
                   "joint_feedforward": np.zeros(model.num_cables), "pose_estimate": pose0,
                   "fk_failures": np.zeros(1), "pose_before": pose0}
        own = {key: np.array(value, dtype=float).reshape(-1) for key, value in law.initial_state().items()}
        law_parts = tuple(own)
        if damping is not None:
            term = damping.initial_state(model.num_cables, self.period)
            clash = sorted(set(own) & set(term))
            if clash:
                raise ValueError(f"initial_state: {clash} given; names other than the damping's "
                                 f"{sorted(term)} required")
            own.update(term)
        clash = sorted(set(own) & set(initial))
        if clash:
            raise ValueError(f"initial_state: {clash} given; names other than {sorted(initial)} required")
        return {**initial, **own}, own, law_parts

    def state_vector(self, context) -> np.ndarray:
        """A copy of the one discrete state group (rows: `state_rows`) in a context of this
        controller."""
        return self.GetSubsystemContext(self._leaf, context).get_discrete_state(0).get_value().copy()

    def set_pose_estimate(self, context, pose, before=None):
        """Sets the held pose estimate (and the one of the sample before, the FK warm start's
        other point; default the same) in a context of this controller."""
        law_context = self.GetMutableSubsystemContext(self._leaf, context)
        state = law_context.get_discrete_state(0).get_value().copy()
        state[self.state_rows["pose_estimate"]] = pose
        state[self.state_rows["pose_before"]] = pose if before is None else before
        law_context.SetDiscreteState(0, state)

    def measure(self, measured, state) -> tuple[Sample, bool]:
        """Splits the stacked inputs ``measured`` = [q; q_dot; desired] and reconstructs the pose
        from the encoders (FK, eq. 1-2), warm-started from the extrapolation of the last two
        estimates in ``state`` (the stacked state; not written).

        Returns the sample and whether forward kinematics converged (failures are counted).
        """
        m = self.model.num_cables
        rows = self.inputs_layout.rows
        q, qdot = measured[rows["motor_angles"]], measured[rows["motor_speeds"]]
        pose_d, twist_d, accel_d, q_d, qdot_d = (measured[rows[name]] for name in layouts.DESIRED_FIELDS)
        # warm start: linear extrapolation of the last two samples (error ~ a dt^2 ~ 1e-7 m); on
        # failure hold the last good estimate (and warm start); the caller counts it
        pose = state[self.state_rows["pose_estimate"]].copy()
        before = state[self.state_rows["pose_before"]].copy()
        converged, Q, qb, lengths, unit, jac = _kernels.measure_into(self._cables, _kernels.as_f64(q), self._fk,
                                                                     pose, before)
        geometry = kinematics.CableGeometry(Q, qb, lengths, unit, jac)
        sample = Sample(q, qdot, pose_d, twist_d, accel_d, q_d, qdot_d, pose, geometry,
                        -geometry.jacobian.T, q_d - q, qdot_d - qdot,
                        {name: measured[rows[name]] for name in self._extra_inputs},
                        {name: state[self.state_rows[name]].copy() for name in layouts.CONTROLLER_FIELDS})
        return sample, bool(converged)

    def pd_wrench(self, sample: Sample) -> np.ndarray:
        """f_PD = W R^-1 (K_p e_q + K_d e_q_dot), eq. 12."""
        out = np.empty(6)
        f64 = _kernels.as_f64
        _kernels.pd_wrench_into(f64(sample.geometry.jacobian), self._cables[:, layouts.COL_INV_R].copy(),
                                self._cables[:, layouts.COL_KP].copy(), self._cables[:, layouts.COL_KD].copy(),
                                f64(sample.e_q), f64(sample.edot_q), out)
        return out

    def _update(self, measured, state):
        """The generic update, in place on the stacked state ``state`` (current values on entry)."""
        rows = self.state_rows
        sample, converged = self.measure(measured, state)
        f_ff, tau_ff = self.law.feedforward(sample, {key: state[rows[key]] for key in self._own})
        state[rows["wrench_command"]] = self.pd_wrench(sample) + f_ff
        state[rows["joint_feedforward"]] = tau_ff
        state[rows["pose_before"]] = state[rows["pose_estimate"]]
        state[rows["pose_estimate"]] = sample.pose
        if not converged:
            state[rows["fk_failures"]] += 1.0


class _ControlLaw(LeafSystem):
    """The controller's leaf: input ``measured`` [q; q_dot; desired], ONE discrete state group
    updated every ``period`` by ``update(measured, state)`` in place, output ``state``."""

    def __init__(self, num_inputs: int, initial_state: np.ndarray, period: float, update):
        super().__init__()
        self._input = self.DeclareVectorInputPort("measured", num_inputs)
        self._apply = update
        index = self.DeclareDiscreteState(initial_state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("state", index)

    def _update(self, context, discrete_state):
        self._apply(self._input.Eval(context), discrete_state.get_mutable_value(0))


class JointPDLaw(ControlLaw):
    """The "no feedforward" column of Table I: f_ff = 0, tau_ff = 0, joint PD only (Section V-C)."""

    def __init__(self, num_cables: int):
        self._zero_tau = np.zeros(num_cables)

    def feedforward(self, sample, state):
        return np.zeros(6), self._zero_tau

    def compiled_update(self, constants):
        cables, fk = constants.cables, constants.fk
        inputs = constants.inputs.offsets(layouts.MEASURED_FIELDS)
        rows = constants.state.offsets(layouts.CONTROLLER_FIELDS)

        def update(measured, state):
            _kernels.joint_pd_update_into(cables, fk, inputs, rows, measured, state)
        return update


class JointPD(CdprController):
    """The joint PD controller (`JointPDLaw`)."""

    def __init__(self, model: CdprModel, *, gains: PdGains, period: float = CONTROL_PERIOD,
                 initial_pose=None, name: str = "controller"):
        super().__init__(model, JointPDLaw(model.num_cables), gains=gains, period=period,
                         initial_pose=initial_pose, name=name)
