"""The linearised elastic robot as Drake `LinearSystem`s for gain design (docs/theory/vibration.md)."""

from __future__ import annotations

from pydrake.systems.primitives import LinearSystem

from .. import vibration


def continuous_system(linearisation: vibration.Linearisation) -> LinearSystem:
    """eq. V2-V3 of ``linearisation`` (`vibration.linearise`, PD included) as a continuous
    LinearSystem (input ``u0``: the torque perturbation, output ``y0``: y)."""
    return LinearSystem(*linearisation.state_space())


def sampled_system(open_loop: vibration.Linearisation, *, period: float, kp, kd, winch_ratios,
                   encoder_delay: int, feedback=None, distribution=None, reference=None) -> LinearSystem:
    """eq. V5 (`vibration.sampled_loop` with these arguments: the PD, ``feedback`` and, given,
    the stretch-aware references of eq. D8) as a LinearSystem of ``time_period`` ``period``."""
    a, b, c, d = vibration.sampled_loop(open_loop, period=period, kp=kp, kd=kd, winch_ratios=winch_ratios,
                                        encoder_delay=encoder_delay, feedback=feedback,
                                        distribution=distribution, reference=reference)
    return LinearSystem(a, b, c, d, time_period=period)
