"""Compiled kernels of the per-sample math (numba): the ONE implementation of each equation.

`kinematics`, `dynamics` and `projection` expose the paper's equations as numpy functions; each
of them converts its arguments and calls the kernel here that implements the equation. The
systems (`systems.plant`, the controllers, `systems.trajectory_source`, `systems.friction`)
call the same kernels through a few fused per-sample kernels at the end of this module, which
only compose them: one compiled call per sample and system, no equation written twice.

Why: the arrays of a CDPR sample are tiny (8 cables, 6 DOF), where a numpy call's overhead
dwarfs its nanoseconds of arithmetic, and the 2 kHz loop makes dozens of them per sample and
system (the figures, compiled and not: benchmarks/README.md).

Conventions. Every array argument is float64 and C-contiguous (the numpy-facing wrappers
convert); outputs are written into arrays given by the caller (``*_into``), so a system can
write straight into its Drake state. No BLAS/LAPACK: products are written out, and the small
linear systems (6 x 6) use `lu_solve`, Gaussian elimination with partial pivoting (LAPACK's
dgesv algorithm, so results agree with ``np.linalg.solve`` to rounding). Floating point follows
numpy (``error_model="numpy"``: x / 0 gives inf or nan, no exception); no fast-math, so results
match the same formulas written with numpy to ~1e-15 relative (the order of a few sums differs).

``cache=True``: compiled once per machine into ``__pycache__`` (see benchmarks/README.md for the
first-call compile time); later processes load the machine code of a kernel at its first call,
in milliseconds, so a process loads only the kernels it calls (a run loads its ~20 of the 68
before its timer starts: `experiment.simulation.load_kernels`). The cache is kept valid across
files by `_cache.invalidate_stale` over `COMPILED_SOURCES`, before anything is compiled.
"""

from __future__ import annotations

import math
from pathlib import Path

import numba
import numpy as np

from . import _cache
from .layouts import (AS_GRAVITY, AS_LAMBDA0, AS_MU, AS_PERIOD, AS_UNIT_CONSISTENT, CAPSTAN_COLUMNS_SIZE,
                      CAPSTAN_MU, CAPSTAN_W, COL_A, COL_B,
                      COL_BELIEVED_CAPSTAN, COL_BELIEVED_DRUM_SIDE, COL_BELIEVED_EA, COL_INV_R, COL_KD, COL_KP, COL_L0,
                      COL_MOTOR_INERTIA, COL_R, COL_RIGID_CAPSTAN, CTRL_ESTIMATES, CTRL_FEEDFORWARD,
                      CTRL_FK_FAILURES, CTRL_POSE, CTRL_POSE_BEFORE, CTRL_WRENCH, DESIRED_ACCEL, DESIRED_POSE,
                      DESIRED_Q, DESIRED_QDOT, DESIRED_TWIST, MEASURED_ACCEL_D, MEASURED_DISTRIBUTED,
                      MEASURED_KNOWN_PAYLOAD, MEASURED_KNOWN_PAYLOAD_RATES, MEASURED_POSE_D,
                      MEASURED_Q, MEASURED_QDOT, MEASURED_QDOT_D, MEASURED_Q_D, MEASURED_TENSIONS,
                      MEASURED_TWIST_D, PLANT_DRUM_TENSIONS, PLANT_MEASURED_TENSIONS, PLANT_MOTOR_ANGLES,
                      PLANT_MOTOR_SPEEDS, PLANT_POSE, PLANT_SLACK, PLANT_STATE, PLANT_TENSIONS, PLANT_TWIST,
                      PLATFORM_STATE_SIZE, PS_GRAVITY, PS_SLACK_TOLERANCE, PS_SLIDING_SPEED, PS_THETA,
                      PS_TIME_STEP, S_COMPLIANCE, S_COMPLIANCE_INFORMATION, S_FILTERED, S_FILTERED_TENSIONS,
                      S_HOMING, S_HOMING_LENGTHS, S_HOMING_RESIDUAL, S_HOMING_TENSIONS, S_INTERNAL, S_MODEL_LAST,
                      S_MODEL_TENSIONS, S_SLIDING_SPEEDS, S_STARTED, S_TENSIONS, TH_BODY, TH_DRY, TH_VISCOUS)

#: Every source the package's compiled code depends on: the modules with kernels (a new one must
#: be added here; tests/test_kernel_cache.py checks) and `layouts`, whose part indices the
#: kernels freeze at compile time. An edit of any of them recompiles them all (`_cache`).
COMPILED_SOURCES = ("layouts", "_kernels", "_composite_kernels", "tension/_polygon", "truth/cables",
                    "truth/catenary", "workspace", "planning/path_constraints", "active_damping")
_cache.invalidate_stale(Path(__file__).parent, COMPILED_SOURCES)

_jit = numba.njit(cache=True, error_model="numpy")
_F8 = np.dtype(np.float64)


def as_f64(a) -> np.ndarray:
    """``a`` as a writable, C-contiguous float64 array: ``a`` itself when it already is one, else
    a copy. Every kernel is compiled for exactly these arrays (a read-only view of a Drake
    Context, a strided slice or an int array would each compile another specialisation)."""
    if type(a) is np.ndarray and a.dtype == _F8:
        flags = a.flags
        if flags.c_contiguous and flags.writeable:
            return a
    return np.array(a, dtype=np.float64, order="C")


def computed(kernel, shape, *args) -> np.ndarray:
    """The output of ``kernel(*args, out)`` (a ``*_into`` kernel), a new float64 array of
    ``shape``: the numpy API's functions around the kernels."""
    out = np.empty(shape)
    kernel(*args, out)
    return out


# --- small linear algebra ------------------------------------------------------------------------

@_jit
def lu_factor(A, piv):
    """In-place LU with partial pivoting (LAPACK dgetf2): A = P L U. False if a pivot is 0."""
    n = A.shape[0]
    ok = True
    for j in range(n):
        p = j
        big = abs(A[j, j])
        for i in range(j + 1, n):
            v = abs(A[i, j])
            if v > big:
                big = v
                p = i
        piv[j] = p
        if p != j:
            for k in range(n):
                t = A[j, k]
                A[j, k] = A[p, k]
                A[p, k] = t
        d = A[j, j]
        if d == 0.0:
            ok = False
            continue
        inv = 1.0 / d
        for i in range(j + 1, n):
            A[i, j] *= inv
        for i in range(j + 1, n):
            lij = A[i, j]
            if lij != 0.0:
                for k in range(j + 1, n):
                    A[i, k] -= lij * A[j, k]
    return ok


@_jit
def lu_substitute(LU, piv, B):
    """Solves A X = B in place (B (n, k)) from `lu_factor`'s LU and pivots (LAPACK dgetrs)."""
    n = LU.shape[0]
    nrhs = B.shape[1]
    for j in range(n):
        p = piv[j]
        if p != j:
            for c in range(nrhs):
                t = B[j, c]
                B[j, c] = B[p, c]
                B[p, c] = t
    for c in range(nrhs):
        for j in range(n):
            bj = B[j, c]
            if bj != 0.0:
                for i in range(j + 1, n):
                    B[i, c] -= bj * LU[i, j]
        for j in range(n - 1, -1, -1):
            if B[j, c] != 0.0:
                B[j, c] /= LU[j, j]
                bj = B[j, c]
                for i in range(j):
                    B[i, c] -= bj * LU[i, j]


@_jit
def lu_solve(A, B):
    """X with A X = B, (n, n) and (n, k); A and B are overwritten (B holds X). False if singular."""
    piv = np.empty(A.shape[0], dtype=np.int64)
    if not lu_factor(A, piv):
        return False
    lu_substitute(A, piv, B)
    return True


@_jit
def lu_solve_vector(A, b):
    """x with A x = b (b (n,), overwritten with x; A overwritten). False if singular."""
    return lu_solve(A, b.reshape((b.shape[0], 1)))


