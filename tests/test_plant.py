"""Tests of CdprPlant (eq. 6-10 with rigid cables): Drake's free body, the winch formula, static
hold with friction, energy, the winding sign, slack cables, non-finite states and the outputs.

Independent references: Drake's MultibodyPlant (a free body with the CoGiRo platform's spatial
inertia about P) for the rigid-body part, and the Jacobian, J_dot x_dot and energies written out
here with ``np.cross`` and Drake's rotation matrices, not with the package's kinematics.
"""

import re

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from cdpr_drake import dynamics, kinematics, tension
from cdpr_drake.model import cogiro
from cdpr_drake.systems.friction import WinchFriction
from cdpr_drake.systems.plant import CdprPlant, NonFiniteStateError
from controller_inputs import contract_inputs

M_CABLES = 8
HOLD_POSE = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
#: Paper-like true friction (Table II's ranges): F_v [N m s/rad], F_s [N m].
VISCOUS, DRY = 0.02, 2.0


# --- independent references ------------------------------------------------------------------

def paper_rotation(o) -> np.ndarray:
    """Q = Rx(phi) Ry(theta) Rz(psi) built from Drake's elementary rotations."""
    return (RotationMatrix.MakeXRotation(o[0]) @ RotationMatrix.MakeYRotation(o[1])
            @ RotationMatrix.MakeZRotation(o[2])).matrix()


def reference_jacobian(model, p, Q) -> np.ndarray:
    """J of eq. 3 written out: row i = [u_i, (Q b_i) x u_i]."""
    qb = model.attachment_points @ Q.T
    vec = p + qb - model.exit_points
    u = vec / np.linalg.norm(vec, axis=1)[:, None]
    return np.hstack([u, np.cross(qb, u)])


def reference_jdot_twist(model, p, Q, twist) -> np.ndarray:
    """J_dot x_dot = d^2 l / dt^2 at zero acceleration, l_i = |p + Q b_i - a_i|:
    (|v_i|^2 - (u_i . v_i)^2) / l_i + u_i . (w x (w x Q b_i)), v_i = p_dot + w x Q b_i."""
    qb = model.attachment_points @ Q.T
    vec = p + qb - model.exit_points
    lengths = np.linalg.norm(vec, axis=1)
    u = vec / lengths[:, None]
    w = twist[3:6]
    v = twist[0:3] + np.cross(w, qb)
    uv = np.sum(u * v, axis=1)
    return (np.sum(v * v, axis=1) - uv ** 2) / lengths + np.sum(u * np.cross(w, np.cross(w, qb)), axis=1)


def numeric_jdot_twist(model, pose, twist, h=1e-4) -> np.ndarray:
    """Central second difference of the lengths along p + t p_dot, exp(t [w]x) Q (constant twist)."""
    Q = paper_rotation(pose[3:6])

    def lengths(t):
        R = RotationMatrix(kinematics.quaternion_to_rotation(
            kinematics.quaternion_step(np.array([1.0, 0, 0, 0]), t * twist[3:6]))).matrix() @ Q
        return np.linalg.norm(pose[0:3] + t * twist[0:3] + model.attachment_points @ R.T
                              - model.exit_points, axis=1)

    return (lengths(h) - 2 * lengths(0.0) + lengths(-h)) / h ** 2


