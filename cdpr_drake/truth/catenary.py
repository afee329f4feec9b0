"""Sagging cables: Irvine's elastic catenary, its stiffness, and the plant step that uses them.

Each cable i hangs in the vertical plane through its drawing point A_i and its platform
attachment point B_i, under its own weight w_i per unstretched length (w = rho g), with axial
stiffness EA_i. Take s the unstretched arc length from B (s = 0) to A (s = L_s), H the
horizontal component of the tension (constant along a cable with no horizontal load) and V the
vertical component of the tension at A (upward); the vertical component at B is then
V_B = V - w L_s, and the tension T(s) = sqrt(H^2 + (V_B + w s)^2), so T_A = sqrt(H^2 + V^2),
T_B = sqrt(H^2 + V_B^2). With a linear elastic law (stretched element ds (1 + T / EA)), the span
from B to A projects onto the horizontal (X, toward A) and the vertical (Z = z_A - z_B) as
(Irvine, *Cable Structures*, 1981, eq. 2.28-2.29; for CDPRs Kozak, Zhou and Wang, IEEE T-RO
2006):

    X = H L_s / EA + (H / w) [asinh(V / H) - asinh(V_B / H)]                         (C1)
    Z = (V L_s - w L_s^2 / 2) / EA + (1 / w) [T_A - T_B]                              (C2)

Written this way both lose every digit as w -> 0 (a difference of nearly equal numbers over w).
The identities asinh a - asinh b = asinh(a sqrt(1 + b^2) - b sqrt(1 + a^2)) and
T_A - T_B = (T_A^2 - T_B^2) / (T_A + T_B) = w L_s (V + V_B) / (T_A + T_B) give, with S = V + V_B,

    asinh(V / H) - asinh(V_B / H) = asinh(w L_s S / (V T_B + V_B T_A))   (V, V_B of one sign)
    (T_A - T_B) / w = L_s S / (T_A + T_B),                                             (C3)

free of cancellation; where V and V_B differ in sign (the cable's lowest point inside the span)
the two asinh add and (C1) is used as written. As w -> 0, X -> H L_s (1 / EA + 1 / T) and
Z -> V L_s (1 / EA + 1 / T): the chord l = L_s (1 + T / EA), the straight elastic cable
(`cables`) exactly, which the tests check to 1e-9.

The drum side. As in the straight model (`cables`), the cable's unstretched length off the
drum is L = L0 - r q and its drum side, from the drum to A, has the fixed stretched length d at
the tension T_A: its unstretched length is d EA / (EA + T_A), so the span's is

    L_s = L - d EA / (EA + T_A).                                                       (C4)

With w -> 0 this is t = EA (l + d - L) / L, the straight law.

Flexibility and stiffness. (C1, C2) give (X, Z) as functions of (H, V, L_s); their derivatives
(the flexibility; ' marks what the asinh and root differences of (C3) give without loss):

    dX/dH = L_s / EA + D - P,   dX/dV = dZ/dH = H (1 / T_A - 1 / T_B) / w,   dZ/dV = L_s / EA + P
    dX/dL_s = H (1 / EA + 1 / T_B),   dZ/dL_s = V_B (1 / EA + 1 / T_B)                  (C5)

with D = [asinh(V / H) - asinh(V_B / H)] / w and P = (V / T_A - V_B / T_B) / w (for V, V_B of
one sign P = H^2 L_s S / ((V T_B + V_B T_A) T_A T_B), and (1 / T_A - 1 / T_B) / w =
-L_s S / ((T_A + T_B) T_A T_B)). Through (C4), L_s depends on (H, V): dL_s = dL + gamma (H dH +
V dV) / T_A, gamma = d EA / (EA + T_A)^2, so the Jacobian of the span equations in (H, V) is
C = C_0 + (dX/dL_s, dZ/dL_s) (x) gamma (H, V) / T_A, and implicit differentiation gives

    d(H, V) = C^-1 [(dX, dZ) - (dX/dL_s, dZ/dL_s) dL].                                  (C6)

B moving by dB changes dX = -e_h . dB (e_h the horizontal unit vector from B toward A) and
dZ = -dB_z. The force of the cable on the platform is along its tangent at B,

    F_B = H e_h + V_B e_z,                                                              (C7)

so dF_B/dB = e_h (x) dH/dB + e_z (x) dV_B/dB - (H / X)(I_h - e_h e_h^T) (the last term is e_h
turning; I_h the horizontal identity), dF_B/dL = e_h dH/dL + e_z dV_B/dL, with
dV_B = dV - w dL_s. This stiffness is symmetric (the cable's elastic and gravitational energy is
a potential in B at fixed L; the tests check it and every derivative against finite differences).
The winch gets T_A (its capstan at A as in `cables`, with the wrap angle of the tangent at A),
with dT_A = (H dH + V dV) / T_A.

Newton's method (`solve_into`). Unknowns (H, V) of one cable, residual r = (X(H, V) - X,
Z(H, V) - Z) with L_s from (C4), Jacobian C. Started from the last step's solution (the state
holds it), a step changes B by h |B_dot| (< 1 mm) and Newton takes 1-2 iterations; a backtracking
line search on |r|_1 (halving the step until |r| falls, H kept >= 0) makes it converge from any
start, including a cold one (`initial_guess`: the straight elastic tension if the cable is
stretched, else the parabola's H = w X / (2 lambda) of the arc length, and V = w L_s / 2 + H Z / X).
Converged when |r|_1 <= 1e-13 (L + X + |Z|). If the warm start fails within `MAX_ITERATIONS`,
the solve is retried from the cold start; if that fails too, the step keeps the last solution
(the forces of the state before, a stale but finite answer) and counts a solver failure
(the plant's ``solver_failures`` output, reported by the metrics as ``plant_solver_failures``).

Slack. A paid-out cable hangs: L_s grows past the chord, H falls, V_B turns negative (the cable
reaches B from below, its lowest point inside the span) and T_B falls toward the weight of the
dip; (C1-C7) hold throughout and the Newton solve follows (its line search keeps H > 0). There is
no unilateral switch: a heavy cable cannot push, and its own weight keeps it in tension. What
does stop holding is the quasi-static assumption (docs/studies/sagging_cables.md): a slack
cable's transverse modes are slow. A cable whose tension at B falls below its span's weight,
T_B < w L_s (sag over span beyond about 1/8, where the chord model's error is no longer small),
is counted as slack (``slack_cables``; with w -> 0 this is the straight model's t <= 0).

Damping. As in the straight model (c = beta k, the tension's rate damped), each end's tension
gets beta dT/dt, dT/dt from the stiffness of the solve: T_B + beta (dT_B/dB . B_dot + dT_B/dL
L_dot) along the tangent at B, T_A + beta (dT_A/dB . B_dot + dT_A/dL L_dot) at the winch; the
damper never pushes (it lowers a tension at most to 0).

The step (`catenary_step_into`): that of `cables.elastic_step_into`, linearly implicit,
(blockdiag(M, I_m) - h D - h^2/4 K) dv = h F + h^2/2 K v, position += h (v + dv/2), with the
stiffness K and the damping D of the catenaries: the platform rows get G_i^T (dF_B/dB) G_i
(G_i = [I, -[Q b_i]x], B_dot = G_i x_dot) and the couplings G_i^T dF_B/dL (-r_i), the winch rows
-r e (dT_A/dB) G_i and r^2 e dT_A/dL, and D the same with beta and the tangent's direction. Each
winch row couples only to x_dot and itself, so it is eliminated (a Schur complement, one rank-one
update per cable) and one 6 x 6 system is solved, as in the straight step. The catenaries are
solved once a step, at the new state (its outputs); the step's start re-uses that solution (a
check that costs one evaluation).

The cable's mass moves with the winch at r q_dot along its length: the lumped inertia of
`cables.lumped_cable_mass` on the motors, as in the straight model; its weight is the catenary's,
so nothing is lumped on the platform; the cable's transverse inertia is neglected (quasi-static).
"""