@_jit
def cross_into(a, b, out):
    """out = a x b of 3-vectors, written out by components."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@_jit
def mat3_vec_into(M, v, out):
    """out = M v (3 x 3)."""
    for i in range(3):
        out[i] = M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2]


@_jit
def skew_into(v, S):
    """S = [v]x, the cross-product matrix."""
    S[0, 0] = 0.0
    S[0, 1] = -v[2]
    S[0, 2] = v[1]
    S[1, 0] = v[2]
    S[1, 1] = 0.0
    S[1, 2] = -v[0]
    S[2, 0] = -v[1]
    S[2, 1] = v[0]
    S[2, 2] = 0.0


# --- kinematics, eq. 1-5 ---------------------------------------------------------------------------

@_jit
def rotation_into(o, Q):
    """Q(phi, theta, psi) = Rx(phi) Ry(theta) Rz(psi) (Section II-A)."""
    sf, st, sp = math.sin(o[0]), math.sin(o[1]), math.sin(o[2])
    cf, ct, cp = math.cos(o[0]), math.cos(o[1]), math.cos(o[2])
    Q[0, 0] = ct * cp
    Q[0, 1] = -ct * sp
    Q[0, 2] = st
    Q[1, 0] = cf * sp + sf * st * cp
    Q[1, 1] = cf * cp - sf * st * sp
    Q[1, 2] = -sf * ct
    Q[2, 0] = sf * sp - cf * st * cp
    Q[2, 1] = sf * cp + cf * st * sp
    Q[2, 2] = cf * ct


@_jit
def rotation_rows_into(angles, Q):
    """`rotation_into` for each row of (k, 3) Euler angles into (k, 3, 3)."""
    for k in range(angles.shape[0]):
        rotation_into(angles[k], Q[k])


@_jit
def euler_rate_matrix_into(o, S):
    """S(o) of eq. 4: omega = S(o) o_dot."""
    sf, cf = math.sin(o[0]), math.cos(o[0])
    st, ct = math.sin(o[1]), math.cos(o[1])
    S[0, 0] = 1.0
    S[0, 1] = 0.0
    S[0, 2] = st
    S[1, 0] = 0.0
    S[1, 1] = cf
    S[1, 2] = -sf * ct
    S[2, 0] = 0.0
    S[2, 1] = sf
    S[2, 2] = cf * ct


@_jit
def euler_rate_matrix_derivative_into(o, o_dot, S):
    """dS/dt (Section II-A, after eq. 4)."""
    sf, cf = math.sin(o[0]), math.cos(o[0])
    st, ct = math.sin(o[1]), math.cos(o[1])
    fd, td = o_dot[0], o_dot[1]
    S[0, 0] = 0.0
    S[0, 1] = 0.0
    S[0, 2] = ct * td
    S[1, 0] = 0.0
    S[1, 1] = -sf * fd
    S[1, 2] = -cf * fd * ct + sf * st * td
    S[2, 0] = 0.0
    S[2, 1] = cf * fd
    S[2, 2] = -sf * fd * ct - cf * st * td


@_jit
def cable_geometry_into(b, a, p, Q, qb, lengths, unit, jac):
    """Eq. 2-3: qb_i = Q b_i, l_i = ||p + Q b_i - a_i||, u_i, and J (row i = [u_i, qb_i x u_i]).

    ``b`` (m, 3) attachment points (platform frame), ``a`` (m, 3) exit points, ``p`` (3,)."""
    p0, p1, p2 = p[0], p[1], p[2]
    for i in range(b.shape[0]):
        bx, by, bz = b[i, 0], b[i, 1], b[i, 2]
        q0 = bx * Q[0, 0] + by * Q[0, 1] + bz * Q[0, 2]
        q1 = bx * Q[1, 0] + by * Q[1, 1] + bz * Q[1, 2]
        q2 = bx * Q[2, 0] + by * Q[2, 1] + bz * Q[2, 2]
        v0 = q0 + (p0 - a[i, 0])
        v1 = q1 + (p1 - a[i, 1])
        v2 = q2 + (p2 - a[i, 2])
        ln = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        u0, u1, u2 = v0 / ln, v1 / ln, v2 / ln
        qb[i, 0] = q0
        qb[i, 1] = q1
        qb[i, 2] = q2
        lengths[i] = ln
        unit[i, 0] = u0
        unit[i, 1] = u1
        unit[i, 2] = u2
        jac[i, 0] = u0
        jac[i, 1] = u1
        jac[i, 2] = u2
        jac[i, 3] = q1 * u2 - q2 * u1
        jac[i, 4] = q2 * u0 - q0 * u2
        jac[i, 5] = q0 * u1 - q1 * u0


@_jit
def cable_geometry(b, a, p, Q):
    """`cable_geometry_into` into fresh arrays: (qb, lengths, unit, jac)."""
    m = b.shape[0]
    qb = np.empty((m, 3))
    lengths = np.empty(m)
    unit = np.empty((m, 3))
    jac = np.empty((m, 6))
    cable_geometry_into(b, a, p, Q, qb, lengths, unit, jac)
    return qb, lengths, unit, jac


@_jit
def lengths_into(b, a, p, Q, lengths):
    """Eq. 2 alone: l_i = ||p + Q b_i - a_i|| (the arithmetic of `cable_geometry_into`)."""
    m = b.shape[0]
    qb = np.empty((m, 3))
    unit = np.empty((m, 3))
    jac = np.empty((m, 6))
    cable_geometry_into(b, a, p, Q, qb, lengths, unit, jac)


@_jit
def wrench_matrix_into(b, a, pose, W):
    """W = -J^T (6 x m, Section II-B) at the Euler-angle pose (eq. 2-3 via `cable_geometry_into`)."""
    m = b.shape[0]
    Q = np.empty((3, 3))
    rotation_into(pose[3:6], Q)
    jac = cable_geometry(b, a, pose[0:3], Q)[3]
    for i in range(m):
        for k in range(6):
            W[k, i] = -jac[i, k]


@_jit
def jacobian_dot_twist_into(qb, unit, lengths, twist, out):
    """J_dot x_dot of eq. 5: (|v_i|^2 - (u_i . v_i)^2) / l_i + u_i . (omega x (omega x Q b_i)),
    v_i = p_dot + omega x Q b_i; the last term as (omega . Q b_i)(u_i . omega) - |omega|^2 (u_i . Q b_i)."""
    w0, w1, w2 = twist[3], twist[4], twist[5]
    ww = w0 * w0 + w1 * w1 + w2 * w2
    for i in range(qb.shape[0]):
        b0, b1, b2 = qb[i, 0], qb[i, 1], qb[i, 2]
        u0, u1, u2 = unit[i, 0], unit[i, 1], unit[i, 2]
        v0 = (w1 * b2 - w2 * b1) + twist[0]
        v1 = (w2 * b0 - w0 * b2) + twist[1]
        v2 = (w0 * b1 - w1 * b0) + twist[2]
        uv = u0 * v0 + u1 * v1 + u2 * v2
        out[i] = ((v0 * v0 + v1 * v1 + v2 * v2 - uv * uv) / lengths[i]
                  + (b0 * w0 + b1 * w1 + b2 * w2) * (u0 * w0 + u1 * w1 + u2 * w2)
                  - ww * (u0 * b0 + u1 * b1 + u2 * b2))


@_jit
def motor_angles_into(l0, r, lengths, q):
    """Eq. 1 with the winding sign: q = (l0 - l) / r (1-D (m,) arrays)."""
    for i in range(lengths.shape[0]):
        q[i] = (l0[i] - lengths[i]) / r[i]


@_jit
def motor_angles_rows_into(l0, r, lengths, q):
    """`motor_angles_into` for each row of (k, m) arrays."""
    for k in range(lengths.shape[0]):
        motor_angles_into(l0, r, lengths[k], q[k])


@_jit
def lengths_from_motor_angles_into(l0, r, q, lengths):
    """Eq. 1 with the winding sign: l = l0 - r q (1-D (m,) arrays)."""
    for i in range(q.shape[0]):
        lengths[i] = l0[i] - r[i] * q[i]


@_jit
def lengths_from_motor_angles_rows_into(l0, r, q, lengths):
    """`lengths_from_motor_angles_into` for each row of (k, m) arrays."""
    for k in range(q.shape[0]):
        lengths_from_motor_angles_into(l0, r, q[k], lengths[k])


@_jit
def gram_into(J, N):
    """N = J^T J (6 x 6, symmetric) of an m x 6 matrix J."""
    m = J.shape[0]
    for p in range(6):
        for q in range(p, 6):
            acc = 0.0
            for i in range(m):
                acc += J[i, p] * J[i, q]
            N[p, q] = acc
            N[q, p] = acc


@_jit
def add_weighted_gram_into(J, w, scale, A):
    """A += scale J^T diag(w) J (6 x 6) of an m x 6 matrix J and m weights w."""
    m = J.shape[0]
    for p in range(6):
        for q in range(6):
            acc = 0.0
            for i in range(m):
                acc += J[i, p] * (w[i] * J[i, q])
            A[p, q] += scale * acc


@_jit
def estimated_pose_error_rows_into(b, a, r, poses, q_desired, q, out):
    """The paper's pose error estimate e_x = -J^+(x) R e_q (Section V-B; the sign of eq. 1) for
    each row of (k, 6) poses and (k, m) joint angles, into (k, 6).

    J (m x 6, eq. 3) has full column rank wherever the platform is controllable, so
    J^+ = (J^T J)^-1 J^T and e_x solves the normal equations J^T J e_x = -J^T R e_q (the
    least-squares solution of J e_x = -R e_q). A row whose J^T J is singular is NaN.
    """
    m = b.shape[0]
    Q = np.empty((3, 3))
    qb = np.empty((m, 3))
    lengths = np.empty(m)
    unit = np.empty((m, 3))
    jac = np.empty((m, 6))
    N = np.empty((6, 6))
    rhs = np.empty(6)
    for k in range(poses.shape[0]):
        rotation_into(poses[k, 3:6], Q)
        cable_geometry_into(b, a, poses[k, 0:3], Q, qb, lengths, unit, jac)
        gram_into(jac, N)
        for p in range(6):
            acc = 0.0
            for i in range(m):
                acc -= jac[i, p] * (r[i] * (q_desired[k, i] - q[k, i]))
            rhs[p] = acc
        if lu_solve_vector(N, rhs):
            out[k, :] = rhs
        else:
            out[k, :] = np.nan


@_jit
def forward_kinematics_into(b, a, lengths, initial_pose, step_tolerance, residual_tolerance,
                            max_iterations, pose):
    """Gauss-Newton forward kinematics (see `kinematics.forward_kinematics`), pose written into
    ``pose``. Returns (converged, residual, iterations)."""
    m = b.shape[0]
    for k in range(6):
        pose[k] = initial_pose[k]
    Q = np.empty((3, 3))
    S = np.empty((3, 3))
    qb = np.empty((m, 3))
    unit = np.empty((m, 3))
    jac = np.empty((m, 6))
    lg = np.empty(m)
    r = np.empty(m)
    N = np.empty((6, 6))
    g = np.empty(6)
    converged_step = False
    residual = np.inf
    iterations = 0
    for it in range(1, max_iterations + 1):
        iterations = it
        rotation_into(pose[3:6], Q)
        cable_geometry_into(b, a, pose[0:3], Q, qb, lg, unit, jac)
        euler_rate_matrix_into(pose[3:6], S)
        for i in range(m):
            r[i] = lg[i] - lengths[i]
            j3, j4, j5 = jac[i, 3], jac[i, 4], jac[i, 5]   # d l / d pose = J blkdiag(I, S(o))
            jac[i, 3] = j3 * S[0, 0] + j4 * S[1, 0] + j5 * S[2, 0]
            jac[i, 4] = j3 * S[0, 1] + j4 * S[1, 1] + j5 * S[2, 1]
            jac[i, 5] = j3 * S[0, 2] + j4 * S[1, 2] + j5 * S[2, 2]
        for p in range(6):
            acc = 0.0
            for i in range(m):
                acc += jac[i, p] * r[i]
            g[p] = acc
        gram_into(jac, N)              # the normal equations J^T J step = J^T r
        if not lu_solve_vector(N, g):   # a singular pose: report, do not raise
            break
        finite = True
        for k in range(6):
            if not math.isfinite(g[k]):
                finite = False
        if not finite:
            break
        ss = 0.0
        for k in range(6):
            pose[k] -= g[k]
            ss += g[k] * g[k]
        acc = 0.0
        for i in range(m):
            ra = r[i]
            for k in range(6):
                ra -= jac[i, k] * g[k]
            acc += ra * ra
        residual = math.sqrt(acc / m)
        if ss < step_tolerance * step_tolerance:
            converged_step = True
            break
    return converged_step and residual <= residual_tolerance, residual, iterations


@_jit
def euler_from_rotation_into(Q, out):
    """XYZ Euler angles [phi, theta, psi] of Q = Rx Ry Rz (|theta| < pi/2)."""
    out[0] = math.atan2(-Q[1, 2], Q[2, 2])
    out[1] = math.atan2(Q[0, 2], math.hypot(Q[0, 0], Q[0, 1]))
    out[2] = math.atan2(-Q[0, 1], Q[0, 0])


@_jit
def quaternion_to_rotation_into(quat, Q):
    """Rotation matrix of the unit quaternion [w, x, y, z] (normalised here)."""
    n = math.sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3])
    w, x, y, z = quat[0] / n, quat[1] / n, quat[2] / n, quat[3] / n
    Q[0, 0] = 1 - 2 * (y * y + z * z)
    Q[0, 1] = 2 * (x * y - w * z)
    Q[0, 2] = 2 * (x * z + w * y)
    Q[1, 0] = 2 * (x * y + w * z)
    Q[1, 1] = 1 - 2 * (x * x + z * z)
    Q[1, 2] = 2 * (y * z - w * x)
    Q[2, 0] = 2 * (x * z - w * y)
    Q[2, 1] = 2 * (y * z + w * x)
    Q[2, 2] = 1 - 2 * (x * x + y * y)


@_jit
def quaternion_rate_into(quat, omega, out):
    """d quat / dt = 1/2 [0, omega] (x) quat, omega in the base frame."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    a, b, c = omega[0], omega[1], omega[2]
    out[0] = 0.5 * (-a * x - b * y - c * z)
    out[1] = 0.5 * (a * w + b * z - c * y)
    out[2] = 0.5 * (b * w + c * x - a * z)
    out[3] = 0.5 * (c * w + a * y - b * x)


@_jit
def quaternion_step_into(quat, rotation_vector, out):
    """exp([0, phi]/2) (x) quat: the attitude rotated by the base-frame rotation vector phi."""
    r0, r1, r2 = rotation_vector[0], rotation_vector[1], rotation_vector[2]
    angle = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if angle < 1e-12:
        w1, x1, y1, z1 = 1.0, 0.5 * r0, 0.5 * r1, 0.5 * r2
    else:
        s = math.sin(0.5 * angle) / angle
        w1, x1, y1, z1 = math.cos(0.5 * angle), s * r0, s * r1, s * r2
    w2, x2, y2, z2 = quat[0], quat[1], quat[2], quat[3]
    o0 = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    o1 = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    o2 = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    o3 = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    n = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2 + o3 * o3)
    out[0] = o0 / n
    out[1] = o1 / n
    out[2] = o2 / n
    out[3] = o3 / n


# --- dynamics, eq. 6-8, 10, 15-17, 21-30 ----------------------------------------------------------

@_jit
def inertia_from_h_into(h, H):
    """H of eq. 22 from h = [h_xx h_yy h_zz h_xy h_xz h_yz] (products of inertia off-diagonal)."""
    H[0, 0] = h[0]
    H[0, 1] = -h[3]
    H[0, 2] = -h[4]
    H[1, 0] = -h[3]
    H[1, 1] = h[1]
    H[1, 2] = -h[5]
    H[2, 0] = -h[4]
    H[2, 1] = -h[5]
    H[2, 2] = h[2]