class FreeBody:
    """A Drake MultibodyPlant free body with the platform's spatial inertia about P (body frame)."""

    def __init__(self, model):
        I_g = model.platform_inertia  # a tensor, as Drake's RotationalInertia takes it
        self.plant = MultibodyPlant(time_step=0.0)
        self.body = self.plant.AddRigidBody("platform", SpatialInertia.MakeFromCentralInertia(
            model.platform_mass, model.platform_com,
            RotationalInertia(I_g[0, 0], I_g[1, 1], I_g[2, 2], I_g[0, 1], I_g[0, 2], I_g[1, 2])))
        self.plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -model.gravity])
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()

    def set_state(self, p, Q, twist):
        self.plant.SetFreeBodyPose(self.context, self.body, RigidTransform(RotationMatrix(Q), p))
        self.plant.SetFreeBodySpatialVelocity(self.context, self.body,
                                              SpatialVelocity(w=twist[3:6], v=twist[0:3]))

    def accelerations(self, p, Q, twist, wrench) -> np.ndarray:
        """[p_ddot; w_dot] of P under ``wrench`` = [force; torque] (base frame) applied at P."""
        self.set_state(p, Q, twist)
        force = ExternallyAppliedSpatialForce()
        force.body_index = self.body.index()
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = SpatialForce(tau=wrench[3:6], f=wrench[0:3])
        self.plant.get_applied_spatial_force_input_port().FixValue(self.context, [force])
        vdot = self.plant.EvalTimeDerivatives(self.context).CopyToVector()[self.plant.num_positions():]
        return np.r_[vdot[3:6], vdot[0:3]]  # Drake orders a free body's velocities [w; v]

    def mass_matrix_and_forces(self, p, Q, twist):
        """M and (gravity - bias) = f_g - C x_dot in the [p_dot; w] order of the paper."""
        self.set_state(p, Q, twist)
        perm = np.r_[3:6, 0:3]
        M = self.plant.CalcMassMatrix(self.context)[np.ix_(perm, perm)]
        h = (self.plant.CalcGravityGeneralizedForces(self.context)
             - self.plant.CalcBiasTerm(self.context))[perm]
        return M, h

    def energy(self, p, Q, twist) -> float:
        """Kinetic + potential (m g z_G) energy of the platform."""
        self.set_state(p, Q, twist)
        return self.plant.CalcKineticEnergy(self.context) + self.plant.CalcPotentialEnergy(self.context)


def total_energy(model, body: FreeBody, x) -> float:
    """1/2 x_dot^T (M + JR^T I_m JR) x_dot + m g z_G of a plant state (quaternion attitude)."""
    Q = kinematics.quaternion_to_rotation(x[3:7])
    qdot = -(reference_jacobian(model, x[0:3], Q) @ x[7:13]) / model.winch_ratios
    return body.energy(x[0:3], Q, x[7:13]) + 0.5 * np.sum(model.motor_inertia * qdot ** 2)


def hold_tensions(model, pose=HOLD_POSE) -> np.ndarray:
    """The centroid tensions of tension.distribute(W, -f_g, 0, 5000) for the platform alone."""
    theta = dynamics.platform_parameters(model.platform_mass, model.platform_com,
                                         model.platform_inertia, kinematics.rotation(pose[3:6]))
    result = tension.distribute(kinematics.wrench_matrix(model, pose),
                                -dynamics.gravity_wrench(theta, model.gravity), 0.0, 5000.0)
    assert result.feasible
    return result.tensions


def random_states(rng, count):
    low = np.array([-4.0, -3.0, 0.5, -0.2, -0.2, -0.2])
    high = np.array([4.0, 3.0, 3.5, 0.2, 0.2, 0.2])
    for _ in range(count):
        yield rng.uniform(low, high), np.r_[rng.normal(size=3) * 0.5, rng.normal(size=3) * 0.5]


def plant_context(plant, pose, twist, tau, tau_f=np.zeros(M_CABLES)):
    context = plant.CreateDefaultContext()
    plant.set_platform_state(context, pose, twist)
    plant.GetInputPort("motor_torque").FixValue(context, tau)
    plant.GetInputPort("friction").FixValue(context, np.concatenate((tau_f, np.zeros(M_CABLES))))
    return context


