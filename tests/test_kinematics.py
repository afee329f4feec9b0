"""Kinematics (seed paper Section II-A, eq. 1-5) and forward kinematics, against finite differences.

Twists are [p_dot; omega] with omega in the base frame: a motion of twist (v, omega) from
(p, Q) is p(t) = p + t v, Q(t) = expm(t [omega]x) Q; poses are converted back to the paper's
XYZ Euler angles (Q = Rx Ry Rz) by an inverse written here, independently of the package.
"""

import warnings

import numpy as np
import pytest

from cdpr_drake import kinematics as kin
from cdpr_drake.model import CdprModel
from reference_math import expm_so3

H = 1e-5  # central-difference step [s]: truncation ~1e-10, round-off ~1e-10 on 10 m cables


def unskew(m):
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_xyz(Q):
    """[phi, theta, psi] with Q = Rx(phi) Ry(theta) Rz(psi), |theta| < pi/2."""
    return np.array([np.arctan2(-Q[1, 2], Q[2, 2]), np.arcsin(np.clip(Q[0, 2], -1, 1)),
                     np.arctan2(-Q[0, 1], Q[0, 0])])


def advance(pose, twist, t):
    """The pose reached from ``pose`` after time t at constant twist (omega in the base frame)."""
    pose = np.asarray(pose, dtype=float)
    Q = expm_so3(t * np.asarray(twist[3:6])) @ rx(pose[3]) @ ry(pose[4]) @ rz(pose[5])
    return np.concatenate((pose[0:3] + t * np.asarray(twist[0:3]), euler_xyz(Q)))


def random_twist(rng, speed=1.0, rate=1.0):
    return np.concatenate((rng.normal(size=3) * speed, rng.normal(size=3) * rate))


# --- rotation and eq. 4 ---------------------------------------------------------------------

