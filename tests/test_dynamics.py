"""Platform and winch dynamics (seed paper eq. 6-8, 10, 15-17, 21-30), checked independently.

Reference values are built here from the paper's formulas (eq. 7, 8, 22 and f_g of
Section II-B), from finite differences, and from Drake's MultibodyPlant for a free body.
"""

import numpy as np
import pytest

from cdpr_drake import dynamics as dyn
from cdpr_drake.kinematics import rotation
from cdpr_drake.model import GRAVITY
from reference_math import expm_so3, skew

H = 1e-6  # central-difference step [s]


def paper_h(h):
    """H of eq. 22 from [h_xx h_yy h_zz h_xy h_xz h_yz], written out from the paper."""
    hxx, hyy, hzz, hxy, hxz, hyz = h
    return np.array([[hxx, -hxy, -hxz], [-hxy, hyy, -hyz], [-hxz, -hyz, hzz]])


def paper_terms(theta, gravity=GRAVITY):
    """m, d, H, M (eq. 7) and f_g (Section II-B) from theta_x of eq. 23."""
    m, md, H_ = theta[0], np.asarray(theta[1:4]), paper_h(theta[4:10])
    d = md / m
    M = np.block([[m * np.eye(3), -m * skew(d)], [m * skew(d), H_]])
    u, v = d[0], d[1]
    f_g = m * gravity * np.array([0.0, 0.0, -1.0, -v, u, 0.0])
    return m, d, H_, M, f_g


def paper_c_x_dot(theta, twist):
    """C x_dot of eq. 8: [m [w][w] d ; [w] H w]."""
    m, d, H_, _, _ = paper_terms(theta)
    w = np.asarray(twist[3:6])
    return np.concatenate((m * skew(w) @ skew(w) @ d, skew(w) @ H_ @ w))


def random_state(rng):
    twist = np.r_[rng.normal(size=3), rng.normal(size=3) * 2.0]
    twist_dot = rng.normal(size=6) * 3.0
    reference = np.r_[rng.normal(size=3), rng.normal(size=3) * 2.0]
    return twist, twist_dot, reference


def random_theta(rng):
    """Any 10-vector (the regressor identity is linear in theta, physical or not), m != 0."""
    theta = rng.normal(size=10) * np.r_[50.0, 5.0, 5.0, 5.0, 20.0, 20.0, 20.0, 3.0, 3.0, 3.0]
    theta[0] = np.copysign(max(abs(theta[0]), 1.0), theta[0])
    return theta


def cogiro_theta(model, Q=np.eye(3)):
    return dyn.platform_parameters(model.platform_mass, model.platform_com, model.platform_inertia, Q)


def assert_relative(actual, expected, rtol=1e-9):
    scale = max(1.0, np.abs(expected).max())
    np.testing.assert_allclose(actual, expected, rtol=0, atol=rtol * scale)


# --- parameters (eq. 22-23) -----------------------------------------------------------------

def test_inertia_from_h_is_eq_22_and_inverts(rng):
    for _ in range(10):
        h = rng.normal(size=6)
        np.testing.assert_array_equal(dyn.inertia_from_h(h), paper_h(h))
        np.testing.assert_array_equal(dyn.h_from_inertia(dyn.inertia_from_h(h)), h)
    assert dyn.PLATFORM_PARAMETER_NAMES == ("m", "mu", "mv", "mw", "hxx", "hyy", "hzz", "hxy",
                                            "hxz", "hyz")


def test_skew(rng):
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(dyn.skew(a) @ b, np.cross(a, b), rtol=0, atol=1e-15)


