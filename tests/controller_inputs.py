"""The controller port contract's inputs from named values, for pinned test contexts."""

import numpy as np

from cdpr_drake.config import DualSpaceAdaptiveConfig, JointPDConfig
from cdpr_drake.experiment.blocks import adaptation_law, pd_gains

#: The paper's joint PD gains (Section V-C), as the diagram builder makes them.
PAPER_GAINS = pd_gains(JointPDConfig())
from cdpr_drake.layouts import DESIRED_FIELDS, desired_layout


def adaptation(m: int = 8, **fields):
    """The adaptation law of an adaptive controller entry with ``fields`` changed (Table II's
    values otherwise), as the diagram builder makes it."""
    return adaptation_law(DualSpaceAdaptiveConfig(**fields), m)


def contract_inputs(m: int):
    """The input ports of the contract, (name, size) for m cables."""
    return (("motor_angles", m), ("motor_speeds", m), ("desired", desired_layout(m).size))


def fix_inputs(system, context, values: dict) -> None:
    """Fixes every controller input of ``context`` from ``values`` (``motor_angles``,
    ``motor_speeds`` and the names of `DESIRED_FIELDS`; zeros where not given): the desired parts stacked
    into the ``desired`` port."""
    m = system.GetInputPort("motor_angles").size()
    for name in ("motor_angles", "motor_speeds"):
        system.GetInputPort(name).FixValue(
            context, np.asarray(values.get(name, np.zeros(m)), dtype=float))
    system.GetInputPort("desired").FixValue(
        context, desired_layout(m).stack(**{k: v for k, v in values.items() if k in DESIRED_FIELDS}))
