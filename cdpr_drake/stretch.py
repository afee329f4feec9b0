"""Stretch-aware kinematics: what a controller believes about its cables' stretch (``elasticity``
of the adaptive entries, off by default), derived in docs/theory/stretch.md: the stretch (S1-S3),
the chords the encoders and the measured tensions imply (S4-S5), the motor references that
wind in the stretch of the desired tensions (S6-S8), the told payload schedule (S9-S13), its
transfer's rates (S14-S15), the adaptive entry's believed capstan (S16) and the online estimate of
the compliance from the forward kinematics' residual (S30-S34).
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import math
from typing import Optional

import numpy as np

from . import _kernels
from .layouts import STRETCH_CABLES
from .model import per_cable, per_cable_field
from .truth.cables import DrawingPointFriction, ElasticCables
from .truth.homing import check_homing


def _positive(value, field: str, what: str) -> float:
    """``value`` if it is a finite positive number, else a ValueError naming ``field``."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{field}: {value!r} given; a positive {what} required")
    return float(value)


@dataclasses.dataclass
class ComplianceEstimate:
    """The online estimate of kappa = EA_believed / EA from the forward kinematics' residual
    (eq. S30-S34 of docs/theory/stretch.md), used on both sides (EA_believed / kappa)."""

    # T_kappa [s]: the forgetting's memory, lambda = exp(-T / T_kappa) a sample (eq. S33).
    memory: float = 20.0
    # I_0 [m^2 s]: the prior information on kappa = 1 (eq. S33), that of 1 s of a 1 mm sensitivity
    # |psi|: weak against the realistic CoGiRo's (docs/studies/true_pose.md, "EA believed wrong").
    prior_information: float = 1.0e-6
    # [kappa_min, kappa_max]: the estimate is held inside (eq. S34).
    bounds: list[float] = dataclasses.field(default_factory=lambda: [0.5, 2.0])

    def settings(self, period: float, field: str) -> tuple:
        """(lambda, I_0, kappa_min, kappa_max), or a ValueError naming the field."""
        T = _positive(self.memory, f"{field}.memory", "time [s]")
        I0 = _positive(self.prior_information, f"{field}.prior_information", "information [m^2 s]")
        b = self.bounds
        if not (isinstance(b, (list, tuple)) and len(b) == 2
                and all(isinstance(v, (int, float)) and math.isfinite(v) for v in b) and 0 < b[0] <= 1.0 <= b[1]):
            raise ValueError(f"{field}.bounds: {b!r} given; [kappa_min, kappa_max] with 0 < kappa_min <= 1 <= "
                             "kappa_max required")
        return math.exp(-period / T), I0, float(b[0]), float(b[1])


