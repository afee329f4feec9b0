"""cdpr-drake: build, simulate and compare controllers of cable-driven parallel robots on Drake.

Public API: `cogiro()`, `CdprModel`, `load_scenario()`, `make_diagram()`, `simulate()`; the
math (`kinematics`, `dynamics`, `tension`, `projection`), the LeafSystems (`systems`), the
scenario (`config`) and the experiment (`experiment`) are importable packages and modules. Diagram-level names are imported lazily so that the math modules stay
usable without building anything.
"""

from .model import CdprModel, ModelError, cogiro

__all__ = ["CdprModel", "ModelError", "cogiro", "load_scenario", "make_diagram", "simulate"]


def __getattr__(name):
    if name == "load_scenario":
        from .config import load_scenario
        return load_scenario
    if name == "make_diagram":
        from .experiment import make_diagram
        return make_diagram
    if name == "simulate":
        from .experiment import simulate
        return simulate
    raise AttributeError(f"module 'cdpr_drake' has no attribute {name!r}")
