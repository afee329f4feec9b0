"""The machine line every benchmark prints first: CPU, load, and two unit costs measured now.

The figures of this package's benchmarks are dominated by calls between Python and Drake's C++
(see README.md), whose cost differs between machines by 2x and more for the same CPU model
name on a VM. So each script prints, measured in the same process, the two unit costs that
explain most of that difference:

- ``python loop``: one ``sum(range(1000))`` (the interpreter's speed);
- ``drake call``: one ``InputPort.Eval`` of a C++ ConstantVectorSource(8) from Python (one
  Python -> Drake call with a numpy result, the unit of the per-sample overhead).

Compare figures across machines through these, not through the CPU name.
"""

from __future__ import annotations

import os
import timeit

import numpy as np


def _median_us(statement, setup: dict, number: int) -> float:
    runs = timeit.repeat(statement, globals=setup, number=number, repeat=7)
    return float(np.median(runs)) / number * 1e6


def unit_costs() -> tuple[float, float]:
    """(python loop us, drake call us), medians of 7 timings."""
    from pydrake.systems.primitives import ConstantVectorSource  # noqa: PLC0415 (a heavy import)
    source = ConstantVectorSource(np.zeros(8))
    setup = {"port": source.get_output_port(), "context": source.CreateDefaultContext()}
    return (_median_us("sum(range(1000))", {}, 2000),
            _median_us("port.Eval(context)", setup, 20000))


def describe() -> str:
    """CPU model, logical CPUs, load average and the unit costs, on one line."""
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            model = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")),
                         model)
    except OSError:
        pass
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    loop, call = unit_costs()
    return (f"{model}, {os.cpu_count()} logical CPUs, load average {load}; "
            f"python loop {loop:.1f} us, drake call {call:.2f} us")