import math
import typing

import numpy as np

from .. import _kernels
from .cables import advance_into, forces_into, platform_system, pose_outputs_into, winch_changes, winch_state
from .._kernels import _jit
from ..layouts import (CABLE_FORCES_SIZE, CAPSTAN_MU, CAPSTAN_W,
                       CF_DRUM_TENSION, CF_RATIO, CF_RATIO_SLOPE, CF_STRETCH, CF_TENSION,
                       CATENARY_END_SIZE, CE_ACTIVE_A, CE_ACTIVE_B, CE_FORCE,
                       CE_LENGTH_STIFFNESS, CE_PLATFORM_FORCE, CE_SPAN, CE_STIFFNESS, CE_ARC, CE_TANGENT_A,
                       CE_TANGENT_B, CE_TENSION_A, CE_TENSION_A_LENGTH, CE_TENSION_A_POSITION, CE_TENSION_B,
                       CE_TENSION_B_LENGTH, CE_TENSION_B_POSITION, CE_WINCH_TENSION, COL_A, COL_B, COL_DAMPING,
                       COL_DRUM_SIDE, COL_EA, COL_ELASTIC_CAPSTAN, COL_L0, COL_MOTOR_INERTIA, COL_R, COL_WEIGHT,
                       PLANT_CATENARY, PLANT_MEASURED_TENSIONS,
                       PLANT_MOTOR_ANGLES, PLANT_MOTOR_SPEEDS, PLANT_SLACK, PLANT_SOLVER_FAILURES,
                       PLANT_SOLVER_ITERATIONS, PLANT_SOLVER_MAX_ITERATIONS, PLANT_STATE,
                       PLATFORM_STATE_SIZE, PS_SLIDING_SPEED, PS_TIME_STEP, SPAN_SIZE, SPAN_DX_DH, SPAN_DX_DL, SPAN_DX_DV, SPAN_DZ_DL,
                       SPAN_DZ_DV, SPAN_T_A, SPAN_T_B, SPAN_TENSION_INTEGRAL, SPAN_X, SPAN_Z)

#: Newton iterations (each with its line search) before a solve is called failed.
MAX_ITERATIONS = 30
#: Converged when |r|_1 <= TOLERANCE (L + X + |Z|) [m] (module docstring).
TOLERANCE = 1e-13


# --- one span: (C1-C5) ------------------------------------------------------------------------------

@_jit
def _asinhc(y):
    """asinh(y) / y, by its Taylor series where |y| < 1e-4 (error < 1e-21)."""
    if abs(y) < 1e-4:
        y2 = y * y
        return 1.0 - y2 / 6.0 + 0.075 * y2 * y2
    return math.asinh(y) / y


@_jit
def span_into(H, V, L, w, EA, out):
    """Irvine's projections (C1, C2) of a span of unstretched length L with end tension (H, V) at
    A, their derivatives (C5), T_A, T_B and the integral of T ds, into ``out`` (`layouts.SPAN`),
    without cancellation as w -> 0 (C3)."""
    VB = V - w * L
    TA = math.sqrt(H * H + V * V)
    TB = math.sqrt(H * H + VB * VB)
    S = V + VB
    if V * VB > 0.0:
        den = V * TB + VB * TA
        D = L * S / den * _asinhc(w * L * S / den)      # (asinh(V / H) - asinh(V_B / H)) / w
        P = H * H * L * S / (den * TA * TB)              # (V / T_A - V_B / T_B) / w
    elif w == 0.0:                                       # V = V_B = 0: a straight horizontal cable
        D = L / TA
        P = L / TA
    else:                                                # lowest point inside: the terms add
        D = (math.asinh(V / H) - math.asinh(VB / H)) / w
        P = (V / TA - VB / TB) / w
    out[SPAN_X] = H * L / EA + H * D
    out[SPAN_Z] = 0.5 * L * S / EA + L * S / (TA + TB)
    out[SPAN_DX_DH] = L / EA + D - P
    out[SPAN_DX_DV] = -H * L * S / ((TA + TB) * TA * TB)
    out[SPAN_DZ_DV] = L / EA + P
    out[SPAN_DX_DL] = H * (1.0 / EA + 1.0 / TB)
    out[SPAN_DZ_DL] = VB * (1.0 / EA + 1.0 / TB)
    out[SPAN_T_A] = TA
    out[SPAN_T_B] = TB
    # int T ds = [v T + H^2 asinh(v / H)] / (2 w) from V_B to V, by (C3) again
    out[SPAN_TENSION_INTEGRAL] = 0.5 * (L * TA + L * VB * S / (TA + TB) + H * H * D)


