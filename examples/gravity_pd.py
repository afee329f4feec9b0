"""A controller of your own as a `ControlLaw`: the joint PD plus the platform's weight.

The tutorial "Your own controller" (docs/tutorials/custom_controller.md) runs this file. The
law computes, every 0.5 ms, the feedforward of eq. 12 reduced to gravity compensation,

    f_ff = -f_g(x) = m g [0, 0, 1, v, -u, 0]^T,   (u, v, w) = Q(x) c,   tau_ff = 0,

at the pose x the controller reconstructs from the encoders (f_g of Section II-B: the weight
m g of the CAD platform acting at its COM c, taken about P). `CdprController` does the rest:
forward kinematics, the joint errors, the PD wrench W R^-1 (K_p e_q + K_d e_q_dot) and the held
outputs of the controller port contract.

Two implementations of the same law:

- `GravityCompensation` writes `feedforward` in numpy: the generic path, one Python call per
  sample into the law.
- `CompiledGravityCompensation` adds `compiled_update`: the shipped joint PD's fused kernel
  (measurement, forward kinematics, PD wrench) then one numba kernel of its own adding -f_g,
  two compiled calls per sample and no `Sample` built.

    cdpr-drake simulate scenarios/static_hold.yaml --controller-module examples/gravity_pd.py:GravityPD --out results/gravity_pd
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cdpr_drake import _kernels, dynamics
from cdpr_drake.systems.controller import CdprController, ControlLaw, PdGains


class GravityCompensation(ControlLaw):
    """f_ff = -f_g(x): the platform's weight at the estimated pose; tau_ff = 0."""

    def __init__(self, model):
        self.model = model
        self.theta_body = dynamics.body_parameters(model.platform_mass, model.platform_com,
                                                   model.platform_inertia)

    def feedforward(self, sample, state):
        theta = dynamics.to_base_frame(self.theta_body, sample.geometry.Q)
        return -dynamics.gravity_wrench(theta, self.model.gravity), np.zeros(self.model.num_cables)


@numba.njit(cache=True)
def add_weight_into(weight, com, pose_row, wrench_row, state):
    """wrench += -f_g at the pose estimate, both rows of the controller's stacked ``state``:
    m g [0, 0, 1, v, -u, 0] with (u, v) the first two components of Q c, Q = Rx(phi) Ry(theta)
    Rz(psi) of the estimate's Euler angles (Section II-A)."""
    sf, cf = math.sin(state[pose_row + 3]), math.cos(state[pose_row + 3])
    st, ct = math.sin(state[pose_row + 4]), math.cos(state[pose_row + 4])
    sp, cp = math.sin(state[pose_row + 5]), math.cos(state[pose_row + 5])
    u = ct * cp * com[0] - ct * sp * com[1] + st * com[2]
    v = ((cf * sp + sf * st * cp) * com[0] + (cf * cp - sf * st * sp) * com[1]
         - sf * ct * com[2])
    state[wrench_row + 2] += weight
    state[wrench_row + 3] += weight * v
    state[wrench_row + 4] -= weight * u


class CompiledGravityCompensation(GravityCompensation):
    """`GravityCompensation` with a compiled update (the same numbers, fewer Python calls)."""

    def compiled_update(self, constants):
        from cdpr_drake import layouts
        cables, fk = constants.cables, constants.fk
        inputs = constants.inputs.offsets(layouts.MEASURED_FIELDS)
        rows = constants.state.offsets(layouts.CONTROLLER_FIELDS)
        pose_row = constants.state.rows["pose_estimate"].start
        wrench_row = constants.state.rows["wrench_command"].start
        weight = float(self.model.platform_mass * self.model.gravity)
        com = _kernels.as_f64(self.model.platform_com)

        def update(measured, state):
            # the joint PD's sample: FK of the encoders, f_PD, tau_ff = 0, the held pose
            _kernels.joint_pd_update_into(cables, fk, inputs, rows, measured, state)
            add_weight_into(weight, com, pose_row, wrench_row, state)
        return update


class GravityPD(CdprController):
    """The joint PD of Section V-C plus gravity compensation, for ``--controller-module``.

    ``--controller-module FILE.py:CLASS`` builds ``CLASS(model, period=..., initial_pose=...)``;
    the other arguments keep their defaults here (a subclass fixes other values, below).
    """

    law, label = GravityCompensation, "gravity_pd"

    def __init__(self, model, *, period, initial_pose, kp=30.0, kd=1.0):
        super().__init__(model, self.law(model), gains=PdGains(kp=kp, kd=kd), period=period,
                         initial_pose=initial_pose, name=self.label)


class CompiledGravityPD(GravityPD):
    """`GravityPD` on the compiled update."""

    law, label = CompiledGravityCompensation, "gravity_pd_compiled"


class StiffGravityPD(GravityPD):
    """`GravityPD` with K_p = 60 N m/rad: constructor arguments for ``--controller-module``."""

    def __init__(self, model, **timing):
        super().__init__(model, kp=60.0, **timing)
