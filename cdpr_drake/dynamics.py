"""Dynamics of a CDPR (seed paper, Section II-B/C and IV), on compiled kernels.

The platform parameters theta_x of eq. 23 in the base frame (the regressor Y_x of eq. 21-29 then
depends on velocities and accelerations only) and the factorisation of C that makes M_dot - 2C
skew-symmetric: docs/theory/dynamics.md, (D1)-(D2). Each equation is one kernel of `_kernels`.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels as _k
from .model import GRAVITY

#: mu of the dry friction F_s tanh(mu q_dot) of eq. 10 [s / rad], the paper's value.
FRICTION_MU = 1000.0
#: The two readings of the operational sliding variable of eq. 31: s_x = J^+ s_q as the text
#: writes it ("as_printed"), or s_x = J^+ R s_q, unit-consistent with e_x = J^+ R e_q (Section
#: V-B) ("unit_consistent"); they differ by 1/r ~ 44 in effective Gamma_x.
S_X_FORMS = ("as_printed", "unit_consistent")
#: Names of the 10 platform parameters of eq. 23, in order.
PLATFORM_PARAMETER_NAMES = ("m", "mu", "mv", "mw", "hxx", "hyy", "hzz", "hxy", "hxz", "hyz")

_f64 = _k.as_f64  # C-contiguous float64 arguments for the kernels


def skew(v) -> np.ndarray:
    """[v]x, the cross-product matrix: skew(v) @ w = v x w."""
    return _k.computed(_k.skew_into, (3, 3), _f64(v))


def cross3(a, b) -> np.ndarray:
    """a x b of 3-vectors (``np.cross`` is slow on 3-vectors: benchmarks/README.md)."""
    return _k.computed(_k.cross_into, 3, _f64(a), _f64(b))


def inertia_from_h(h) -> np.ndarray:
    """H of eq. 22 from h = [h_xx h_yy h_zz h_xy h_xz h_yz] (products of inertia off-diagonal)."""
    return _k.computed(_k.inertia_from_h_into, (3, 3), _f64(h))


def h_from_inertia(H) -> np.ndarray:
    """Inverse of `inertia_from_h`."""
    return _k.computed(_k.h_from_inertia_into, 6, _f64(H))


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
    return _k.computed(_k.to_base_frame_into, 10, _f64(theta_body), _f64(Q))


def platform_parameters(mass: float, com, inertia_at_com, Q=np.eye(3)) -> np.ndarray:
    """theta_x of eq. 23 (base frame) from mass, COM, inertia at COM and orientation Q."""
    return to_base_frame(body_parameters(mass, com, inertia_at_com), Q)


def mass_matrix(theta) -> np.ndarray:
    """M(x) of eq. 7: [[m I, -[m d]x], [[m d]x, H]]."""
    return _k.computed(_k.mass_matrix_into, (6, 6), _f64(theta))


def coriolis_wrench(theta, twist, reference_twist=None) -> np.ndarray:
    """C(x, x_dot) x_r with the module's skew-compatible C; eq. 8 when x_r = x_dot (default)."""
    twist = _f64(twist)
    # x_r = x_dot: eq. 8 as printed, [w x (w x m d); w x H w], which the factorisation gives exactly
    reference = twist if reference_twist is None else _f64(reference_twist)
    return _k.computed(_k.coriolis_wrench_into, 6, _f64(theta), twist, reference)


def gravity_wrench(theta, gravity: float = GRAVITY) -> np.ndarray:
    """f_g = m g [0 0 -1 -v u 0]^T of Section II-B (gravity wrench at P)."""
    return _k.computed(_k.gravity_wrench_into, 6, _f64(theta), float(gravity))


def inverse_dynamics(theta, twist, twist_dot, reference_twist=None, gravity: float = GRAVITY):
    """Left-hand side of eq. 6 (and eq. 30): M x_ddot + C(x, x_dot) x_r - f_g."""
    twist = _f64(twist)
    reference = twist if reference_twist is None else _f64(reference_twist)
    return _k.computed(_k.inverse_dynamics_into, 6, _f64(theta), twist, _f64(twist_dot), reference, float(gravity))


