"""simulate: runs one scenario with the Drake Simulator and returns its logs and metrics.

A run ends "complete", "complete_with_failures" (to the end, with numerical trouble counted:
TD failures, slack cables, tensions over t_max or FK failures, `metrics.FAILURE_COUNTS`),
"interrupted" (Ctrl-C) or "failed" (e.g. a non-finite state); the logs up to the stop are
always returned, and the metrics say which it was and why.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
from typing import Callable, Optional

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import System

from ..config import Scenario, ScenarioError
from ..results.metrics import compute_metrics, failures
from .diagram import DiagramHandles, make_diagram


@dataclasses.dataclass
class RunResult:
    """One run: status (one of `metrics.STATUSES`), reason, logs, metrics, timing.

    ``logs`` maps signal names to (times (N,), values (N, k)); ``metrics`` is the dict of
    `metrics.compute_metrics` plus status, reason, sim_time_s and wall_time_s.
    """

    controller: str
    status: str
    reason: str
    logs: dict
    metrics: dict
    sim_time_s: float
    wall_time_s: float
    handles: Optional[DiagramHandles] = None


#: Peak memory of a run per byte of its log: the VectorLogSink's buffer grows by doubling
#: (up to 2x, 3x while it is copied), then the logs are copied out once more per signal.
LOG_MEMORY_FACTOR = 4.0


def available_memory() -> float | None:
    """Bytes of memory available to a new allocation (Linux MemAvailable; else the physical
    memory), None when neither can be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return 1024.0 * float(line.split()[1])
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def check_log_memory(scenario: Scenario, columns: int, available: float | None = None) -> None:
    """Refuses (ScenarioError, before anything runs) a run whose logs would not fit in memory:
    (duration / logging_period + 1) samples of ``columns`` float64 values, times
    `LOG_MEMORY_FACTOR`, against ``available`` bytes (default `available_memory`)."""
    available = available_memory() if available is None else available
    samples = math.floor(scenario.duration / scenario.logging_period) + 1
    needed = LOG_MEMORY_FACTOR * 8.0 * columns * samples
    if available is None or needed <= available:
        return
    fits = scenario.duration * available / needed  # the duration whose logs would fit
    period = scenario.logging_period * needed / available
    raise ScenarioError(
        f"duration = {scenario.duration:g} s with logging_period = {scenario.logging_period:g} s: "
        f"the logs ({samples:.3g} samples of {columns} values) would need about "
        f"{needed / 1e9:.3g} GB of memory, {available / 1e9:.3g} GB are available; shorten the "
        f"run (at most ~{fits:.3g} s) or log less often (logging_period >= {period:.2g} s, "
        f"e.g. --scenario-text '{{logging_period: {_round_up(period)}}}')")


def _round_up(period: float) -> str:
    """A round logging period at least ``period`` [s], for the message."""
    exponent = math.floor(math.log10(period))
    for mantissa in (1, 2, 5, 10):
        if mantissa * 10.0 ** exponent >= period:
            return f"{mantissa * 10.0 ** exponent:g}"
    return f"{period:g}"


def _simulator(scenario: Scenario, diagram) -> Simulator:
    simulator = Simulator(diagram)
    if scenario.plant.time_step == 0:
        ApplySimulatorConfig(scenario.simulator, simulator)
    return simulator


def load_kernels(scenario: Scenario, diagram) -> None:
    """Simulates two control periods of ``diagram`` in a throwaway Context, so that every
    compiled kernel the run calls is loaded from numba's cache (compiled, on a new machine)
    now, not inside the timed run; the systems keep their state in the Context, so the run is
    unchanged. A failure here is the run's to report."""
    with contextlib.suppress(Exception):  # the run meets it again and says why
        simulator = _simulator(scenario, diagram)
        simulator.Initialize()
        simulator.AdvanceTo(min(scenario.duration, 2 * scenario.control_period))


def simulate(scenario: Scenario, *, controller: str | System | None = None,
             progress: Optional[Callable[[float, float], None]] = None, chunk: float = 1.0,
             keep_diagram: bool = False, on_logs: Optional[Callable[[dict], None]] = None) -> RunResult:
    """Simulates ``scenario`` with the named controller (or a user's System).

    ``progress(sim_time, wall_time)`` is called after every ``chunk`` seconds of simulated time,
    ``on_logs(logs)`` once the run has stopped, before its metrics are computed (the command
    line hands the figures to their helper processes there).
    """
    handles = make_diagram(scenario, controller=controller)
    if handles.logger is not None:
        check_log_memory(scenario, handles.logger.get_input_port().size())
    load_kernels(scenario, handles.diagram)
    simulator = _simulator(scenario, handles.diagram)
    status, reason = "complete", ""
    start = time.perf_counter()
    try:
        simulator.Initialize()
        t = 0.0
        while t < scenario.duration - 1e-12:
            t = min(scenario.duration, t + chunk)
            simulator.AdvanceTo(t)
            if progress is not None:
                progress(t, time.perf_counter() - start)
    except KeyboardInterrupt:
        status, reason = "interrupted", "stopped by the user (Ctrl-C)"
    except Exception as e:  # a failed run keeps what it logged and says why
        status, reason = "failed", f"{type(e).__name__}: {e}"
    wall = time.perf_counter() - start
    context = simulator.get_context()
    sim_time = context.get_time()
    logs = handles.logs(context)
    if on_logs is not None:
        on_logs(logs)
    try:
        metrics = compute_metrics(handles.model, logs)
    except ValueError as e:
        metrics = {}
        if status == "complete":
            status, reason = "failed", str(e)
    counted = failures(metrics)
    if status == "complete" and counted:
        status, reason = "complete_with_failures", ", ".join(f"{n} {name}" for name, n in counted.items())
    metrics.update(status=status, reason=reason, sim_time_s=sim_time, wall_time_s=wall,
                   real_time_factor=sim_time / wall if wall > 0 else math.inf)
    return RunResult(handles.controller_name, status, reason, logs, metrics, sim_time, wall,
                     handles if keep_diagram else None)
