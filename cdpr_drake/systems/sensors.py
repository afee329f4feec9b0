"""Encoders: what the controller reads of the motor angles and speeds (quantised, noisy, late).

A real CDPR controller sees the winch angles through incremental or absolute encoders, sampled
by the control loop: a finite resolution, some electrical noise and a computation/communication
delay. `Encoders` sits between `CdprPlant` (the truth) and the controller in
`experiment.diagram.make_diagram` when `config.faults.sensors_enabled`; the friction model and the logs keep the
true signals.

Measurement of control sample k (time k * period), `measure`:
    q_meas    = quantum round((q + n_q) / quantum),  quantum = 2 pi / counts_per_turn
    qdot_meas = qdot + n_qdot
with n_q ~ N(0, angle_noise_std^2), n_qdot ~ N(0, speed_noise_std^2) per motor, drawn from
``numpy.random.default_rng((seed, k))``: the same sample always gets the same noise, however
often and from whichever context it is evaluated, and no generator state lives in the system.

Delay of k >= 1 samples: a shift register (discrete state, the ring buffer of the last k
measurements, newest first) updated every control period; the outputs are its oldest entry,
the measurement taken k periods earlier. With k = 0 the outputs are the measurement of the
current sample, computed from the inputs (direct feedthrough, cached per input change).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer


class Encoders(LeafSystem):
    """The encoder model between the plant and the controller.

    Input ports ``motor_angles``, ``motor_speeds`` (m): the plant's true q, q_dot. Output ports
    ``motor_angles``, ``motor_speeds`` (m): what the controller reads.

    Args:
        num_cables: m.
        period: the control period [s] (the sample clock of the noise and of the delay).
        counts_per_turn: encoder resolution; 0 = no quantisation.
        angle_noise_std: [rad], speed_noise_std: [rad/s]; 0 = no noise.
        seed: seed of the noise (an integer >= 0).
        delay_samples: k >= 0 control periods of delay.
        initial_angles: the motor angles the delay line starts filled with (default zeros,
            speeds zero): what the controller reads during the first k samples.
    """

    def __init__(self, num_cables: int, *, period: float, counts_per_turn: int = 0,
                 angle_noise_std: float = 0.0, speed_noise_std: float = 0.0, seed: int = 0,
                 delay_samples: int = 0, initial_angles=None, name: str = "encoders"):
        super().__init__()
        m = int(num_cables)
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period: {period!r} given; a positive period [s] required")
        for field, value in (("counts_per_turn", counts_per_turn), ("seed", seed),
                             ("delay_samples", delay_samples)):
            if not (isinstance(value, (int, np.integer)) and value >= 0):
                raise ValueError(f"{field}: {value!r} given; an integer >= 0 required")
        for field, value in (("angle_noise_std", angle_noise_std), ("speed_noise_std", speed_noise_std)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{field}: {value!r} given; a standard deviation >= 0 required")
        self.set_name(name)
        self.num_cables = m
        self.period = float(period)
        self.counts_per_turn = int(counts_per_turn)
        self.quantum = 2.0 * math.pi / counts_per_turn if counts_per_turn else 0.0
        self.angle_noise_std = float(angle_noise_std)
        self.speed_noise_std = float(speed_noise_std)
        self.seed = int(seed)
        self.delay_samples = int(delay_samples)

        self._q_port = self.DeclareVectorInputPort("motor_angles", m)
        self._qdot_port = self.DeclareVectorInputPort("motor_speeds", m)
        if self.delay_samples == 0:
            cache = self.DeclareCacheEntry(
                "measurement", ValueProducer(allocate=Value[object](None).Clone, calc=self._calc_now),
                prerequisites_of_calc={self._q_port.ticket(), self._qdot_port.ticket(),
                                       self.time_ticket()})
            self._now = cache
            tickets = {cache.ticket()}
            self.DeclareVectorOutputPort(
                "motor_angles", m, lambda c, out: out.SetFromVector(cache.Eval(c)[0:m]),
                prerequisites_of_calc=tickets)
            self.DeclareVectorOutputPort(
                "motor_speeds", m, lambda c, out: out.SetFromVector(cache.Eval(c)[m:]),
                prerequisites_of_calc=tickets)
        else:
            q0 = np.zeros(m) if initial_angles is None else np.asarray(initial_angles, dtype=float)
            if q0.shape != (m,) or not np.all(np.isfinite(q0)):
                raise ValueError(f"initial_angles: {q0.tolist()} given; {m} finite angles required")
            first = np.concatenate((q0, np.zeros(m)))
            # newest first: rows 0 .. k-1 of a (k, 2m) register, stored flat
            self._buffer = self.DeclareDiscreteState(np.tile(first, self.delay_samples))
            self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._shift)
            tickets = {self.discrete_state_ticket(self._buffer)}
            k, size = self.delay_samples, 2 * m
            oldest = slice((k - 1) * size, k * size)
            self.DeclareVectorOutputPort(
                "motor_angles", m,
                lambda c, out: out.SetFromVector(c.get_discrete_state(self._buffer).get_value()[oldest][0:m]),
                prerequisites_of_calc=tickets)
            self.DeclareVectorOutputPort(
                "motor_speeds", m,
                lambda c, out: out.SetFromVector(c.get_discrete_state(self._buffer).get_value()[oldest][m:]),
                prerequisites_of_calc=tickets)

    def sample_index(self, time: float) -> int:
        """The control sample k of ``time`` (k * period, to rounding)."""
        return int(round(time / self.period))

    def measure(self, q, qdot, sample_index: int) -> np.ndarray:
        """[q_meas; qdot_meas] (2m) of control sample ``sample_index`` (module docstring)."""
        q = np.array(q, dtype=float)
        qdot = np.array(qdot, dtype=float)
        if self.angle_noise_std or self.speed_noise_std:
            noise = np.random.default_rng((self.seed, int(sample_index))).standard_normal(2 * self.num_cables)
            q += self.angle_noise_std * noise[:self.num_cables]
            qdot += self.speed_noise_std * noise[self.num_cables:]
        if self.quantum:
            q = self.quantum * np.round(q / self.quantum)
        return np.concatenate((q, qdot))

    def _measure_inputs(self, context) -> np.ndarray:
        return self.measure(self._q_port.Eval(context), self._qdot_port.Eval(context),
                            self.sample_index(context.get_time()))

    def _calc_now(self, context, value):
        value.set_value(self._measure_inputs(context))

    def _shift(self, context, discrete_state):
        buffer = context.get_discrete_state(self._buffer).get_value()
        size = 2 * self.num_cables
        new = np.empty_like(buffer)
        new[size:] = buffer[:-size]
        new[0:size] = self._measure_inputs(context)
        discrete_state.set_value(self._buffer, new)
