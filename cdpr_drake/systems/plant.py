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
with the ``friction_slope`` input (d tau_f / d q_dot from WinchFriction), and trapezoidal in
position, so it is stable at any step and exact for constant acceleration. ``time_step = 0``
gives the continuous model (explicit friction) for error-controlled reference runs and tests.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from .. import dynamics, kinematics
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

    Input ports: ``motor_torque`` (m) tau_m; ``friction_torque`` (m) tau_f; ``friction_slope``
    (m, optional: d tau_f / d q_dot, used by the discrete step; zero when unconnected);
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
        self._inv_r = 1.0 / model.winch_ratios
        self._theta_platform = dynamics.body_parameters(
            model.platform_mass, model.platform_com, model.platform_inertia)
        pose0 = model.reference_pose if initial_pose is None else initial_pose
        x0 = initial_state(pose0)

        self._tau_port = self.DeclareVectorInputPort("motor_torque", m)
        self._friction_port = self.DeclareVectorInputPort("friction_torque", m)
        self._slope_port = self.DeclareVectorInputPort("friction_slope", m)
        self._payload_port = self.DeclareVectorInputPort("payload", 10)
        self._external_port = self.DeclareVectorInputPort("external_wrench", 6)

        if self.time_step > 0:
            self._state_index = self.DeclareDiscreteState(x0)
            # Until the first step, the tensions of the platform hanging at rest (W t = -f_g).
            geo = kinematics.cable_geometry(model, x0, Q=kinematics.quaternion_to_rotation(x0[3:7]))
            theta = dynamics.to_base_frame(self._theta_platform, geo.Q)
            t_rest = np.linalg.lstsq(-geo.jacobian.T, -dynamics.gravity_wrench(theta, model.gravity),
                                     rcond=None)[0]
            self._tension_index = self.DeclareDiscreteState(t_rest)
            self.DeclarePeriodicDiscreteUpdateEvent(self.time_step, 0.0, self._step)
            state_ticket = self.xd_ticket()
        else:
            self.DeclareContinuousState(BasicVector(x0))
            state_ticket = self.xc_ticket()
        self._geometry_cache = self.DeclareCacheEntry(
            "geometry", ValueProducer(allocate=Value[object](None).Clone, calc=self._calc_geometry),
            prerequisites_of_calc={state_ticket})
        geo_ticket = {self._geometry_cache.ticket()}

        self.DeclareVectorOutputPort("motor_angles", m, self._calc_q, prerequisites_of_calc=geo_ticket)
        self.DeclareVectorOutputPort("motor_speeds", m, self._calc_qdot, prerequisites_of_calc=geo_ticket)
        self.DeclareVectorOutputPort("pose", 6, self._calc_pose, prerequisites_of_calc=geo_ticket)
        self.DeclareVectorOutputPort("twist", 6, self._calc_twist, prerequisites_of_calc={state_ticket})
        if self.time_step > 0:
            tension_ticket = {self.discrete_state_ticket(self._tension_index)}
            self.DeclareVectorOutputPort("tensions", m, self._calc_tensions_discrete,
                                         prerequisites_of_calc=tension_ticket)
        else:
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

    def set_platform_state(self, context, pose, twist=np.zeros(6)):
        """Puts the platform at ``pose`` with ``twist`` in a context of this plant."""
        x = initial_state(pose, twist)
        if self.time_step > 0:
            context.get_mutable_discrete_state(self._state_index).SetFromVector(x)
        else:
            context.SetContinuousState(x)

    def _calc_geometry(self, context, cache):
        x = self._state(context)
        Q = kinematics.quaternion_to_rotation(x[3:7])
        geo = kinematics.cable_geometry(self.model, x, Q=Q)
        twist = x[7:13]
        qdot = -self._inv_r * (geo.jacobian @ twist)
        cache.set_value((x.copy(), geo, qdot))

    def _geometry(self, context):
        return self._geometry_cache.Eval(context)

    # --- dynamics -----------------------------------------------------------------------
    def _inputs(self, context):
        m = self.model.num_cables
        tau = self._tau_port.Eval(context)
        tau_f = self._friction_port.Eval(context)
        slope = self._slope_port.Eval(context) if self._slope_port.HasValue(context) else np.zeros(m)
        payload = self._payload_port.Eval(context) if self._payload_port.HasValue(context) else None
        external = self._external_port.Eval(context) if self._external_port.HasValue(context) else None
        return tau, tau_f, slope, payload, external

    def _linear_system(self, context):
        """A, b of A x_ddot = b (module docstring) and the terms needed for the tensions."""
        x, geo, qdot = self._geometry(context)
        tau, tau_f, slope, payload, external = self._inputs(context)
        theta_body = self._theta_platform if payload is None else self._theta_platform + payload
        theta = dynamics.to_base_frame(theta_body, geo.Q)
        twist = x[7:13]
        JR = geo.jacobian * self._inv_r[:, None]
        im = self.model.motor_inertia
        jdx = kinematics.jacobian_dot_twist(geo, twist)
        A = dynamics.mass_matrix(theta) + JR.T @ (im[:, None] * JR)
        b = (-JR.T @ (tau - tau_f + im * self._inv_r * jdx)
             - dynamics.coriolis_wrench(theta, twist) + dynamics.gravity_wrench(theta, self.model.gravity))
        if external is not None:
            b = b + external
        return x, geo, JR, jdx, tau, tau_f, slope, A, b

    def _tensions(self, tau, tau_free, JR, jdx, acceleration):
        """Eq. 10 solved for t: R^-1 (tau - tau_f - I_m q_ddot), q_ddot = -(JR x_ddot + R^-1 J_dot x_dot)."""
        qdd = -(JR @ acceleration + self._inv_r * jdx)
        return self._inv_r * (tau - tau_free - self.model.motor_inertia * qdd)

    def platform_acceleration(self, context) -> np.ndarray:
        """x_ddot = [p_ddot; omega_dot] of the continuous model at the context's state and inputs."""
        *_, A, b = self._linear_system(context)
        return np.linalg.solve(A, b)

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        x, *_, A, b = self._linear_system(context)
        xdd = np.linalg.solve(A, b)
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
        """One step: implicit in velocity for friction (slope-linearised), trapezoidal in position."""
        x, geo, JR, jdx, tau, tau_f, slope, A, b = self._linear_system(context)
        h = self.time_step
        dv = np.linalg.solve(A + h * (JR.T @ (slope[:, None] * JR)), h * b)
        twist_new = x[7:13] + dv
        twist_mid = 0.5 * (x[7:13] + twist_new)
        x_new = np.empty(NUM_STATES)
        x_new[0:3] = x[0:3] + h * twist_mid[0:3]
        x_new[3:7] = kinematics.quaternion_step(x[3:7], h * twist_mid[3:6])
        x_new[7:13] = twist_new
        if not np.all(np.isfinite(x_new)):
            raise NonFiniteStateError(
                f"{self.get_name()}: non-finite state at t = {context.get_time():.6f} s "
                f"(state {x.tolist()}, motor torque {np.asarray(tau).tolist()})")
        # friction at the end of the step, as the implicit step used it: tau_f + D dq_dot
        tau_free = tau_f + slope * (-(JR @ dv))
        discrete_state.set_value(self._state_index, x_new)
        discrete_state.set_value(self._tension_index, self._tensions(tau, tau_free, JR, jdx, dv / h))

    # --- outputs ------------------------------------------------------------------------
    def _calc_q(self, context, out):
        _, geo, _ = self._geometry(context)
        out.SetFromVector(kinematics.motor_angles(self.model, geo.lengths))

    def _calc_qdot(self, context, out):
        out.SetFromVector(self._geometry(context)[2])

    def _calc_pose(self, context, out):
        x, geo, _ = self._geometry(context)
        out.SetFromVector(np.concatenate((x[0:3], kinematics.euler_from_rotation(geo.Q))))

    def _calc_twist(self, context, out):
        out.SetFromVector(self._state(context)[7:13])

    def _calc_tensions_discrete(self, context, out):
        out.SetFromVector(context.get_discrete_state(self._tension_index).get_value())

    def _calc_tensions_continuous(self, context, out):
        x, geo, JR, jdx, tau, tau_f, slope, A, b = self._linear_system(context)
        out.SetFromVector(self._tensions(tau, tau_f, JR, jdx, np.linalg.solve(A, b)))

    def _calc_slack(self, context, out):
        t = self.GetOutputPort("tensions").Eval(context)
        out.SetAtIndex(0, float(np.count_nonzero(~(t >= SLACK_TOLERANCE))))  # NaN counts as slack
