"""The controller port contract and the joint-space measurement processing they all share.

Every controller of this package is a `CdprController`: a LeafSystem whose state is discrete,
updated every ``period`` seconds (0.5 ms, the paper's 2 kHz), and whose outputs are that
state (one zero-order hold, like the real control loop; no algebraic loop).

Input ports (what the real robot measures and plans):
    ``motor_angles`` (m), ``motor_speeds`` (m)       encoder readings q, q_dot
    ``desired`` (18 + 2m)                            [x_d, x_dot_d, x_ddot_d, q_d, q_dot_d], the
                                                     `systems.trajectory_source` vector (its
                                                     `desired_slices` give the rows)
Output ports:
    ``wrench_command`` (6)      f = f_PD + f_ff, handed to the tension distribution (eq. 12)
    ``joint_feedforward`` (m)   tau_ff; motor torque tau_m = tau_ff + R t_TD (eq. 11)
    ``pose_estimate`` (6)       forward kinematics of the encoders, where W is evaluated
    ``fk_failures`` (1)         samples whose forward kinematics did not converge
A user's own controller with these ports can replace any of them in `diagram.make_diagram`.

Speed: a subclass implements `feedforward` on a `Sample` (the generic path, any controller).
The three shipped controllers also have a fused update, used unless a subclass overrides their
`feedforward`: ONE compiled call per sample (`_kernels.joint_pd_update_into` and the like:
FK, geometry, J^+, the feedforward or adaptive law, the PD wrench) writing straight into the
discrete state, which Drake hands to the update holding the current values. It computes what
the generic path computes, with the same kernels: bitwise-equal outputs over random updates of
all three controllers (both s_x forms) when this was written.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import LeafSystem

from .. import _kernels, dynamics, kinematics
from ..model import CdprModel, per_cable
from .trajectory_source import desired_slices

CONTROL_PERIOD = 5e-4  # s, the paper's 2 kHz
#: Forward-kinematics settings of the controllers: those of `kinematics.forward_kinematics`.
_FK = kinematics.forward_kinematics.__kwdefaults__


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
        out = np.empty((6, J.shape[0]))
        if not _kernels.pinv_r_into(J, _kernels.as_f64(np.broadcast_to(r, J.shape[0:1])), out):
            raise np.linalg.LinAlgError("Singular matrix: J^T J at the pose estimate")
        return out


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
        self.kp = per_cable("gains.kp", gains.kp, m)
        self.kd = per_cable("gains.kd", gains.kd, m)
        self._inv_r = 1.0 / model.winch_ratios
        pose0 = np.array(model.reference_pose if initial_pose is None else initial_pose, dtype=float)
        # constants of the compiled updates: [b (3), a (3), l0, r, 1/r, K_p, K_d] per cable
        self._cables = np.ascontiguousarray(np.column_stack((
            model.attachment_points, model.exit_points, model.reference_lengths, model.winch_ratios,
            self._inv_r, self.kp, self.kd)), dtype=np.float64)
        self._fk = np.array([_FK["step_tolerance"], _FK["residual_tolerance"], _FK["max_iterations"]],
                            dtype=np.float64)

        self._inputs = [self.DeclareVectorInputPort(n, k) for n, k in (
            ("motor_angles", m), ("motor_speeds", m), ("desired", 18 + 2 * m))]
        self._desired_rows = desired_slices(m)
        # Before the first sample the robot is taken to be holding its (CAD) platform at rest.
        theta0 = dynamics.to_base_frame(dynamics.body_parameters(
            model.platform_mass, model.platform_com, model.platform_inertia), kinematics.rotation(pose0[3:6]))
        self._wrench = self.DeclareDiscreteState(-dynamics.gravity_wrench(theta0, model.gravity))
        self._tau_ff = self.DeclareDiscreteState(m)
        self._pose = self.DeclareDiscreteState(pose0)
        self._pose_before = self.DeclareDiscreteState(pose0)  # the sample before: FK warm start
        self._fk_failures = self.DeclareDiscreteState(1)
        self.declare_extra_state()
        fused = self._fused_update()
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update if fused is None else fused)
        self.DeclareStateOutputPort("wrench_command", self._wrench)
        self.DeclareStateOutputPort("joint_feedforward", self._tau_ff)
        self.DeclareStateOutputPort("pose_estimate", self._pose)
        self.DeclareStateOutputPort("fk_failures", self._fk_failures)

    def declare_extra_state(self):
        """Hook for subclasses' discrete state (called before the update event is declared)."""

    def feedforward(self, context, sample: Sample, discrete_state):
        """(f_ff, tau_ff) for this sample; may write the subclass's own discrete state."""
        raise NotImplementedError

    def _fused_update(self):
        """The compiled update of a shipped controller (module docstring), or None: the generic
        `_update` (measure, feedforward, pd_wrench)."""
        return None

    def measure(self, context) -> tuple[Sample, bool]:
        """Reads the ports and reconstructs the pose from the encoders (FK, eq. 1-2), warm-started
        from the extrapolation of the last two estimates.

        Returns the sample and whether forward kinematics converged (failures are counted).
        """
        q, qdot, desired = (p.Eval(context) for p in self._inputs)
        pose_d, twist_d, accel_d, q_d, qdot_d = (desired[rows] for rows in self._desired_rows.values())
        # warm start: linear extrapolation of the last two samples (error ~ a dt^2 ~ 1e-7 m); on
        # failure hold the last good estimate (and warm start); the caller counts it
        pose = context.get_discrete_state(self._pose).get_value().copy()
        before = context.get_discrete_state(self._pose_before).get_value().copy()
        m = self.model.num_cables
        Q, qb, lengths, unit, jac = (np.empty((3, 3)), np.empty((m, 3)), np.empty(m),
                                     np.empty((m, 3)), np.empty((m, 6)))
        c = self._cables
        converged = _kernels.measure_into(
            np.ascontiguousarray(c[:, 0:3]), np.ascontiguousarray(c[:, 3:6]), c[:, 6].copy(),
            c[:, 7].copy(), _kernels.as_f64(q), self._fk[0], self._fk[1], int(self._fk[2]), pose,
            before, Q, qb, lengths, unit, jac)
        geometry = kinematics.CableGeometry(Q, qb, lengths, unit, jac)
        sample = Sample(q, qdot, pose_d, twist_d, accel_d, q_d, qdot_d, pose, geometry,
                        -geometry.jacobian.T, q_d - q, qdot_d - qdot)
        return sample, bool(converged)

    def pd_wrench(self, sample: Sample) -> np.ndarray:
        """f_PD = W R^-1 (K_p e_q + K_d e_q_dot), eq. 12."""
        out = np.empty(6)
        f64 = _kernels.as_f64
        _kernels.pd_wrench_into(f64(sample.geometry.jacobian), self._cables[:, 8].copy(),
                                self._cables[:, 9].copy(), self._cables[:, 10].copy(),
                                f64(sample.e_q), f64(sample.edot_q), out)
        return out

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

    def _fused_update(self):
        return self._update_fused if type(self).feedforward is JointPD.feedforward else None

    def _update_fused(self, context, discrete_state):
        p = self._inputs
        get = discrete_state.get_mutable_value
        _kernels.joint_pd_update_into(
            self._cables, self._fk, p[0].Eval(context), p[1].Eval(context), p[2].Eval(context),
            get(self._wrench), get(self._tau_ff), get(self._pose), get(self._pose_before),
            get(self._fk_failures))
