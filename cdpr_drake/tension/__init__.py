"""Tension distribution (seed paper, eq. 9): cable tensions t in [t_min, t_max] with W t = f.

- `distribution`: `distribute`, `distribute_many` and the per-sample `PolygonDistribution`
  (the polygon centroid of the paper's ref. [7], the QP, a brute-force reference);
- `problem`: the problem's data and its result (`TensionResult`, bounds checks);
- `qp`: the minimum-norm QP on Drake's solvers;
- `_polygon`: the compiled polygon walk.

The names a caller needs are importable from here.
"""

from .distribution import (METHODS, PolygonDistribution, distribute, distribute_many,
                           particular_and_null_space)
from .problem import TensionResult, check_bounds

__all__ = ["METHODS", "PolygonDistribution", "TensionResult", "check_bounds", "distribute",
           "distribute_many", "particular_and_null_space"]
