"""Khalil's smooth parameter projection (seed paper, eq. 19 and 31; ref. [15], Lee & Khalil 1997).

The gradient law inside the bounds [a_i, b_i], outward motion scaled down to zero at b + delta (a
- delta), continuous in theta: (K1)-(K2) of docs/theory/projection.md, from the definition (the
printed equations are garbled). The arithmetic is `_kernels.projected_rate_into` (and
``projected_step_into``); ``gamma``, ``lower``, ``upper``, ``delta``: a scalar or theta's shape.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels as _k


def _array(name: str, value, shape: tuple | None) -> np.ndarray:
    """``value`` as a float array; with ``shape``, a scalar or exactly that shape."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: {value!r} is not numeric ({e})") from None
    if shape is not None and a.ndim != 0 and a.shape != shape:
        raise ValueError(f"{name}: shape {a.shape} given; a scalar or the shape of theta {shape} "
                         "required")
    return a


def _raise_on_bad_values(theta, phi, gamma, lower, upper, delta) -> None:
    """The slow, explicit checks: raise ValueError naming the first bad field."""
    for name, a in (("theta", theta), ("phi", phi), ("gamma", gamma), ("delta", delta)):
        if not np.isfinite(a).all():
            raise ValueError(f"{name}: {a.tolist()} has non-finite entries; finite numbers "
                             "required")
    if (gamma < 0).any():
        raise ValueError(f"gamma: {gamma.tolist()} given; gains >= 0 required")
    if (delta <= 0).any():
        raise ValueError(f"delta: {delta.tolist()} given; a boundary layer delta > 0 required")
    if np.isnan(lower).any() or np.isnan(upper).any() or (lower > upper).any():
        raise ValueError(f"lower/upper: [{lower.tolist()}, {upper.tolist()}] given; "
                         "lower <= upper required for every parameter (infinite bounds allowed)")


def _validated(theta, phi, gamma, lower, upper, delta):
    theta = _array("theta", theta, None)
    shape = theta.shape
    phi = _array("phi", phi, None)
    if phi.shape != shape:
        raise ValueError(f"phi: shape {phi.shape} given; the shape of theta {shape} required")
    gamma = _array("gamma", gamma, shape)
    lower = _array("lower", lower, shape)
    upper = _array("upper", upper, shape)
    delta = _array("delta", delta, shape)
    # Fast path (this runs in a 2 kHz loop): a sum is finite only if every entry is, and every
    # comparison with NaN is False; the explicit checks run only when this test fails.
    if not (math.isfinite(theta.sum() + phi.sum() + gamma.sum() + delta.sum())
            and (gamma >= 0).all() and (delta > 0).all() and (lower <= upper).all()):
        _raise_on_bad_values(theta, phi, gamma, lower, upper, delta)
    return theta, phi, gamma, lower, upper, delta


def projected_rate(theta, phi, gamma, lower, upper, delta) -> np.ndarray:
    """theta_dot of Khalil's smooth projection, eq. 19 (joint space) and eq. 31 (operational space).

    Args:
        theta: current estimates theta_hat.
        phi: the unprojected adaptation direction (e.g. Y^T s), shape of ``theta``.
        gamma: adaptation gains gamma_i >= 0.
        lower, upper: bounds a_i <= b_i (an infinite bound leaves that side free).
        delta: boundary-layer widths delta_i > 0.

    Returns the rate (K1), shape of ``theta``. Raises ValueError naming a bad argument.
    """
    return _rate(*_validated(theta, phi, gamma, lower, upper, delta))


def _flat(theta, phi, gamma, lower, upper, delta):
    """The six arguments as C-contiguous 1-D float arrays of theta's size (scalars broadcast)."""
    shape = theta.shape
    return [_k.as_f64(a if a.shape == shape else np.full(shape, a)).reshape(-1)
            for a in (theta, phi, gamma, lower, upper, delta)]


def _rate(theta, phi, gamma, lower, upper, delta) -> np.ndarray:
    # Only outward motion beyond a bound is scaled; the factor is 1 at the bound (continuity).
    out = np.empty(theta.shape)
    _k.projected_rate_into(*_flat(theta, phi, gamma, lower, upper, delta), out.reshape(-1))
    return out


def projected_step(theta, phi, gamma, lower, upper, delta, dt) -> np.ndarray:
    """Explicit Euler step of eq. 19 / 31, clamped to [a - delta, b + delta], the set the
    continuous law keeps (K2 of docs/theory/projection.md; the clamp is not in the paper)."""
    step = _array("dt", dt, None)
    if step.ndim != 0 or not step > 0 or not math.isfinite(step):
        raise ValueError(f"dt: {dt!r} given; a scalar step dt > 0 required")
    theta, phi, gamma, lower, upper, delta = _validated(theta, phi, gamma, lower, upper, delta)
    out = np.empty(theta.shape)
    _k.projected_step_into(*_flat(theta, phi, gamma, lower, upper, delta), float(step),
                           out.reshape(-1))
    return out
