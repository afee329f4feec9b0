"""PayloadSchedule: the payload's inertial parameters over time (Section V-B's pick and drop)."""

from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from .. import payload
from .ports import port_getters


@port_getters(outputs=("payload", "payload_rates"))
class PayloadSchedule(Diagram):
    """The parameters of the payload carried at each time, for the plant to add to its own.

    ``schedule`` is the data of the same name, `cdpr_drake.payload.PayloadSchedule`.

    Output port ``payload`` (10): theta = [m, m c, h of I_P] in the platform frame (eq. 23,
    as dynamics.body_parameters), ``schedule.parameters(t)`` = fraction(t) theta_payload; it
    depends on time only. Drake's C++ TrajectorySource of the piecewise polynomial
    `payload.PayloadSchedule.parameters_trajectory`, since it is read every 0.5 ms.

    Output port ``payload_rates`` (20): [theta_dot; theta_ddot], the same polynomial's first
    and second derivatives (exact: the transfer is a quintic), for a controller told them
    (`stretch`, eq. S14-S15).
    """

    def __init__(self, schedule: payload.PayloadSchedule, *, name: str = "payload_schedule"):
        super().__init__()
        if not isinstance(schedule, payload.PayloadSchedule):
            raise ValueError(f"schedule: {type(schedule).__name__} given; a "
                             "cdpr_drake.payload.PayloadSchedule required")
        self._schedule = schedule
        builder = DiagramBuilder()
        trajectory = schedule.parameters_trajectory()
        source = builder.AddNamedSystem("parameters", TrajectorySource(trajectory))
        builder.ExportOutput(source.get_output_port(), "payload")
        rates = builder.AddNamedSystem("rates", TrajectorySource(trajectory.derivative(1), output_derivative_order=1))
        builder.ExportOutput(rates.get_output_port(), "payload_rates")
        builder.BuildInto(self)
        self.set_name(name)

    @property
    def schedule(self) -> payload.PayloadSchedule:
        return self._schedule
