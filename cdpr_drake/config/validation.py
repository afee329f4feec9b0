"""Validating a scenario once, when it is loaded: everything that cannot run is refused
before simulating, with a message naming the source, the field, its value and what is allowed;
`build_model` turns the robot section into the `CdprModel`."""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from .. import dynamics, kinematics, prediction_error, tension, vibration
from ..active_damping import TensionFeedback
from ..truth.cables import ElasticCables, winch_direction_rows
from ..model import CdprModel, ModelError, cogiro, per_cable
from ..payload import PayloadSchedule, pallet
from ..trajectory import Trajectory, Waypoint
from .faults import sensors_enabled, validate_faults
from ..dynamics import S_X_FORMS
from .scenario import (DAMPING_YIELDS, DampingConfig, DualSpaceAdaptiveConfig, DualSpaceCompositeAdaptiveConfig,
                       Scenario, ScenarioError)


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
    schedule = _payload_schedule(scenario)
    theta_platform = dynamics.body_parameters(model.platform_mass, model.platform_com,
                                              model.platform_inertia)
    theta_payload = schedule.payload.body_parameters() if schedule else np.zeros(10)
    method = _feasibility_method(scenario)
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
            result = _distribution(model, W, Q, theta_platform + fraction * theta_payload, twist,
                                   accel, method)
            if not result.feasible:
                return InfeasiblePoint(float(t), pose, float(fraction), float(result.max_violation),
                                       result.status)
    return None


def _payload_schedule(scenario: Scenario) -> Optional[PayloadSchedule]:
    p = scenario.payload
    return (PayloadSchedule(pallet(mass=p.mass, com=p.com, size=p.box), pick_time=p.pick_time,
                            drop_time=p.drop_time, transition=p.transition) if p.mass > 0 else None)


def _feasibility_method(scenario: Scenario) -> str:
    return "polygon" if scenario.tension_method == "brute_force" else scenario.tension_method


def _distribution(model: CdprModel, W, Q, theta_body, twist, accel, method: str):
    """`tension.distribute` of the wrench W t = M x_ddot + C x_dot - f_g (eq. 6, 9) of the body
    ``theta_body`` (platform frame) at the attitude Q with the robot's bounds."""
    wrench = dynamics.inverse_dynamics(dynamics.to_base_frame(theta_body, Q), twist, accel,
                                       gravity=model.gravity)
    return tension.distribute(W, wrench, model.tension_min, model.tension_max, method)


def validate_scenario(scenario: Scenario, *, source: str = "<scenario>") -> CdprModel:
    """Refuses, before simulating, what cannot run; returns the robot model.

    Checks, in this order: the trajectory's waypoints; the robot (cable count and geometry
    rank, masses, tension range); positive periods and duration, known controller and tension
    method names, the plant; payload timing; the controllers' gains and nominal models; the
    faults; that the desired trajectory stays in the wrench-feasible workspace
    (`first_infeasible_point`); and that the simulated truth is physically possible: its
    calibration errors within `MAX_CALIBRATION_FRACTION` of the robot's size, its platform (with
    the cables' lumped mass) held at rest at the initial pose (`_check_truth`). Each message
    names ``source``, the field, its value and what is allowed.
    """
    def refuse(field, value, allowed):
        raise ScenarioError(f"{source}: {field} = {value!r}; {allowed}")

    _check_trajectory(scenario, refuse)
    model = _check_robot(scenario, source, refuse)
    _check_run(scenario, model, source, refuse)
    _check_payload(scenario.payload, refuse)
    _check_controllers(scenario, model, source, refuse)
    loops = {}     # entries with the same gains and belief share their linearised loops
    for name, c in scenario.controllers.items():
        belief = getattr(c, "elasticity", None)
        if belief is not None and belief.reference is True:
            _check_stretch_reference(scenario, model, name, c, refuse)
        if getattr(c, "damping", None) is not None:
            _check_damping(scenario, model, name, c, refuse, loops)
    validate_faults(scenario.faults, duration=scenario.duration, refuse=refuse)
    _check_workspace(scenario, model, source)
    _check_truth(scenario, model, source)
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
        dynamics.check_friction_mu(friction.mu)
    except ValueError as e:
        raise ScenarioError(f"{source}: {'' if isinstance(e, ScenarioError) else 'plant.friction.'}{e}") from None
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


