"""Homing the encoders: where the zero of the measured motor angles is.

The controllers read each cable's length through the winding law of the rigid model (eq. 1
with l = l0 - r q): l_i = l0_i - r_i q_i, with l0 the chords at the reference pose. A real robot
gets that zero by homing: at a known pose the encoder counters are set so that these lengths
are the pose's geometric ones. The rigid truth is homed at the reference pose by its own l0
(`calibration`). An elastic cable (`cables`) is also stretched: its unstretched length off the
drum is L_i = L0_i - r_i q_i, and q is the encoder's angle, so where the encoder's zero is, is
the constant L0. The plant starts at rest at the initial pose x0 with the rest tensions t0,
each cable stretched by s0_i = l_i(x0) + d_i - L_i(0) = (l_i + d_i) t0_i / (EA_i + t0_i)
(`cables.equilibrium_lengths`). Two homings, `ENCODER_HOMINGS`:

- ``under_load`` (a real robot's): homed at x0 under its static load, the reading at the start
  is the rigid angle of x0, q(0) = q_rigid(x0) = (l0 - l(x0)) / r, so the controllers' forward
  kinematics starts at x0. With L(0) = L0 - r q(0):

      L0 = L(0) + r q_rigid(x0) = L(0) + l0 - l(x0) = l0 + d - s0,

  i.e. the reading is the unstretched-zero angle minus the static stretch over r:
  q = q_unstretched - s0 / r (an offset q_rigid(x0) - q_unstretched(0) = -s0 / r per cable).
- ``unstretched``: zeroed at the unstretched lengths, L0 = l0 + d, so l0 - r q is the
  unstretched chord and at the start every encoder reads its cable's static stretch as cable
  wound in: q(0) = q_rigid(x0) + s0 / r (what homing with slack cables would give).

Either way the dynamics are the same (they depend on L and q_dot only): the homing moves the
readings, the logged q and the angles the controllers compare with q_desired by a constant.
"""

from __future__ import annotations

import numpy as np

#: The homings of the elastic plant's encoders (module docstring); the first is the default.
ENCODER_HOMINGS = ("under_load", "unstretched")


def check_homing(homing: str, field: str = "encoder_homing") -> str:
    """``homing`` if it is one of `ENCODER_HOMINGS`; else a ValueError naming ``field``."""
    if homing not in ENCODER_HOMINGS:
        raise ValueError(f"{field}: {homing!r} given; one of {', '.join(ENCODER_HOMINGS)} allowed")
    return homing


def drum_lengths_at_zero(homing: str, reference_lengths, drum_side_length, chords,
                         unstretched_lengths) -> np.ndarray:
    """L0 (m) of L = L0 - r q for ``homing``: l0 + d (``unstretched``) or L(0) + l0 - l(x0)
    (``under_load``: the reading at the static start is q_rigid(x0) = (l0 - l(x0)) / r),
    with ``chords`` l(x0) and ``unstretched_lengths`` L(0) of the static start."""
    l0 = np.asarray(reference_lengths, dtype=float)
    if check_homing(homing) == "unstretched":
        return l0 + np.asarray(drum_side_length, dtype=float)
    return np.asarray(unstretched_lengths, dtype=float) + (l0 - np.asarray(chords, dtype=float))
