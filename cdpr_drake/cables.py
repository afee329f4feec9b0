"""Elastic cables and the drawing points: the cable model of the realistic plant.

Cable i runs from its winch drum over the drawing point A_i (the exit point a_i of eq. 2) to the
platform attachment point B_i. Its parts, for the motor angle q_i and the pose x:

- unstretched length off the drum  L_i = L0_i - r_i q_i          (eq. 1's winding sign, l = l0 - r q)
- stretched length                 l_i(x) + d_i                  (chord of eq. 2 + drum-side length d_i)
- stretch                          s_i = l_i(x) + d_i - L_i
- stretch rate                     s_dot_i = J_i x_dot + r_i q_dot_i   (eq. 3; d_i is fixed)
- axial stiffness                  k_i = EA_i / L_i              (a bar of length L_i: softer paid out)
- damping                          c_i = beta_i k_i              (stiffness-proportional: a mode of
                                   angular frequency w gets the damping ratio beta w / 2)
- tension (platform side)          t_i = k_i s_i + c_i s_dot_i   if s_i > 0 and that is > 0, else 0

A slack cable (s_i <= 0) carries exactly 0, and the damper never pulls: it can lower the
tension to 0 but never below (a rope cannot push), and it acts on a taut cable only.

Drawing-point friction (capstan law at the eyelet or pulley at A_i):

    t_drum,i = t_i exp(mu beta_i sigma_i),   sigma_i = tanh(r_i q_dot_i / v0)

beta_i is the angle the cable turns through at A_i: pi minus the angle between the unit
direction w_i from A_i toward its winch (``winch_directions``, default -z, straight down a post)
and the unit direction u_i from A_i toward B_i (eq. 3's u_i): beta_i = pi - acos(w_i . u_i).
sigma_i is a smooth sign of the sliding through the eyelet: +1 while the winch hauls cable in
(q_dot > 0: the drum side is the tight side), -1 while it pays out, C^inf through 0 so that the
implicit step can linearise it; v0 [m/s] is the cable speed below which the sliding is not fully
developed (tanh(1) = 0.76 at r q_dot = v0). The winch (eq. 10) then works against t_drum:
I_m q_ddot = tau - tau_f - r t_drum, while the platform gets t (W t of eq. 6). The loss
r q_dot (t_drum - t) >= 0 is the power the eyelet dissipates.

Static start (`equilibrium_lengths`): at the pose x0 with the tensions t0 of the tension
distribution (W t0 = -f_g), each cable is pre-stretched by its tension: t0 = EA s / L with
s = l + d - L gives L = (l(x0) + d) / (1 + t0 / EA) and q = (L0 - L) / r. Held by the torques
tau = R t0 (the friction is 0 at rest) the platform and the winches are then at rest exactly.

The step (`elastic_step_into`). Generalised velocities v = [x_dot (6); q_dot (m)], mass matrix
blockdiag(M(x), I_m). The cable springs are stiff (k r^2 / I_m and J^T K J / M reach kHz at
EA = 1e9 N), the dry friction and the capstan's smooth sign are steep in q_dot: an explicit
step at 0.5 ms is unstable there, substeps would cost their number in calls. So the step is
linearly implicit, one linear solve and no iteration: with F the forces at the step's start,
K = dF/d(position) of the springs and D = dF/dv of the dampers, the winch friction (its slope
input) and the capstan,

    (blockdiag(M, I_m) - h D - h^2/4 K) dv = h F + h^2/2 K v,     position += h (v + dv/2).

The spring terms are trapezoidal (the average of the start and linearised end forces): A-stable
and, for a linear spring, free of numerical damping, so the energy test holds over thousands of
steps and the stiff modes stay bounded at any step. The damping and friction terms are backward
Euler (h D): L-stable, so a stiff damped mode or the steep tanh of the friction decays instead
of ringing (the trapezoidal factor of a mode with h lambda >> 1 tends to -1). K keeps J^T diag(k)
J and its winch couplings (dt/dq = r (k + t / L)); the geometric stiffness t (I - u u^T) / l,
~1e-3 of k, stays explicit. The winch rows are diagonal, so they are eliminated (Schur
complement): one 6 x 6 solve, S dx_dot = rhs with S = M + sum_i w_i J_i^T J_i, as cheap as the
rigid plant's step. When k -> inf, S tends to the rigid plant's M + JR^T (I_m + h F'(q_dot)) JR:
the rigid limit is the rigid step.

The compiled kernels (``*_into``) follow the conventions of `_kernels` (float64 C-contiguous
arrays, outputs into caller arrays, no BLAS); the numpy functions below them are the API.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels
from ._kernels import _jit

#: Columns of the per-cable constants of the elastic kernels (one row per cable).
CABLE_COLUMNS = ("b_x", "b_y", "b_z", "a_x", "a_y", "a_z", "L0", "r", "inv_r", "motor_inertia",
                 "EA", "damping", "drum_side_length", "w_x", "w_y", "w_z", "mu")
#: Default direction from each drawing point toward its winch: straight down (a post).
DOWN = (0.0, 0.0, -1.0)


# --- compiled kernels ------------------------------------------------------------------------------

@_jit
def wrap_angle(w0, w1, w2, u0, u1, u2):
    """beta = pi - acos(w . u) (module docstring): the angle the cable turns through at A_i."""
    d = w0 * u0 + w1 * u1 + w2 * u2
    d = 1.0 if d > 1.0 else (-1.0 if d < -1.0 else d)
    return math.pi - math.acos(d)


@_jit
def capstan_into(cables, v0, unit, qdot, ratio, slope):
    """Capstan law at each drawing point: ratio_i = t_drum,i / t_i = exp(mu beta_i sigma_i),
    sigma_i = tanh(r_i q_dot_i / v0), and slope_i = d ratio_i / d q_dot_i (module docstring)."""
    for i in range(cables.shape[0]):
        mu = cables[i, 16]
        if mu == 0.0:
            ratio[i] = 1.0
            slope[i] = 0.0
            continue
        beta = wrap_angle(cables[i, 13], cables[i, 14], cables[i, 15], unit[i, 0], unit[i, 1], unit[i, 2])
        r = cables[i, 7]
        sig = math.tanh(r * qdot[i] / v0)
        e = math.exp(mu * beta * sig)
        ratio[i] = e
        slope[i] = e * mu * beta * (1.0 - sig * sig) * r / v0


@_jit
def cable_tension(EA, beta, L, s, s_dot):
    """The tension law of one cable (module docstring): (t, k, c) with k = EA / L, c = beta k,
    t = k s + c s_dot when s > 0 and that is > 0; else (0, 0, 0), the derivatives of a slack
    cable (t = 0 whatever the state nearby)."""
    k = EA / L
    c = beta * k
    f = k * s + c * s_dot
    if s > 0.0 and f > 0.0:
        return f, k, c
    return 0.0, 0.0, 0.0


@_jit
def elastic_cables_into(cables, v0, lengths, unit, jac, twist, q, qdot, t, t_drum, stretch, k, c,
                        dt_dq, ratio, ratio_slope):
    """Every cable's stretch, tensions (platform side t, drum side t_drum), and the derivatives
    the implicit step needs: k = dt/dl, c = dt/ds_dot, dt_dq = dt/dq = r (k + t / L) (k and c
    depend on L = L0 - r q), the capstan ratio and its slope d ratio / d q_dot. False if an
    unstretched length L <= 0 (a cable wound in beyond its end)."""
    m = cables.shape[0]
    ok = True
    for i in range(m):
        r = cables[i, 7]
        L = cables[i, 6] - r * q[i]
        if not L > 0.0:
            ok = False
        s = lengths[i] + cables[i, 12] - L
        sd = r * qdot[i]
        for j in range(6):
            sd += jac[i, j] * twist[j]
        ti, ki, ci = cable_tension(cables[i, 10], cables[i, 11], L, s, sd)
        stretch[i] = s
        t[i] = ti
        k[i] = ki
        c[i] = ci
        dt_dq[i] = r * (ki + ti / L)
    capstan_into(cables, v0, unit, qdot, ratio, ratio_slope)
    for i in range(m):
        t_drum[i] = ratio[i] * t[i]
    return ok


@_jit
def _geometry(cables, x):
    """(Q, l, u, J) of eq. 2-3 at the platform state x = [p, quaternion, ...]."""
    Q = np.empty((3, 3))
    _kernels.quaternion_to_rotation_into(x[3:7], Q)
    _, lengths, unit, jac = _kernels.cable_geometry(cables[:, 0:3], cables[:, 3:6], x[0:3], Q)
    return Q, lengths, unit, jac


@_jit
def elastic_step_into(cables, settings, payload, tau, friction, external, s):
    """One step of the elastic plant (`systems.plant`; derivation in the `cables` docstring's
    companion, `elastic_step` below): platform (eq. 6-8) and winches (eq. 10) coupled by the
    cable springs, linearly implicit, on the stacked state ``s`` = [x (13); q; q_dot; t; t_drum;
    stretch (m each); pose (6); twist (6); slack count (1)] (`elastic_layout`).

    ``cables`` (m, 17) per `CABLE_COLUMNS`; ``settings`` = [g, h, v0, theta_platform (10)];
    ``friction`` = [tau_f; d tau_f / d q_dot] (2m) of the winches at the step's start. Writes the
    new state and the outputs at it; returns False (``s`` unchanged) if the new state is not
    finite, a cable is wound in beyond its length or the step's matrix is singular."""
    m = cables.shape[0]
    r, im = cables[:, 7], cables[:, 9]
    gravity, h, v0 = settings[0], settings[1], settings[2]
    x = s[0:13]
    q = s[13:13 + m]
    qdot = s[13 + m:13 + 2 * m]
    twist = x[7:13]
    # the forces at the start of the step
    Q, lengths, unit, jac = _geometry(cables, x)
    t, t_drum, stretch, k = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    c, dt_dq, e, de = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    ok = elastic_cables_into(cables, v0, lengths, unit, jac, twist, q, qdot, t, t_drum, stretch, k,
                             c, dt_dq, e, de)
    theta_body = np.empty(10)
    for j in range(10):
        theta_body[j] = settings[3 + j] + payload[j]
    theta = np.empty(10)
    _kernels.to_base_frame_into(theta_body, Q, theta)
    S = np.empty((6, 6))
    _kernels.mass_matrix_into(theta, S)
    cor = np.empty(6)
    _kernels.coriolis_wrench_into(theta, twist, twist, cor)
    fg = np.empty(6)
    _kernels.gravity_wrench_into(theta, gravity, fg)
    rhs = np.empty(6)
    for p in range(6):
        rhs[p] = h * (fg[p] - cor[p] + external[p])
    # per cable: the Schur complement of the winch rows (see `elastic_step`)
    weight = np.empty(m)
    g_of = np.empty(m)
    f_of = np.empty(m)
    a_of = np.empty(m)
    bq = np.empty(m)
    hh4 = 0.25 * h * h
    for i in range(m):
        jx = 0.0
        for j in range(6):
            jx += jac[i, j] * twist[j]
        w = h * c[i] + hh4 * k[i]
        g = r[i] * h * c[i] + hh4 * dt_dq[i]
        f = r[i] * w
        z = k[i] * jx + dt_dq[i] * qdot[i]
        ai = im[i] + h * (friction[m + i] + r[i] * t[i] * de[i]) + e[i] * r[i] * g
        bqi = h * (tau[i] - friction[i] - r[i] * t_drum[i]) - 0.5 * h * h * r[i] * e[i] * z
        weight[i] = w - e[i] * g * f / ai
        g_of[i], f_of[i], a_of[i], bq[i] = g, f, ai, bqi
        coef = h * t[i] + 0.5 * h * h * z + g * bqi / ai   # rhs_x -= J_i^T coef
        for p in range(6):
            rhs[p] -= jac[i, p] * coef
    _kernels.add_weighted_gram_into(jac, weight, 1.0, S)
    if not _kernels.lu_solve_vector(S, rhs):
        ok = False
    dq = np.empty(m)
    for i in range(m):
        jdx = 0.0
        for j in range(6):
            jdx += jac[i, j] * rhs[j]
        dq[i] = (bq[i] - e[i] * f_of[i] * jdx) / a_of[i]
    # trapezoidal positions with the new velocities
    x_new = np.empty(13 + 2 * m)
    mid = np.empty(6)
    for j in range(6):
        v = twist[j] + rhs[j]
        mid[j] = h * (twist[j] + 0.5 * rhs[j])
        x_new[7 + j] = v
    for j in range(3):
        x_new[j] = x[j] + mid[j]
    _kernels.quaternion_step_into(x[3:7], mid[3:6], x_new[3:7])
    for i in range(m):
        x_new[13 + i] = q[i] + h * (qdot[i] + 0.5 * dq[i])
        x_new[13 + m + i] = qdot[i] + dq[i]
    for j in range(13 + 2 * m):
        if not math.isfinite(x_new[j]):
            ok = False
    if not ok:
        return False
    new = s.copy()
    new[0:13 + 2 * m] = x_new
    if not elastic_outputs_into(cables, v0, new):
        return False
    s[:] = new
    return True


