"""Calibration errors: the truth's geometry differs from the controllers' model.

A real robot's drawing points A_i and attachment points B_i are known to a few millimetres
(CoGiRo's were measured with a laser tracker). `GeometryError` describes how the simulated truth
differs from the nominal model the controllers, the trajectory source and the tension
distribution keep: per point either explicit offsets or seeded Gaussian ones,

    a_i,true = a_i + delta_a_i,   b_i,true = b_i + delta_b_i,
    delta ~ N(0, std^2 I_3) per point, drawn from numpy's default_rng(seed) (A's, then B's).

The true model's winding law keeps the reference pose: its l0 are the true chord lengths there,
so the encoders read q = 0 with the true platform at the reference pose, as after homing the
robot there. Elsewhere the controllers' forward kinematics of the encoders is off.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import math

import numpy as np

from ..model import CdprModel


@dataclasses.dataclass
class GeometryError:
    """Offsets of the truth's exit and attachment points from the nominal model (module
    docstring); all zero by default."""

    # Standard deviation of each coordinate of the random offset of every exit point A_i [m].
    exit_points_std: float = 0.0
    # The same for the attachment points B_i (platform frame) [m].
    attachment_points_std: float = 0.0
    # Seed of the random offsets (numpy's default_rng(seed)).
    seed: int = 0
    # Explicit offsets instead [m]: m rows [dx, dy, dz] (empty: the random ones).
    exit_point_offsets: list[list[float]] = dataclasses.field(default_factory=list)
    attachment_point_offsets: list[list[float]] = dataclasses.field(default_factory=list)

    def offsets(self, num_cables: int) -> tuple[np.ndarray, np.ndarray]:
        """(delta_a, delta_b), (m, 3) each, or a ValueError naming the bad field."""
        m = num_cables
        for field in ("exit_points_std", "attachment_points_std"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"geometry_error.{field}: {value!r} given; a standard deviation >= 0 [m] required")
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0):
            raise ValueError(f"geometry_error.seed: {self.seed!r} given; an integer >= 0 required")
        rng = np.random.default_rng(self.seed)
        drawn = (self.exit_points_std * rng.standard_normal((m, 3)),
                 self.attachment_points_std * rng.standard_normal((m, 3)))
        out = []
        for field, explicit, random in (("exit_point_offsets", self.exit_point_offsets, drawn[0]),
                                        ("attachment_point_offsets", self.attachment_point_offsets, drawn[1])):
            if not len(explicit):
                out.append(random)
                continue
            std_field = "exit_points_std" if field.startswith("exit") else "attachment_points_std"
            if getattr(self, std_field):
                raise ValueError(f"geometry_error.{field}: given with {std_field} = "
                                 f"{getattr(self, std_field)}; one of the two required")
            a = np.asarray(explicit, dtype=float)
            if a.shape != (m, 3) or not np.all(np.isfinite(a)):
                raise ValueError(f"geometry_error.{field}: shape {a.shape} given; {m} finite rows "
                                 "[dx, dy, dz] [m] required")
            out.append(a)
        return out[0], out[1]

    @property
    def enabled(self) -> bool:
        """Whether the truth differs from the nominal model."""
        return bool(self.exit_points_std or self.attachment_points_std or len(self.exit_point_offsets)
                    or len(self.attachment_point_offsets))


def true_model(model: CdprModel, error: GeometryError) -> CdprModel:
    """The truth: ``model`` with the exit and attachment points offset by ``error`` (same
    reference pose, so its l0 are the true chords there); ``model`` itself when there is none."""
    delta_a, delta_b = error.offsets(model.num_cables)   # validates the fields
    if not error.enabled:
        return model
    return dataclasses.replace(model, exit_points=model.exit_points + delta_a,
                               attachment_points=model.attachment_points + delta_b)
