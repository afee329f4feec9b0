"""Dynamics of a CDPR (seed paper, Section II-B/C and IV), numpy only.

Platform parameters follow eq. 23, expressed in the base frame as in the paper:
theta_x = [m, m u, m v, m w, h_xx, h_yy, h_zz, h_xy, h_xz, h_yz], with d = [u v w] = PG in the
base frame and H = Q I_G Q^T - m [d]x[d]x the inertia at P written with products of inertia
as in eq. 22. Because every pose dependence lives in theta_x, the regressor Y_x (eq. 21-29)
depends on velocities and accelerations only.

C(x, x_dot) factorisation (used for the reference-velocity form of eq. 30):

    C = [[0, -m [omega x d]x], [0, (1/2)([omega]x H - H [omega]x - [H omega]x)]]

It reproduces eq. 8 (C x_dot = [m w x (w x d); w x H w]) and makes M_dot - 2C skew-symmetric,
the property on which a Slotine-Li style adaptive law (paper's ref. [14]) rests; a factorisation
that only reproduces C x_dot (e.g. [m[w][w]d ; [w]H]) does not have it.
"""

from __future__ import annotations

import numpy as np

from .model import GRAVITY

#: Names of the 10 platform parameters of eq. 23, in order.
PLATFORM_PARAMETER_NAMES = ("m", "mu", "mv", "mw", "hxx", "hyy", "hzz", "hxy", "hxz", "hyz")


def skew(v) -> np.ndarray:
    """[v]x, the cross-product matrix: skew(v) @ w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross3(a, b) -> np.ndarray:
    """a x b of 3-vectors, written out: ``np.cross`` costs ~40 us a call on 3-vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def inertia_from_h(h) -> np.ndarray:
    """H of eq. 22 from h = [h_xx h_yy h_zz h_xy h_xz h_yz] (products of inertia off-diagonal)."""
    return np.array([[h[0], -h[3], -h[4]], [-h[3], h[1], -h[5]], [-h[4], -h[5], h[2]]])


def h_from_inertia(H) -> np.ndarray:
    """Inverse of `inertia_from_h`."""
    return np.array([H[0, 0], H[1, 1], H[2, 2], -H[0, 1], -H[0, 2], -H[1, 2]])


def body_parameters(mass: float, com, inertia_at_com) -> np.ndarray:
    """theta_x of eq. 23 in the platform frame: [m, m c, h of I_P], with I_P = I_G - m [c]x[c]x.

    ``com`` is c = PG in platform coordinates; ``inertia_at_com`` the inertia tensor at G.
    """
    c = np.asarray(com, dtype=float)
    sc = skew(c)
    inertia_p = np.asarray(inertia_at_com, dtype=float) - mass * (sc @ sc)
    return np.concatenate(([mass], mass * c, h_from_inertia(inertia_p)))


def to_base_frame(theta_body, Q) -> np.ndarray:
    """theta_x of eq. 23 in the base frame: m d = Q (m c), H = Q I_P Q^T."""
    theta_body = np.asarray(theta_body, dtype=float)
    H = Q @ inertia_from_h(theta_body[4:10]) @ Q.T
    return np.concatenate((theta_body[0:1], Q @ theta_body[1:4], h_from_inertia(H)))


def platform_parameters(mass: float, com, inertia_at_com, Q=np.eye(3)) -> np.ndarray:
    """theta_x of eq. 23 (base frame) from mass, COM, inertia at COM and orientation Q."""
    return to_base_frame(body_parameters(mass, com, inertia_at_com), Q)


def mass_matrix(theta) -> np.ndarray:
    """M(x) of eq. 7: [[m I, -[m d]x], [[m d]x, H]]."""
    M = np.empty((6, 6))
    M[0:3, 0:3] = theta[0] * np.eye(3)
    smd = skew(theta[1:4])
    M[0:3, 3:6] = -smd
    M[3:6, 0:3] = smd
    M[3:6, 3:6] = inertia_from_h(theta[4:10])
    return M


def coriolis_wrench(theta, twist, reference_twist=None) -> np.ndarray:
    """C(x, x_dot) x_r with the module's skew-compatible C; eq. 8 when x_r = x_dot (default)."""
    w = np.asarray(twist[3:6], dtype=float)
    md = theta[1:4]
    H = inertia_from_h(theta[4:10])
    if reference_twist is None:  # eq. 8 as printed: the factorisation reduces to it
        return np.concatenate((cross3(w, cross3(w, md)), cross3(w, H @ w)))
    wr = np.asarray(reference_twist[3:6], dtype=float)
    force = -cross3(cross3(w, md), wr)
    torque = 0.5 * (cross3(w, H @ wr) - H @ cross3(w, wr) + cross3(wr, H @ w))
    return np.concatenate((force, torque))


