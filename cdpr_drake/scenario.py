"""Scenarios: everything one experiment needs, as dataclasses loaded from YAML.

Loaded with `pydrake.common.yaml.yaml_load_typed` (unknown keys are refused), layered like
Drake's hardware_sim: defaults, then a file, then text overrides. Controllers are a tagged union
(``!JointPD``, ``!DualSpaceFeedforward``, ``!DualSpaceAdaptive``), keyed by the names used on
the command line and in results (``pd``, ``feedforward``, ``adaptive``).
"""


import dataclasses
import difflib
import math
import typing
from pathlib import Path
from typing import Optional, Union

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from .faults import FaultConfig, validate_faults
from .model import CdprModel, ModelError, cogiro, cogiro_data_path
from .sweep import SweepConfig  # the `sweep` section, defined with the sweep runner
from .trajectory import DROP_TIME, PICK_TIME, pick_and_place


class ScenarioError(ValueError):
    """A scenario is refused; the message names the file, the field, the value and what is allowed."""


@dataclasses.dataclass
class RobotConfig:
    """The robot: CoGiRo's data sheet by default, or a full custom geometry."""

    # "cogiro", or a label for a custom robot (then the geometry fields below are all required).
    name: str = "cogiro"
    # Custom geometry: cable exit points a_i (base frame) and attachment points b_i (platform frame), m.
    exit_points: list[list[float]] = dataclasses.field(default_factory=list)
    attachment_points: list[list[float]] = dataclasses.field(default_factory=list)
    # Metres of cable per motor radian, r_i (eq. 1). None: the robot's.
    winch_ratio: Optional[float] = None
    # Motor-side winch inertia I_m [kg m^2] (eq. 10). None: the robot's (CoGiRo: 0.03).
    motor_inertia: Optional[float] = None
    # Admissible cable tensions [N] (eq. 9). None: the robot's (CoGiRo: [0, 5000]).
    tension_min: Optional[float] = None
    tension_max: Optional[float] = None
    # Platform mass [kg], COM from P in the platform frame [m], inertia tensor at the COM [kg m^2].
    platform_mass: Optional[float] = None
    platform_com: Optional[list[float]] = None
    platform_inertia: Optional[list[list[float]]] = None
    # Pose at which q = 0 (sets l0 of l = l0 - r q). None: the first trajectory waypoint.
    reference_pose: Optional[list[float]] = None


@dataclasses.dataclass
class FrictionConfig:
    """Winch friction of eq. 10: F_v q_dot + F_s tanh(mu q_dot); one value or one per winch."""

    # Viscous coefficient F_v [N m s / rad].
    viscous: list[float] = dataclasses.field(default_factory=lambda: [0.02])
    # Dry coefficient F_s [N m].
    dry: list[float] = dataclasses.field(default_factory=lambda: [2.0])
    # mu of tanh(mu q_dot) [s / rad] (the paper's 1000).
    mu: float = 1000.0


@dataclasses.dataclass
class PlantConfig:
    """The simulated truth."""

    # Plant step [s]; 0 = continuous model integrated by `simulator` (see CdprPlant's docstring).
    time_step: float = 5e-4
    # True winch friction.
    friction: FrictionConfig = dataclasses.field(default_factory=FrictionConfig)


@dataclasses.dataclass
class PayloadConfig:
    """The payload carried between pick and drop (default: the paper's 110 kg pallet)."""

    # Payload mass [kg]; 0 for none.
    mass: float = 110.0
    # COM from P in the platform frame [m] (held by the crane fork under the platform).
    com: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, -0.30])
    # Box dimensions [m] whose uniform inertia at the COM is used (a loaded 1.2 x 0.8 pallet).
    box: list[float] = dataclasses.field(default_factory=lambda: [1.2, 0.8, 0.3])
    # Pick and drop times [s] (the paper's t1, t2) and the duration of each transition [s].
    pick_time: float = PICK_TIME
    drop_time: float = DROP_TIME
    transition: float = 1.0


