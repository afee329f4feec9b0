"""DualSpaceCompositeAdaptive: the dual-space adaptive controller with composite adaptation."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _composite_kernels, _kernels, kinematics, layouts, prediction_error, projection
from ..model import CdprModel
from ..stretch import CableStretchBelief
from .adaptive import AdaptationGains, DualSpaceAdaptiveLaw, refuse_sample
from .controller import CONTROL_PERIOD, CdprController, ControlLaw, PdGains
from .feedforward import NominalDynamics, add_winch_inertia


#: Where the tension sensors can sit (`tension_sensors.SENSOR_LOCATIONS`), and the sign s of
#: the capstan term each gives (docs/theory/prediction_error.md, "The capstan").
CAPSTAN_SIGNS = {"drum": _composite_kernels.CAPSTAN_DRUM, "platform": _composite_kernels.CAPSTAN_PLATFORM}


@dataclasses.dataclass(frozen=True)
class CapstanEstimate:
    """The drawing-point friction coefficient mu as one more estimate
    (docs/theory/prediction_error.md, "The capstan"): one mu shared by every drawing point, the
    entry 2m + 10 of theta, adapted by the prediction term with gain ``gamma`` through the same smooth projection as the others, onto
    [``lower``, ``upper``] with boundary layer ``delta``, from ``initial``.

    ``sensors_at``: where the tension sensors sit ("drum" or "platform"), which decides the
    equation the capstan term enters; ``winch_directions`` (m x 3, unit): from each drawing
    point toward its winch; ``sliding_speed`` v0 [m/s] of the smooth sign tanh(r q_dot / v0);
    ``compensate``: the joint feedforward also pays the loss.
    """

    sensors_at: str
    gamma: float
    lower: float
    upper: float
    delta: float
    initial: float
    winch_directions: np.ndarray
    sliding_speed: float
    # The motors also pay the capstan loss, tau_ff += R loss at mu_hat, the latest readings and
    # the desired speeds (docs/theory/prediction_error.md, "The capstan").
    compensate: bool = True

    def validated(self, m: int) -> "CapstanEstimate":
        if self.sensors_at not in CAPSTAN_SIGNS:
            raise ValueError(f"drawing_point_friction.sensors_at: {self.sensors_at!r} given; one of "
                             f"{', '.join(CAPSTAN_SIGNS)} required")
        try:
            prediction_error.check_capstan_estimate(self.gamma, (self.lower, self.upper), self.delta,
                                                    self.initial, self.sliding_speed)
        except ValueError as e:
            raise ValueError(f"drawing_point_friction.{e}") from None
        w = np.asarray(self.winch_directions, dtype=float)
        if w.shape != (m, 3) or not np.allclose(np.linalg.norm(w, axis=1), 1.0):
            raise ValueError(f"drawing_point_friction.winch_directions: {w.tolist()} given; {m} unit "
                             "3-vectors required")
        return self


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
    # The drawing-point friction as a 27th estimate (`CapstanEstimate`); None: the 26 of eq. 17, 23.
    capstan: CapstanEstimate | None = None

    def validated(self) -> "CompositeGains":
        prediction_error.check_composite(self.kappa, self.bandwidth)
        return self


class DualSpaceCompositeAdaptiveLaw(ControlLaw):
    """`DualSpaceAdaptive` (its law ``adaptive``: the same 26 parameters, PD, tension
    distribution and smooth projection; with ``composite.capstan`` its estimates carry mu too)
    whose estimates also follow the prediction error of the filtered dynamics from the
    measured cable tensions (Slotine and Li 1989; `prediction_error`):

        theta_dot = Proj(Gamma (Y^T s + kappa Y_f^T eps)).

    Extra input port ``measured_tensions`` (m, the cable-tension sensors; with ``elasticity``
    also ``distributed_tensions``, `DualSpaceAdaptiveLaw`). Extra output ports:
    ``parameter_estimates`` (2m + 10; 2m + 11 with ``composite.capstan``, mu last) and the parts
    of the prediction state (`layouts.PREDICTION_FIELDS`, then `layouts.CAPSTAN_FIELDS` with
    ``composite.capstan``), among them ``prediction_error`` = [eps_q; eps_x].
    """

    def __init__(self, model: CdprModel, nominal: NominalDynamics, adaptation: AdaptationGains, *,
                 composite: CompositeGains, period: float = CONTROL_PERIOD, initial_pose=None,
                 elasticity: CableStretchBelief | None = None):
        m = model.num_cables
        self.composite = composite.validated()
        capstan = self.composite.capstan
        if capstan is not None:
            capstan.validated(m)
        self.adaptive = DualSpaceAdaptiveLaw(model, nominal, adaptation, period=period, initial_pose=initial_pose,
                                             elasticity=elasticity, capstan=capstan)
        self.model, self.adaptation, self.elasticity = model, adaptation, elasticity
        self.period = self.adaptive.period
        self._prediction_parts = layouts.prediction_parts(m)
        beta, rate = prediction_error.filter_coefficients(self.composite.bandwidth, self.period)
        self._composite = layouts.composite_settings(m).stack(kappa=self.composite.kappa, beta=beta, rate=rate,
                                                              motor_inertia=model.motor_inertia)
        if capstan is None:
            self._capstan = layouts.CAPSTAN_SETTINGS.stack(sign=_composite_kernels.CAPSTAN_OFF, sliding_speed=1.0)
            self._winch_directions = np.zeros((m, 3))
        else:   # mu: the last estimate (`layouts.theta_layout`), adapted by the prediction term
            self._capstan = layouts.CAPSTAN_SETTINGS.stack(sign=CAPSTAN_SIGNS[capstan.sensors_at],
                                                           sliding_speed=capstan.sliding_speed,
                                                           compensate=1.0 if capstan.compensate else 0.0)
            self._winch_directions = np.ascontiguousarray(capstan.winch_directions, dtype=np.float64)
            self._prediction_parts += layouts.CAPSTAN_PARTS

    def extra_inputs(self) -> dict:
        return {"measured_tensions": self.model.num_cables, **self.adaptive.extra_inputs()}

    def initial_state(self) -> dict:
        state = self.adaptive.initial_state()
        state.update({name: np.zeros(size) for name, size in self._prediction_parts})
        return state

    def compiled_update(self, constants):
        """The adaptive law, the prediction errors, the projected step and the PD wrench in one
        compiled call (`_composite_kernels.composite_update_into`)."""
        adaptive = self.adaptive
        cables, fk, bounds, settings, composite = (constants.cables, constants.fk, adaptive.bounds,
                                                   adaptive.settings, self._composite)
        inputs = constants.inputs.offsets(adaptive.input_fields(layouts.COMPOSITE_INPUT_FIELDS))
        belief = adaptive.belief(constants.state)
        rows = constants.state.offsets(layouts.ADAPTIVE_FIELDS)
        zrows = constants.state.offsets(layouts.PREDICTION_FIELDS)
        tension_rows = constants.inputs.rows["measured_tensions"]
        crows = (constants.state.offsets(layouts.CAPSTAN_FIELDS) if self.composite.capstan is not None
                 else np.zeros(len(layouts.CAPSTAN_FIELDS), dtype=np.int64))
        capstan = (self._capstan, self._winch_directions, crows)

        def update(measured, state):
            if _composite_kernels.composite_update_into(cables, fk, inputs, rows, zrows, bounds, settings,
                                                        composite, capstan, belief, measured, state) != 0:
                refuse_sample(measured[tension_rows], "composite update")
        return update

    def feedforward(self, sample, state):
        """The generic update (``compiled=False``) of `_composite_kernels.composite_update_into`:
        the adaptive law's direction phi = Y^T s (`DualSpaceAdaptiveLaw.direction`), the prediction
        errors (`_composite_kernels.prediction_step_into` on this law's state, at the held pose
        estimates and outputs of `Sample.held` and the tensions read, `Sample.inputs`), the
        motors' capstan loss with ``compensate`` and the projected step along phi + kappa Y_f^T
        eps. Refused with ``elasticity`` (as the adaptive law's)."""
        adaptive, model, m = self.adaptive, self.model, self.model.num_cables
        theta = state["parameter_estimates"]
        to_x, f_ff, tau_ff, phi = adaptive.direction(sample, theta)
        tensions = _kernels.as_f64(sample.inputs["measured_tensions"])
        qdot = _kernels.as_f64(sample.qdot)
        twist = _kernels.computed(_kernels.mat_vec_into, 6, to_x, qdot)      # x_dot = -J^+ R q_dot
        inv_r = 1.0 / model.winch_ratios
        z_layout = layouts.Layout(self._prediction_parts)
        z = z_layout.stack(**{name: state[name] for name, _ in self._prediction_parts})
        crows = (z_layout.offsets(layouts.CAPSTAN_FIELDS) if self.composite.capstan is not None
                 else np.zeros(len(layouts.CAPSTAN_FIELDS), dtype=np.int64))
        held = sample.held
        wrenches = tuple(kinematics.wrench_matrix(model, held[name]) for name in ("pose_estimate", "pose_before"))
        phi_c = np.empty(theta.shape[0])
        _composite_kernels.prediction_step_into(
            z, z_layout.offsets(layouts.PREDICTION_FIELDS), wrenches, (tensions, twist, qdot),
            (held["wrench_command"], held["joint_feedforward"]), _kernels.as_f64(theta), inv_r, adaptive.settings,
            self._composite, (self._capstan, self._winch_directions, crows), phi_c, (False, np.zeros(10)))
        for name, rows in z_layout.rows.items():
            state[name][:] = z[rows]
        phi += self._composite[layouts.CS_KAPPA] * phi_c
        if self.composite.capstan is not None and self._capstan[layouts.CP_COMPENSATE] != 0.0:
            loss, g, dg = np.empty(m), np.empty(6), np.empty(6)
            _composite_kernels.capstan_wrench_into(
                _kernels.as_f64(sample.wrench_matrix), self._winch_directions, inv_r,
                self._capstan[layouts.CP_SLIDING_SPEED], self._capstan[layouts.CP_SIGN],
                theta[adaptive.theta.rows["capstan_friction"].start],
                _kernels.as_f64(sample.qdot_d), tensions, loss, g, dg)
            tau_ff += model.winch_ratios * loss
        add_winch_inertia(model, adaptive.motor_inertia, sample, tau_ff)
        theta[:] = projection.projected_step(theta, phi, *adaptive.bounds, adaptive.settings[layouts.AS_PERIOD])
        return f_ff, tau_ff


class DualSpaceCompositeAdaptive(CdprController):
    """The dual-space adaptive controller with composite adaptation
    (`DualSpaceCompositeAdaptiveLaw`); input ``measured_tensions`` beside the contract's;
    ``damping``: the active damping of `CdprController`."""

    def __init__(self, model: CdprModel, nominal: NominalDynamics, *, adaptation: AdaptationGains,
                 composite: CompositeGains, gains: PdGains, period: float = CONTROL_PERIOD,
                 initial_pose=None, name: str = "controller", elasticity: CableStretchBelief | None = None,
                 damping=None):
        super().__init__(model, DualSpaceCompositeAdaptiveLaw(
            model, nominal, adaptation, composite=composite, period=period, initial_pose=initial_pose,
            elasticity=elasticity),
            gains=gains, period=period, initial_pose=initial_pose, name=name, damping=damping)