def _check_controllers(scenario: Scenario, model: CdprModel, source: str, refuse) -> None:
    """Each controller entry's gains, nominal model and adaptation settings."""
    m = model.num_cables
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
                per_winch(nominal.motor_inertia, m, f"controllers.{name}.nominal.motor_inertia")
                dynamics.check_friction_mu(nominal.mu)
            except ValueError as e:
                where = "" if isinstance(e, ScenarioError) else f"controllers.{name}.nominal."
                raise ScenarioError(f"{source}: {where}{e}") from None
        if isinstance(c, DualSpaceAdaptiveConfig):
            adaptation_vectors(c, m, field=f"{source}: controllers.{name}")
            _check_initial_estimates(c, model, f"{source}: controllers.{name}")
            if c.elasticity is not None:   # the stretch model's belief (`stretch.CableStretchBelief`)
                try:
                    c.elasticity.columns(m, f"controllers.{name}.elasticity")
                    c.elasticity.settings(scenario.control_period, f"controllers.{name}.elasticity")
                except ValueError as e:
                    raise ScenarioError(f"{source}: {e}") from None
                if c.elasticity.drawing_point_friction is not None:   # eq. S35: drum-side readings
                    where = f"controllers.{name}.elasticity.drawing_point_friction"
                    if isinstance(c, DualSpaceCompositeAdaptiveConfig):
                        refuse(where, "given", "not with a composite entry (it divides out its own estimate, "
                               "its drawing_point_friction)")
                    if scenario.plant.tension_sensors.at != "drum":
                        refuse(where, "given", "only with the sensors at the drum (plant.tension_sensors.at = "
                               f"{scenario.plant.tension_sensors.at!r})")
        if isinstance(c, DualSpaceCompositeAdaptiveConfig):
            try:
                prediction_error.check_composite(c.kappa, c.bandwidth)
            except ValueError as e:
                raise ScenarioError(f"{source}: controllers.{name}.{e}") from None
            if c.drawing_point_friction is not None:
                _check_capstan_estimate(c.drawing_point_friction, scenario, m, source,
                                        f"controllers.{name}.drawing_point_friction", refuse)


def _check_capstan_estimate(c, scenario: Scenario, m: int, source: str, field: str, refuse) -> None:
    """A composite controller's drawing-point friction estimate (`DrawingPointFrictionEstimateConfig`)."""
    at = scenario.plant.tension_sensors.at
    if c.sensors_at != at:
        refuse(f"{field}.sensors_at", c.sensors_at, f"where the sensors are, plant.tension_sensors.at = {at!r} "
               "(the side decides which equation the capstan term corrects)")
    try:
        prediction_error.check_capstan_estimate(c.gamma, c.bounds, c.delta, c.initial, c.sliding_speed)
    except ValueError as e:
        raise ScenarioError(f"{source}: {field}.{e}") from None
    try:
        winch_direction_rows(c.winch_directions, m)
    except ValueError as e:
        raise ScenarioError(f"{source}: {field}.winch_directions: {str(e).split(': ', 1)[1]}") from None


def damping_feedback(damping: DampingConfig) -> TensionFeedback:
    """The gains of eq. D2 (`active_damping`) of a controller entry's damping section."""
    return TensionFeedback(tension_gain=float(damping.tension_gain), high_pass=float(damping.high_pass),
                           rate_gain=float(damping.rate_gain), bandwidth=float(damping.bandwidth),
                           speed_gain=float(damping.speed_gain))


