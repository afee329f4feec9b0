"""Validating a scenario once, when it is loaded: everything that cannot run is refused
before simulating, with a message naming the source, the field, its value and what is allowed;
`build_model` turns the robot section into the `CdprModel`."""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from .. import dynamics, kinematics, tension
from ..truth.cables import winch_direction_rows
from ..model import CdprModel, ModelError, cogiro, per_cable
from ..payload import PayloadSchedule, pallet
from ..trajectory import Trajectory, Waypoint
from .faults import validate_faults
from ..dynamics import S_X_FORMS
from .scenario import DualSpaceAdaptiveConfig, DualSpaceCompositeAdaptiveConfig, Scenario, ScenarioError


#: Scenario names of the CdprModel fields that differ (for messages).
_ROBOT_FIELD_NAMES = {"winch_ratios": "winch_ratio"}


def build_model(scenario: Scenario) -> CdprModel:
    """The robot of the scenario as a CdprModel (raises ScenarioError naming the field)."""
    rc = scenario.robot
    overrides = {}
    for key, field in (("winch_ratios", "winch_ratio"), ("motor_inertia", "motor_inertia"),
                       ("tension_min", "tension_min"), ("tension_max", "tension_max"),
                       ("platform_mass", "platform_mass"), ("platform_com", "platform_com"),
                       ("platform_inertia", "platform_inertia")):
        if getattr(rc, field) is not None:
            overrides[key] = getattr(rc, field)
    ref = rc.reference_pose if rc.reference_pose is not None else (
        scenario.trajectory[0].pose if scenario.trajectory else None)
    if ref is not None:
        overrides["reference_pose"] = ref
    try:
        if rc.name == "cogiro" and not rc.exit_points:
            return cogiro(**overrides)
        required = ("winch_ratios", "motor_inertia", "tension_min", "tension_max",
                    "platform_mass", "platform_com", "platform_inertia")
        missing = [k for k in ("exit_points", "attachment_points") if not getattr(rc, k)] + [
            _ROBOT_FIELD_NAMES.get(k, k) for k in required if k not in overrides]
        if missing:
            raise ModelError(f"{missing[0]}: missing; a custom robot (name {rc.name!r}) needs "
                             f"{', '.join(missing)} (or name: cogiro for CoGiRo's data sheet)")
        return CdprModel(exit_points=rc.exit_points, attachment_points=rc.attachment_points,
                         name=rc.name, **overrides)
    except ModelError as e:
        text = str(e)
        for model_name, field in _ROBOT_FIELD_NAMES.items():
            text = text.replace(model_name, field)
        raise ScenarioError(f"robot.{text}") from None


#: Sampling period [s] of the wrench-feasibility check of the trajectory (plus waypoint times).
FEASIBILITY_PERIOD = 0.1


@dataclasses.dataclass
class InfeasiblePoint:
    """Where the desired motion needs cable tensions outside [t_min, t_max]."""

    time: float
    pose: np.ndarray
    payload_fraction: float
    max_violation: float   # [N], the least possible largest excess over the bounds
    status: str            # tension.TensionResult.status


