"""Kinematics of a CDPR (seed paper, Section II-A, eq. 1-5), numpy only.

Conventions: pose x = [x y z phi theta psi] (position of P, XYZ Euler angles of the paper's Q);
twist = [p_dot; omega] with omega in the base frame; l = l0 - r q (the winch winds cable in
as q grows, so R q_dot = -J twist).

Cross products over the m cables are written out by components: ``np.cross`` on (m, 3)
arrays costs about ten times more than the arithmetic itself at this size.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .model import CdprModel


def rotation(o) -> np.ndarray:
    """Q(phi, theta, psi) = Rx(phi) Ry(theta) Rz(psi), the paper's XYZ rotation matrix (Section II-A)."""
    sf, st, sp = np.sin(o[0]), np.sin(o[1]), np.sin(o[2])
    cf, ct, cp = np.cos(o[0]), np.cos(o[1]), np.cos(o[2])
    return np.array([
        [ct * cp, -ct * sp, st],
        [cf * sp + sf * st * cp, cf * cp - sf * st * sp, -sf * ct],
        [sf * sp - cf * st * cp, sf * cp + cf * st * sp, cf * ct],
    ])


def euler_rate_matrix(o) -> np.ndarray:
    """S(o) of eq. 4: omega = S(o) o_dot."""
    sf, cf = np.sin(o[0]), np.cos(o[0])
    st, ct = np.sin(o[1]), np.cos(o[1])
    return np.array([[1.0, 0.0, st], [0.0, cf, -sf * ct], [0.0, sf, cf * ct]])