def _check_damping(scenario: Scenario, model: CdprModel, name: str, c, refuse, loops: dict) -> None:
    """A controller entry's tension damping (`DampingConfig`): finite gains, corners between 0
    and the Nyquist frequency, a believed capstan friction, and, on elastic cables, a stable
    linearised loop (`vibration.sampled_loop`, with the PD, the encoder delay and the
    holds of the diagram) with the platform at rest at the trajectory's first pose and, with a
    payload, loaded at the pose of the pick; for a stretch-aware entry (its reference side on)
    that loop through the tension distribution and the stretch reference (eq. D8-D9)."""
    field = f"controllers.{name}.damping"
    d = c.damping
    for key in ("tension_gain", "high_pass", "rate_gain", "bandwidth", "speed_gain"):
        if not math.isfinite(getattr(d, key)):
            refuse(f"{field}.{key}", getattr(d, key), "a finite number required")
    if not np.all(np.asarray(c.kp, dtype=float) > 0):
        refuse(f"controllers.{name}.kp", c.kp, "K_p > 0 with damping (its yield moves the PD's reference: "
               "delta q = r G(s) t / K_p)")
    nyquist = 0.5 / scenario.control_period
    for key in ("high_pass", "bandwidth"):
        if not 0 < getattr(d, key) < nyquist:
            refuse(f"{field}.{key}", getattr(d, key), f"a corner frequency in (0, {nyquist:g}) Hz required "
                   "(below the control loop's Nyquist frequency)")
    try:
        d.drawing_point_friction.columns(model.num_cables)
    except ValueError as e:
        refuse(f"{field}.{str(e).split(':', 1)[0]}", "", str(e).split(": ", 1)[1])
    belief = getattr(c, "elasticity", None)
    _check_yield(d.yield_to, f"{field}.yield_to", belief is not None and belief.reference is True, refuse)
    cables = scenario.plant.cables
    if not isinstance(cables, ElasticCables):   # no compliance to linearise (docs/studies/damping.md)
        return
    law = damping_feedback(d)
    p = scenario.payload
    body = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    trajectory = Trajectory([Waypoint(w.time, w.pose) for w in scenario.trajectory])
    cases = [("at the first pose", trajectory.evaluate(0.0)[0], body)]
    if p.mass > 0:
        cases.append((f"with the {p.mass:g} kg payload at t = {p.pick_time:g} s",
                      trajectory.evaluate(float(p.pick_time))[0],
                      body + pallet(mass=p.mass, com=p.com, size=p.box).body_parameters()))
    delay = scenario.faults.sensor_delay_samples if sensors_enabled(scenario.faults) else 0
    stretching = belief is not None and belief.reference
    for where, pose, parameters in cases:
        key = (where, repr(d), repr(belief) if stretching else None, repr(c.kp), repr(c.kd))
        if key not in loops:
            open_loop = vibration.at_rest(model, pose, parameters, cables, kp=0.0, kd=0.0)
            stretch = vibration.stretch_loop_at_rest(model, pose, parameters, belief,
                                                     d.yield_to == "unexplained") if stretching else {}
            a, *_ = vibration.sampled_loop(open_loop, period=scenario.control_period, kp=c.kp, kd=c.kd,
                                           winch_ratios=model.winch_ratios, encoder_delay=delay, feedback=law,
                                           **stretch)
            z = np.linalg.eigvals(a)
            loops[key] = z[np.argmax(np.abs(z))]
        worst = loops[key]
        if not np.abs(worst) < 1.0:
            frequency = abs(np.angle(worst)) / (2 * math.pi * scenario.control_period)
            refuse(field, dataclasses.asdict(d), f"gains whose linearised loop is stable; {where} it is not "
                   f"(an eigenvalue of modulus {abs(worst):.4f} at {frequency:.2f} Hz: "
                   "docs/studies/damping.md says how the gains were chosen)")


def _check_yield(yield_to, field: str, stretching: bool, refuse) -> None:
    """`DampingConfig.yield_to`: one of `DAMPING_YIELDS`; unexplained only on a stretch-aware entry."""
    if yield_to not in DAMPING_YIELDS:
        refuse(field, yield_to, f"one of {', '.join(DAMPING_YIELDS)}")
    if yield_to == "unexplained" and not stretching:
        refuse(field, yield_to, "an entry whose elasticity has its reference side on (the model "
               "tensions t_m of eq. S8 the yield reads against)")


def _check_stretch_reference(scenario: Scenario, model: CdprModel, name: str, c, refuse) -> None:
    """A stretch-aware entry's references (its elasticity's reference side on): the controller's
    own loop through them and the distribution's internal tensions (eq. D8,
    `vibration.reference_recursion`) stable with the platform at rest at the pose of every
    waypoint."""
    body = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    for w in _distinct_poses(scenario.trajectory):
        path = vibration.stretch_loop_at_rest(model, w.pose, body, c.elasticity)
        radius = np.abs(np.linalg.eigvals(vibration.reference_recursion(
            path["distribution"], path["reference"], period=scenario.control_period, kp=c.kp, kd=c.kd,
            winch_ratios=model.winch_ratios))).max()
        if not radius < 1.0:
            refuse(f"controllers.{name}.kd", c.kd, f"a K_d whose stretch-aware references are stable; at the "
                   f"waypoint of t = {w.time:g} s their loop through the distribution's internal tensions "
                   f"has an eigenvalue of modulus {radius:.4f}: lower kd, or low-pass those tensions "
                   "(elasticity.internal_tension_bandwidth, eq. D8 of docs/studies/damping.md)")


def _distinct_poses(waypoints) -> list:
    """The waypoints whose pose differs from the one before (the rests of the trajectory)."""
    out = []
    for w in waypoints:
        if not out or not np.array_equal(out[-1].pose, w.pose):
            out.append(w)
    return out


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