def test_body_parameters_to_base_frame_and_platform_parameters(model, rng):
    m, c, inertia_g = model.platform_mass, model.platform_com, model.platform_inertia
    theta_body = dyn.body_parameters(m, c, inertia_g)
    inertia_p = inertia_g - m * skew(c) @ skew(c)  # parallel-axis theorem, about P
    assert theta_body[0] == m
    np.testing.assert_allclose(theta_body[1:4], m * c, rtol=1e-15)
    np.testing.assert_allclose(dyn.inertia_from_h(theta_body[4:10]), inertia_p, rtol=0, atol=1e-12)
    # I_P of CoGiRo: Ixx at P exceeds Ixx at G by m (c_y^2 + c_z^2) = 6.36 kg m^2.
    assert inertia_p[0, 0] - inertia_g[0, 0] == pytest.approx(m * (c[1] ** 2 + c[2] ** 2), rel=1e-12)
    for _ in range(10):
        Q = rotation(rng.uniform(-0.5, 0.5, size=3))
        theta = dyn.to_base_frame(theta_body, Q)
        assert theta[0] == m
        np.testing.assert_allclose(theta[1:4], Q @ (m * c), rtol=0, atol=1e-13)  # m d = Q m c
        np.testing.assert_allclose(dyn.inertia_from_h(theta[4:10]), Q @ inertia_p @ Q.T,
                                   rtol=0, atol=1e-12)  # H = Q I_P Q^T
        # ... which is the paper's H = Q I_G Q^T - m [d][d] with d = Q c.
        d = Q @ c
        np.testing.assert_allclose(dyn.inertia_from_h(theta[4:10]),
                                   Q @ inertia_g @ Q.T - m * skew(d) @ skew(d), rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.platform_parameters(m, c, inertia_g, Q), theta, rtol=0,
                                   atol=1e-15)
    np.testing.assert_array_equal(dyn.platform_parameters(m, c, inertia_g), theta_body)


