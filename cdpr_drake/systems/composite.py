"""DualSpaceCompositeAdaptive: the dual-space adaptive controller with composite adaptation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _composite_kernels, layouts, prediction_error
from ..model import CdprModel
from .adaptive import AdaptationLaw, DualSpaceAdaptive
from .controller import CONTROL_PERIOD, PdGains
from .feedforward import NominalDynamics


@dataclasses.dataclass(frozen=True)
class CompositeGains:
    """Composite-adaptation settings (`prediction_error`).

    ``kappa`` weighs the prediction term against the tracking term in theta_dot = Proj(Gamma
    (Y^T s + kappa Y_f^T eps)); kappa = 0 is the paper's law. In a static hold the mass
    estimate's error decays at the rate Gamma_m kappa g^2 (~ 11.5 / s per 1e-3 of kappa with
    Table II's Gamma_m = 120); the discrete update stays stable while Gamma kappa |Y_f|^2 T < 2.
    ``bandwidth`` a [rad/s] of the low-pass H(s) = a / (s + a) on both sides of the
    prediction: higher follows a changing load sooner (lag ~ 1/a), lower passes less sensor
    noise (the filtered noise's std scales as sqrt(a T / 2)) and less of what the rigid model
    leaves out (cable and structure modes above a).
    """

    kappa: float
    bandwidth: float

    def validated(self) -> "CompositeGains":
        if not (math.isfinite(self.kappa) and self.kappa >= 0):
            raise ValueError(f"kappa: {self.kappa!r} given; a finite weight >= 0 required")
        if not (math.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise ValueError(f"bandwidth: {self.bandwidth!r} given; a positive filter bandwidth "
                             "a [rad/s] required")
        return self


class DualSpaceCompositeAdaptive(DualSpaceAdaptive):
    """`DualSpaceAdaptive` (same 26 parameters, PD, tension distribution and smooth projection)
    whose estimates also follow the prediction error of the filtered dynamics from the
    measured cable tensions (Slotine and Li 1989; `prediction_error`):

        theta_dot = Proj(Gamma (Y^T s + kappa Y_f^T eps)).

    Extra input port ``measured_tensions`` (m, the cable-tension sensors). Extra output ports:
    ``parameter_estimates`` (2m + 10) and the parts of the prediction state
    (`layouts.PREDICTION_FIELDS`), among them ``prediction_error`` = [eps_q; eps_x].
    """

    def __init__(self, model: CdprModel, nominal: NominalDynamics, *,
                 adaptation: AdaptationLaw, composite: CompositeGains,
                 gains: PdGains = PdGains(), period: float = CONTROL_PERIOD, initial_pose=None,
                 name: str = "controller"):
        self.composite = composite.validated()
        self._prediction_parts = layouts.prediction_parts(model.num_cables)
        super().__init__(model, nominal, adaptation=adaptation, gains=gains, period=period,
                         initial_pose=initial_pose, name=name)

    def extra_inputs(self) -> dict:
        return {"measured_tensions": self.model.num_cables}

    def extra_state(self) -> dict:
        state = super().extra_state()
        state.update({name: np.zeros(size) for name, size in self._prediction_parts})
        return state

    def _fused_update(self):
        super()._fused_update()
        beta, rate = prediction_error.filter_coefficients(self.composite.bandwidth, self.period)
        self._composite = np.concatenate(([self.composite.kappa, beta, rate],
                                          self.model.motor_inertia)).astype(np.float64)
        self._inputs = self.inputs_layout.offsets(layouts.COMPOSITE_INPUT_FIELDS)
        self._zrows = self.layout.offsets(layouts.PREDICTION_FIELDS)
        return self._update_composite

    def _update_composite(self, measured, state):
        """The adaptive law, the prediction errors, the projected step and the PD wrench in one
        compiled call (`_composite_kernels.composite_update_into`)."""
        if _composite_kernels.composite_update_into(
                self._cables, self._fk, self._inputs, self._rows, self._zrows, self._bounds,
                self._settings, self._composite, measured, state) != 0:
            tensions = measured[self.inputs_layout.rows["measured_tensions"]]
            if not np.all(np.isfinite(tensions)):
                raise ValueError(f"measured_tensions: {tensions.tolist()} read; finite tensions [N] "
                                 "required (a failed sensor?)")
            self._update(measured, state)   # the adaptive law's validated path raises its error
            raise ValueError("composite update: the prediction term Y_f^T eps is not finite "
                             f"(prediction state {state[self.state_rows['prediction_error']].tolist()})")