@_jit
def h_from_inertia_into(H, h):
    """Inverse of `inertia_from_h_into`: h = [H_xx, H_yy, H_zz, -H_xy, -H_xz, -H_yz]."""
    h[0] = H[0, 0]
    h[1] = H[1, 1]
    h[2] = H[2, 2]
    h[3] = -H[0, 1]
    h[4] = -H[0, 2]
    h[5] = -H[1, 2]


@_jit
def to_base_frame_into(theta_body, Q, out):
    """theta_x of eq. 23 in the base frame: m d = Q (m c), H = Q I_P Q^T."""
    Ip = np.empty((3, 3))
    inertia_from_h_into(theta_body[4:10], Ip)
    T = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            T[i, j] = Q[i, 0] * Ip[0, j] + Q[i, 1] * Ip[1, j] + Q[i, 2] * Ip[2, j]
    H = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            H[i, j] = T[i, 0] * Q[j, 0] + T[i, 1] * Q[j, 1] + T[i, 2] * Q[j, 2]
    out[0] = theta_body[0]
    mat3_vec_into(Q, theta_body[1:4], out[1:4])
    h_from_inertia_into(H, out[4:10])


@_jit
def mass_matrix_into(theta, M):
    """M(x) of eq. 7: [[m I, -[m d]x], [[m d]x, H]]."""
    for i in range(3):
        for j in range(3):
            M[i, j] = theta[0] if i == j else 0.0
    S = np.empty((3, 3))
    skew_into(theta[1:4], S)
    for i in range(3):
        for j in range(3):
            M[i, 3 + j] = -S[i, j]
            M[3 + i, j] = S[i, j]
    inertia_from_h_into(theta[4:10], M[3:6, 3:6])


@_jit
def coriolis_wrench_into(theta, twist, reference_twist, out):
    """C(x, x_dot) x_r (docs/theory/dynamics.md (D2)): force -(omega x m d) x omega_r, torque
    (1/2)(omega x H omega_r - H (omega x omega_r) + omega_r x H omega). With x_r = x_dot it is
    exactly eq. 8, [omega x (omega x m d); omega x H omega] (the two forms agree bitwise)."""
    w = twist[3:6]
    wr = reference_twist[3:6]
    H = np.empty((3, 3))
    inertia_from_h_into(theta[4:10], H)
    c = np.empty(3)
    d = np.empty(3)
    e = np.empty(3)
    cross_into(w, theta[1:4], c)
    cross_into(c, wr, d)
    out[0] = -d[0]
    out[1] = -d[1]
    out[2] = -d[2]
    mat3_vec_into(H, wr, c)
    cross_into(w, c, d)          # omega x H omega_r
    cross_into(w, wr, c)
    mat3_vec_into(H, c, e)       # H (omega x omega_r)
    mat3_vec_into(H, w, c)
    f = np.empty(3)
    cross_into(wr, c, f)         # omega_r x H omega
    for k in range(3):
        out[3 + k] = 0.5 * (d[k] - e[k] + f[k])


@_jit
def gravity_wrench_into(theta, gravity, out):
    """f_g = m g [0 0 -1 -v u 0]^T of Section II-B (gravity wrench at P)."""
    out[0] = 0.0
    out[1] = 0.0
    out[2] = -gravity * theta[0]
    out[3] = -gravity * theta[2]
    out[4] = gravity * theta[1]
    out[5] = 0.0


@_jit
def inverse_dynamics_into(theta, twist, twist_dot, reference_twist, gravity, out):
    """Left-hand side of eq. 6 (eq. 30 with x_r): M x_ddot + C(x, x_dot) x_r - f_g."""
    M = np.empty((6, 6))
    mass_matrix_into(theta, M)
    c = np.empty(6)
    coriolis_wrench_into(theta, twist, reference_twist, c)
    fg = np.empty(6)
    gravity_wrench_into(theta, gravity, fg)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += M[i, j] * twist_dot[j]
        out[i] = acc + c[i] - fg[i]


@_jit
def h_map_into(v, L):
    """L(v), 3 x 6, with H v = L(v) h for h ordered as in eq. 23 (eq. 24-25)."""
    L[:, :] = 0.0
    L[0, 0], L[1, 1], L[2, 2] = v[0], v[1], v[2]
    L[0, 3], L[0, 4] = -v[1], -v[2]
    L[1, 3], L[1, 5] = -v[0], -v[2]
    L[2, 4], L[2, 5] = -v[0], -v[1]


@_jit
def platform_regressor_into(twist, twist_dot, reference_twist, gravity, Y):
    """The 6 x 10 regressor of eq. 21-29 (see `dynamics.platform_regressor`):
    Y theta_x = M x_ddot + C(x, x_dot) x_r - f_g. Columns: eq. 24 (acceleration), 26-28
    (velocity, A(w) = w w^T - |w|^2 I, the corrected eq. 27) and 29 (gravity)."""
    w = twist[3:6]
    wr = reference_twist[3:6]
    pdd = twist_dot[0:3]
    wd = twist_dot[3:6]
    sw = np.empty((3, 3))
    swr = np.empty((3, 3))
    skew_into(w, sw)
    skew_into(wr, swr)
    for i in range(6):
        for j in range(10):
            Y[i, j] = 0.0
    Y[0, 0] = pdd[0]
    Y[1, 0] = pdd[1]
    Y[2, 0] = pdd[2] + gravity
    swd = np.empty((3, 3))
    skew_into(wd, swd)
    spdd = np.empty((3, 3))
    skew_into(pdd, spdd)
    for i in range(3):
        for j in range(3):
            Y[i, 1 + j] = swd[i, j] + (swr[i, 0] * sw[0, j] + swr[i, 1] * sw[1, j] + swr[i, 2] * sw[2, j])
            Y[3 + i, 1 + j] = -spdd[i, j]
    Y[3, 2] += gravity
    Y[4, 1] -= gravity
    Lwd = np.empty((3, 6))
    Lwr = np.empty((3, 6))
    Lw = np.empty((3, 6))
    Lc = np.empty((3, 6))
    c = np.empty(3)
    h_map_into(wd, Lwd)
    h_map_into(wr, Lwr)
    h_map_into(w, Lw)
    cross_into(w, wr, c)
    h_map_into(c, Lc)
    for i in range(3):
        for j in range(6):
            a = sw[i, 0] * Lwr[0, j] + sw[i, 1] * Lwr[1, j] + sw[i, 2] * Lwr[2, j]
            b = swr[i, 0] * Lw[0, j] + swr[i, 1] * Lw[1, j] + swr[i, 2] * Lw[2, j]
            Y[3 + i, 4 + j] = Lwd[i, j] + 0.5 * (a - Lc[i, j] + b)


@_jit
def friction_torque_into(qdot, viscous, dry, mu, out):
    """Winch friction of eq. 10: F_v q_dot + F_s tanh(mu q_dot)."""
    for i in range(qdot.shape[0]):
        out[i] = viscous[i] * qdot[i] + dry[i] * math.tanh(mu * qdot[i])


@_jit
def friction_slope_into(qdot, viscous, dry, mu, out):
    """d(friction)/d(q_dot) of eq. 10: F_v + F_s mu (1 - tanh^2(mu q_dot))."""
    for i in range(qdot.shape[0]):
        th = math.tanh(mu * qdot[i])
        out[i] = viscous[i] + dry[i] * mu * (1.0 - th * th)


@_jit
def friction_into(qdot, viscous, dry, mu, out):
    """[tau_f; d tau_f / d q_dot] (2m) of eq. 10 in one call (`systems.friction`):
    `friction_torque_into` and `friction_slope_into`."""
    m = qdot.shape[0]
    friction_torque_into(qdot, viscous, dry, mu, out[:m])
    friction_slope_into(qdot, viscous, dry, mu, out[m:])


@_jit
def theta_row(part, m):
    """The first row in theta of the part ``part`` (`layouts.TH_DRY` ..., (rows per cable, fixed
    rows)) with m cables: `layouts.theta_layout`'s offsets."""
    return part[0] * m + part[1]


@_jit
def friction_row(j, m):
    """The row in theta of the estimate that column j of Y_q (eq. 16: the dry friction's m
    columns, then the viscous friction's) multiplies."""
    return theta_row(TH_DRY, m) + j if j < m else theta_row(TH_VISCOUS, m) + j - m


@_jit
def friction_regressor_into(qdot, mu, Y):
    """Y_q of eq. 16, m x 2m: [diag tanh(mu q_dot), diag q_dot], so Y_q theta_q = eq. 15."""
    m = qdot.shape[0]
    for i in range(m):
        for j in range(2 * m):
            Y[i, j] = 0.0
        Y[i, i] = math.tanh(mu * qdot[i])
        Y[i, m + i] = qdot[i]


# --- Khalil's smooth projection, eq. 19 and 31 -----------------------------------------------------

@_jit
def projected_rate_into(theta, phi, gamma, lower, upper, delta, out):
    """theta_dot of Khalil's smooth projection (eq. 19, 31; docs/theory/projection.md (K1))."""
    for i in range(theta.shape[0]):
        t, f = theta[i], phi[i]
        rate = gamma[i] * f
        if t >= upper[i] and f > 0:
            scale = 1.0 + (upper[i] - t) / delta[i]
        elif t <= lower[i] and f < 0:
            scale = 1.0 + (t - lower[i]) / delta[i]
        else:
            scale = 1.0
        out[i] = rate * scale


@_jit
def projected_step_into(theta, phi, gamma, lower, upper, delta, dt, out):
    """Explicit Euler step of eq. 19 / 31, clamped to [a - delta, b + delta] (`projection`)."""
    projected_rate_into(theta, phi, gamma, lower, upper, delta, out)
    for i in range(theta.shape[0]):
        x = theta[i] + dt * out[i]
        lo = lower[i] - delta[i]
        hi = upper[i] + delta[i]
        x = lo if x < lo else x      # np.maximum / np.minimum for the finite values used here
        out[i] = hi if x > hi else x


# --- drawing-point friction and tension sensors (`cables`, `tension_sensors`) -------------------

@_jit
def wrap_angle(w0, w1, w2, u0, u1, u2):
    """beta = pi - acos(w . u): the angle a cable turns through at its drawing point, w the unit
    direction toward its winch, u toward its attachment point (`cables`)."""
    d = w0 * u0 + w1 * u1 + w2 * u2
    d = 1.0 if d > 1.0 else (-1.0 if d < -1.0 else d)
    return math.pi - math.acos(d)


@_jit
def capstan_into(w, mu, r, v0, unit, qdot, ratio, slope):
    """The capstan law at each drawing point (`cables`): ratio_i = t_drum,i / t_i =
    exp(mu_i beta_i sigma_i), sigma_i = tanh(r_i q_dot_i / v0), and slope_i = d ratio_i / d q_dot_i;
    exactly 1 and 0 where mu_i = 0."""
    for i in range(unit.shape[0]):
        if mu[i] == 0.0:
            ratio[i] = 1.0
            slope[i] = 0.0
            continue
        beta = wrap_angle(w[i, 0], w[i, 1], w[i, 2], unit[i, 0], unit[i, 1], unit[i, 2])
        sig = math.tanh(r[i] * qdot[i] / v0)
        e = math.exp(mu[i] * beta * sig)
        ratio[i] = e
        slope[i] = e * mu[i] * beta * (1.0 - sig * sig) * r[i] / v0


@_jit
def _mix(z):
    """SplitMix64's finaliser: a bijective avalanche of a 64-bit integer."""
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@_jit
def standard_normal(seed, sample, index):
    """n ~ N(0, 1) as a function of three integers alone (`tension_sensors`): SplitMix64 of
    (seed, sample, index), then Box-Muller of two uniforms."""
    key = _mix(_mix(np.uint64(seed)) ^ np.uint64(sample))
    key = _mix(key ^ np.uint64(2 * index))
    other = _mix(key ^ np.uint64(0x632BE59BD9B4E019))
    u1 = (float(key >> np.uint64(11)) + 1.0) * 2.0 ** -53     # in (0, 1]
    u2 = float(other >> np.uint64(11)) * 2.0 ** -53           # in [0, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@_jit