def plant_with_friction(model, *, time_step, pose, torque, viscous=VISCOUS, dry=DRY):
    """Diagram: constant motor torque -> CdprPlant <-> WinchFriction."""
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("cdpr_plant", CdprPlant(model, time_step=time_step, initial_pose=pose))
    friction = builder.AddNamedSystem("winch_friction", WinchFriction(M_CABLES, viscous=viscous, dry=dry))
    source = builder.AddNamedSystem("torque", ConstantVectorSource(np.asarray(torque, dtype=float)))
    builder.Connect(plant.GetOutputPort("motor_speeds"), friction.GetInputPort("motor_speeds"))
    builder.Connect(friction.GetOutputPort("friction"), plant.GetInputPort("friction"))
    builder.Connect(source.get_output_port(), plant.GetInputPort("motor_torque"))
    return builder.Build(), plant


@pytest.fixture(scope="module")
def model():
    return cogiro()


@pytest.fixture(scope="module")
def rigid_model():
    return cogiro(motor_inertia=0.0)


@pytest.fixture
def rng():
    return np.random.default_rng(20130611)


# --- accelerations --------------------------------------------------------------------------

def test_continuous_plant_without_motor_inertia_matches_drake_free_body(rigid_model, rng):
    plant = CdprPlant(rigid_model, time_step=0.0)
    body = FreeBody(rigid_model)
    r = rigid_model.winch_ratios
    for pose, twist in random_states(rng, 8):
        tau = r * rng.uniform(200.0, 600.0, M_CABLES)
        context = plant_context(plant, pose, twist, tau)
        Q = paper_rotation(pose[3:6])
        wrench = -reference_jacobian(rigid_model, pose[0:3], Q).T @ (tau / r)  # W t, t = R^-1 tau
        drake = body.accelerations(pose[0:3], Q, twist, wrench)
        np.testing.assert_allclose(plant.platform_acceleration(context), drake, rtol=0, atol=1e-9)
        derivatives = plant.EvalTimeDerivatives(context).CopyToVector()
        np.testing.assert_allclose(derivatives[7:13], drake, rtol=0, atol=1e-9)
        np.testing.assert_allclose(derivatives[0:3], twist[0:3], rtol=0, atol=1e-15)
        # Without motor inertia the tensions are exactly R^-1 tau.
        np.testing.assert_allclose(plant.GetOutputPort("tensions").Eval(context), tau / r,
                                   rtol=1e-12, atol=1e-9)


def test_reference_jdot_twist_matches_finite_differences(model, rng):
    for pose, twist in random_states(rng, 4):
        np.testing.assert_allclose(
            reference_jdot_twist(model, pose[0:3], paper_rotation(pose[3:6]), twist),
            numeric_jdot_twist(model, pose, twist), rtol=0, atol=2e-6)


