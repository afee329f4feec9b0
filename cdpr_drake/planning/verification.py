"""The planned trajectory re-evaluated in time, independently of the path rows.

Each move's samples come from the trajectory itself (`trajectory.Trajectory.evaluate`: pose,
twist, acceleration of the minimum-jerk quintic at the planned times), not from (P1)-(P3):
the wrench f = M x_ddot + C x_dot - f_g of eq. 6 (`dynamics.inverse_dynamics`), W(x)
(`kinematics.wrench_matrix`), the tension distribution of eq. 9 by the polygon method
(`tension.distribute_many`), the motor speeds q_dot = -J x_dot / r (eq. 3), the accelerations
q_ddot = -(J x_ddot + J_dot x_dot) / r (eq. 5) and the torques of eq. 10 with the nominal
friction, tau = r t + I_m q_ddot + F_v q_dot + F_s tanh(mu q_dot).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import dynamics, kinematics, tension
from ..trajectory import Trajectory


@dataclasses.dataclass(frozen=True)
class Verification:
    """What the samples of the planned moves give (all [N], [N m], [rad/s]).

    Attributes:
        samples: samples checked.
        infeasible: samples where the polygon finds no tensions in the planned box
            [t_min + margin, t_max - margin].
        infeasible_robot_box: the same in the robot's box [t_min, t_max] (what the controllers'
            tension distribution uses).
        smallest_margin: the least distance of the planned-box tensions to [t_min, t_max].
        smallest_margin_robot_box: the same for the robot-box tensions.
        worst: (segment index, time) of ``smallest_margin``.
        peak_torque, peak_speed: max |tau| and max |q_dot| over the samples.
        torque_over, speed_over: samples above the motors' limits.
        times, move, tensions: each sample's time, segment index and planned-box tensions.
    """

    samples: int
    infeasible: int
    infeasible_robot_box: int
    smallest_margin: float
    smallest_margin_robot_box: float
    worst: tuple
    peak_torque: float
    peak_speed: float
    torque_over: int
    speed_over: int
    times: np.ndarray = dataclasses.field(repr=False)
    move: np.ndarray = dataclasses.field(repr=False)
    tensions: np.ndarray = dataclasses.field(repr=False)

    def numbers(self) -> dict:
        """The scalar fields (for plan.json)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if not isinstance(getattr(self, f.name), np.ndarray)}


def verify(model, trajectory: Trajectory, moves, *, margin: float, viscous, dry, mu: float,
           samples_per_move: int) -> Verification:
    """Re-evaluates ``moves`` [(segment index, t_start, t_end, theta_body)] of ``trajectory``
    on ``samples_per_move`` + 1 equally spaced times each (module docstring)."""
    m = model.num_cables
    r = model.winch_ratios
    lo, hi = model.tension_min, model.tension_max
    rows = []
    for index, t0, t1, theta_body in moves:
        for t in np.linspace(t0, t1, samples_per_move + 1):
            pose, twist, accel = trajectory.evaluate(t)
            geometry = kinematics.cable_geometry(model, pose)
            theta = dynamics.to_base_frame(theta_body, geometry.Q)
            wrench = dynamics.inverse_dynamics(theta, twist, accel, gravity=model.gravity)
            qdot = -(geometry.jacobian @ twist) / r
            qddot = -(geometry.jacobian @ accel + kinematics.jacobian_dot_twist(geometry, twist)) / r
            rows.append((index, t, -geometry.jacobian.T, wrench, qdot, qddot))
    W = np.array([row[2] for row in rows])
    F = np.array([row[3] for row in rows])
    qdot = np.array([row[4] for row in rows])
    qddot = np.array([row[5] for row in rows])
    planned = tension.distribute_many(W, F, lo + margin, hi - margin)
    robot = tension.distribute_many(W, F, lo, hi)
    gap = np.minimum(planned.tensions - lo, hi - planned.tensions).min(axis=1)
    gap_robot = np.minimum(robot.tensions - lo, hi - robot.tensions).min(axis=1)
    tau = (planned.tensions * r + model.motor_inertia * qddot
           + dynamics.friction_torque(qdot, np.broadcast_to(viscous, (len(rows), m)),
                                      np.broadcast_to(dry, (len(rows), m)), mu))
    worst = int(np.argmin(np.where(planned.feasible, gap, -np.inf)))
    return Verification(
        samples=len(rows), infeasible=int((~planned.feasible).sum()),
        infeasible_robot_box=int((~robot.feasible).sum()),
        smallest_margin=float(gap[planned.feasible].min()) if planned.feasible.any() else float("nan"),
        smallest_margin_robot_box=float(gap_robot[robot.feasible].min()) if robot.feasible.any()
        else float("nan"),
        worst=(rows[worst][0], float(rows[worst][1])),
        peak_torque=float(np.abs(tau).max()), peak_speed=float(np.abs(qdot).max()),
        torque_over=int((np.abs(tau) > model.motor_torque_limit).any(axis=1).sum()),
        speed_over=int((np.abs(qdot) > model.motor_speed_limit).any(axis=1).sum()),
        times=np.array([row[1] for row in rows]), move=np.array([row[0] for row in rows]),
        tensions=planned.tensions)