def tension_sensors_into(sensor, sample, platform, drum, out):
    """The force sensors' readings of plant sample ``sample`` (`tension_sensors`) into ``out``:
    quantum floor((t + bias + std n) / quantum + 1/2), t the platform- or drum-side tension.
    ``sensor`` = [at drum (1) or platform (0), std, quantum, seed, bias (m)]."""
    at_drum = sensor[0] != 0.0
    std, quantum, seed = sensor[1], sensor[2], int(sensor[3])
    for i in range(out.shape[0]):
        t = (drum[i] if at_drum else platform[i]) + sensor[4 + i]
        if std != 0.0:
            t += std * standard_normal(seed, sample, i)
        if quantum != 0.0:
            t = quantum * math.floor(t / quantum + 0.5)
        out[i] = t


@_jit
def encoder_shift_into(measured, quantum, register):
    """One sample of the delayed, noise-free encoders (`systems.sensors`): the register (the last
    k readings [q; q_dot], oldest first) moves up one reading and takes the new one last, q
    rounded to the quantum (half to even, as ``np.round``; no rounding if quantum = 0)."""
    size = measured.shape[0]
    m = size // 2
    n = register.shape[0]
    for j in range(n - size):
        register[j] = register[j + size]
    for i in range(m):
        q = measured[i]
        register[n - size + i] = quantum * np.round(q / quantum) if quantum != 0.0 else q
        register[n - size + m + i] = measured[m + i]


# --- fused per-sample kernels of the systems -------------------------------------------------------

@_jit
def _part(v, rows, field, size):
    """The ``size`` rows of part ``field`` of the stacked vector ``v`` (a view): ``rows`` holds
    the first row of each part (`layouts.Layout.offsets`)."""
    start = rows[field]
    return v[start:start + size]


@_jit
def plant_linear_system_into(cables, settings, theta_body, x, tau, tau_f, external, A, rhs):
    """A x_ddot = rhs of `systems.plant` (eq. 6-10 with rigid cables, module docstring there):
    A = M + JR^T (I_m / e) JR, rhs = -JR^T ((tau - tau_f + I_m R^-1 J_dot x_dot) / e) - C x_dot
    + f_g + f_ext, JR = R^-1 J, at the state x = [p, quaternion, p_dot, omega], with e the
    capstan ratios t_drum / t of the drawing points (eq. 10 with t_drum = e t; the capstan
    columns [w (3), mu] of ``cables`` (`layouts.RIGID_CABLES`), `capstan_into`; e = 1 exactly
    where mu = 0); ``settings`` per `layouts.PLANT_SETTINGS`. Returns (JR, J_dot x_dot, e,
    d e / d q_dot)."""
    m = cables.shape[0]
    b, a = cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3]
    inv_r, im = cables[:, COL_INV_R], cables[:, COL_MOTOR_INERTIA]
    capstan = cables[:, COL_RIGID_CAPSTAN:COL_RIGID_CAPSTAN + CAPSTAN_COLUMNS_SIZE]
    JR = np.empty((m, 6))
    jdx = np.empty(m)
    ratio = np.empty(m)
    ratio_slope = np.empty(m)
    Q = np.empty((3, 3))
    quaternion_to_rotation_into(x[3:7], Q)
    qb = np.empty((m, 3))
    lengths = np.empty(m)
    unit = np.empty((m, 3))
    cable_geometry_into(b, a, x[0:3], Q, qb, lengths, unit, JR)
    twist = x[7:13]
    jacobian_dot_twist_into(qb, unit, lengths, twist, jdx)
    theta = np.empty(10)
    to_base_frame_into(theta_body, Q, theta)
    mass_matrix_into(theta, A)
    c = np.empty(6)
    coriolis_wrench_into(theta, twist, twist, c)
    fg = np.empty(6)
    gravity_wrench_into(theta, settings[PS_GRAVITY], fg)
    drive = np.empty(m)
    qdot = np.empty(m)
    weight = np.empty(m)
    for i in range(m):
        for k in range(6):
            JR[i, k] *= inv_r[i]
        acc = 0.0
        for k in range(6):
            acc += JR[i, k] * twist[k]
        qdot[i] = -acc
    capstan_into(capstan[:, CAPSTAN_W:CAPSTAN_W + 3], capstan[:, CAPSTAN_MU], 1.0 / inv_r, settings[PS_SLIDING_SPEED],
                 unit, qdot, ratio, ratio_slope)
    for i in range(m):
        drive[i] = (tau[i] - tau_f[i] + im[i] * inv_r[i] * jdx[i]) / ratio[i]
        weight[i] = im[i] / ratio[i]
    for p in range(6):
        acc = 0.0
        for i in range(m):
            acc += JR[i, p] * drive[i]
        rhs[p] = -acc - c[p] + fg[p] + external[p]
    add_weighted_gram_into(JR, weight, 1.0, A)     # the motor inertia seen by the platform
    return JR, jdx, ratio, ratio_slope


@_jit
def plant_tensions_into(inv_r, im, ratio, tau, tau_free, JR, jdx, acceleration, out):
    """Eq. 10 solved for the platform-side t: R^-1 (tau - tau_f - I_m q_ddot) / e,
    q_ddot = -(JR x_ddot + R^-1 J_dot x_dot), e the capstan ratio (t_drum = e t)."""
    for i in range(JR.shape[0]):
        acc = 0.0
        for k in range(6):
            acc += JR[i, k] * acceleration[k]
        qdd = -(acc + inv_r[i] * jdx[i])
        out[i] = inv_r[i] * (tau[i] - tau_free[i] - im[i] * qdd) / ratio[i]


@_jit
def plant_acceleration_into(cables, settings, theta_body, x, tau, tau_f, external, xdd, tensions):
    """The continuous plant: x_ddot = A^-1 rhs and the platform-side tensions it implies (the
    capstan ratio explicit; the arguments of `plant_linear_system_into`). False if A is singular."""
    A = np.empty((6, 6))
    JR, jdx, ratio, _ = plant_linear_system_into(cables, settings, theta_body, x, tau, tau_f, external, A, xdd)
    ok = lu_solve_vector(A, xdd)
    plant_tensions_into(cables[:, COL_INV_R], cables[:, COL_MOTOR_INERTIA], ratio, tau, tau_f, JR, jdx, xdd,
                        tensions)
    return ok


@_jit
def plant_outputs_into(b, a, l0, r, inv_r, x, q, qdot, pose):
    """The plant's encoder and pose outputs at state x: q (eq. 1-2), q_dot = -R^-1 J twist
    (eq. 3), pose [p, XYZ Euler angles of the quaternion]."""
    m = b.shape[0]
    Q = np.empty((3, 3))
    quaternion_to_rotation_into(x[3:7], Q)
    _, lengths, _, jac = cable_geometry(b, a, x[0:3], Q)
    motor_angles_into(l0, r, lengths, q)
    for i in range(m):
        acc = 0.0
        for k in range(6):
            acc += jac[i, k] * x[7 + k]
        qdot[i] = -inv_r[i] * acc
    pose[0] = x[0]
    pose[1] = x[1]
    pose[2] = x[2]
    euler_from_rotation_into(Q, pose[3:6])


@_jit
def plant_step_into(cables, settings, sensor, sample, rows, payload, tau, friction, external, s):
    """One discrete plant step (`systems.plant`) of the platform with parameters theta_platform
    + payload (eq. 23, body frame): implicit in velocity for the winch friction ``friction`` =
    [tau_f; slope] (2m, linearised with the slope) and for the capstan ratio's dependence on
    q_dot (linearised at the last step's tension), trapezoidal in position, on the stacked plant
    state ``s`` with parts x (13), t, q, q_dot (m each), pose (6), twist (6), slack count (1),
    t_drum, measured t (m each) starting at the rows ``rows``
    (`layouts.plant_layout(m).offsets(layouts.PLANT_FIELDS)`). Overwrites x with the new state
    and writes the tensions of the step (platform side t, drum side e t, the sensors' reading
    of plant sample ``sample``: `tension_sensors_into` with ``sensor``) and the outputs at the
    new state (q, q_dot, pose, twist, count of tensions not >= the slack tolerance, NaN
    included). Returns False (and leaves s unchanged) if the new state is not finite or the
    step's matrix is singular.

    ``cables`` (m, 14) per `layouts.RIGID_CABLES` (w, mu: `capstan_into`); ``settings`` per
    `layouts.PLANT_SETTINGS`."""
    m = cables.shape[0]
    b, a = cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3]
    l0, r, inv_r, im = cables[:, COL_L0], cables[:, COL_R], cables[:, COL_INV_R], cables[:, COL_MOTOR_INERTIA]
    h, slack_tolerance = settings[PS_TIME_STEP], settings[PS_SLACK_TOLERANCE]
    theta_platform = settings[PS_THETA:PS_THETA + 10]
    x = _part(s, rows, PLANT_STATE, PLATFORM_STATE_SIZE)
    tensions = _part(s, rows, PLANT_TENSIONS, m)
    q = _part(s, rows, PLANT_MOTOR_ANGLES, m)
    qdot = _part(s, rows, PLANT_MOTOR_SPEEDS, m)
    pose = _part(s, rows, PLANT_POSE, 6)
    twist = _part(s, rows, PLANT_TWIST, 6)
    slack = _part(s, rows, PLANT_SLACK, 1)
    tau_f = friction[:m]
    theta_body = np.empty(10)
    for k in range(10):
        theta_body[k] = theta_platform[k] + payload[k]
    A = np.empty((6, 6))
    dv = np.empty(6)
    JR, jdx, ratio, ratio_slope = plant_linear_system_into(cables, settings, theta_body, x, tau, tau_f, external,
                                                           A, dv)
    for p in range(6):
        dv[p] *= h
    slope = friction[m:].copy()    # d (tau_f + r e t) / d q_dot, t held at the last step's
    for i in range(m):
        if ratio_slope[i] != 0.0:
            slope[i] += r[i] * tensions[i] * ratio_slope[i]
    weight = np.empty(m)
    for i in range(m):
        weight[i] = slope[i] / ratio[i]
    add_weighted_gram_into(JR, weight, h, A)    # the implicit terms
    ok = lu_solve_vector(A, dv)
    x_new = np.empty(13)
    mid = np.empty(6)
    for k in range(6):
        v = x[7 + k] + dv[k]
        mid[k] = 0.5 * (x[7 + k] + v)
        x_new[7 + k] = v
    for k in range(3):
        x_new[k] = x[k] + h * mid[k]
        mid[3 + k] *= h
    quaternion_step_into(x[3:7], mid[3:6], x_new[3:7])
    for k in range(13):
        if not math.isfinite(x_new[k]):
            ok = False
    if not ok:
        return False
    tau_free = np.empty(m)       # friction at the end of the step, as the implicit step used it
    for i in range(m):
        acc = 0.0
        for k in range(6):
            acc += JR[i, k] * dv[k]
        tau_free[i] = tau_f[i] + slope[i] * -acc
    for k in range(6):
        dv[k] /= h
    plant_tensions_into(inv_r, im, ratio, tau, tau_free, JR, jdx, dv, tensions)
    drum = _part(s, rows, PLANT_DRUM_TENSIONS, m)
    for i in range(m):
        drum[i] = ratio[i] * tensions[i]
    tension_sensors_into(sensor, sample, tensions, drum, _part(s, rows, PLANT_MEASURED_TENSIONS, m))
    for k in range(13):
        x[k] = x_new[k]
    plant_outputs_into(b, a, l0, r, inv_r, x, q, qdot, pose)
    for k in range(6):
        twist[k] = x[7 + k]
    count = 0
    for i in range(m):
        if not tensions[i] >= slack_tolerance:   # NaN counts as slack
            count += 1
    slack[0] = count
    return True