def test_continuous_plant_with_motor_inertia_matches_the_docstring_formula(model, rng):
    """(M + JR^T I_m JR) x_ddot = -JR^T (tau - tau_f) - JR^T I_m R^-1 J_dot x_dot + f_g - C x_dot."""
    plant = CdprPlant(model, time_step=0.0)
    body = FreeBody(model)
    r, im = model.winch_ratios, model.motor_inertia
    assert np.all(im == 0.03)
    for pose, twist in random_states(rng, 8):
        tau = r * rng.uniform(200.0, 600.0, M_CABLES)
        tau_f = rng.normal(size=M_CABLES) * 2.0
        context = plant_context(plant, pose, twist, tau, tau_f)
        Q = paper_rotation(pose[3:6])
        JR = reference_jacobian(model, pose[0:3], Q) / r[:, None]
        jdx = reference_jdot_twist(model, pose[0:3], Q, twist)
        M, h = body.mass_matrix_and_forces(pose[0:3], Q, twist)
        expected = np.linalg.solve(M + JR.T @ (im[:, None] * JR),
                                   -JR.T @ (tau - tau_f) - JR.T @ (im * jdx / r) + h)
        np.testing.assert_allclose(plant.platform_acceleration(context), expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(plant.EvalTimeDerivatives(context).CopyToVector()[7:13], expected,
                                   rtol=0, atol=1e-9)
        # The tensions are eq. 10 solved for t: R^-1 (tau - tau_f - I_m q_ddot).
        qdd = -(JR @ expected + jdx / r)
        np.testing.assert_allclose(plant.GetOutputPort("tensions").Eval(context),
                                   (tau - tau_f - im * qdd) / r, rtol=0, atol=1e-7)
        # The motor inertia matters here (I_m / r^2 = 59 kg a cable): not the rigid-body answer.
        rigid = np.linalg.solve(M, -JR.T @ (tau - tau_f) + h)
        assert np.linalg.norm(expected - rigid) > 0.1 * np.linalg.norm(rigid)


# --- static hold ------------------------------------------------------------------------------

@pytest.mark.parametrize("time_step, scheme, duration", [
    (5e-4, None, 1.0),
    # RK3 on the friction's stiffness (I_m / (F_s mu) ~ 15 us) needs ~23,000 steps a second (10 s
    # of wall time, measured): a short explicit run here, the full second with implicit Radau.
    (0.0, "runge_kutta3", 0.05),
    (0.0, "radau3", 1.0),
])
def test_static_hold_with_friction_keeps_the_platform_still(model, time_step, scheme, duration):
    t = hold_tensions(model)
    np.testing.assert_allclose(t, [368.25, 354.94, 379.59, 363.26, 344.70, 380.03, 360.08, 375.68],
                               rtol=0, atol=0.006)  # the static check's centroid tensions
    diagram, plant = plant_with_friction(model, time_step=time_step, pose=HOLD_POSE,
                                         torque=model.winch_ratios * t)
    simulator = Simulator(diagram)
    if scheme is not None:
        ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, accuracy=1e-8,
                                             max_step_size=1e-2), simulator)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    context = plant.GetMyContextFromRoot(simulator.get_context())
    pose = plant.GetOutputPort("pose").Eval(context)
    assert np.linalg.norm(pose[0:3] - HOLD_POSE[0:3]) < 1e-6
    assert np.linalg.norm(pose[3:6]) < 1e-6
    assert np.linalg.norm(plant.GetOutputPort("twist").Eval(context)) < 1e-6
    # RK3 hovering at its stability limit leaves ~2e-4 N of tension ripple (measured).
    np.testing.assert_allclose(plant.GetOutputPort("tensions").Eval(context), t, rtol=0,
                               atol=1e-6 if scheme != "runge_kutta3" else 1e-3)
    assert plant.GetOutputPort("slack_cables").Eval(context)[0] == 0


# --- energy -----------------------------------------------------------------------------------

FALL_POSE = np.array([0.0, 0.0, 2.0, 0.05, -0.03, 0.1])
FALL_TWIST = np.array([0.3, -0.2, 0.1, 0.2, -0.1, 0.3])


def free_fall_energies(model, *, time_step, scheme=None, accuracy=None, friction=False,
                       duration=0.5, samples=50):
    """Energy of the platform released with FALL_TWIST under zero motor torque, sampled."""
    if friction:
        diagram, plant = plant_with_friction(model, time_step=time_step, pose=FALL_POSE,
                                             torque=np.zeros(M_CABLES))
        simulator = Simulator(diagram)
        context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    else:
        plant = CdprPlant(model, time_step=time_step, initial_pose=FALL_POSE)
        simulator = Simulator(plant)
        context = simulator.get_mutable_context()
        plant.GetInputPort("motor_torque").FixValue(context, np.zeros(M_CABLES))
        plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
    plant.set_platform_state(context, FALL_POSE, FALL_TWIST)
    if scheme is not None:
        ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, accuracy=accuracy,
                                             max_step_size=5e-3), simulator)
    simulator.Initialize()
    body = FreeBody(model)
    state = lambda: plant.platform_state(context)  # noqa: E731
    energies = [total_energy(model, body, state())]
    kinetic_max = 0.0
    for t in np.linspace(duration / samples, duration, samples):
        simulator.AdvanceTo(t)
        x = state()
        energies.append(total_energy(model, body, x))
        kinetic_max = max(kinetic_max, energies[-1] - body.plant.CalcPotentialEnergy(body.context))
    return np.array(energies), kinetic_max, state()


