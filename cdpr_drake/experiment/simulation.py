"""simulate: runs one scenario with the Drake Simulator and returns its logs and metrics.

A run ends "complete", "interrupted" (Ctrl-C) or "failed" (e.g. a non-finite state); the logs
up to the stop are always returned, and the metrics say which it was and why.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import System

from ..config import Scenario
from ..metrics import compute_metrics
from .diagram import DiagramHandles, make_diagram


@dataclasses.dataclass
class RunResult:
    """One run: status ("complete", "interrupted", "failed"), reason, logs, metrics, timing.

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


def simulate(scenario: Scenario, *, controller: str | System | None = None,
             progress: Optional[Callable[[float, float], None]] = None, chunk: float = 1.0,
             keep_diagram: bool = False) -> RunResult:
    """Simulates ``scenario`` with the named controller (or a user's System).

    ``progress(sim_time, wall_time)`` is called after every ``chunk`` seconds of simulated time.
    """
    handles = make_diagram(scenario, controller=controller)
    simulator = Simulator(handles.diagram)
    if scenario.plant.time_step == 0:
        ApplySimulatorConfig(scenario.simulator, simulator)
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
    try:
        metrics = compute_metrics(handles.model, logs)
    except ValueError as e:
        metrics = {}
        if status == "complete":
            status, reason = "failed", str(e)
    metrics.update(status=status, reason=reason, sim_time_s=sim_time, wall_time_s=wall,
                   real_time_factor=sim_time / wall if wall > 0 else math.inf)
    return RunResult(handles.controller_name, status, reason, logs, metrics, sim_time, wall,
                     handles if keep_diagram else None)
