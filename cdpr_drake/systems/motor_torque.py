"""MotorTorque: the motor torque of eq. 11, tau_m = tau_ff + R t.

The controller's joint feedforward plus the tension distribution's tensions through the winch
ratios: one block of the paper's diagram, two C++ primitives inside (a MatrixGain ``winch_ratio``
and an Adder ``sum``), so nothing of it runs in Python. Torques of other blocks (the tension
damping, `systems.tension_damping`) are added by the same Adder, one input port each.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain
from .ports import port_getters


@port_getters(inputs=("joint_feedforward", "tensions"), outputs=("motor_torque",))
class MotorTorque(Diagram):
    """Input ports ``joint_feedforward`` (m) tau_ff, ``tensions`` (m) t and one (m) for each name
    of ``added`` (torques added as they are); output port ``motor_torque`` (m)
    tau_m = tau_ff + R t (eq. 11) + the added torques, R = diag(winch ratios)."""

    def __init__(self, winch_ratios, *, added: tuple = (), name: str = "motor_torque"):
        super().__init__()
        r = np.asarray(winch_ratios, dtype=float)
        builder = DiagramBuilder()
        gain = builder.AddNamedSystem("winch_ratio", MatrixGain(np.diag(r)))
        total = builder.AddNamedSystem("sum", Adder(2 + len(added), r.size))
        builder.Connect(gain.get_output_port(), total.get_input_port(1))
        builder.ExportInput(total.get_input_port(0), "joint_feedforward")
        builder.ExportInput(gain.get_input_port(), "tensions")
        for i, port_name in enumerate(added):
            builder.ExportInput(total.get_input_port(2 + i), port_name)
        builder.ExportOutput(total.get_output_port(), "motor_torque")
        builder.BuildInto(self)
        self.set_name(name)