def test_energy_is_conserved_without_friction_continuous(model):
    energies, kinetic_max, x = free_fall_energies(model, time_step=0.0, scheme="runge_kutta3",
                                                  accuracy=1e-8)
    assert x[2] < FALL_POSE[2] - 0.5  # it really fell: 2053 J exchanged, ~661 J of it kinetic
    assert kinetic_max > 600.0
    # Measured: |E - E0| <= 4.2e-7 J of 2053 J (2e-10 of E0, 6e-10 of the kinetic energy).
    assert np.max(np.abs(energies - energies[0])) / abs(energies[0]) < 1e-6
    assert np.max(np.abs(energies - energies[0])) / kinetic_max < 1e-6


def test_energy_drift_of_the_discrete_step_without_friction(model):
    """The discrete step is explicit in velocity when there is no friction slope (first order):
    measured over the 0.5 s fall, E gains 0.122 J at h = 5e-4 (6e-5 of E0, 1.8e-4 of the ~690 J
    of kinetic energy) and 0.061 J at h = 2.5e-4. A gain, not a dissipation: the step's
    implicit part acts on the friction only."""
    energies, kinetic_max, _ = free_fall_energies(model, time_step=5e-4)
    drift = np.max(np.abs(energies - energies[0]))
    assert drift / abs(energies[0]) < 1e-4
    assert drift / kinetic_max < 2.5e-4


@pytest.mark.parametrize("time_step", [5e-4, 0.0])
def test_friction_removes_energy_monotonically(model, time_step):
    # The continuous plant with friction is stiff: implicit Radau, error-controlled.
    energies, _, x = free_fall_energies(model, time_step=time_step, friction=True,
                                        scheme="radau3" if time_step == 0 else None, accuracy=1e-8,
                                        duration=0.3, samples=30)
    steps = np.diff(energies)
    assert np.all(steps < 0.0), steps
    assert energies[0] - energies[-1] > 10.0  # a real loss, not rounding


# --- the winding sign (a positive K_p e_q moves the platform toward the target) -------------

def test_positive_kp_eq_moves_the_platform_toward_the_target(model):
    t = hold_tensions(model)
    q_hold = kinematics.motor_angles(model, kinematics.cable_lengths(model, HOLD_POSE))
    for offset in ([0.05, 0, 0, 0, 0, 0], [0, -0.05, 0, 0, 0, 0], [0, 0, 0.05, 0, 0, 0]):
        target = HOLD_POSE + offset
        e_q = kinematics.motor_angles(model, kinematics.cable_lengths(model, target)) - q_hold
        diagram, plant = plant_with_friction(model, time_step=5e-4, pose=HOLD_POSE,
                                             torque=model.winch_ratios * t + 30.0 * e_q,
                                             viscous=0.0, dry=0.0)
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.1)
        pose = plant.GetOutputPort("pose").Eval(plant.GetMyContextFromRoot(simulator.get_context()))
        moved = pose[0:3] - HOLD_POSE[0:3]
        direction = np.asarray(offset[0:3]) / 0.05
        assert moved @ direction > 0.8 * np.linalg.norm(moved) > 0, (offset, moved)


def test_a_larger_motor_torque_shortens_its_cable(model):
    t = hold_tensions(model)
    for i in (0, 3, 5):
        torque = model.winch_ratios * t
        torque[i] += 5.0
        diagram, plant = plant_with_friction(model, time_step=5e-4, pose=HOLD_POSE, torque=torque,
                                             viscous=0.0, dry=0.0)
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.05)
        context = plant.GetMyContextFromRoot(simulator.get_context())
        lengths = kinematics.cable_lengths(model, plant.GetOutputPort("pose").Eval(context))
        change = lengths - kinematics.cable_lengths(model, HOLD_POSE)
        assert change[i] < 0 and change[i] == change.min(), change
        # ... and its motor turned forward (q grows as cable winds in: l = l0 - r q).
        assert plant.GetOutputPort("motor_speeds").Eval(context)[i] > 0


