"""The experiment: a scenario turned into a Drake Diagram, simulated and swept."""

from .diagram import LOGGED_SIGNALS, DiagramHandles, make_diagram
from .simulation import RunResult, simulate

__all__ = ["LOGGED_SIGNALS", "DiagramHandles", "RunResult", "make_diagram", "simulate"]
