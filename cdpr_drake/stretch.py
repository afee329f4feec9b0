"""Stretch-aware kinematics: what a controller believes about the stretch of its cables.

The paper's controllers read each cable's length through the rigid winding law (eq. 1),
l_i = l0_i - r_i q_i. On elastic cables (`truth.cables`) the motor angle fixes the *unstretched*
length off the drum, L_i = L0_i - r_i q_i, and the chord is that length plus the stretch the
tension causes, minus the drum-side part. This module is a controller's belief about that
stretch, separate from the plant's truth (``elasticity`` of the adaptive controllers' scenario
entries, off by default): the rope's axial stiffness EA_i (a tensile test of the rope), the
drum-side length d_i (drum to drawing point, it stretches with the chord) and how the encoders
were homed (`truth.homing`). Per cable (docs/studies/true_pose.md derives each step):

    (S1)  s = t L / EA                      the stretch of a cable of unstretched length L at
                                            tension t (the plant's static t = (EA / L) s)
    (S2)  s = (l + d) t / (EA + t)          the same stretch from the stretched length l + d
                                            (l + d = L + s with S1, solved for s)
    (S3)  s_h = S2 at the homing chord l_h = l0 - r q(0) and tensions t_h = t_meas(0)
          (``under_load``: homed at rest at the first sample's pose); s_h = 0 (``unstretched``)
    (S4)  L = l0 - r q + d - s_h            the unstretched length the encoders give (the zero
                                            L0 = l0 + d - s_h of `truth.homing`)
    (S5)  l = l0 - r q - s_h + t L / EA     the chord the measured tension implies (S4 + S1 - d):
                                            the measurement side, what the forward kinematics fits
    (S6)  q_d' = q_d + (s_d - s_h) / r      the motor angle that puts the chord at the desired
                                            l_d = l0 - r q_d under the desired tension t_d
                                            (S4 at L = l_d + d - s_d, s_d = S2 at l_d, t_d)
    (S7)  q_dot_d' = q_dot_d + a (D - H[D]) / r,  D = s_d - s_h: the rate of S6 through the
                                            first-order filter H(s) = a / (s + a) (a dirty
                                            derivative: t_d has no closed-form rate)
    (S8)  t_d = H_T[t] + t_m - H_T[t_m],    H_T(s) = 1 / (1 + T_t s): the level of the measured
                                            platform-side tensions t, slowly, and the changes of
                                            the model tensions t_m of the desired wrench, fast
                                            (a complementary filter: H_T + (1 - H_T) = 1);
          t_m = t_TD + W^+ (f_d - W t_TD),  W^+ = -J (J^T J)^-1, f_d = Y_x(x_dot_d, x_ddot_d,
                                            x_dot_d) theta_x(0) (eq. 21 at the desired motion,
                                            the initial estimates), with the internal tensions
                                            (the part in null(W)) of the tension distribution's
                                            last output t_TD.

What is available when (sample k): q_k, t_meas,k, the references and theta_k are inputs or state;
t_TD is the distribution of the wrench held since sample k - 1 (the tension distribution is a
function of the controller's held outputs: no algebraic loop). Every tension S8 uses is one
that the joint PD does not set within a sample, because a reference that follows a tension the
PD sets closes a loop of gain G = K_p L / (EA r^2) (the PD's joint stiffness K_p / r^2 against
the cable's EA / L; ~3.8 on CoGiRo: K_p = 30 N m / rad, r = 0.0225 m, L ~ 16 m, EA = 2.5e5 N):
- the range part of t_TD carries the PD wrench: a reference change dq_d returns as G dq_d one
  sample later (unstable); S8 takes only its internal part, which W R^-1 K_p e_q cannot move;
- the adapted estimates theta_k: a reference that grows with the mass estimate is read by the
  adaptation as a tracking error that asks for more mass (the transient e_q of a reference step
  integrates to G times its size); measured: diverged within 6 s. So t_m uses theta_x(0);
- the measured tensions: their range part is the platform's wrench M x_ddot + ... - f_g, and
  G M x_ddot fed to the references is a negative mass; through H_T it is a negative damping
  G M / T_t, below the closed loop's own D when T_t > G M / D. H_T hands the references the
  true static load (the pallet, whatever the estimates say) at the rate 1 / T_t.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import math

import numpy as np

from . import _kernels
from .layouts import STRETCH_CABLES
from .model import per_cable
from .truth.cables import ElasticCables
from .truth.homing import check_homing


@dataclasses.dataclass
class CableStretchBelief:
    """What a controller believes about its cables' stretch (module docstring); each list
    holds one value for every cable or one per cable. The defaults are the default elastic
    plant's (`truth.cables.ElasticCables`)."""

    # EA [N] believed (a tensile test of the rope).
    axial_stiffness: list[float] = dataclasses.field(default_factory=lambda: ElasticCables().axial_stiffness)
    # d [m] believed: the cable from the drum to the drawing point (it stretches with the chord).
    drum_side_length: list[float] = dataclasses.field(default_factory=lambda: ElasticCables().drum_side_length)
    # How the encoders were homed (`truth.homing.ENCODER_HOMINGS`): under_load, the homing
    # tensions read at the first sample; unstretched, no stretch at the encoders' zero.
    encoder_homing: str = "under_load"
    # The reference side (eq. S6-S8): the motor references wind in the stretch the desired
    # tensions cause; false: the measurement side (eq. S5) only.
    reference: bool = True
    # a [rad/s] of the filter H(s) = a / (s + a) of the reference stretch's rate (eq. S7).
    rate_bandwidth: float = 20.0
    # T_t [s] of the slow filter H_T(s) = 1 / (1 + T_t s) that hands the reference the measured
    # tensions' level (eq. S8); above the closed loop's 2.8 M / D (docs/studies/true_pose.md).
    tension_time_constant: float = 3.0

    def columns(self, num_cables: int, field: str = "elasticity") -> np.ndarray:
        """[EA, d] per cable (m, 2) (`layouts.STRETCH_CABLES`), or a ValueError naming the field."""
        return STRETCH_CABLES.columns(
            num_cables, EA=per_cable(f"{field}.axial_stiffness", self.axial_stiffness, num_cables, positive=True),
            drum_side_length=per_cable(f"{field}.drum_side_length", self.drum_side_length, num_cables))

    def settings(self, period: float, field: str = "elasticity") -> np.ndarray:
        """[on (1), reference side (1/0), homed under load (1/0), beta, rate, beta_T] of the compiled
        updates (`_kernels.STRETCH_SETTINGS`): beta = exp(-a T), rate = (1 - beta) / T, the
        step-invariant H(z) of eq. S7; or a ValueError naming the field."""
        homing = check_homing(self.encoder_homing, f"{field}.encoder_homing")
        if not isinstance(self.reference, bool):
            raise ValueError(f"{field}.reference: {self.reference!r} given; true or false required")
        a = self.rate_bandwidth
        if not (isinstance(a, (int, float)) and math.isfinite(a) and a > 0):
            raise ValueError(f"{field}.rate_bandwidth: {a!r} given; a positive bandwidth [rad/s] required")
        T = self.tension_time_constant
        if not (isinstance(T, (int, float)) and math.isfinite(T) and T > 0):
            raise ValueError(f"{field}.tension_time_constant: {T!r} given; a positive time [s] required")
        beta = math.exp(-a * period)
        return np.array([1.0, 1.0 if self.reference else 0.0, 1.0 if homing == "under_load" else 0.0,
                         beta, (1.0 - beta) / period, math.exp(-period / T)], dtype=np.float64)


