"""The payload and when the platform carries it (seed paper, Section V-B); no Drake systems.

The pick-and-place of Fig. 5 lifts a 110 kg pallet at t1 = 19 s and puts it down at
t2 = 40 s. A lift takes time, and a step in the mass would make the plant's ODE
discontinuous, so the carried fraction rises (and falls) along the same C^2 minimum-jerk
smoothstep as the trajectory, over a transition time T.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from .dynamics import body_parameters
from .model import checked_array
from .trajectory import DROP_TIME, MINIMUM_JERK_COEFFICIENTS, PICK_TIME, minimum_jerk


@dataclasses.dataclass(frozen=True, eq=False)
class Payload:
    """A rigid load held by the platform (the "possible payload" of Section II-B).

    Attributes:
        mass: [kg], >= 0.
        com: (3,) its COM in the platform frame, from P [m].
        inertia_at_com: (3, 3) inertia tensor at its COM, platform axes [kg m^2]; symmetric
            positive semi-definite (off-diagonal entries are minus the products of inertia).
    """

    mass: float
    com: np.ndarray
    inertia_at_com: np.ndarray
    _theta: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self):
        mass = checked_array("mass", self.mass, ())
        if mass < 0:
            raise ValueError(f"mass: {self.mass!r} given; a mass >= 0 required")
        com = checked_array("com", self.com, (3,))
        inertia = checked_array("inertia_at_com", self.inertia_at_com, (3, 3))
        scale = max(1.0, float(np.abs(inertia).max()))
        if (not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * scale)
                or np.linalg.eigvalsh(inertia).min() < -1e-12 * scale):
            raise ValueError(f"inertia_at_com: {inertia.tolist()} given; a symmetric positive "
                             "semi-definite tensor required")
        for key, value in (("mass", float(mass)), ("com", com), ("inertia_at_com", inertia)):
            object.__setattr__(self, key, value)
        object.__setattr__(self, "_theta", body_parameters(self.mass, com, inertia))

    def body_parameters(self) -> np.ndarray:
        """theta of eq. 23 in the platform frame: [m, m c, h of I_P] (dynamics.body_parameters)."""
        return self._theta.copy()


def pallet(*, mass: float = 110.0, com=(0.0, 0.0, -0.30), size=(1.2, 0.8, 0.3)) -> Payload:
    """The loaded pallet of Section V-B (110 kg), held by the crane fork under the platform.

    The paper gives only the mass; the COM (0.3 m below P, on the platform axis) and the
    inertia, that of a uniform box of ``size`` (x, y, z) [m] about its centre, are assumptions.
    """
    dims = checked_array("size", size, (3,))
    if np.any(dims < 0):
        raise ValueError(f"size: {dims.tolist()} given; box dimensions >= 0 required")
    sq = dims * dims
    m = float(checked_array("mass", mass, ()))
    inertia = np.diag([m / 12.0 * (sq[1] + sq[2]), m / 12.0 * (sq[0] + sq[2]),
                       m / 12.0 * (sq[0] + sq[1])])
    return Payload(mass, com, inertia)


@dataclasses.dataclass(frozen=True, eq=False)
class PayloadSchedule:
    """When the payload is carried: picked at ``pick_time``, dropped at ``drop_time`` (Section V-B).

    The carried fraction is s((t - t1)/T), from 0 to 1, then 1 - s((t - t2)/T), with s the
    minimum-jerk smoothstep (C^2). The defaults are the paper's task: the `pallet` picked at
    t1 = 19 s and dropped at t2 = 40 s, each over T = 1 s.

    Attributes:
        payload: the load, or None for an empty schedule (nothing is ever carried, see `empty`).
        pick_time: t1 [s], finite.
        drop_time: t2 [s], > t1 + T (a lift ends before the drop begins); inf: never dropped.
        transition: T [s], > 0, the duration of the lift and of the drop.
    """

    payload: Payload | None = dataclasses.field(default_factory=pallet)
    pick_time: float = dataclasses.field(default=PICK_TIME, kw_only=True)
    drop_time: float = dataclasses.field(default=DROP_TIME, kw_only=True)
    transition: float = dataclasses.field(default=1.0, kw_only=True)

    @classmethod
    def empty(cls) -> "PayloadSchedule":
        """The schedule of a platform that carries nothing."""
        return cls(None)

    def __post_init__(self):
        if self.payload is not None and not isinstance(self.payload, Payload):
            raise ValueError(f"payload: {type(self.payload).__name__} given; a Payload or None "
                             "required")
        try:
            t1, t2, duration = float(self.pick_time), float(self.drop_time), float(self.transition)
        except (TypeError, ValueError):
            raise ValueError(f"pick_time/drop_time/transition: {self.pick_time!r}, "
                             f"{self.drop_time!r}, {self.transition!r} given; numbers "
                             "required") from None
        if not math.isfinite(t1):
            raise ValueError(f"pick_time: {self.pick_time!r} given; a finite time required")
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"transition: {self.transition!r} given; a finite duration > 0 "
                             "required")
        if not t2 > t1 + duration:
            raise ValueError(f"drop_time: {self.drop_time!r} given; drop_time > pick_time + "
                             f"transition = {t1 + duration} required")
        for key, value in (("pick_time", t1), ("drop_time", t2), ("transition", duration)):
            object.__setattr__(self, key, value)

    def ramps(self) -> tuple:
        """The factors of the carried fraction: ``(start, duration, rising)`` minimum-jerk ramps.

        fraction(t) is their product, each factor s((t - start) / duration) if rising, else
        1 - s(...): the pick (rising at t1) and the drop (falling at t2); one factor holds 1
        while the other moves, because t2 > t1 + T. Subclasses add factors (`SuddenDrop`).
        """
        if self.payload is None:
            return ()
        return ((self.pick_time, self.transition, True), (self.drop_time, self.transition, False))

    def fraction(self, t: float) -> float:
        """The fraction of the payload carried at time t, in [0, 1] (not from the paper)."""
        if not math.isfinite(t):
            raise ValueError(f"t: {t!r} given; a finite time required")
        ramps = self.ramps()
        carried = 1.0 if ramps else 0.0
        for start, duration, rising in ramps:
            s = minimum_jerk((t - start) / duration)[0]
            carried *= s if rising else 1.0 - s
        return carried

    def parameters_trajectory(self) -> PiecewisePolynomial:
        """`parameters` (10 x 1) as a Drake PiecewisePolynomial, exact up to rounding, for
        Drake's C++ TrajectorySource (no Python call per time step).

        Between consecutive ramp ends every factor of `ramps` is a constant or the quintic
        s(tau) with tau affine in t, so the fraction is a polynomial there (degree <= 5 per
        moving factor), times theta_payload; before the first and after the last end it is
        constant, which is how PiecewisePolynomial extends its first and last pieces.
        """
        theta = np.zeros(10) if self.payload is None else self.payload.body_parameters()
        ramps = [r for r in self.ramps() if math.isfinite(r[0])]
        breaks = sorted({t for start, duration, _ in ramps for t in (start, start + duration)})
        if len(breaks) < 2:
            return PiecewisePolynomial(self.parameters(0.0).reshape(10, 1))
        quintic = np.polynomial.Polynomial(MINIMUM_JERK_COEFFICIENTS)
        pieces = []
        for ta, tb in zip(breaks, breaks[1:]):
            piece = np.polynomial.Polynomial([1.0])      # in the local time t - ta
            for start, duration, rising in self.ramps():
                if tb <= start:
                    factor = np.polynomial.Polynomial([0.0 if rising else 1.0])
                elif ta >= start + duration:
                    factor = np.polynomial.Polynomial([1.0 if rising else 0.0])
                else:
                    s = quintic(np.polynomial.Polynomial([(ta - start) / duration, 1.0 / duration]))
                    factor = s if rising else 1.0 - s
                piece = piece * factor
            pieces.append(np.array([[Polynomial(value * piece.coef)] for value in theta]))
        return PiecewisePolynomial(pieces, breaks)

    def parameters(self, t: float) -> np.ndarray:
        """theta of eq. 23 (platform frame) carried at t: fraction(t) * payload.body_parameters().

        theta = [m, m c, h of I_G - m [c]x[c]x] is linear in m for a fixed COM c and a fixed
        I_G / m, so scaling it is the payload of mass fraction * m, same COM and shape.
        """
        if self.payload is None:
            return np.zeros(10)
        return self.fraction(t) * self.payload.body_parameters()


@dataclasses.dataclass(frozen=True, eq=False)
class SuddenDrop(PayloadSchedule):
    """A `payload.PayloadSchedule` whose payload also falls off at ``fall_time`` within
    ``fall_duration`` (minimum-jerk, C^2): fraction(t) = base fraction(t) (1 - s((t - t_f) / T_f))."""

    fall_time: float = dataclasses.field(default=math.inf, kw_only=True)
    fall_duration: float = dataclasses.field(default=1e-3, kw_only=True)

    def ramps(self) -> tuple:
        """The schedule's ramps and the fall: (fall_time, fall_duration, falling)."""
        return super().ramps() + ((self.fall_time, self.fall_duration, False),)
