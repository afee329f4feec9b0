"""Prediction error of the filtered dynamics from the cable-tension sensors (composite adaptation,
Slotine and Li 1989; eq. 6, 10, 15-16, 21): derived in docs/theory/prediction_error.md, (P1)-(P13);
computed by `_composite_kernels.prediction_step_into` (state: `layouts.PREDICTION_FIELDS`,
`layouts.CAPSTAN_FIELDS`)."""

from __future__ import annotations

import math


def filter_coefficients(bandwidth: float, period: float) -> tuple[float, float]:
    """(beta, c) of H(s) = a / (s + a) at period T, docs/theory/prediction_error.md (P4)-(P5)."""
    if not (math.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth: {bandwidth!r} given; a positive filter bandwidth a [rad/s] required")
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period: {period!r} given; a positive period [s] required")
    beta = math.exp(-bandwidth * period)
    return beta, (1.0 - beta) / period


def check_composite(kappa: float, bandwidth: float) -> None:
    """The prediction term's weight kappa (finite, >= 0: 0 is the adaptive law) and the
    bandwidth a of H(s) = a / (s + a) (> 0); else a ValueError naming the field."""
    if not (math.isfinite(kappa) and kappa >= 0):
        raise ValueError(f"kappa: {kappa!r} given; a finite weight >= 0 required (0: the adaptive law)")
    if not (math.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth: {bandwidth!r} given; a positive filter bandwidth a [rad/s] required")


def check_capstan_estimate(gamma: float, bounds, delta: float, initial: float, sliding_speed: float) -> None:
    """The settings of the drawing-point friction estimate mu ("The capstan"): a gain >= 0,
    projection bounds [a, b] with 0 <= a <= b (a capstan only dissipates), the initial estimate
    in them, a positive boundary layer and sliding speed v0, all finite; else a ValueError
    naming the field."""
    for name, value in (("gamma", gamma), ("delta", delta), ("initial", initial), ("sliding_speed", sliding_speed)):
        if not math.isfinite(value):
            raise ValueError(f"{name}: {value!r} given; a finite number required")
    if not gamma >= 0:
        raise ValueError(f"gamma: {gamma!r} given; a gain >= 0 required")
    if not (delta > 0 and sliding_speed > 0):
        raise ValueError(f"delta/sliding_speed: {(delta, sliding_speed)!r} given; positive values required")
    bounds = list(bounds)
    if len(bounds) != 2 or not all(math.isfinite(v) for v in bounds) or not 0 <= bounds[0] <= bounds[1]:
        raise ValueError(f"bounds: {bounds!r} given; [a, b] with 0 <= a <= b required (a friction "
                         "coefficient: a capstan only dissipates)")
    if not bounds[0] <= initial <= bounds[1]:
        raise ValueError(f"initial: {initial!r} given; a value in bounds {bounds} required")
