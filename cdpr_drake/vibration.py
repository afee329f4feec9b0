"""Vibration modes of the elastic CDPR held by its joint PD: why a realistic run rings.

After the pick and the drop, a run on elastic cables (`scenarios/cogiro_realistic.yaml`) rings
at ~1.4 Hz for 10-15 s in the true pose, the tensions and the estimates. That is neither a
cable mode alone (the platform on its cables with the motors free: 2.7-5.8 Hz) nor a mode of
the rigid model: it is the platform on each cable's spring k_i = EA_i / L_i in series with the
motor held by the PD's joint stiffness K_p, whose length stiffness K_p / r_i^2 (5.9e4 N/m for
CoGiRo's K_p = 30 N m / rad, r = 22.5 mm) is of the cable's order (~1.7e4 N/m for 15 m).

Linearised about a static pose x0 (the platform at rest, each cable carrying its rest tension
t_i), in the coordinates z = [dx (6: dp and the small rotation dphi, base frame); dq (m)]:

    stretch rate      s_dot = J x_dot + R q_dot        (s = l + d - L, L = L0 - r q: `cables`)
    M_bar z_ddot + D_bar z_dot + K_bar z = 0,
    M_bar = blockdiag(M(theta), I_m),
    K_bar = B^T diag(k) B + blockdiag(0, K_p),   D_bar = B^T diag(beta k) B + blockdiag(0, K_d),
    B = [J, R],  k_i = EA_i / L_i,  L_i = (l_i + d_i) / (1 + t_i / EA_i),

with J the Jacobian of eq. 3, R = diag(r), M(theta) of eq. 7 (platform and payload) and each
motor held by its PD about its static torque: tau = tau_0 - K_p dq - K_d dq_dot (eq. 12 with
e_q = -dq, its wrench returned to the motors by a tension distribution that passes it
through: R W^+ W R^-1 K_p, which on the platform's modes is K_p; the two null-space
directions of W then only change the internal tensions). The eigenvalues lambda of the
first-order system [[0, I], [-M_bar^-1 K_bar, -M_bar^-1 D_bar]] give each oscillatory mode's
frequency |Im lambda| / 2 pi and damping ratio -Re lambda / |lambda|.

Neglected, each small at CoGiRo's values: the geometric stiffness t_i / l_i of the cables'
rotation (~30 N/m against ~1.7e4 N/m), the lumped cable mass, the winch friction's slope, the
capstan coupling, and the dual-space feedforward (a function of the desired trajectory, not of
the state). `tests/test_vibration.py` checks the frequency and the damping ratio against the
elastic plant's own step under a per-step joint PD.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .truth import cables
from . import dynamics, kinematics
from .model import CdprModel, per_cable


@dataclasses.dataclass(frozen=True)
class Modes:
    """The oscillatory modes, slowest first: ``frequencies`` [Hz] (damped, |Im lambda| / 2 pi),
    ``damping_ratios`` (-Re lambda / |lambda|) and ``shapes`` (2(6 + m), one column a mode: the
    complex eigenvector [z; z_dot] of the first-order system)."""

    frequencies: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray


def closed_loop_modes(model: CdprModel, pose, theta, tensions, *, axial_stiffness, damping,
                      drum_side_length, kp, kd) -> Modes:
    """The modes of M_bar z_ddot + D_bar z_dot + K_bar z = 0 (module docstring) at ``pose``
    with the base-frame inertial parameters ``theta`` (eq. 22-23, platform and payload) and
    the rest ``tensions`` t; ``axial_stiffness`` EA [N], ``damping`` beta [s] (c = beta k),
    ``drum_side_length`` d [m], joint PD gains ``kp`` [N m/rad], ``kd`` [N m s/rad] (one value
    or one per cable each)."""
    m = model.num_cables
    ea = per_cable("axial_stiffness", axial_stiffness, m, positive=True)
    beta = per_cable("damping", damping, m)
    geo = kinematics.cable_geometry(model, pose)
    L = cables.equilibrium_lengths(kinematics.cable_lengths(model, pose), tensions, ea,
                                   per_cable("drum_side_length", drum_side_length, m))
    k = ea / L
    B = np.hstack((geo.jacobian, np.diag(model.winch_ratios)))
    n = 6 + m
    mass = np.zeros((n, n))
    mass[:6, :6] = dynamics.mass_matrix(theta)
    mass[6:, 6:] = np.diag(model.motor_inertia)
    stiffness = B.T @ (k[:, None] * B)
    stiffness[6:, 6:] += np.diag(per_cable("kp", kp, m))
    damper = B.T @ ((beta * k)[:, None] * B)
    damper[6:, 6:] += np.diag(per_cable("kd", kd, m))
    system = np.zeros((2 * n, 2 * n))
    system[:n, n:] = np.eye(n)
    system[n:, :n] = -np.linalg.solve(mass, stiffness)
    system[n:, n:] = -np.linalg.solve(mass, damper)
    values, vectors = np.linalg.eig(system)
    # rigid-body directions (motors free) are eigenvalues 0 to rounding: not modes
    oscillating = np.flatnonzero(values.imag > 1e-6 * np.abs(values).max())
    order = oscillating[np.argsort(values[oscillating].imag)]
    lam = values[order]
    return Modes(lam.imag / (2.0 * np.pi), -lam.real / np.abs(lam), vectors[:, order])
