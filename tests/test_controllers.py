"""The three controller blocks (systems.controller, feedforward, adaptive), one discrete update at a time.

Every test pins all input ports of a fresh context with ``FixValue``, runs the periodic discrete
update (``EvalUniquePeriodicDiscreteUpdate``), writes it back into the context and reads the
state output ports. The expected numbers are computed here, independently of the controller
code, from the paper's equations with the package's sign conventions:

    l = l0 - r q,  R q_dot = -J x_dot,  e_x = -J^+ R e_q,  e_q = q_d - q,  W = -J^T,
    f_PD = W R^-1 (K_p e_q + K_d e_q_dot)                                  (eq. 12)
    feedforward:  f_ff = M(x) x_ddot_d + C(x, x_dot) x_dot_d - f_g(x),
                  tau_ff = F_v q_dot_d + F_s tanh(mu q_dot_d)              (eq. 11-13)
    adaptive:     lambda = lambda0 / (1 + ||e_q||), q_dot_r = q_dot_d + lambda e_q,
                  x_dot_r = x_dot_d + lambda e_x, x_ddot_r = x_ddot_d + lambda e_x_dot,
                  s_q = e_q_dot + lambda e_q, s_x = -J^+ s_q ("as_printed") or -J^+ R s_q
                  ("unit_consistent"); tau_ff = Y_q(q_dot_r) theta_q,
                  f_ff = Y_x(x_dot, x_ddot_r, x_dot_r) theta_x, phi = [Y_q^T s_q; Y_x^T s_x],
                  theta+ = projected_step(theta, phi, Gamma, a, b, delta, period)  (eq. 14-32)
"""

import dataclasses

import numpy as np
import pytest

from cdpr_drake import dynamics, kinematics
from cdpr_drake.projection import projected_step
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.controller import CONTROL_PERIOD, CdprController, JointPD, PdGains
from cdpr_drake.systems.feedforward import DualSpaceFeedforward, NominalDynamics
from controller_inputs import adaptation, contract_inputs, fix_inputs
from reference_math import skew

OUTPUTS = ("wrench_command", "joint_feedforward", "pose_estimate", "fk_failures")

#: A pose off the reference (0, 0, 1, 0, 0, 0), tilted on all three axes.
POSE = np.array([0.5, -0.3, 1.5, 0.05, -0.02, 0.1])
#: Per-motor gains, all different, so a swapped or broadcast index shows.
KP = 30.0 + np.arange(8.0)
KD = 1.0 + 0.1 * np.arange(8.0)
#: Nominal friction, all different per motor.
VISCOUS = 0.01 + 0.002 * np.arange(8.0)
DRY = 1.0 + 0.1 * np.arange(8.0)


# --- independent reference computations ------------------------------------------------------

def rot(o):
    """Rx(phi) Ry(theta) Rz(psi), written out here from the elementary rotations."""
    c, s = np.cos(o), np.sin(o)
    rx = np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
    ry = np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
    rz = np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
    return rx @ ry @ rz


def jac(model, pose):
    """J (m x 6), row i = [u_i, (Q b_i) x u_i], u_i the unit vector from A_i to B_i (eq. 3)."""
    qb = model.attachment_points @ rot(pose[3:6]).T
    vec = pose[0:3] + qb - model.exit_points
    u = vec / np.linalg.norm(vec, axis=1)[:, None]
    return np.hstack((u, np.cross(qb, u)))


def angles(model, pose):
    """q = (l0 - l(pose)) / r (eq. 1-2 with the winding sign)."""
    vec = pose[0:3] + model.attachment_points @ rot(pose[3:6]).T - model.exit_points
    return (model.reference_lengths - np.linalg.norm(vec, axis=1)) / model.winch_ratios


def nominal_base_frame(model, mass, pose):
    """(m, d = Q c, H at P in the base frame) of the nominal platform at ``pose``."""
    Q = rot(pose[3:6])
    c = model.platform_com
    inertia_p = model.platform_inertia - mass * skew(c) @ skew(c)
    return mass, Q @ c, Q @ inertia_p @ Q.T


