"""cdpr-drake: build, simulate and compare controllers of cable-driven parallel robots on Drake."""

from .model import CdprModel, ModelError, cogiro

__all__ = ["CdprModel", "ModelError", "cogiro"]