def test_rotation_is_rx_ry_rz_and_orthonormal(rng):
    for o in rng.uniform(-np.pi, np.pi, size=(100, 3)):
        Q = kin.rotation(o)
        np.testing.assert_allclose(Q, rx(o[0]) @ ry(o[1]) @ rz(o[2]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(Q @ Q.T, np.eye(3), rtol=0, atol=1e-15)
        assert abs(np.linalg.det(Q) - 1.0) < 1e-14
    # A pure rotation about each axis.
    np.testing.assert_allclose(kin.rotation([0.3, 0, 0]) @ [0, 1, 0], [0, np.cos(0.3), np.sin(0.3)],
                               atol=1e-16)
    np.testing.assert_allclose(kin.rotation([0, 0.3, 0]) @ [0, 0, 1], [np.sin(0.3), 0, np.cos(0.3)],
                               atol=1e-16)
    np.testing.assert_allclose(kin.rotation([0, 0, 0.3]) @ [1, 0, 0], [np.cos(0.3), np.sin(0.3), 0],
                               atol=1e-16)


def test_euler_helper_inverts_rotation(rng):
    # The test's own inverse, used by the finite differences below.
    for o in rng.uniform(-1.4, 1.4, size=(50, 3)):
        np.testing.assert_allclose(euler_xyz(kin.rotation(o)), o, rtol=0, atol=1e-13)


def test_euler_rate_matrix_gives_omega_of_q_dot(rng):
    """Q_dot Q^T = [omega]x, and omega = S(o) o_dot (eq. 4)."""
    for _ in range(50):
        o = rng.uniform(-1.3, 1.3, size=3)
        o_dot = rng.normal(size=3)
        q_dot = (kin.rotation(o + H * o_dot) - kin.rotation(o - H * o_dot)) / (2 * H)
        w_skew = q_dot @ kin.rotation(o).T
        np.testing.assert_allclose(w_skew + w_skew.T, 0.0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(kin.euler_rate_matrix(o) @ o_dot, unskew(w_skew),
                                   rtol=0, atol=1e-9)


def test_euler_rate_matrix_derivative_is_the_time_derivative_of_s(rng):
    for _ in range(50):
        o = rng.uniform(-1.3, 1.3, size=3)
        o_dot = rng.normal(size=3)
        fd = (kin.euler_rate_matrix(o + H * o_dot) - kin.euler_rate_matrix(o - H * o_dot)) / (2 * H)
        np.testing.assert_allclose(kin.euler_rate_matrix_derivative(o, o_dot), fd, rtol=0, atol=1e-9)


def test_omega_dot_is_s_dot_o_dot_plus_s_o_ddot(rng):
    """omega_dot = S_dot o_dot + S o_ddot (after eq. 4) along o(t) = o + t o_dot + t^2 o_ddot / 2."""
    for _ in range(20):
        o, o_dot, o_ddot = rng.uniform(-1, 1, size=3), rng.normal(size=3), rng.normal(size=3)

        def omega(t):
            return kin.euler_rate_matrix(o + t * o_dot + 0.5 * t * t * o_ddot) @ (o_dot + t * o_ddot)

        fd = (omega(H) - omega(-H)) / (2 * H)
        expected = kin.euler_rate_matrix_derivative(o, o_dot) @ o_dot + kin.euler_rate_matrix(o) @ o_ddot
        np.testing.assert_allclose(expected, fd, rtol=0, atol=1e-9)


def test_twist_to_euler_rates_inverts_eq_4(rng):
    for _ in range(20):
        pose = np.concatenate((rng.normal(size=3), rng.uniform(-1.3, 1.3, size=3)))
        rates = rng.normal(size=6)
        twist = np.concatenate((rates[0:3], kin.euler_rate_matrix(pose[3:6]) @ rates[3:6]))
        np.testing.assert_allclose(kin.twist_to_euler_rates(pose, twist), rates, rtol=0, atol=1e-12)


# --- eq. 2 and 3 ----------------------------------------------------------------------------

def test_cable_lengths_by_hand(model, random_pose):
    for _ in range(10):
        pose = random_pose()
        Q = rx(pose[3]) @ ry(pose[4]) @ rz(pose[5])
        expected = [np.linalg.norm(pose[0:3] + Q @ b - a)
                    for a, b in zip(model.exit_points, model.attachment_points)]
        np.testing.assert_allclose(kin.cable_lengths(model, pose), expected, rtol=1e-15)
    # At (0, 0, 2) the geometry is the data sheet's: cable 1 from A_1 to P + b_1.
    b1 = np.array([0.0, 0.0, 2.0]) + model.attachment_points[0]
    assert kin.cable_lengths(model, [0, 0, 2, 0, 0, 0])[0] == pytest.approx(
        np.linalg.norm(b1 - model.exit_points[0]), rel=1e-15)


def test_cable_geometry_with_q_equals_with_euler_angles(model, random_pose):
    pose = random_pose()
    a = kin.cable_geometry(model, pose)
    b = kin.cable_geometry(model, np.r_[pose[0:3], 9.0, 9.0, 9.0], Q=kin.rotation(pose[3:6]))
    np.testing.assert_array_equal(a.jacobian, b.jacobian)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    np.testing.assert_allclose(np.linalg.norm(a.unit, axis=1), 1.0, rtol=0, atol=1e-15)


def test_jacobian_matches_finite_differences_of_lengths(model, random_pose, rng):
    """l_dot = J [p_dot; omega] (eq. 3) at 50 random workspace poses, random twists."""
    for _ in range(50):
        pose = random_pose()
        twist = random_twist(rng)
        fd = (kin.cable_lengths(model, advance(pose, twist, H))
              - kin.cable_lengths(model, advance(pose, twist, -H))) / (2 * H)
        np.testing.assert_allclose(kin.jacobian(model, pose) @ twist, fd, rtol=0, atol=1e-8)


def test_jacobian_by_euler_rates(model, random_pose, rng):
    """The same with the angles moving at o_dot = S^-1 omega (a different curve, same tangent)."""
    for _ in range(20):
        pose = random_pose()
        twist = random_twist(rng)
        rates = kin.twist_to_euler_rates(pose, twist)
        fd = (kin.cable_lengths(model, pose + H * rates)
              - kin.cable_lengths(model, pose - H * rates)) / (2 * H)
        np.testing.assert_allclose(kin.jacobian(model, pose) @ twist, fd, rtol=0, atol=1e-8)


def test_jacobian_rows(model, random_pose):
    """Row i = [u_i, (Q b_i) x u_i], u_i the unit vector from A_i toward B_i."""
    pose = random_pose()
    Q = kin.rotation(pose[3:6])
    J = kin.jacobian(model, pose)
    for i in range(model.num_cables):
        vec = pose[0:3] + Q @ model.attachment_points[i] - model.exit_points[i]
        u = vec / np.linalg.norm(vec)
        np.testing.assert_allclose(J[i], np.r_[u, np.cross(Q @ model.attachment_points[i], u)],
                                   rtol=0, atol=1e-15)
        assert u[2] < 0  # suspended robot: from A_i down to B_i


def test_wrench_matrix_is_minus_j_transpose(model, random_pose):
    for _ in range(5):
        pose = random_pose()
        np.testing.assert_array_equal(kin.wrench_matrix(model, pose), -kin.jacobian(model, pose).T)
    # Pulling cables hold the platform up: W t has a positive z force for t > 0.
    assert np.all(kin.wrench_matrix(model, [0, 0, 2, 0, 0, 0])[2] > 0)


def test_cross_rows(rng):
    a, b = rng.normal(size=(8, 3)), rng.normal(size=(8, 3))
    np.testing.assert_allclose(kin.cross_rows(a, b), np.cross(a, b), rtol=0, atol=1e-15)
    np.testing.assert_allclose(kin.cross_rows(a[0], b), np.cross(a[0], b), rtol=0, atol=1e-15)
    np.testing.assert_allclose(kin.cross_rows(a, b[0]), np.cross(a, b[0]), rtol=0, atol=1e-15)


# --- eq. 5 ----------------------------------------------------------------------------------

def test_jacobian_dot_twist_matches_finite_differences_of_j(model, random_pose, rng):
    """J_dot x_dot = d/dt J(x(t)) x_dot along a motion of constant twist."""
    for _ in range(50):
        pose = random_pose()
        twist = random_twist(rng)
        j_dot = (kin.jacobian(model, advance(pose, twist, H))
                 - kin.jacobian(model, advance(pose, twist, -H))) / (2 * H)
        got = kin.jacobian_dot_twist(kin.cable_geometry(model, pose), twist)
        np.testing.assert_allclose(got, j_dot @ twist, rtol=0, atol=1e-8)


def test_l_ddot_is_j_x_ddot_plus_j_dot_x_dot(model, random_pose, rng):
    """Eq. 5 as second differences of the lengths, with a translational acceleration added."""
    h = 1e-4  # second difference: truncation ~h^2, round-off ~1e-15 * 10 m / h^2 ~ 1e-6
    for _ in range(20):
        pose = random_pose()
        twist = random_twist(rng)
        acc = np.r_[rng.normal(size=3), 0.0, 0.0, 0.0]

        def lengths(t):
            x = advance(pose, twist, t)
            x[0:3] += 0.5 * t * t * acc[0:3]
            return kin.cable_lengths(model, x)

        fd = (lengths(h) - 2 * lengths(0.0) + lengths(-h)) / (h * h)
        g = kin.cable_geometry(model, pose)
        np.testing.assert_allclose(g.jacobian @ acc + kin.jacobian_dot_twist(g, twist), fd,
                                   rtol=0, atol=2e-5)


# --- eq. 1 ----------------------------------------------------------------------------------

def test_motor_angles_round_trip_and_sign(model, random_pose, rng):
    np.testing.assert_allclose(kin.motor_angles(model, kin.cable_lengths(model, model.reference_pose)),
                               0.0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(kin.motor_angles(model, model.reference_lengths), np.zeros(8))
    for _ in range(10):
        lengths = kin.cable_lengths(model, random_pose())
        q = kin.motor_angles(model, lengths)
        np.testing.assert_allclose(kin.lengths_from_motor_angles(model, q), lengths, rtol=0, atol=1e-13)
        q2 = rng.normal(size=8) * 100
        np.testing.assert_allclose(kin.motor_angles(model, kin.lengths_from_motor_angles(model, q2)),
                                   q2, rtol=0, atol=1e-10)
    # q grows when a cable gets shorter: l = l0 - r q, one metre = 1 / 0.0225 rad.
    shorter = model.reference_lengths.copy()
    shorter[3] -= 1.0
    q = kin.motor_angles(model, shorter)
    assert q[3] == pytest.approx(1.0 / 0.0225, rel=1e-12)
    np.testing.assert_allclose(np.delete(q, 3), 0.0, atol=1e-12)
    # Lifting the platform shortens every cable, so every q grows: R q_dot = -J twist.
    up = np.array([0, 0, 1.0, 0, 0, 0])
    q_up = kin.motor_angles(model, kin.cable_lengths(model, model.reference_pose + 1e-3 * up))
    assert np.all(q_up > 0)
    q_dot = (kin.motor_angles(model, kin.cable_lengths(model, model.reference_pose + H * up))
             - kin.motor_angles(model, kin.cable_lengths(model, model.reference_pose - H * up))) / (2 * H)
    np.testing.assert_allclose(model.winch_ratios * q_dot,
                               -kin.jacobian(model, model.reference_pose) @ up, rtol=0, atol=1e-8)


def test_motor_angles_use_the_reference_pose(model):
    other = CdprModel(**{k: getattr(model, k) for k in (
        "exit_points", "attachment_points", "winch_ratios", "motor_inertia", "tension_min",
        "tension_max", "platform_mass", "platform_com", "platform_inertia")},
        reference_pose=[1.0, -0.5, 2.0, 0.1, 0.0, -0.1])
    lengths = kin.cable_lengths(other, [1.0, -0.5, 2.0, 0.1, 0.0, -0.1])
    np.testing.assert_allclose(kin.motor_angles(other, lengths), 0.0, rtol=0, atol=1e-12)
    assert np.abs(kin.motor_angles(model, lengths)).max() > 1.0


# --- forward kinematics ---------------------------------------------------------------------

def test_forward_kinematics_round_trip(model, random_pose, rng):
    """pose -> lengths -> pose, from a start 5 cm and 0.05 rad away, at 100 random poses."""
    worst = 0
    for _ in range(100):
        pose = random_pose()
        d = rng.normal(size=(2, 3))
        start = pose + np.r_[0.05 * d[0] / np.linalg.norm(d[0]), 0.05 * d[1] / np.linalg.norm(d[1])]
        result = kin.forward_kinematics(model, kin.cable_lengths(model, pose), start)
        assert result.converged
        assert result.residual < 1e-12
        np.testing.assert_allclose(result.pose[0:3], pose[0:3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(result.pose[3:6], pose[3:6], rtol=0, atol=1e-9)
        worst = max(worst, result.iterations)
    assert worst <= 8


def test_forward_kinematics_from_the_previous_sample(model, random_pose, rng):
    """One 0.5 ms sample at 1 m/s and 1 rad/s away: at most 3 Gauss-Newton steps."""
    for _ in range(50):
        pose = random_pose()
        v, w = rng.normal(size=3), rng.normal(size=3)
        twist = np.r_[v / np.linalg.norm(v), w / np.linalg.norm(w)]
        previous = advance(pose, twist, -5e-4)
        result = kin.forward_kinematics(model, kin.cable_lengths(model, pose), previous)
        assert result.converged
        assert result.iterations <= 3
        np.testing.assert_allclose(result.pose, pose, rtol=0, atol=1e-9)


@pytest.mark.parametrize("case", ["all_one_metre", "scaled_by_3", "zero"])
def test_forward_kinematics_flags_unreachable_lengths(model, case):
    reachable = kin.cable_lengths(model, [0, 0, 2, 0, 0, 0])
    lengths = {"all_one_metre": np.ones(8), "scaled_by_3": 3 * reachable, "zero": np.zeros(8)}[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a diverging iterate may overflow
        result = kin.forward_kinematics(model, lengths, [0, 0, 2, 0, 0, 0])
    assert result.converged is False
    assert result.residual > 0.1 or not np.isfinite(result.residual)
    assert result.pose.shape == (6,)


def test_forward_kinematics_does_not_modify_its_inputs(model):
    start = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    lengths = kin.cable_lengths(model, [0.01, 0.0, 2.0, 0.0, 0.0, 0.0])
    copy = lengths.copy()
    kin.forward_kinematics(model, lengths, start)
    np.testing.assert_array_equal(start, [0, 0, 2, 0, 0, 0])
    np.testing.assert_array_equal(lengths, copy)


# --- attitude helpers (the plant's singularity-free orientation) ----------------------------

def test_euler_from_rotation_inverts_rotation(rng):
    for o in rng.uniform(-1.5, 1.5, size=(100, 3)) * np.r_[2.0, 1.0, 2.0]:
        np.testing.assert_allclose(kin.euler_from_rotation(kin.rotation(o)), o, rtol=0, atol=1e-12)


def random_rotations(rng):
    """Random rotations plus near-half-turns about each axis (every branch of Shepperd's method)."""
    out = [expm_so3(v) for v in rng.normal(size=(50, 3)) * 1.5]
    out += [expm_so3(axis * (np.pi - 1e-3)) for axis in np.eye(3)]
    out += [expm_so3(axis * np.pi) for axis in np.eye(3)] + [np.eye(3)]
    return out


def test_quaternion_round_trip(rng):
    for Q in random_rotations(rng):
        quat = kin.rotation_to_quaternion(Q)
        assert quat[0] >= 0
        assert np.dot(quat, quat) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(kin.quaternion_to_rotation(quat), Q, rtol=0, atol=1e-14)
        # q and -q are the same rotation; the matrix normalises its input.
        np.testing.assert_allclose(kin.quaternion_to_rotation(-3.0 * quat), Q, rtol=0, atol=1e-14)
    # Half a turn about z: [cos(pi/4)... ] -> [0, 0, 0, 1] up to sign.
    np.testing.assert_allclose(np.abs(kin.rotation_to_quaternion(rz(np.pi))), [0, 0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(kin.rotation_to_quaternion(rx(0.4)), [np.cos(0.2), np.sin(0.2), 0, 0],
                               atol=1e-15)


def test_quaternion_step_is_a_base_frame_rotation(rng):
    for Q in random_rotations(rng)[:20]:
        phi = rng.normal(size=3) * 0.7
        quat = kin.quaternion_step(kin.rotation_to_quaternion(Q), phi)
        np.testing.assert_allclose(kin.quaternion_to_rotation(quat), expm_so3(phi) @ Q, rtol=0,
                                   atol=1e-14)
    quat = kin.rotation_to_quaternion(kin.rotation([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(kin.quaternion_step(quat, np.zeros(3)), quat, rtol=0, atol=1e-15)
    np.testing.assert_allclose(kin.quaternion_to_rotation(kin.quaternion_step(quat, [1e-13, 0, 0])),
                               kin.rotation([0.1, 0.2, 0.3]), rtol=0, atol=1e-12)


def test_quaternion_rate_gives_omega_in_the_base_frame(rng):
    """d quat/dt along Q(t) = expm(t [omega]x) Q, and Q_dot Q^T = [omega]x from it."""
    for Q in random_rotations(rng)[:20]:
        omega = rng.normal(size=3)
        quat = kin.rotation_to_quaternion(Q)
        fd = (kin.quaternion_step(quat, H * omega) - kin.quaternion_step(quat, -H * omega)) / (2 * H)
        rate = kin.quaternion_rate(quat, omega)
        np.testing.assert_allclose(rate, fd, rtol=0, atol=1e-9)
        assert abs(rate @ quat) < 1e-14  # keeps the norm
        q_dot = (kin.quaternion_to_rotation(quat + H * rate)
                 - kin.quaternion_to_rotation(quat - H * rate)) / (2 * H)
        np.testing.assert_allclose(unskew(q_dot @ Q.T), omega, rtol=0, atol=1e-8)