def gravity_wrench(theta, gravity: float = GRAVITY) -> np.ndarray:
    """f_g = m g [0 0 -1 -v u 0]^T of Section II-B (gravity wrench at P)."""
    g = gravity
    return np.array([0.0, 0.0, -g * theta[0], -g * theta[2], g * theta[1], 0.0])


def inverse_dynamics(theta, twist, twist_dot, reference_twist=None, gravity: float = GRAVITY):
    """Left-hand side of eq. 6 (and eq. 30): M x_ddot + C(x, x_dot) x_r - f_g."""
    return (mass_matrix(theta) @ np.asarray(twist_dot) + coriolis_wrench(theta, twist, reference_twist)
            - gravity_wrench(theta, gravity))


def _h_map(a) -> np.ndarray:
    """L(a), 3 x 6, with H a = L(a) h for h ordered as in eq. 23 (eq. 24-25 use L(omega_dot))."""
    return np.array([
        [a[0], 0.0, 0.0, -a[1], -a[2], 0.0],
        [0.0, a[1], 0.0, -a[0], 0.0, -a[2]],
        [0.0, 0.0, a[2], 0.0, -a[0], -a[1]],
    ])


def platform_regressor(twist, twist_dot, reference_twist=None, gravity: float = GRAVITY) -> np.ndarray:
    """The 6 x 10 regressor of eq. 21-29: Y theta_x = M x_ddot + C(x, x_dot) x_r - f_g.

    ``twist`` = x_dot gives the velocity of the C factor; ``reference_twist`` = x_r (eq. 30,
    default x_dot) what C multiplies; ``twist_dot`` the acceleration (x_ddot, or x_r_dot).
    Columns as eq. 24 (acceleration), 26-28 (velocity, with A(w) = w w^T - |w|^2 I, the
    corrected eq. 27) and 29 (gravity). Pose-independent: see the module docstring.
    """
    w = np.asarray(twist[3:6], dtype=float)
    wr = w if reference_twist is None else np.asarray(reference_twist[3:6], dtype=float)
    a = np.asarray(twist_dot, dtype=float)
    pdd, wd = a[0:3], a[3:6]
    g = gravity
    sw, swr = skew(w), skew(wr)
    Y = np.zeros((6, 10))
    Y[0:3, 0] = pdd
    Y[2, 0] += g
    Y[0:3, 1:4] = skew(wd) + swr @ sw
    Y[3:6, 1:4] = -skew(pdd)
    Y[3, 2] += g
    Y[4, 1] -= g
    Y[3:6, 4:10] = _h_map(wd) + 0.5 * (sw @ _h_map(wr) - _h_map(cross3(w, wr)) + swr @ _h_map(w))
    return Y


# --- Winch dynamics, eq. 10 and 15-17 -------------------------------------------------------

def friction_torque(qdot, viscous, dry, mu: float = 1000.0) -> np.ndarray:
    """Winch friction of eq. 10: F_v q_dot + F_s tanh(mu q_dot)."""
    qdot = np.asarray(qdot, dtype=float)
    return viscous * qdot + dry * np.tanh(mu * qdot)


def friction_slope(qdot, viscous, dry, mu: float = 1000.0) -> np.ndarray:
    """d(friction)/d(q_dot) of eq. 10, per winch: F_v + F_s mu (1 - tanh^2(mu q_dot))."""
    th = np.tanh(mu * np.asarray(qdot, dtype=float))
    return viscous + dry * mu * (1.0 - th * th)


def friction_regressor(qdot, mu: float = 1000.0) -> np.ndarray:
    """Y_q of eq. 16, m x 2m: [diag tanh(mu q_dot), diag q_dot], so Y_q theta_q = eq. 15."""
    qdot = np.asarray(qdot, dtype=float)
    m = qdot.shape[0]
    Y = np.zeros((m, 2 * m))
    idx = np.arange(m)
    Y[idx, idx] = np.tanh(mu * qdot)
    Y[idx, m + idx] = qdot
    return Y


def friction_parameters(viscous, dry) -> np.ndarray:
    """theta_q of eq. 17: [f_s1 .. f_sm, f_v1 .. f_vm]."""
    return np.concatenate((np.asarray(dry, dtype=float), np.asarray(viscous, dtype=float)))