@_jit
def minimum_jerk(tau):
    """s, ds/dtau, d2s/dtau2 of s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (`trajectory.minimum_jerk`),
    tau clamped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
            t2 * (30.0 + tau * (-60.0 + 30.0 * tau)),
            tau * (60.0 + tau * (-180.0 + 120.0 * tau)))


@_jit
def trajectory_into(times, starts, deltas, rotates, t, pose, twist, accel):
    """x_d, twist_d, twist_dot_d at t of `trajectory.Trajectory` (eq. 4): the quintic segment k
    with times[k] <= t < times[k + 1] (the end poses held outside), omega = S(o) o_dot and
    omega_dot = S_dot o_dot + S o_ddot. ``starts`` has one row more than ``deltas``: the last
    waypoint's pose. Segment search by bisection, as `bisect.bisect_right`."""
    n = deltas.shape[0]
    lo, hi = 0, n + 1
    while lo < hi:
        mid = (lo + hi) // 2
        if t < times[mid]:
            hi = mid
        else:
            lo = mid + 1
    k = lo - 1
    if k < 0 or k >= n:
        row = 0 if k < 0 else n
        for i in range(6):
            pose[i] = starts[row, i]
            twist[i] = 0.0
            accel[i] = 0.0
        return
    duration = times[k + 1] - times[k]
    s, ds, dds = minimum_jerk((t - times[k]) / duration)
    v = ds / duration
    w = dds / (duration * duration)
    for i in range(6):
        d = deltas[k, i]
        pose[i] = starts[k, i] + s * d
        twist[i] = v * d
        accel[i] = w * d
    if rotates[k]:
        S = np.empty((3, 3))
        Sd = np.empty((3, 3))
        o_dot = twist[3:6].copy()
        o_ddot = accel[3:6].copy()
        euler_rate_matrix_into(pose[3:6], S)
        euler_rate_matrix_derivative_into(pose[3:6], o_dot, Sd)
        for i in range(3):
            twist[3 + i] = S[i, 0] * o_dot[0] + S[i, 1] * o_dot[1] + S[i, 2] * o_dot[2]
            accel[3 + i] = (Sd[i, 0] * o_dot[0] + Sd[i, 1] * o_dot[1] + Sd[i, 2] * o_dot[2]) + \
                (S[i, 0] * o_ddot[0] + S[i, 1] * o_ddot[1] + S[i, 2] * o_ddot[2])


@_jit
def desired_into(times, starts, deltas, rotates, t, b, a, l0, r, rows, out):
    """`systems.trajectory_source`: out = [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d] at t
    (`trajectory_into`, then `joint_references_into`; parts at ``rows``)."""
    pose = np.empty(6)
    twist = np.empty(6)
    accel = np.empty(6)
    trajectory_into(times, starts, deltas, rotates, t, pose, twist, accel)
    joint_references_into(b, a, l0, r, pose, twist, accel, rows, out)


@_jit
def joint_references_into(b, a, l0, r, pose, twist, accel, rows, out):
    """`systems.trajectory_source`: out = [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d] with
    q_d = (l0 - l(x_d)) / r (eq. 1-2) and q_dot_d = -J(x_d) x_dot_d / r (eq. 3); the parts
    start at ``rows`` (`layouts.desired_layout(m).offsets(layouts.DESIRED_FIELDS)`)."""
    m = b.shape[0]
    Q = np.empty((3, 3))
    rotation_into(pose[3:6], Q)
    _, lengths, _, jac = cable_geometry(b, a, pose[0:3], Q)
    pose_d = _part(out, rows, DESIRED_POSE, 6)
    twist_d = _part(out, rows, DESIRED_TWIST, 6)
    accel_d = _part(out, rows, DESIRED_ACCEL, 6)
    qdot_d = _part(out, rows, DESIRED_QDOT, m)
    for k in range(6):
        pose_d[k] = pose[k]
        twist_d[k] = twist[k]
        accel_d[k] = accel[k]
    motor_angles_into(l0, r, lengths, _part(out, rows, DESIRED_Q, m))
    for i in range(m):
        acc = 0.0
        for k in range(6):
            acc += jac[i, k] * twist[k]
        qdot_d[i] = -acc / r[i]


@_jit
def winch_inertia_torque_into(b, a, r, motor_inertia, pose, twist, accel, tau):
    """Adds the winch inertia's torque I_m q_ddot to ``tau`` (eq. 10 with I_m kept; (F1)-(F2) of
    `systems.feedforward`): q_ddot = -(J(x) x_ddot + J_dot(x, x_dot) x_dot) / r, eq. 3 and 5
    differentiated with l = l0 - r q, at the given pose, twist and acceleration (the desired
    ones: q_ddot_d, as q_d and q_dot_d are the references' own, `joint_references_into`)."""
    m = b.shape[0]
    Q = np.empty((3, 3))
    rotation_into(pose[3:6], Q)
    qb, lengths, unit, jac = cable_geometry(b, a, pose[0:3], Q)
    jdot = np.empty(m)
    jacobian_dot_twist_into(qb, unit, lengths, twist, jdot)
    for i in range(m):
        acc = jdot[i]
        for k in range(6):
            acc += jac[i, k] * accel[k]
        tau[i] -= motor_inertia[i] * acc / r[i]


@_jit
def add_winch_inertia_into(cables, motor_inertia, inputs, measured, tau):
    """`winch_inertia_torque_into` at the desired pose, twist and acceleration of the stacked
    controller input ``measured`` (offsets ``inputs`` starting with `layouts.MEASURED_FIELDS`'),
    when some believed ``motor_inertia`` is not 0 (all 0: the paper's law, ``tau`` untouched)."""
    m = cables.shape[0]
    for i in range(m):
        if motor_inertia[i] != 0.0:
            winch_inertia_torque_into(cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3], cables[:, COL_R],
                                      motor_inertia, _part(measured, inputs, MEASURED_POSE_D, 6),
                                      _part(measured, inputs, MEASURED_TWIST_D, 6),
                                      _part(measured, inputs, MEASURED_ACCEL_D, 6), tau)
            return


# --- tension distribution (`_polygon.partition_into`) ---------------------------------------------

@_jit
def partition_solve_into(W, f, cols, a, b, xt, gram):
    """The partition basis of the polygon TD (`_polygon.partition_into`): X = W1^-1 [f, W_a, W_b]
    with W1 the columns ``cols`` of W (one n x n solve, three right-hand sides); writes
    xt = X^T (3, n) and gram = X^T X (3, 3). False if W1 is singular."""
    n = W.shape[0]
    A = np.empty((n, n))
    B = np.empty((n, 3))
    for i in range(n):
        for k in range(n):
            A[i, k] = W[i, cols[k]]
        B[i, 0] = f[i]
        B[i, 1] = W[i, a]
        B[i, 2] = W[i, b]
    if not lu_solve(A, B):
        return False
    for c in range(3):
        for i in range(n):
            xt[c, i] = B[i, c]
    for p in range(3):
        for q in range(3):
            acc = 0.0
            for i in range(n):
                acc += B[i, p] * B[i, q]
            gram[p, q] = acc
    return True


# --- controllers (systems.controller, feedforward, adaptive) ---------------------------------------

@_jit
def measure_into(cables, q, fk, pose, before):
    """The controllers' pose estimate (`CdprController.measure`): `measure_lengths_into` of the
    encoder lengths l0 - r q (eq. 1-2) of the constants ``cables`` (`layouts.CONTROLLER_CABLES`)."""
    lfk = np.empty(q.shape[0])
    lengths_from_motor_angles_into(cables[:, COL_L0], cables[:, COL_R], q, lfk)
    return measure_lengths_into(cables, lfk, fk, pose, before)


@_jit
def measure_lengths_into(cables, chords, fk, pose, before):
    """Forward kinematics of the cable lengths ``chords`` (eq. 2) warm-started at 2 pose - before
    (the extrapolation of the last two estimates), ``fk`` = (step tolerance, residual tolerance,
    max iterations); ``before`` <- the last estimate, ``pose`` <- the new one (kept when FK does
    not converge). Returns (converged, the cable geometry (Q, qb, l, u, J) at the estimate)."""
    b, a = cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3]
    m = b.shape[0]
    Q, qb, lengths, unit, jac = np.empty((3, 3)), np.empty((m, 3)), np.empty(m), np.empty((m, 3)), np.empty((m, 6))
    guess = np.empty(6)
    for k in range(6):
        guess[k] = 2.0 * pose[k] - before[k]
    new = np.empty(6)
    converged, _, _ = forward_kinematics_into(b, a, chords, guess, fk[0], fk[1], int(fk[2]), new)
    for k in range(6):
        before[k] = pose[k]
        if converged:
            pose[k] = new[k]
    rotation_into(pose[3:6], Q)
    cable_geometry_into(b, a, pose[0:3], Q, qb, lengths, unit, jac)
    return converged, Q, qb, lengths, unit, jac


@_jit
def pinv_r_into(jac, r, out):
    """-J^+ R (6 x m), J^+ = (J^T J)^-1 J^T for a full-rank m x 6 J: e_x = -J^+ R e_q (Section
    V-B with the winding sign of eq. 1). False if J^T J is singular."""
    m = jac.shape[0]
    N = np.empty((6, 6))
    gram_into(jac, N)
    for p in range(6):
        for i in range(m):
            out[p, i] = jac[i, p] * r[i]
    ok = lu_solve(N, out)
    for p in range(6):
        for i in range(m):
            out[p, i] = -out[p, i]
    return ok


@_jit
def mat_vec_into(A, v, out):
    """out = A v (any (k, n) matrix)."""
    for p in range(A.shape[0]):
        acc = 0.0
        for i in range(A.shape[1]):
            acc += A[p, i] * v[i]
        out[p] = acc


@_jit
def pd_wrench_into(jac, inv_r, kp, kd, e_q, edot_q, out):
    """f_PD = W R^-1 (K_p e_q + K_d e_q_dot) with W = -J^T, eq. 12."""
    m = jac.shape[0]
    v = np.empty(m)
    for i in range(m):
        v[i] = inv_r[i] * (kp[i] * e_q[i] + kd[i] * edot_q[i])
    for k in range(6):
        acc = 0.0
        for i in range(m):
            acc += -jac[i, k] * v[i]
        out[k] = acc


@_jit
def adaptive_law_into(to_x, r, e_q, edot_q, qdot, references, theta, settings, f_ff, tau_ff, phi):
    """The dual-space adaptive feedforward and adaptation direction (Fig. 4, eq. 14-30; see
    `systems.adaptive.DualSpaceAdaptive`): lambda = lambda0 / (1 + |e_q|), s_q = e_q_dot +
    lambda e_q, q_dot_r = q_dot_d + lambda e_q (eq. 18), x_dot_r = x_dot_d + lambda e_x,
    x_ddot_r = x_ddot_d + lambda e_x_dot (eq. 30) with e_x = -J^+ R e_q (``to_x`` = -J^+ R);
    tau_ff = Y_q(q_dot_r) theta_q, f_ff = Y_x(x_dot, x_ddot_r, x_dot_r) theta_x, and
    phi = [Y_q^T s_q; Y_x^T s_x], s_x = -J^+ R s_q (unit-consistent) or -J^+ s_q (as printed).
    ``references`` = (q_dot_d, x_dot_d, x_ddot_d); ``settings`` per `layouts.ADAPTIVE_SETTINGS`."""
    m = e_q.shape[0]
    qdot_d, twist_d, accel_d = references
    lambda0, mu, gravity = settings[AS_LAMBDA0], settings[AS_MU], settings[AS_GRAVITY]
    unit_consistent = settings[AS_UNIT_CONSISTENT] != 0.0
    ee = 0.0
    for i in range(m):
        ee += e_q[i] * e_q[i]
    lam = lambda0 / (1.0 + math.sqrt(ee))
    s_q = np.empty(m)
    qdot_r = np.empty(m)
    for i in range(m):
        s_q[i] = edot_q[i] + lam * e_q[i]
        qdot_r[i] = qdot_d[i] + lam * e_q[i]
    twist = np.empty(6)
    e_x = np.empty(6)
    edot_x = np.empty(6)
    s_x = np.empty(6)
    mat_vec_into(to_x, qdot, twist)
    mat_vec_into(to_x, e_q, e_x)
    mat_vec_into(to_x, edot_q, edot_x)
    if unit_consistent:
        mat_vec_into(to_x, s_q, s_x)
    else:
        for k in range(6):
            acc = 0.0
            for i in range(m):
                acc += to_x[k, i] * (1.0 / r[i]) * s_q[i]
            s_x[k] = acc
    twist_r = np.empty(6)
    accel_r = np.empty(6)
    for k in range(6):
        twist_r[k] = twist_d[k] + lam * e_x[k]
        accel_r[k] = accel_d[k] + lam * edot_x[k]
    Yq = np.empty((m, 2 * m))
    friction_regressor_into(qdot_r, mu, Yq)
    Yx = np.empty((6, 10))
    platform_regressor_into(twist, accel_r, twist_r, gravity, Yx)
    body = theta_row(TH_BODY, m)
    for i in range(m):
        acc = 0.0
        for j in range(2 * m):
            acc += Yq[i, j] * theta[friction_row(j, m)]
        tau_ff[i] = acc
    for k in range(6):
        acc = 0.0
        for j in range(10):
            acc += Yx[k, j] * theta[body + j]
        f_ff[k] = acc
    for j in range(2 * m):
        acc = 0.0
        for i in range(m):
            acc += Yq[i, j] * s_q[i]
        phi[friction_row(j, m)] = acc
    for j in range(10):
        acc = 0.0
        for k in range(6):
            acc += Yx[k, j] * s_x[k]
        phi[body + j] = acc


