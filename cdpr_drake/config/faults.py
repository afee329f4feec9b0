"""Faults and disturbances injected into a scenario (all disabled by default): the schema's
``faults`` section and its checks; no Drake.

`FaultConfig` is the ``faults`` field of a `config.scenario.Scenario`. Each enabled fault adds
or configures one block of `experiment.diagram.make_diagram`; with every fault disabled the
diagram is exactly the fault-free one (same systems, same graph).

    fault                       where it acts                            block
    encoder quantisation/noise  plant encoders -> controller              systems.sensors.Encoders
    sensor delay (k samples)    plant encoders -> controller              systems.sensors.Encoders
    motor torque saturation     motor_torque (tau_ff + R t) -> plant      pydrake Saturation
    heavy payload               payload.mass (+ allow_infeasible_trajectory to run it anyway)
    sudden payload drop         payload schedule                          `payload.SuddenDrop`
    friction drift              true winch friction                       WinchFriction(drift_per_s)
    external wrench pulse       plant's external_wrench input             systems.disturbance.WrenchPulse

A payload heavier than the robot can carry is just ``payload.mass``; `config.validation.validate_scenario`
refuses a trajectory that leaves the wrench-feasible workspace (`first_infeasible_point` there)
unless ``allow_infeasible_trajectory`` says to run it on purpose and count the TD failures.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import math
from typing import Callable, Optional

#: The motor torque limit of CoGiRo's winches [N m] (the paper, Section V-D: "about 280 Nm").
PAPER_TORQUE_LIMIT = 280.0
#: Encoder resolution of a 20-bit absolute encoder [counts per turn], a typical value.
ENCODER_20_BIT = 2 ** 20
#: Largest sensor delay accepted [samples] (a shift register of this many samples per signal).
MAX_DELAY_SAMPLES = 10_000


@dataclasses.dataclass
class WrenchPulseConfig:
    """A constant wrench on the platform at P over [start, start + duration)."""

    # Start time of the pulse [s].
    start: float = 0.0
    # Duration of the pulse [s]; 0 = no pulse.
    duration: float = 0.0
    # [fx fy fz mx my mz] applied at P, base frame [N, N m].
    wrench: list[float] = dataclasses.field(default_factory=lambda: [0.0] * 6)


@dataclasses.dataclass
class FaultConfig:
    """Faults and disturbances of a run; every field's default means "no fault"."""

    # Encoder resolution [counts per motor turn] the controller reads q through (e.g. 2**20);
    # 0 = ideal encoders (no quantisation).
    encoder_counts_per_turn: int = 0
    # Standard deviation of Gaussian noise added to each motor angle before quantisation [rad].
    encoder_noise_std: float = 0.0
    # Standard deviation of Gaussian noise added to each motor speed [rad/s].
    encoder_speed_noise_std: float = 0.0
    # Seed of the noise: the draw of control sample k comes from numpy's default_rng((seed, k)),
    # so a run is reproducible and independent of when or how often the output is evaluated.
    noise_seed: int = 0
    # The controller reads measurements k control periods old (k >= 0; 0 = no added delay).
    sensor_delay_samples: int = 0
    # Motor torque saturation |tau_m| <= limit [N m] (CoGiRo's motors: 280); null = none.
    torque_limit: Optional[float] = None
    # Run even when the pre-flight check finds that the desired trajectory needs tensions
    # outside the cable limits (e.g. a payload heavier than the robot can carry): the run then
    # counts the TD failures instead of being refused.
    allow_infeasible_trajectory: bool = False
    # The payload falls off at this time [s] (whatever the schedule says); null = never.
    payload_drop_time: Optional[float] = None
    # How long the sudden drop takes [s] (minimum-jerk fall of the carried fraction to 0).
    payload_drop_duration: float = 1e-3
    # The true winch friction coefficients scale as (1 + friction_drift_per_s * t) [1/s]
    # (e.g. warming grease); 0 = constant friction.
    friction_drift_per_s: float = 0.0
    # An external wrench pulse on the platform (e.g. a collision or a gust).
    external_wrench: WrenchPulseConfig = dataclasses.field(default_factory=WrenchPulseConfig)


# --- which faults are on ---------------------------------------------------------------------

def sensors_enabled(faults: FaultConfig) -> bool:
    """Whether the controller reads the encoders through `systems.sensors.Encoders`."""
    return bool(faults.encoder_counts_per_turn or faults.encoder_noise_std
                or faults.encoder_speed_noise_std or faults.sensor_delay_samples)


