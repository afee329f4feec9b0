"""Kinematics of a CDPR (seed paper, Section II-A, eq. 1-5): numpy in and out, no Drake.

Conventions: pose x = [x y z phi theta psi] (position of P, XYZ Euler angles of the paper's Q);
twist = [p_dot; omega] with omega in the base frame; l = l0 - r q (the winch winds cable in
as q grows, so R q_dot = -J twist).

Each equation is implemented once, as a compiled kernel of `cdpr_drake._kernels` (numba);
the functions here convert their arguments, allocate the results and call it (numpy on 8 x 3
arrays is call-overhead bound: benchmarks/README.md, "Figures the code rests on").
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import _kernels as _k
from .model import CdprModel

_f64 = _k.as_f64  # C-contiguous float64 arguments for the kernels


def rotation(o) -> np.ndarray:
    """Q(phi, theta, psi) = Rx(phi) Ry(theta) Rz(psi), the paper's XYZ rotation matrix (Section II-A)."""
    return _k.computed(_k.rotation_into, (3, 3), _f64(o))


def rotations(angles) -> np.ndarray:
    """Q of `rotation` for each row of (k, 3) Euler angles: (k, 3, 3), the same arithmetic."""
    angles = _f64(angles)
    return _k.computed(_k.rotation_rows_into, (angles.shape[0], 3, 3), angles)


def euler_rate_matrix(o) -> np.ndarray:
    """S(o) of eq. 4: omega = S(o) o_dot."""
    return _k.computed(_k.euler_rate_matrix_into, (3, 3), _f64(o))


def euler_rate_matrix_derivative(o, o_dot) -> np.ndarray:
    """dS/dt, for omega_dot = S_dot o_dot + S o_ddot (Section II-A, after eq. 4)."""
    return _k.computed(_k.euler_rate_matrix_derivative_into, (3, 3), _f64(o), _f64(o_dot))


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
    pose = _f64(pose)
    if Q is None:
        Q = np.empty((3, 3))
        _k.rotation_into(pose[3:6], Q)
    else:
        Q = _f64(Q)
    return CableGeometry(Q, *_k.cable_geometry(_f64(model.attachment_points), _f64(model.exit_points),
                                               pose[0:3], Q))


def cable_lengths(model: CdprModel, pose) -> np.ndarray:
    """Inverse kinematics, eq. 2: l_i = ||p + Q b_i - a_i||."""
    return cable_geometry(model, pose).lengths


def jacobian(model: CdprModel, pose) -> np.ndarray:
    """The m x 6 Jacobian of eq. 3, l_dot = J [p_dot; omega]."""
    return cable_geometry(model, pose).jacobian


def wrench_matrix(model: CdprModel, pose) -> np.ndarray:
    """The 6 x m wrench matrix W = -J^T (Section II-B): the cable wrench at P is f = W t."""
    return _k.computed(_k.wrench_matrix_into, (6, model.num_cables), _f64(model.attachment_points),
                       _f64(model.exit_points), _f64(pose))


def jacobian_dot_twist(geometry: CableGeometry, twist) -> np.ndarray:
    """The term J_dot x_dot of eq. 5 (so that l_ddot = J x_ddot + J_dot x_dot).

    With v_i = p_dot + omega x Q b_i the velocity of B_i:
    (J_dot x_dot)_i = (|v_i|^2 - (u_i . v_i)^2) / l_i + u_i . (omega x (omega x Q b_i)),
    the last term expanded as (omega . Q b_i)(u_i . omega) - |omega|^2 (u_i . Q b_i).
    """
    out = np.empty(geometry.lengths.shape[0])
    _k.jacobian_dot_twist_into(_f64(geometry.qb), _f64(geometry.unit), _f64(geometry.lengths),
                               _f64(twist), out)
    return out


def _winding_rows(kernel, model: CdprModel, values) -> np.ndarray:
    """``kernel`` (a per-cable map of eq. 1) on ``values`` of shape (..., m), row by row."""
    values = _f64(values)
    out = np.empty(values.shape)
    m = model.num_cables
    kernel(_f64(model.reference_lengths), _f64(model.winch_ratios), values.reshape(-1, m),
           out.reshape(-1, m))
    return out


def motor_angles(model: CdprModel, lengths) -> np.ndarray:
    """Eq. 1 with the winding sign: q = (l0 - l) / r."""
    return _winding_rows(_k.motor_angles_rows_into, model, lengths)


def lengths_from_motor_angles(model: CdprModel, q) -> np.ndarray:
    """Eq. 1 with the winding sign: l = l0 - r q."""
    return _winding_rows(_k.lengths_from_motor_angles_rows_into, model, q)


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


#: Forward-kinematics settings (`forward_kinematics`'s defaults, the controllers' settings).
FK_STEP_TOLERANCE = 1e-6
FK_RESIDUAL_TOLERANCE = 1e-6
FK_MAX_ITERATIONS = 30


def forward_kinematics(model: CdprModel, lengths, initial_pose, *,
                       step_tolerance: float = FK_STEP_TOLERANCE,
                       residual_tolerance: float = FK_RESIDUAL_TOLERANCE,
                       max_iterations: int = FK_MAX_ITERATIONS) -> ForwardKinematicsResult:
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
    pose = np.empty(6)
    converged, residual, iterations = _k.forward_kinematics_into(
        _f64(model.attachment_points), _f64(model.exit_points), _f64(lengths), _f64(initial_pose),
        float(step_tolerance), float(residual_tolerance), int(max_iterations), pose)
    return ForwardKinematicsResult(pose, bool(converged), float(residual), int(iterations))


def euler_from_rotation(Q) -> np.ndarray:
    """XYZ Euler angles [phi, theta, psi] of Q = Rx Ry Rz (inverse of `rotation`, |theta| < pi/2)."""
    return _k.computed(_k.euler_from_rotation_into, 3, _f64(Q))


def quaternion_to_rotation(quat) -> np.ndarray:
    """Rotation matrix of the unit quaternion [w, x, y, z] (normalised here)."""
    return _k.computed(_k.quaternion_to_rotation_into, (3, 3), _f64(quat))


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
    return _k.computed(_k.quaternion_rate_into, 4, _f64(quat), _f64(omega))


def quaternion_step(quat, rotation_vector) -> np.ndarray:
    """exp([0, phi]/2) (x) quat: rotate the attitude by the base-frame rotation vector phi."""
    return _k.computed(_k.quaternion_step_into, 4, _f64(quat), _f64(rotation_vector))
