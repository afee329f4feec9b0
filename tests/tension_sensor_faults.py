"""A test-only model of imperfect cable-tension sensors in front of a controller."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem


class SensorFaults(LeafSystem):
    """measured = quantum round((t + bias + std n_k) / quantum), n_k standard normal drawn
    from the seeded generator of sample k = round(time / period): no state, reproducible,
    a feedthrough of the tensions (no delay)."""

    def __init__(self, m, *, std=0.0, bias=0.0, quantum=0.0, seed=0, period=5e-4):
        super().__init__()
        self._std, self._quantum, self._seed, self._period = std, quantum, seed, period
        self._bias = np.broadcast_to(np.asarray(bias, dtype=float), (m,)).copy()
        port = self.DeclareVectorInputPort("tensions", m)
        self.DeclareVectorOutputPort("measured", m, self._calc,
                                     prerequisites_of_calc={port.ticket(), self.time_ticket()})

    def _calc(self, context, output):
        t = self.get_input_port().Eval(context) + self._bias
        if self._std > 0:
            k = int(round(context.get_time() / self._period))
            t = t + self._std * np.random.default_rng([self._seed, k]).standard_normal(t.shape[0])
        if self._quantum > 0:
            t = self._quantum * np.round(t / self._quantum)
        output.SetFromVector(t)


def with_sensor_faults(controller, **faults) -> Diagram:
    """``controller`` behind `SensorFaults` on its ``measured_tensions`` input, with the same
    ports (a drop-in for `experiment.diagram.make_diagram`)."""
    builder = DiagramBuilder()
    ctrl = builder.AddSystem(controller)
    m = ctrl.GetInputPort("measured_tensions").size()
    sensors = builder.AddNamedSystem("tension_sensors", SensorFaults(m, **faults))
    builder.Connect(sensors.get_output_port(), ctrl.GetInputPort("measured_tensions"))
    for i in range(ctrl.num_input_ports()):
        port = ctrl.get_input_port(i)
        if port.get_name() != "measured_tensions":
            builder.ExportInput(port, port.get_name())
    builder.ExportInput(sensors.get_input_port(), "measured_tensions")
    for i in range(ctrl.num_output_ports()):
        builder.ExportOutput(ctrl.get_output_port(i), ctrl.get_output_port(i).get_name())
    diagram = builder.Build()
    diagram.set_name(controller.get_name())
    return diagram
