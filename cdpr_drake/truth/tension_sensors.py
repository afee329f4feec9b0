"""Cable-tension sensors: what a force sensor on each cable reads (biased, noisy, quantised).

The plant's ``measured_tensions``: t_meas,i = quantum floor((t_i + bias_i + std n_i,k) / quantum +
1/2) at plant sample k, t_i on the platform side or at the drum, n_i,k ~ N(0, 1) a function of
(seed, k, i) alone; docs/theory/tension_sensors.md, (S1). The kernels: `_kernels.standard_normal`
and `_kernels.tension_sensors_into`, called by the plant's step.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import math

import numpy as np

from .. import _kernels
from ..model import per_cable_field

#: Where a sensor can sit.
SENSOR_LOCATIONS = ("platform", "drum")


@dataclasses.dataclass
class TensionSensors:
    """The force sensors of the cables ((S1) of docs/theory/tension_sensors.md). The defaults
    read the platform-side tension exactly."""

    # Where the sensor sits: "platform" (at B_i) or "drum" (between winch and drawing point).
    at: str = "platform"
    # Standard deviation of the white noise [N]; 0 = none.
    noise_std: float = 0.0
    # Offset of each reading [N]: one value, or one per cable.
    bias: list[float] = per_cable_field(0.0)
    # The reading's quantum [N]; 0 = no quantisation.
    resolution: float = 0.0
    # Seed of the noise, an integer in [0, 2**53).
    seed: int = 0

    def vector(self, num_cables: int) -> np.ndarray:
        """[at drum (1.0) or platform (0.0), noise_std, resolution, seed, bias (m)]: the
        ``sensor`` argument of `tension_sensors_into`; ValueError naming a bad field."""
        if self.at not in SENSOR_LOCATIONS:
            raise ValueError(f"tension_sensors.at: {self.at!r} given; one of {', '.join(SENSOR_LOCATIONS)}")
        for field in ("noise_std", "resolution"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"tension_sensors.{field}: {value!r} given; a finite value >= 0 [N] required")
        if not (isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool)
                and 0 <= self.seed < 2 ** 53):   # carried in a float64 vector
            raise ValueError(f"tension_sensors.seed: {self.seed!r} given; an integer in [0, 2**53) required")
        bias = np.asarray(self.bias, dtype=float).ravel()
        bias = np.full(num_cables, bias[0]) if bias.size == 1 else bias
        if bias.shape != (num_cables,) or not np.all(np.isfinite(bias)):
            raise ValueError(f"tension_sensors.bias: {np.asarray(self.bias).tolist()} given; one finite "
                             f"value or {num_cables} [N] required")
        return np.r_[1.0 if self.at == "drum" else 0.0, float(self.noise_std), float(self.resolution),
                     float(self.seed), bias]


def measure(sensors: TensionSensors, platform, drum, sample: int) -> np.ndarray:
    """The readings of plant sample ``sample`` (numpy API of `tension_sensors_into`)."""
    platform = np.ascontiguousarray(platform, dtype=float)
    out = np.empty(platform.shape[0])
    _kernels.tension_sensors_into(sensors.vector(platform.shape[0]), int(sample), platform,
                                  np.ascontiguousarray(drum, dtype=float), out)
    return out
