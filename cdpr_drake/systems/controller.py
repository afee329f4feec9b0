"""The controller port contract and the joint-space measurement processing they all share.

Every controller of this package is a `CdprController`: a LeafSystem whose state is discrete,
updated every ``period`` seconds (0.5 ms, the paper's 2 kHz), and whose outputs are that
state (one zero-order hold, like the real control loop; no algebraic loop).

Input ports (what the real robot measures and plans):
    ``motor_angles`` (m), ``motor_speeds`` (m)       encoder readings q, q_dot
    ``pose_desired``, ``twist_desired``, ``accel_desired`` (6)   x_d, x_dot_d, x_ddot_d
    ``q_desired``, ``qdot_desired`` (m)              joint references q_d, q_dot_d
Output ports:
    ``wrench_command`` (6)      f = f_PD + f_ff, handed to the tension distribution (eq. 12)
    ``joint_feedforward`` (m)   tau_ff; motor torque tau_m = tau_ff + R t_TD (eq. 11)
    ``pose_estimate`` (6)       forward kinematics of the encoders, where W is evaluated
    ``fk_failures`` (1)         samples whose forward kinematics did not converge
A user's own controller with these ports can replace any of them in `diagram.make_diagram`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem

from .. import dynamics, kinematics
from ..model import CdprModel

CONTROL_PERIOD = 5e-4  # s, the paper's 2 kHz


@dataclasses.dataclass(frozen=True)
class PdGains:
    """Joint-space PD gains of f_PD = W R^-1 (K_p e_q + K_d e_q_dot) (eq. 12), per motor."""

    kp: float | tuple = 30.0  # N m / rad (Section V-C)
    kd: float | tuple = 1.0   # N m s / rad (Section V-C)


@dataclasses.dataclass(frozen=True)
class Sample:
    """One control sample: measurements, references and the estimated platform state."""

    q: np.ndarray
    qdot: np.ndarray
    pose_d: np.ndarray
    twist_d: np.ndarray
    accel_d: np.ndarray
    q_d: np.ndarray
    qdot_d: np.ndarray
    pose: np.ndarray            # forward kinematics of q
    geometry: kinematics.CableGeometry
    wrench_matrix: np.ndarray   # W = -J^T at `pose`
    e_q: np.ndarray             # q_d - q
    edot_q: np.ndarray          # q_dot_d - q_dot

    def jacobian_pinv_r(self, r) -> np.ndarray:
        """-J^+ R (6 x m): maps joint errors to operational errors, e_x = -J^+ R e_q (Section V-B
        with the winding sign of eq. 1); J^+ = (J^T J)^-1 J^T for a full-rank m x 6 J."""
        J = self.geometry.jacobian
        return -np.linalg.solve(J.T @ J, J.T * r)


def _per_motor(name: str, value, m: int) -> np.ndarray:
    a = np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy() if np.ndim(value) == 0 \
        else np.asarray(value, dtype=float)
    if a.shape != (m,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: {np.asarray(value).tolist()} given; {m} finite values >= 0 required")
    return a


class CdprController(LeafSystem):
    """Base of the joint-space controllers (Fig. 3 and 4): FK, errors, f_PD, held outputs.

    Subclasses implement `feedforward(context, sample, discrete_state)` returning
    (f_ff (6), tau_ff (m)) and may declare more discrete state in `declare_extra_state`.
    """

    def __init__(self, model: CdprModel, *, gains: PdGains = PdGains(), period: float = CONTROL_PERIOD,
                 initial_pose=None, name: str):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period: {period!r} given; a positive period in seconds required")
        self.set_name(name)
        self.model = model
        self.period = float(period)
        m = model.num_cables
        self.kp = _per_motor("gains.kp", gains.kp, m)
        self.kd = _per_motor("gains.kd", gains.kd, m)
        self._inv_r = 1.0 / model.winch_ratios
        pose0 = np.array(model.reference_pose if initial_pose is None else initial_pose, dtype=float)

        self._inputs = [self.DeclareVectorInputPort(n, k) for n, k in (
            ("motor_angles", m), ("motor_speeds", m), ("pose_desired", 6), ("twist_desired", 6),
            ("accel_desired", 6), ("q_desired", m), ("qdot_desired", m))]
        # Before the first sample the robot is taken to be holding its (CAD) platform at rest.
        theta0 = dynamics.to_base_frame(dynamics.body_parameters(
            model.platform_mass, model.platform_com, model.platform_inertia), kinematics.rotation(pose0[3:6]))
        self._wrench = self.DeclareDiscreteState(-dynamics.gravity_wrench(theta0, model.gravity))
        self._tau_ff = self.DeclareDiscreteState(m)
        self._pose = self.DeclareDiscreteState(pose0)
        self._pose_before = self.DeclareDiscreteState(pose0)  # the sample before: FK warm start
        self._fk_failures = self.DeclareDiscreteState(1)
        self.declare_extra_state()
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.DeclareStateOutputPort("wrench_command", self._wrench)
        self.DeclareStateOutputPort("joint_feedforward", self._tau_ff)
        self.DeclareStateOutputPort("pose_estimate", self._pose)
        self.DeclareStateOutputPort("fk_failures", self._fk_failures)

    def declare_extra_state(self):
        """Hook for subclasses' discrete state (called before the update event is declared)."""

    def feedforward(self, context, sample: Sample, discrete_state):
        """(f_ff, tau_ff) for this sample; may write the subclass's own discrete state."""
        raise NotImplementedError

    def measure(self, context) -> tuple[Sample, bool]:
        """Reads the ports and reconstructs the pose from the encoders (FK, eq. 1-2), warm-started
        from the extrapolation of the last two estimates.

        Returns the sample and whether forward kinematics converged (failures are counted).
        """
        q, qdot, pose_d, twist_d, accel_d, q_d, qdot_d = (p.Eval(context) for p in self._inputs)
        previous = context.get_discrete_state(self._pose).get_value()
        before = context.get_discrete_state(self._pose_before).get_value()
        # warm start: linear extrapolation of the last two samples (error ~ a dt^2 ~ 1e-7 m)
        fk = kinematics.forward_kinematics(
            self.model, kinematics.lengths_from_motor_angles(self.model, q), 2.0 * previous - before)
        # on failure hold the last good estimate (and warm start); the caller counts it
        pose = fk.pose if fk.converged else previous
        geometry = kinematics.cable_geometry(self.model, pose)
        sample = Sample(q, qdot, pose_d, twist_d, accel_d, q_d, qdot_d, pose, geometry,
                        -geometry.jacobian.T, q_d - q, qdot_d - qdot)
        return sample, fk.converged

    def pd_wrench(self, sample: Sample) -> np.ndarray:
        """f_PD = W R^-1 (K_p e_q + K_d e_q_dot), eq. 12."""
        return sample.wrench_matrix @ (self._inv_r * (self.kp * sample.e_q + self.kd * sample.edot_q))

    def _update(self, context, discrete_state):
        sample, converged = self.measure(context)
        f_ff, tau_ff = self.feedforward(context, sample, discrete_state)
        discrete_state.set_value(self._wrench, self.pd_wrench(sample) + f_ff)
        discrete_state.set_value(self._tau_ff, tau_ff)
        discrete_state.set_value(self._pose, sample.pose)
        discrete_state.set_value(self._pose_before, context.get_discrete_state(self._pose).get_value())
        if not converged:
            failures = context.get_discrete_state(self._fk_failures).get_value()
            discrete_state.set_value(self._fk_failures, failures + 1.0)


class JointPD(CdprController):
    """The "no feedforward" column of Table I: f_ff = 0, tau_ff = 0, joint PD only (Section V-C)."""

    def __init__(self, model: CdprModel, *, gains: PdGains = PdGains(), period: float = CONTROL_PERIOD,
                 initial_pose=None, name: str = "controller"):
        super().__init__(model, gains=gains, period=period, initial_pose=initial_pose, name=name)
        self._zero_tau = np.zeros(model.num_cables)

    def feedforward(self, context, sample, discrete_state):
        return np.zeros(6), self._zero_tau