@dataclasses.dataclass
class WaypointConfig:
    """A pose to reach at a time (joined to the next by a minimum-jerk segment)."""

    time: float = 0.0
    # [x y z phi theta psi], base frame [m, rad].
    pose: list[float] = dataclasses.field(default_factory=lambda: [0.0] * 6)


def _pick_and_place_waypoints():
    return [WaypointConfig(w.time, w.pose.tolist()) for w in pick_and_place().waypoints]


@dataclasses.dataclass
class NominalConfig:
    """What a controller believes about the dynamics (its nominal model)."""

    # Platform mass [kg]; None: the robot's CAD value (without payload).
    mass: Optional[float] = None
    # Friction coefficients (a value or one per winch) believed by the controller.
    viscous: list[float] = dataclasses.field(default_factory=lambda: [0.03])
    dry: list[float] = dataclasses.field(default_factory=lambda: [1.2])
    mu: float = 1000.0


@dataclasses.dataclass
class JointPD:
    """Joint PD, no feedforward (Table I, first column)."""

    # K_p [N m / rad] and K_d [N m s / rad] per motor (Section V-C).
    kp: float = 30.0
    kd: float = 1.0


@dataclasses.dataclass
class DualSpaceFeedforward:
    """Dual-space feedforward, Fig. 3 (Table I, second column)."""

    kp: float = 30.0
    kd: float = 1.0
    # The nominal model of the feedforward terms.
    nominal: NominalConfig = dataclasses.field(default_factory=NominalConfig)


@dataclasses.dataclass
class DualSpaceAdaptive:
    """Dual-space adaptive, Fig. 4 (Table I, third column); defaults from Table II."""

    kp: float = 30.0
    kd: float = 1.0
    # Initial estimates: the nominal model.
    nominal: NominalConfig = dataclasses.field(default_factory=NominalConfig)
    # Adaptive gains Gamma_q (dry, viscous groups) and Gamma_x (10), Table II.
    gamma_dry: float = 0.5
    gamma_viscous: float = 1e-4
    gamma_x: list[float] = dataclasses.field(
        default_factory=lambda: [120.0, 10.0, 10.0, 10.0, 1e3, 1e3, 1e3, 1e3, 1e3, 1e3])
    # Bounds a_q, b_q per group and a_x, b_x (Table II).
    dry_bounds: list[float] = dataclasses.field(default_factory=lambda: [0.0, 5.0])
    viscous_bounds: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.03])
    lower_x: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, -250.0, -250.0, -250.0] + [-150.0] * 6)
    upper_x: list[float] = dataclasses.field(
        default_factory=lambda: [600.0, 250.0, 250.0, 50.0] + [150.0] * 6)
    lambda0: float = 10.0
    delta_q: float = 0.001
    delta_x: float = 0.1
    # "as_printed" (s_x = J^+ s_q, the text) or "unit_consistent" (s_x = J^+ R s_q).
    s_x_form: str = "unit_consistent"


ControllerConfig = Union[JointPD, DualSpaceFeedforward, DualSpaceAdaptive]


def _paper_controllers():
    return {"pd": JointPD(), "feedforward": DualSpaceFeedforward(), "adaptive": DualSpaceAdaptive()}