@_jit
def elastic_outputs_into(cables, v0, s):
    """The outputs that are functions of the elastic plant's state, written into the stacked
    state ``s`` (`elastic_layout`): t, t_drum, stretch, pose, twist and the count of slack cables
    (t not > 0: a stretch <= 0, a damper that would push, or NaN). False if a cable's
    unstretched length L <= 0."""
    m = cables.shape[0]
    x = s[0:13]
    q = s[13:13 + m]
    qdot = s[13 + m:13 + 2 * m]
    base = 13 + 2 * m
    Q, lengths, unit, jac = _geometry(cables, x)
    k, c, dt_dq, e, de = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    ok = elastic_cables_into(cables, v0, lengths, unit, jac, x[7:13], q, qdot, s[base:base + m],
                             s[base + m:base + 2 * m], s[base + 2 * m:base + 3 * m], k, c, dt_dq, e, de)
    o = base + 3 * m
    for j in range(3):
        s[o + j] = x[j]
    _kernels.euler_from_rotation_into(Q, s[o + 3:o + 6])
    count = 0
    for j in range(6):
        s[o + 6 + j] = x[7 + j]
    for i in range(m):
        if not s[base + i] > 0.0:
            count += 1
    s[o + 12] = count
    return ok


# --- numpy API --------------------------------------------------------------------------------------