@_jit
def _jacobian(H, V, EA, d, span):
    """C of (C6): the span equations' Jacobian in (H, V) with L_s of (C4); (c00, c01, c10, c11)."""
    TA = span[SPAN_T_A]
    gam = d * EA / ((EA + TA) * (EA + TA) * TA)
    return (span[SPAN_DX_DH] + span[SPAN_DX_DL] * gam * H, span[SPAN_DX_DV] + span[SPAN_DX_DL] * gam * V,
            span[SPAN_DX_DV] + span[SPAN_DZ_DL] * gam * H, span[SPAN_DZ_DV] + span[SPAN_DZ_DL] * gam * V)


@_jit
def _residual(X, Z, L, d, w, EA, H, V, span):
    """|r|_1 of the span equations at (H, V) with L_s of (C4) (``span``: `span_into`'s), inf where
    undefined (L_s <= 0, H < 0, not finite)."""
    TA = math.sqrt(H * H + V * V)
    Ls = L - d * EA / (EA + TA)
    if not (Ls > 0.0 and H >= 0.0):
        return math.inf
    span_into(H, V, Ls, w, EA, span)
    r = abs(span[SPAN_X] - X) + abs(span[SPAN_Z] - Z)
    return r if math.isfinite(r) else math.inf


@_jit
def initial_guess(X, Z, L, d, w, EA):
    """A cold start (H, V) for `solve_into` (module docstring): the straight elastic tension of a
    stretched cable (at least its weight), else the parabola's H = w X / (2 lambda) with
    lambda = sqrt(3 ((L_s^2 - Z^2) / X^2 - 1)) of its arc length; V = w L_s / 2 + H Z / X."""
    c = math.sqrt(X * X + Z * Z)
    Ls = L - d
    if Ls < c or X == 0.0:
        T = max(EA * (c + d - L) / L, w * Ls)
        return T * X / c, 0.5 * w * Ls + T * Z / c
    lam = math.sqrt(max(3.0 * ((Ls * Ls - Z * Z) / (X * X) - 1.0), 1e-6))
    H = w * X / (2.0 * lam)
    return H, 0.5 * w * Ls + H * Z / X


@_jit
def solve_into(X, Z, L, d, w, EA, y, span):
    """Newton's method with a backtracking line search (module docstring) for the end tension
    y = (H, V) at A of the cable of unstretched length L off the drum, drum side d, spanning
    (X, Z); starts from and overwrites ``y``. Returns the iterations taken, -1 if it failed (``y``
    then unchanged). ``span`` holds `span_into` at the answer."""
    H, V = y[0], y[1]
    tol = TOLERANCE * (L + X + abs(Z))
    r = _residual(X, Z, L, d, w, EA, H, V, span)
    if r == math.inf:
        return -1
    for k in range(MAX_ITERATIONS):
        if r <= tol:
            y[0], y[1] = H, V
            return k
        c00, c01, c10, c11 = _jacobian(H, V, EA, d, span)
        det = c00 * c11 - c01 * c10
        rx, rz = span[SPAN_X] - X, span[SPAN_Z] - Z
        dH = (c11 * rx - c01 * rz) / det
        dV = (c00 * rz - c10 * rx) / det
        step = 1.0
        for _ in range(40):
            Hn = H - step * dH
            if X == 0.0:            # a vertical cable: H = 0 is the answer, approached from above
                Hn = max(Hn, 0.0)
            rn = _residual(X, Z, L, d, w, EA, Hn, V - step * dV, span)
            if rn < r or rn <= tol:
                break
            step *= 0.5
        else:
            return -1
        H, V, r = Hn, V - step * dV, rn
    return -1


