"""Designing damping gains on the linearised elastic CoGiRo with Drake's LQR tools.

The robot of scenarios/cogiro_realistic.yaml, at rest where it picks the pallet (loaded) and
where it drops it (unloaded), linearised (`cdpr_drake.vibration`, eq. V1-V5) and exported as
Drake LinearSystems (`cdpr_drake.systems.elastic_linearisation`). Prints the slowest modes of

- the continuous loop held by the joint PD (the modes `vibration.closed_loop_modes` gives);
- the sampled loop as the diagram closes it (the PD through the encoder delay and the holds);
- that loop with the tension damping of the file's adaptive+damping entry (its K_d and
  `config.scenario.DampingConfig`'s gains);
- the loop of its adaptive+elastic+damping entry: the PD through the tension distribution, the
  stretch-aware references (eq. S6-S8 with the internal tensions' low-pass of eq. D8) and the
  damping's yield to the tension they leave unexplained (eq. D9);
- that loop with a state feedback designed by `DiscreteTimeLinearQuadraticRegulator` on the
  sampled LinearSystem (Q on the platform's velocity, R on the added torque): what full state
  knowledge would allow, the reference an output feedback (an observer on the tensions and
  encoders) would aim at;

    python examples/design_damping.py [--r-weight 1e-6] [--ea-scale 1.0]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
from pydrake.systems.controllers import DiscreteTimeLinearQuadraticRegulator

from cdpr_drake import dynamics, vibration
from cdpr_drake.config import build_model, default_scenario_path, load_scenario
from cdpr_drake.config.faults import sensors_enabled
from cdpr_drake.config.validation import damping_feedback
from cdpr_drake.experiment.blocks import scenario_trajectory
from cdpr_drake.payload import pallet
from cdpr_drake.systems.elastic_linearisation import continuous_system, sampled_system


def slowest(modes: vibration.Modes, count: int = 3, below: float = 15.0) -> str:
    """The ``count`` slowest modes as 'f Hz (zeta)', and the least damped one below ``below`` Hz."""
    low = np.flatnonzero(modes.frequencies < below)
    worst = low[np.argmin(modes.damping_ratios[low])]
    return (", ".join(f"{f:.2f} Hz ({z:.3f})" for f, z in zip(modes.frequencies[:count], modes.damping_ratios[:count]))
            + f"; least damped below {below:g} Hz: {modes.frequencies[worst]:.2f} Hz ({modes.damping_ratios[worst]:.3f})")


def platform(modes: vibration.Modes, above: float = 0.5) -> vibration.Modes:
    """The modes above ``above`` Hz: without the slow poles of the stretch reference's filters."""
    keep = modes.frequencies > above
    return vibration.Modes(modes.frequencies[keep], modes.damping_ratios[keep], modes.shapes[:, keep])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--r-weight", type=float, default=1e-6, help="R = r I on the torque [1 / (N m)^2]")
    parser.add_argument("--ea-scale", type=float, default=1.0,
                        help="the cables' true EA over the file's (the gains stay: robustness)")
    args = parser.parse_args()
    scenario = load_scenario(default_scenario_path().parent / "cogiro_realistic.yaml")
    cables = dataclasses.replace(scenario.plant.cables, axial_stiffness=[
        args.ea_scale * v for v in scenario.plant.cables.axial_stiffness])
    model = build_model(scenario)
    period, gains = scenario.control_period, scenario.controllers["adaptive"]
    damped_entry = scenario.controllers["adaptive+damping"]      # K_d raised with the damping
    delay = scenario.faults.sensor_delay_samples if sensors_enabled(scenario.faults) else 0
    trajectory = scenario_trajectory(scenario)
    p = scenario.payload
    body = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    cases = (("at the pick, loaded", trajectory.evaluate(p.pick_time)[0],
              body + pallet(mass=p.mass, com=p.com, size=p.box).body_parameters()),
             ("at the drop, unloaded", trajectory.evaluate(p.drop_time)[0], body))
    law = damping_feedback(damped_entry.damping)
    combined_entry = scenario.controllers["adaptive+elastic+damping"]
    combined_law = damping_feedback(combined_entry.damping)
    m = model.num_cables
    for where, pose, parameters in cases:
        held = vibration.at_rest(model, pose, parameters, cables, kp=gains.kp, kd=gains.kd)
        print(f"{where}, pose {np.round(pose[0:3], 2).tolist()} m")
        print(f"  continuous, joint PD:     {slowest(vibration.modes(continuous_system(held).A()))}")
        open_loop = vibration.at_rest(model, pose, parameters, cables, kp=0.0, kd=0.0)
        loop = dict(period=period, kp=gains.kp, kd=gains.kd, winch_ratios=model.winch_ratios, encoder_delay=delay)
        sampled = sampled_system(open_loop, **loop)
        print(f"  sampled, joint PD:        {slowest(vibration.sampled_modes(sampled.A(), period))}")
        damped = sampled_system(open_loop, **dict(loop, kd=damped_entry.kd), feedback=law)
        print(f"  + tension damping, K_d {damped_entry.kd:g}: {slowest(vibration.sampled_modes(damped.A(), period))}")
        combined = sampled_system(open_loop, **dict(loop, kd=combined_entry.kd), feedback=combined_law,
                                  **vibration.stretch_loop_at_rest(model, pose, parameters, combined_entry.elasticity, True))
        print(f"  stretch-aware + damping on the unexplained tension, K_d {combined_entry.kd:g}: "
              f"{slowest(platform(vibration.sampled_modes(combined.A(), period)))}")
        # LQR on the sampled loop: penalise the platform's velocity (rows of x's z_dot part)
        n = 6 + m
        weight = np.zeros(sampled.num_states())
        weight[n:n + 6] = 1.0
        K, _ = DiscreteTimeLinearQuadraticRegulator(sampled.A(), sampled.B(), np.diag(weight),
                                                    args.r_weight * np.eye(m))
        lqr = vibration.sampled_modes(sampled.A() - sampled.B() @ K, period)
        print(f"  + LQR state feedback:     {slowest(lqr)}  (R = {args.r_weight:g} I)")


if __name__ == "__main__":
    main()
