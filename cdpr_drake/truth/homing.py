"""Homing the encoders: where the zero of the measured motor angles is, L0 of L = L0 - r q (eq. 1),
for the elastic plant: ``under_load`` (a real robot's) or ``unstretched``; derived in
docs/theory/homing.md, (H1)-(H5)."""

from __future__ import annotations

import numpy as np

#: The homings of the elastic plant's encoders (docs/theory/homing.md); the first is the default.
ENCODER_HOMINGS = ("under_load", "unstretched")


def check_homing(homing: str, field: str = "encoder_homing") -> str:
    """``homing`` if it is one of `ENCODER_HOMINGS`; else a ValueError naming ``field``."""
    if homing not in ENCODER_HOMINGS:
        raise ValueError(f"{field}: {homing!r} given; one of {', '.join(ENCODER_HOMINGS)} allowed")
    return homing


def drum_lengths_at_zero(homing: str, reference_lengths, drum_side_length, chords,
                         unstretched_lengths) -> np.ndarray:
    """L0 (m) of L = L0 - r q for ``homing``: (H5) or (H4) of docs/theory/homing.md, with ``chords``
    l(x0) and ``unstretched_lengths`` L(0) of the static start."""
    l0 = np.asarray(reference_lengths, dtype=float)
    if check_homing(homing) == "unstretched":
        return l0 + np.asarray(drum_side_length, dtype=float)
    return np.asarray(unstretched_lengths, dtype=float) + (l0 - np.asarray(chords, dtype=float))