@_jit
def end_forces_into(a, b, L, d, w, EA, y, span, out):
    """At the solved y = (H, V) of the cable from A = ``a`` to B = ``b``: the force on the
    platform F_B (C7) and its stiffness dF_B/dB, dF_B/dL, the tensions T_A, T_B and their
    gradients in B and L (C6), the unit tangents at A and B (pointing into the cable), the
    stretched arc length of the span and L_s, into ``out`` (`layouts.CATENARY_END`; the
    platform force, winch tension and active columns are the caller's)."""
    H, V = y[0], y[1]
    dx, dy, Z = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    X = math.sqrt(dx * dx + dy * dy)
    ex, ey = (dx / X, dy / X) if X > 0.0 else (1.0, 0.0)
    TA = math.sqrt(H * H + V * V)
    Ls = L - d * EA / (EA + TA)
    span_into(H, V, Ls, w, EA, span)
    gam = d * EA / ((EA + TA) * (EA + TA) * TA)
    c00, c01, c10, c11 = _jacobian(H, V, EA, d, span)
    det = c00 * c11 - c01 * c10
    i00, i01, i10, i11 = c11 / det, -c01 / det, -c10 / det, c00 / det
    VB = V - w * Ls
    TB = span[SPAN_T_B]
    lateral = H / X if X > 0.0 else 1.0 / span[SPAN_DX_DH]   # H / X -> 1 / (dX/dH) as X -> 0
    e = (ex, ey, 0.0)
    for j in range(3):
        # d(H, V)/dB_j = C^-1 (dX/dB_j, dZ/dB_j), dX/dB = -e_h, dZ/dB = -e_z
        nz = -1.0 if j == 2 else 0.0
        dH = -i00 * e[j] + i01 * nz
        dV = -i10 * e[j] + i11 * nz
        dvb = dV - w * gam * (H * dH + V * dV)
        out[CE_STIFFNESS + j] = ex * dH
        out[CE_STIFFNESS + 3 + j] = ey * dH
        out[CE_STIFFNESS + 6 + j] = dvb
        out[CE_TENSION_A_POSITION + j] = (H * dH + V * dV) / TA
        out[CE_TENSION_B_POSITION + j] = (H * dH + VB * dvb) / TB
    # H d e_h / dB_h = -(H / X) (I_h - e_h e_h^T)
    out[CE_STIFFNESS + 0] -= lateral * (1.0 - ex * ex)
    out[CE_STIFFNESS + 1] += lateral * ex * ey
    out[CE_STIFFNESS + 3] += lateral * ey * ex
    out[CE_STIFFNESS + 4] -= lateral * (1.0 - ey * ey)
    gH = -(i00 * span[SPAN_DX_DL] + i01 * span[SPAN_DZ_DL])
    gV = -(i10 * span[SPAN_DX_DL] + i11 * span[SPAN_DZ_DL])
    dvb = gV - w * (1.0 + gam * (H * gH + V * gV))
    out[CE_FORCE + 0] = H * ex
    out[CE_FORCE + 1] = H * ey
    out[CE_FORCE + 2] = VB
    out[CE_LENGTH_STIFFNESS + 0] = ex * gH
    out[CE_LENGTH_STIFFNESS + 1] = ey * gH
    out[CE_LENGTH_STIFFNESS + 2] = dvb
    out[CE_TENSION_A] = TA
    out[CE_TENSION_A_LENGTH] = (H * gH + V * gV) / TA
    out[CE_TENSION_B] = TB
    out[CE_TENSION_B_LENGTH] = (H * gH + VB * dvb) / TB
    out[CE_TANGENT_A + 0] = -H * ex / TA
    out[CE_TANGENT_A + 1] = -H * ey / TA
    out[CE_TANGENT_A + 2] = -V / TA
    for j in range(3):
        out[CE_TANGENT_B + j] = out[CE_FORCE + j] / TB
    out[CE_ARC] = Ls + span[SPAN_TENSION_INTEGRAL] / EA
    out[CE_SPAN] = Ls


@_jit
def solve_cable(X, Z, L, d, w, EA, y, span, counts):
    """`solve_into` from ``y`` (the last solution), then from the cold start (`initial_guess`);
    ``counts`` += [iterations, 0, failures] and counts[1] = max(counts[1], iterations). False (y
    kept) if both failed."""
    k = solve_into(X, Z, L, d, w, EA, y, span)
    spent = MAX_ITERATIONS if k < 0 else 0
    if k < 0:
        cold = np.empty(2)
        cold[0], cold[1] = initial_guess(X, Z, L, d, w, EA)
        k = solve_into(X, Z, L, d, w, EA, cold, span)
        if k >= 0:
            y[0], y[1] = cold[0], cold[1]
    if k < 0:
        counts[2] += 1.0
        return False
    counts[0] += spent + k
    counts[1] = max(counts[1], spent + k)
    return True


@_jit
def catenary_cables_into(cables, v0, x, q, qdot, y, end, forces, counts):
    """Every cable at the platform state x and the winch angles q (rates x's twist, q_dot): its
    solution ``y`` (m x 2, solved from its values in place, `solve_cable`), the rows of ``end``
    (m x `layouts.CATENARY_END`: `end_forces_into`, then the damped platform force and winch
    tension and whether each end is taut), t = |force on the platform|, t_drum = capstan ratio x
    winch tension (the wrap angle of the tangent at A), the stretch arc + d - L, the capstan
    ratio and its slope: those rows of ``forces`` (`layouts.CABLE_FORCES` x m). False if a
    cable's L <= 0 (a solve that fails is counted in ``counts`` and keeps the last solution)."""
    m = cables.shape[0]
    t, t_drum, stretch = forces[CF_TENSION], forces[CF_DRUM_TENSION], forces[CF_STRETCH]
    ratio, ratio_slope = forces[CF_RATIO], forces[CF_RATIO_SLOPE]
    Q = np.empty((3, 3))
    _kernels.quaternion_to_rotation_into(x[3:7], Q)
    span = np.empty(SPAN_SIZE)
    unit = np.empty((m, 3))
    b = np.empty(3)
    c = np.empty(3)
    for i in range(m):
        for j in range(3):
            c[j] = Q[j, 0] * cables[i, COL_B] + Q[j, 1] * cables[i, COL_B + 1] + Q[j, 2] * cables[i, COL_B + 2]
            b[j] = x[j] + c[j]
        a = cables[i, COL_A:COL_A + 3]
        r = cables[i, COL_R]
        L = cables[i, COL_L0] - r * q[i]
        dx, dy = a[0] - b[0], a[1] - b[1]
        if not L > 0.0:
            return False
        EA, d, w = cables[i, COL_EA], cables[i, COL_DRUM_SIDE], cables[i, COL_WEIGHT]
        solve_cable(math.sqrt(dx * dx + dy * dy), a[2] - b[2], L, d, w, EA, y[i], span, counts)
        row = end[i]
        end_forces_into(a, b, L, d, w, EA, y[i], span, row)
        # dT/dt of each end from the stiffness: B_dot = v + omega x c, L_dot = -r q_dot
        Ldot = -r * qdot[i]
        rate_a = row[CE_TENSION_A_LENGTH] * Ldot
        rate_b = row[CE_TENSION_B_LENGTH] * Ldot
        for j in range(3):
            k1, k2 = (j + 1) % 3, (j + 2) % 3
            bd = x[7 + j] + x[10 + k1] * c[k2] - x[10 + k2] * c[k1]
            rate_a += row[CE_TENSION_A_POSITION + j] * bd
            rate_b += row[CE_TENSION_B_POSITION + j] * bd
        beta = cables[i, COL_DAMPING]
        # the damper never pushes: where it would lower a tension below 0, that end carries 0
        # and its linearisation is 0 (`layouts.CATENARY_END`'s active columns)
        tb = row[CE_TENSION_B] + beta * rate_b
        ta = row[CE_TENSION_A] + beta * rate_a
        row[CE_ACTIVE_B] = 1.0 if tb > 0.0 else 0.0
        row[CE_ACTIVE_A] = 1.0 if ta > 0.0 else 0.0
        tb, ta = max(tb, 0.0), max(ta, 0.0)
        for j in range(3):
            row[CE_PLATFORM_FORCE + j] = tb * row[CE_TANGENT_B + j]
            unit[i, j] = row[CE_TANGENT_A + j]
        row[CE_WINCH_TENSION] = ta
        t[i] = tb
        stretch[i] = row[CE_ARC] + d - L
    winch = COL_ELASTIC_CAPSTAN + CAPSTAN_W
    _kernels.capstan_into(cables[:, winch:winch + 3], cables[:, COL_ELASTIC_CAPSTAN + CAPSTAN_MU], cables[:, COL_R], v0,
                          unit, qdot, ratio, ratio_slope)
    for i in range(m):
        t_drum[i] = ratio[i] * end[i, CE_WINCH_TENSION]
    return True


