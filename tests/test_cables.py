"""Tests of the elastic cables and the drawing points (`cdpr_drake.truth.cables`): Drake's free body on
8 LinearSpringDampers, energy, the vertical mode against the linearised model, the static
stretch, the capstan ratio, slack cables, the static start and the stability of the step.

Independent references: Drake's MultibodyPlant (a free body with the platform's inertia hung
from LinearSpringDamper force elements) and, written out here with numpy, the chord lengths,
the Jacobian (``np.cross``), the wrap angles, the energies and the linearised model.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import LinearSpringDamper, RotationalInertia, SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from cdpr_drake import _kernels, dynamics, kinematics, layouts, tension
from cdpr_drake.truth import cables
from cdpr_drake.model import cogiro
from cdpr_drake.systems.plant import CdprPlant, initial_state
from cdpr_drake.truth.tension_sensors import TensionSensors
from test_plant import FreeBody, reference_jacobian

M_CABLES = 8
STEP = 5e-4
V0 = 1e-3          # capstan sliding speed [m/s]
DRUM_SIDE = 3.0    # m
HOME = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
OFF_CENTRE = np.array([1.5, -1.0, 2.0, 0.05, -0.03, 0.1])
KICK = np.array([0.002, -0.0015, 0.005, 0.002, -0.0015, 0.001])   # [m/s, rad/s]


def rest_tensions(model, pose):
    """The tension distribution's answer for the platform alone at rest at ``pose``."""
    geo = kinematics.cable_geometry(model, pose)
    theta = dynamics.to_base_frame(dynamics.body_parameters(
        model.platform_mass, model.platform_com, model.platform_inertia), geo.Q)
    return tension.distribute(-geo.jacobian.T, -dynamics.gravity_wrench(theta, model.gravity),
                              model.tension_min, model.tension_max, "polygon").tensions


class Rig:
    """The elastic plant's step on its own: the platform at rest at ``pose`` with each cable
    pre-stretched by its rest tension (`cables.equilibrium_lengths`), held by tau = R t0."""

    def __init__(self, model, *, axial_stiffness, damping=0.0, pose=HOME, mu=0.0, step=STEP):
        self.model = model
        m = model.num_cables
        self.t0 = rest_tensions(model, pose)
        self.constants = cables.cable_constants(
            model, cables.ElasticCables([axial_stiffness], [damping], [DRUM_SIDE]),
            cables.DrawingPointFriction(coefficient=mu, sliding_speed=V0))
        layout = layouts.elastic_plant_layout(m)
        self.rows = layout.rows
        self.offsets = layout.offsets(layouts.ELASTIC_FIELDS)
        self.sensor = TensionSensors().vector(m)
        self.s = np.zeros(layout.size)
        chords = kinematics.cable_lengths(model, pose)
        L = cables.equilibrium_lengths(chords, self.t0, axial_stiffness, DRUM_SIDE)
        self.s[self.rows["state"]] = initial_state(pose)
        self.s[self.rows["motor_angles"]] = (self.constants[:, layouts.COL_L0] - L) / model.winch_ratios
        self.settings = layouts.PLANT_SETTINGS.stack(
            gravity=model.gravity, time_step=step, sliding_speed=V0, theta_platform=dynamics.body_parameters(
                model.platform_mass, model.platform_com, model.platform_inertia))
        self.tau = model.winch_ratios * self.t0
        self.friction = np.zeros(2 * m)
        self.refresh()

    def refresh(self):
        assert cables.elastic_outputs_into(self.constants, V0, self.sensor, 0, self.offsets, self.s)

    def step(self):
        assert cables.elastic_step_into(self.constants, self.settings, self.sensor, 0, self.offsets,
                                        np.zeros(10), self.tau, self.friction, np.zeros(6), self.s)

    @property
    def x(self):
        """The platform's state [p; quaternion; p_dot; omega] (a view)."""
        return self["state"]

    def __getitem__(self, name):
        return self.s[self.rows[name]]

    def kick(self, twist, qdot=None):
        self.x[7:13] = twist
        if qdot is not None:
            self["motor_speeds"][:] = qdot
        self.refresh()

    def unstretched(self):
        return self.constants[:, layouts.COL_L0] - self.model.winch_ratios * self["motor_angles"]