def first_infeasible_point(scenario: Scenario, model: CdprModel, *,
                           period: float = FEASIBILITY_PERIOD) -> Optional[InfeasiblePoint]:
    """The first time at which the desired trajectory leaves the wrench-feasible workspace.

    At every ``period`` seconds up to the last change (waypoint or payload transition), every
    waypoint time and that horizon, the wrench the cables must
    apply to follow x_d exactly, W(x_d) t = M x_ddot_d + C x_dot_d - f_g (eq. 6, 9), with the
    true platform plus the payload carried then, is handed to `tension.distribute` with the
    robot's bounds. While a payload is being picked or dropped both the empty and the loaded
    platform are checked (the wrench is affine in the carried fraction and the feasible wrench
    set convex, so the two ends cover every fraction). None when every sample is feasible.
    """
    trajectory = Trajectory([Waypoint(w.time, w.pose) for w in scenario.trajectory])
    p = scenario.payload
    schedule = (PayloadSchedule(pallet(mass=p.mass, com=p.com, size=p.box), pick_time=p.pick_time,
                                drop_time=p.drop_time, transition=p.transition)
                if p.mass > 0 else None)
    theta_platform = dynamics.body_parameters(model.platform_mass, model.platform_com,
                                              model.platform_inertia)
    theta_payload = schedule.payload.body_parameters() if schedule else np.zeros(10)
    method = "polygon" if scenario.tension_method == "brute_force" else scenario.tension_method
    # after the last waypoint and the last payload change nothing moves: sample up to there
    changes = [scenario.trajectory[-1].time]
    if schedule:
        changes += [t + p.transition for t in (p.pick_time, p.drop_time) if math.isfinite(t)]
    horizon = min(scenario.duration, max(0.0, max(changes)))
    times = np.union1d(np.arange(0.0, horizon, period),
                       [w.time for w in scenario.trajectory if 0.0 <= w.time <= scenario.duration]
                       + [horizon])
    for t in times:
        pose, twist, accel = trajectory.evaluate(float(t))
        W = kinematics.wrench_matrix(model, pose)
        Q = kinematics.rotation(pose[3:6])
        carried = schedule.fraction(float(t)) if schedule else 0.0
        for fraction in ((0.0, 1.0) if 0.0 < carried < 1.0 else (round(carried),)):
            theta = dynamics.to_base_frame(theta_platform + fraction * theta_payload, Q)
            wrench = dynamics.inverse_dynamics(theta, twist, accel, gravity=model.gravity)
            result = tension.distribute(W, wrench, model.tension_min, model.tension_max, method)
            if not result.feasible:
                return InfeasiblePoint(float(t), pose, float(fraction), float(result.max_violation),
                                       result.status)
    return None


def validate_scenario(scenario: Scenario, *, source: str = "<scenario>") -> CdprModel:
    """Refuses, before simulating, what cannot run; returns the robot model.

    Checks, in this order: the trajectory's waypoints; the robot (cable count and geometry
    rank, masses, tension range); positive periods and duration, known controller and tension
    method names, the plant; payload timing; the controllers' gains and nominal models; the
    faults; and that the desired trajectory stays in the wrench-feasible workspace
    (`first_infeasible_point`). Each message names ``source``, the field, its value and what is
    allowed.
    """
    def refuse(field, value, allowed):
        raise ScenarioError(f"{source}: {field} = {value!r}; {allowed}")

    _check_trajectory(scenario, refuse)
    model = _check_robot(scenario, source, refuse)
    _check_run(scenario, model, source, refuse)
    _check_payload(scenario.payload, refuse)
    _check_controllers(scenario, model.num_cables, source, refuse)
    validate_faults(scenario.faults, duration=scenario.duration, refuse=refuse)
    _check_workspace(scenario, model, source)
    return model


def _check_trajectory(scenario: Scenario, refuse) -> None:
    """At least one waypoint, finite times in increasing order, finite 6-vector poses."""
    if not scenario.trajectory:
        refuse("trajectory", [], "at least one waypoint required")
    times = [w.time for w in scenario.trajectory]
    for i, w in enumerate(scenario.trajectory):
        if not math.isfinite(w.time):
            refuse(f"trajectory[{i}].time", w.time, "a finite time [s] required")
        if len(w.pose) != 6 or not all(math.isfinite(v) for v in w.pose):
            refuse(f"trajectory[{i}].pose", w.pose, "6 finite numbers [x y z phi theta psi] required")
        if i and not times[i] > times[i - 1]:
            refuse(f"trajectory[{i}].time", w.time, f"strictly after trajectory[{i - 1}].time = {times[i - 1]}")