# --- slack cables ----------------------------------------------------------------------------

@pytest.mark.parametrize("time_step", [0.0, 5e-4])
def test_negative_motor_torque_gives_slack_cables(model, time_step):
    """Rigid cables: t = R^-1 (tau - I_m q_ddot). tau = -R 100 N is NOT enough (measured: t ~ +50 N):
    alone, a motor would pay out at 100 r^2 / I_m = 1.7 m/s^2 < g, so the falling platform keeps its
    cable taut. Paying out faster than the platform falls (r^2 / I_m * 2000 N = 34 m/s^2) does not."""
    plant = CdprPlant(model, time_step=time_step, initial_pose=HOLD_POSE)
    context = plant_context(plant, HOLD_POSE, np.zeros(6), -model.winch_ratios * 100.0)
    if time_step > 0:
        context.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(context))
    assert np.all(plant.GetOutputPort("tensions").Eval(context) > 40.0)
    assert plant.GetOutputPort("slack_cables").Eval(context)[0] == 0
    context = plant_context(plant, HOLD_POSE, np.zeros(6), -model.winch_ratios * 2000.0)
    if time_step > 0:  # the tensions of the discrete plant are those of the last step
        context.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(context))
    tensions = plant.GetOutputPort("tensions").Eval(context)
    slack = plant.GetOutputPort("slack_cables").Eval(context)[0]
    assert np.count_nonzero(tensions < 0) == M_CABLES
    assert slack == M_CABLES
    # Mixed: only the cables pushed hard enough go slack.
    torque = model.winch_ratios * hold_tensions(model)
    torque[[1, 4]] = -model.winch_ratios[[1, 4]] * 2000.0
    context = plant_context(plant, HOLD_POSE, np.zeros(6), torque)
    if time_step > 0:
        context.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(context))
    tensions = plant.GetOutputPort("tensions").Eval(context)
    assert 0 < np.count_nonzero(tensions < 0) < M_CABLES
    assert plant.GetOutputPort("slack_cables").Eval(context)[0] == np.count_nonzero(tensions < 0)


# --- non-finite states ------------------------------------------------------------------------

def test_nan_motor_torque_raises_non_finite_state_error(model):
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("cdpr_plant", CdprPlant(model, initial_pose=HOLD_POSE))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    torque = model.winch_ratios * hold_tensions(model)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
    plant.GetInputPort("motor_torque").FixValue(context, torque)
    simulator.AdvanceTo(0.01)
    torque[2] = np.nan
    plant.GetInputPort("motor_torque").FixValue(context, torque)
    with pytest.raises(NonFiniteStateError, match=r"non-finite state at t = 0\.010000 s"):
        simulator.AdvanceTo(0.02)


# --- outputs ---------------------------------------------------------------------------------

