"""cdpr-drake: build, simulate and compare controllers of cable-driven parallel robots on Drake.

Public API: `cogiro()`, `CdprModel`, `load_scenario()`, `make_diagram()`, `simulate()`; the
math (`kinematics`, `dynamics`, `tension`, `projection`), the LeafSystems (`systems`), the
scenario (`config`) and the experiment (`experiment`) are importable packages and modules.
Every name here is imported when first used, so that a module which needs none of them (the
figures' helper processes, `plots`) starts without the compiled kernels or Drake.
"""

__all__ = ["CdprModel", "ModelError", "cogiro", "load_scenario", "make_diagram", "simulate"]

_WHERE = {"CdprModel": "model", "ModelError": "model", "cogiro": "model", "load_scenario": "config",
          "make_diagram": "experiment", "simulate": "experiment"}


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module 'cdpr_drake' has no attribute {name!r}")
    import importlib
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
