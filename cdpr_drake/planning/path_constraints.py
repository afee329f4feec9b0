"""The robot's limits along a fixed path, as linear constraints on (s_ddot, s_dot^2).

A move segment is the straight line x(s) = x_a + s (x_b - x_a), s in [0, 1], in pose space
(`trajectory`: every pose coordinate, the Euler angles included, follows one path parameter).
Along it (docs/studies/planning.md, eq. P1-P6):

(P1) x_dot = a1(s) s_dot,  x_ddot = a1(s) s_ddot + a2(s) s_dot^2, with the twist convention of
     eq. 4: a1 = [dp; S(o) do], a2 = [0; S_dot(o, do) do] (S_dot is linear in o_dot).
(P2) Platform, eq. 6 with W t = M x_ddot + C x_dot - f_g (the convention of `tension`):
     W(s) t = A(s) s_ddot + B(s) s_dot^2 + G(s), A = M a1, B = M a2 + C(x, a1) a1, G = -f_g
     (C x_dot is quadratic in x_dot: C(x, a1 s_dot) a1 s_dot = s_dot^2 C(x, a1) a1).
(P3) Winches, eq. 10 with l = l0 - r q: tau_j = r_j t_j + I_m q_ddot_j + tau_f,j, q_dot_j =
     -l'_j s_dot / r_j, q_ddot_j = -(l'_j s_ddot + l''_j s_dot^2) / r_j, with l' = J a1 and
     l'' = J a2 + J_dot(a1) a1 (eq. 5, J_dot x_dot quadratic in x_dot).
(P4) Motor torque |tau_j| <= tau_max with the friction bounded by phi = F_s + F_v w_max (its
     largest magnitude below the speed limit): a tension cap affine in (s_ddot, s_dot^2),
     g_j <= t_j <= h_j, h_j = (tau_max - phi) / r_j + k_j (l'_j s_ddot + l''_j s_dot^2),
     g_j = h_j - 2 (tau_max - phi) / r_j, k_j = I_m,j / r_j^2.
(P5) Motor speed |q_dot_j| <= w_max: s_dot^2 <= (w_max r_j / l'_j)^2.
(P6) Tensions: t_j in [lo_j, hi_j] = [t_min + margin, t_max - margin] cut by (P4). The wrenches
     the cables can apply form the zonotope {W t : lo <= t <= hi}; its facets (hyperplane
     shifting: Gouttefarde and Gosselin, IEEE T-RO 2006; Bouchard, Moore and Gosselin, ASME
     JMR 2010) are, for each set S of n - 1 = 5 cables with independent columns and c_S the
     unit normal to those columns, +-c_S . w <= sum_{j not in S} max(p_j lo_j, p_j hi_j),
     p_j = +-c_S . w_j. With (P4) each term is a minimum of two affine functions of
     (s_ddot, s_dot^2) (p_j > 0: p_j min(hi_j, h_j); p_j < 0: p_j max(lo_j, g_j)), so one facet
     gives 2^(m - 5) linear rows, one per choice of the terms (their minimum is the sum's), and
     the box must not be empty: h_j >= lo_j, g_j <= hi_j (2 m rows).

Every row reads a_k s_ddot + b_k s_dot^2 <= c_k, and names what binds on it: the m - 5 cables
off the facet, each at t_min, t_max or its motor's torque limit (a facet's wrench has exactly
that tension distribution), or one motor's torque; (P5) gives the bound on s_dot^2 and the
motor that sets it. The rows are exact (no linearisation) except the friction bound phi of
(P4), which errs on the safe side: the rows are a subset of the true feasible set.

One compiled call evaluates a whole grid (`path_rows_into`): the cable geometry, the inverse
dynamics (the `_kernels` of eq. 2-8), the 56 facet normals (cofactors of 5 x 5 minors) and
the rows.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from .. import _kernels
from .._kernels import (_jit, cable_geometry, euler_rate_matrix_derivative_into,
                        euler_rate_matrix_into, inverse_dynamics_into, jacobian_dot_twist_into,
                        rotation_into, to_base_frame_into)

#: What binds on a row, per cable named by it (`PathRows.kinds`).
TENSION_MIN, TENSION_MAX, TORQUE_MAX, TORQUE_MIN, SPEED = 0, 1, 2, 3, 4
KIND_NAMES = ("t_min", "t_max", "torque +limit", "torque -limit", "speed limit")
#: Degenerate facets: |c_S| below this fraction of the product of the columns' norms.
_DEGENERATE = 1e-10


@dataclasses.dataclass(frozen=True)
class Limits:
    """The limits of (P4)-(P6) [N, N m, rad/s] per cable or motor, (m,) arrays.

    Attributes:
        lo, hi: the tension box [t_min + margin, t_max - margin].
        torque_cap: (tau_max - phi) / r, the tension the torque limit allows at rest [N].
        inertia_ratio: k = I_m / r^2 [kg].
        speed: w_max r, the largest cable speed [m/s] (inf: none).
    """

    lo: np.ndarray
    hi: np.ndarray
    torque_cap: np.ndarray
    inertia_ratio: np.ndarray
    speed: np.ndarray

    @classmethod
    def of(cls, model, *, margin: float, viscous, dry) -> "Limits":
        """The model's limits with ``margin`` [N] off both tension bounds, and the friction
        F_v ``viscous``, F_s ``dry`` (one or m values) bounded by phi of (P4)."""
        m = model.num_cables
        r = model.winch_ratios
        viscous = np.broadcast_to(np.asarray(viscous, dtype=float), (m,))
        torque, speed = model.motor_torque_limit, model.motor_speed_limit
        if np.any(np.isfinite(torque) & ~np.isfinite(speed) & (viscous > 0)):
            raise ValueError("motor_speed_limit: inf with a finite motor_torque_limit and viscous "
                             "friction; a speed limit is needed to bound the friction torque")
        with np.errstate(invalid="ignore"):
            phi = np.broadcast_to(np.asarray(dry, dtype=float), (m,)) + \
                np.where(viscous > 0, viscous * speed, 0.0)
            cap = np.where(np.isfinite(torque), (torque - phi) / r, np.inf)
        return cls(lo=model.tension_min + margin, hi=model.tension_max - margin,
                   torque_cap=cap,
                   inertia_ratio=model.motor_inertia / (r * r),
                   speed=model.motor_speed_limit * r)


def facet_subsets(m: int, n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """(subsets (C, n - 1), others (C, m - n + 1)): every set S of n - 1 cables and the rest."""
    subsets = list(itertools.combinations(range(m), n - 1))
    others = [[j for j in range(m) if j not in s] for s in subsets]
    return np.array(subsets, dtype=np.int64), np.array(others, dtype=np.int64)


@_jit
def _det(M, k):
    """det of the leading k x k block of M (Gaussian elimination with partial pivoting; M is
    overwritten)."""
    det = 1.0
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if M[p, c] == 0.0:
            return 0.0
        if p != c:
            for j in range(k):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            det = -det
        det *= M[c, c]
        for r in range(c + 1, k):
            f = M[r, c] / M[c, c]
            for j in range(c, k):
                M[r, j] -= f * M[c, j]
    return det


@_jit
def path_coefficients_into(start, delta, b, a, theta_body, gravity, s, coefficients):
    """(P1)-(P3) at each s[i] into ``coefficients`` = (W, A, B, G, l', l''): W[i] (6, m), A[i],
    B[i], G[i] (6,), l'[i], l''[i] (m,)."""
    W, A, B, G, lp, lpp = coefficients
    m = b.shape[0]
    pose = np.empty(6)
    a1 = np.empty(6)
    a2 = np.zeros(6)
    zero = np.zeros(6)
    Q = np.empty((3, 3))
    S = np.empty((3, 3))
    Sd = np.empty((3, 3))
    theta = np.empty(10)
    jdt = np.empty(m)
    d_o = delta[3:6].copy()
    for i in range(s.shape[0]):
        for k in range(6):
            pose[k] = start[k] + s[i] * delta[k]
        euler_rate_matrix_into(pose[3:6], S)
        euler_rate_matrix_derivative_into(pose[3:6], d_o, Sd)
        for k in range(3):
            a1[k] = delta[k]
            a1[3 + k] = S[k, 0] * d_o[0] + S[k, 1] * d_o[1] + S[k, 2] * d_o[2]
            a2[3 + k] = Sd[k, 0] * d_o[0] + Sd[k, 1] * d_o[1] + Sd[k, 2] * d_o[2]
        rotation_into(pose[3:6], Q)
        to_base_frame_into(theta_body, Q, theta)
        qb, lengths, unit, jac = cable_geometry(b, a, pose[0:3], Q)
        for j in range(m):
            for k in range(6):
                W[i, k, j] = -jac[j, k]
        inverse_dynamics_into(theta, zero, zero, zero, gravity, G[i])
        inverse_dynamics_into(theta, zero, a1, zero, gravity, A[i])
        inverse_dynamics_into(theta, a1, a2, a1, gravity, B[i])
        for k in range(6):
            A[i, k] -= G[i, k]
            B[i, k] -= G[i, k]
        jacobian_dot_twist_into(qb, unit, lengths, a1, jdt)
        for j in range(m):
            v1 = 0.0
            v2 = 0.0
            for k in range(6):
                v1 += jac[j, k] * a1[k]
                v2 += jac[j, k] * a2[k]
            lp[i, j] = v1
            lpp[i, j] = v2 + jdt[j]


@_jit
def path_rows_into(coefficients, limits, subsets, others, rows):
    """(P4)-(P6) rows a s_ddot + b s_dot^2 <= c at each grid point i of the ``coefficients`` of
    `path_coefficients_into`, the ``limits`` (lo, hi, torque cap, inertia ratio) per cable, into
    ``rows`` = (ra, rb, rc (N, K), the kinds (N, K, q) of the q = m - 5 cables each facet row names
    (`PathRows`)). Row order: per subset, sign (+, -) and choice bits (bit e set: cable others[e]
    at its torque limit), then h_j >= lo_j (m rows) and g_j <= hi_j (m rows). A degenerate facet
    gives 0 <= 1."""
    W, A, B, G, lp, lpp = coefficients
    lo, hi, cap, kin = limits
    ra, rb, rc, kinds = rows
    N = W.shape[0]
    m = W.shape[2]
    C = subsets.shape[0]
    q = others.shape[1]
    n1 = subsets.shape[1]
    M = np.empty((n1, n1))
    c = np.empty(6)
    p = np.empty(q)
    for i in range(N):
        row = 0
        for sub in range(C):
            # c_S by cofactors: c_k = (-1)^k det(W_S without row k); |c| against Hadamard's bound
            scale = 1.0
            for e in range(n1):
                col = subsets[sub, e]
                acc = 0.0
                for k in range(6):
                    acc += W[i, k, col] * W[i, k, col]
                scale *= math.sqrt(acc)
            norm = 0.0
            for k in range(6):
                rr = 0
                for r in range(6):
                    if r == k:
                        continue
                    for e in range(n1):
                        M[rr, e] = W[i, r, subsets[sub, e]]
                    rr += 1
                c[k] = (1.0 if k % 2 == 0 else -1.0) * _det(M, n1)
                norm += c[k] * c[k]
            norm = math.sqrt(norm)
            degenerate = norm <= _DEGENERATE * scale
            for sign in range(2):
                sg = 1.0 if sign == 0 else -1.0
                cA = 0.0
                cB = 0.0
                cG = 0.0
                if not degenerate:
                    for k in range(6):
                        ck = sg * c[k] / norm
                        cA += ck * A[i, k]
                        cB += ck * B[i, k]
                        cG += ck * G[i, k]
                    for e in range(q):
                        j = others[sub, e]
                        acc = 0.0
                        for k in range(6):
                            acc += sg * c[k] / norm * W[i, k, j]
                        p[e] = acc
                for choice in range(1 << q):
                    if degenerate:
                        ra[i, row] = 0.0
                        rb[i, row] = 0.0
                        rc[i, row] = 1.0
                        for e in range(q):
                            kinds[i, row, e] = TENSION_MAX
                        row += 1
                        continue
                    a_ = cA
                    b_ = cB
                    c_ = -cG
                    for e in range(q):
                        j = others[sub, e]
                        upper = p[e] >= 0.0        # the cable's upper bound enters the facet
                        if (choice >> e) & 1:
                            # p h_j (upper) or p g_j = p (h_j - 2 cap_j) (lower): +-|p| cap_j
                            c_ += abs(p[e]) * cap[j]
                            a_ -= p[e] * kin[j] * lp[i, j]
                            b_ -= p[e] * kin[j] * lpp[i, j]
                            kinds[i, row, e] = TORQUE_MAX if upper else TORQUE_MIN
                        else:
                            c_ += p[e] * (hi[j] if upper else lo[j])
                            kinds[i, row, e] = TENSION_MAX if upper else TENSION_MIN
                    ra[i, row] = a_
                    rb[i, row] = b_
                    rc[i, row] = c_
                    row += 1
        for j in range(m):
            # h_j >= lo_j:  -k (l' u + l'' x) <= cap - lo ;  g_j <= hi_j:  k (l' u + l'' x) <= hi + cap
            ra[i, row] = -kin[j] * lp[i, j]
            rb[i, row] = -kin[j] * lpp[i, j]
            rc[i, row] = cap[j] - lo[j]
            ra[i, row + m] = kin[j] * lp[i, j]
            rb[i, row + m] = kin[j] * lpp[i, j]
            rc[i, row + m] = hi[j] + cap[j]
            for e in range(q):
                kinds[i, row, e] = TORQUE_MAX
                kinds[i, row + m, e] = TORQUE_MIN
            row += 1


@dataclasses.dataclass(frozen=True)
class PathRows:
    """The constraints of one segment at the grid points s (module docstring).

    Attributes:
        s: (N,) path parameters.
        a, b, c: (N, K) rows a s_ddot + b s_dot^2 <= c.
        x_max: (N,) the bound on s_dot^2 of (P5) (inf: none), set by motor ``x_max_motor``.
        cables: (K, q) the cables each row names (a box row: its cable, repeated).
        kinds: (N, K, q) what each named cable is at (TENSION_MIN, ...).
        W, A, B, G, lp, lpp: the coefficients of (P1)-(P3), for the checks.
    """

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    x_max: np.ndarray
    x_max_motor: np.ndarray
    cables: np.ndarray
    kinds: np.ndarray
    W: np.ndarray
    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    lp: np.ndarray
    lpp: np.ndarray

    def describe(self, i: int, k: int) -> str:
        """What binds on row k at grid point i, in words (cables numbered from 1)."""
        kinds = self.kinds[i, k]
        cables = self.cables[k]
        if k >= self.a.shape[1] - 2 * self.lp.shape[1]:
            return f"motor {cables[0] + 1} {KIND_NAMES[kinds[0]]} (cannot hold the tension box)"
        groups = {}
        for j, kind in zip(cables, kinds):
            groups.setdefault(int(kind), []).append(int(j) + 1)
        parts = []
        for kind in sorted(groups):
            names = ", ".join(str(j) for j in groups[kind])
            what = "cable" if kind in (TENSION_MIN, TENSION_MAX) else "motor"
            parts.append(f"{what}{'s' if len(groups[kind]) > 1 else ''} {names} at "
                         f"{KIND_NAMES[kind]}")
        return "; ".join(parts)


class SegmentPath:
    """One move segment x(s) = x_a + s (x_b - x_a) of a model carrying a constant payload.

    Args:
        model: a `CdprModel` with its motor limits (`model.motor_torque_limit`, ...).
        start, end: the segment's poses [x y z phi theta psi].
        theta_body: (10,) platform-frame parameters of eq. 23 of what moves (platform plus
            payload, `dynamics.body_parameters`).
        limits: the `Limits` (margin, friction bound).
    """

    def __init__(self, model, start, end, theta_body, limits: Limits):
        f64 = _kernels.as_f64
        self.model = model
        self.start = f64(np.asarray(start, dtype=float))
        self.end = f64(np.asarray(end, dtype=float))
        self.delta = f64(self.end - self.start)
        self.theta_body = f64(np.asarray(theta_body, dtype=float))
        self.limits = limits
        m = model.num_cables
        self._subsets, self._others = facet_subsets(m)
        q = self._others.shape[1]
        C = self._subsets.shape[0]
        self.num_rows = C * 2 * (1 << q) + 2 * m
        cables = np.repeat(self._others, 2 * (1 << q), axis=0)
        box = np.repeat(np.tile(np.arange(m), 2)[:, None], q, axis=1)
        self._cables = np.ascontiguousarray(np.vstack((cables, box)))

    def pose(self, s) -> np.ndarray:
        """(N, 6) the poses at s."""
        return self.start + np.asarray(s, dtype=float)[:, None] * self.delta

    def rows(self, s) -> PathRows:
        """The rows at the path parameters s (N,) in one compiled call."""
        s = _kernels.as_f64(np.atleast_1d(np.asarray(s, dtype=float)))
        N, m, K = len(s), self.model.num_cables, self.num_rows
        q = self._others.shape[1]
        W = np.empty((N, 6, m))
        A, B, G = np.empty((N, 6)), np.empty((N, 6)), np.empty((N, 6))
        lp, lpp = np.empty((N, m)), np.empty((N, m))
        coefficients = (W, A, B, G, lp, lpp)
        path_coefficients_into(self.start, self.delta, self.model.attachment_points,
                               self.model.exit_points, self.theta_body, float(self.model.gravity), s, coefficients)
        a, b, c = np.empty((N, K)), np.empty((N, K)), np.empty((N, K))
        kinds = np.empty((N, K, q), dtype=np.int8)
        lim = self.limits
        f64 = _kernels.as_f64
        path_rows_into(coefficients, (f64(lim.lo), f64(lim.hi), f64(lim.torque_cap), f64(lim.inertia_ratio)),
                       self._subsets, self._others, (a, b, c, kinds))
        with np.errstate(divide="ignore"):
            x_each = (lim.speed[None, :] / np.abs(lp)) ** 2
        x_each[~np.isfinite(x_each)] = np.inf
        slack = ~np.isfinite(c)         # no torque limit: the row holds whatever (u, x)
        a[slack], b[slack], c[slack] = 0.0, 0.0, 1.0
        return PathRows(s, a, b, c, x_each.min(axis=1), x_each.argmin(axis=1), self._cables,
                        kinds, W, A, B, G, lp, lpp)
