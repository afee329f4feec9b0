"""cdpr-drake: build, simulate and compare controllers of cable-driven parallel robots on Drake.

Public API: `cogiro()`, `CdprModel`, `load_scenario()`, `make_diagram()`, `simulate()`, each
imported when first used (a module needing none of them starts without the kernels or Drake)."""

__all__ = ["CdprModel", "ModelError", "cogiro", "load_scenario", "make_diagram", "simulate"]

_WHERE = {"CdprModel": "model", "ModelError": "model", "cogiro": "model", "load_scenario": "config",
          "make_diagram": "experiment", "simulate": "experiment"}


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module 'cdpr_drake' has no attribute {name!r}")
    import importlib
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
