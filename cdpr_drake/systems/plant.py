"""CdprPlant: the CDPR "truth", platform Newton-Euler (eq. 6-8) with rigid cables and winches (eq. 10).

Substituting the winch dynamics (eq. 10, t = R^-1 (tau - tau_f - I_m q_ddot)) through rigid
cables (eq. 1 and 5 with l = l0 - r q: q_dot = -R^-1 J x_dot, q_ddot = -R^-1 (J x_ddot + J_dot x_dot))
into eq. 6 gives, with JR = R^-1 J,

    (M + JR^T I_m JR) x_ddot = -JR^T (tau - tau_f) - JR^T I_m R^-1 J_dot x_dot - (C x_dot - f_g).

State: [p (3), attitude quaternion [w x y z] (4), p_dot (3), omega (3, base frame)] — a
quaternion keeps the attitude free of Euler-angle singularities; the ports speak the paper's
[x y z phi theta psi].

Integration (``time_step``): the dry friction F_s tanh(1000 q_dot) acting on 0.03 kg m^2 of motor
inertia has a time constant of I_m / (F_s mu) ~ 10 us near q_dot = 0, so an explicit integrator
needs steps of microseconds there. With ``time_step > 0`` (the default, like MultibodyPlant's)
the plant is discrete: each step is implicit in velocity for the friction, which is linearised
with the slope half of the ``friction`` input (d tau_f / d q_dot, from WinchFriction), and trapezoidal in
position, so it is stable at any step and exact for constant acceleration. ``time_step = 0``
gives the continuous model (explicit friction) for error-controlled reference runs and tests.

Speed (the plant runs at 2 kHz): each step is ONE compiled call (`_kernels.plant_step_into`:
geometry, eq. 6-10, the implicit solve, the tensions and the outputs). With ``time_step > 0``
the outputs are discrete state written by that step (functions of the integrated state, updated
with it; `set_platform_state` keeps them consistent), all in ONE state group
(`layouts.plant_layout`)
that Drake's C++ Demultiplexer splits into the named ports: reading them is C++, not a Python
call (a Python output callback costs more than its arithmetic, benchmarks/drake_call_costs.py),
and the step opens one writable view of the state instead of seven.

Richer truths than the controllers' model (each off by default; `cables` and
`tension_sensors` derive their equations):
- ``cables=ElasticCables(...)``: unilateral spring-damper cables with the winches as bodies of
  their own (state x, q, q_dot; `cables.elastic_step_into`, discrete only). The plant starts
  in static equilibrium at the initial pose with the tensions of the tension distribution
  (each cable pre-stretched, q to match), so held by R t0 nothing moves; its encoders are homed
  there (``encoder_homing``, `homing`: by default under that load, so the readings start at the
  rigid angles of the initial pose);
- ``cables=ElasticCatenaryCables(...)``: elastic cables that sag under their own weight, one
  elastic catenary per cable solved each step (`catenary`); the same state plus each cable's
  last solution and the solver's counts (ports ``catenary_solution``, ``solver_iterations``,
  ``solver_max_iterations``, ``solver_failures``), slack counted where T_B < w L_s;
- ``drawing_point_friction``: the capstan law t_drum = t e^(mu beta sigma) at the drawing
  points, with either cable model (the winch works against t_drum, the platform gets t);
- ``tension_sensors``: the ``measured_tensions`` output (bias, seeded noise, quantisation;
  at the platform or the drum), written by the step.
Outputs added to the rigid ones: ``drum_tensions``, ``measured_tensions`` (m each) and, for
elastic cables, ``cable_stretch`` (m).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import Demultiplexer

from .. import _kernels, dynamics, kinematics, layouts, tension
from ..truth import cables as cable_models, catenary, homing
from ..truth.cables import DrawingPointFriction, ElasticCables, ElasticCatenaryCables, RigidCables
from ..model import CONTROL_PERIOD, CdprModel
from ..truth.tension_sensors import TensionSensors, measure
from .ports import port_getters


_X = layouts.PLATFORM_STATE.rows
_TWIST = layouts.PLATFORM_TWIST

#: Tensions below this are counted as slack cables (the rigid-cable model is then invalid).
SLACK_TOLERANCE = 0.0
#: The sample period of the continuous plant's tension sensors [s] (the 2 kHz control loop's).
SENSOR_PERIOD = 5e-4
#: The plant's input ports (its docstring says what each carries).
PLANT_INPUTS = ("motor_torque", "friction", "payload", "external_wrench")


class NonFiniteStateError(RuntimeError):
    """The plant state became non-finite: the simulation blew up."""


def initial_state(pose, twist=np.zeros(6)) -> np.ndarray:
    """Plant state vector from a pose [x y z phi theta psi] and a twist [p_dot; omega]."""
    pose = np.asarray(pose, dtype=float)
    quat = kinematics.rotation_to_quaternion(kinematics.rotation(pose[3:6]))
    return np.concatenate((pose[0:3], quat, np.asarray(twist, dtype=float)))


@port_getters(inputs=PLANT_INPUTS, outputs=layouts.CATENARY_FIELDS)
class CdprPlant(Diagram):
    """The CDPR plant (eq. 6-10 with rigid cables).

    Input ports: ``motor_torque`` (m) tau_m; ``friction`` (2m) [tau_f; d tau_f / d q_dot] (the
    `WinchFriction` output: the slope is used by the discrete step only; zeros: no friction);
    ``payload`` (10, optional: the payload's parameters in the platform frame,
    `dynamics.body_parameters`; zero when unconnected); ``external_wrench`` (6, optional: a
    disturbance [force; moment] at P in the base frame, added to the right side of eq. 6).
    Output ports: ``motor_angles``, ``motor_speeds`` (m, the encoders), ``pose``, ``twist`` (6),
    ``tensions`` (m, platform side, implied by the dynamics), ``slack_cables`` (1, count of
    tensions < 0; elastic: not > 0), ``drum_tensions`` (m, the winch side of the drawing
    points), ``measured_tensions`` (m, the force sensors), ``state`` (13, [p; quaternion
    [w x y z]; p_dot; omega]) and, with elastic cables, ``cable_stretch`` (m): one port for each
    part of `layouts.plant_layout` (`layouts.elastic_plant_layout`).

    ``encoder_homing`` (elastic cables; `homing.ENCODER_HOMINGS`): ``under_load`` (default)
    zeroes the encoders at the static start so that they read the rigid angles of the initial
    pose, ``unstretched`` at the unstretched lengths (each then reads its static stretch); rigid
    cables do not stretch, both are their l0 at the reference pose.

    Inside: the equations are one leaf system (``dynamics``); with ``time_step > 0`` its one
    state group (`layouts.plant_layout`) goes through a C++ Demultiplexer (``outputs``) to the ports
    (module docstring). The Diagram is the block users connect; its context's discrete state
    group 0 (or continuous state) is the leaf's.
    """

    def __init__(self, model: CdprModel, *, time_step: float = CONTROL_PERIOD, initial_pose=None,
                 cables: RigidCables | ElasticCables | ElasticCatenaryCables = RigidCables(),
                 drawing_point_friction: DrawingPointFriction = DrawingPointFriction(),
                 tension_sensors: TensionSensors = TensionSensors(),
                 encoder_homing: str = homing.ENCODER_HOMINGS[0],
                 name: str = "cdpr_plant"):
        super().__init__()
        homing.check_homing(encoder_homing)
        cable_models.check_plant_step(time_step, cables)
        self.model = model
        self.time_step = float(time_step)
        self.cables = cables
        builder = DiagramBuilder()
        # the one branch point of the cable models: the leaf whose step and state group they need
        leaf_type = (_CatenaryDynamics if isinstance(cables, ElasticCatenaryCables) else
                     _ElasticDynamics if isinstance(cables, ElasticCables) else _Dynamics)
        self._leaf = leaf = builder.AddNamedSystem("dynamics", leaf_type(
            model, self.time_step, initial_pose, cables=cables, friction=drawing_point_friction,
            sensors=tension_sensors, encoder_homing=encoder_homing))
        for port_name in PLANT_INPUTS:
            builder.ExportInput(leaf.GetInputPort(port_name), port_name)
        self.layout = layout = leaf.layout
        if self.time_step > 0:
            split = builder.AddNamedSystem("outputs", Demultiplexer(layout.sizes))
            builder.Connect(leaf.GetOutputPort("stacked"), split.get_input_port())
            for i, port_name in enumerate(layout.names):
                builder.ExportOutput(split.get_output_port(i), port_name)
        else:
            for port_name in layout.names:
                builder.ExportOutput(leaf.GetOutputPort(port_name), port_name)
        builder.BuildInto(self)
        self.set_name(name)

    def _leaf_context(self, context):
        return self.GetSubsystemContext(self._leaf, context)

    def set_platform_state(self, context, pose, twist=np.zeros(6)):
        """Puts the platform at ``pose`` with ``twist`` in a context of this plant (the discrete
        plant's ``tensions`` and ``slack_cables`` stay those of its last step: they depend on
        the inputs too)."""
        self._leaf.set_platform_state(self.GetMutableSubsystemContext(self._leaf, context), pose, twist)

    def platform_state(self, context) -> np.ndarray:
        """The state x = [p; quaternion; p_dot; omega] (13) in a context of this plant (a copy)."""
        return self._leaf.state(self._leaf_context(context)).copy()

    def platform_acceleration(self, context) -> np.ndarray:
        """x_ddot = [p_ddot; omega_dot] of the rigid continuous model at the context's state and
        inputs (a ValueError on an elastic plant, which has no such model)."""
        return self._leaf.acceleration(self._leaf_context(context))[1]


class _Equations(LeafSystem):
    """The plant's equations, what its two step strategies (`_Dynamics`: rigid cables,
    `_ElasticDynamics`: elastic ones) share: the input ports, the per-cable constants
    (``_cables``) and scalar settings (``_settings``, `layouts.PLANT_SETTINGS`) of their kernels
    and, with ``time_step > 0``, ONE output ``stacked``, the whole state group written by one
    compiled step a sample. Each strategy gives its layout, kernel, constants and static start."""

    def __init__(self, model: CdprModel, time_step: float, initial_pose, *, cables, friction, sensors,
                 encoder_homing: str):
        super().__init__()
        self.model = model
        self._cable_model = cables
        self._homing = encoder_homing
        self.time_step = time_step
        m = model.num_cables
        self.layout = layout = self._layout(m)
        self._rows = layout.rows
        self._friction = friction
        self._capstan = friction.columns(m)
        self._v0 = float(friction.sliding_speed)
        self._sensors = sensors
        self._sensor = sensors.vector(m)
        f64 = _kernels.as_f64
        self._b = f64(model.attachment_points)
        self._a = f64(model.exit_points)
        self._l0 = f64(model.reference_lengths)
        self._r = f64(model.winch_ratios)
        self._inv_r = 1.0 / self._r
        self._im = f64(model.motor_inertia)
        self._zeros_6 = np.zeros(6)
        self._zeros_10 = np.zeros(10)
        pose0 = model.reference_pose if initial_pose is None else initial_pose
        x0 = initial_state(pose0)
        self._theta_platform, self._extra_inertia = self._platform_parameters(pose0, cables)
        self._settings = layouts.PLANT_SETTINGS.stack(
            gravity=float(model.gravity), time_step=self.time_step, sliding_speed=self._v0,
            slack_tolerance=SLACK_TOLERANCE, theta_platform=self._theta_platform)

        self._tau_port = self.DeclareVectorInputPort("motor_torque", m)
        self._friction_port = self.DeclareVectorInputPort("friction", 2 * m)
        self._payload_port = self.DeclareVectorInputPort("payload", 10)
        self._external_port = self.DeclareVectorInputPort("external_wrench", 6)
        if self.time_step > 0:
            self._offsets = layout.offsets(self._fields)
            t_rest = self.rest_tensions(x0)
            self._cables = self._constants(cables, x0, t_rest)
            self._state_index = self.DeclareDiscreteState(self._initial_stacked(x0, t_rest))
            self.DeclarePeriodicDiscreteUpdateEvent(self.time_step, 0.0, self._step)
            self.DeclareStateOutputPort("stacked", self._state_index)
        else:
            self._cables = self._constants(cables, x0, None)
            self._declare_continuous(x0)

    def _platform_parameters(self, pose0, cables):
        """(the platform's body parameters theta_platform (eq. 23), inertia added to each motor)."""
        return dynamics.body_parameters(self.model.platform_mass, self.model.platform_com,
                                        self.model.platform_inertia), 0.0

    def rest_tensions(self, x) -> np.ndarray:
        """The tensions of the platform hanging at rest at the state x (W t = -f_g), the tension
        distribution's answer (a least-squares one can be negative on a fully constrained robot,
        a slack cable that never was)."""
        geo = kinematics.cable_geometry(self.model, x, Q=kinematics.quaternion_to_rotation(x[3:7]))
        theta = dynamics.to_base_frame(self._theta_platform, geo.Q)
        return tension.distribute(
            -geo.jacobian.T, -dynamics.gravity_wrench(theta, self.model.gravity), self.model.tension_min,
            self.model.tension_max, "polygon" if self.model.num_cables == 8 else "qp").tensions

    def _measure(self, platform, drum, sample: int) -> np.ndarray:
        return measure(self._sensors, platform, drum, sample)

    def state(self, context) -> np.ndarray:
        """x of a context of this leaf (a view for the discrete plant)."""
        if self.time_step > 0:
            return context.get_discrete_state(self._state_index).get_value()[self._rows["state"]]
        return context.get_continuous_state_vector().CopyToVector()

    def acceleration(self, context):
        """The continuous model's (x, x_ddot, tensions): the rigid strategy's only."""
        raise ValueError(f"{self.GetSystemPathname()}: platform_acceleration is the rigid continuous model's; "
                         f"the plant with cables: !{type(self._cable_model).__name__} has none")

    def _inputs(self, context):
        """(tau, [tau_f; slope], payload, external): unconnected optional ports read as zero."""
        tau = self._tau_port.Eval(context)
        friction = self._friction_port.Eval(context)
        payload = (self._payload_port.Eval(context) if self._payload_port.HasValue(context)
                   else self._zeros_10)
        external = (self._external_port.Eval(context) if self._external_port.HasValue(context)
                    else self._zeros_6)
        return tau, friction, payload, external

    def _step(self, context, discrete_state):
        """One step of the strategy's kernel; ``discrete_state`` holds the current state on
        entry, the kernel overwrites it in place."""
        tau, friction, payload, external = self._inputs(context)
        if not self._kernel(self._cables, self._settings, self._sensor, self._next_sample(context),
                            self._offsets, payload, tau, friction, external,
                            discrete_state.get_mutable_value(self._state_index)):
            raise NonFiniteStateError(
                f"{self.GetSystemPathname()}: non-finite state at t = {context.get_time():.6f} s "
                f"(state {self.state(context).tolist()}, motor torque {np.asarray(tau).tolist()})")

    def _next_sample(self, context) -> int:
        """The plant sample k of the state the step writes (time k h, one step after now)."""
        return int(round(context.get_time() / self.time_step)) + 1


class _Dynamics(_Equations):
    """Rigid cables (eq. 6-10): the discrete step `_kernels.plant_step_into` (implicit in
    velocity for friction, slope-linearised, trapezoidal in position) or, with ``time_step = 0``,
    the continuous model with the ports of `CdprPlant` as outputs of their own."""

    _fields = layouts.PLANT_FIELDS
    _kernel = staticmethod(_kernels.plant_step_into)

    @staticmethod
    def _layout(m):
        return layouts.plant_layout(m)

    def _constants(self, cables, x0, t_rest) -> np.ndarray:
        """The per-cable constants of the rigid kernels (`layouts.RIGID_CABLES`)."""
        return layouts.RIGID_CABLES.columns(
            self.model.num_cables, b=self._b, a=self._a, l0=self._l0, r=self._r, inv_r=self._inv_r,
            motor_inertia=self._im, capstan=self._capstan)

    def _initial_stacked(self, x0, t_rest) -> np.ndarray:
        """The state group before the first step: the platform at rest at x0 with ``t_rest``."""
        stacked = np.zeros(self.layout.size)
        rows = self._rows
        stacked[rows["tensions"]] = t_rest
        stacked[rows["drum_tensions"]] = t_rest     # at rest the capstan ratio is 1
        stacked[rows["measured_tensions"]] = self._measure(t_rest, t_rest, 0)
        stacked[rows["slack_cables"]] = float(np.count_nonzero(~(t_rest >= SLACK_TOLERANCE)))
        self._write_state(stacked, x0)
        return stacked

    def _declare_continuous(self, x0):
        """The continuous state x and the ports of `CdprPlant`: the parts of the layout that are
        functions of the state, one compiled call per state (the tensions and their slack count
        depend on the inputs too: ports of their own)."""
        layout, m = self.layout, self.model.num_cables
        self.DeclareContinuousState(BasicVector(x0))
        self._outputs_cache = self.DeclareCacheEntry(
            "state outputs", ValueProducer(
                allocate=lambda: Value[object](np.zeros(layout.size)), calc=self._calc_outputs),
            prerequisites_of_calc={self.xc_ticket()})
        outputs_ticket = {self._outputs_cache.ticket()}
        sizes = dict(layout.parts)
        for port_name in ("state", "motor_angles", "motor_speeds", "pose", "twist"):
            self.DeclareVectorOutputPort(port_name, sizes[port_name], self._part(layout.rows[port_name]),
                                         prerequisites_of_calc=outputs_ticket)
        tension_ticket = {self.all_sources_ticket()}
        self.DeclareVectorOutputPort("tensions", m, self._calc_tensions_continuous,
                                     prerequisites_of_calc=tension_ticket)
        self.DeclareVectorOutputPort("slack_cables", 1, self._calc_slack,
                                     prerequisites_of_calc=tension_ticket)
        self.DeclareVectorOutputPort("drum_tensions", m, self._calc_drum_continuous,
                                     prerequisites_of_calc=tension_ticket)
        self.DeclareVectorOutputPort("measured_tensions", m, self._calc_measured_continuous,
                                     prerequisites_of_calc={self.all_sources_ticket(), self.time_ticket()})

    def _outputs_of(self, x):
        """(q, q_dot, pose) of the state x (eq. 1-3; pose with the Euler angles of Q)."""
        m = self.model.num_cables
        q, qdot, pose = np.empty(m), np.empty(m), np.empty(6)
        _kernels.plant_outputs_into(self._b, self._a, self._l0, self._r, self._inv_r,
                                    _kernels.as_f64(x), q, qdot, pose)
        return q, qdot, pose

    def _write_state(self, stacked, x):
        """Writes x and the outputs that are functions of it into the stacked state group."""
        rows = self._rows
        stacked[rows["state"]] = x
        stacked[rows["motor_angles"]], stacked[rows["motor_speeds"]], stacked[rows["pose"]] = \
            self._outputs_of(x)
        stacked[rows["twist"]] = x[_TWIST]

    def set_platform_state(self, context, pose, twist=np.zeros(6)):
        """Puts the platform at ``pose`` with ``twist`` in a context of this leaf."""
        x = initial_state(pose, twist)
        if self.time_step > 0:
            stacked = context.get_discrete_state(self._state_index).get_value().copy()
            self._write_state(stacked, x)
            context.get_mutable_discrete_state().set_value(self._state_index, stacked)
        else:
            context.SetContinuousState(x)

    def acceleration(self, context):
        """(x, x_ddot, tensions) of the continuous model at the context's state and inputs."""
        x = _kernels.as_f64(self.state(context))
        tau, friction, payload, external = self._inputs(context)
        theta_body = self._theta_platform + payload
        tau_f = friction[:self.model.num_cables].copy()
        xdd = np.empty(6)
        tensions = np.empty(self.model.num_cables)
        _kernels.plant_acceleration_into(self._cables, self._settings, theta_body, x, tau, tau_f, external,
                                         xdd, tensions)
        return x, xdd, tensions

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        x, xdd, _ = self.acceleration(context)
        if not (np.all(np.isfinite(xdd)) and np.all(np.isfinite(x))):
            # an error-controlled integrator would otherwise shrink its step forever
            raise NonFiniteStateError(
                f"{self.GetSystemPathname()}: non-finite derivatives at t = {context.get_time():.6f} s "
                f"(state {x.tolist()})")
        d = np.empty(layouts.PLATFORM_STATE_SIZE)
        d[_X["position"]] = x[_X["velocity"]]
        d[_X["quaternion"]] = kinematics.quaternion_rate(x[_X["quaternion"]], x[_X["omega"]])
        d[_TWIST] = xdd
        derivatives.get_mutable_vector().SetFromVector(d)

    # --- outputs of the continuous plant -----------------------------------------------------
    def _calc_outputs(self, context, cache):
        self._write_state(cache.get_mutable_value(), self.state(context))

    def _part(self, rows: slice):
        def calc(context, output):
            output.SetFromVector(self._outputs_cache.Eval(context)[rows])
        return calc

    def _calc_tensions_continuous(self, context, out):
        out.SetFromVector(self.acceleration(context)[2])

    def _calc_slack(self, context, out):
        t = self.GetOutputPort("tensions").Eval(context)
        out.SetAtIndex(0, float(np.count_nonzero(~(t >= SLACK_TOLERANCE))))  # NaN counts as slack

    def _calc_drum_continuous(self, context, out):
        x, _, tensions = self.acceleration(context)
        out.SetFromVector(self._drum_of(x, tensions))

    def _drum_of(self, x, tensions):
        """t_drum = e t with the capstan ratios e at the state x (eq. 10's drum side)."""
        m = self.model.num_cables
        geo = kinematics.cable_geometry(self.model, x, Q=kinematics.quaternion_to_rotation(x[3:7]))
        ratio, slope = np.empty(m), np.empty(m)
        qdot = -(geo.jacobian @ x[_TWIST]) * self._inv_r
        winch = layouts.CAPSTAN_W
        _kernels.capstan_into(_kernels.as_f64(self._capstan[:, winch:winch + 3]),
                              _kernels.as_f64(self._capstan[:, layouts.CAPSTAN_MU]),
                              self._r, self._v0, _kernels.as_f64(geo.unit), qdot, ratio, slope)
        return ratio * tensions

    def _calc_measured_continuous(self, context, out):
        x, _, tensions = self.acceleration(context)
        out.SetFromVector(self._measure(tensions, self._drum_of(x, tensions),
                                        int(round(context.get_time() / SENSOR_PERIOD))))


class _ElasticDynamics(_Equations):
    """The plant's equations with elastic cables (`cables`): one state group
    (`layouts.elastic_plant_layout`) holding x, q, q_dot and the outputs, one compiled call a
    step (`cables.elastic_step_into`)."""

    _fields = layouts.ELASTIC_FIELDS
    _kernel = staticmethod(cable_models.elastic_step_into)
    #: Half of each chord's mass on the platform (`cables.lumped_cable_mass`).
    _lumps_on_platform = True

    @staticmethod
    def _layout(m):
        return layouts.elastic_plant_layout(m)

    def _platform_parameters(self, pose0, cables):
        """The platform's body parameters and the motors' added inertia, with the cables' mass
        lumped at their ends (`cables.lumped_cable_mass`)."""
        theta, _ = super()._platform_parameters(pose0, cables)
        lumps, extra_inertia = cable_models.lumped_cable_mass(self.model, pose0, cables)
        return (theta + lumps if self._lumps_on_platform else theta), extra_inertia

    def _constants(self, cables, x0, t_rest) -> np.ndarray:
        """The per-cable constants of the step kernel (`layouts.ELASTIC_CABLES`), the encoders
        homed at the static start (`cables.equilibrium_lengths`: at rest at x0, each cable
        stretched by its rest tension ``t_rest``; `homing`: L0 of L = L0 - r q)."""
        constants = self._cable_columns(cables)
        chords, L = self._static_lengths(constants, x0, t_rest)
        constants[:, layouts.COL_L0] = homing.drum_lengths_at_zero(
            self._homing, self._l0, constants[:, layouts.COL_DRUM_SIDE], chords, L)
        return constants

    def _cable_columns(self, cables) -> np.ndarray:
        return cable_models.cable_constants(self.model, cables, self._friction, self._extra_inertia)

    def _initial_stacked(self, x0, t_rest) -> np.ndarray:
        """The static start: at rest at x0 with ``t_rest``, q chosen to match."""
        stacked = np.zeros(self.layout.size)
        self._place(stacked, x0, t_rest)
        return stacked

    def _static_lengths(self, constants, x, t_rest):
        """(chords l(x), unstretched lengths L off the drums) of the platform at rest at the
        state x carrying ``t_rest`` (the cables' ``constants``)."""
        chords = kinematics.cable_lengths(self.model, np.r_[x[0:3], kinematics.euler_from_rotation(
            kinematics.quaternion_to_rotation(x[3:7]))])
        return chords, cable_models.equilibrium_lengths(
            chords, t_rest, constants[:, layouts.COL_EA], constants[:, layouts.COL_DRUM_SIDE])

    def _place(self, stacked, x, t_rest):
        """Writes x (at rest: its twist is kept), the static-start q (q_dot = 0) for the
        tensions ``t_rest``, and the outputs at that state, into the stacked state group."""
        rows = self._rows
        L = self._static_lengths(self._cables, x, t_rest)[1]
        stacked[rows["state"]] = x
        stacked[rows["motor_angles"]] = (self._cables[:, layouts.COL_L0] - L) * self._inv_r
        stacked[rows["motor_speeds"]] = 0.0
        if not self._write_outputs(stacked):
            raise ValueError(f"{self.GetSystemPathname()}: a cable's unstretched length is <= 0 at the "
                             "initial pose; shorter drum_side_length or another pose required")

    def _write_outputs(self, stacked) -> bool:
        """The outputs at the state in ``stacked`` (`cables.elastic_outputs_into`)."""
        return cable_models.elastic_outputs_into(self._cables, self._v0, self._sensor, 0, self._offsets, stacked)

    def set_platform_state(self, context, pose, twist=np.zeros(6)):
        """Puts the platform at ``pose`` with ``twist`` and the winches at the static start of
        that pose (each cable stretched by its rest tension, q_dot = 0)."""
        x = initial_state(pose, twist)
        stacked = context.get_discrete_state(self._state_index).get_value().copy()
        self._place(stacked, x, self.rest_tensions(x))
        context.get_mutable_discrete_state().set_value(self._state_index, stacked)


class _CatenaryDynamics(_ElasticDynamics):
    """The elastic plant with cables that sag (`catenary`): its state group
    (`layouts.catenary_plant_layout`) adds each cable's last solution and the solver's counts;
    the static start is the catenaries' (`catenary.statics`: the rest tensions at B with the
    tangents' wrench matrix, each L carrying its tension, `catenary.length_for_tension`)."""

    _fields = layouts.CATENARY_FIELDS
    _kernel = staticmethod(catenary.catenary_step_into)
    _lumps_on_platform = False           # the catenary carries the cable's weight

    def __init__(self, model, time_step, initial_pose, *, cables, **options):
        self._catenary_cables = cables
        super().__init__(model, time_step, initial_pose, cables=cables, **options)

    @staticmethod
    def _layout(m):
        return layouts.catenary_plant_layout(m)

    def rest_tensions(self, x) -> np.ndarray:
        """The tensions at B of the platform at rest at the state x (`catenary.statics`)."""
        return catenary.statics(self.model, self._pose_of(x), self._catenary_cables).tensions

    @staticmethod
    def _pose_of(x):
        return np.r_[x[0:3], kinematics.euler_from_rotation(kinematics.quaternion_to_rotation(x[3:7]))]

    def _cable_columns(self, cables) -> np.ndarray:
        return catenary.catenary_constants(self.model, cables, self._friction, self._extra_inertia)

    def _static_lengths(self, constants, x, t_rest):
        """(chords l(x), the L off the drums whose catenaries carry ``t_rest`` at B)."""
        geo = kinematics.cable_geometry(self.model, self._pose_of(x))
        c = constants
        L = [catenary.length_for_tension(self.model.exit_points[i], x[0:3] + geo.qb[i], t_rest[i],
                                         c[i, layouts.COL_DRUM_SIDE], c[i, layouts.COL_EA],
                                         c[i, layouts.COL_WEIGHT])[0] for i in range(self.model.num_cables)]
        return geo.lengths, np.array(L)

    def _write_outputs(self, stacked) -> bool:
        """The catenaries solved from their cold starts at the state in ``stacked`` and the
        outputs there (`catenary.catenary_outputs_into`); the solver's counts start at 0."""
        rows = self._rows
        stacked[rows["catenary_solution"]] = 0.0       # (0, 0) is no solution: the cold start
        ok = catenary.catenary_outputs_into(self._cables, self._v0, self._sensor, 0, self._offsets, stacked,
                                            np.zeros(3))
        for name in ("solver_iterations", "solver_max_iterations", "solver_failures"):
            stacked[rows[name]] = 0.0
        return ok