def mass_matrix(mass, d, H):
    """M(x) of eq. 7 written out: [[m I, -m [d]x], [m [d]x, H]]."""
    return np.block([[mass * np.eye(3), -mass * skew(d)], [mass * skew(d), H]])


def gravity_wrench(mass, d, g):
    """f_g: the weight -m g z at G, as a wrench at P: [0 0 -m g; d x (0 0 -m g)]."""
    f = np.array([0.0, 0.0, -mass * g])
    return np.concatenate((f, np.cross(d, f)))


def pd_wrench(model, pose, e_q, edot_q, kp=KP, kd=KD):
    """f_PD = W R^-1 (K_p e_q + K_d e_q_dot) with W = -J^T (eq. 12)."""
    return -jac(model, pose).T @ ((kp * e_q + kd * edot_q) / model.winch_ratios)


# --- pinning and stepping --------------------------------------------------------------------

def pinned(system, **values):
    """A default context with every input port fixed (zeros unless given)."""
    context = system.CreateDefaultContext()
    fix_inputs(system, context, values)
    return context


def step(system, context):
    """One periodic discrete update applied to ``context``; returns the outputs after it."""
    updated = system.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(updated)
    return outputs(system, context)


def outputs(system, context):
    names = [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    return {n: np.array(system.GetOutputPort(n).Eval(context)) for n in names}


@pytest.fixture(scope="module")
def nominal(model):
    return NominalDynamics.of(model, viscous=VISCOUS, dry=DRY, mu=1000.0, mass=85.0)


@pytest.fixture(scope="module")
def gains():
    return PdGains(kp=tuple(KP), kd=tuple(KD))


def make(kind, model, nominal, gains, **kwargs):
    if kind == "pd":
        return JointPD(model, gains=gains, **kwargs)
    if kind == "feedforward":
        return DualSpaceFeedforward(model, nominal, gains=gains, **kwargs)
    return DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(), **kwargs)


KINDS = ("pd", "feedforward", "adaptive")


def moving_inputs(model, rng):
    """Encoders at POSE with speeds, references a known error away, desired motion nonzero."""
    q = angles(model, POSE)
    e_q = rng.uniform(-0.05, 0.05, 8)
    qdot = rng.uniform(-0.5, 0.5, 8)
    edot_q = rng.uniform(-0.2, 0.2, 8)
    return dict(motor_angles=q, motor_speeds=qdot, pose_desired=POSE + [0.001, 0, -0.002, 0, 0.001, 0],
                twist_desired=rng.uniform(-0.1, 0.1, 6), accel_desired=rng.uniform(-0.5, 0.5, 6),
                q_desired=q + e_q, qdot_desired=qdot + edot_q)