@dataclasses.dataclass
class Scenario:
    """One experiment: robot, truth, payload, trajectory, controllers and how to run it."""

    # The robot's geometry, winches and platform.
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    # The simulated truth (plant step, true friction).
    plant: PlantConfig = dataclasses.field(default_factory=PlantConfig)
    # The payload schedule.
    payload: PayloadConfig = dataclasses.field(default_factory=PayloadConfig)
    # The desired trajectory of P: waypoints joined by minimum-jerk segments.
    trajectory: list[WaypointConfig] = dataclasses.field(default_factory=_pick_and_place_waypoints)
    # The controllers by name; `simulate` runs `controller`, `compare` runs them all.
    controllers: dict[str, ControllerConfig] = dataclasses.field(default_factory=_paper_controllers)
    controller: str = "adaptive"
    # Control period [s] (the paper's 2 kHz).
    control_period: float = 5e-4
    # Tension distribution method: "polygon" (m = n + 2), "qp" or "brute_force".
    tension_method: str = "polygon"
    # Simulated duration [s] and the period of the logs metrics are computed from [s].
    duration: float = 60.0
    logging_period: float = 1e-3
    # Integrator settings, used when plant.time_step = 0 (continuous plant).
    simulator: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6,
                                                max_step_size=5e-4))
    # Faults and disturbances injected into the run (faults.FaultConfig; all off by default).
    faults: FaultConfig = dataclasses.field(default_factory=FaultConfig)
    # Many runs of this scenario with some fields changed (`cdpr-drake sweep`; sweep.SweepConfig):
    # grid axes and/or seeded random samples over fields named by path. None: no sweep.
    sweep: Optional[SweepConfig] = None


# --- loading -----------------------------------------------------------------------------

class _Tagged(dict):
    """A YAML mapping written with a type tag (``!JointPD {...}``); ``tag`` is its name."""

    tag = ""