def _check_robot(scenario: Scenario, source: str, refuse) -> CdprModel:
    """The robot section's ranges and cable counts, then the model (`build_model`)."""
    rc = scenario.robot
    if rc.platform_mass is not None and not (math.isfinite(rc.platform_mass) and rc.platform_mass > 0):
        refuse("robot.platform_mass", rc.platform_mass, "a positive mass [kg] required")
    for field in ("tension_min", "motor_inertia"):
        value = getattr(rc, field)
        if value is not None and not (math.isfinite(value) and value >= 0):
            refuse(f"robot.{field}", value, "a finite value >= 0 required")
    if rc.winch_ratio is not None and not (math.isfinite(rc.winch_ratio) and rc.winch_ratio > 0):
        refuse("robot.winch_ratio", rc.winch_ratio, "a positive ratio [m of cable / motor rad] required")
    if rc.tension_min is not None and rc.tension_max is not None and not rc.tension_min <= rc.tension_max:
        refuse("robot.tension_min", rc.tension_min,
               f"at most robot.tension_max = {rc.tension_max!r} required (0 <= tension_min <= tension_max)")
    if rc.exit_points and len(rc.exit_points) < 6:
        raise ScenarioError(f"{source}: robot.exit_points has {len(rc.exit_points)} cables; at least "
                            "6 required for the platform's 6 degrees of freedom")
    if rc.exit_points and len(rc.attachment_points) != len(rc.exit_points):
        raise ScenarioError(f"{source}: robot.attachment_points has {len(rc.attachment_points)} "
                            f"points; one per cable required ({len(rc.exit_points)}, as robot.exit_points)")
    try:
        return build_model(scenario)
    except ScenarioError as e:
        raise ScenarioError(f"{source}: {e}") from None


def _check_run(scenario: Scenario, model: CdprModel, source: str, refuse) -> None:
    """Periods and duration, the controller and tension method names, the plant section."""
    for field in ("control_period", "duration", "logging_period"):
        value = getattr(scenario, field)
        if not (math.isfinite(value) and value > 0):
            refuse(field, value, "a positive number of seconds required")
    if not (math.isfinite(scenario.plant.time_step) and scenario.plant.time_step >= 0):
        refuse("plant.time_step", scenario.plant.time_step, "0 (continuous) or a positive step required")
    if scenario.controller not in scenario.controllers:
        refuse("controller", scenario.controller, f"one of {sorted(scenario.controllers)}")
    if scenario.tension_method not in tension.METHODS:
        refuse("tension_method", scenario.tension_method, f"one of {', '.join(map(repr, tension.METHODS))}")
    if scenario.tension_method in ("polygon", "brute_force") and model.num_cables != 8:
        refuse("tension_method", scenario.tension_method,
               f"the polygon methods need m = n + 2 = 8 cables; this robot has {model.num_cables}: use 'qp'")
    m = model.num_cables
    friction = scenario.plant.friction
    try:
        per_winch(friction.viscous, m, "plant.friction.viscous")
        per_winch(friction.dry, m, "plant.friction.dry")
    except ScenarioError as e:
        raise ScenarioError(f"{source}: {e}") from None
    validate_plant(scenario.plant, model, refuse=lambda text: _refuse_text(source, text))


def _check_payload(p, refuse) -> None:
    """The payload's mass, COM, box and pick/drop timing."""
    if not (math.isfinite(p.mass) and p.mass >= 0):
        refuse("payload.mass", p.mass, "a mass >= 0 kg required")
    if len(p.com) != 3 or not all(math.isfinite(v) for v in p.com):
        refuse("payload.com", p.com, "3 finite coordinates [m] required")
    if len(p.box) != 3 or not all(math.isfinite(v) and 0 <= v <= 100.0 for v in p.box):
        refuse("payload.box", p.box, "3 box dimensions in [0, 100] m required")
    if not (math.isfinite(p.transition) and p.transition > 0):
        refuse("payload.transition", p.transition, "a positive duration required")
    if p.mass > 0 and not math.isfinite(p.pick_time):
        refuse("payload.pick_time", p.pick_time, "a finite time [s] required")
    if p.mass > 0 and not p.drop_time > p.pick_time + p.transition:
        refuse("payload.drop_time", p.drop_time, f"after pick_time + transition = {p.pick_time + p.transition}")