@_jit
def catenary_step_into(cables, settings, sensor, sample, rows, payload, tau, friction, external, s):
    """One step of the catenary plant (`systems.plant`; module docstring, "The step"), on the
    stacked state ``s`` whose parts start at ``rows``
    (`layouts.catenary_plant_layout(m).offsets(layouts.CATENARY_FIELDS)`), with the arguments of
    `cables.elastic_step_into` (``cables`` per `layouts.CATENARY_CABLES`). Returns False (``s``
    unchanged) if the new state is not finite, a cable is wound in beyond its length or the
    step's matrix is singular; a catenary that fails to solve is counted, not refused."""
    m = cables.shape[0]
    r, im = cables[:, COL_R], cables[:, COL_MOTOR_INERTIA]
    h, v0 = settings[PS_TIME_STEP], settings[PS_SLIDING_SPEED]
    x, q, qdot = winch_state(s, rows, m)
    twist = x[7:13]
    # the forces at the start of the step (the catenaries were solved at this state)
    y = _kernels._part(s, rows, PLANT_CATENARY, 2 * m).copy().reshape((m, 2))
    counts = np.zeros(3)
    end = np.empty((m, CATENARY_END_SIZE))
    forces = np.empty((CABLE_FORCES_SIZE, m))
    ok = catenary_cables_into(cables, v0, x, q, qdot, y, end, forces, counts)
    t_drum, e, de = forces[CF_DRUM_TENSION], forces[CF_RATIO], forces[CF_RATIO_SLOPE]
    Q = np.empty((3, 3))
    _kernels.quaternion_to_rotation_into(x[3:7], Q)
    S, rhs = platform_system(settings, payload, Q, twist, external)
    hh4 = 0.25 * h * h
    G = np.empty((3, 6))                 # B_dot = G x_dot: [I, -[c]x], c = Q b_i
    PG = np.empty((3, 6))
    col = np.empty((m, 6))               # the platform rows' coupling to q_dot_i
    row_q = np.empty((m, 6))             # winch row i's coupling to x_dot
    a_of = np.empty(m)
    bq = np.empty(m)
    c = np.empty(3)
    bd = np.empty(3)
    kv = np.empty(3)
    for i in range(m):
        ce = end[i]
        for j in range(3):
            c[j] = Q[j, 0] * cables[i, COL_B] + Q[j, 1] * cables[i, COL_B + 1] + Q[j, 2] * cables[i, COL_B + 2]
        for j in range(3):
            for k in range(3):
                G[j, k] = 1.0 if j == k else 0.0
        G[0, 3], G[0, 4], G[0, 5] = 0.0, c[2], -c[1]
        G[1, 3], G[1, 4], G[1, 5] = -c[2], 0.0, c[0]
        G[2, 3], G[2, 4], G[2, 5] = c[1], -c[0], 0.0
        beta = cables[i, COL_DAMPING]
        gb, ga = ce[CE_ACTIVE_B], ce[CE_ACTIVE_A]
        # B_dot, L_dot and the elastic force's rate K v at the start
        Ldot = -r[i] * qdot[i]
        for j in range(3):
            bd[j] = 0.0
            for k in range(6):
                bd[j] += G[j, k] * twist[k]
        rate_a = ce[CE_TENSION_A_LENGTH] * Ldot
        for j in range(3):
            rate_a += ce[CE_TENSION_A_POSITION + j] * bd[j]
            kv[j] = ce[CE_LENGTH_STIFFNESS + j] * Ldot
            for k in range(3):
                kv[j] += ce[CE_STIFFNESS + 3 * j + k] * bd[k]
        # P = h beta u_B (dT_B/dB)^T + h^2/4 dF_B/dB: the platform rows get -G^T P G
        for j in range(3):
            for k in range(6):
                acc = 0.0
                for n in range(3):
                    pjn = gb * (h * beta * ce[CE_TANGENT_B + j] * ce[CE_TENSION_B_POSITION + n]
                                + hh4 * ce[CE_STIFFNESS + 3 * j + n])
                    acc += pjn * G[n, k]
                PG[j, k] = acc
        for p in range(6):
            for k in range(6):
                acc = 0.0
                for j in range(3):
                    acc += G[j, p] * PG[j, k]
                S[p, k] -= acc
        # couplings: platform rows <- q_dot_i, winch row i <- x_dot
        for p in range(6):
            acc = 0.0
            for j in range(3):
                acc += G[j, p] * (h * beta * ce[CE_TENSION_B_LENGTH] * ce[CE_TANGENT_B + j]
                                  + hh4 * ce[CE_LENGTH_STIFFNESS + j])
            col[i, p] = gb * r[i] * acc
            acc = 0.0
            for j in range(3):
                acc += ce[CE_TENSION_A_POSITION + j] * G[j, p]
            row_q[i, p] = ga * r[i] * e[i] * (h * beta + hh4) * acc
        a_of[i] = (im[i] + h * (friction[m + i] + r[i] * ce[CE_WINCH_TENSION] * de[i])
                   - ga * (h * beta + hh4) * r[i] * r[i] * e[i] * ce[CE_TENSION_A_LENGTH])
        bq[i] = h * (tau[i] - friction[i] - r[i] * t_drum[i]) - 0.5 * h * h * ga * r[i] * e[i] * rate_a
        # rhs_x += G^T (h f + h^2/2 K v)
        for p in range(6):
            acc = 0.0
            for j in range(3):
                acc += G[j, p] * (h * ce[CE_PLATFORM_FORCE + j] + 0.5 * h * h * gb * kv[j])
            rhs[p] += acc
    # eliminate the winch rows (Schur complement): S -= col row / a, rhs -= col bq / a
    for i in range(m):
        for p in range(6):
            rhs[p] -= col[i, p] * bq[i] / a_of[i]
            for k in range(6):
                S[p, k] -= col[i, p] * row_q[i, k] / a_of[i]
    dq, solved = winch_changes(S, rhs, row_q, np.ones(m), bq, a_of)
    new = s.copy()
    if not (advance_into(x, q, qdot, rhs, dq, h, rows, new) and ok and solved):
        return False
    _kernels._part(new, rows, PLANT_CATENARY, 2 * m)[:] = y.reshape(2 * m)
    if not catenary_outputs_into(cables, v0, sensor, sample, rows, new, counts):
        return False
    s[:] = new
    return True


