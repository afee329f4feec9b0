"""Tension distribution (eq. 9; docs/theory/tension_distribution.md): `distribution` (`distribute`,
the per-sample `PolygonDistribution`), `problem` (`TensionResult`, the checks), `qp` and the
compiled walk `_polygon`; the names a caller needs are importable from here."""

from .distribution import (METHODS, PolygonDistribution, distribute, distribute_many,
                           particular_and_null_space)
from .problem import TensionResult, check_bounds

__all__ = ["METHODS", "PolygonDistribution", "TensionResult", "check_bounds", "distribute",
           "distribute_many", "particular_and_null_space"]
