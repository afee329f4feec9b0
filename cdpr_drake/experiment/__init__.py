"""The experiment: a loaded scenario turned into a Drake Diagram (`experiment.blocks`,
`experiment.diagram`), simulated (`experiment.simulation`) and swept (`experiment.sweep_runner`,
`experiment.sweep_results`)."""

from .diagram import LOGGED_SIGNALS, DiagramHandles, make_diagram
from .simulation import RunResult, simulate

__all__ = ["LOGGED_SIGNALS", "DiagramHandles", "RunResult", "make_diagram", "simulate"]
