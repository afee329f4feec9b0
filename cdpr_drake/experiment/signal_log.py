"""SignalLog: the experiment's logger, one block of the diagram.

One input port per logged output port (named ``SYSTEM.PORT``), stacked by a C++ Multiplexer
into ONE VectorLogSink (``sink``): one C++ publish event per logging period instead of one per
signal (the costs of both: benchmarks/README.md, "Figures the code rests on").
"""

from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Multiplexer, VectorLogSink


class SignalLog(Diagram):
    """``inputs``: (port name, size) in the order they are stacked; ``period`` [s] of the log."""

    def __init__(self, inputs, period: float, *, name: str = "log"):
        super().__init__()
        inputs = list(inputs)
        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("stack", Multiplexer([size for _, size in inputs]))
        self.sink = builder.AddNamedSystem("sink", VectorLogSink(sum(size for _, size in inputs), period))
        builder.Connect(mux.get_output_port(), self.sink.get_input_port())
        for i, (port_name, _) in enumerate(inputs):
            builder.ExportInput(mux.get_input_port(i), port_name)
        builder.BuildInto(self)
        self.set_name(name)
