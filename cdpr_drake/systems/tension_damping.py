"""TensionDamping: active damping of the cable-motor mode from the tension sensors (`active_damping`).

A term a controller closes in its own update (`systems.controller.CdprController`'s
``damping``): a shift of the controller's desired motor angles and a torque added to each
motor's (the controller's output ``damping_torque``, into `systems.motor_torque`), computed
every control period from what the robot measures: the force sensors' tensions (the plant's
``measured_tensions``, with their noise, bias and quantisation; drum-side readings divided by
the believed capstan ratio), the encoders' speeds and the trajectory's desired motor speeds and
pose (eq. D2-D4 of `active_damping`). Its shift and torque are held one period, like the
controller's outputs: `vibration.sampled_loop` counts that hold.

Composed into the controller's one leaf (a leaf of its own would cost more than its arithmetic,
benchmarks/step_costs.py): the controller's input gains ``measured_tensions`` (shared with a
law that reads it), its state group the parts `layouts.damping_parts`, and its update is ONE
compiled call (`active_damping.tension_damping_into`) before the law's on the shifted input.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .. import layouts
from ..active_damping import TensionFeedback, tension_damping_into
from ..model import CdprModel
from ..truth.cables import DrawingPointFriction
from ..truth.tension_sensors import SENSOR_LOCATIONS


@dataclasses.dataclass(frozen=True)
class TensionDamping:
    """The gains ``law`` of eq. D2 and what the term believes: where the sensors are
    (``sensors_at`` "drum": the readings are divided by the capstan ratio of the believed
    ``drawing_point_friction``, eq. D4) and what they read at t = 0 (``initial_tensions``, m:
    the filters start at rest under them). The controller adds its model, K_p and period
    (`CdprController`)."""

    law: TensionFeedback
    initial_tensions: np.ndarray
    sensors_at: str = "platform"
    drawing_point_friction: DrawingPointFriction = dataclasses.field(default_factory=DrawingPointFriction)
    # Yield to the tension less the stretch-aware law's model tension t_m (eq. D9; the law
    # must be stretch-aware with its reference side on), not to the tension (eq. D2).
    unexplained: bool = False

    def checked(self, num_cables: int) -> "TensionDamping":
        """Itself, or ValueError naming the field that is wrong."""
        if self.sensors_at not in SENSOR_LOCATIONS:
            raise ValueError(f"sensors_at: {self.sensors_at!r} given; one of {', '.join(SENSOR_LOCATIONS)}")
        t = np.asarray(self.initial_tensions, dtype=float)
        if t.shape != (num_cables,) or not np.all(np.isfinite(t)):
            raise ValueError(f"initial_tensions: {t.tolist()} given; {num_cables} finite tensions [N] required")
        if not isinstance(self.law, TensionFeedback):
            raise ValueError(f"law: {type(self.law).__name__} given; a TensionFeedback required")
        if not isinstance(self.unexplained, bool):
            raise ValueError(f"unexplained: {self.unexplained!r} given; true or false required")
        return self

    def initial_state(self, num_cables: int, period: float) -> dict:
        """The parts `layouts.damping_parts` at rest: no torque, no shift, each cable's filter at
        rest under its initial tension (under 0 when it reads the unexplained tension, eq. D9)."""
        m = num_cables
        read = np.zeros(m) if self.unexplained else self.initial_tensions
        return {"damping_torque": np.zeros(m), "reference_shift": np.zeros(m),
                "damping_filter": self.law.rest_state(period, read).ravel()}

    def wrap(self, update: Callable, model: CdprModel, kp: np.ndarray, period: float,
             inputs: layouts.Layout, state: layouts.Layout) -> Callable:
        """update(measured, state) of a controller whose law's update is ``update``: the damping
        kernel (eq. D3-D4; the input shifted by the held delta q) then ``update`` on the shifted
        input. ``inputs``, ``state``: the controller's stacked input and state group layouts."""
        m = model.num_cables
        filt = self.law.packed(period)
        capstan = self.drawing_point_friction.columns(m)
        cables = layouts.DAMPING_CABLES.columns(
            m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths,
            r=model.winch_ratios, inv_r=1.0 / model.winch_ratios, kp=kp, capstan=capstan)
        at_drum = self.sensors_at == "drum" and bool(np.any(capstan[:, layouts.CAPSTAN_MU] > 0))
        settings = layouts.DAMPING_SETTINGS.stack(speed_gain=self.law.speed_gain,
                                                  sliding_speed=self.drawing_point_friction.sliding_speed,
                                                  at_drum=1.0 if at_drum else 0.0,
                                                  unexplained=1.0 if self.unexplained else 0.0)
        reads = inputs.offsets(layouts.DAMPING_READS)
        expected = layouts.DAMPING_STRETCH_READS
        if self.unexplained and not all(name in state.rows for name in expected):
            raise ValueError("unexplained: true given with a law that has no model tensions; "
                             "a stretch-aware law (elasticity with its reference side) required")
        rows = np.append(state.offsets(layouts.DAMPING_FIELDS),
                         state.offsets(expected) if self.unexplained else np.zeros(2, dtype=np.int64))
        shifted = np.empty(inputs.size)

        def damped(measured, s):
            tension_damping_into(filt, cables, settings, reads, rows, measured, s, shifted)
            update(shifted, s)
        return damped