@pytest.fixture(scope="module")
def model():
    return cogiro()


# --- static start ------------------------------------------------------------------------------

@pytest.mark.parametrize("axial_stiffness", [1e5, 1e9])
def test_static_start_has_no_transient(model, axial_stiffness):
    """Pre-stretched by the rest tensions and held by R t0, nothing moves: |v| < 1e-6 over 0.1 s.
    Measured: 6.7e-13 (EA 1e5 N), 5.0e-10 (1e9 N; the rest tensions are exact to ~1e-11 N,
    1e-19 m of stretch at k = 1e8 N/m)."""
    rig = Rig(model, axial_stiffness=axial_stiffness, damping=2e-3, pose=OFF_CENTRE)
    np.testing.assert_allclose(rig["tensions"], rig.t0, rtol=1e-9)
    worst = 0.0
    for _ in range(200):
        rig.step()
        worst = max(worst, np.abs(rig.x[7:13]).max(), np.abs(rig["motor_speeds"]).max())
    assert worst < 1e-6


# --- Drake: a free body on 8 LinearSpringDampers -------------------------------------------------

def test_locked_winches_match_drake_spring_dampers(model):
    """Winches locked (I_m = 1e12 kg m^2: r t / I_m moves them < 1e-11 rad in 2 s), every cable
    taut: after a kick, each attachment point B_i follows Drake's MultibodyPlant free body hung
    from 8 LinearSpringDampers (A_i to B_i, free length L_i - d_i, k_i = EA / L_i, c_i = beta k_i)
    integrated by RK5 at accuracy 1e-11, to 1e-6 m over 2 s. Measured: 6.3e-7 m for 2.0e-4 m
    of motion; the error is first order in the damping (backward Euler) and second in the
    springs: 1.2e-6 m at twice the kick, 5.8e-7 m undamped at twice the kick."""
    locked = cogiro(motor_inertia=1e12)
    EA, beta = 5e5, 2e-3
    rig = Rig(locked, axial_stiffness=EA, damping=beta)
    rig.kick(KICK)
    L = rig.unstretched()
    k = EA / L
    plant = MultibodyPlant(time_step=0.0)
    I_g = locked.platform_inertia
    body = plant.AddRigidBody("platform", SpatialInertia.MakeFromCentralInertia(
        locked.platform_mass, locked.platform_com,
        RotationalInertia(I_g[0, 0], I_g[1, 1], I_g[2, 2], I_g[0, 1], I_g[0, 2], I_g[1, 2])))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -locked.gravity])
    for i in range(M_CABLES):
        plant.AddForceElement(LinearSpringDamper(plant.world_body(), locked.exit_points[i], body,
                                                 locked.attachment_points[i], L[i] - DRUM_SIDE, k[i],
                                                 beta * k[i]))
    plant.Finalize()
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    plant.SetFreeBodyPose(context, body, RigidTransform(RotationMatrix(kinematics.rotation(HOME[3:6])),
                                                        HOME[0:3]))
    plant.SetFreeBodySpatialVelocity(context, body, SpatialVelocity(w=KICK[3:6], v=KICK[0:3]))
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-11,
                                         max_step_size=1e-3), simulator)
    simulator.Initialize()
    worst, motion, q0 = 0.0, 0.0, rig["motor_angles"].copy()
    for j in range(1, 4001):
        rig.step()
        assert np.all(rig["tensions"] > 0)   # every cable taut: the springs are Drake's
        if j % 20 == 0:
            simulator.AdvanceTo(j * STEP)
            X = plant.EvalBodyPoseInWorld(context, body)
            mine = rig.x[0:3] + locked.attachment_points @ kinematics.quaternion_to_rotation(rig.x[3:7]).T
            drake = X.translation() + locked.attachment_points @ X.rotation().matrix().T
            worst = max(worst, np.abs(mine - drake).max())
            motion = max(motion, np.abs(rig.x[0:3] - HOME[0:3]).max())
    assert np.abs(rig["motor_angles"] - q0).max() < 1e-9
    assert motion > 1e-4       # the kick moved the platform
    assert worst < 1e-6


# --- energy ------------------------------------------------------------------------------------