@dataclasses.dataclass
class CableStretchBelief:
    """The belief of a controller (module docstring). The defaults are the default elastic
    plant's (`truth.cables.ElasticCables`)."""

    # EA [N] believed (a tensile test of the rope). One value, or one per cable.
    axial_stiffness: list[float] = per_cable_field(*ElasticCables().axial_stiffness)
    # d [m] believed: from the drum to the drawing point (it stretches with the chord). One
    # value, or one per cable.
    drum_side_length: list[float] = per_cable_field(*ElasticCables().drum_side_length)
    # `truth.homing.ENCODER_HOMINGS`: under_load (homing tensions read at the first sample) or unstretched.
    encoder_homing: str = "under_load"
    # The reference side (S6-S8) on; false: the measurement side (S5) only.
    reference: bool = True
    # a [rad/s] of the dirty derivative of the reference stretch (S7).
    rate_bandwidth: float = 20.0
    # T_t [s] of the slow filter of the measured tensions (S8; above G M / D, docs/theory/stretch.md).
    tension_time_constant: float = 3.0
    # Told the scenario's payload schedule (as the plant carries it), fed forward (S9-S12).
    payload_schedule: bool = False
    # Told the transfer's rates too (needs payload_schedule): the reference stretch's rate from
    # them (S14) and its acceleration fed to the winches, I_m D_ddot / r with the believed
    # nominal.motor_inertia (S15).
    transfer_rates: bool = False
    # w_i [rad/s] of a low-pass on the distribution's internal tensions in the model tensions
    # (eq. D8 of docs/studies/damping.md: without it a raised K_d closes an unstable loop through
    # them at the control rate). None: none (eq. S8 as it is).
    internal_tension_bandwidth: Optional[float] = None
    # The online compliance estimate (a ComplianceEstimate, eq. S30-S34); None: EA as believed.
    compliance_estimate: Optional[ComplianceEstimate] = None
    # The drawing points' capstan believed (`truth.cables.DrawingPointFriction`; sensors at the
    # drum): the readings divided by e^(mu beta sigma) before S3-S8 (eq. S35); None: the readings
    # taken as the platform-side tensions. The adaptive entries only (the composite law divides
    # out its own estimate).
    drawing_point_friction: Optional[DrawingPointFriction] = None

    def columns(self, num_cables: int, field: str = "elasticity") -> np.ndarray:
        """[EA, d, capstan (w, mu)] per cable (`layouts.STRETCH_CABLES`), or a ValueError naming
        the field."""
        friction = self.drawing_point_friction or DrawingPointFriction()
        try:
            capstan = friction.columns(num_cables)
        except ValueError as e:
            raise ValueError(f"{field}.{e}") from None
        return STRETCH_CABLES.columns(
            num_cables, EA=per_cable(f"{field}.axial_stiffness", self.axial_stiffness, num_cables, positive=True),
            drum_side_length=per_cable(f"{field}.drum_side_length", self.drum_side_length, num_cables),
            capstan=capstan)

    def settings(self, period: float, field: str = "elasticity") -> np.ndarray:
        """[on (1), reference side (1/0), homed under load (1/0), beta, rate, beta_T, payload
        schedule known (1/0), compliance estimated (1/0), its lambda, I_0, kappa_min, kappa_max,
        beta_i = exp(-w_i T) (0: no low-pass, eq. D8), the believed capstan's v0 (0: none), transfer
        rates (1/0)] of the
        compiled updates (`_kernels.STRETCH_SETTINGS`): beta = exp(-a T), rate = (1 - beta) / T, the
        step-invariant H(z) of eq. S7 (`ComplianceEstimate.settings`; zeros without it); or a
        ValueError naming the field."""
        homing = check_homing(self.encoder_homing, f"{field}.encoder_homing")
        for name in ("reference", "payload_schedule", "transfer_rates"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{field}.{name}: {getattr(self, name)!r} given; true or false required")
        if self.transfer_rates and not (self.payload_schedule and self.reference):
            raise ValueError(f"{field}.transfer_rates: true given with payload_schedule {self.payload_schedule} "
                             f"and reference {self.reference}; it needs both true (the rates are the told "
                             "transfer's, for the reference side)")
        a = _positive(self.rate_bandwidth, f"{field}.rate_bandwidth", "bandwidth [rad/s]")
        T = _positive(self.tension_time_constant, f"{field}.tension_time_constant", "time [s]")
        w = self.internal_tension_bandwidth
        if w is not None:
            w = _positive(w, f"{field}.internal_tension_bandwidth", "bandwidth [rad/s] (or null: none)")
        beta = math.exp(-a * period)
        estimate = self.compliance_estimate
        if estimate is not None and not isinstance(estimate, ComplianceEstimate):
            raise ValueError(f"{field}.compliance_estimate: {estimate!r} given; a mapping of memory, "
                             "prior_information, bounds (or null) required")
        compliance = (0.0, 0.0, 0.0, 0.0, 0.0) if estimate is None else (
            1.0, *estimate.settings(period, f"{field}.compliance_estimate"))
        friction = self.drawing_point_friction
        return np.array([1.0, 1.0 if self.reference else 0.0, 1.0 if homing == "under_load" else 0.0,
                         beta, (1.0 - beta) / period, math.exp(-period / T),
                         1.0 if self.payload_schedule else 0.0, *compliance,
                         0.0 if w is None else math.exp(-w * period),
                         0.0 if friction is None else friction.sliding_speed,
                         1.0 if self.transfer_rates else 0.0], dtype=np.float64)


#: The settings of a controller without the stretch model (`CableStretchBelief.settings`'s "off").
STRETCH_OFF = np.zeros(len(_kernels.STRETCH_SETTINGS))


def stretch(axial_stiffness, unstretched_lengths, tensions) -> np.ndarray:
    """Eq. S1: s = t L / EA per cable (the compiled `_kernels.stretch_of_unstretched`)."""
    return _STRETCH(axial_stiffness, unstretched_lengths, tensions)


def stretch_at_length(axial_stiffness, stretched_lengths, tensions) -> np.ndarray:
    """Eq. S2: s = (l + d) t / (EA + t) per cable, ``stretched_lengths`` = l + d (the compiled
    `_kernels.stretch_of_stretched`)."""
    return _STRETCH_AT_LENGTH(axial_stiffness, stretched_lengths, tensions)


_STRETCH = np.vectorize(_kernels.stretch_of_unstretched, otypes=[float])
_STRETCH_AT_LENGTH = np.vectorize(_kernels.stretch_of_stretched, otypes=[float])
