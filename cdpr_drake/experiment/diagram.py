"""make_diagram: the whole CDPR experiment as one named Drake Diagram (docs/architecture.md).

    TrajectorySource --desired--> controller (discrete, 0.5 ms) --wrench_command--> TensionDistribution
    PayloadSchedule --payload--> CdprPlant <-- MotorTorque tau_ff + R t <------------------'
    CdprPlant --q, q_dot--> controller, WinchFriction --friction--> CdprPlant
    one logger (`SignalLog`): true pose/twist, references, encoders, tensions, torques, estimates
    faults (config.faults.FaultConfig, only when enabled): Encoders between the plant and the
    controller, a Saturation before the plant's motor_torque, a WrenchPulse on external_wrench
    tension damping (a controller entry's ``damping``, only when set): closed inside the
    controller (`systems.tension_damping`) from the plant's measured_tensions, its torque
    ``damping_torque`` to MotorTorque

Every system and port is named; the controller is chosen by name from the scenario or replaced
by any System (LeafSystem or Diagram) with the controller port contract (see `systems.controller`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import Saturation, VectorLogSink

from .. import kinematics, layouts
from ..config import Scenario, ScenarioError, build_model
from ..config.faults import pulse_enabled, sensors_enabled
from ..model import CdprModel
from ..systems.disturbance import WrenchPulse
from ..systems.friction import WinchFriction
from ..systems.motor_torque import MotorTorque
from ..systems.payload_schedule import PayloadSchedule
from ..systems.plant import CdprPlant
from ..systems.sensors import Encoders
from ..systems.tension_distribution import TensionDistribution
from ..systems.trajectory_source import TrajectorySource
from .blocks import (friction_coefficients, make_controller, plant_parameters, scenario_payload,
                     scenario_trajectory, tension_damping)
from .signal_log import SignalLog

#: Logged signals: name -> (system name, output port name[, part of the port]); a part is a
#: name of `layouts.DESIRED_FIELDS` (rows of the ``desired`` port).
LOGGED_SIGNALS = {
    "pose": ("cdpr_plant", "pose"),
    "twist": ("cdpr_plant", "twist"),
    "q": ("cdpr_plant", "motor_angles"),
    "qdot": ("cdpr_plant", "motor_speeds"),
    "tensions": ("cdpr_plant", "tensions"),
    "drum_tensions": ("cdpr_plant", "drum_tensions"),
    "measured_tensions": ("cdpr_plant", "measured_tensions"),
    "slack_cables": ("cdpr_plant", "slack_cables"),
    "pose_desired": ("trajectory", "desired", "pose_desired"),
    "twist_desired": ("trajectory", "desired", "twist_desired"),
    "q_desired": ("trajectory", "desired", "q_desired"),
    "qdot_desired": ("trajectory", "desired", "qdot_desired"),
    "payload": ("payload_schedule", "payload"),
    "wrench_command": ("controller", "wrench_command"),
    "pose_estimate": ("controller", "pose_estimate"),
    "fk_failures": ("controller", "fk_failures"),
    "td_tensions": ("tension_distribution", "tensions"),
    "td_feasible": ("tension_distribution", "feasible"),
    "td_failures": ("tension_distribution", "failures"),
    "motor_torque": ("motor_torque", "motor_torque"),
}
#: Logged only when the fault block exists (`config.faults.FaultConfig`): what the controller read,
#: the torque the motors applied after saturation, the external wrench.
FAULT_SIGNALS = {
    "q_measured": ("encoders", "motor_angles"),
    "qdot_measured": ("encoders", "motor_speeds"),
    "motor_torque_applied": ("torque_saturation", "y0"),
    "external_wrench": ("external_wrench", "wrench"),
}


@dataclasses.dataclass
class DiagramHandles:
    """The built diagram, its robot model and its logger.

    ``logger`` is the ONE VectorLogSink of the `SignalLog` block ``log`` (None when built
    without logs); ``signals`` maps each signal name to its rows in that stacked log; `logs`
    splits it.
    """

    diagram: Diagram
    model: CdprModel
    controller_name: str
    logger: VectorLogSink | None
    signals: dict

    def logs(self, root_context) -> dict:
        """signal name -> (times (N,), values (N, k)) logged so far in ``root_context``."""
        if self.logger is None:
            return {}
        log = self.logger.FindLog(root_context)
        times = np.array(log.sample_times())
        data = log.data()
        return {name: (times, np.array(data[rows].T)) for name, rows in self.signals.items()}


def make_diagram(scenario: Scenario, *, controller: str | System | None = None,
                 log: bool = True) -> DiagramHandles:
    """Builds the experiment of ``scenario`` (validated when it was loaded, `config.load_scenario`)
    with the controller named ``controller`` (default ``scenario.controller``), or with a
    user's System that has the controller ports (`systems.controller`), and one logger of
    `LOGGED_SIGNALS` when ``log``. Each block gets its own parameters from its section of the
    scenario (`experiment.blocks`); no system sees the scenario."""
    model = build_model(scenario)
    trajectory = scenario_trajectory(scenario)
    initial_pose = trajectory.evaluate(0.0)[0]
    builder = DiagramBuilder()
    blocks, name = _add_blocks(builder, scenario, model, trajectory, initial_pose, controller)
    blocks.update(_connect(builder, scenario, model, blocks, initial_pose))
    logger, rows = _add_log(builder, scenario, model, blocks) if log else (None, {})
    diagram = builder.Build()
    diagram.set_name(f"cdpr_{model.name}_{name}")
    return DiagramHandles(diagram, model, name, logger, rows)


def _add_blocks(builder, scenario: Scenario, model: CdprModel, trajectory, initial_pose, controller):
    """The paper's blocks, named, each with its parameters (`experiment.blocks`); returns
    ({name: system}, the controller's name)."""
    m = model.num_cables
    truth_model, plant_options = plant_parameters(scenario, model)   # the controllers keep `model`
    add = builder.AddNamedSystem
    blocks = {
        "cdpr_plant": add("cdpr_plant", CdprPlant(truth_model, initial_pose=initial_pose, **plant_options)),
        "winch_friction": add("winch_friction", WinchFriction(
            m, **friction_coefficients(scenario.plant.friction, m, "plant.friction"),
            drift_per_s=scenario.faults.friction_drift_per_s)),
        "payload_schedule": add("payload_schedule", PayloadSchedule(scenario_payload(scenario))),
        "trajectory": add("trajectory", TrajectorySource(model, trajectory))}
    if isinstance(controller, System):
        ctrl, name = controller, controller.get_name() or "custom"
        builder.AddSystem(ctrl)
        ctrl.set_name("controller")
    else:
        name = controller or scenario.controller
        if name not in scenario.controllers:
            raise ScenarioError(f"controller: {name!r}; one of {sorted(scenario.controllers)} allowed")
        config = scenario.controllers[name]
        damping = None
        if getattr(config, "damping", None) is not None:   # the filters start under the t = 0 readings
            plant = blocks["cdpr_plant"]
            damping = tension_damping(scenario, config, plant.GetOutputPort("measured_tensions").Eval(
                plant.CreateDefaultContext()))
        ctrl = add("controller", make_controller(config, model, period=scenario.control_period,
                                                 initial_pose=initial_pose, damping=damping))
    blocks["controller"] = ctrl
    blocks["tension_distribution"] = add("tension_distribution", TensionDistribution(
        model, method=scenario.tension_method, period=scenario.control_period))
    blocks["motor_torque"] = add("motor_torque", MotorTorque(
        model.winch_ratios, added=("damping_torque",) if ctrl.HasOutputPort("damping_torque") else ()))
    return blocks, name


def _connect(builder, scenario: Scenario, model: CdprModel, blocks: dict, initial_pose) -> dict:
    """Wires the blocks, with the fault blocks (config.faults.FaultConfig) in between when
    enabled: encoders between the plant and the controller, a torque saturation before the
    plant, an external wrench pulse. Returns the fault blocks added ({name: system})."""
    m = model.num_cables
    plant, friction, ctrl = blocks["cdpr_plant"], blocks["winch_friction"], blocks["controller"]
    td, torque = blocks["tension_distribution"], blocks["motor_torque"]
    connect = builder.Connect
    connect(plant.get_motor_speeds_output_port(), friction.get_motor_speeds_input_port())
    connect(friction.get_friction_output_port(), plant.get_friction_input_port())
    connect(blocks["payload_schedule"].get_payload_output_port(), plant.get_payload_input_port())
    faults, fault_blocks = scenario.faults, {}
    sensed = plant
    if sensors_enabled(faults):
        sensed = fault_blocks["encoders"] = builder.AddNamedSystem("encoders", Encoders(
            m, period=scenario.control_period, counts_per_turn=faults.encoder_counts_per_turn,
            angle_noise_std=faults.encoder_noise_std, speed_noise_std=faults.encoder_speed_noise_std,
            seed=faults.noise_seed, delay_samples=faults.sensor_delay_samples,
            initial_angles=kinematics.motor_angles(model, kinematics.cable_lengths(model, initial_pose))))
        connect(plant.get_motor_angles_output_port(), sensed.get_motor_angles_input_port())
        connect(plant.get_motor_speeds_output_port(), sensed.get_motor_speeds_input_port())
    # the controller is any System with the port contract (`systems.controller`): its ports by name
    connect(sensed.get_motor_angles_output_port(), ctrl.GetInputPort("motor_angles"))
    connect(sensed.get_motor_speeds_output_port(), ctrl.GetInputPort("motor_speeds"))
    connect(blocks["trajectory"].get_desired_output_port(), ctrl.GetInputPort("desired"))
    if ctrl.HasInputPort("measured_tensions"):  # the cable force sensors (plant.tension_sensors)
        connect(plant.get_measured_tensions_output_port(), ctrl.GetInputPort("measured_tensions"))
    if ctrl.HasInputPort("distributed_tensions"):  # a stretch-aware controller (`stretch`, eq. S8)
        connect(td.get_tensions_output_port(), ctrl.GetInputPort("distributed_tensions"))
    if ctrl.HasInputPort("known_payload"):  # told the payload schedule (`stretch`, eq. S9)
        connect(blocks["payload_schedule"].get_payload_output_port(), ctrl.GetInputPort("known_payload"))
    connect(ctrl.GetOutputPort("wrench_command"), td.get_wrench_input_port())
    connect(ctrl.GetOutputPort("pose_estimate"), td.get_pose_input_port())
    connect(td.get_tensions_output_port(), torque.get_tensions_input_port())
    connect(ctrl.GetOutputPort("joint_feedforward"), torque.get_joint_feedforward_input_port())
    if ctrl.HasOutputPort("damping_torque"):     # the controller's active damping (`tension_damping`)
        connect(ctrl.GetOutputPort("damping_torque"), torque.GetInputPort("damping_torque"))
    applied = torque.get_motor_torque_output_port()
    if faults.torque_limit is not None:
        limit = np.full(m, float(faults.torque_limit))
        saturation = fault_blocks["torque_saturation"] = builder.AddNamedSystem(
            "torque_saturation", Saturation(-limit, limit))
        connect(applied, saturation.get_input_port())
        applied = saturation.get_output_port()
    connect(applied, plant.get_motor_torque_input_port())
    if pulse_enabled(faults):
        pulse = faults.external_wrench
        fault_blocks["external_wrench"] = builder.AddNamedSystem("external_wrench", WrenchPulse(
            pulse.wrench, start=pulse.start, duration=pulse.duration))
        connect(fault_blocks["external_wrench"].get_wrench_output_port(), plant.get_external_wrench_input_port())
    return fault_blocks


def _add_log(builder, scenario: Scenario, model: CdprModel, blocks: dict):
    """The `SignalLog` of `LOGGED_SIGNALS` (and of the fault blocks' and the controller's extra
    signals); returns (its VectorLogSink, {signal: its rows in the stacked log})."""
    plant, ctrl = blocks["cdpr_plant"], blocks["controller"]
    signals = dict(LOGGED_SIGNALS)
    signals.update({k: v for k, v in FAULT_SIGNALS.items() if v[0] in blocks})
    if plant.HasOutputPort("cable_stretch"):       # elastic cables
        signals["cable_stretch"] = ("cdpr_plant", "cable_stretch")
    for port_name in ("damping_torque", "reference_shift"):    # the active damping
        if ctrl.HasOutputPort(port_name):
            signals[port_name] = ("controller", port_name)
    for port_name in ("solver_iterations", "solver_max_iterations", "solver_failures"):   # catenaries
        if plant.HasOutputPort(port_name):
            signals[port_name] = ("cdpr_plant", port_name)
    # adaptive controllers; the stretch-aware ones' online compliance estimate (`stretch.ComplianceEstimate`)
    for port_name in ("parameter_estimates", "prediction_error", "compliance_estimate"):
        if ctrl.HasOutputPort(port_name):
            signals[port_name] = ("controller", port_name)
    # each port once into the log; a signal is rows of the stacked log
    ports, placed, rows, start = {}, {}, {}, 0
    parts = layouts.desired_layout(model.num_cables).rows
    for signal, (system, port_name, *part) in signals.items():
        if (system, port_name) not in placed:
            port = blocks[system].GetOutputPort(port_name)
            placed[system, port_name] = (start, port.size())
            ports[f"{system}.{port_name}"] = port
            start += port.size()
        offset, size = placed[system, port_name]
        local = parts[part[0]] if part else slice(0, size)
        rows[signal] = slice(offset + local.start, offset + local.stop)
    log_block = builder.AddNamedSystem("log", SignalLog(
        ((port_name, port.size()) for port_name, port in ports.items()), scenario.logging_period))
    for port_name, port in ports.items():
        builder.Connect(port, log_block.GetInputPort(port_name))
    return log_block.sink, rows