@_jit
def _controller_measure(cables, fk, inputs, rows, measured, s):
    """Shared head of the fused controller updates: `measure_into`, e_q = q_d - q,
    e_q_dot = q_dot_d - q_dot, the failure count. Returns (Q, J, e_q, e_q_dot) at the estimate.

    ``cables`` (m, 11) = [b (3), a (3), l0, r, 1/r, K_p, K_d]; ``fk`` = (step tolerance,
    residual tolerance, max iterations); ``measured`` = the stacked input (the encoders, then
    the `systems.trajectory_source` vector), its parts at ``inputs``
    (`layouts.measured_layout(m).offsets(layouts.MEASURED_FIELDS)`); ``s`` = the controller's
    stacked state (`layouts.controller_layout`), holding the current values, its parts at
    ``rows`` (offsets of `layouts.CONTROLLER_FIELDS`, or of `layouts.ADAPTIVE_FIELDS`)."""
    m = cables.shape[0]
    q = _part(measured, inputs, MEASURED_Q, m)
    qdot = _part(measured, inputs, MEASURED_QDOT, m)
    q_d = _part(measured, inputs, MEASURED_Q_D, m)
    qdot_d = _part(measured, inputs, MEASURED_QDOT_D, m)
    e_q = np.empty(m)
    edot_q = np.empty(m)
    converged, Q, _, _, _, jac = measure_into(cables, q, fk, _part(s, rows, CTRL_POSE, 6),
                                              _part(s, rows, CTRL_POSE_BEFORE, 6))
    if not converged:
        s[rows[CTRL_FK_FAILURES]] += 1.0
    for i in range(m):
        e_q[i] = q_d[i] - q[i]
        edot_q[i] = qdot_d[i] - qdot[i]
    return Q, jac, e_q, edot_q


@_jit
def _add_pd_wrench(cables, jac, e_q, edot_q, f_ff, rows, s):
    """f = f_PD + f_ff (eq. 12) into the wrench rows of the stacked state ``s``."""
    wrench = _part(s, rows, CTRL_WRENCH, 6)
    pd_wrench_into(jac, cables[:, COL_INV_R], cables[:, COL_KP], cables[:, COL_KD], e_q, edot_q, wrench)
    for k in range(6):
        wrench[k] += f_ff[k]


@_jit
def joint_pd_update_into(cables, fk, inputs, rows, measured, s):
    """One sample of `JointPD` (eq. 12 with f_ff = 0, tau_ff = 0), in place on its stacked
    discrete state ``s`` (holding the current values; layouts at `_controller_measure`)."""
    m = cables.shape[0]
    _, jac, e_q, edot_q = _controller_measure(cables, fk, inputs, rows, measured, s)
    _add_pd_wrench(cables, jac, e_q, edot_q, np.zeros(6), rows, s)
    tau_ff = _part(s, rows, CTRL_FEEDFORWARD, m)
    for i in range(m):
        tau_ff[i] = 0.0


@_jit
def feedforward_update_into(cables, fk, inputs, rows, theta_body, viscous, dry, mu, gravity,
                            motor_inertia, measured, s):
    """One sample of `DualSpaceFeedforward` (Fig. 3, eq. 11-13), in place on its stacked
    discrete state: f = f_PD + M x_ddot_d + C(x, x_dot) x_dot_d - f_g at the FK pose,
    x_dot = -J^+ R q_dot; tau_ff = F_v q_dot_d + F_s tanh(mu q_dot_d) (+ I_m q_ddot_d with a
    believed ``motor_inertia``, `add_winch_inertia_into`). False if J^T J is singular (layouts
    at `_controller_measure`)."""
    m = cables.shape[0]
    qdot = _part(measured, inputs, MEASURED_QDOT, m)
    twist_d = _part(measured, inputs, MEASURED_TWIST_D, 6)
    accel_d = _part(measured, inputs, MEASURED_ACCEL_D, 6)
    qdot_d = _part(measured, inputs, MEASURED_QDOT_D, m)
    Q, jac, e_q, edot_q = _controller_measure(cables, fk, inputs, rows, measured, s)
    theta = np.empty(10)
    to_base_frame_into(theta_body, Q, theta)
    to_x = np.empty((6, m))
    ok = pinv_r_into(jac, cables[:, COL_R], to_x)
    twist = np.empty(6)
    mat_vec_into(to_x, qdot, twist)
    f_ff = np.empty(6)
    inverse_dynamics_into(theta, twist, accel_d, twist_d, gravity, f_ff)
    tau_ff = _part(s, rows, CTRL_FEEDFORWARD, m)
    friction_torque_into(qdot_d, viscous, dry, mu, tau_ff)
    add_winch_inertia_into(cables, motor_inertia, inputs, measured, tau_ff)
    _add_pd_wrench(cables, jac, e_q, edot_q, f_ff, rows, s)
    return ok


@_jit
def adaptive_sample_into(cables, fk, inputs, rows, settings, measured, s, f_ff, tau_ff, phi, belief, loads):
    """The head of an adaptive sample, on a copy ``s`` of the stacked state (layouts at
    `_controller_measure`; ``rows`` start with `layouts.ADAPTIVE_FIELDS`): `_controller_measure`
    (or, with ``stretch`` on, `_stretch_measure` of the platform-side ``tensions``), -J^+ R, and
    `adaptive_law_into` with the estimates of ``s`` (f_ff, tau_ff, phi = Y^T s). Returns (J, e_q,
    e_q_dot, -J^+ R, ok); ok is False when J^T J is singular (the outputs are then not written).

    ``belief`` = (believed (m, 2), stretch, srows, theta_x, I_m): the believed plant, the stretch
    model's constants (`layouts.STRETCH_CABLES`), settings (`STRETCH_SETTINGS`; all 0: off), the
    offsets of `layouts.STRETCH_FIELDS` in ``s``, the model tensions' parameters
    (`_stretch_measure`) and the winch inertias (`add_winch_inertia_into`; 0: none). ``loads`` =
    (the platform-side tensions, ``payload_x``): with the payload schedule known
    (``stretch[STRETCH_PAYLOAD]``), ``payload_x`` (10) receives the carried
    payload's theta_p,x (eq. S9 of `stretch`) and the feedforward is f_ff = Y_x (theta_x +
    theta_p,x) (eq. S10); otherwise ``payload_x`` is left as it is. With the transfer's rates
    told (``stretch[STRETCH_TRANSFER]``) tau_ff also gets I_m D_ddot / r (eq. S15)."""
    m = cables.shape[0]
    stretch = belief[1]
    tensions, payload_x = loads
    qdot = _part(measured, inputs, MEASURED_QDOT, m)
    twist_d = _part(measured, inputs, MEASURED_TWIST_D, 6)
    accel_d = _part(measured, inputs, MEASURED_ACCEL_D, 6)
    theta = _part(s, rows, CTRL_ESTIMATES, phi.shape[0])
    to_x = np.empty((6, m))
    qddot_s = np.zeros(m)
    if stretch[STRETCH_ON] == 0.0:
        _, jac, e_q, edot_q = _controller_measure(cables, fk, inputs, rows, measured, s)
        qdot_d = _part(measured, inputs, MEASURED_QDOT_D, m).copy()
    else:
        jac, e_q, edot_q, qdot_d, qddot_s, ok = _stretch_measure(cables, fk, inputs, rows, settings, belief,
                                                                 tensions, measured, s, payload_x)
        if not ok:
            return jac, e_q, edot_q, to_x, False
        if stretch[STRETCH_PAYLOAD] != 0.0:   # eq. S10: the estimates plus the known payload
            theta = theta.copy()
            body = theta_row(TH_BODY, m)
            for j in range(10):
                theta[body + j] += payload_x[j]
    if not pinv_r_into(jac, cables[:, COL_R], to_x):
        return jac, e_q, edot_q, to_x, False
    adaptive_law_into(to_x, cables[:, COL_R], e_q, edot_q, qdot, (qdot_d, twist_d, accel_d), theta, settings,
                      f_ff, tau_ff, phi)
    if stretch[STRETCH_TRANSFER] != 0.0:   # eq. S15: the winches accelerate the stretch they wind in
        for i in range(m):
            tau_ff[i] += belief[4][i] * qddot_s[i]
    return jac, e_q, edot_q, to_x, True


@_jit
def adaptive_finish_into(cables, jac, e_q, edot_q, f_ff, tau_ff, phi, bounds, settings, rows, s):
    """The end of an adaptive sample on ``s``: theta <- `projected_step_into` (eq. 19, 31) along
    ``phi``, then tau_ff and f = f_PD + f_ff (eq. 12) into their rows. Returns 1 (``s``
    unchanged) when theta or phi is not finite, else 0."""
    m = cables.shape[0]
    n = bounds.shape[1]
    theta = _part(s, rows, CTRL_ESTIMATES, n)
    for j in range(n):
        if not (math.isfinite(theta[j]) and math.isfinite(phi[j])):
            return 1
    current = theta.copy()
    projected_step_into(current, phi, bounds[0], bounds[1], bounds[2], bounds[3], settings[AS_PERIOD], theta)
    held_tau_ff = _part(s, rows, CTRL_FEEDFORWARD, m)
    for i in range(m):
        held_tau_ff[i] = tau_ff[i]
    _add_pd_wrench(cables, jac, e_q, edot_q, f_ff, rows, s)
    return 0