#: The settings of a controller without the stretch model (`CableStretchBelief.settings`'s "off").
STRETCH_OFF = np.zeros(6)


def stretch(axial_stiffness, unstretched_lengths, tensions) -> np.ndarray:
    """Eq. S1: s = t L / EA per cable (the compiled `_kernels.stretch_of_unstretched`)."""
    return _STRETCH(axial_stiffness, unstretched_lengths, tensions)


def stretch_at_length(axial_stiffness, stretched_lengths, tensions) -> np.ndarray:
    """Eq. S2: s = (l + d) t / (EA + t) per cable, ``stretched_lengths`` = l + d (the compiled
    `_kernels.stretch_of_stretched`)."""
    return _STRETCH_AT_LENGTH(axial_stiffness, stretched_lengths, tensions)


_STRETCH = np.vectorize(_kernels.stretch_of_unstretched, otypes=[float])
_STRETCH_AT_LENGTH = np.vectorize(_kernels.stretch_of_stretched, otypes=[float])


def stretched_chords(model, belief: CableStretchBelief, q, tensions, homing_stretch) -> np.ndarray:
    """Eq. S4-S5: the chords l = l0 - r q - s_h + t L / EA the encoders ``q`` and the
    platform-side ``tensions`` imply, with the homing stretch ``homing_stretch`` (eq. S3)."""
    m = model.num_cables
    columns = belief.columns(m)
    out = np.empty(m)
    _kernels.stretched_chords_into(
        _kernels.as_f64(model.reference_lengths), _kernels.as_f64(model.winch_ratios),
        np.ascontiguousarray(columns[:, 0]), np.ascontiguousarray(columns[:, 1]),
        _kernels.as_f64(np.broadcast_to(homing_stretch, (m,))), _kernels.as_f64(q),
        _kernels.as_f64(tensions), out)
    return out