@_jit
def catenary_outputs_into(cables, v0, sensor, sample, rows, s, counts):
    """Solves the catenaries at the state of ``s`` (from its ``catenary_solution``) and writes
    the outputs that are functions of the state (those of `cables.elastic_outputs_into`, t the
    tension at B and the slack count of T_B < w L_s) and the solver's counts (``counts`` of the
    step so far added); False if a cable's L <= 0."""
    m = cables.shape[0]
    x = _kernels._part(s, rows, PLANT_STATE, PLATFORM_STATE_SIZE)
    y = _kernels._part(s, rows, PLANT_CATENARY, 2 * m).reshape((m, 2))
    end = np.empty((m, CATENARY_END_SIZE))
    forces = np.empty((CABLE_FORCES_SIZE, m))
    if not catenary_cables_into(cables, v0, x, _kernels._part(s, rows, PLANT_MOTOR_ANGLES, m),
                                _kernels._part(s, rows, PLANT_MOTOR_SPEEDS, m), y, end, forces, counts):
        return False
    t, drum = forces_into(forces, rows, s)
    _kernels.tension_sensors_into(sensor, sample, t, drum, _kernels._part(s, rows, PLANT_MEASURED_TENSIONS, m))
    Q = np.empty((3, 3))
    _kernels.quaternion_to_rotation_into(x[3:7], Q)
    pose_outputs_into(x, Q, rows, s)
    count = 0
    for i in range(m):
        if not t[i] > cables[i, COL_WEIGHT] * end[i, CE_SPAN]:
            count += 1
    _kernels._part(s, rows, PLANT_SLACK, 1)[0] = count
    _kernels._part(s, rows, PLANT_SOLVER_ITERATIONS, 1)[0] += counts[0]
    iters = _kernels._part(s, rows, PLANT_SOLVER_MAX_ITERATIONS, 1)
    iters[0] = max(iters[0], counts[1])
    _kernels._part(s, rows, PLANT_SOLVER_FAILURES, 1)[0] += counts[2]
    return True


# --- numpy API: one cable, and the static analysis of a pose --------------------------------------

def cable_state(a, b, length, drum_side_length, axial_stiffness, weight, solution=None):
    """The catenary from A = ``a`` to B = ``b`` (3-vectors, m) of unstretched length ``length``
    off the drum, at rest: ((H, V) (2,), the `layouts.CATENARY_END` row (end_forces_into; its
    damping columns unset), Newton's iterations), from ``solution`` or the cold start; a
    ValueError if it does not converge."""
    a, b = _kernels.as_f64(a), _kernels.as_f64(b)
    dx = a - b
    X, Z = math.hypot(dx[0], dx[1]), float(dx[2])
    L, d, EA, w = float(length), float(drum_side_length), float(axial_stiffness), float(weight)
    y = np.array(initial_guess(X, Z, L, d, w, EA) if solution is None else solution, dtype=float)
    span = np.empty(SPAN_SIZE)
    k = solve_into(X, Z, L, d, w, EA, y, span)
    if k < 0:
        raise ValueError(f"catenary: no solution found for the span (X, Z) = ({X}, {Z}) m of unstretched "
                         f"length {L} m (drum side {d} m, EA {EA} N, w {w} N/m)")
    row = np.zeros(CATENARY_END_SIZE)
    end_forces_into(a, b, L, d, w, EA, y, span, row)
    return y, row, k


@_jit
def length_for_tension_into(a, b, tension, d, w, EA, y, span, row):
    """The unstretched length L off the drum whose catenary from A = ``a`` to B = ``b`` has the
    tension ``tension`` at B: Newton on L with dT_B/dL of (C6), from the straight cable's
    (l + d) / (1 + t / EA), each L's catenary solved from ``y`` (`solve_cable`: (0, 0) is a
    cold start), until T_B is ``tension`` to 1e-10. Returns L (``y`` and ``row``,
    `end_forces_into`'s, at it), -1 if it failed."""
    dx, dy, Z = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    X = math.sqrt(dx * dx + dy * dy)
    L = (math.sqrt(X * X + Z * Z) + d) / (1.0 + tension / EA)
    counts = np.zeros(3)
    for _ in range(MAX_ITERATIONS):
        if not (L > 0.0 and solve_cable(X, Z, L, d, w, EA, y, span, counts)):
            return -1.0
        end_forces_into(a, b, L, d, w, EA, y, span, row)
        # 1e-10 of the tension: above what the span's own tolerance leaves (~1e-11)
        if abs(row[CE_TENSION_B] - tension) <= 1e-10 * tension:
            return L
        L -= (row[CE_TENSION_B] - tension) / row[CE_TENSION_B_LENGTH]
    return -1.0