def energy_run(model, *, damping, steps=4000):
    """Total energy after a kick of platform and winches, minus its value right after the kick,
    over ``steps`` steps, and the kick's energy. No friction; constant torques tau = R t0.

    Energy: platform kinetic + gravity (Drake's free body), motors' kinetic, springs
    sum 1/2 (EA / L) s^2 of the taut cables, and the constant torques' potential -tau q. The
    law t = (EA / L) s is not a potential in (l, L): the strain energy 1/2 EA s^2 / L it comes
    from gives the winch -dU/dq = -r t (1 + s / 2L), the model's winch gets -r t (eq. 10), so
    the work of the difference, r t s / (2L) per unit q, is counted (trapezoidal sum)."""
    EA = 5e5
    rig = Rig(model, axial_stiffness=EA, damping=damping)
    body = FreeBody(model)
    r, a, b = model.winch_ratios, model.exit_points, model.attachment_points

    def energy():
        x, q, qdot = rig.x[0:13], rig["motor_angles"], rig["motor_speeds"]
        Q = kinematics.quaternion_to_rotation(x[3:7])
        L = rig.unstretched()
        s = np.linalg.norm(x[0:3] + b @ Q.T - a, axis=1) + DRUM_SIDE - L
        springs = np.sum(0.5 * EA / L * np.maximum(s, 0.0) ** 2)
        return (body.energy(x[0:3], Q, x[7:13]) + 0.5 * np.sum(model.motor_inertia * qdot ** 2)
                + springs - rig.tau @ q)

    def extra_force():
        return 0.5 * r * rig["tensions"] * rig["cable_stretch"] / rig.unstretched()

    at_rest = energy()
    rig.kick(KICK, qdot=np.linspace(-0.01, 0.01, M_CABLES))
    first = energy()
    work, out = 0.0, [0.0]
    for _ in range(steps):
        q, f = rig["motor_angles"].copy(), extra_force()
        rig.step()
        work += np.sum(0.5 * (f + extra_force()) * (rig["motor_angles"] - q))
        out.append(energy() - work - first)
    return np.array(out), first - at_rest


def test_energy_is_conserved_without_damping(model):
    """No friction, no damping, a kick: |E - E0| <= 0.1 % of the kick's energy over 2 s.
    Measured: 6.8e-4 of the kick's 1.5e-3 J (the trapezoidal springs keep it; the explicit
    geometric stiffness and the one linearisation a step are what is left)."""
    drift, kick = energy_run(model, damping=0.0)
    assert kick > 1e-3
    assert np.abs(drift).max() < 1e-3 * kick


def test_damping_never_adds_energy(model):
    """With cable damping the energy never increases (step by step, to rounding) and the
    damping removes much of the kick in 2 s. Measured: 50 % removed."""
    drift, kick = energy_run(model, damping=2e-3)
    assert np.all(np.diff(drift) <= 1e-9 * kick)
    assert drift[-1] < -0.3 * kick


# --- the vertical mode --------------------------------------------------------------------------

def test_vertical_mode_frequency_matches_the_linearised_model(model):
    """The linearised model at rest: generalised mass blockdiag(M, I_m) (M from Drake's
    MultibodyPlant) and stiffness B^T diag(k) B with B = [J, R] (s_dot = J x_dot + R q_dot; J
    from np.cross), motors free under constant torques. Started along the eigenvector of the
    most vertical elastic mode, the platform's z oscillates at that mode's frequency: within
    2 %. Measured: 5.496 Hz linearised, 5.498 Hz simulated (0.035 %)."""
    EA = 5e5
    rig = Rig(model, axial_stiffness=EA)
    body = FreeBody(model)
    Q = kinematics.rotation(HOME[3:6])
    M, _ = body.mass_matrix_and_forces(HOME[0:3], Q, np.zeros(6))
    Mbar = np.zeros((14, 14))
    Mbar[0:6, 0:6] = M
    Mbar[6:, 6:] = np.diag(model.motor_inertia)
    B = np.hstack([reference_jacobian(model, HOME[0:3], Q), np.diag(model.winch_ratios)])
    K = B.T @ np.diag(EA / rig.unstretched()) @ B
    w2, vectors = np.linalg.eig(np.linalg.solve(Mbar, K))
    w2, vectors = w2.real, vectors.real
    elastic = np.flatnonzero(w2 > 1e-6 * w2.max())
    vertical = elastic[np.argmax([abs(vectors[2, i]) / np.linalg.norm(vectors[0:6, i]) for i in elastic])]
    f_model = np.sqrt(w2[vertical]) / (2 * np.pi)
    shape = vectors[:, vertical] / np.abs(vectors[2, vertical]) * 0.005 * np.sign(vectors[2, vertical])
    rig.kick(shape[0:6], qdot=shape[6:])
    z = []
    for _ in range(4000):
        rig.step()
        z.append(rig.x[2] - HOME[2])
    z = np.array(z)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = (up + z[up] / (z[up] - z[up + 1])) * STEP
    f_sim = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    assert len(crossings) >= 4
    assert abs(f_sim - f_model) < 0.02 * f_model


