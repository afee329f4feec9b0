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
with it; `set_platform_state` keeps them consistent), so reading them is a C++ state output
port and not a Python call: each Python output callback costs ~3 us, more than its arithmetic.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from .. import _kernels, dynamics, kinematics, tension
from ..model import CdprModel

NUM_STATES = 13
#: Tensions below this are counted as slack cables (the rigid-cable model is then invalid).
SLACK_TOLERANCE = 0.0


class NonFiniteStateError(RuntimeError):
    """The plant state became non-finite: the simulation blew up."""


def initial_state(pose, twist=np.zeros(6)) -> np.ndarray:
    """Plant state vector from a pose [x y z phi theta psi] and a twist [p_dot; omega]."""
    pose = np.asarray(pose, dtype=float)
    quat = kinematics.rotation_to_quaternion(kinematics.rotation(pose[3:6]))
    return np.concatenate((pose[0:3], quat, np.asarray(twist, dtype=float)))


class CdprPlant(LeafSystem):
    """The CDPR plant (eq. 6-10 with rigid cables).

    Input ports: ``motor_torque`` (m) tau_m; ``friction`` (2m) [tau_f; d tau_f / d q_dot] (the
    `WinchFriction` output: the slope is used by the discrete step only; zeros: no friction);
    ``payload`` (10, optional: the payload's parameters in the platform frame,
    `dynamics.body_parameters`; zero when unconnected); ``external_wrench`` (6, optional: a
    disturbance [force; moment] at P in the base frame, added to the right side of eq. 6).
    Output ports: ``motor_angles``, ``motor_speeds`` (m, the encoders), ``pose``, ``twist`` (6),
    ``tensions`` (m, implied by the dynamics), ``slack_cables`` (1, count of tensions < 0).
    """

    def __init__(self, model: CdprModel, *, time_step: float = 5e-4,
                 initial_pose=None, name: str = "cdpr_plant"):
        super().__init__()
        if not (np.isfinite(time_step) and time_step >= 0):
            raise ValueError(f"time_step: {time_step!r} given; 0 (continuous) or a positive period required")
        self.set_name(name)
        self.model = model
        self.time_step = float(time_step)
        m = model.num_cables
        f64 = _kernels.as_f64
        self._b = f64(model.attachment_points)
        self._a = f64(model.exit_points)
        self._l0 = f64(model.reference_lengths)
        self._r = f64(model.winch_ratios)
        self._inv_r = 1.0 / self._r
        self._im = f64(model.motor_inertia)
        self._gravity = float(model.gravity)
        self._zeros_6 = np.zeros(6)
        self._zeros_10 = np.zeros(10)
        self._theta_platform = dynamics.body_parameters(
            model.platform_mass, model.platform_com, model.platform_inertia)
        pose0 = model.reference_pose if initial_pose is None else initial_pose
        x0 = initial_state(pose0)

        self._tau_port = self.DeclareVectorInputPort("motor_torque", m)
        self._friction_port = self.DeclareVectorInputPort("friction", 2 * m)
        self._payload_port = self.DeclareVectorInputPort("payload", 10)
        self._external_port = self.DeclareVectorInputPort("external_wrench", 6)

        if self.time_step > 0:
            self._state_index = self.DeclareDiscreteState(x0)
            # Until the first step, the tensions of the platform hanging at rest (W t = -f_g).
            geo = kinematics.cable_geometry(model, x0, Q=kinematics.quaternion_to_rotation(x0[3:7]))
            theta = dynamics.to_base_frame(self._theta_platform, geo.Q)
            # (the tension distribution's answer: a least-squares one can be negative on a fully
            # constrained robot, a slack cable that never was)
            t_rest = tension.distribute(
                -geo.jacobian.T, -dynamics.gravity_wrench(theta, model.gravity), model.tension_min,
                model.tension_max, "polygon" if model.num_cables == 8 else "qp").tensions
            self._tension_index = self.DeclareDiscreteState(t_rest)
            # The outputs, written by each step (module docstring): functions of the state above.
            q0, qdot0, pose_0 = self._outputs_of(x0)
            self._q_index = self.DeclareDiscreteState(q0)
            self._qdot_index = self.DeclareDiscreteState(qdot0)
            self._pose_index = self.DeclareDiscreteState(pose_0)
            self._twist_index = self.DeclareDiscreteState(x0[7:13])
            self._slack_index = self.DeclareDiscreteState(
                np.array([float(np.count_nonzero(~(t_rest >= SLACK_TOLERANCE)))]))
            self.DeclarePeriodicDiscreteUpdateEvent(self.time_step, 0.0, self._step)
            for port_name, index in (("motor_angles", self._q_index), ("motor_speeds", self._qdot_index),
                                     ("pose", self._pose_index), ("twist", self._twist_index),
                                     ("tensions", self._tension_index), ("slack_cables", self._slack_index)):
                self.DeclareStateOutputPort(port_name, index)
            return
        self.DeclareContinuousState(BasicVector(x0))
        state_ticket = self.xc_ticket()
        # [q (m), q_dot (m), pose (6)] of the state, one compiled call per state
        self._outputs_cache = self.DeclareCacheEntry(
            "encoder and pose outputs", ValueProducer(
                allocate=lambda: Value[object](np.zeros(2 * m + 6)), calc=self._calc_outputs),
            prerequisites_of_calc={state_ticket})
        outputs_ticket = {self._outputs_cache.ticket()}
        for port_name, start, stop in (("motor_angles", 0, m), ("motor_speeds", m, 2 * m),
                                       ("pose", 2 * m, 2 * m + 6)):
            self.DeclareVectorOutputPort(port_name, stop - start, self._slice(start, stop),
                                         prerequisites_of_calc=outputs_ticket)
        self.DeclareVectorOutputPort("twist", 6, self._calc_twist, prerequisites_of_calc={state_ticket})
        tension_ticket = {self.all_sources_ticket()}
        self.DeclareVectorOutputPort("tensions", m, self._calc_tensions_continuous,
                                     prerequisites_of_calc=tension_ticket)
        self.DeclareVectorOutputPort("slack_cables", 1, self._calc_slack,
                                     prerequisites_of_calc=tension_ticket)

    # --- state access -------------------------------------------------------------------
    def _state(self, context) -> np.ndarray:
        if self.time_step > 0:
            return context.get_discrete_state(self._state_index).get_value()
        return context.get_continuous_state_vector().CopyToVector()

    def _outputs_of(self, x):
        """(q, q_dot, pose) of the state x (eq. 1-3; pose with the Euler angles of Q)."""
        m = self.model.num_cables
        q, qdot, pose = np.empty(m), np.empty(m), np.empty(6)
        _kernels.plant_outputs_into(self._b, self._a, self._l0, self._r, self._inv_r,
                                    _kernels.as_f64(x), q, qdot, pose)
        return q, qdot, pose

    def set_platform_state(self, context, pose, twist=np.zeros(6)):
        """Puts the platform at ``pose`` with ``twist`` in a context of this plant."""
        x = initial_state(pose, twist)
        if self.time_step > 0:
            state = context.get_mutable_discrete_state()
            state.set_value(self._state_index, x)
            q, qdot, pose_out = self._outputs_of(x)
            state.set_value(self._q_index, q)
            state.set_value(self._qdot_index, qdot)
            state.set_value(self._pose_index, pose_out)
            state.set_value(self._twist_index, x[7:13])
        else:
            context.SetContinuousState(x)

    # --- dynamics -----------------------------------------------------------------------
    def _inputs(self, context):
        """(tau, [tau_f; slope], payload, external): unconnected optional ports read as zero."""
        tau = self._tau_port.Eval(context)
        friction = self._friction_port.Eval(context)
        payload = (self._payload_port.Eval(context) if self._payload_port.HasValue(context)
                   else self._zeros_10)
        external = (self._external_port.Eval(context) if self._external_port.HasValue(context)
                    else self._zeros_6)
        return tau, friction, payload, external

    def _acceleration(self, context):
        """(x, x_ddot, tensions) of the continuous model at the context's state and inputs."""
        x = _kernels.as_f64(self._state(context))
        tau, friction, payload, external = self._inputs(context)
        theta_body = self._theta_platform + payload
        tau_f = friction[:self.model.num_cables].copy()
        xdd = np.empty(6)
        tensions = np.empty(self.model.num_cables)
        _kernels.plant_acceleration_into(self._b, self._a, self._inv_r, self._im, theta_body, x, tau,
                                         tau_f, external, self._gravity, xdd, tensions)
        return x, xdd, tensions

    def platform_acceleration(self, context) -> np.ndarray:
        """x_ddot = [p_ddot; omega_dot] of the continuous model at the context's state and inputs."""
        return self._acceleration(context)[1]

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        x, xdd, _ = self._acceleration(context)
        if not (np.all(np.isfinite(xdd)) and np.all(np.isfinite(x))):
            # an error-controlled integrator would otherwise shrink its step forever
            raise NonFiniteStateError(
                f"{self.get_name()}: non-finite derivatives at t = {context.get_time():.6f} s "
                f"(state {x.tolist()})")
        d = np.empty(NUM_STATES)
        d[0:3] = x[7:10]
        d[3:7] = kinematics.quaternion_rate(x[3:7], x[10:13])
        d[7:13] = xdd
        derivatives.get_mutable_vector().SetFromVector(d)

    def _step(self, context, discrete_state):
        """One step: implicit in velocity for friction (slope-linearised), trapezoidal in position.

        ``discrete_state`` holds the current state on entry; the kernel overwrites it in place."""
        tau, friction, payload, external = self._inputs(context)
        get = discrete_state.get_mutable_value
        x = get(self._state_index)
        ok = _kernels.plant_step_into(
            self._b, self._a, self._l0, self._r, self._inv_r, self._im, self._theta_platform,
            payload, tau, friction, external, self._gravity, self.time_step, SLACK_TOLERANCE, x,
            get(self._tension_index), get(self._q_index), get(self._qdot_index),
            get(self._pose_index), get(self._twist_index), get(self._slack_index))
        if not ok:
            raise NonFiniteStateError(
                f"{self.get_name()}: non-finite state at t = {context.get_time():.6f} s "
                f"(state {self._state(context).tolist()}, motor torque {np.asarray(tau).tolist()})")

    # --- outputs of the continuous plant -----------------------------------------------------
    def _calc_outputs(self, context, cache):
        q, qdot, pose = self._outputs_of(self._state(context))
        out = cache.get_mutable_value()
        m = self.model.num_cables
        out[0:m] = q
        out[m:2 * m] = qdot
        out[2 * m:] = pose

    def _slice(self, start: int, stop: int):
        def calc(context, output):
            output.SetFromVector(self._outputs_cache.Eval(context)[start:stop])
        return calc

    def _calc_twist(self, context, out):
        out.SetFromVector(self._state(context)[7:13])

    def _calc_tensions_continuous(self, context, out):
        out.SetFromVector(self._acceleration(context)[2])

    def _calc_slack(self, context, out):
        t = self.GetOutputPort("tensions").Eval(context)
        out.SetAtIndex(0, float(np.count_nonzero(~(t >= SLACK_TOLERANCE))))  # NaN counts as slack
