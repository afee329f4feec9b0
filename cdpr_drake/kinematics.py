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
    a = np.broadcast_to(a, b.shape) if a.ndim == 1 else a
    b = np.broadcast_to(b, a.shape) if b.ndim == 1 else b
    out = np.empty(a.shape)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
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
    (J_dot x_dot)_i = (|v_i|^2 - (u_i . v_i)^2) / l_i + u_i . (omega x (omega x Q b_i)).
    """
    twist = np.asarray(twist, dtype=float)
    omega = twist[3:6]
    w_qb = cross_rows(omega, geometry.qb)
    v = w_qb + twist[0:3]
    uv = np.einsum("ij,ij->i", geometry.unit, v)
    centripetal = cross_rows(omega, w_qb)
    return ((np.einsum("ij,ij->i", v, v) - uv * uv) / geometry.lengths
            + np.einsum("ij,ij->i", geometry.unit, centripetal))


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


def forward_kinematics(model: CdprModel, lengths, initial_pose, *, step_tolerance: float = 1e-11,
                       residual_tolerance: float = 1e-6, max_iterations: int = 30
                       ) -> ForwardKinematicsResult:
    """Forward kinematics: the pose whose eq. 2 lengths best match ``lengths`` (least squares).

    Gauss-Newton on the Euler-angle pose with d l / d pose = J blkdiag(I, S(o)) (eq. 3-4),
    started from ``initial_pose``. From the previous 0.5 ms sample it converges in 1-3 steps
    (quadratic convergence on a zero-residual problem). Lengths that no pose can produce
    leave a residual above ``residual_tolerance`` and return ``converged=False`` with the
    least-squares pose, never an exception.
    """
    lengths = np.asarray(lengths, dtype=float)
    pose = np.array(initial_pose, dtype=float)
    converged_step = False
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
        pose -= step
        if not np.all(np.isfinite(pose)):
            break
        if step @ step < step_tolerance * step_tolerance:
            converged_step = True
            break
    r = cable_lengths(model, pose) - lengths if np.all(np.isfinite(pose)) else np.full_like(lengths, np.inf)
    residual = float(np.sqrt(np.mean(r * r)))
    return ForwardKinematicsResult(pose, converged_step and residual <= residual_tolerance,
                                   residual, iterations)