def pulse_enabled(faults: FaultConfig) -> bool:
    """Whether a `systems.disturbance.WrenchPulse` drives the plant's external_wrench port."""
    pulse = faults.external_wrench
    return pulse.duration > 0 and any(v != 0 for v in pulse.wrench)


def enabled_faults(faults: FaultConfig) -> list[str]:
    """Names of the enabled faults (empty: the fault-free run)."""
    names = []
    if faults.encoder_counts_per_turn:
        names.append("encoder_quantisation")
    if faults.encoder_noise_std or faults.encoder_speed_noise_std:
        names.append("encoder_noise")
    if faults.sensor_delay_samples:
        names.append("sensor_delay")
    if faults.torque_limit is not None:
        names.append("torque_saturation")
    if faults.payload_drop_time is not None:
        names.append("payload_drop")
    if faults.friction_drift_per_s:
        names.append("friction_drift")
    if pulse_enabled(faults):
        names.append("external_wrench")
    return names


# --- validation -------------------------------------------------------------------------------

def validate_faults(faults: FaultConfig, *, duration: float,
                    refuse: Callable[[str, object, str], None]) -> None:
    """Checks the fields of ``faults``; calls ``refuse(field, value, allowed)`` (which raises)
    on the first bad one. ``duration`` is the scenario's (the friction drift must keep the
    coefficients >= 0 until the end)."""
    def finite(value) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

    def integer(value) -> bool:
        return isinstance(value, int) and not isinstance(value, bool)

    f = faults
    if not (integer(f.encoder_counts_per_turn) and f.encoder_counts_per_turn >= 0):
        refuse("faults.encoder_counts_per_turn", f.encoder_counts_per_turn,
               "an integer >= 0 required (0: ideal encoders; e.g. 1048576 for 20 bits)")
    for name in ("encoder_noise_std", "encoder_speed_noise_std"):
        value = getattr(f, name)
        if not (finite(value) and value >= 0):
            refuse(f"faults.{name}", value, "a standard deviation >= 0 required (0: no noise)")
    if not (integer(f.noise_seed) and 0 <= f.noise_seed < 2 ** 63):
        refuse("faults.noise_seed", f.noise_seed, "an integer in [0, 2**63) required")
    if not (integer(f.sensor_delay_samples) and 0 <= f.sensor_delay_samples <= MAX_DELAY_SAMPLES):
        refuse("faults.sensor_delay_samples", f.sensor_delay_samples,
               f"an integer number of control periods in [0, {MAX_DELAY_SAMPLES}] required")
    if f.torque_limit is not None and not (finite(f.torque_limit) and f.torque_limit > 0):
        refuse("faults.torque_limit", f.torque_limit,
               f"null (no saturation) or a positive torque [N m] required (CoGiRo: {PAPER_TORQUE_LIMIT})")
    if not isinstance(f.allow_infeasible_trajectory, bool):
        refuse("faults.allow_infeasible_trajectory", f.allow_infeasible_trajectory, "true or false required")
    if f.payload_drop_time is not None and not finite(f.payload_drop_time):
        refuse("faults.payload_drop_time", f.payload_drop_time, "null (no drop) or a finite time [s] required")
    if not (finite(f.payload_drop_duration) and f.payload_drop_duration > 0):
        refuse("faults.payload_drop_duration", f.payload_drop_duration, "a positive duration [s] required")
    drift = f.friction_drift_per_s
    if not (finite(drift) and 1.0 + drift * duration >= 0):
        refuse("faults.friction_drift_per_s", drift,
               f"a finite rate [1/s] with 1 + rate * duration >= 0 required (friction stays >= 0; "
               f"duration {duration} s)")
    pulse = f.external_wrench
    if not finite(pulse.start):
        refuse("faults.external_wrench.start", pulse.start, "a finite time [s] required")
    if not (finite(pulse.duration) and pulse.duration >= 0):
        refuse("faults.external_wrench.duration", pulse.duration, "a duration >= 0 [s] required (0: no pulse)")
    if len(pulse.wrench) != 6 or not all(finite(v) for v in pulse.wrench):
        refuse("faults.external_wrench.wrench", pulse.wrench,
               "6 finite numbers [fx fy fz mx my mz] (N, N m, base frame) required")


__all__ = ["FaultConfig", "WrenchPulseConfig", "PAPER_TORQUE_LIMIT", "ENCODER_20_BIT",
           "sensors_enabled", "pulse_enabled", "enabled_faults", "validate_faults"]