# --- static stretch --------------------------------------------------------------------------------

def test_static_stretch_is_the_pose_offset_the_encoders_see(model):
    """Started with unstretched cables at an off-centre pose (q of the rigid winding law) and
    held by a joint PD about that q (the paper's K_p = 30, K_d = 1) plus R t0, the robot settles
    with each cable stretched by t_i L_i / EA. The encoders' forward kinematics (lengths
    l0 - r q, the unstretched chords) then differs from the true pose by J^+ delta_l,
    delta_l_i = t_i L_i / EA (Euler angles through S(o)^-1): to 2 %. Measured: 0.44 % of a 28 mm
    offset."""
    EA, kp, kd = 5e5, 30.0, 1.0
    rig = Rig(model, axial_stiffness=EA, damping=0.03, pose=OFF_CENTRE)   # settles within 5 s
    q_ref = kinematics.motor_angles(model, kinematics.cable_lengths(model, OFF_CENTRE))
    rig["motor_angles"][:] = q_ref
    rig.refresh()
    assert np.all(rig["tensions"] == 0.0)      # unstretched: every cable slack at the start
    hold = rig.tau.copy()
    for _ in range(10000):
        rig.tau = hold + kp * (q_ref - rig["motor_angles"]) - kd * rig["motor_speeds"]
        rig.step()
    assert np.abs(rig.x[7:13]).max() < 1e-6
    pose = np.r_[rig.x[0:3], kinematics.euler_from_rotation(kinematics.quaternion_to_rotation(rig.x[3:7]))]
    encoders = kinematics.forward_kinematics(
        model, model.reference_lengths - model.winch_ratios * rig["motor_angles"], pose).pose
    delta_l = rig["tensions"] * rig.unstretched() / EA
    J = reference_jacobian(model, pose[0:3], kinematics.rotation(pose[3:6]))
    phi, theta = pose[3], pose[4]
    S = np.array([[1.0, 0.0, np.sin(theta)], [0.0, np.cos(phi), -np.sin(phi) * np.cos(theta)],
                  [0.0, np.sin(phi), np.cos(phi) * np.cos(theta)]])    # omega = S(o) o_dot, eq. 4
    predicted = np.linalg.pinv(J) @ delta_l
    predicted[3:6] = np.linalg.solve(S, predicted[3:6])
    offset = pose - encoders
    assert np.linalg.norm(offset[0:3]) > 1e-3
    print("STRETCH", np.linalg.norm(offset[0:3]), np.linalg.norm(offset - predicted) / np.linalg.norm(predicted))
    assert np.linalg.norm(offset - predicted) < 0.02 * np.linalg.norm(predicted)


# --- the capstan law -------------------------------------------------------------------------------

def test_capstan_ratio_at_steady_sliding(model):
    """Sliding at 5 cm/s (50 v0) through each drawing point: t_drum / t = exp(+mu beta) while
    hauling in, exp(-mu beta) while paying out, to 1e-6, beta from the unit vectors written out
    here (pi - angle between -z and A_i -> B_i; ~110 deg at home)."""
    mu = 0.25
    rig = Rig(model, axial_stiffness=5e5, damping=2e-3, mu=mu)
    u = model.attachment_points + HOME[0:3] - model.exit_points
    u /= np.linalg.norm(u, axis=1)[:, None]
    beta = np.pi - np.arccos(-u[:, 2])
    assert np.all((np.radians(100) < beta) & (beta < np.radians(125)))
    for sign in (1.0, -1.0):
        rig.kick(np.zeros(6), qdot=sign * 0.05 / model.winch_ratios)
        assert np.all(rig["tensions"] > 0)
        np.testing.assert_allclose(rig["drum_tensions"] / rig["tensions"], np.exp(sign * mu * beta), rtol=1e-6)


