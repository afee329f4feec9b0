"""Scenarios: everything one experiment needs, as dataclasses loaded from YAML.

Loaded with `pydrake.common.yaml.yaml_load_typed` (unknown keys are refused), layered like
Drake's hardware_sim: defaults, then a file, then text overrides. Controllers are a tagged union
(``!JointPD``, ``!DualSpaceFeedforward``, ``!DualSpaceAdaptive``), keyed by the names used on
the command line and in results (``pd``, ``feedforward``, ``adaptive``).
"""


import dataclasses
import math
from pathlib import Path
from typing import Optional, Union

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from .faults import FaultConfig, validate_faults
from .model import CdprModel, ModelError, cogiro, cogiro_data_path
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


# --- loading -----------------------------------------------------------------------------

def load_scenario(filename: str | Path | None = None, *, overrides: list[str] | tuple = (),
                  validate: bool = True) -> Scenario:
    """Defaults, then ``filename``, then each YAML text of ``overrides`` (hardware_sim style)."""
    scenario = Scenario()
    sources = ([(str(filename), Path(filename))] if filename else []) + [
        (f"--scenario-text {text!r}", text) for text in overrides]
    for label, source in sources:
        try:
            if isinstance(source, Path):
                if not source.is_file():
                    raise ScenarioError(f"{label}: no such scenario file")
                scenario = yaml_load_typed(schema=Scenario, filename=str(source), defaults=scenario)
            else:
                scenario = yaml_load_typed(schema=Scenario, data=source, defaults=scenario)
        except ScenarioError:
            raise
        except Exception as e:  # the YAML reader's own message names the key and the value
            raise ScenarioError(f"{label}: {e}") from None
    if validate:
        validate_scenario(scenario, source=str(filename) if filename else "<defaults>")
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The resolved scenario as YAML (so any run can be repeated exactly)."""
    return yaml_dump_typed(scenario)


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
            k for k in required if k not in overrides]
        if missing:
            raise ModelError(f"a custom robot needs {missing}")
        return CdprModel(exit_points=rc.exit_points, attachment_points=rc.attachment_points,
                         name=rc.name, **overrides)
    except ModelError as e:
        raise ScenarioError(f"robot: {e}") from None


def validate_scenario(scenario: Scenario, *, source: str = "<scenario>") -> CdprModel:
    """Refuses, before simulating, what cannot run; returns the robot model.

    Checks: the robot (geometry rank, masses, tension range), positive periods and duration,
    increasing waypoint times, known controller and tension method names, payload timing.
    """
    def refuse(field, value, allowed):
        raise ScenarioError(f"{source}: {field} = {value!r}; {allowed}")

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
    if not scenario.trajectory:
        refuse("trajectory", [], "at least one waypoint required")
    times = [w.time for w in scenario.trajectory]
    for i, w in enumerate(scenario.trajectory):
        if len(w.pose) != 6 or not all(math.isfinite(v) for v in w.pose):
            refuse(f"trajectory[{i}].pose", w.pose, "6 finite numbers [x y z phi theta psi] required")
        if i and not times[i] > times[i - 1]:
            refuse(f"trajectory[{i}].time", w.time, f"strictly after trajectory[{i - 1}].time = {times[i - 1]}")
    p = scenario.payload
    if not (math.isfinite(p.mass) and p.mass >= 0):
        refuse("payload.mass", p.mass, "a mass >= 0 kg required")
    if not p.transition > 0:
        refuse("payload.transition", p.transition, "a positive duration required")
    if p.mass > 0 and not p.drop_time >= p.pick_time + p.transition:
        refuse("payload.drop_time", p.drop_time, f">= pick_time + transition = {p.pick_time + p.transition}")
    for name, c in scenario.controllers.items():
        if not (c.kp >= 0 and c.kd >= 0):
            refuse(f"controllers.{name}.kp/kd", (c.kp, c.kd), "non-negative gains required")
        nominal = getattr(c, "nominal", None)
        if nominal is not None and nominal.mass is not None and not nominal.mass > 0:
            refuse(f"controllers.{name}.nominal.mass", nominal.mass, "a positive mass required")
        if isinstance(c, DualSpaceAdaptive) and c.s_x_form not in ("as_printed", "unit_consistent"):
            refuse(f"controllers.{name}.s_x_form", c.s_x_form, "'as_printed' or 'unit_consistent'")
    validate_faults(scenario.faults, duration=scenario.duration, refuse=refuse)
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