# --- port contract ---------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_ports_and_no_direct_feedthrough(kind, model, nominal, gains):
    system = make(kind, model, nominal, gains)
    assert isinstance(system, CdprController)
    inputs = [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
              for i in range(system.num_input_ports())]
    assert inputs == list(contract_inputs(8))
    names = [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    assert names[:4] == list(OUTPUTS)
    assert (names[4:] == ["parameter_estimates"]) if kind == "adaptive" else names[4:] == []
    sizes = {"wrench_command": 6, "joint_feedforward": 8, "pose_estimate": 6, "fk_failures": 1,
             "parameter_estimates": 26}
    for n in names:
        assert system.GetOutputPort(n).size() == sizes[n]
    for i in range(system.num_input_ports()):
        for j in range(system.num_output_ports()):
            assert not system.HasDirectFeedthrough(i, j), (inputs[i], names[j])
    assert not system.HasAnyDirectFeedthrough()
    attribute = system.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == CONTROL_PERIOD and attribute.offset_sec() == 0.0


@pytest.mark.parametrize("kind", KINDS)
def test_outputs_are_state_held_until_the_next_update(kind, model, nominal, gains, rng):
    system = make(kind, model, nominal, gains)
    context = pinned(system, **moving_inputs(model, rng))
    before = outputs(system, context)
    # Before any update: the initial state (the platform held at rest: wrench -f_g of the CAD
    # platform at the initial pose, no feedforward torque, the initial pose estimate).
    theta0 = dynamics.platform_parameters(model.platform_mass, model.platform_com,
                                          model.platform_inertia, kinematics.rotation(model.reference_pose[3:6]))
    np.testing.assert_allclose(before["wrench_command"], -dynamics.gravity_wrench(theta0), rtol=1e-12)
    assert before["wrench_command"][2] == pytest.approx(model.platform_mass * 9.81)
    np.testing.assert_array_equal(before["joint_feedforward"], np.zeros(8))
    np.testing.assert_array_equal(before["pose_estimate"], model.reference_pose)
    np.testing.assert_array_equal(before["fk_failures"], [0.0])
    after = step(system, context)
    assert np.linalg.norm(after["wrench_command"]) > 1.0
    # Changing an input does not change the held outputs until the next update.
    fix_inputs(system, context, {})
    again = outputs(system, context)
    for n in after:
        np.testing.assert_array_equal(again[n], after[n])


# --- JointPD ---------------------------------------------------------------------------------

@pytest.mark.parametrize("pose", [None, POSE], ids=["reference_pose", "tilted_pose"])
def test_joint_pd_update(pose, model, gains, rng):
    pose = model.reference_pose if pose is None else pose
    q = angles(model, pose)
    if pose is model.reference_pose:
        np.testing.assert_allclose(q, 0.0, atol=1e-12)
    e_q = np.array([0.02, -0.01, 0.03, 0.0, -0.04, 0.01, 0.005, -0.02])
    edot_q = np.array([0.1, 0.0, -0.2, 0.05, 0.0, -0.1, 0.3, 0.02])
    qdot = rng.uniform(-0.3, 0.3, 8)
    system = JointPD(model, gains=gains)
    context = pinned(system, motor_angles=q, motor_speeds=qdot, pose_desired=pose,
                     q_desired=q + e_q, qdot_desired=qdot + edot_q,
                     twist_desired=np.ones(6), accel_desired=np.ones(6))
    out = step(system, context)
    np.testing.assert_allclose(out["pose_estimate"], pose, rtol=0, atol=1e-10)
    expected = pd_wrench(model, pose, e_q, edot_q)
    assert np.linalg.norm(expected) > 50.0  # a real test: hundreds of newtons
    np.testing.assert_allclose(out["wrench_command"], expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(out["joint_feedforward"], np.zeros(8))
    np.testing.assert_array_equal(out["fk_failures"], [0.0])


def test_joint_pd_scalar_gains_broadcast(model):
    e_q = np.full(8, 0.01)
    system = JointPD(model, gains=PdGains(kp=30.0, kd=1.0))
    context = pinned(system, q_desired=e_q, pose_desired=model.reference_pose)
    out = step(system, context)
    expected = pd_wrench(model, model.reference_pose, e_q, np.zeros(8), kp=30.0, kd=1.0)
    np.testing.assert_allclose(out["wrench_command"], expected, rtol=1e-9, atol=1e-9)
    # Winding all cables in by 0.01 rad each pulls the platform up (positive f_z).
    assert expected[2] > 0


# --- DualSpaceFeedforward --------------------------------------------------------------------

def test_feedforward_at_rest(model, nominal, gains):
    q = angles(model, POSE)
    e_q = np.array([0.01, -0.02, 0.0, 0.03, 0.01, -0.01, 0.02, 0.0])
    accel_d = np.array([0.3, -0.2, 0.5, 0.1, -0.05, 0.2])
    twist_d = np.array([0.2, 0.1, -0.1, 0.05, 0.02, -0.03])  # x_dot = 0: C x_dot_d vanishes
    qdot_d = np.array([0.5, -0.5, 0.0, 1e-4, -1e-3, 0.2, -0.02, 0.003])
    system = DualSpaceFeedforward(model, nominal, gains=gains)
    context = pinned(system, motor_angles=q, motor_speeds=np.zeros(8), pose_desired=POSE,
                     twist_desired=twist_d, accel_desired=accel_d, q_desired=q + e_q,
                     qdot_desired=qdot_d)
    out = step(system, context)
    np.testing.assert_allclose(out["pose_estimate"], POSE, rtol=0, atol=1e-10)
    mass, d, H = nominal_base_frame(model, 85.0, POSE)
    f_ff = mass_matrix(mass, d, H) @ accel_d - gravity_wrench(mass, d, 9.81)
    expected = pd_wrench(model, POSE, e_q, qdot_d) + f_ff
    assert abs(expected[2]) > 800.0  # the weight of 85 kg dominates
    np.testing.assert_allclose(out["wrench_command"], expected, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(out["joint_feedforward"],
                               VISCOUS * qdot_d + DRY * np.tanh(1000.0 * qdot_d), rtol=1e-12, atol=1e-14)


def test_feedforward_moving(model, nominal, gains, rng):
    """With encoder speeds, x_dot = -J^+ R q_dot enters C(x, x_dot) x_dot_d (eq. 8, 12)."""
    inputs = moving_inputs(model, rng)
    system = DualSpaceFeedforward(model, nominal, gains=gains)
    out = step(system, pinned(system, **inputs))
    J = jac(model, POSE)
    twist = -np.linalg.pinv(J) @ (model.winch_ratios * inputs["motor_speeds"])
    np.testing.assert_allclose(J @ twist, -model.winch_ratios * inputs["motor_speeds"], atol=0.02)
    mass, d, H = nominal_base_frame(model, 85.0, POSE)
    theta = np.concatenate(([mass], mass * d, dynamics.h_from_inertia(H)))
    f_ff = (mass_matrix(mass, d, H) @ inputs["accel_desired"]
            + dynamics.coriolis_wrench(theta, twist, inputs["twist_desired"])
            - gravity_wrench(mass, d, 9.81))
    e_q = inputs["q_desired"] - inputs["motor_angles"]
    edot_q = inputs["qdot_desired"] - inputs["motor_speeds"]
    np.testing.assert_allclose(out["wrench_command"], pd_wrench(model, POSE, e_q, edot_q) + f_ff,
                               rtol=1e-9, atol=1e-8)
    qdot_d = inputs["qdot_desired"]
    np.testing.assert_allclose(out["joint_feedforward"],
                               VISCOUS * qdot_d + DRY * np.tanh(1000.0 * qdot_d), rtol=1e-12)


# --- DualSpaceAdaptive -----------------------------------------------------------------------

def table_ii_vectors(m=8):
    """(Gamma, a, b, delta) of Table II, in the order [f_s (m), f_v (m), theta_x (10)]."""
    gamma = np.concatenate((np.full(m, 0.5), np.full(m, 1e-4), [120, 10, 10, 10], np.full(6, 1e3)))
    lower = np.concatenate((np.zeros(2 * m), [0, -250, -250, -250], np.full(6, -150.0)))
    upper = np.concatenate((np.full(m, 5.0), np.full(m, 0.03), [600, 250, 250, 50], np.full(6, 150.0)))
    delta = np.concatenate((np.full(2 * m, 0.001), np.full(10, 0.1)))
    return gamma, lower, upper, delta


def adaptive_reference(model, inputs, theta, s_x_form, lambda0=10.0, mu=1000.0, g=9.81):
    """(f_ff, tau_ff, theta after one update) of eq. 18, 30 and the projected law, computed here."""
    r = model.winch_ratios
    q, qdot = inputs["motor_angles"], inputs["motor_speeds"]
    e_q = inputs["q_desired"] - q
    edot_q = inputs["qdot_desired"] - qdot
    lam = lambda0 / (1.0 + np.linalg.norm(e_q))
    J_pinv = np.linalg.pinv(jac(model, POSE))
    twist = -J_pinv @ (r * qdot)
    e_x, edot_x = -J_pinv @ (r * e_q), -J_pinv @ (r * edot_q)
    twist_r = inputs["twist_desired"] + lam * e_x
    accel_r = inputs["accel_desired"] + lam * edot_x
    qdot_r = inputs["qdot_desired"] + lam * e_q
    s_q = edot_q + lam * e_q
    s_x = -J_pinv @ s_q if s_x_form == "as_printed" else -J_pinv @ (r * s_q)
    Y_q = np.hstack((np.diag(np.tanh(mu * qdot_r)), np.diag(qdot_r)))   # eq. 16
    Y_x = dynamics.platform_regressor(twist, accel_r, twist_r, g)        # eq. 21-29
    tau_ff = Y_q @ theta[:16]
    f_ff = Y_x @ theta[16:]
    phi = np.concatenate((Y_q.T @ s_q, Y_x.T @ s_x))
    gamma, lower, upper, delta = table_ii_vectors()
    theta_next = projected_step(theta, phi, gamma, lower, upper, delta, CONTROL_PERIOD)
    return f_ff, tau_ff, theta_next, dict(e_q=e_q, edot_q=edot_q, twist=twist, accel_r=accel_r,
                                          twist_r=twist_r, phi=phi)


def initial_estimates(model, mass=85.0):
    """[F_s; F_v; theta_x] of the nominal model at the reference pose (base frame)."""
    m_, d, H = nominal_base_frame(model, mass, model.reference_pose)
    return np.concatenate((DRY, VISCOUS, [m_], m_ * d, dynamics.h_from_inertia(H)))


def test_adaptive_initial_estimates(model, nominal, gains):
    system = DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation())
    theta0 = outputs(system, system.CreateDefaultContext())["parameter_estimates"]
    np.testing.assert_allclose(theta0, initial_estimates(model), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("s_x_form", ["as_printed", "unit_consistent"])
def test_adaptive_update(s_x_form, model, nominal, gains, rng):
    inputs = moving_inputs(model, rng)
    system = DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(s_x_form=s_x_form))
    context = pinned(system, **inputs)
    theta0 = initial_estimates(model)
    out = step(system, context)
    f_ff, tau_ff, theta1, ref = adaptive_reference(model, inputs, theta0, s_x_form)
    np.testing.assert_allclose(out["pose_estimate"], POSE, rtol=0, atol=1e-10)
    np.testing.assert_allclose(out["joint_feedforward"], tau_ff, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(out["wrench_command"],
                               pd_wrench(model, POSE, ref["e_q"], ref["edot_q"]) + f_ff,
                               rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(out["parameter_estimates"], theta1, rtol=1e-10, atol=1e-12)
    # The update moved every group: a nonzero, non-trivial test.
    moved = np.abs(theta1 - theta0)
    assert moved[:8].min() > 0 and moved[16] > 1e-4

    # Second update from the updated estimates (f_ff uses the estimates before the update).
    out2 = step(system, context)
    f_ff2, tau_ff2, theta2, _ = adaptive_reference(model, inputs, theta1, s_x_form)
    np.testing.assert_allclose(out2["joint_feedforward"], tau_ff2, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(out2["parameter_estimates"], theta2, rtol=1e-10, atol=1e-12)


def test_adaptive_s_x_forms_differ_by_the_winch_ratio(model, nominal, gains, rng):
    """Only the theta_x update differs between the two forms, by the factor 1/r ~ 44."""
    inputs = moving_inputs(model, rng)
    steps = {}
    for form in ("as_printed", "unit_consistent"):
        system = DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(s_x_form=form))
        steps[form] = step(system, pinned(system, **inputs))
    theta0 = initial_estimates(model)
    d_printed = steps["as_printed"]["parameter_estimates"] - theta0
    d_unit = steps["unit_consistent"]["parameter_estimates"] - theta0
    np.testing.assert_array_equal(d_printed[:16], d_unit[:16])
    # Inside the bounds (mass 85 of [0, 600]) the rate is the plain gradient: ratio exactly r.
    np.testing.assert_allclose(d_unit[16], d_printed[16] * model.winch_ratios[0], rtol=1e-9)
    for n in ("wrench_command", "joint_feedforward"):
        np.testing.assert_array_equal(steps["as_printed"][n], steps["unit_consistent"][n])


def test_adaptive_at_bound_uses_projection(model, gains, rng):
    """Viscous estimates at the upper bound b_v = 0.03 (the scenario's nominal): an inward push
    is the plain gradient, an outward push beyond b is scaled by 1 + (b - theta)/delta."""
    nominal = NominalDynamics.of(model, viscous=0.03, dry=DRY, mass=85.0)
    inputs = moving_inputs(model, rng)
    # A large viscous gain, so the outward step crosses into the boundary layer.
    law = adaptation(gamma_viscous=20.0, s_x_form="as_printed")
    system = DualSpaceAdaptive(model, nominal, gains=gains, adaptation=law)
    context = pinned(system, **inputs)
    gamma, lower, upper, delta = table_ii_vectors()
    gamma[8:16] = 20.0
    theta = np.concatenate((DRY, np.full(8, 0.03), initial_estimates(model)[16:]))
    for k in range(3):
        out = step(system, context)
        _, _, _, ref = adaptive_reference(model, inputs, theta, "as_printed")
        expected = projected_step(theta, ref["phi"], gamma, lower, upper, delta, CONTROL_PERIOD)
        np.testing.assert_allclose(out["parameter_estimates"], expected, rtol=1e-10, atol=1e-13)
        phi_v, th_v = ref["phi"][8:16], theta[8:16]
        outward = phi_v > 0
        assert outward.any() and (~outward).any()
        plain = th_v + CONTROL_PERIOD * 20.0 * phi_v
        np.testing.assert_allclose(expected[8:16][~outward], np.maximum(plain, -0.001)[~outward], rtol=1e-12)
        beyond = outward & (th_v > 0.03)
        if k > 0:  # from inside the layer the outward step is smaller than the plain gradient's
            assert beyond.any()
            assert np.all(expected[8:16][beyond] < plain[beyond])
            factor = 1.0 + (0.03 - th_v[beyond]) / 0.001
            np.testing.assert_allclose(expected[8:16][beyond],
                                       np.minimum(th_v[beyond] + CONTROL_PERIOD * 20.0 * factor
                                                  * phi_v[beyond], 0.031), rtol=1e-12)
        assert np.all(expected[8:16] <= 0.03 + 0.001)
        theta = expected


# --- state only in the context ---------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_two_contexts_evolve_independently(kind, model, nominal, gains, rng):
    a_inputs = moving_inputs(model, rng)
    b_inputs = moving_inputs(model, rng)
    b_inputs["motor_angles"] = angles(model, model.reference_pose + [0.2, 0.1, 0.3, 0, 0, 0.05])
    system = make(kind, model, nominal, gains)
    ctx_a, ctx_b = pinned(system, **a_inputs), pinned(system, **b_inputs)
    interleaved = []
    for _ in range(4):
        interleaved.append(step(system, ctx_a))
        step(system, ctx_b)
        step(system, ctx_b)
    # A fresh system and context, stepping only A, gives bit-identical results.
    alone_system = make(kind, model, nominal, gains)
    ctx_alone = pinned(alone_system, **a_inputs)
    for k in range(4):
        alone = step(alone_system, ctx_alone)
        for n in alone:
            np.testing.assert_array_equal(interleaved[k][n], alone[n])
    # A context cloned mid-way continues exactly like the original.
    clone = ctx_a.Clone()
    o1, o2 = step(system, ctx_a), step(system, clone)
    for n in o1:
        np.testing.assert_array_equal(o1[n], o2[n])


def test_pose_estimate_is_warm_started_forward_kinematics(model, gains):
    system = JointPD(model, gains=gains)
    q = angles(model, POSE)
    lengths = model.reference_lengths - model.winch_ratios * q
    # From the state's previous estimate (the initial pose): converges to POSE.
    context = pinned(system, motor_angles=q)
    out = step(system, context)
    expected = kinematics.forward_kinematics(model, lengths, model.reference_pose)
    assert expected.converged
    np.testing.assert_array_equal(out["pose_estimate"], expected.pose)
    np.testing.assert_allclose(out["pose_estimate"], POSE, atol=1e-10)
    # Following the encoders along a path, every sample's estimate is the FK of its encoders,
    # warm-started from the linear extrapolation of the last two estimates.
    before = model.reference_pose
    for s in np.linspace(0.0, 1.0, 6):
        pose = POSE + s * np.array([0.01, 0.02, -0.01, 0.01, 0.0, -0.01])
        system.GetInputPort("motor_angles").FixValue(context, angles(model, pose))
        previous = outputs(system, context)["pose_estimate"]
        out = step(system, context)
        ref = kinematics.forward_kinematics(model, model.reference_lengths - model.winch_ratios
                                            * angles(model, pose), 2.0 * previous - before)
        before = previous
        np.testing.assert_array_equal(out["pose_estimate"], ref.pose)
        np.testing.assert_allclose(out["pose_estimate"], pose, atol=1e-10)
    # The same encoders with the last two estimates upside down (phi = pi): the warm start
    # decides, Gauss-Newton does not find the pose from there, the failure is counted and the
    # last good estimate is held.
    flipped = pinned(system, motor_angles=q)
    upside_down = np.array([0.0, 0.0, 1.0, np.pi, 0.0, 0.0])
    system.set_pose_estimate(flipped, upside_down)
    assert np.array_equal(outputs(system, flipped)["pose_estimate"], upside_down)
    out = step(system, flipped)
    assert not kinematics.forward_kinematics(model, lengths, upside_down).converged
    np.testing.assert_array_equal(out["fk_failures"], [1.0])
    np.testing.assert_array_equal(out["pose_estimate"], upside_down)


@pytest.mark.parametrize("kind", KINDS)
def test_fk_failures_count_unreachable_encoders(kind, model, nominal, gains):
    system = make(kind, model, nominal, gains)
    q = np.zeros(8)
    q[0] = 100.0  # 2.25 m of cable 1 wound in, the others unchanged: no pose has these lengths
    context = pinned(system, motor_angles=q, pose_desired=model.reference_pose)
    for k in range(1, 4):
        out = step(system, context)
        np.testing.assert_array_equal(out["fk_failures"], [float(k)])
        for n, v in out.items():
            assert np.all(np.isfinite(v)), n
    # Reachable encoders again: the count stays, the estimate recovers.
    system.GetInputPort("motor_angles").FixValue(context, np.zeros(8))
    system.set_pose_estimate(context, model.reference_pose)
    out = step(system, context)
    np.testing.assert_array_equal(out["fk_failures"], [3.0])
    np.testing.assert_allclose(out["pose_estimate"], model.reference_pose, atol=1e-10)


# --- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("field, gains_kwargs", [
    ("gains.kp", dict(kp=-1.0)), ("gains.kd", dict(kd=-0.5)),
    ("gains.kp", dict(kp=(30.0,) * 7)), ("gains.kd", dict(kd=float("nan")))])
def test_bad_gains_raise(kind, field, gains_kwargs, model, nominal):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make(kind, model, nominal, PdGains(**{"kp": 30.0, "kd": 1.0, **gains_kwargs}))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("period", [0.0, -5e-4, float("nan"), float("inf")])
def test_bad_period_raises(kind, period, model, nominal, gains):
    with pytest.raises(ValueError, match="period"):
        make(kind, model, nominal, gains, period=period)


def test_bad_s_x_form_raises(model, nominal, gains):
    with pytest.raises(ValueError, match="s_x_form"):
        DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(s_x_form="J^+ s_q"))


@pytest.mark.parametrize("change", [
    dict(nominal_mass=700.0),                       # m above b_x = 600
    dict(nominal_dry=6.0),                          # F_s above b_q = 5
    dict(upper_x=(50.0, 250, 250, 50) + (150.0,) * 6),   # b_m = 50 below the nominal 85 kg
    dict(viscous_bounds=(0.0, 0.01)),               # F_v 0.01..0.024 partly above 0.01
])
def test_bounds_not_containing_the_initial_estimates_raise(change, model, gains):
    nominal = NominalDynamics.of(model, viscous=VISCOUS, dry=change.get("nominal_dry", DRY),
                                 mass=change.get("nominal_mass", 85.0))
    law = adaptation(**{k: v for k, v in change.items() if not k.startswith("nominal")})
    with pytest.raises(ValueError, match="bounds"):
        DualSpaceAdaptive(model, nominal, gains=gains, adaptation=law)


@pytest.mark.parametrize("field, value", [
    ("gamma_x", (120.0,) * 9), ("lower_x", (0.0,) * 11), ("upper_x", ())])
def test_bad_adaptive_vector_shapes_raise(field, value, model, nominal, gains):
    with pytest.raises(ValueError, match=field):
        DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(**{field: value}))