@_jit
def rest_cables_into(a, b, t, d, w, EA, lengths, solutions, rows):
    """`length_for_tension_into` for every cable i (A_i = a[i], B_i = b[i], tension t[i] at B),
    from and into ``solutions`` (m x 2); False if one failed."""
    span = np.empty(SPAN_SIZE)
    for i in range(a.shape[0]):
        lengths[i] = length_for_tension_into(a[i], b[i], t[i], d[i], w[i], EA[i], solutions[i], span, rows[i])
        if lengths[i] < 0.0:
            return False
    return True


def length_for_tension(a, b, tension, drum_side_length, axial_stiffness, weight):
    """(L, (H, V), the `cable_state` row) of the catenary from A to B with ``tension`` at B
    (`length_for_tension_into`), or a ValueError."""
    y, row = np.zeros(2), np.zeros(CATENARY_END_SIZE)
    L = length_for_tension_into(_kernels.as_f64(a), _kernels.as_f64(b), float(tension), float(drum_side_length),
                                float(weight), float(axial_stiffness), y, np.empty(SPAN_SIZE), row)
    if L < 0.0:
        raise ValueError(f"catenary: no unstretched length found with tension {tension} N at B")
    return L, y, row


class CableStatics(typing.NamedTuple):
    """The cables of a pose at rest (`statics`); arrays over the m cables."""
    tensions: np.ndarray          # (m,) T_B [N], at the platform (the tension distribution's t)
    tensions_a: np.ndarray        # (m,) T_A [N], at the drawing points
    tangents: np.ndarray          # (m, 3) unit tangents at B, from B into the cable (F_B / T_B)
    tangents_a: np.ndarray        # (m, 3) unit tangents at A, from A into the cable
    chord_angles: np.ndarray      # (m,) angle [rad] between the tangent at B and the chord B -> A
    chords: np.ndarray            # (m,) |A - B| [m]
    arc_lengths: np.ndarray       # (m,) the stretched span [m]
    sags: np.ndarray              # (m,) the largest vertical distance of the cable below its chord [m]
    lengths: np.ndarray           # (m,) L, unstretched off the drum [m] (span and drum side)
    solutions: np.ndarray         # (m, 2) (H, V) at A [N]
    wrench_matrix: np.ndarray     # (6, m): column i [u_B,i; (Q b_i) x u_B,i], W t = -f_g
    iterations: int               # of the fixed point t -> distribute(W(t))


def _sag(a, b, row, solution, drum_side_length, axial_stiffness, weight, samples=65):
    """The largest vertical distance of the cable below its chord: the curve from B at the
    unstretched arc s (the span of length s with vertical tension V_B + w s at its upper end)."""
    H, V = solution
    Ls = row[CE_SPAN]
    VB = V - weight * Ls
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    X = math.hypot(d[0], d[1])
    span = np.empty(SPAN_SIZE)
    worst = 0.0
    for s in np.linspace(0.0, Ls, samples)[1:-1]:
        span_into(H, VB + weight * s, s, weight, axial_stiffness, span)
        chord_z = d[2] * span[SPAN_X] / X if X > 0 else span[SPAN_Z]
        worst = max(worst, chord_z - span[SPAN_Z])
    return worst


def _cable_columns(model, cables):
    """(d, EA, w) per cable of ``cables`` (`cables.ElasticCatenaryCables`), each a ValueError
    naming its field if bad."""
    from ..model import per_cable
    m = model.num_cables
    return (per_cable("cables.drum_side_length", cables.drum_side_length, m),
            per_cable("cables.axial_stiffness", cables.axial_stiffness, m, positive=True),
            per_cable("cables.linear_mass", cables.linear_mass, m) * model.gravity)


def rest_tensions(model, pose, columns, wrench, distribute_into, *, tolerance=1e-9, max_iterations=50):
    """The fixed point t -> distribute(W(t)) of a pose at rest (`statics`): W's columns
    [u_B; (Q b) x u_B] the catenaries' tangents at B carrying t at B, from the straight cables'
    W. ``columns``: (d, EA, w) per cable; ``distribute_into(W, wrench, out)`` writes t and
    returns its feasibility. Returns (t, L, solutions, rows of `layouts.CATENARY_END`, feasible,
    iterations, W); where a distribution is infeasible (or a tension cannot be carried: 0 at B
    needs an endless cable) the pose is infeasible, returned at once."""
    from .. import kinematics
    d, EA, w = columns
    m = model.num_cables
    geo = kinematics.cable_geometry(model, pose)
    arm = geo.qb
    B = np.ascontiguousarray(pose[0:3] + arm)
    a = _kernels.as_f64(model.exit_points)
    W = np.ascontiguousarray(-geo.jacobian.T)
    t, before = np.empty(m), np.full(m, np.nan)
    lengths, solutions, rows = np.empty(m), np.zeros((m, 2)), np.zeros((m, CATENARY_END_SIZE))
    for k in range(1, max_iterations + 1):
        feasible = distribute_into(W, wrench, t)
        if not (feasible and rest_cables_into(a, B, t, d, w, EA, lengths, solutions, rows)):
            return t, lengths, solutions, rows, False, k, W
        tangents = rows[:, CE_TANGENT_B:CE_TANGENT_B + 3]
        W[0:3] = tangents.T
        W[3:6] = np.cross(arm, tangents).T
        if np.abs(t - before).max() <= tolerance * np.abs(t).max():
            break
        before = t.copy()
    return t, lengths, solutions, rows, feasible, k, W


