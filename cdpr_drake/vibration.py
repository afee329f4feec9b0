"""Vibration modes of the elastic CDPR held by its joint PD: why a realistic run rings.

The platform on each cable's spring k_i = EA_i / L_i in series with the motor held by the PD's
joint stiffness K_p (eq. 12), linearised about a static pose: M_bar z_ddot + D_bar z_dot + K_bar z
= 0 in z = [dx; dq], with M(theta) of eq. 7 and J of eq. 3. Derived, with what it neglects, in
docs/theory/vibration.md, (V1)-(V6); `tests/test_vibration.py` checks it against the elastic
plant's own step.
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
    """The modes of (V2)-(V6) of docs/theory/vibration.md at ``pose``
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
