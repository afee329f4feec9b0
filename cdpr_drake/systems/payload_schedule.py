"""PayloadSchedule: the payload's inertial parameters over time (Section V-B's pick and drop)."""

from __future__ import annotations

from pydrake.systems.framework import LeafSystem

from .. import payload


class PayloadSchedule(LeafSystem):
    """The parameters of the payload carried at each time, for the plant to add to its own.

    ``schedule`` is the data of the same name, `cdpr_drake.payload.PayloadSchedule`.

    Output port ``payload`` (10): theta = [m, m c, h of I_P] in the platform frame (eq. 23,
    as dynamics.body_parameters), ``schedule.parameters(t)``; it depends on time only.
    """

    def __init__(self, schedule: payload.PayloadSchedule, *, name: str = "payload_schedule"):
        super().__init__()
        if not isinstance(schedule, payload.PayloadSchedule):
            raise ValueError(f"schedule: {type(schedule).__name__} given; a "
                             "cdpr_drake.payload.PayloadSchedule required")
        self.set_name(name)
        self._schedule = schedule
        self.DeclareVectorOutputPort("payload", 10, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def schedule(self) -> payload.PayloadSchedule:
        return self._schedule

    def _calc(self, context, output):
        output.SetFromVector(self._schedule.parameters(context.get_time()))