@_jit
def adaptive_update_into(cables, fk, inputs, rows, bounds, settings, belief, measured, state):
    """One sample of `DualSpaceAdaptive` (Fig. 4, eq. 14-32), in place on its stacked discrete
    state (layouts at `_controller_measure`; ``rows`` of `layouts.ADAPTIVE_FIELDS`, whose
    ``parameter_estimates`` are theta): `adaptive_sample_into`, then `adaptive_finish_into`
    (theta <- `projected_step_into`, eq. 19, 31, and f = f_PD + f_ff); with a believed winch
    inertia (``belief[4]``) tau_ff also gets I_m q_ddot_d (`add_winch_inertia_into`).

    ``bounds`` (4, 2m + 10) = [gamma, lower, upper, delta]; ``settings`` per
    `layouts.ADAPTIVE_SETTINGS`; ``belief``: the believed plant (`adaptive_sample_into`; the
    stretch model on, ``inputs`` are offsets of `layouts.STRETCH_INPUT_FIELDS` and the sensors'
    readings are taken as the platform-side tensions, or, with a believed capstan, divided by its
    ratio first: `platform_side_tensions_into`, at the last sample's reference speeds). Returns 0, or 1 (``state`` unchanged) when theta or phi is not finite or J^T J
    is singular: the caller then takes the validated path on the same state, which raises."""
    m = cables.shape[0]
    s = state.copy()   # written back only on success
    f_ff = np.empty(6)
    tau_ff = np.empty(m)
    phi = np.empty(bounds.shape[1])
    tensions = (_part(measured, inputs, MEASURED_TENSIONS, m).copy() if belief[1][STRETCH_ON] != 0.0
                else np.zeros(m))
    if belief[1][STRETCH_CAPSTAN_SLIDING] != 0.0:
        platform_side_tensions_into(cables, belief[0], belief[1][STRETCH_CAPSTAN_SLIDING],
                                    _part(s, rows, CTRL_POSE, 6), _part(s, belief[2], S_SLIDING_SPEEDS, m),
                                    tensions)
    jac, e_q, edot_q, _, ok = adaptive_sample_into(cables, fk, inputs, rows, settings, measured, s,
                                                   f_ff, tau_ff, phi, belief, (tensions, np.zeros(10)))
    if ok:
        add_winch_inertia_into(cables, belief[4], inputs, measured, tau_ff)
    if not ok or adaptive_finish_into(cables, jac, e_q, edot_q, f_ff, tau_ff, phi, bounds, settings,
                                      rows, s) != 0:
        return 1
    state[:] = s
    return 0


# --- stretch-aware kinematics (`stretch`: eq. S1-S8) ------------------------------------------------

#: The entries of a ``stretch`` settings vector (`stretch.CableStretchBelief.settings`): on,
#: the reference side on, homed under load, beta = exp(-a T) and (1 - beta) / T of eq. S7,
#: beta_T = exp(-T / T_t) of the slow filter H_T of eq. S8, and the payload schedule known
#: (eq. S9-S11; the input ``known_payload`` read), the online compliance estimate on, its
#: forgetting lambda = exp(-T / T_kappa), prior information I_0 and bounds on kappa (eq. S33-S34),
#: beta_i = exp(-w_i T) of the internal tensions' low-pass (eq. D8 of docs/studies/damping.md;
#: 0: none), the believed capstan's sliding speed v0 (eq. S35; 0: the readings are the platform's)
#: and the reference stretch's rate and acceleration from the told transfer (eq. S14-S15).
STRETCH_SETTINGS = ("on", "reference", "under_load", "beta", "rate", "beta_slow", "payload", "compliance",
                    "compliance_forget", "compliance_prior", "compliance_lower", "compliance_upper",
                    "beta_internal", "capstan_sliding_speed", "transfer")
(STRETCH_ON, STRETCH_REFERENCE, STRETCH_UNDER_LOAD, STRETCH_BETA, STRETCH_RATE, STRETCH_BETA_SLOW,
 STRETCH_PAYLOAD, STRETCH_COMPLIANCE, STRETCH_COMPLIANCE_FORGET, STRETCH_COMPLIANCE_PRIOR,
 STRETCH_COMPLIANCE_LOWER, STRETCH_COMPLIANCE_UPPER, STRETCH_BETA_INTERNAL,
 STRETCH_CAPSTAN_SLIDING, STRETCH_TRANSFER) = range(len(STRETCH_SETTINGS))


@_jit
def stretch_of_unstretched(EA, unstretched, tension):
    """Eq. S1 of `stretch`: s = t L / EA."""
    return tension * unstretched / EA


@_jit
def stretch_of_stretched(EA, stretched, tension):
    """Eq. S2 of `stretch`: s = (l + d) t / (EA + t), ``stretched`` = l + d."""
    return stretched * tension / (EA + tension)


@_jit
def stretched_chords_into(l0, r, EA, d, homing, q, tensions, out):
    """Eq. S4-S5 of `stretch`: out = l0 - r q - s_h + t L / EA with L = l0 - r q + d - s_h
    (``homing`` = s_h, ``tensions`` = t, platform side)."""
    for i in range(q.shape[0]):
        encoder = l0[i] - r[i] * q[i]
        out[i] = encoder - homing[i] + stretch_of_unstretched(EA[i], encoder + d[i] - homing[i], tensions[i])


@_jit
def low_pass(filtered, value, beta, started):
    """One sample of H(z) = (1 - beta) / (1 - beta z^-1), the step-invariant discretisation of
    H(s) = a / (s + a) at period T (beta = exp(-a T)): beta y + (1 - beta) u; ``value`` itself
    on the first sample (the filter starts at rest at its first input)."""
    if not started:
        return value
    return beta * filtered + (1.0 - beta) * value


@_jit
def stretch_slopes(EA, stretched, tension):
    """The partial derivatives of eq. S2's s = (l + d) t / (EA + t) (eq. S14-S15 of `stretch`):
    (ds/dt, ds/d(l + d), d2s/dt2) = ((l + d) EA / (EA + t)^2, t / (EA + t), -2 (l + d) EA /
    (EA + t)^3), ``stretched`` = l + d."""
    total = EA + tension
    by_tension = stretched * EA / (total * total)
    return by_tension, tension / total, -2.0 * by_tension / total


@_jit
def low_passed_internal_into(jac, distributed, internal, beta, started, y):
    """Eq. D8 (docs/studies/damping.md): ``internal`` <- H_i[P_N t_TD] (`low_pass` at ``beta``;
    P_N = I - W^+ W, the distribution's internal tensions, W = -J^T at ``jac``) and ``y``, on
    entry (J^T J)^-1 (f_d + J^T t_TD) as `stretch_references_into` solves it, <- (J^T J)^-1 (f_d
    + J^T internal): t_m = internal - J y is then P_N H_i[P_N t_TD] + W^+ f_d. False if J^T J is
    singular."""
    m = jac.shape[0]
    g, p = np.empty(6), np.empty(6)
    for k in range(6):
        acc = 0.0
        for i in range(m):
            acc += jac[i, k] * distributed[i]
        g[k] = acc
    N = np.empty((6, 6))
    gram_into(jac, N)
    if not lu_solve_vector(N, g):
        return False
    for i in range(m):
        acc = 0.0
        for k in range(6):
            acc += jac[i, k] * g[k]
        internal[i] = low_pass(internal[i], distributed[i] - acc, beta, started)
    for k in range(6):
        acc = 0.0
        for i in range(m):
            acc += jac[i, k] * internal[i]
        p[k] = acc
    gram_into(jac, N)
    if not lu_solve_vector(N, p):
        return False
    for k in range(6):
        y[k] += p[k] - g[k]
    return True


@_jit
def stretch_references_into(cables, belief, jac, theta_x, gravity, tensions, measured, inputs, s, refs, transfer):
    """Eq. S6-S8 of `stretch`: the references q_d' = q_d + D / r and q_dot_d' = q_dot_d +
    a (D - H[D]) / r (``filtered`` = H[D], advanced here; rate 0 at the first sample) with
    D = s_d - s_h, s_d = S2 at the chord l_d = l0 - r q_d under the tensions

        t_d = H_T[t] + t_m - H_T[t_m],   t_m = t_TD + W^+ (f_d - W t_TD),

    ``tensions`` t (platform side) and t_m the model tensions of the desired wrench f_d =
    Y_x(x_dot_d, x_ddot_d, x_dot_d) theta_x (``theta_x``: the initial estimates), W^+ = -J (J^T
    J)^-1, W = -J^T at the pose estimate (``jac``), t_TD the input ``distributed_tensions``; H_T
    (beta_T) filters the parts ``filtered_tensions`` and ``filtered_model_tensions`` of the state
    ``s``, advanced here (``belief`` as `adaptive_sample_into`'s; ``measured`` the stacked input,
    its parts at ``inputs``). With ``beta_internal`` set, the internal part of t_TD reaches t_m
    low-passed (`low_passed_internal_into`, eq. D8 of docs/studies/damping.md). Each t_m is left
    in the part ``model_tensions`` of ``s`` (eq. D9 reads it). ``refs`` = (q_d', q_dot_d',
    q_ddot_s) written here, and the part ``sliding_speeds`` of ``s``: q_dot_d plus the told
    payload's stretch rate (eq. S16; q_dot_d without the rates), the speeds without the rest's
    noisy dirty derivative.

    With the transfer's rates told (``belief[1][STRETCH_TRANSFER]``; ``transfer`` = theta_p,x
    and its first and second time derivatives, base frame) the rate is eq. S14 instead, the
    told payload's tensions v = W^+ Y_x theta_p,x differentiated exactly and the rest w = t_d - v
    by the dirty derivative (H[w]: the part ``filtered_reference_tensions``):
        t_d_dot = a (w - H[w]) + W^+ Y_x theta_p,x_dot,
        D_dot = (ds/dt) t_d_dot - (ds/d(l + d)) r q_dot_d,
    and q_ddot_s = D_ddot / r = ((ds/dt) W^+ Y_x theta_p,x_ddot + (d2s/dt2) t_d_dot^2) / r
    (eq. S15; 0 without the rates; `stretch_slopes`). False if J^T J is singular."""
    believed, stretch, srows = belief[0], belief[1], belief[2]
    q_ref, qdot_ref, qddot_ref = refs
    m = cables.shape[0]
    twist_d, accel_d = _part(measured, inputs, MEASURED_TWIST_D, 6), _part(measured, inputs, MEASURED_ACCEL_D, 6)
    q_d, qdot_d = _part(measured, inputs, MEASURED_Q_D, m), _part(measured, inputs, MEASURED_QDOT_D, m)
    distributed = _part(measured, inputs, MEASURED_DISTRIBUTED, m)
    started = s[srows[S_STARTED]] != 0.0
    told = stretch[STRETCH_TRANSFER] != 0.0
    homing, filtered = _part(s, srows, S_HOMING, m), _part(s, srows, S_FILTERED, m)
    filtered_tensions, filtered_model = _part(s, srows, S_TENSIONS, m), _part(s, srows, S_MODEL_TENSIONS, m)
    sliding = _part(s, srows, S_SLIDING_SPEEDS, m)
    Y = np.empty((6, 10))
    platform_regressor_into(twist_d, accel_d, twist_d, gravity, Y)
    # columns: f_d - W t_TD, then (told) Y_x theta_p,x and its two time derivatives
    y = np.zeros((6, 4 if told else 1))
    for k in range(6):
        acc = 0.0
        for j in range(10):
            acc += Y[k, j] * theta_x[j]
        for i in range(m):
            acc += jac[i, k] * distributed[i]       # f_d - W t_TD
        y[k, 0] = acc
        if told:
            for c in range(3):
                for j in range(10):
                    y[k, 1 + c] += Y[k, j] * transfer[c][j]
    N = np.empty((6, 6))
    gram_into(jac, N)
    if not lu_solve(N, y):
        return False
    internal = distributed
    if stretch[STRETCH_BETA_INTERNAL] != 0.0:   # eq. D8: the distribution's internal part low-passed
        internal = _part(s, srows, S_INTERNAL, m)
        if not low_passed_internal_into(jac, distributed, internal, stretch[STRETCH_BETA_INTERNAL], started,
                                        y[:, 0]):
            return False
    last_model = _part(s, srows, S_MODEL_LAST, m)      # t_m, what eq. D9 yields against
    beta, rate, slow = stretch[STRETCH_BETA], stretch[STRETCH_RATE], stretch[STRETCH_BETA_SLOW]
    for i in range(m):
        acc = 0.0
        for k in range(6):
            acc += jac[i, k] * y[k, 0]
        t_m = internal[i] - acc
        filtered_tensions[i] = low_pass(filtered_tensions[i], tensions[i], slow, started)
        filtered_model[i] = low_pass(filtered_model[i], t_m, slow, started)
        t_d = filtered_tensions[i] + t_m - filtered_model[i]
        last_model[i] = t_m
        r = cables[i, COL_R]
        stretched = cables[i, COL_L0] - r * q_d[i] + believed[i, COL_BELIEVED_DRUM_SIDE]
        D = stretch_of_stretched(believed[i, COL_BELIEVED_EA], stretched, t_d) - homing[i]
        qddot_ref[i] = 0.0
        sliding[i] = qdot_d[i]
        if told:    # eq. S14-S15
            v = np.zeros(3)     # W^+ Y_x of theta_p,x, of its rate and of its acceleration
            for c in range(3):
                for k in range(6):
                    v[c] -= jac[i, k] * y[k, 1 + c]
            rest = _part(s, srows, S_FILTERED_TENSIONS, m)
            w_dot = rate * (t_d - v[0] - rest[i]) if started else 0.0
            rest[i] = low_pass(rest[i], t_d - v[0], beta, started)
            by_tension, by_length, curvature = stretch_slopes(believed[i, COL_BELIEVED_EA], stretched, t_d)
            t_dot = w_dot + v[1]
            D_dot = by_tension * t_dot - by_length * r * qdot_d[i]
            qddot_ref[i] = (by_tension * v[2] + curvature * t_dot * t_dot) / r
            sliding[i] += (by_tension * v[1] - by_length * r * qdot_d[i]) / r
        else:
            D_dot = rate * (D - filtered[i]) if started else 0.0
        filtered[i] = low_pass(filtered[i], D, beta, started)
        q_ref[i] = q_d[i] + D / r
        qdot_ref[i] = qdot_d[i] + D_dot / r
    return True


