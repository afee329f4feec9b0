"""Independent reference math for the tests (written out here, not taken from the package)."""

import numpy as np


def skew(v):
    """[v]x: skew(v) @ w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def expm_so3(phi):
    """expm([phi]x) by Rodrigues' formula."""
    angle = np.linalg.norm(phi)
    if angle < 1e-300:
        return np.eye(3)
    k = skew(phi / angle)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k