def statics(model, pose, cables, *, mass: float = 0.0, com=(0.0, 0.0, 0.0), method: str | None = None,
            tolerance: float = 1e-9, max_iterations: int = 50) -> CableStatics:
    """The catenary cables of ``model`` (per `cables.ElasticCatenaryCables` ``cables``) holding
    the platform (and a payload ``mass`` at ``com``, platform frame) at rest at ``pose``: the
    tensions at B are the tension distribution (``method``, `tension.distribute`) of the
    catenaries' wrench matrix, whose columns are the tangents at B for those tensions
    (`rest_tensions`, to ``tolerance`` of the largest tension); each cable's L then carries
    its t at B (`length_for_tension_into`)."""
    from .. import dynamics, kinematics, tension
    pose = np.asarray(pose, dtype=float)
    columns = _cable_columns(model, cables)
    Q = kinematics.rotation(pose[3:6])
    body = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    if mass:
        body = body + dynamics.body_parameters(mass, np.asarray(com, dtype=float), np.zeros((3, 3)))
    wrench = -dynamics.gravity_wrench(dynamics.to_base_frame(body, Q), model.gravity)
    method = method or ("polygon" if model.num_cables == 8 else "qp")

    def distribute_into(W, f, out):
        result = tension.distribute(W, f, model.tension_min, model.tension_max, method)
        out[:] = result.tensions
        return result.feasible

    t, lengths, solutions, rows, feasible, k, W = rest_tensions(
        model, pose, columns, wrench, distribute_into, tolerance=tolerance, max_iterations=max_iterations)
    if not feasible:
        raise ValueError(f"catenary.statics: the pose {pose.tolist()} is not held at rest (tensions "
                         f"{t.tolist()} N for the bounds [{model.tension_min}, {model.tension_max}] N)")
    B = pose[0:3] + model.attachment_points @ Q.T
    chord = model.exit_points - B
    chords = np.linalg.norm(chord, axis=1)
    tangents = rows[:, CE_TANGENT_B:CE_TANGENT_B + 3].copy()
    cosines = np.einsum("ij,ij->i", tangents, chord) / chords
    d, EA, w = columns
    return CableStatics(
        tensions=rows[:, CE_TENSION_B].copy(), tensions_a=rows[:, CE_TENSION_A].copy(), tangents=tangents,
        tangents_a=rows[:, CE_TANGENT_A:CE_TANGENT_A + 3].copy(),
        chord_angles=np.arccos(np.clip(cosines, -1.0, 1.0)), chords=chords, arc_lengths=rows[:, CE_ARC].copy(),
        sags=np.array([_sag(model.exit_points[i], B[i], rows[i], solutions[i], d[i], EA[i], w[i])
                       for i in range(model.num_cables)]),
        lengths=lengths, solutions=solutions, wrench_matrix=W, iterations=k)


def sagging_workspace(model, cables, positions, masses, com, *, tolerance=1e-6) -> dict:
    """The static workspace with sagging cables against straight ones, at ``positions`` (N, 3),
    orientation 0, for each payload mass of ``masses`` at ``com``: a position is feasible when
    the tension distribution holds it for every mass, with the straight cables' W and bounds
    (`workspace.feasible`) or with the catenaries' W (`rest_tensions`, to ``tolerance``) and
    each cable at least its chord's weight w l_i at B (the plant's slack threshold: a heavy
    cable cannot carry less than about its weight at its lower end, and there the chord model
    no longer holds). Returns the two masks and, over the positions feasible both ways, the
    largest angle between a tangent at B and its chord [rad] and the largest change of a
    tension from the straight distribution [N]."""
    from .. import kinematics, tension, workspace
    positions = np.asarray(positions, dtype=float)
    poses = np.column_stack((positions, np.zeros((len(positions), 3))))
    columns = _cable_columns(model, cables)
    straight = np.ones(len(poses), dtype=bool)
    sagging = np.ones(len(poses), dtype=bool)
    angle, change = np.zeros(len(poses)), np.zeros(len(poses))
    for mass in masses:
        wrenches = workspace.static_wrench(model, poses, mass, com)
        straight &= workspace.feasible(model, poses, wrenches)
        for n, pose in enumerate(poses):
            geo = kinematics.cable_geometry(model, pose)
            low = np.maximum(model.tension_min, columns[2] * geo.lengths)

            def distribute_into(W, f, out):
                result = tension.distribute(W, f, low, model.tension_max, "polygon")
                out[:] = result.tensions
                return result.feasible

            t, _, _, rows, feasible, _, _ = rest_tensions(model, pose, columns, wrenches[n], distribute_into,
                                                          tolerance=tolerance)
            sagging[n] &= feasible
            if not (feasible and straight[n]):
                continue
            chord = model.exit_points - (pose[0:3] + geo.qb)
            cosines = np.einsum("ij,ij->i", rows[:, CE_TANGENT_B:CE_TANGENT_B + 3], chord) / geo.lengths[:, None].T[0]
            angle[n] = max(angle[n], np.arccos(np.clip(cosines, -1.0, 1.0)).max())
            t_straight = tension.distribute(-geo.jacobian.T, wrenches[n], model.tension_min, model.tension_max,
                                            "polygon").tensions
            change[n] = max(change[n], np.abs(t - t_straight).max())
    both = straight & sagging
    return {"straight": straight, "sagging": sagging, "max_chord_angle_rad": float(angle[both].max(initial=0.0)),
            "max_tension_change_n": float(change[both].max(initial=0.0))}


def catenary_constants(model, cables, friction, extra_inertia=0.0) -> np.ndarray:
    """The (m, `layouts.CATENARY_CABLES`) per-cable constants of the catenary kernels: those of
    `cables.cable_constants`, then each cable's weight per length w = rho g."""
    from ..model import per_cable
    from .cables import cable_constants
    w = per_cable("cables.linear_mass", cables.linear_mass, model.num_cables) * model.gravity
    return np.ascontiguousarray(np.column_stack((cable_constants(model, cables, friction, extra_inertia), w)))