def test_capstan_ratio_is_smooth_through_zero_speed(model):
    """The ratio exp(mu beta tanh(r q_dot / v0)) is 1 at rest and C^1 through q_dot = 0 (left and
    right difference quotients agree with the kernel's slope to 1e-6), and the eyelet's loss
    r q_dot (t_drum - t) is >= 0 at every speed."""
    mu = 0.25
    unit = kinematics.cable_geometry(model, HOME).unit
    r = model.winch_ratios
    w = np.tile([0.0, 0.0, -1.0], (M_CABLES, 1))

    def ratio(qdot):
        out, slope = np.empty(M_CABLES), np.empty(M_CABLES)
        _kernels.capstan_into(w, np.full(M_CABLES, mu), r, V0, unit, np.full(M_CABLES, qdot), out, slope)
        return out, slope

    one, slope0 = ratio(0.0)
    np.testing.assert_array_equal(one, 1.0)
    eps = 1e-7 * V0 / r[0]
    right = (ratio(eps)[0] - one) / eps
    left = (one - ratio(-eps)[0]) / eps
    np.testing.assert_allclose(right, slope0, rtol=1e-6)
    np.testing.assert_allclose(left, slope0, rtol=1e-6)
    for qdot in np.linspace(-20 * V0 / r[0], 20 * V0 / r[0], 81):
        assert np.all(r * qdot * (ratio(qdot)[0] - 1.0) >= 0.0)


# --- slack ---------------------------------------------------------------------------------------------

def test_a_slack_cable_carries_zero_is_counted_and_retensions(model):
    """Winch 0 paying out at 0.68 m/s against its holding torque: cable 0 goes slack (stretch
    < 0), carries exactly 0 N and is counted; the torque winds it back, it re-tensions and the
    state stays finite."""
    rig = Rig(model, axial_stiffness=5e5, damping=2e-3)
    qdot = np.zeros(M_CABLES)
    qdot[0] = -30.0
    rig.kick(np.zeros(6), qdot=qdot)
    slack_samples, retensioned = 0, False
    for _ in range(4000):
        rig.step()
        assert np.all(np.isfinite(rig.s))
        if rig["cable_stretch"][0] < 0:
            assert rig["tensions"][0] == 0.0 and rig["drum_tensions"][0] == 0.0
            assert rig["slack_cables"][0] >= 1
            slack_samples += 1
        elif slack_samples:
            retensioned = retensioned or rig["tensions"][0] > 0
    assert slack_samples > 10
    assert retensioned and rig["tensions"][0] > 0 and rig["slack_cables"][0] == 0


# --- stability of the step ------------------------------------------------------------------------

@pytest.mark.parametrize("axial_stiffness", [1e5, 1e6, 1e7, 1e8, 1e9])
def test_step_is_stable_from_soft_to_stiff_cables(model, axial_stiffness):
    """At the 0.5 ms step, damping 2e-3 s, after a kick of platform and winches: over 2 s the
    state stays finite, every cable taut and within 25 % of its rest tension (the kick's own
    swing, measured 0.14 % at 1e5 N to 17 % at 1e9 N), and the platform's velocity below the
    kick's. An explicit step diverges at the stiff end: at 1e9 N the axial modes reach
    w ~ 3000 rad/s (w h ~ 1.5) and their damping rate beta w^2 ~ 2e4 /s (h beta w^2 ~ 9 > 2)."""
    rig = Rig(model, axial_stiffness=axial_stiffness, damping=2e-3)
    kick = 0.2 * KICK
    rig.kick(kick, qdot=np.linspace(-0.002, 0.002, M_CABLES))
    swing = 0.0
    for _ in range(4000):
        rig.step()
        swing = max(swing, np.abs(rig["tensions"] / rig.t0 - 1.0).max())
    assert np.all(np.isfinite(rig.s))
    assert swing < 0.25
    assert np.abs(rig.x[7:13]).max() < np.abs(kick).max()


# --- the plant system ----------------------------------------------------------------------------