@pytest.mark.parametrize("change, named", [
    (dict(gamma_dry=-0.5), "gamma"), (dict(gamma_viscous=-1.0), "gamma"),
    (dict(gamma_x=(-1.0,) + (10.0,) * 9), "gamma"), (dict(lambda0=0.0), "lambda0"),
    (dict(lambda0=-10.0), "lambda0"), (dict(dry_bounds=(5.0, 0.0)), "lower <= upper")])
def test_bad_adaptive_gains_raise(change, named, model, nominal, gains):
    # The message names the group ("gammas", "lambda0", "lower <= upper"), not the exact field.
    with pytest.raises(ValueError, match=named):
        DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(**change))


def test_gains_dataclasses_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PdGains(30.0, 1.0).kp = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        adaptation().lambda0 = 1.0


# --- recovering from bad encoder values; refusing bad adaptive settings ----

def test_fk_recovers_when_the_encoders_are_valid_again(model, gains):
    system = JointPD(model, gains=gains)
    q = np.zeros(8)
    q[0] = 100.0
    context = pinned(system, motor_angles=q)
    for _ in range(3):
        step(system, context)
    system.GetInputPort("motor_angles").FixValue(context, np.zeros(8))
    out = step(system, context)
    np.testing.assert_array_equal(out["fk_failures"], [3.0])
    np.testing.assert_allclose(out["pose_estimate"], model.reference_pose, atol=1e-9)