def test_mass_matrix_is_eq_7_and_the_kinetic_energy(model, rng):
    for _ in range(10):
        Q = rotation(rng.uniform(-0.5, 0.5, size=3))
        theta = cogiro_theta(model, Q)
        M = dyn.mass_matrix(theta)
        np.testing.assert_allclose(M, paper_terms(theta)[3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0
        # 1/2 x_dot^T M x_dot = 1/2 m |v_G|^2 + 1/2 w^T (Q I_G Q^T) w, v_G = p_dot + w x d.
        twist = rng.normal(size=6)
        d = Q @ model.platform_com
        v_g = twist[0:3] + np.cross(twist[3:6], d)
        energy = 0.5 * model.platform_mass * v_g @ v_g \
            + 0.5 * twist[3:6] @ Q @ model.platform_inertia @ Q.T @ twist[3:6]
        assert 0.5 * twist @ M @ twist == pytest.approx(energy, rel=1e-12)


def test_gravity_wrench(model, rng):
    for _ in range(5):
        Q = rotation(rng.uniform(-0.5, 0.5, size=3))
        theta = cogiro_theta(model, Q)
        weight = np.array([0.0, 0.0, -model.platform_mass * GRAVITY])
        expected = np.r_[weight, np.cross(Q @ model.platform_com, weight)]  # at P: d x m g
        np.testing.assert_allclose(dyn.gravity_wrench(theta), expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.gravity_wrench(theta), paper_terms(theta)[4], rtol=0,
                                   atol=1e-12)
    assert dyn.gravity_wrench(cogiro_theta(model), gravity=1.62)[2] == pytest.approx(
        -91.058 * 1.62, rel=1e-15)


# --- eq. 6, 8 and the regressor (eq. 21-30) -------------------------------------------------

def test_coriolis_wrench_is_eq_8(rng):
    for _ in range(50):
        theta = random_theta(rng)
        twist, _, _ = random_state(rng)
        expected = paper_c_x_dot(theta, twist)
        assert_relative(dyn.coriolis_wrench(theta, twist), expected)
        assert_relative(dyn.coriolis_wrench(theta, twist, twist), expected)


def test_inverse_dynamics_is_eq_6(rng):
    """inverse_dynamics(theta, x_dot, x_ddot, x_dot) = M x_ddot + [m[w][w]d ; [w]Hw] - f_g."""
    for _ in range(200):
        theta = random_theta(rng)
        twist, twist_dot, _ = random_state(rng)
        _, _, _, M, f_g = paper_terms(theta)
        expected = M @ twist_dot + paper_c_x_dot(theta, twist) - f_g
        assert_relative(dyn.inverse_dynamics(theta, twist, twist_dot, twist), expected)
        assert_relative(dyn.inverse_dynamics(theta, twist, twist_dot), expected)
        _, _, _, _, f_moon = paper_terms(theta, gravity=1.62)
        assert_relative(dyn.inverse_dynamics(theta, twist, twist_dot, gravity=1.62),
                        M @ twist_dot + paper_c_x_dot(theta, twist) - f_moon)


def test_regressor_identity_on_random_states(rng):
    """Y(x_dot, x_ddot, x_r) theta == inverse_dynamics(theta, x_dot, x_ddot, x_r) (eq. 21, 30)."""
    for _ in range(200):
        theta = random_theta(rng)
        twist, twist_dot, reference = random_state(rng)
        assert_relative(dyn.platform_regressor(twist, twist_dot, reference) @ theta,
                        dyn.inverse_dynamics(theta, twist, twist_dot, reference))
        assert_relative(dyn.platform_regressor(twist, twist_dot) @ theta,
                        dyn.inverse_dynamics(theta, twist, twist_dot))
        assert_relative(dyn.platform_regressor(twist, twist_dot, gravity=3.0) @ theta,
                        dyn.inverse_dynamics(theta, twist, twist_dot, gravity=3.0))


def test_regressor_blocks_are_eq_24_to_29(rng):
    """With x_r = x_dot: Y = Y_x1(x_ddot) + Y_x2(x_dot) + Y_x3, with A(w) = w w^T - |w|^2 I."""
    g = GRAVITY
    for _ in range(20):
        twist, twist_dot, _ = random_state(rng)
        pdd, wd, w = twist_dot[0:3], twist_dot[3:6], twist[3:6]
        w1, w2, w3 = w
        E = np.array([[-wd[1], -wd[2], 0], [-wd[0], 0, -wd[2]], [0, -wd[0], -wd[1]]])  # eq. 25
        y1 = np.zeros((6, 10))  # eq. 24
        y1[0:3, 0], y1[0:3, 1:4] = pdd, skew(wd)
        y1[3:6, 1:4], y1[3:6, 4:7], y1[3:6, 7:10] = -skew(pdd), np.diag(wd), E
        A = np.outer(w, w) - (w @ w) * np.eye(3)  # eq. 27, corrected
        B = np.array([[0, -w2 * w3, w2 * w3, w1 * w3, -w1 * w2, w3 ** 2 - w2 ** 2],
                      [w1 * w3, 0, -w1 * w3, -w2 * w3, w1 ** 2 - w3 ** 2, w1 * w2],
                      [-w1 * w2, w1 * w2, 0, w2 ** 2 - w1 ** 2, w2 * w3, -w1 * w3]])  # eq. 28
        y2 = np.zeros((6, 10))  # eq. 26
        y2[0:3, 1:4], y2[3:6, 4:10] = A, B
        y3 = np.zeros((6, 10))  # eq. 29
        y3[2:5, 0:3] = [[g, 0, 0], [0, 0, g], [0, -g, 0]]
        np.testing.assert_allclose(dyn.platform_regressor(twist, twist_dot), y1 + y2 + y3,
                                   rtol=0, atol=1e-12)
    # The printed eq. 27 (entries w_i^2 w_j^2) is wrong: it breaks the identity.
    twist, twist_dot, _ = random_state(rng)
    w = twist[3:6]
    printed_a = np.outer(w ** 2, w ** 2)
    np.fill_diagonal(printed_a, -((w @ w) - w ** 2))
    corrected_a = dyn.platform_regressor(twist, np.zeros(6), gravity=0.0)[0:3, 1:4]
    assert np.abs(printed_a - corrected_a).max() > 1e-3


def test_regressor_is_linear_in_the_reference_twist(rng):
    twist, twist_dot, r1 = random_state(rng)
    r2 = rng.normal(size=6)
    zero = np.zeros(6)
    y0 = dyn.platform_regressor(twist, twist_dot, zero)
    y = dyn.platform_regressor(twist, twist_dot, 2.0 * r1 - 3.0 * r2) - y0
    y1 = dyn.platform_regressor(twist, twist_dot, r1) - y0
    y2 = dyn.platform_regressor(twist, twist_dot, r2) - y0
    np.testing.assert_allclose(y, 2.0 * y1 - 3.0 * y2, rtol=0, atol=1e-12)


# --- the C factorisation: M_dot - 2C skew-symmetric -----------------------------------------

def coriolis_matrix(theta, twist):
    """C(x, x_dot) column by column: C e_j = coriolis_wrench(theta, x_dot, e_j)."""
    return np.column_stack([dyn.coriolis_wrench(theta, twist, e) for e in np.eye(6)])


def mass_matrix_dot(theta_body, Q, omega):
    """dM/dt along Q(t) = expm(t [omega]x) Q (the translation does not enter M)."""
    def M(t):
        return dyn.mass_matrix(dyn.to_base_frame(theta_body, expm_so3(t * omega) @ Q))

    return (M(H) - M(-H)) / (2 * H)


def test_m_dot_minus_2c_is_skew_symmetric(model, rng):
    theta_body = dyn.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    thetas = [theta_body] + [dyn.body_parameters(rng.uniform(1, 200), rng.normal(size=3) * 0.5,
                                                 np.diag(rng.uniform(1, 50, size=3)))
                             for _ in range(19)]
    for theta_b in thetas:
        Q = rotation(rng.uniform(-0.3, 0.3, size=3))
        twist = np.r_[rng.normal(size=3), rng.normal(size=3) * 2.0]
        theta = dyn.to_base_frame(theta_b, Q)
        C = coriolis_matrix(theta, twist)
        np.testing.assert_allclose(C @ twist, paper_c_x_dot(theta, twist), rtol=0, atol=1e-9)
        N = mass_matrix_dot(theta_b, Q, twist[3:6]) - 2.0 * C
        scale = np.abs(C).max()
        np.testing.assert_allclose(N + N.T, 0.0, rtol=0, atol=1e-7 * scale)
        # The property has teeth: the factorisation C' = [[0, -m [w]x[d]x], [0, [w]x H]] also
        # gives eq. 8 for C' x_dot, yet M_dot - 2C' is not skew-symmetric.
        md, Hb = theta[1:4], dyn.inertia_from_h(theta[4:10])
        w = twist[3:6]
        C_naive = np.block([[np.zeros((3, 3)), -skew(w) @ skew(md)], [np.zeros((3, 3)), skew(w) @ Hb]])
        np.testing.assert_allclose(C_naive @ twist, C @ twist, rtol=0, atol=1e-9)
        N_naive = mass_matrix_dot(theta_b, Q, w) - 2.0 * C_naive
        assert np.abs(N_naive + N_naive.T).max() > 1e-3 * scale


def test_m_dot_by_the_rotation_of_the_parameters(model, rng):
    """d(m d)/dt = w x m d and dH/dt = [w]H - H[w]: M_dot of the finite difference above."""
    theta_b = dyn.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    Q = rotation(rng.uniform(-0.3, 0.3, size=3))
    w = rng.normal(size=3)
    theta = dyn.to_base_frame(theta_b, Q)
    md_dot, Hm = np.cross(w, theta[1:4]), dyn.inertia_from_h(theta[4:10])
    expected = np.block([[np.zeros((3, 3)), -skew(md_dot)], [skew(md_dot), skew(w) @ Hm - Hm @ skew(w)]])
    np.testing.assert_allclose(mass_matrix_dot(theta_b, Q, w), expected, rtol=0, atol=1e-7)


# --- winch friction (eq. 10, 15-17) ---------------------------------------------------------

@pytest.mark.parametrize("mu", [1000.0, 10.0])
def test_friction_regressor_identity(rng, mu):
    for _ in range(50):
        qdot = rng.normal(size=8) * rng.choice([1e-4, 1e-2, 1.0])
        viscous, dry = rng.normal(size=8) * 5.0, rng.normal(size=8) * 20.0
        theta_q = dyn.friction_parameters(viscous, dry)
        np.testing.assert_array_equal(theta_q, np.r_[dry, viscous])  # eq. 17: [f_s, f_v]
        expected = viscous * qdot + dry * np.tanh(mu * qdot)  # eq. 10 / 15
        np.testing.assert_allclose(dyn.friction_torque(qdot, viscous, dry, mu), expected,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.friction_regressor(qdot, mu) @ theta_q,
                                   dyn.friction_torque(qdot, viscous, dry, mu), rtol=1e-12, atol=1e-12)
    y = dyn.friction_regressor(np.array([0.001, -0.002, 0.0, 0.5, 1, 2, 3, 4]), mu)
    assert y.shape == (8, 16)
    np.testing.assert_array_equal(y[:, 8:], np.diag([0.001, -0.002, 0.0, 0.5, 1, 2, 3, 4]))
    assert y[0, 0] == np.tanh(mu * 0.001) and y[0, 1] == 0.0 and y[2, 2] == 0.0


def test_friction_defaults_to_mu_1000_and_dissipates(rng):
    qdot = rng.normal(size=8) * 0.01
    np.testing.assert_array_equal(dyn.friction_torque(qdot, 2.0, 3.0),
                                  dyn.friction_torque(qdot, 2.0, 3.0, 1000.0))
    # Positive coefficients: friction torque opposes motion's power, tau . q_dot >= 0.
    assert np.all(dyn.friction_torque(qdot, 2.0, 3.0) * qdot >= 0)


@pytest.mark.parametrize("mu", [1000.0, 10.0])
def test_friction_slope_matches_finite_differences(rng, mu):
    h = 1e-8
    for _ in range(20):
        qdot = rng.normal(size=8) * rng.choice([1e-4, 1e-3, 1.0])
        viscous, dry = rng.uniform(0, 5, size=8), rng.uniform(0, 20, size=8)
        fd = (dyn.friction_torque(qdot + h, viscous, dry, mu)
              - dyn.friction_torque(qdot - h, viscous, dry, mu)) / (2 * h)
        np.testing.assert_allclose(dyn.friction_slope(qdot, viscous, dry, mu), fd, rtol=1e-6, atol=1e-6)
    assert dyn.friction_slope(np.zeros(1), 2.0, 3.0, mu)[0] == pytest.approx(2.0 + 3.0 * mu, rel=1e-15)


# --- Newton-Euler (eq. 6) against Drake's MultibodyPlant -----------------------------------

@pytest.fixture(scope="module")
def drake_free_body(model):
    """A free rigid body with the CoGiRo platform's inertia, body frame origin at P."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import RotationalInertia, SpatialInertia

    I_g = model.platform_inertia  # the tensor (Drake's products are tensor entries)
    plant = MultibodyPlant(time_step=0.0)
    body = plant.AddRigidBody("platform", SpatialInertia.MakeFromCentralInertia(
        model.platform_mass, model.platform_com,
        RotationalInertia(I_g[0, 0], I_g[1, 1], I_g[2, 2], I_g[0, 1], I_g[0, 2], I_g[1, 2])))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -GRAVITY])
    plant.Finalize()
    np.testing.assert_allclose(
        body.default_spatial_inertia().Shift(model.platform_com).CopyToFullMatrix6()[0:3, 0:3],
        I_g, rtol=0, atol=1e-12)
    return plant, body


def drake_accelerations(plant, body, pose, twist, wrench):
    """[p_ddot; omega_dot] of P from MBP under the wrench [force; torque] applied at P."""
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.math import SpatialForce, SpatialVelocity
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce

    context = plant.CreateDefaultContext()
    plant.SetFreeBodyPose(context, body, RigidTransform(RotationMatrix(rotation(pose[3:6])), pose[0:3]))
    # A floating base body: this sets V_WB, the spatial velocity of frame B (origin P) in World.
    plant.SetFreeBodySpatialVelocity(context, body, SpatialVelocity(w=twist[3:6], v=twist[0:3]))
    force = ExternallyAppliedSpatialForce()
    force.body_index = body.index()
    force.p_BoBq_B = np.zeros(3)  # at P, the body frame origin
    force.F_Bq_W = SpatialForce(tau=wrench[3:6], f=wrench[0:3])
    plant.get_applied_spatial_force_input_port().FixValue(context, [force])
    X_WB = body.EvalPoseInWorld(context)
    np.testing.assert_allclose(X_WB.translation(), pose[0:3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(X_WB.rotation().matrix(), rotation(pose[3:6]), rtol=0, atol=1e-14)
    V_WB = body.EvalSpatialVelocityInWorld(context)
    np.testing.assert_allclose(np.r_[V_WB.translational(), V_WB.rotational()], twist, rtol=0,
                               atol=1e-15)
    # Free-body velocities are [w_WB; v_WBo] in the world frame.
    np.testing.assert_allclose(plant.GetVelocities(context), np.r_[twist[3:6], twist[0:3]],
                               rtol=0, atol=1e-15)
    vdot = plant.EvalTimeDerivatives(context).CopyToVector()[plant.num_positions():]
    a_wb = plant.get_body_spatial_accelerations_output_port().Eval(context)[body.index()]
    np.testing.assert_allclose(vdot, np.r_[a_wb.rotational(), a_wb.translational()], rtol=0,
                               atol=1e-12)
    return np.r_[vdot[3:6], vdot[0:3]]


def test_newton_euler_matches_drake_free_body(model, drake_free_body, rng, random_pose):
    plant, body = drake_free_body
    for _ in range(10):
        pose = random_pose()
        twist = np.r_[rng.normal(size=3), rng.normal(size=3) * 2.0]
        wrench = np.r_[rng.normal(size=3) * 500.0 + [0, 0, 893.0], rng.normal(size=3) * 100.0]
        theta = cogiro_theta(model, rotation(pose[3:6]))
        ours = np.linalg.solve(dyn.mass_matrix(theta),
                               wrench - dyn.coriolis_wrench(theta, twist) + dyn.gravity_wrench(theta))
        drake = drake_accelerations(plant, body, pose, twist, wrench)
        np.testing.assert_allclose(ours, drake, rtol=0, atol=1e-9)
        # The same through the regressor: Y(x_dot, x_ddot) theta = W t (here the wrench).
        np.testing.assert_allclose(dyn.platform_regressor(twist, drake) @ theta, wrench,
                                   rtol=0, atol=1e-8)
    # Free fall without spin: p_ddot = g, omega_dot = 0.
    drake = drake_accelerations(plant, body, [0, 0, 2, 0.1, 0, 0], np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(drake, [0, 0, -GRAVITY, 0, 0, 0], rtol=0, atol=1e-12)


def test_static_equilibrium_with_design_centroid_tensions(model):
    """W t = -f_g at (0, 0, 2, 0, 0, 0) for the reference centroid tensions of the static CoGiRo check (printed to 0.01 N)."""
    from cdpr_drake.kinematics import wrench_matrix

    theta = cogiro_theta(model)
    f_g = dyn.gravity_wrench(theta)
    # m g = 893.279 N down; the COM (-0.034, -0.013) m off P gives moments -m g v, m g u.
    np.testing.assert_allclose(f_g, [0, 0, -893.27898, 11.6126267, -30.3714853, 0], rtol=0, atol=1e-6)
    t = np.array([368.25, 354.94, 379.59, 363.26, 344.70, 380.03, 360.08, 375.68])
    W = wrench_matrix(model, [0, 0, 2, 0, 0, 0])
    bound = np.abs(W).sum(axis=1) * 0.005  # what the printed digits of t can explain
    assert np.all(np.abs(W @ t + f_g) <= bound)