def elastic_layout(num_cables: int) -> tuple:
    """(name, size) of the rows of the elastic plant's stacked state: the integrated state
    (platform x, then q and q_dot), then the outputs that are functions of it."""
    m = num_cables
    return (("state", 13), ("motor_angles", m), ("motor_speeds", m), ("tensions", m),
            ("drum_tensions", m), ("cable_stretch", m), ("pose", 6), ("twist", 6), ("slack_cables", 1))


def per_cable_vector(name: str, value, m: int, *, positive: bool = False) -> np.ndarray:
    """``value`` (a scalar or m values) as m finite values >= 0 (> 0 if ``positive``), or a
    ValueError naming ``name``, the value and what is allowed."""
    a = np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy() if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    bad = a.shape != (m,) or not np.all(np.isfinite(a)) or (np.any(a <= 0) if positive else np.any(a < 0))
    if bad:
        raise ValueError(f"{name}: {np.asarray(value).tolist()} given; one value or {m} finite values "
                         f"{'> 0' if positive else '>= 0'} required")
    return a


def winch_direction_rows(value, m: int) -> np.ndarray:
    """The unit directions w_i from each drawing point toward its winch, (m, 3): one direction
    for all or one per drawing point (normalised), or a ValueError naming the field."""
    w = np.asarray(value, dtype=float)
    w = np.broadcast_to(w, (m, 3)).copy() if w.shape == (3,) else w
    n = np.linalg.norm(w, axis=-1) if w.ndim == 2 else None
    if w.shape != (m, 3) or not np.all(np.isfinite(w)) or np.any(n < 1e-12):
        raise ValueError(f"winch_directions: {np.asarray(value).tolist()} given; one nonzero 3-vector or "
                         f"{m} of them required (default [0, 0, -1], straight down)")
    return w / n[:, None]