def _h_map(a) -> np.ndarray:
    """L(a), 3 x 6, with H a = L(a) h for h ordered as in eq. 23 (eq. 24-25 use L(omega_dot))."""
    return _k.computed(_k.h_map_into, (3, 6), _f64(a))


def platform_regressor(twist, twist_dot, reference_twist=None, gravity: float = GRAVITY) -> np.ndarray:
    """The 6 x 10 regressor of eq. 21-29: Y theta_x = M x_ddot + C(x, x_dot) x_r - f_g.

    ``twist`` = x_dot gives the velocity of the C factor; ``reference_twist`` = x_r (eq. 30,
    default x_dot) what C multiplies; ``twist_dot`` the acceleration (x_ddot, or x_r_dot).
    Columns as eq. 24 (acceleration), 26-28 (velocity, with A(w) = w w^T - |w|^2 I, the
    corrected eq. 27) and 29 (gravity). Pose-independent: docs/theory/dynamics.md (D1).
    """
    twist = _f64(twist)
    reference = twist if reference_twist is None else _f64(reference_twist)
    return _k.computed(_k.platform_regressor_into, (6, 10), twist, _f64(twist_dot), reference, float(gravity))


# --- Winch dynamics, eq. 10 and 15-17 -------------------------------------------------------

def _per_winch(qdot, viscous, dry):
    """qdot, viscous, dry as C-contiguous float arrays of one shape (scalars broadcast)."""
    qdot = _f64(qdot)
    viscous, dry = _f64(viscous), _f64(dry)
    if viscous.shape != qdot.shape:
        viscous = _f64(np.broadcast_to(viscous, qdot.shape))
    if dry.shape != qdot.shape:
        dry = _f64(np.broadcast_to(dry, qdot.shape))
    return qdot, viscous, dry


def _per_winch_kernel(kernel, qdot, viscous, dry, mu) -> np.ndarray:
    """``kernel`` (an eq. 10 map per winch) on q_dot of any shape, coefficients broadcast."""
    qdot, viscous, dry = _per_winch(qdot, viscous, dry)
    out = np.empty(qdot.shape)
    kernel(qdot.reshape(-1), viscous.reshape(-1), dry.reshape(-1), float(mu), out.reshape(-1))
    return out


def check_friction_mu(mu: float) -> float:
    """``mu`` of tanh(mu q_dot) (eq. 10-11) if it is finite and positive; else a ValueError."""
    if not (math.isfinite(mu) and mu > 0):
        raise ValueError(f"mu: {mu!r} given; a positive number [s/rad] required (the paper uses 1000)")
    return float(mu)


def friction_torque(qdot, viscous, dry, mu: float = FRICTION_MU) -> np.ndarray:
    """Winch friction of eq. 10: F_v q_dot + F_s tanh(mu q_dot)."""
    return _per_winch_kernel(_k.friction_torque_into, qdot, viscous, dry, mu)


def friction_slope(qdot, viscous, dry, mu: float = FRICTION_MU) -> np.ndarray:
    """d(friction)/d(q_dot) of eq. 10, per winch: F_v + F_s mu (1 - tanh^2(mu q_dot))."""
    return _per_winch_kernel(_k.friction_slope_into, qdot, viscous, dry, mu)


def friction_regressor(qdot, mu: float = FRICTION_MU) -> np.ndarray:
    """Y_q of eq. 16, m x 2m: [diag tanh(mu q_dot), diag q_dot], so Y_q theta_q = eq. 15."""
    qdot = _f64(qdot)
    return _k.computed(_k.friction_regressor_into, (qdot.shape[0], 2 * qdot.shape[0]), qdot, float(mu))


def friction_parameters(viscous, dry) -> np.ndarray:
    """theta_q of eq. 17: [f_s1 .. f_sm, f_v1 .. f_vm]."""
    return np.concatenate((np.asarray(dry, dtype=float), np.asarray(viscous, dtype=float)))
