"""DualSpaceAdaptive: the dual-space adaptive controller of Fig. 4 (eq. 14-32)."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _kernels, dynamics, kinematics, layouts, projection
from ..stretch import STRETCH_OFF, CableStretchBelief
from ..dynamics import S_X_FORMS
from ..model import CdprModel
from .controller import CONTROL_PERIOD, CdprController, ControlLaw, PdGains
from .feedforward import NominalDynamics, add_winch_inertia



@dataclasses.dataclass(frozen=True)
class AdaptationGains:
    """The adaptation law's parameters, one entry per estimate theta = [theta_q (2m); theta_x
    (10)] (eq. 17, 23): gains ``gamma`` (Gamma), projection bounds ``lower``, ``upper`` (a, b)
    and boundary-layer widths ``delta`` of Khalil's projection (eq. 19, 31), the gain
    ``lambda0`` of lambda = lambda0 / (1 + |e_q|) (eq. 18) and the form of s_x
    (`dynamics.S_X_FORMS`; with the winding sign of eq. 1 both carry a minus sign here). The
    paper's values (Table II) are the defaults of the scenario's controller entry
    (`config.scenario.DualSpaceAdaptiveConfig`)."""

    gamma: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    delta: np.ndarray
    lambda0: float
    s_x_form: str

    def checked(self, m: int) -> tuple:
        """(gamma, lower, upper, delta) as float arrays of 2m + 10 entries, or a ValueError
        naming the field, its value and what is required."""
        if self.s_x_form not in S_X_FORMS:
            raise ValueError(f"s_x_form: {self.s_x_form!r} given; one of {S_X_FORMS} allowed")
        if not (np.isfinite(self.lambda0) and self.lambda0 > 0):
            raise ValueError(f"lambda0: {self.lambda0!r} given; a positive gain required")
        n = layouts.theta_layout(m).size
        out = []
        for name in ("gamma", "lower", "upper", "delta"):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name}: {np.asarray(getattr(self, name)).tolist()} given; "
                                 f"{n} finite values (one per estimate) required")
            out.append(value)
        gamma, lower, upper, delta = out
        if np.any(gamma < 0) or np.any(lower > upper) or np.any(delta <= 0):
            raise ValueError(f"adaptation: gamma >= 0, lower <= upper and delta > 0 required (gamma "
                             f"{gamma.tolist()}, lower {lower.tolist()}, upper {upper.tolist()}, "
                             f"delta {delta.tolist()})")
        return gamma, lower, upper, delta


class DualSpaceAdaptiveLaw(ControlLaw):
    """Fig. 4, eq. 14-32: the feedforward terms of Fig. 3 with 26 parameters estimated online.

    Reference velocities q_dot_r = q_dot_d + lambda e_q, lambda = lambda0 / (1 + ||e_q||)
    (eq. 18), x_dot_r = x_dot_d + lambda e_x, x_ddot_r = x_ddot_d + lambda e_x_dot (eq. 30) with
    e_x = -J^+ R e_q; tau_ff = Y_q(q_dot_r) theta_q (eq. 18), f_ff = Y_x(x_dot, x_ddot_r, x_dot_r)
    theta_x (eq. 30). Updates theta_dot = Gamma phi through Khalil's smooth projection
    (eq. 19, 31) with phi_q = +Y_q^T s_q, phi_x = +Y_x^T s_x: with e = desired - actual, this
    sign reduces the error (the printed minus fits the opposite error convention).
    Extra output port ``parameter_estimates`` (`layouts.theta_layout`, 2m + 10).

    With ``capstan`` (a `composite.CapstanEstimate`) theta carries the drawing-point friction
    mu as its last estimate, which this law's tracking term does not move (its regressor is 0):
    the composite law's prediction term adapts it.

    With ``elasticity`` (a `stretch.CableStretchBelief`; None: rigid cables, the paper's law) the
    law is stretch-aware (`stretch`, eq. S1-S8): its forward kinematics fits the chords the
    encoders and the measured tensions imply (eq. S5), and its motor references wind in the
    stretch the desired tensions cause (eq. S6-S8). Extra input ports ``measured_tensions``
    (the sensors, read as the platform-side tensions) and ``distributed_tensions`` (the tension
    distribution's output); extra output ports, the parts of `layouts.STRETCH_FIELDS` (and of
    `layouts.COMPLIANCE_FIELDS` with ``elasticity.compliance_estimate``). With
    ``elasticity.payload_schedule`` the law also reads the input ``known_payload`` (10, the
    payload's parameters carried at each sample, platform frame) and adds them to its feedforward
    and its reference side's model (eq. S9-S11). Its one path is the compiled update.
    """

    def __init__(self, model: CdprModel, nominal: NominalDynamics, adaptation: AdaptationGains, *,
                 period: float = CONTROL_PERIOD, initial_pose=None,
                 elasticity: CableStretchBelief | None = None, capstan=None):
        self.model = model
        self.nominal = nominal
        self.adaptation = adaptation
        self.period = float(period)
        self.elasticity = elasticity
        m = model.num_cables
        if elasticity is None:
            self.believed, self.stretch = np.zeros((m, layouts.STRETCH_CABLES.size)), STRETCH_OFF.copy()
        else:
            self.believed, self.stretch = elasticity.columns(m), elasticity.settings(self.period)
        self.theta = layouts.theta_layout(m, capstan=capstan is not None)
        bounds = [self.theta.stack(**layouts.theta_layout(m).split(v)) for v in adaptation.checked(m)]
        self.motor_inertia = nominal.believed_motor_inertia(m)
        pose0 = model.reference_pose if initial_pose is None else initial_pose
        theta_x0 = dynamics.to_base_frame(nominal.theta_body, kinematics.rotation(np.asarray(pose0)[3:6]))
        theta0 = layouts.theta_vector(self.theta, nominal.dry, nominal.viscous, theta_x0)
        if capstan is not None:
            mu = self.theta.rows["capstan_friction"]
            for v, e in zip(bounds + [theta0], (capstan.gamma, capstan.lower, capstan.upper, capstan.delta,
                                                capstan.initial)):
                v[mu] = e
        self._gamma, self._lower, self._upper, self._delta = bounds
        self._theta0 = theta0
        outside = (self._theta0 < self._lower) | (self._theta0 > self._upper)
        if np.any(outside):
            raise ValueError(f"adaptation bounds: initial estimates {self._theta0[outside].tolist()} "
                             f"(indices {np.flatnonzero(outside).tolist()}) lie outside [a, b]")
        # the compiled update's constants: [gamma, lower, upper, delta] per estimate, the settings
        self.bounds = np.ascontiguousarray(np.vstack((self._gamma, self._lower, self._upper, self._delta)),
                                           dtype=np.float64)
        self.settings = layouts.ADAPTIVE_SETTINGS.stack(
            lambda0=adaptation.lambda0, friction_mu=nominal.mu, gravity=nominal.gravity,
            unit_consistent=1.0 if adaptation.s_x_form == "unit_consistent" else 0.0, period=self.period)

    def initial_state(self) -> dict:
        state = {"parameter_estimates": self._theta0}
        if self.elasticity is not None:
            state.update({name: np.zeros(size) for name, size in layouts.stretch_parts(
                self.model.num_cables, self.elasticity.compliance_estimate is not None)})
        return state

    def extra_inputs(self) -> dict:
        m = self.model.num_cables
        if self.elasticity is None:
            return {}
        known = {"known_payload": 10} if self.elasticity.payload_schedule else {}
        return {"measured_tensions": m, "distributed_tensions": m, **known}

    def input_fields(self, rigid: tuple) -> tuple:
        """The stacked input's parts the compiled update reads: ``rigid`` without ``elasticity``,
        else `layouts.STRETCH_INPUT_FIELDS`, with the known payload `layouts.PAYLOAD_INPUT_FIELDS`."""
        if self.elasticity is None:
            return rigid
        return layouts.PAYLOAD_INPUT_FIELDS if self.elasticity.payload_schedule else layouts.STRETCH_INPUT_FIELDS

    def model_theta(self) -> np.ndarray:
        """The platform parameters of the reference side's model tensions (eq. S8 of `stretch`):
        the initial estimates theta_x(0), not the adapted ones, whose changes the references
        would feed back into the adaptation (docs/studies/true_pose.md)."""
        return np.ascontiguousarray(self._theta0[layouts.body_rows(self.theta)])

    def stretch_rows(self, state: layouts.Layout) -> np.ndarray:
        """The offsets of `layouts.STRETCH_FIELDS` and `layouts.COMPLIANCE_FIELDS` in the
        controller's state ``state`` (zeros for the parts it does not have, without ``elasticity``
        or its compliance estimate: the kernels do not read them)."""
        return layouts.stretch_offsets(state)

    def belief(self, state: layouts.Layout) -> tuple:
        """The believed plant as the compiled updates take it: the stretch model (believed
        constants, settings, the offsets of its parts in the controller's state ``state``,
        `model_theta`) and the believed winch inertias."""
        return self.believed, self.stretch, self.stretch_rows(state), self.model_theta(), self.motor_inertia

    def feedforward(self, sample, state):
        """eq. 14-30 (`_kernels.adaptive_law_into`: lambda, s_q, q_dot_r, e_x = -J^+ R e_q, x_dot_r,
        x_ddot_r, s_x, Y_q, Y_x, tau_ff = Y_q theta_q, f_ff = Y_x theta_x, phi = [Y_q^T s_q;
        Y_x^T s_x]; with a believed winch inertia tau_ff += I_m q_ddot_d, `feedforward` (F2)), then
        the projected step of eq. 19, 31 (`projection.projected_step`).
        Refused with ``elasticity``: the stretch-aware sample is the compiled update's."""
        theta = state["parameter_estimates"]
        _, f_ff, tau_ff, phi = self.direction(sample, theta)
        add_winch_inertia(self.model, self.motor_inertia, sample, tau_ff)
        theta[:] = projection.projected_step(
            theta, phi, self._gamma, self._lower, self._upper, self._delta, self.period)
        return f_ff, tau_ff

    def direction(self, sample, theta) -> tuple:
        """(-J^+ R, f_ff, tau_ff, phi) of eq. 14-30 at the estimates ``theta``
        (`_kernels.adaptive_law_into`; phi of the capstan's estimate 0)."""
        if self.elasticity is not None:
            raise ValueError("elasticity: the stretch-aware law has no generic update (compiled=False); "
                             "its forward kinematics and references are the compiled update's")
        m = self.model.num_cables
        f64 = _kernels.as_f64
        to_x = sample.jacobian_pinv_r(self.model.winch_ratios)                      # -J^+ R
        f_ff, tau_ff, phi = np.empty(6), np.empty(m), np.zeros(theta.shape[0])
        _kernels.adaptive_law_into(
            to_x, f64(self.model.winch_ratios), f64(sample.e_q), f64(sample.edot_q), f64(sample.qdot),
            (f64(sample.qdot_d), f64(sample.twist_d), f64(sample.accel_d)), f64(theta), self.settings,
            f_ff, tau_ff, phi)
        return to_x, f_ff, tau_ff, phi

    def compiled_update(self, constants):
        """`feedforward`, the projected step and the PD wrench in one compiled call
        (`_kernels.adaptive_update_into`); the generic update when it reports bad values (it
        raises the validated error)."""
        cables, fk, bounds, settings, generic = (constants.cables, constants.fk, self.bounds,
                                                 self.settings, constants.generic)
        belief = self.belief(constants.state)
        inputs = constants.inputs.offsets(self.input_fields(layouts.MEASURED_FIELDS))
        rows = constants.state.offsets(layouts.ADAPTIVE_FIELDS)

        def update(measured, state):
            if _kernels.adaptive_update_into(cables, fk, inputs, rows, bounds, settings, belief, measured,
                                             state) != 0:
                if self.elasticity is not None:
                    refuse_sample(measured[constants.inputs.rows["measured_tensions"]], "stretch-aware update")
                generic(measured, state)
        return update


def refuse_sample(tensions, what: str) -> None:
    """The error of a sample the compiled update ``what`` could not take and that has no
    generic path (the composite and stretch-aware laws): the tensions read, or the estimates
    and J^T J."""
    if not np.all(np.isfinite(tensions)):
        raise ValueError(f"measured_tensions: {np.asarray(tensions).tolist()} read; finite tensions "
                         "[N] required (a failed sensor?)")
    raise ValueError(f"{what}: non-finite estimates or adaptation direction, or J^T J singular at "
                     "the pose estimate")


class DualSpaceAdaptive(CdprController):
    """The dual-space adaptive controller (`DualSpaceAdaptiveLaw`). Extra output port
    ``parameter_estimates`` (`layouts.theta_layout`); ``damping``: the active damping of `CdprController`."""

    def __init__(self, model: CdprModel, nominal: NominalDynamics, *, adaptation: AdaptationGains,
                 gains: PdGains, period: float = CONTROL_PERIOD, initial_pose=None,
                 name: str = "controller", elasticity: CableStretchBelief | None = None, damping=None):
        super().__init__(model, DualSpaceAdaptiveLaw(model, nominal, adaptation, period=period,
                                                     initial_pose=initial_pose, elasticity=elasticity),
                         gains=gains, period=period, initial_pose=initial_pose, name=name, damping=damping)
