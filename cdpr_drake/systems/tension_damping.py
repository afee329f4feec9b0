"""TensionDamping: active damping of the cable-motor mode from the tension sensors (`active_damping`).

A shift of the controller's desired motor angles (added to the trajectory's
``desired`` vector) and a torque added to each motor's (`systems.motor_torque`), computed every
control period from what the robot measures: the force sensors' tensions (the plant's
``measured_tensions``, with their noise, bias and quantisation; drum-side readings divided by
the believed capstan ratio), the encoders' speeds and the trajectory's desired motor speeds and
pose (eq. D2-D4 of `active_damping`). Its outputs are its state, one period late, like the
controllers': `vibration.sampled_loop` counts that hold.

Inside, like the controllers (their leaf): a C++ Multiplexer stacks the three inputs into one leaf whose one
discrete state group (`layouts.damping_layout`: the held torque, then the filter states) is
updated by ONE compiled call a sample (`active_damping.tension_damping_into`), and a C++
Demultiplexer exports the torque and the shift.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from .. import layouts
from ..active_damping import TensionFeedback, tension_damping_into
from ..model import CdprModel, per_cable
from ..truth.cables import DrawingPointFriction
from ..truth.tension_sensors import SENSOR_LOCATIONS
from .controller import _ControlLaw   # the controllers' leaf: one input, one state group, one update


class TensionDamping(Diagram):
    """Input ports ``measured_tensions`` (m), ``motor_speeds`` (m, the encoders'), ``desired``
    (the trajectory's, `layouts.desired_layout`); output ports ``damping_torque`` (m) delta tau
    and ``desired_shift`` (a ``desired`` vector: delta q in its q_d rows, zero elsewhere) of eq. D3 with the gains ``law`` and the controller's PD gain ``kp``
    (one or one per motor), updated every ``period`` s, the filters starting at rest under
    ``initial_tensions`` (what the sensors read at t = 0). ``sensors_at`` "drum": the readings are
    divided by the capstan ratio of the believed ``drawing_point_friction`` (eq. D4)."""

    def __init__(self, model: CdprModel, law: TensionFeedback, *, kp, period: float, initial_tensions,
                 sensors_at: str = "platform",
                 drawing_point_friction: DrawingPointFriction = DrawingPointFriction(),
                 name: str = "tension_damping"):
        super().__init__()
        m = model.num_cables
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period: {period!r} given; a positive period in seconds required")
        if sensors_at not in SENSOR_LOCATIONS:
            raise ValueError(f"sensors_at: {sensors_at!r} given; one of {', '.join(SENSOR_LOCATIONS)}")
        initial_tensions = np.asarray(initial_tensions, dtype=float)
        if initial_tensions.shape != (m,) or not np.all(np.isfinite(initial_tensions)):
            raise ValueError(f"initial_tensions: {initial_tensions.tolist()} given; {m} finite tensions [N] required")
        self.law = law
        self.period = float(period)
        filt = law.packed(self.period)
        capstan = drawing_point_friction.columns(m)
        cables = layouts.DAMPING_CABLES.columns(
            m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths,
            r=model.winch_ratios, inv_r=1.0 / model.winch_ratios, kp=per_cable("kp", kp, m, positive=True),
            capstan=capstan)
        at_drum = sensors_at == "drum" and bool(np.any(capstan[:, 3] > 0))
        settings = np.array([law.speed_gain, drawing_point_friction.sliding_speed, 1.0 if at_drum else 0.0])
        inputs = layouts.damping_inputs_layout(m)
        self.layout = state = layouts.damping_layout(m, filt.shape[0] - 1)
        reads = inputs.offsets(layouts.DAMPING_READS)
        rows = state.offsets(layouts.DAMPING_FIELDS)

        def update(u, s):
            tension_damping_into(filt, cables, settings, reads, rows, u, s)

        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("inputs", Multiplexer([m, m, layouts.desired_layout(m).size]))
        leaf = builder.AddNamedSystem("damping_law", _ControlLaw(
            inputs.size, state.stack(filter=law.rest_state(self.period, initial_tensions).ravel()),
            self.period, update))
        desired = layouts.desired_layout(m).size
        split = builder.AddNamedSystem("outputs", Demultiplexer([m, desired, state.size - m - desired]))
        builder.Connect(mux.get_output_port(), leaf.get_input_port())
        builder.Connect(leaf.get_output_port(), split.get_input_port())
        for i, port_name in enumerate(layouts.DAMPING_INPUTS):
            builder.ExportInput(mux.get_input_port(i), port_name)
        builder.ExportOutput(split.get_output_port(0), "damping_torque")
        builder.ExportOutput(split.get_output_port(1), "desired_shift")
        builder.BuildInto(self)
        self.set_name(name)
