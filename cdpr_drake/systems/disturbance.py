"""WrenchPulse: an external wrench on the platform over a time window (a collision, a gust).

Drives the ``external_wrench`` input of `CdprPlant` ([force; moment] at P, base frame, added to
the right side of eq. 6) in `experiment.diagram.make_diagram` when `config.faults.pulse_enabled`.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem
from .ports import port_getters


@port_getters(outputs=("wrench",))
class WrenchPulse(LeafSystem):
    """Output port ``wrench`` (6): ``wrench`` for start <= t < start + duration, else zero.

    It depends on time only. The discrete plant reads it at its steps, so a pulse acts on the
    steps whose time lies in the window (duration / time_step of them, to rounding).
    """

    def __init__(self, wrench, *, start: float, duration: float, name: str = "external_wrench"):
        super().__init__()
        w = np.array(wrench, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ValueError(f"wrench: {np.asarray(wrench).tolist()} given; 6 finite numbers "
                             "[fx fy fz mx my mz] required")
        if not math.isfinite(start):
            raise ValueError(f"start: {start!r} given; a finite time [s] required")
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration: {duration!r} given; a duration >= 0 [s] required")
        self.set_name(name)
        self.wrench = w
        self.start = float(start)
        self.end = float(start) + float(duration)
        self._zero = np.zeros(6)
        self.DeclareVectorOutputPort("wrench", 6, self._calc, prerequisites_of_calc={self.time_ticket()})

    def value(self, t: float) -> np.ndarray:
        """The wrench applied at time t."""
        return self.wrench if self.start <= t < self.end else self._zero

    def _calc(self, context, output):
        output.SetFromVector(self.value(context.get_time()))
