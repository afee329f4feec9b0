"""Your own controller in the CDPR diagram: build, simulate, read the metrics.

The controller below is written from the port contract alone (README, "The controller port
contract"; `cdpr_drake/systems/controller.py`), not from the package's controller classes: a
joint PD plus gravity compensation,

    f = W(x) R^-1 (K_p e_q + K_d e_q_dot) - f_g(x),      tau_ff = 0,

with x the pose reconstructed from the encoders by forward kinematics. Like the shipped
controllers it keeps everything in discrete state updated every 0.5 ms (its outputs are that
state: no algebraic loop), and it never reads the true pose.

    python examples/custom_controller.py                       # 5 s of the paper's scenario
    python examples/custom_controller.py --duration 1 --scenario scenarios/static_hold.yaml
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.systems.framework import LeafSystem

from cdpr_drake import dynamics, kinematics
from cdpr_drake.experiment.diagram import make_diagram
from cdpr_drake.layouts import desired_layout
from cdpr_drake.results.report import table_i
from cdpr_drake.config import default_scenario_path, load_scenario, validate_scenario
from cdpr_drake.experiment.simulation import simulate


class GravityCompensatedPD(LeafSystem):
    """f = W R^-1 (K_p e_q + K_d e_q_dot) - f_g(x) at the forward-kinematics pose x."""

    def __init__(self, model, *, kp=30.0, kd=1.0, period=5e-4, initial_pose=None):
        super().__init__()
        self.set_name("gravity_pd")  # make_diagram renames it "controller"; the diagram keeps this
        m = model.num_cables
        self.model, self.kp, self.kd = model, kp, kd
        self.theta_body = dynamics.body_parameters(model.platform_mass, model.platform_com,
                                                   model.platform_inertia)
        # inputs: what the real robot measures and plans (names and sizes are the contract);
        # "desired" stacks x_d, x_dot_d, x_ddot_d, q_d, q_dot_d (rows: desired_layout)
        self.inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("motor_angles", m), ("motor_speeds", m), ("desired", desired_layout(m).size))}
        self.rows = desired_layout(m).rows
        # state, updated every period; the outputs are this state
        pose0 = model.reference_pose if initial_pose is None else np.asarray(initial_pose, float)
        self.wrench = self.DeclareDiscreteState(6)
        self.tau_ff = self.DeclareDiscreteState(m)
        self.pose = self.DeclareDiscreteState(pose0)
        self.fk_failures = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.update)
        self.DeclareStateOutputPort("wrench_command", self.wrench)        # to the tension distribution
        self.DeclareStateOutputPort("joint_feedforward", self.tau_ff)     # tau_m = tau_ff + R t
        self.DeclareStateOutputPort("pose_estimate", self.pose)           # where W is evaluated
        self.DeclareStateOutputPort("fk_failures", self.fk_failures)

    def update(self, context, state):
        read = {name: port.Eval(context) for name, port in self.inputs.items()}
        previous = context.get_discrete_state(self.pose).get_value()
        lengths = kinematics.lengths_from_motor_angles(self.model, read["motor_angles"])
        fk = kinematics.forward_kinematics(self.model, lengths, previous)  # warm start: last pose
        pose = fk.pose if fk.converged else previous
        W = kinematics.wrench_matrix(self.model, pose)
        theta = dynamics.to_base_frame(self.theta_body, kinematics.rotation(pose[3:6]))
        desired = read["desired"]
        e_q = desired[self.rows["q_desired"]] - read["motor_angles"]
        edot_q = desired[self.rows["qdot_desired"]] - read["motor_speeds"]
        f_pd = W @ ((self.kp * e_q + self.kd * edot_q) / self.model.winch_ratios)
        state.set_value(self.wrench, f_pd - dynamics.gravity_wrench(theta, self.model.gravity))
        state.set_value(self.pose, pose)
        if not fk.converged:
            failures = context.get_discrete_state(self.fk_failures).get_value()
            state.set_value(self.fk_failures, failures + 1.0)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=str(default_scenario_path()), help="scenario YAML file")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
    args = parser.parse_args(argv)

    # 1. The scenario: a file, then overrides (here the duration), validated before anything runs.
    scenario = load_scenario(args.scenario, overrides=[f"{{duration: {args.duration}}}"])
    model = validate_scenario(scenario)          # the robot as a CdprModel
    pose0 = scenario.trajectory[0].pose

    # 2. The diagram with our controller in the controller's place (named "controller").
    handles = make_diagram(scenario, controller=GravityCompensatedPD(model, initial_pose=pose0))
    print(f"diagram {handles.diagram.get_name()!r}: "
          f"{', '.join(s.get_name() for s in handles.diagram.GetSystems() if not s.get_name().startswith('log_'))}")

    # 3. Simulate (simulate() builds its own diagram: a LeafSystem belongs to one diagram only),
    #    next to the shipped joint PD without gravity compensation, and read the metrics.
    runs = {"pd": simulate(scenario, controller="pd"),
            "gravity_pd": simulate(scenario, controller=GravityCompensatedPD(model, initial_pose=pose0))}
    metrics = {name: run.metrics for name, run in runs.items()}
    print(table_i(metrics, paper=False))
    for name, m in metrics.items():
        print(f"{name:<11} {m['status']}, {m['sim_time_s']:.2f} s simulated; TD failures {m['td_failures']}, "
              f"tensions [{m['min_tension_n']:.0f}, {m['max_tension_n']:.0f}] N")
    return metrics


if __name__ == "__main__":
    main()