def _check_controllers(scenario: Scenario, m: int, source: str, refuse) -> None:
    """Each controller entry's gains, nominal model and adaptation settings."""
    for name, c in scenario.controllers.items():
        if not (c.kp >= 0 and c.kd >= 0):
            refuse(f"controllers.{name}.kp/kd", (c.kp, c.kd), "non-negative gains required")
        nominal = getattr(c, "nominal", None)
        if nominal is not None:
            if nominal.mass is not None and not nominal.mass > 0:
                refuse(f"controllers.{name}.nominal.mass", nominal.mass, "a positive mass required")
            try:
                per_winch(nominal.viscous, m, f"controllers.{name}.nominal.viscous")
                per_winch(nominal.dry, m, f"controllers.{name}.nominal.dry")
            except ScenarioError as e:
                raise ScenarioError(f"{source}: {e}") from None
        if isinstance(c, DualSpaceAdaptiveConfig):
            adaptation_vectors(c, m, field=f"{source}: controllers.{name}")
        if isinstance(c, DualSpaceCompositeAdaptiveConfig):
            if not (math.isfinite(c.kappa) and c.kappa >= 0):
                refuse(f"controllers.{name}.kappa", c.kappa, "a finite weight >= 0 required (0: the adaptive law)")
            if not (math.isfinite(c.bandwidth) and c.bandwidth > 0):
                refuse(f"controllers.{name}.bandwidth", c.bandwidth, "a positive filter bandwidth a [rad/s] required")
            if c.drawing_point_friction is not None:
                _check_capstan_estimate(c.drawing_point_friction, scenario, m, source,
                                        f"controllers.{name}.drawing_point_friction", refuse)


def _check_capstan_estimate(c, scenario: Scenario, m: int, source: str, field: str, refuse) -> None:
    """A composite controller's drawing-point friction estimate (`DrawingPointFrictionEstimateConfig`)."""
    at = scenario.plant.tension_sensors.at
    if c.sensors_at != at:
        refuse(f"{field}.sensors_at", c.sensors_at, f"where the sensors are, plant.tension_sensors.at = {at!r} "
               "(the side decides which equation the capstan term corrects)")
    for key in ("gamma", "delta", "initial", "sliding_speed"):
        if not math.isfinite(getattr(c, key)):
            refuse(f"{field}.{key}", getattr(c, key), "a finite number required")
    if not c.gamma >= 0:
        refuse(f"{field}.gamma", c.gamma, "a gain >= 0 required")
    if not (c.delta > 0 and c.sliding_speed > 0):
        refuse(f"{field}.delta/sliding_speed", (c.delta, c.sliding_speed), "positive values required")
    bounds = list(c.bounds)
    if len(bounds) != 2 or not all(math.isfinite(v) for v in bounds) or not 0 <= bounds[0] <= bounds[1]:
        refuse(f"{field}.bounds", bounds, "[a, b] with 0 <= a <= b required (a friction coefficient: "
               "a capstan only dissipates)")
    if not bounds[0] <= c.initial <= bounds[1]:
        refuse(f"{field}.initial", c.initial, f"a value in bounds {bounds} required")
    try:
        winch_direction_rows(c.winch_directions, m)
    except ValueError as e:
        raise ScenarioError(f"{source}: {field}.winch_directions: {str(e).split(': ', 1)[1]}") from None


def _check_workspace(scenario: Scenario, model: CdprModel, source: str) -> None:
    """The desired trajectory inside the wrench-feasible workspace, unless the faults allow it."""
    p = scenario.payload
    # a payload too heavy on purpose: run it and count the TD failures (faults.FaultConfig)
    bad = None if scenario.faults.allow_infeasible_trajectory else first_infeasible_point(scenario, model)
    if bad is not None:
        load = f" with the {p.mass:g} kg payload" if bad.payload_fraction else ""
        raise ScenarioError(
            f"{source}: trajectory leaves the wrench-feasible workspace at t = {bad.time:.2f} s, "
            f"pose {[round(float(v), 4) for v in bad.pose]}: no tensions in "
            f"[{model.tension_min.min():g}, {model.tension_max.max():g}] N carry the platform{load} "
            f"(best {bad.max_violation:.1f} N outside the bounds, {bad.status}); move the "
            "waypoints, slow the motion or widen robot.tension_min/tension_max (or set "
            "faults.allow_infeasible_trajectory: true to run it anyway)")