def wrap_angles(model, pose, winch_directions=DOWN) -> np.ndarray:
    """beta_i [rad], the angle each cable turns through at its drawing point at ``pose``."""
    from . import kinematics
    w = winch_direction_rows(winch_directions, model.num_cables)
    u = kinematics.cable_geometry(model, pose).unit
    return np.pi - np.arccos(np.clip(np.sum(w * u, axis=1), -1.0, 1.0))


def equilibrium_lengths(chords, tensions, axial_stiffness, drum_side_length) -> np.ndarray:
    """L_i = (l_i + d_i) / (1 + t_i / EA_i): the unstretched lengths off the drums that carry
    the tensions t_i at the chords l_i (t = EA s / L, s = l + d - L; module docstring)."""
    chords = np.asarray(chords, dtype=float)
    return (chords + drum_side_length) / (1.0 + np.asarray(tensions, dtype=float) / axial_stiffness)


def cable_constants(model, *, axial_stiffness, damping=0.0, drum_side_length=0.0,
                    winch_directions=DOWN, friction_coefficient=0.0, reference_lengths=None) -> np.ndarray:
    """The (m, 17) per-cable constants of the kernels (`CABLE_COLUMNS`). ``reference_lengths``:
    L0 of L = L0 - r q; default l0 + d, so that the encoders' l0 - r q is the unstretched chord."""
    m = model.num_cables
    d = per_cable_vector("drum_side_length", drum_side_length, m)
    L0 = model.reference_lengths + d if reference_lengths is None else \
        per_cable_vector("reference_lengths", reference_lengths, m, positive=True)
    return np.ascontiguousarray(np.column_stack((
        model.attachment_points, model.exit_points, L0, model.winch_ratios, 1.0 / model.winch_ratios,
        model.motor_inertia, per_cable_vector("axial_stiffness", axial_stiffness, m, positive=True),
        per_cable_vector("damping", damping, m), d, winch_direction_rows(winch_directions, m),
        np.full(m, float(friction_coefficient)))), dtype=np.float64)
