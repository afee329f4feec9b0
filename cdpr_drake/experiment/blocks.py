"""From the scenario to each block's own parameters: the one conversion of every config
section (`config.scenario`) into the arguments of its system (`systems`), as Drake's
hardware_sim applies its config structs. The scenario has been validated when it was loaded;
no system receives it.
"""

from __future__ import annotations

from pydrake.systems.framework import System

from .. import layouts, payload as payload_module
from ..truth.cables import winch_direction_rows
from ..truth.calibration import true_model
from ..config import (ControllerConfig, DualSpaceAdaptiveConfig, DualSpaceCompositeAdaptiveConfig,
                      DualSpaceFeedforwardConfig, JointPDConfig, Scenario, ScenarioError)
from ..config.validation import adaptation_vectors, damping_feedback, per_winch
from ..model import CdprModel
from ..systems.adaptive import AdaptationGains, DualSpaceAdaptive
from ..systems.composite import CapstanEstimate, CompositeGains, DualSpaceCompositeAdaptive
from ..systems.controller import JointPD, PdGains
from ..systems.feedforward import DualSpaceFeedforward, NominalDynamics
from ..systems.tension_damping import TensionDamping
from ..trajectory import Trajectory, Waypoint


def friction_coefficients(config, m: int, field: str) -> dict:
    """``viscous``, ``dry`` (m each) and ``mu`` of a friction section (`config.scenario.FrictionConfig`
    or a controller's `NominalConfig`)."""
    return {"viscous": per_winch(config.viscous, m, f"{field}.viscous"),
            "dry": per_winch(config.dry, m, f"{field}.dry"), "mu": config.mu}


def make_controller(config, model: CdprModel, *, period: float, initial_pose,
                    damping: TensionDamping | None = None) -> System:
    """The controller system for a scenario controller entry (`config.scenario.ControllerConfig`),
    closing ``damping`` (`tension_damping`) when given."""
    gains = pd_gains(config)
    if isinstance(config, JointPDConfig):
        return JointPD(model, gains=gains, period=period, initial_pose=initial_pose)
    m = model.num_cables
    nominal = NominalDynamics.of(model, **friction_coefficients(config.nominal, m, "nominal"),
                                 mass=config.nominal.mass,
                                 motor_inertia=per_winch(config.nominal.motor_inertia, m, "nominal.motor_inertia"))
    if isinstance(config, DualSpaceFeedforwardConfig):
        return DualSpaceFeedforward(model, nominal, gains=gains, period=period, initial_pose=initial_pose,
                                    damping=damping)
    if isinstance(config, DualSpaceCompositeAdaptiveConfig):   # before its base class
        return DualSpaceCompositeAdaptive(
            model, nominal, adaptation=adaptation_law(config, m), composite=composite_gains(config, m),
            gains=gains, period=period, initial_pose=initial_pose, elasticity=config.elasticity,
            damping=damping)
    if isinstance(config, DualSpaceAdaptiveConfig):
        return DualSpaceAdaptive(model, nominal, adaptation=adaptation_law(config, m), gains=gains,
                                 period=period, initial_pose=initial_pose, elasticity=config.elasticity,
                                 damping=damping)
    raise ScenarioError(f"controller: {type(config).__name__} is not a known controller type")


def tension_damping(scenario: Scenario, config, initial_tensions) -> TensionDamping | None:
    """The active damping of a controller entry (its ``damping`` section, None when it has none)
    with the scenario's sensor placement and what the sensors read at t = 0."""
    damping = getattr(config, "damping", None)
    if damping is None:
        return None
    return TensionDamping(damping_feedback(damping), initial_tensions, sensors_at=scenario.plant.tension_sensors.at,
                          drawing_point_friction=damping.drawing_point_friction,
                          unexplained=damping.yield_to == "unexplained")


def pd_gains(config: ControllerConfig) -> PdGains:
    """The joint PD gains of a controller entry (every entry has kp, kd)."""
    return PdGains(kp=config.kp, kd=config.kd)


def adaptation_law(config: DualSpaceAdaptiveConfig, m: int) -> AdaptationGains:
    """The adaptation law of an adaptive controller entry: Table II's groups broadcast to the
    2m + 10 estimates (`config.validation.adaptation_vectors`) of `layouts.theta_layout`."""
    theta = layouts.theta_layout(m)
    gamma, lower, upper, delta = (layouts.theta_vector(theta, *groups) for groups in adaptation_vectors(config, m))
    return AdaptationGains(gamma, lower, upper, delta, lambda0=float(config.lambda0), s_x_form=config.s_x_form)


def plant_parameters(scenario: Scenario, model: CdprModel) -> tuple[CdprModel, dict]:
    """The truth the plant simulates (``model`` with the scenario's geometry error,
    `calibration.true_model`) and the keyword arguments of its `systems.plant.CdprPlant`."""
    plant = scenario.plant
    return true_model(model, plant.geometry_error), dict(
        time_step=plant.time_step, cables=plant.cables, drawing_point_friction=plant.drawing_point_friction,
        tension_sensors=plant.tension_sensors, encoder_homing=plant.encoder_homing)


def composite_gains(config: DualSpaceCompositeAdaptiveConfig, m: int) -> CompositeGains:
    """The prediction term's settings of a composite controller entry, with its drawing-point
    friction estimate when it has one (the winch directions broadcast to the m drawing points)."""
    friction = config.drawing_point_friction
    capstan = None if friction is None else CapstanEstimate(
        sensors_at=friction.sensors_at, gamma=float(friction.gamma), lower=float(friction.bounds[0]),
        upper=float(friction.bounds[1]), delta=float(friction.delta), initial=float(friction.initial),
        winch_directions=winch_direction_rows(friction.winch_directions, m),
        sliding_speed=float(friction.sliding_speed), compensate=bool(friction.compensate))
    return CompositeGains(kappa=float(config.kappa), bandwidth=float(config.bandwidth), capstan=capstan)


def scenario_trajectory(scenario: Scenario) -> Trajectory:
    """The scenario's waypoints as a Trajectory."""
    return Trajectory([Waypoint(w.time, w.pose) for w in scenario.trajectory])


def scenario_payload(scenario: Scenario) -> payload_module.PayloadSchedule:
    """The scenario's payload schedule (a box-shaped payload of uniform density), with the
    sudden drop of ``faults.payload_drop_time`` when there is one (`payload.SuddenDrop`)."""
    p, faults = scenario.payload, scenario.faults
    if p.mass == 0:
        return payload_module.PayloadSchedule.empty()
    schedule = dict(pick_time=p.pick_time, drop_time=p.drop_time, transition=p.transition)
    box = payload_module.pallet(mass=p.mass, com=p.com, size=p.box)
    if faults.payload_drop_time is None:
        return payload_module.PayloadSchedule(box, **schedule)
    return payload_module.SuddenDrop(box, **schedule, fall_time=float(faults.payload_drop_time),
                                     fall_duration=float(faults.payload_drop_duration))
