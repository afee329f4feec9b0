"""What one Python <-> Drake crossing costs inside a simulation: the unit prices behind the
per-sample budget (benchmarks/README.md, "Where the time goes now").

Each figure is the difference of CPU µs per 0.5 ms sample between two small diagrams simulated
for 2 s that differ by one kind of crossing (medians of ``--repeats`` runs, measured in this run):

- discrete update callback: a Python LeafSystem with a periodic discrete update that does nothing;
- ``get_mutable_value``: one more writable view of a discrete state group in that update;
- input ``Eval``: one more read, in that update, of a C++ state output port;
- Python output port: one more Python output callback (which reads its input) between the two;
- numba: one call of a compiled function with 3 and with 20 array arguments (outside Drake).

    python benchmarks/drake_call_costs.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
import timeit

import numba
import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from machine import describe  # benchmarks/machine.py (this script's directory)

PERIOD, DURATION = 5e-4, 2.0


class _Discrete(LeafSystem):
    """``groups`` state groups (each a state output port), ``inputs`` input ports; its update
    opens ``views`` writable views and reads every input."""

    def __init__(self, groups: int, inputs: int, views: int):
        super().__init__()
        all_groups = [self.DeclareDiscreteState(8) for _ in range(groups)]
        self._groups = all_groups[:views]
        self._inputs = [self.DeclareVectorInputPort(f"u{i}", 8) for i in range(inputs)]
        for i, group in enumerate(all_groups):
            self.DeclareStateOutputPort(f"y{i}", group)
        self.DeclarePeriodicDiscreteUpdateEvent(PERIOD, 0.0, self._update)

    def _update(self, context, state):
        for port in self._inputs:
            port.Eval(context)
        for group in self._groups:
            state.get_mutable_value(group)


class _PythonOutput(LeafSystem):
    def __init__(self):
        super().__init__()
        self._input = self.DeclareVectorInputPort("u", 8)
        self.DeclareVectorOutputPort("y", 8, self._calc, prerequisites_of_calc={self._input.ticket()})

    def _calc(self, context, output):
        output.get_mutable_value()[:] = self._input.Eval(context)


def _us_per_sample(groups: int = 1, views: int = 1, inputs: int = 0, through_python: int = 0) -> float:
    builder = DiagramBuilder()
    source = builder.AddSystem(_Discrete(1, 0, 1))
    sink = builder.AddSystem(_Discrete(groups, inputs, views))
    for i in range(inputs):
        port = source.get_output_port(0)
        if i < through_python:
            relay = builder.AddSystem(_PythonOutput())
            builder.Connect(port, relay.get_input_port())
            port = relay.get_output_port()
        builder.Connect(port, sink.get_input_port(i))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(DURATION)
    return (time.process_time() - start) / (DURATION / PERIOD) * 1e6


@numba.njit(cache=False)
def _three(a, b, c):
    a[0] = b[0] + c[0]


@numba.njit(cache=False)
def _twenty(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15, a16, a17, a18, a19):
    a0[0] = a1[0] + a19[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    def median(**kwargs) -> float:
        return float(np.median([_us_per_sample(**kwargs) for _ in range(args.repeats)]))

    print(describe())
    _us_per_sample()  # the first simulation of a process runs slower (first-call set-up)
    base = median()
    one_view, nine_views = median(groups=9, views=1), median(groups=9, views=9)
    evals, python = median(inputs=4), median(inputs=4, through_python=4)
    arrays = [np.zeros(8) for _ in range(20)]
    _three(*arrays[:3])
    _twenty(*arrays)
    numba3 = min(timeit.repeat(lambda: _three(*arrays[:3]), number=20000, repeat=5)) / 20000 * 1e6
    numba20 = min(timeit.repeat(lambda: _twenty(*arrays), number=20000, repeat=5)) / 20000 * 1e6
    print(f"{'crossing':<52}{'us':>8}")
    print(f"{'two Python discrete updates (1 view each), per sample':<52}{base:>8.2f}")
    print(f"{'get_mutable_value of one more state group':<52}{(nine_views - one_view) / 8:>8.2f}")
    print(f"{'input Eval of a C++ state output port':<52}{(evals - base) / 4:>8.2f}")
    print(f"{'Python output port (its callback, Eval and view)':<52}{(python - evals) / 4:>8.2f}")
    print(f"{'numba call, 3 array arguments':<52}{numba3:>8.2f}")
    print(f"{'numba call, 20 array arguments':<52}{numba20:>8.2f}")


if __name__ == "__main__":
    main()