#: The largest calibration error (`calibration.GeometryError`: a standard deviation or an
#: explicit offset) [fraction of the robot's size: the largest distance between two exit points,
#: or between two attachment points for those]. A calibration is off by millimetres (CoGiRo's
#: were measured with a laser tracker); beyond this the "truth" is another robot.
MAX_CALIBRATION_FRACTION = 0.05
#: Warned about, though valid (`implausible_values`): a calibration error above this [m] and a
#: drawing-point friction coefficient above `PLAUSIBLE_CAPSTAN_MU` (dry steel on steel ~0.5,
#: rope on a pulley or an eyelet less).
PLAUSIBLE_CALIBRATION_ERROR = 0.02
PLAUSIBLE_CAPSTAN_MU = 1.0


def _size(points) -> float:
    """The largest distance between two of ``points`` (k, 3)."""
    points = np.asarray(points, dtype=float)
    return float(np.max(np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)))


def _calibration_errors(error, model: CdprModel) -> list:
    """[(field, value, its size [m], the robot's size it is measured against [m])] of a geometry
    error: each standard deviation and the largest explicit offset of each point set."""
    out = []
    for points, std_field, offsets_field in (
            (model.exit_points, "exit_points_std", "exit_point_offsets"),
            (model.attachment_points, "attachment_points_std", "attachment_point_offsets")):
        size = _size(points)
        std, offsets = getattr(error, std_field), getattr(error, offsets_field)
        out.append((std_field, std, float(std), size))
        if len(offsets):
            out.append((offsets_field, offsets, float(np.max(np.linalg.norm(np.asarray(offsets, dtype=float),
                                                                             axis=1))), size))
    return out


def _check_truth(scenario: Scenario, model: CdprModel, source: str) -> None:
    """A truth that cannot be is refused: a calibration error beyond `MAX_CALIBRATION_FRACTION`
    of the robot's size, or a platform the truth's cables cannot hold at rest at the initial
    pose (with the cables' mass lumped on it, `cables.lumped_cable_mass`, and the truth's
    geometry, `calibration.true_model`): no tensions in [t_min, t_max] carry it, as the tension
    distribution the plant starts from would find (unless the faults allow an infeasible run);
    a catenary (`ElasticCatenaryCables`) carries its cable's weight itself, so none is lumped."""
    from ..truth.cables import ElasticCables, ElasticCatenaryCables, lumped_cable_mass
    from ..truth.calibration import true_model
    plant = scenario.plant
    for field, value, error, size in _calibration_errors(plant.geometry_error, model):
        if error > MAX_CALIBRATION_FRACTION * size:
            raise ScenarioError(
                f"{source}: plant.geometry_error.{field} = {value!r}: a calibration error of "
                f"{error:g} m; at most {MAX_CALIBRATION_FRACTION:.0%} of the robot's size ({size:.2f} m "
                f"between its farthest {'exit' if field.startswith('exit') else 'attachment'} points), "
                f"{MAX_CALIBRATION_FRACTION * size:.3g} m, allowed (a calibration is off by millimetres)")
    if scenario.faults.allow_infeasible_trajectory:
        return
    pose, twist, accel = Trajectory([Waypoint(w.time, w.pose) for w in scenario.trajectory]).evaluate(0.0)
    schedule = _payload_schedule(scenario)
    theta = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    if schedule and schedule.fraction(0.0) > 0:
        theta = theta + schedule.fraction(0.0) * schedule.payload.body_parameters()
    Q = kinematics.rotation(pose[3:6])
    truth = true_model(model, plant.geometry_error)
    lumped = isinstance(plant.cables, ElasticCables) and not isinstance(plant.cables, ElasticCatenaryCables)
    lumps = lumped_cable_mass(truth, pose, plant.cables)[0] if lumped else np.zeros(10)   # a catenary carries its own
    suspects = []   # each part of the truth the controllers' model leaves out, in turn
    if lumps[0] > 0:
        suspects.append(("cables.linear_mass", plant.cables.linear_mass, model,
                         f"with {lumps[0]:.4g} kg of cable lumped on the {theta[0]:.4g} kg platform"))
    if plant.geometry_error.enabled:
        suspects.append(("geometry_error", plant.geometry_error, truth,
                         "with the truth's exit and attachment points (the geometry error)"))
    for field, value, robot, what in suspects:
        body = theta + lumps
        result = _distribution(robot, kinematics.wrench_matrix(robot, pose), Q, body, twist, accel,
                               _feasibility_method(scenario))
        if not result.feasible:
            raise ScenarioError(
                f"{source}: plant.{field} = {value!r}: the simulated truth cannot hold its platform "
                f"at rest at the initial pose {[round(float(v), 4) for v in pose]} {what}: no tensions "
                f"in [{model.tension_min.min():g}, {model.tension_max.max():g}] N carry it (best "
                f"{result.max_violation:.4g} N outside the bounds, {result.status}); a physically "
                "possible value required (or faults.allow_infeasible_trajectory: true to run it anyway)")