def adaptation_vectors(config: DualSpaceAdaptiveConfig, m: int, *, field: str = "adaptation"):
    """(gamma, lower, upper, delta) of the adaptive controller ``config`` as 2m + 10 vectors in
    the order of its estimates theta = [theta_q (2m); theta_x (10)] (Table II's groups
    broadcast: f_s1..f_sm, f_v1..f_vm, then theta_x); ScenarioError naming ``field`` and the
    entry otherwise."""
    def refuse(name, value, allowed):
        raise ScenarioError(f"{field}.{name} = {value!r}; {allowed}")

    if config.s_x_form not in S_X_FORMS:
        refuse("s_x_form", config.s_x_form, f"one of {S_X_FORMS}")
    for name, shape in (("gamma_x", (10,)), ("lower_x", (10,)), ("upper_x", (10,)),
                        ("dry_bounds", (2,)), ("viscous_bounds", (2,)), ("gamma_dry", ()),
                        ("gamma_viscous", ()), ("lambda0", ()), ("delta_q", ()), ("delta_x", ())):
        value = getattr(config, name)
        if np.shape(value) != shape or not np.all(np.isfinite(np.asarray(value, dtype=float))):
            refuse(name, value, f"{shape[0] if shape else 1} finite value(s) required")
    if not (config.delta_q > 0 and config.delta_x > 0):
        refuse("delta_q/delta_x", (config.delta_q, config.delta_x), "positive boundary-layer widths required")
    if not config.lambda0 > 0:
        refuse("lambda0", config.lambda0, "a positive gain required")
    ones = np.ones(m)
    gamma = np.concatenate((config.gamma_dry * ones, config.gamma_viscous * ones, config.gamma_x))
    lower = np.concatenate((config.dry_bounds[0] * ones, config.viscous_bounds[0] * ones, config.lower_x))
    upper = np.concatenate((config.dry_bounds[1] * ones, config.viscous_bounds[1] * ones, config.upper_x))
    delta = np.concatenate((config.delta_q * np.ones(2 * m), config.delta_x * np.ones(10)))
    if np.any(gamma < 0):
        refuse("gamma_dry/gamma_viscous/gamma_x", gamma.tolist(), "gains >= 0 required")
    if np.any(lower > upper):
        refuse("dry_bounds/viscous_bounds/lower_x/upper_x", (lower.tolist(), upper.tolist()),
               "lower <= upper required for every estimate")
    return gamma, lower, upper, delta


def _refuse_text(source: str, text: str):
    raise ScenarioError(f"{source}: plant.{text}")


def validate_plant(plant, model: CdprModel, *, refuse) -> None:
    """Checks the plant's richer-truth sections (cables, drawing-point friction, tension sensors,
    geometry error, encoder homing) by building their parameters; ``refuse(text)`` (which raises) gets the
    message of the first bad field, which names it."""
    from ..truth.cables import ElasticCables, ElasticCatenaryCables, cable_constants
    from ..truth.catenary import catenary_constants
    from ..truth.calibration import true_model
    from ..truth.homing import check_homing
    m = model.num_cables
    try:
        check_homing(plant.encoder_homing)
        plant.drawing_point_friction.columns(m)
        plant.tension_sensors.vector(m)
        truth = true_model(model, plant.geometry_error)
        if isinstance(plant.cables, ElasticCables):
            if not plant.time_step > 0:
                raise ValueError(f"time_step: {plant.time_step!r} given with cables: "
                                 f"!{type(plant.cables).__name__}; a positive step required (the elastic "
                                 "plant is discrete)")
            constants = catenary_constants if isinstance(plant.cables, ElasticCatenaryCables) else cable_constants
            constants(truth, plant.cables, plant.drawing_point_friction)
    except ValueError as e:
        refuse(str(e).removeprefix("plant."))


def per_winch(values: list[float], m: int, field: str) -> np.ndarray:
    """`model.per_cable` of a scenario field: ScenarioError instead of ValueError."""
    try:
        return per_cable(field, values, m)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