@pytest.mark.parametrize("homing", ["under_load", "unstretched"])
def test_elastic_plant_starts_in_static_equilibrium(model, homing):
    """CdprPlant with elastic cables at an off-centre pose, held by R t0 (its own initial
    tensions): the platform and the winches stay at rest (|v| < 1e-6 over 0.1 s), each cable
    stretched by s0 = (l + d) t0 / (EA + t0) whichever the homing (`homing`). Homed under load,
    the encoders read the rigid angles of the pose, so the forward kinematics of l0 - r q (the
    controllers' lengths) is the pose to 1e-9 m; zeroed at the unstretched lengths, they read
    the rigid q plus the stretch over r."""
    EA = 5e5
    elastic = cables.ElasticCables([EA], [2e-3], [DRUM_SIDE])
    plant = CdprPlant(model, initial_pose=OFF_CENTRE, cables=elastic, encoder_homing=homing)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    t0 = plant.GetOutputPort("tensions").Eval(context).copy()
    np.testing.assert_allclose(t0, rest_tensions(model, OFF_CENTRE), rtol=1e-9)
    plant.GetInputPort("motor_torque").FixValue(context, model.winch_ratios * t0)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
    q = plant.GetOutputPort("motor_angles").Eval(context)
    chords = np.linalg.norm(model.exit_points - (
        OFF_CENTRE[0:3] + model.attachment_points @ kinematics.rotation(OFF_CENTRE[3:6]).T), axis=1)
    s0 = (chords + DRUM_SIDE) * t0 / (EA + t0)
    np.testing.assert_allclose(plant.GetOutputPort("cable_stretch").Eval(context), s0, rtol=1e-9)
    rigid_q = kinematics.motor_angles(model, kinematics.cable_lengths(model, OFF_CENTRE))
    if homing == "under_load":
        np.testing.assert_allclose(q, rigid_q, rtol=0, atol=1e-12)
        fk = kinematics.forward_kinematics(model, model.reference_lengths - model.winch_ratios * q, HOME)
        assert np.abs(fk.pose - OFF_CENTRE).max() < 1e-9
    else:
        np.testing.assert_allclose(q - rigid_q, s0 / model.winch_ratios, rtol=1e-9)
    worst = 0.0
    for t in np.arange(1, 201) * STEP:
        simulator.AdvanceTo(t)
        worst = max(worst, np.abs(plant.GetOutputPort("twist").Eval(context)).max(),
                    np.abs(plant.GetOutputPort("motor_speeds").Eval(context)).max())
    assert worst < 1e-6
    np.testing.assert_allclose(plant.GetOutputPort("pose").Eval(context), OFF_CENTRE, rtol=0, atol=1e-9)


def test_the_homing_moves_the_encoder_readings_by_a_constant_only(model):
    """The same elastic plant homed under load and at the unstretched lengths, driven by the
    same torques (R t0 plus a 2 N m step on every winch) for 0.2 s: the platform moves the same
    to 1e-12 m and the readings differ by the constant -s0 / r of the start (`homing`: only
    L0 of L = L0 - r q changes, the dynamics see L and q_dot)."""
    elastic = cables.ElasticCables([5e5], [1e-2], [DRUM_SIDE])
    runs = {}
    for homing in ("under_load", "unstretched"):
        plant = CdprPlant(model, initial_pose=OFF_CENTRE, cables=elastic, encoder_homing=homing)
        simulator = Simulator(plant)
        context = simulator.get_mutable_context()
        t0 = plant.GetOutputPort("tensions").Eval(context).copy()
        s0 = plant.GetOutputPort("cable_stretch").Eval(context).copy()
        plant.GetInputPort("motor_torque").FixValue(context, model.winch_ratios * t0 + 2.0)
        plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
        simulator.AdvanceTo(0.2)
        runs[homing] = (plant.GetOutputPort("pose").Eval(context).copy(),
                        plant.GetOutputPort("motor_angles").Eval(context).copy(), s0)
    (pose_h, q_h, s0), (pose_u, q_u, _) = runs["under_load"], runs["unstretched"]
    assert np.abs(pose_u - OFF_CENTRE).max() > 1e-3          # it moved
    assert np.abs(pose_h - pose_u).max() < 1e-12
    np.testing.assert_allclose(q_h - q_u, -s0 / model.winch_ratios, rtol=1e-9, atol=1e-12)