@_jit
def platform_side_tensions_into(cables, believed, v0, pose, qdot, tensions):
    """Eq. S35: the drum-side readings ``tensions`` <- t_drum / e^(mu beta sigma), the believed capstan
    (``believed``'s `layouts.STRETCH_CABLES` capstan columns, sliding speed ``v0``) at the pose
    estimate ``pose`` (the last sample's) and the motor speeds ``qdot`` (`capstan_into`, the plant's law)."""
    m = cables.shape[0]
    Q, qb, lengths, unit, jac = np.empty((3, 3)), np.empty((m, 3)), np.empty(m), np.empty((m, 3)), np.empty((m, 6))
    rotation_into(pose[3:6], Q)
    cable_geometry_into(cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3], pose[0:3], Q, qb, lengths, unit, jac)
    ratio, slope = np.empty(m), np.empty(m)
    capstan = believed[:, COL_BELIEVED_CAPSTAN:COL_BELIEVED_CAPSTAN + CAPSTAN_COLUMNS_SIZE]
    capstan_into(capstan[:, CAPSTAN_W:CAPSTAN_W + 3], capstan[:, CAPSTAN_MU], cables[:, COL_R], v0, unit, qdot,
                 ratio, slope)
    for i in range(m):
        tensions[i] /= ratio[i]


#: With a believed capstan the compliance estimate updates only while every cable slides at more
#: than this many v0 (eq. S35: sigma = tanh(r q_dot / v0) is then certain; near rest the
#: eyelet's direction is not that of the motor speed).
SLIDING_MARGIN = 5.0


@_jit
def sliding(cables, stretch, qdot):
    """Eq. S35's gate: True without a believed capstan, else when min |r_i q_dot_i| >= SLIDING_MARGIN v0."""
    v0 = stretch[STRETCH_CAPSTAN_SLIDING]
    if v0 == 0.0:
        return True
    for i in range(qdot.shape[0]):
        if abs(cables[i, COL_R] * qdot[i]) < SLIDING_MARGIN * v0:
            return False
    return True


@_jit
def chord_compliance_sensitivity(EA, kappa, homing_length, homing_tension, encoder, d, tension, under_load):
    """Eq. S31: d l / d kappa of the chord of eq. S5 with the compliance kappa / EA (EA / kappa in
    S1-S3): t L / EA - (1 + kappa t / EA) d s_h / d kappa, L = l0 - r q + d - s_h, with
    d s_h / d kappa = (l_h + d) t_h EA / (EA + kappa t_h)^2 when homed under load (else 0)."""
    ds_h = 0.0
    s_h = 0.0
    if under_load:
        s_h = stretch_of_stretched(EA / kappa, homing_length, homing_tension)
        ds_h = homing_length * homing_tension * EA / ((EA + kappa * homing_tension) ** 2)
    return tension * (encoder + d - s_h) / EA - (1.0 + kappa * tension / EA) * ds_h


@_jit
def compliance_step(jac, residual, homing_residual, sensitivity, stretch, period, estimate, information):
    """Eq. S32-S34: one step of the recursive least-squares compliance factor from the forward
    kinematics' residual ``residual`` e = l(x_hat) - l (in the left null space of ``jac``, J at the
    estimate), less the homing residual carried there, e~ = e - P_N e_0, against psi = P_N d l / d
    kappa (``sensitivity`` = d l / d kappa, eq. S31), P_N = I - J (J^T J)^-1 J^T:

        I <- lambda I + T |psi|^2,   kappa <- clip(kappa + T psi . e~ / I, kappa_min, kappa_max).

    Returns (kappa, I), or (``estimate``, ``information``) when J^T J is singular."""
    m = jac.shape[0]
    N = np.empty((6, 6))
    gram_into(jac, N)
    rhs = np.empty((6, 2))
    for k in range(6):
        a = 0.0
        b = 0.0
        for i in range(m):
            a += jac[i, k] * sensitivity[i]
            b += jac[i, k] * homing_residual[i]
        rhs[k, 0] = a
        rhs[k, 1] = b
    if not lu_solve(N, rhs):
        return estimate, information
    psi2 = 0.0
    psi_e = 0.0
    for i in range(m):
        psi = sensitivity[i]
        e0 = homing_residual[i]
        for k in range(6):
            psi -= jac[i, k] * rhs[k, 0]
            e0 -= jac[i, k] * rhs[k, 1]
        psi2 += psi * psi
        psi_e += psi * (residual[i] - e0)
    information = stretch[STRETCH_COMPLIANCE_FORGET] * information + period * psi2
    kappa = estimate + period * psi_e / information
    return min(max(kappa, stretch[STRETCH_COMPLIANCE_LOWER]), stretch[STRETCH_COMPLIANCE_UPPER]), information


@_jit
def _stretch_measure(cables, fk, inputs, rows, settings, belief, tensions, measured, s, payload_x):
    """`_controller_measure` with the stretch model (`stretch`): at the first sample the homing
    stretch s_h (eq. S3, with ``stretch`` homed under load; else 0); the forward kinematics of
    the chords of eq. S5 (platform-side ``tensions``); with the reference side on, e_q and
    e_q_dot against the references of eq. S6-S8 (`stretch_references_into`, the estimates of
    ``s`` and the gravity of ``settings``). With the payload schedule known, ``payload_x`` <-
    theta_p,x of the input ``known_payload`` at the estimate's rotation (eq. S9) and the model
    tensions are those of theta_x + theta_p,x (eq. S11); with the transfer's rates told too, the
    rates of theta_p,x from the input ``known_payload_rates`` (eq. S14-S15). With the compliance
    estimated, EA is EA / kappa throughout (eq. S30, the homing stretch too) and the converged
    estimate's residual advances kappa (`compliance_step`, eq. S31-S34). Returns (J, e_q,
    e_q_dot, q_dot_d', q_ddot_s, ok), q_ddot_s the motor acceleration of the reference stretch
    (eq. S15; 0 without the rates); ok False if J^T J is singular."""
    believed, stretch, srows, theta_x = belief[0], belief[1], belief[2], belief[3]
    m = cables.shape[0]
    q = _part(measured, inputs, MEASURED_Q, m)
    qdot = _part(measured, inputs, MEASURED_QDOT, m)
    q_d = _part(measured, inputs, MEASURED_Q_D, m)
    qdot_d = _part(measured, inputs, MEASURED_QDOT_D, m)
    l0, r = cables[:, COL_L0], cables[:, COL_R]
    EA, d = believed[:, COL_BELIEVED_EA], believed[:, COL_BELIEVED_DRUM_SIDE]
    EA_believed = EA
    started = s[srows[S_STARTED]] != 0.0
    homing = _part(s, srows, S_HOMING, m)
    under_load = stretch[STRETCH_UNDER_LOAD] != 0.0
    estimated = stretch[STRETCH_COMPLIANCE] != 0.0
    if not started and under_load:
        for i in range(m):
            homing[i] = stretch_of_stretched(EA[i], l0[i] - r[i] * q[i] + d[i], tensions[i])
    homing_lengths, homing_tensions = _part(s, srows, S_HOMING_LENGTHS, m), _part(s, srows, S_HOMING_TENSIONS, m)
    if not started and estimated:
        s[srows[S_COMPLIANCE]] = 1.0
        s[srows[S_COMPLIANCE_INFORMATION]] = stretch[STRETCH_COMPLIANCE_PRIOR]
        for i in range(m):
            homing_lengths[i] = l0[i] - r[i] * q[i] + d[i]
            homing_tensions[i] = tensions[i]
    kappa = s[srows[S_COMPLIANCE]] if estimated else 1.0
    if estimated:   # eq. S30: EA / kappa in S1-S8
        believed = believed.copy()
        for i in range(m):
            believed[i, COL_BELIEVED_EA] = EA[i] / kappa
            if under_load:
                homing[i] = stretch_of_stretched(believed[i, COL_BELIEVED_EA], homing_lengths[i], homing_tensions[i])
        belief = (believed, stretch, srows, theta_x, belief[4])
        EA = believed[:, COL_BELIEVED_EA]
    chords = np.empty(m)
    stretched_chords_into(l0, r, EA, d, homing, q, tensions, chords)
    converged, Q, _, lengths, _, jac = measure_lengths_into(cables, chords, fk, _part(s, rows, CTRL_POSE, 6),
                                                            _part(s, rows, CTRL_POSE_BEFORE, 6))
    if not converged:
        s[rows[CTRL_FK_FAILURES]] += 1.0
    elif estimated and sliding(cables, stretch, qdot):   # eq. S31-S34 on the residual e = l(x_hat) - l
        residual, sensitivity = np.empty(m), np.empty(m)
        homing_residual = _part(s, srows, S_HOMING_RESIDUAL, m)
        for i in range(m):
            residual[i] = lengths[i] - chords[i]
            if not started:
                homing_residual[i] = residual[i]
            sensitivity[i] = chord_compliance_sensitivity(EA_believed[i], kappa, homing_lengths[i],
                                                          homing_tensions[i], l0[i] - r[i] * q[i], d[i],
                                                          tensions[i], under_load)
        kappa, information = compliance_step(jac, residual, homing_residual, sensitivity, stretch,
                                             settings[AS_PERIOD], kappa, s[srows[S_COMPLIANCE_INFORMATION]])
        s[srows[S_COMPLIANCE]] = kappa
        s[srows[S_COMPLIANCE_INFORMATION]] = information
    model = theta_x
    transfer = (payload_x, np.zeros(10), np.zeros(10))
    if stretch[STRETCH_PAYLOAD] != 0.0:
        to_base_frame_into(_part(measured, inputs, MEASURED_KNOWN_PAYLOAD, 10), Q, payload_x)
        model = theta_x.copy()
        for j in range(10):
            model[j] += payload_x[j]
        if stretch[STRETCH_TRANSFER] != 0.0:   # theta_p,x is linear in theta_p: its rates rotate alike
            rates = _part(measured, inputs, MEASURED_KNOWN_PAYLOAD_RATES, 20)
            to_base_frame_into(rates[0:10], Q, transfer[1])
            to_base_frame_into(rates[10:20], Q, transfer[2])
    refs = (q_d.copy(), qdot_d.copy(), np.zeros(m))
    ok = True
    if stretch[STRETCH_REFERENCE] != 0.0:
        ok = stretch_references_into(cables, belief, jac, model, settings[AS_GRAVITY], tensions, measured,
                                     inputs, s, refs, transfer)
    s[srows[S_STARTED]] = 1.0
    q_ref, qdot_ref, qddot_ref = refs
    e_q = np.empty(m)
    edot_q = np.empty(m)
    for i in range(m):
        e_q[i] = q_ref[i] - q[i]
        edot_q[i] = qdot_ref[i] - qdot[i]
    return jac, e_q, edot_q, qdot_ref, qddot_ref, ok
