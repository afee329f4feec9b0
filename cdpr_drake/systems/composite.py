"""DualSpaceCompositeAdaptive: the dual-space adaptive controller with composite adaptation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _composite_kernels, layouts, prediction_error
from ..model import CdprModel
from .adaptive import AdaptationGains, DualSpaceAdaptiveLaw
from .controller import CONTROL_PERIOD, CdprController, PdGains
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


class DualSpaceCompositeAdaptiveLaw(DualSpaceAdaptiveLaw):
    """`DualSpaceAdaptive` (same 26 parameters, PD, tension distribution and smooth projection)
    whose estimates also follow the prediction error of the filtered dynamics from the
    measured cable tensions (Slotine and Li 1989; `prediction_error`):

        theta_dot = Proj(Gamma (Y^T s + kappa Y_f^T eps)).

    Extra input port ``measured_tensions`` (m, the cable-tension sensors). Extra output ports:
    ``parameter_estimates`` (2m + 10) and the parts of the prediction state
    (`layouts.PREDICTION_FIELDS`), among them ``prediction_error`` = [eps_q; eps_x].
    """

    def __init__(self, model: CdprModel, nominal: NominalDynamics, adaptation: AdaptationGains, *,
                 composite: CompositeGains, period: float = CONTROL_PERIOD, initial_pose=None):
        super().__init__(model, nominal, adaptation, period=period, initial_pose=initial_pose)
        self.composite = composite.validated()
        self._prediction_parts = layouts.prediction_parts(model.num_cables)
        beta, rate = prediction_error.filter_coefficients(self.composite.bandwidth, self.period)
        self._composite = np.concatenate(([self.composite.kappa, beta, rate],
                                          model.motor_inertia)).astype(np.float64)

    def extra_inputs(self) -> dict:
        return {"measured_tensions": self.model.num_cables}

    def initial_state(self) -> dict:
        state = super().initial_state()
        state.update({name: np.zeros(size) for name, size in self._prediction_parts})
        return state

    def compiled_update(self, constants):
        """The adaptive law, the prediction errors, the projected step and the PD wrench in one
        compiled call (`_composite_kernels.composite_update_into`)."""
        cables, fk, bounds, settings, composite = (constants.cables, constants.fk, self.bounds,
                                                   self.settings, self._composite)
        inputs = constants.inputs.offsets(layouts.COMPOSITE_INPUT_FIELDS)
        rows = constants.state.offsets(layouts.ADAPTIVE_FIELDS)
        zrows = constants.state.offsets(layouts.PREDICTION_FIELDS)
        tension_rows = constants.inputs.rows["measured_tensions"]

        def update(measured, state):
            if _composite_kernels.composite_update_into(cables, fk, inputs, rows, zrows, bounds, settings,
                                                        composite, measured, state) != 0:
                tensions = measured[tension_rows]
                if not np.all(np.isfinite(tensions)):
                    raise ValueError(f"measured_tensions: {tensions.tolist()} read; finite tensions "
                                     "[N] required (a failed sensor?)")
                raise ValueError("composite update: non-finite estimates or adaptation direction, "
                                 "or J^T J singular at the pose estimate")
        return update

    def feedforward(self, sample, state):
        """Refused: the prediction error reads the outputs the controller held one and two
        samples before (the torques behind the measured tensions, `prediction_error`), which
        the generic update does not hand a law; the compiled update is this law's one path."""
        raise ValueError("DualSpaceCompositeAdaptiveLaw: no generic update (compiled=False); "
                         "its prediction error needs the controller's held outputs, which only the "
                         "compiled update reads")


class DualSpaceCompositeAdaptive(CdprController):
    """The dual-space adaptive controller with composite adaptation
    (`DualSpaceCompositeAdaptiveLaw`); input ``measured_tensions`` beside the contract's."""

    def __init__(self, model: CdprModel, nominal: NominalDynamics, *, adaptation: AdaptationGains,
                 composite: CompositeGains, gains: PdGains, period: float = CONTROL_PERIOD,
                 initial_pose=None, name: str = "controller"):
        super().__init__(model, DualSpaceCompositeAdaptiveLaw(
            model, nominal, adaptation, composite=composite, period=period, initial_pose=initial_pose),
            gains=gains, period=period, initial_pose=initial_pose, name=name)
