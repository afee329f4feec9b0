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