def _raw_yaml(label: str, text: str):
    """The YAML ``text`` as plain dicts/lists/scalars (tags kept on `_Tagged` mappings), so the
    schema check below can name the field of any mistake; ScenarioError on a syntax error."""
    import yaml  # PyYAML, a dependency of pydrake.common.yaml

    class Loader(yaml.SafeLoader):
        def construct_mapping(self, node, deep=False):
            # YAML lets a repeated key silently override the first: a scenario typo that would
            # run the wrong experiment, so it is refused (merge keys "<<" may still override)
            first = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=deep)
                if not isinstance(key, typing.Hashable):
                    continue            # SafeLoader's own check refuses it
                if key in first:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"the key {key!r} is given twice (first at line "
                        f"{first[key].line + 1}); each key once allowed", key_node.start_mark)
                first[key] = key_node.start_mark
            return super().construct_mapping(node, deep=deep)

    def tagged(loader, suffix, node):
        value = _Tagged(loader.construct_mapping(node, deep=True)
                        if isinstance(node, yaml.MappingNode) else {})
        value.tag = suffix
        return value

    Loader.add_multi_constructor("!", tagged)
    try:
        data = yaml.load(text, Loader=Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or " ".join(str(e).split())
        raise ScenarioError(f"{label}: not valid YAML{where}: {problem}") from None
    if data is not None and not isinstance(data, dict):
        raise ScenarioError(f"{label}: the top level is a {type(data).__name__} ({_short(data)}); "
                            "a mapping of scenario fields required, e.g. '{duration: 5.0}'")
    return data


def _short(value, limit: int = 60) -> str:
    text = repr(dict(value) if isinstance(value, _Tagged) else value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _schema_fields(schema) -> dict | None:
    """{field: type} of a dataclass or of a Drake-bound struct (``__fields__``); None otherwise."""
    if dataclasses.is_dataclass(schema) and isinstance(schema, type):
        return typing.get_type_hints(schema)
    fields = getattr(schema, "__fields__", None)
    if isinstance(fields, tuple) and all(hasattr(f, "name") for f in fields):
        return {f.name: f.type for f in fields}
    return None


def _check_raw(value, schema, path: str, label: str, current=None) -> None:
    """Refuses, naming the field, what `yaml_load_typed` would refuse with a message that does
    not (an unknown key, a string for a number) or would accept silently but wrongly (an
    untagged controller entry, which becomes a JointPD). ``current``: the value being overridden."""
    def refuse(allowed):
        raise ScenarioError(f"{label}: {path or 'scenario'} = {_short(value)}; {allowed}")

    origin, args = typing.get_origin(schema), typing.get_args(schema)
    fields = _schema_fields(schema)
    if fields is not None:
        if not isinstance(value, dict):
            refuse(f"a mapping of {schema.__name__} fields required ({', '.join(fields)})")
        for key, item in value.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in fields:
                close = difflib.get_close_matches(str(key), list(fields), n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise ScenarioError(f"{label}: unknown field {where!r}; {hint}allowed in "
                                    f"{path or 'the top level'}: {', '.join(fields)}")
            _check_raw(item, fields[key], where, label, getattr(current, key, None))
    elif origin is Union:
        options = [a for a in args if a is not type(None)]
        if value is None and len(options) < len(args):
            return
        if len(options) == 1:
            return _check_raw(value, options[0], path, label, current)
        if all(_schema_fields(a) is None for a in options):  # untagged, e.g. Union[float, str]
            for option in options:
                try:
                    return _check_raw(value, option, path, label, current)
                except ScenarioError:
                    pass
            refuse(f"one of {', '.join(getattr(a, '__name__', str(a)) for a in options)} required")
        names = {a.__name__: a for a in options}
        tag = getattr(value, "tag", "")
        if tag and tag not in names:
            refuse(f"the tag !{tag} is not a known type; one of {', '.join('!' + n for n in names)}")
        if not tag and current is not None and type(current) is not options[0]:
            refuse(f"an entry overriding a {type(current).__name__} needs its tag: "
                   f"!{type(current).__name__} {{...}} (untagged, it would become a {options[0].__name__})")
        return _check_raw(value, names[tag] if tag else options[0], path, label,
                          current if type(current) is (names[tag] if tag else options[0]) else None)
    elif origin is list:
        if not isinstance(value, list):
            refuse(f"a list required{' (e.g. [0.0, 1.0])' if args and args[0] is float else ''}")
        for i, item in enumerate(value):
            _check_raw(item, args[0], f"{path}[{i}]", label)
    elif origin is dict:
        if not isinstance(value, dict):
            refuse("a mapping required")
        for key, item in value.items():
            _check_raw(item, args[1], f"{path}.{key}", label,
                       current.get(key) if isinstance(current, dict) else None)
    elif schema in (float, int):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if isinstance(value, str):  # Drake's reader parses numbers PyYAML keeps as text (1e3)
            try:
                float(value)
                ok = schema is float
            except ValueError:
                pass
        if not ok:
            refuse("a number required" if schema is float else "an integer required")
    elif schema is str and not isinstance(value, str):
        refuse("a string required")
    elif schema is bool and not isinstance(value, bool):
        refuse("true or false required")


def load_scenario(filename: str | Path | None = None, *, overrides: list[str] | tuple = (),
                  validate: bool = True) -> Scenario:
    """Defaults, then ``filename``, then each YAML text of ``overrides`` (hardware_sim style).

    Mappings merge into what is below them (``{robot: {tension_max: 4000}}`` changes one field);
    lists replace (``trajectory``). Any mistake raises ScenarioError naming the file (or the
    override), the field, the value and what is allowed; with ``validate`` the result is also
    checked by `validate_scenario` (geometry, ranges, the wrench-feasible workspace).
    """
    scenario = Scenario()
    sources = ([(str(filename), Path(filename))] if filename else []) + [
        (f"--scenario-text {text!r}", text) for text in overrides]
    for label, source in sources:
        if isinstance(source, Path):
            if not source.is_file():
                raise ScenarioError(f"{label}: no such scenario file"
                                    f"{' (it is a folder)' if source.is_dir() else ''}")
            try:
                source = source.read_text()
            except (OSError, UnicodeDecodeError) as e:
                raise ScenarioError(f"{label}: cannot be read ({e})") from None
        raw = _raw_yaml(label, source)
        if raw is None:  # an empty file or text: nothing to override
            continue
        _check_raw(raw, Scenario, "", label, scenario)
        try:
            scenario = yaml_load_typed(schema=Scenario, data=source, defaults=scenario)
        except Exception as e:  # what the check above missed, in the YAML reader's words
            raise ScenarioError(f"{label}: {' '.join(str(e).split())}") from None
    if validate:
        label = str(filename) if filename else "<defaults>"
        if overrides:
            label += " with --scenario-text " + " ".join(repr(t) for t in overrides)
        validate_scenario(scenario, source=label)
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The resolved scenario as YAML (so any run can be repeated exactly)."""
    return yaml_dump_typed(scenario)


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
    from . import dynamics, kinematics, tension  # numpy math only
    from .payload import PayloadSchedule, pallet
    from .trajectory import Trajectory, Waypoint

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

    Checks: the trajectory's waypoints; the robot (cable count and geometry rank, masses,
    tension range); positive periods and duration; known controller and tension method names;
    payload timing; friction and gain vectors; and that the desired trajectory stays in the
    wrench-feasible workspace (`first_infeasible_point`). Each message names ``source``, the
    field, its value and what is allowed.
    """
    def refuse(field, value, allowed):
        raise ScenarioError(f"{source}: {field} = {value!r}; {allowed}")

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
        model = build_model(scenario)
    except ScenarioError as e:
        raise ScenarioError(f"{source}: {e}") from None
    for field in ("control_period", "duration", "logging_period"):
        value = getattr(scenario, field)
        if not (math.isfinite(value) and value > 0):
            refuse(field, value, "a positive number of seconds required")
    if not (math.isfinite(scenario.plant.time_step) and scenario.plant.time_step >= 0):
        refuse("plant.time_step", scenario.plant.time_step, "0 (continuous) or a positive step required")
    if scenario.controller not in scenario.controllers:
        refuse("controller", scenario.controller, f"one of {sorted(scenario.controllers)}")
    if scenario.tension_method not in ("polygon", "qp", "brute_force"):
        refuse("tension_method", scenario.tension_method, "one of 'polygon', 'qp', 'brute_force'")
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
    p = scenario.payload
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
        if isinstance(c, DualSpaceAdaptive):
            if c.s_x_form not in ("as_printed", "unit_consistent"):
                refuse(f"controllers.{name}.s_x_form", c.s_x_form, "'as_printed' or 'unit_consistent'")
            from .systems.adaptive import AdaptiveGains  # the controller's own checks
            try:
                AdaptiveGains(
                    gamma_dry=c.gamma_dry, gamma_viscous=c.gamma_viscous, gamma_x=tuple(c.gamma_x),
                    dry_bounds=tuple(c.dry_bounds), viscous_bounds=tuple(c.viscous_bounds),
                    lower_x=tuple(c.lower_x), upper_x=tuple(c.upper_x), lambda0=c.lambda0,
                    delta_q=c.delta_q, delta_x=c.delta_x, s_x_form=c.s_x_form).vectors(m)
            except ValueError as e:
                raise ScenarioError(f"{source}: controllers.{name}.{e}") from None
    validate_faults(scenario.faults, duration=scenario.duration, refuse=refuse)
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
    return model


def default_scenario_path() -> Path:
    """The shipped paper scenario, ``scenarios/cogiro_pick_and_place.yaml`` of the source tree."""
    return Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_pick_and_place.yaml"


def per_winch(values: list[float], m: int, field: str) -> np.ndarray:
    """One value broadcast to m winches, or m values (ScenarioError otherwise)."""
    a = np.asarray(values, dtype=float).ravel()
    if a.size == 1:
        a = np.full(m, a[0])
    if a.shape != (m,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ScenarioError(f"{field} = {list(values)!r}; one value or {m} values >= 0 required")
    return a


__all__ = ["Scenario", "ScenarioError", "load_scenario", "dump_scenario", "build_model",
           "validate_scenario", "cogiro_data_path"]