def implausible_values(scenario: Scenario, model: CdprModel) -> list[str]:
    """Warnings about values that are valid but unlike any real robot (`PLAUSIBLE_CAPSTAN_MU`,
    `PLAUSIBLE_CALIBRATION_ERROR`), each naming the field, its value and why."""
    plant, out = scenario.plant, []
    mu = plant.drawing_point_friction.coefficient
    if mu > PLAUSIBLE_CAPSTAN_MU:
        out.append(f"plant.drawing_point_friction.coefficient = {mu!r}: above {PLAUSIBLE_CAPSTAN_MU:g}, "
                   "more friction than dry steel on steel (~0.5) or any rope on a pulley or eyelet; "
                   "expect huge drum-side tensions")
    for field, value, error, _ in _calibration_errors(plant.geometry_error, model):
        if error > PLAUSIBLE_CALIBRATION_ERROR:
            out.append(f"plant.geometry_error.{field} = {value!r}: a calibration error of {error:g} m, "
                       f"above {PLAUSIBLE_CALIBRATION_ERROR * 100:g} cm (a robot's calibration is off by "
                       "millimetres)")
    return out


def adaptation_vectors(config: DualSpaceAdaptiveConfig, m: int, *, field: str = "adaptation"):
    """(gamma, lower, upper, delta) of the adaptive controller ``config``, each by the groups of
    its estimates (Table II's broadcast): (the dry friction's m values, the viscous friction's m,
    theta_x's 10), for `layouts.theta_vector`; ScenarioError naming ``field`` and the entry
    otherwise."""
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
    groups = ((config.gamma_dry * ones, config.gamma_viscous * ones, np.asarray(config.gamma_x, dtype=float)),
              (config.dry_bounds[0] * ones, config.viscous_bounds[0] * ones, np.asarray(config.lower_x, dtype=float)),
              (config.dry_bounds[1] * ones, config.viscous_bounds[1] * ones, np.asarray(config.upper_x, dtype=float)),
              (config.delta_q * ones, config.delta_q * ones, config.delta_x * np.ones(10)))
    gamma, lower, upper = (np.concatenate(group) for group in groups[:3])
    if np.any(gamma < 0):
        refuse("gamma_dry/gamma_viscous/gamma_x", gamma.tolist(), "gains >= 0 required")
    if np.any(lower > upper):
        refuse("dry_bounds/viscous_bounds/lower_x/upper_x", (lower.tolist(), upper.tolist()),
               "lower <= upper required for every estimate")
    return groups


def _check_initial_estimates(config: DualSpaceAdaptiveConfig, model: CdprModel, field: str) -> None:
    """The initial mass estimate (eq. 17's theta_x, frame-free) inside its adaptation bounds;
    ScenarioError naming the field otherwise (the law would refuse it when built)."""
    mass = model.platform_mass if config.nominal.mass is None else config.nominal.mass
    low, high = config.lower_x[0], config.upper_x[0]
    if not low <= mass <= high:
        raise ScenarioError(f"{field}.nominal.mass = {mass}; the initial estimate must lie in the mass's "
                            f"adaptation bounds lower_x[0], upper_x[0] = [{low}, {high}]")


def _refuse_text(source: str, text: str):
    raise ScenarioError(f"{source}: plant.{text}")


def validate_plant(plant, model: CdprModel, *, refuse) -> None:
    """Checks the plant's richer-truth sections (cables, drawing-point friction, tension sensors,
    geometry error, encoder homing) by building their parameters; ``refuse(text)`` (which raises) gets the
    message of the first bad field, which names it."""
    from ..truth.cables import ElasticCables, ElasticCatenaryCables, cable_constants, check_plant_step
    from ..truth.catenary import catenary_constants
    from ..truth.calibration import true_model
    from ..truth.homing import check_homing
    m = model.num_cables
    try:
        check_plant_step(plant.time_step, plant.cables)
        check_homing(plant.encoder_homing)
        plant.drawing_point_friction.columns(m)
        plant.tension_sensors.vector(m)
        truth = true_model(model, plant.geometry_error)
        if isinstance(plant.cables, ElasticCables):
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
