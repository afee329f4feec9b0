"""DualSpaceFeedforward: the dual-space feedforward controller of Fig. 3 (eq. 11-13)."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _kernels, dynamics, layouts
from ..model import GRAVITY, CdprModel, per_cable
from .controller import CONTROL_PERIOD, CdprController, ControlLaw, PdGains


@dataclasses.dataclass(frozen=True)
class NominalDynamics:
    """What the controller believes: platform parameters (platform frame) and winch friction.

    Attributes: theta_body (10,) = `dynamics.body_parameters` of the nominal platform;
    viscous, dry (m,) nominal F_v, F_s; mu of tanh(mu q_dot); gravity g.
    """

    theta_body: np.ndarray
    viscous: np.ndarray
    dry: np.ndarray
    mu: float = dynamics.FRICTION_MU
    gravity: float = GRAVITY

    @classmethod
    def of(cls, model: CdprModel, *, viscous, dry, mu: float = dynamics.FRICTION_MU, mass: float | None = None,
           com=None, inertia=None) -> "NominalDynamics":
        """The model's CAD platform (or the given mass/COM/inertia) with the given friction."""
        m = model.num_cables
        theta = dynamics.body_parameters(
            model.platform_mass if mass is None else mass,
            model.platform_com if com is None else com,
            model.platform_inertia if inertia is None else inertia)
        return cls(theta, per_cable("nominal.viscous", viscous, m), per_cable("nominal.dry", dry, m),
                   float(mu), model.gravity)


class DualSpaceFeedforwardLaw(ControlLaw):
    """Fig. 3: f_ff = M(x) x_ddot_d + C(x, x_dot) x_dot_d - f_g(x) from the nominal model
    (eq. 12), tau_ff = F_v q_dot_d + F_s tanh(mu q_dot_d) from nominal friction (eq. 11), and
    the joint PD of eq. 12. x and x_dot come from the encoders: forward kinematics and
    x_dot = -J^+ R q_dot (eq. 3)."""

    def __init__(self, model: CdprModel, nominal: NominalDynamics):
        self.model = model
        self.nominal = nominal

    def feedforward(self, sample, state):
        n = self.nominal
        theta = dynamics.to_base_frame(n.theta_body, sample.geometry.Q)
        twist = sample.jacobian_pinv_r(self.model.winch_ratios) @ sample.qdot
        f_ff = dynamics.inverse_dynamics(theta, twist, sample.accel_d, sample.twist_d, n.gravity)
        tau_ff = dynamics.friction_torque(sample.qdot_d, n.viscous, n.dry, n.mu)
        return f_ff, tau_ff

    def compiled_update(self, constants):
        """`feedforward` and the PD wrench in one compiled call (`_kernels.feedforward_update_into`)."""
        f64 = _kernels.as_f64
        n = self.nominal
        cables, fk = constants.cables, constants.fk
        inputs = constants.inputs.offsets(layouts.MEASURED_FIELDS)
        rows = constants.state.offsets(layouts.CONTROLLER_FIELDS)
        theta_body, viscous, dry, mu, gravity = (f64(n.theta_body), f64(n.viscous), f64(n.dry),
                                                 float(n.mu), float(n.gravity))

        def update(measured, state):
            if not _kernels.feedforward_update_into(cables, fk, inputs, rows, theta_body, viscous, dry,
                                                    mu, gravity, measured, state):
                raise np.linalg.LinAlgError("Singular matrix: J^T J at the pose estimate")
        return update


class DualSpaceFeedforward(CdprController):
    """The dual-space feedforward controller (`DualSpaceFeedforwardLaw`); ``damping``: the
    active damping of `CdprController`."""

    def __init__(self, model: CdprModel, nominal: NominalDynamics, *, gains: PdGains,
                 period: float = CONTROL_PERIOD, initial_pose=None, name: str = "controller",
                 damping=None):
        super().__init__(model, DualSpaceFeedforwardLaw(model, nominal), gains=gains, period=period,
                         initial_pose=initial_pose, name=name, damping=damping)
