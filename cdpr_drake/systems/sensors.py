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

Delay of k >= 1 samples: a shift register (discrete state, the last k measurements, oldest
first) updated every control period; the outputs are its oldest entry, the measurement taken k
periods earlier. With k = 0 the outputs are the measurement of the current sample, computed
from the inputs (direct feedthrough, cached per input change).

Speed (it runs at 2 kHz in front of the controller): a small Diagram, like the plant and the
controllers: a C++ Multiplexer stacks the two inputs into one Python leaf (``sampler``), whose
state (or, without delay, its one output) a C++ Demultiplexer splits into the two output ports;
one input read and one writable view a sample instead of two reads, a copied register and two
Python output callbacks.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from .. import _kernels
from .ports import port_getters


@port_getters(inputs=("motor_angles", "motor_speeds"), outputs=("motor_angles", "motor_speeds"))
class Encoders(Diagram):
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
        self.num_cables = m
        self.period = float(period)
        self.counts_per_turn = int(counts_per_turn)
        self.quantum = 2.0 * math.pi / counts_per_turn if counts_per_turn else 0.0
        self.angle_noise_std = float(angle_noise_std)
        self.speed_noise_std = float(speed_noise_std)
        self.seed = int(seed)
        self.delay_samples = k = int(delay_samples)
        first = None
        if k:
            q0 = np.zeros(m) if initial_angles is None else np.asarray(initial_angles, dtype=float)
            if q0.shape != (m,) or not np.all(np.isfinite(q0)):
                raise ValueError(f"initial_angles: {q0.tolist()} given; {m} finite angles required")
            first = np.concatenate((q0, np.zeros(m)))
        builder = DiagramBuilder()
        inputs = builder.AddNamedSystem("inputs", Multiplexer([m, m]))
        sampler = builder.AddNamedSystem("sampler", _Sampler(self, first))
        split = builder.AddNamedSystem("outputs", Demultiplexer([m, m] + ([2 * m * (k - 1)] if k > 1 else [])))
        builder.Connect(inputs.get_output_port(), sampler.get_input_port())
        builder.Connect(sampler.get_output_port(), split.get_input_port())
        for i, port_name in enumerate(("motor_angles", "motor_speeds")):
            builder.ExportInput(inputs.get_input_port(i), port_name)
            builder.ExportOutput(split.get_output_port(i), port_name)
        builder.BuildInto(self)
        self.set_name(name)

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


class _Sampler(LeafSystem):
    """The encoders' leaf: input [q; q_dot] (2m); output the reading [q_meas; qdot_meas] of this
    sample (no delay: a cached feedthrough) or the state, the last k readings oldest first (the
    first 2m rows are the outputs)."""

    def __init__(self, encoders: Encoders, first):
        super().__init__()
        self._encoders = encoders
        size = 2 * encoders.num_cables
        self._input = self.DeclareVectorInputPort("measured", size)
        if first is None:
            cache = self.DeclareCacheEntry(
                "measurement", ValueProducer(allocate=Value[object](None).Clone, calc=self._calc_now),
                prerequisites_of_calc={self._input.ticket(), self.time_ticket()})
            self.DeclareVectorOutputPort("reading", size, lambda c, out: out.SetFromVector(cache.Eval(c)),
                                         prerequisites_of_calc={cache.ticket()})
            return
        index = self.DeclareDiscreteState(np.tile(first, encoders.delay_samples))
        self.DeclarePeriodicDiscreteUpdateEvent(encoders.period, 0.0, self._shift)
        self.DeclareStateOutputPort("reading", index)

    def _measure_input(self, context) -> np.ndarray:
        v = self._input.Eval(context)
        m = self._encoders.num_cables
        return self._encoders.measure(v[:m], v[m:], self._encoders.sample_index(context.get_time()))

    def _calc_now(self, context, value):
        value.set_value(self._measure_input(context))

    def _shift(self, context, discrete_state):
        register = discrete_state.get_mutable_value(0)    # holds the current values
        encoders = self._encoders
        if encoders.angle_noise_std or encoders.speed_noise_std:
            size = 2 * encoders.num_cables
            register[:-size] = register[size:].copy()
            register[-size:] = self._measure_input(context)
        else:                                              # one compiled call
            _kernels.encoder_shift_into(self._input.Eval(context), encoders.quantum, register)