def test_rigid_plant_capstan_ratio_while_hauling_in_and_paying_out(model):
    """Rigid cables with drawing-point friction, the platform moving at 0.2 m/s straight up
    (every winch hauls in, r q_dot >> v0) or down: after a step, t_drum / t = exp(+-mu beta) to
    1e-6 with beta of the unit vectors at the step's start (written out here); the platform
    gets t, the winch works against t_drum."""
    mu = 0.25
    plant = CdprPlant(model, initial_pose=HOME, drawing_point_friction=cables.DrawingPointFriction(coefficient=mu))
    context = plant.CreateDefaultContext()
    t0 = rest_tensions(model, HOME)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
    for sign in (1.0, -1.0):
        plant.set_platform_state(context, HOME, np.r_[0.0, 0.0, sign * 0.2, 0.0, 0.0, 0.0])
        plant.GetInputPort("motor_torque").FixValue(context, model.winch_ratios * t0 * np.exp(sign * mu * 1.9))
        u = model.attachment_points + HOME[0:3] - model.exit_points
        u /= np.linalg.norm(u, axis=1)[:, None]
        beta = np.pi - np.arccos(-u[:, 2])
        context.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(context))
        t, drum = (plant.GetOutputPort(name).Eval(context) for name in ("tensions", "drum_tensions"))
        assert np.all(t > 0)
        np.testing.assert_allclose(drum / t, np.exp(sign * mu * beta), rtol=1e-6)


def test_cable_mass_is_lumped_at_the_ends(model):
    """linear_mass 0.064 kg/m (CoGiRo's 4 mm steel): half of each chord's mass a point mass at
    B_i on the platform, the rest (and the drum side) added to the motor inertia as
    rho (l/2 + d) r^2. The plant's initial tensions are the tension distribution of the platform
    plus the point masses (summed here with numpy), and held by them it stays at rest."""
    rho = 0.064
    elastic = cables.ElasticCables([5e5], [1e-2], [DRUM_SIDE], [rho])
    plant = CdprPlant(model, initial_pose=OFF_CENTRE, cables=elastic)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    t0 = plant.GetOutputPort("tensions").Eval(context).copy()
    Q = kinematics.rotation(OFF_CENTRE[3:6])
    half = 0.5 * rho * np.linalg.norm(OFF_CENTRE[0:3] + model.attachment_points @ Q.T - model.exit_points, axis=1)
    mass = model.platform_mass + half.sum()
    com = (model.platform_mass * model.platform_com + half @ model.attachment_points) / mass
    weight = np.r_[0.0, 0.0, -mass * model.gravity]
    wrench = -np.r_[weight, np.cross(Q @ com, weight)]          # the cables carry the weight
    J = reference_jacobian(model, OFF_CENTRE[0:3], Q)
    np.testing.assert_allclose(-J.T @ t0, wrench, rtol=0, atol=1e-8)
    assert 2.0 < half.sum() < 3.0                                # kg: 2.4 kg, ~3 % of the platform
    plant.GetInputPort("motor_torque").FixValue(context, model.winch_ratios * t0)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M_CABLES))
    simulator.AdvanceTo(0.1)
    assert np.abs(plant.GetOutputPort("twist").Eval(context)).max() < 1e-6
    lumps, inertia = cables.lumped_cable_mass(model, OFF_CENTRE, elastic)
    np.testing.assert_allclose(inertia, (half + rho * DRUM_SIDE) * model.winch_ratios ** 2, rtol=1e-12)
    assert lumps[0] == pytest.approx(half.sum(), rel=1e-12)


def test_each_cable_model_guards_its_plant_step_and_only_the_rigid_plant_has_a_continuous_model(model):
    cables.RigidCables().check_time_step(0.0)
    with pytest.raises(ValueError, match=r"time_step: -1.0 given; 0 \(continuous\) or a positive step"):
        CdprPlant(model, time_step=-1.0)
    with pytest.raises(ValueError, match="time_step: 0.0 given with cables: !ElasticCables; a positive step"):
        CdprPlant(model, time_step=0.0, cables=cables.ElasticCables())
    plant = CdprPlant(model, cables=cables.ElasticCables())
    with pytest.raises(ValueError, match="the rigid continuous model's; the plant with cables: !ElasticCables"):
        plant.platform_acceleration(plant.CreateDefaultContext())