@pytest.mark.parametrize("field, value", [
    ("delta_x", 0.0), ("delta_q", -1.0), ("gamma_dry", float("nan")), ("lambda0", float("nan")),
    ("gamma_x", (float("nan"),) * 10), ("dry_bounds", (0.0,))])
def test_bad_adaptive_settings_are_refused_at_construction(field, value, model, nominal, gains):
    with pytest.raises(ValueError, match=field):
        DualSpaceAdaptive(model, nominal, gains=gains, adaptation=adaptation(**{field: value}))


# --- the fused (compiled) update of the shipped controllers equals the generic path -----------

@pytest.mark.parametrize("kind", KINDS)
def test_fused_update_equals_the_generic_path(kind, model, nominal, gains, rng):
    """The shipped controller takes its law's compiled update; the same law with
    ``compiled=False`` takes the generic path (`CdprController._update` with `Sample` and the
    law's `feedforward`), and so does a subclass of the law that overrides `feedforward` only
    (here by calling the parent's). Over a sequence of changing inputs all three give the same
    outputs and state, bit for bit."""
    fused = make(kind, model, nominal, gains)
    generic = CdprController(model, fused.law, gains=gains, compiled=False)

    class Subclass(type(fused.law)):
        def feedforward(self, sample, state):
            return super().feedforward(sample, state)

    args = {"pd": (model.num_cables,), "feedforward": (model, nominal),
            "adaptive": (model, nominal, adaptation())}[kind]
    subclassed = CdprController(model, Subclass(*args), gains=gains)
    assert fused.compiled and not generic.compiled and not subclassed.compiled
    inputs = moving_inputs(model, rng)
    systems = (fused, generic, subclassed)
    contexts = [pinned(system, **inputs) for system in systems]
    for k in range(5):
        if k:  # new encoder readings and references every sample
            for name in ("motor_speeds", "q_desired", "qdot_desired"):
                inputs[name] = inputs[name] + rng.uniform(-0.01, 0.01, 8)
            for system, context in zip(systems, contexts):
                fix_inputs(system, context, inputs)
        out_f, out_g, out_s = (step(system, context) for system, context in zip(systems, contexts))
        for name in out_f:
            np.testing.assert_array_equal(out_f[name], out_g[name], err_msg=f"{name} after update {k + 1}")
            np.testing.assert_array_equal(out_f[name], out_s[name], err_msg=f"{name} after update {k + 1}")