@pytest.mark.parametrize("time_step", [0.0, 5e-4])
def test_outputs_encoders_and_pose_round_trip(model, rng, time_step):
    plant = CdprPlant(model, time_step=time_step)
    for pose, twist in random_states(rng, 5):
        context = plant_context(plant, pose, twist, np.zeros(M_CABLES))
        np.testing.assert_allclose(plant.GetOutputPort("pose").Eval(context), pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(plant.GetOutputPort("twist").Eval(context), twist, rtol=0, atol=0)
        lengths = np.linalg.norm(pose[0:3] + model.attachment_points @ paper_rotation(pose[3:6]).T
                                 - model.exit_points, axis=1)
        np.testing.assert_allclose(plant.GetOutputPort("motor_angles").Eval(context),
                                   kinematics.motor_angles(model, kinematics.cable_lengths(model, pose)),
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(plant.GetOutputPort("motor_angles").Eval(context),
                                   (model.reference_lengths - lengths) / model.winch_ratios,
                                   rtol=0, atol=1e-9)
        J = reference_jacobian(model, pose[0:3], paper_rotation(pose[3:6]))
        np.testing.assert_allclose(plant.GetOutputPort("motor_speeds").Eval(context),
                                   -J @ twist / model.winch_ratios, rtol=0, atol=1e-9)
    # At the model's reference pose the encoders read zero.
    context = plant.CreateDefaultContext()
    np.testing.assert_allclose(plant.GetOutputPort("pose").Eval(context), model.reference_pose,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.GetOutputPort("motor_angles").Eval(context), 0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("config", [
    SimulatorConfig(integration_scheme="runge_kutta2", use_error_control=False, max_step_size=5e-4),
    # Error-controlled: before the plant's finite check (3614ed4) this never returned (measured
    # > 8 min for 0.01 s: the step shrank forever); a fixed step integrated NaN silently.
    SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6, max_step_size=5e-4),
], ids=["fixed_step", "error_controlled"])
def test_nan_motor_torque_raises_in_the_continuous_plant_too(model, config):
    plant = CdprPlant(model, time_step=0.0, initial_pose=HOLD_POSE)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
    torque = model.winch_ratios * hold_tensions(model)
    plant.GetInputPort("motor_torque").FixValue(context, torque)
    ApplySimulatorConfig(config, simulator)
    simulator.AdvanceTo(0.01)
    torque[5] = np.nan
    plant.GetInputPort("motor_torque").FixValue(context, torque)
    with pytest.raises(NonFiniteStateError, match=r"non-finite .* at t = 0\.010000 s"):
        simulator.AdvanceTo(0.02)


class NanAfter(LeafSystem):
    """A controller with the port contract of systems/controller.py that holds the platform with
    the hanging wrench -f_g and no feedforward, then outputs a NaN joint feedforward after
    ``t_nan``. Its outputs depend on time only (no feedthrough, like the held real controllers)."""

    def __init__(self, model, pose, t_nan):
        super().__init__()
        m = model.num_cables
        for name, size in contract_inputs(m):
            self.DeclareVectorInputPort(name, size)
        theta = dynamics.platform_parameters(model.platform_mass, model.platform_com,
                                             model.platform_inertia, kinematics.rotation(pose[3:6]))
        hold = -dynamics.gravity_wrench(theta, model.gravity)
        time_only = {self.time_ticket()}
        self.DeclareVectorOutputPort("wrench_command", 6, lambda c, o: o.SetFromVector(hold),
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort(
            "joint_feedforward", m,
            lambda c, o: o.SetFromVector(np.full(m, np.nan) if c.get_time() > t_nan else np.zeros(m)),
            prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("pose_estimate", 6, lambda c, o: o.SetFromVector(pose),
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("fk_failures", 1, lambda c, o: o.SetFromVector([0.0]),
                                     prerequisites_of_calc=time_only)


def test_simulate_reports_a_blown_up_run_and_keeps_its_logs():
    from cdpr_drake.config import default_scenario_path, load_scenario
    from cdpr_drake.experiment.simulation import simulate

    home = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    scenario = load_scenario(default_scenario_path(), overrides=[
        "duration: 0.5\npayload: {mass: 0.0}\ntrajectory:\n"
        f"  - {{time: 0.0, pose: {home}}}\n  - {{time: 1.0, pose: {home}}}\n"])
    model = cogiro()
    result = simulate(scenario, controller=NanAfter(model, np.array(home), 0.1))
    assert result.status == "failed"
    assert result.metrics["status"] == "failed"
    assert "NonFiniteStateError" in result.reason
    assert re.search(r"non-finite state at t = 0\.100\d* s", result.reason), result.reason
    assert result.sim_time_s == pytest.approx(0.1005, abs=6e-4)
    # The logs up to the failure are kept, and the platform hung still until then.
    times, poses = result.logs["pose"]
    assert 0.09 <= times[-1] <= 0.101 and len(times) >= 90
    assert np.all(np.isfinite(poses))
    np.testing.assert_allclose(poses, np.tile(home, (len(times), 1)), rtol=0, atol=1e-9)
    assert result.metrics["max_pte_mm"] < 1e-6