def euler_rate_matrix_derivative(o, o_dot) -> np.ndarray:
    """dS/dt, for omega_dot = S_dot o_dot + S o_ddot (Section II-A, after eq. 4)."""
    sf, cf = np.sin(o[0]), np.cos(o[0])
    st, ct = np.sin(o[1]), np.cos(o[1])
    fd, td = o_dot[0], o_dot[1]
    return np.array([
        [0.0, 0.0, ct * td],
        [0.0, -sf * fd, -cf * fd * ct + sf * st * td],
        [0.0, cf * fd, -sf * fd * ct - cf * st * td],
    ])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a_i x b_i of (m, 3) arrays (or a (3,) vector against (m, 3) rows)."""
    a0, a1, a2 = (a[0], a[1], a[2]) if a.ndim == 1 else (a[:, 0], a[:, 1], a[:, 2])
    b0, b1, b2 = (b[0], b[1], b[2]) if b.ndim == 1 else (b[:, 0], b[:, 1], b[:, 2])
    out = np.empty((max(a.shape[0] if a.ndim == 2 else 0, b.shape[0] if b.ndim == 2 else 0), 3))
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


@dataclasses.dataclass(frozen=True)
class CableGeometry:
    """Per-pose cable quantities shared by eq. 2, 3 and 5 (compute once per sample).

    Attributes: Q (3, 3); qb (m, 3) = Q b_i; lengths (m,) = l_i; unit (m, 3) = u_i, from
    A_i toward B_i; jacobian (m, 6), row i = [u_i, (Q b_i) x u_i].
    """

    Q: np.ndarray
    qb: np.ndarray
    lengths: np.ndarray
    unit: np.ndarray
    jacobian: np.ndarray


def cable_geometry(model: CdprModel, pose, Q: np.ndarray | None = None) -> CableGeometry:
    """Eq. 2 and 3 at once: lengths l_i = ||p + Q b_i - a_i||, unit vectors and J.

    ``Q`` may be given instead of the Euler angles of ``pose`` (the plant integrates a
    quaternion and never forms the angles).
    """
    Q = rotation(pose[3:6]) if Q is None else Q
    qb = model.attachment_points @ Q.T
    vec = qb + (np.asarray(pose[0:3]) - model.exit_points)
    lengths = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    unit = vec / lengths[:, None]
    jac = np.empty((unit.shape[0], 6))
    jac[:, 0:3] = unit
    jac[:, 3:6] = cross_rows(qb, unit)
    return CableGeometry(Q, qb, lengths, unit, jac)


def cable_lengths(model: CdprModel, pose) -> np.ndarray:
    """Inverse kinematics, eq. 2: l_i = ||p + Q b_i - a_i||."""
    return cable_geometry(model, pose).lengths


def jacobian(model: CdprModel, pose) -> np.ndarray:
    """The m x 6 Jacobian of eq. 3, l_dot = J [p_dot; omega]."""
    return cable_geometry(model, pose).jacobian


def wrench_matrix(model: CdprModel, pose) -> np.ndarray:
    """The 6 x m wrench matrix W = -J^T (Section II-B): the cable wrench at P is f = W t."""
    return -jacobian(model, pose).T


def jacobian_dot_twist(geometry: CableGeometry, twist) -> np.ndarray:
    """The term J_dot x_dot of eq. 5 (so that l_ddot = J x_ddot + J_dot x_dot).

    With v_i = p_dot + omega x Q b_i the velocity of B_i:
    (J_dot x_dot)_i = (|v_i|^2 - (u_i . v_i)^2) / l_i + u_i . (omega x (omega x Q b_i)),
    the last term expanded as (omega . Q b_i)(u_i . omega) - |omega|^2 (u_i . Q b_i).
    """
    twist = np.asarray(twist, dtype=float)
    omega = twist[3:6]
    qb, u = geometry.qb, geometry.unit
    v = qb @ np.array([[0.0, omega[2], -omega[1]], [-omega[2], 0.0, omega[0]],
                       [omega[1], -omega[0], 0.0]]) + twist[0:3]   # omega x Q b_i, row-wise
    uv = np.einsum("ij,ij->i", u, v)
    return ((np.einsum("ij,ij->i", v, v) - uv * uv) / geometry.lengths
            + (qb @ omega) * (u @ omega) - (omega @ omega) * np.einsum("ij,ij->i", u, qb))


def motor_angles(model: CdprModel, lengths) -> np.ndarray:
    """Eq. 1 with the winding sign: q = (l0 - l) / r."""
    return (model.reference_lengths - np.asarray(lengths)) / model.winch_ratios


def lengths_from_motor_angles(model: CdprModel, q) -> np.ndarray:
    """Eq. 1 with the winding sign: l = l0 - r q."""
    return model.reference_lengths - model.winch_ratios * np.asarray(q)


def twist_to_euler_rates(pose, twist) -> np.ndarray:
    """[p_dot; o_dot] from [p_dot; omega] by inverting eq. 4."""
    out = np.array(twist, dtype=float)
    out[3:6] = np.linalg.solve(euler_rate_matrix(pose[3:6]), out[3:6])
    return out


@dataclasses.dataclass(frozen=True)
class ForwardKinematicsResult:
    """Outcome of `forward_kinematics`.

    Attributes: pose (6,); converged: the step fell below tolerance AND the lengths are
    matched (RMS residual below ``residual_tolerance``); residual: RMS of l(pose) - lengths [m];
    iterations: Gauss-Newton steps taken.
    """

    pose: np.ndarray
    converged: bool
    residual: float
    iterations: int


def forward_kinematics(model: CdprModel, lengths, initial_pose, *, step_tolerance: float = 1e-6,
                       residual_tolerance: float = 1e-6, max_iterations: int = 30
                       ) -> ForwardKinematicsResult:
    """Forward kinematics: the pose whose eq. 2 lengths best match ``lengths`` (least squares).

    Gauss-Newton on the Euler-angle pose with d l / d pose = J blkdiag(I, S(o)) (eq. 3-4),
    started from ``initial_pose``. Convergence is quadratic on this zero-residual problem: after a
    step of size s the error is O(s^2 / l) (l ~ 10 m, the cable lengths), so a step below
    ``step_tolerance`` = 1e-6 leaves an error below 1e-12 (3e-13 at worst over 6000 random
    CoGiRo cases) and the iteration stops there, with no confirming step. From an
    extrapolation of the last two 0.5 ms samples that is one step.
    The residual after the last step is its linear prediction r - A step, exact to
    O(step^2). Lengths that no pose can produce leave a residual above ``residual_tolerance``
    and return ``converged=False`` with the least-squares pose, never an exception.
    """
    lengths = np.asarray(lengths, dtype=float)
    pose = np.array(initial_pose, dtype=float)
    converged_step = False
    residual = np.inf
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        g = cable_geometry(model, pose)
        r = g.lengths - lengths
        a = g.jacobian.copy()
        a[:, 3:6] = a[:, 3:6] @ euler_rate_matrix(pose[3:6])
        try:
            step = np.linalg.solve(a.T @ a, a.T @ r)
        except np.linalg.LinAlgError:  # a singular pose: report, do not raise
            break
        if not np.all(np.isfinite(step)):
            break
        pose -= step
        r_after = r - a @ step
        residual = float(np.sqrt(np.mean(r_after * r_after)))
        if step @ step < step_tolerance * step_tolerance:
            converged_step = True
            break
    return ForwardKinematicsResult(pose, converged_step and residual <= residual_tolerance,
                                   residual, iterations)


def euler_from_rotation(Q) -> np.ndarray:
    """XYZ Euler angles [phi, theta, psi] of Q = Rx Ry Rz (inverse of `rotation`, |theta| < pi/2)."""
    return np.array([
        np.arctan2(-Q[1, 2], Q[2, 2]),
        np.arctan2(Q[0, 2], np.hypot(Q[0, 0], Q[0, 1])),
        np.arctan2(-Q[0, 1], Q[0, 0]),
    ])


def quaternion_to_rotation(quat) -> np.ndarray:
    """Rotation matrix of the unit quaternion [w, x, y, z] (normalised here)."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.sqrt(np.dot(quat, quat))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation_to_quaternion(Q) -> np.ndarray:
    """Unit quaternion [w, x, y, z] (w >= 0) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(Q)
    candidates = (tr, Q[0, 0], Q[1, 1], Q[2, 2])
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (Q[2, 1] - Q[1, 2]) / s, (Q[0, 2] - Q[2, 0]) / s, (Q[1, 0] - Q[0, 1]) / s])
    else:
        i, j, l = (k - 1, k % 3, (k + 1) % 3)
        s = 2.0 * np.sqrt(1.0 + Q[i, i] - Q[j, j] - Q[l, l])
        q = np.empty(4)
        q[0] = (Q[l, j] - Q[j, l]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (Q[j, i] + Q[i, j]) / s
        q[1 + l] = (Q[l, i] + Q[i, l]) / s
    return q if q[0] >= 0 else -q


def quaternion_rate(quat, omega) -> np.ndarray:
    """d quat / dt = 1/2 [0, omega] (x) quat, omega in the base frame (singularity-free attitude)."""
    w, x, y, z = quat
    a, b, c = omega
    return 0.5 * np.array([-a * x - b * y - c * z, a * w + b * z - c * y,
                           b * w + c * x - a * z, c * w + a * y - b * x])


def quaternion_step(quat, rotation_vector) -> np.ndarray:
    """exp([0, phi]/2) (x) quat: rotate the attitude by the base-frame rotation vector phi."""
    angle = np.sqrt(np.dot(rotation_vector, rotation_vector))
    if angle < 1e-12:
        dq = np.array([1.0, *(0.5 * np.asarray(rotation_vector))])
    else:
        dq = np.array([np.cos(0.5 * angle), *(np.sin(0.5 * angle) / angle * np.asarray(rotation_vector))])
    w1, x1, y1, z1 = dq
    w2, x2, y2, z2 = quat
    out = np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                    w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    return out / np.sqrt(np.dot(out, out))
