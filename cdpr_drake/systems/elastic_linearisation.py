"""The linearised elastic robot as Drake `LinearSystem`s, for designing gains with Drake's tools.

The plant's kernels are float64 (numba), so `pydrake.systems.primitives.Linearize` (AutoDiff)
does not apply; the matrices are built from the model (`vibration`, eq. V1-V5; why not by
differencing the discrete step: `vibration`'s docstring). Two systems:

- `continuous_system`: eq. V2-V3, x_dot = A x + B u, y = C x: the robot held by its joint PD in
  continuous time (its eigenvalues are `vibration.closed_loop_modes`'); input u the motor torque
  perturbation (m), outputs y (rows: `vibration.output_layout`: platform-side tensions, motor
  angles, motor speeds, platform pose);
- `sampled_system`: eq. V5, the loop as the diagram closes it (plant held over each control
  period, the joint PD through the encoder delay and the controller's hold, the tension damping
  of `active_damping` through its own hold), discrete with ``time_period`` = the control period;
  its input is a torque added to the motors', its outputs y at each sample.

Either one's A, B, C go to `pydrake.systems.controllers.LinearQuadraticRegulator` or
`DiscreteTimeLinearQuadraticRegulator` (examples/design_damping.py).
"""

from __future__ import annotations

from pydrake.systems.primitives import LinearSystem

from .. import vibration


def continuous_system(linearisation: vibration.Linearisation) -> LinearSystem:
    """eq. V2-V3 of ``linearisation`` (`vibration.linearise`, PD included) as a continuous
    LinearSystem (input ``u0``: the torque perturbation, output ``y0``: y)."""
    return LinearSystem(*linearisation.state_space())


def sampled_system(open_loop: vibration.Linearisation, *, period: float, kp, kd, winch_ratios,
                   encoder_delay: int, feedback=None) -> LinearSystem:
    """eq. V5 (`vibration.sampled_loop`: ``open_loop`` linearised with kp = kd = 0, the PD
    ``kp``, ``kd`` and the damping law ``feedback`` closed in discrete time) as a LinearSystem
    with ``time_period`` = ``period``."""
    a, b, c, d = vibration.sampled_loop(open_loop, period=period, kp=kp, kd=kd, winch_ratios=winch_ratios,
                                        encoder_delay=encoder_delay, feedback=feedback)
    return LinearSystem(a, b, c, d, time_period=period)
