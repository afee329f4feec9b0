"""The scenario schema: everything one experiment needs, one dataclass per block.

Each field has its default here and nowhere else; `config.loading` reads them from YAML (with
`pydrake.common.yaml.yaml_load_typed`, unknown keys refused), `config.validation` checks them
once, and `experiment.blocks` turns each block's config into its system's parameters.
Controllers are a tagged union (``!JointPDConfig``, ``!DualSpaceFeedforwardConfig``,
``!DualSpaceAdaptiveConfig``, ``!DualSpaceCompositeAdaptiveConfig``), keyed by the names used on
the command line and in results (``pd``, ``feedforward``, ``adaptive``, ``composite``). The faults (`config.faults`) and the sweep (`config.sweep`) are
sections of the same schema.
"""


# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
from typing import Optional, Union

from pydrake.systems.analysis import SimulatorConfig

from ..truth.cables import DrawingPointFriction, ElasticCables, ElasticCatenaryCables, RigidCables
from ..truth.calibration import GeometryError
from ..truth.homing import ENCODER_HOMINGS
from ..truth.tension_sensors import TensionSensors
from ..dynamics import FRICTION_MU
from ..stretch import CableStretchBelief
from ..model import CONTROL_PERIOD, per_cable_field
from ..trajectory import DROP_TIME, PICK_TIME, pick_and_place
from .faults import FaultConfig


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
    """Winch friction of eq. 10: F_v q_dot + F_s tanh(mu q_dot)."""

    # Viscous coefficient F_v [N m s / rad]: one value, or one per cable.
    viscous: list[float] = per_cable_field(0.02)
    # Dry coefficient F_s [N m]: one value, or one per cable.
    dry: list[float] = per_cable_field(2.0)
    # mu of tanh(mu q_dot) [s / rad] (the paper's 1000).
    mu: float = FRICTION_MU


@dataclasses.dataclass
class PlantConfig:
    """The simulated truth."""

    # Plant step [s]; 0 = continuous model integrated by `simulator` (see CdprPlant's docstring).
    time_step: float = CONTROL_PERIOD
    # True winch friction.
    friction: FrictionConfig = dataclasses.field(default_factory=FrictionConfig)
    # The cables: !RigidCables {} (the paper's model), !ElasticCables {axial_stiffness, damping,
    # drum_side_length, linear_mass} (`cables.ElasticCables`; needs time_step > 0) or
    # !ElasticCatenaryCables {the same} (they sag: `catenary`; needs time_step > 0).
    cables: Union[RigidCables, ElasticCables, ElasticCatenaryCables] = dataclasses.field(default_factory=RigidCables)
    # Capstan friction at the drawing points (`cables.DrawingPointFriction`); off: coefficient 0.
    drawing_point_friction: DrawingPointFriction = dataclasses.field(default_factory=DrawingPointFriction)
    # The cable force sensors behind the plant's measured_tensions (`tension_sensors.TensionSensors`).
    tension_sensors: TensionSensors = dataclasses.field(default_factory=TensionSensors)
    # The truth's exit and attachment points off the controllers' model (`calibration.GeometryError`).
    geometry_error: GeometryError = dataclasses.field(default_factory=GeometryError)
    # Where the encoders' zero is (`homing`): under_load (homed at the initial pose under its
    # static load: the readings start at its rigid angles) or unstretched (zeroed at the
    # unstretched lengths: an elastic cable's static stretch reads as an offset). Rigid cables:
    # the same. The default is the first of `homing.ENCODER_HOMINGS` (under_load).
    encoder_homing: str = ENCODER_HOMINGS[0]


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

    # Time at which P is at the pose [s].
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
    # Friction coefficients believed by the controller: one value, or one per cable.
    viscous: list[float] = per_cable_field(0.03)
    dry: list[float] = per_cable_field(1.2)
    mu: float = FRICTION_MU
    # The believed motor-side winch inertia I_m [kg m^2], fed forward as I_m q_ddot_d (eq. 10 with
    # I_m kept; `systems.feedforward`): one value, or one per cable. 0: neglected, as the paper
    # does (Section III). `cdpr-drake plan` writes the robot's (its plan assumes the motors pay it).
    motor_inertia: list[float] = per_cable_field(0.0)


@dataclasses.dataclass
class DampingConfig:
    """Active damping of the cable-motor mode from the tension sensors (`active_damping`, eq.
    D2): a shift of each motor's reference from its cable's measured tension, closed inside the
    controller's update (`systems.tension_damping`). The defaults were designed on the linearised CoGiRo of
    scenarios/cogiro_realistic.yaml with the controller's kd raised to 7 N m s/rad
    (docs/studies/damping.md)."""

    # a_t [-]: the motor's reference pays out (as a torque of r a_t per newton through the PD)
    # when its cable's tension rises above its recent level.
    tension_gain: float = 6.0
    # f_l [Hz]: the corner of that yield's high-pass (below it the PD's static stiffness holds;
    # the higher, the less of the planned motion's tension changes it yields to, and the less
    # it damps: docs/studies/damping.md).
    high_pass: float = 0.3
    # b [s]: the gain of the tension's rate (a torque of r b per N/s).
    rate_gain: float = 0.1
    # f_f [Hz]: the corner of the second-order low-pass on the tension (bounds the sensor noise
    # passed to the torque).
    bandwidth: float = 13.0
    # k_v [N m s/rad]: joint damping about the desired motor speed, as a torque beside the PD's.
    # Leave 0 and raise the controller's kd instead (7 with these gains): a torque beside the
    # PD makes the PD fight it through tensions outside [t_min, t_max] (docs/studies/damping.md).
    speed_gain: float = 0.0
    # The believed capstan friction at the drawing points (coefficient, winch directions,
    # sliding speed; `truth.cables.DrawingPointFriction`); coefficient 0: none. With the tension
    # sensors at the drum (plant.tension_sensors.at) the readings are divided by its ratio.
    drawing_point_friction: DrawingPointFriction = dataclasses.field(default_factory=DrawingPointFriction)
    # What the yield answers (`DAMPING_YIELDS`): tension, each cable's tension (eq. D2); unexplained,
    # its tension less the stretch-aware reference's model tension (t_m of eq. S8: the desired
    # wrench of the initial estimates and the told payload, the distribution's internal
    # tensions; eq. D9 of docs/studies/damping.md; needs the entry's elasticity).
    yield_to: str = "tension"


#: The values of `DampingConfig.yield_to`.
DAMPING_YIELDS = ("tension", "unexplained")

#: The joint PD gains of Section V-C, the defaults of every controller entry: K_p [N m / rad]
#: and K_d [N m s / rad] per motor.
PAPER_KP = 30.0
PAPER_KD = 1.0


@dataclasses.dataclass
class JointPDConfig:
    """Joint PD, no feedforward (Table I, first column)."""

    # K_p [N m / rad] and K_d [N m s / rad] per motor (Section V-C).
    kp: float = PAPER_KP
    kd: float = PAPER_KD


@dataclasses.dataclass
class DualSpaceFeedforwardConfig:
    """Dual-space feedforward, Fig. 3 (Table I, second column)."""

    # K_p [N m / rad] and K_d [N m s / rad] per motor of the joint PD (Section V-C).
    kp: float = PAPER_KP
    kd: float = PAPER_KD
    # The nominal model of the feedforward terms.
    nominal: NominalConfig = dataclasses.field(default_factory=NominalConfig)
    # Active damping from the tension sensors (a DampingConfig); None (default): none.
    damping: Optional[DampingConfig] = None


@dataclasses.dataclass
class DualSpaceAdaptiveConfig:
    """Dual-space adaptive, Fig. 4 (Table I, third column); defaults from Table II.

    The 26 estimates (m = 8) are theta = [theta_q (2m); theta_x (10)], theta_q = [f_s1..f_sm,
    f_v1..f_vm] (eq. 17) and theta_x = [m, mu, mv, mw, h_xx, h_yy, h_zz, h_xy, h_xz, h_yz]
    (eq. 23, base frame). Table II's vectors map onto them in that order: Gamma_q = {0.5 (x m,
    dry), 1e-4 (x m, viscous)}, a_q = 0, b_q = {5 (x m, dry [N m]), 0.03 (x m, viscous
    [N m s/rad])}; Gamma_x = {120 (m), 10, 10, 10 (m d), 1e3 (x 6, H)}, a_x = {0, -250, -250,
    -250, -150 (x 6)}, b_x = {600, 250, 250, 50, 150 (x 6)}; a group's value is broadcast over
    its m winches (`config.validation.adaptation_vectors`).

    ``s_x_form`` (`dynamics.S_X_FORMS`): the default is the unit-consistent form: with Table
    II's gains it reproduces the paper's Fig. 9-10 behaviour (the error rises at the pick while
    the mass estimate climbs over ~2 s), whereas the printed form adapts ~44x faster and
    overshoots (see the README's Table I).
    """

    # K_p [N m / rad] and K_d [N m s / rad] per motor of the joint PD (Section V-C).
    kp: float = PAPER_KP
    kd: float = PAPER_KD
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
    # lambda_0 [1/s] of lambda = lambda_0 / (1 + |e_q|), the reference velocities' gain (Section IV).
    lambda0: float = 10.0
    # Boundary layers delta_q, delta_x of the smooth projection (eq. 19, 31; Table II).
    delta_q: float = 0.001
    delta_x: float = 0.1
    # "as_printed" (s_x = J^+ s_q, the text) or "unit_consistent" (s_x = J^+ R s_q).
    s_x_form: str = "unit_consistent"
    # What the controller believes about its cables' stretch (`stretch.CableStretchBelief`: EA,
    # drum-side length, homing): stretch-aware forward kinematics and references; None: rigid.
    elasticity: Optional[CableStretchBelief] = None
    # Active damping from the tension sensors (a DampingConfig); None (default): none.
    damping: Optional[DampingConfig] = None


@dataclasses.dataclass
class DrawingPointFrictionEstimateConfig:
    """The composite controller's estimate of the capstan friction at the drawing points (one
    mu shared by all; `systems.composite.CapstanEstimate`, docs/theory/prediction_error.md,
    "The capstan")."""

    # Where the tension sensors sit, "drum" or "platform": must be plant.tension_sensors.at.
    sensors_at: str = "drum"
    # Adaptation gain Gamma_mu of the prediction term (mu is not in the tracking term).
    gamma: float = 2e-3
    # Projection bounds [a, b] of mu: a >= 0 (a capstan only dissipates); 0.5, about dry steel
    # sliding on steel (assumed: no drawing point rubs harder), so an estimate on b means a wrong model.
    bounds: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.5])
    # Boundary layer delta of the smooth projection (mu stays in [a - delta, b + delta]).
    delta: float = 0.01
    # Initial estimate: frictionless drawing points (the 26-parameter model's belief).
    initial: float = 0.0
    # The believed unit directions from each drawing point toward its winch (one or one per cable).
    winch_directions: list[list[float]] = dataclasses.field(default_factory=lambda: [[0.0, 0.0, -1.0]])
    # v0 [m/s] of the smooth sign sigma = tanh(r q_dot / v0) of the sliding; default the plant's
    # (`cables.DrawingPointFriction.sliding_speed`, 1 mm/s).
    sliding_speed: float = DrawingPointFriction.sliding_speed
    # The joint feedforward also pays the capstan loss (tau_ff += R (t_drum - t) at mu_hat and the
    # desired speeds); false: mu is only estimated.
    compensate: bool = True


@dataclasses.dataclass
class DualSpaceCompositeAdaptiveConfig(DualSpaceAdaptiveConfig):
    """Dual-space adaptive with composite adaptation from the cable-tension sensors (beyond the
    paper; `systems.composite`, `prediction_error`): the adaptive controller's fields (the same
    26 estimates, PD, projection, Table II's gains), and the prediction term's settings."""

    # Weight kappa of the prediction term: theta_dot = Proj(Gamma (Y^T s + kappa Y_f^T eps));
    # 0 = the adaptive law. The mass error of a static hold decays at Gamma_m kappa g^2 [1/s].
    kappa: float = 2e-3
    # Bandwidth a [rad/s] of the low-pass H(s) = a / (s + a) on both sides of the prediction.
    bandwidth: float = 30.0
    # The capstan friction at the drawing points as a 27th estimate mu (beyond the 26 of eq. 17,
    # 23): a DrawingPointFrictionEstimateConfig; None (default): not estimated.
    drawing_point_friction: Optional[DrawingPointFrictionEstimateConfig] = None


# The composite entry before its base class: the YAML writer tags a value with the first
# alternative it is an instance of.
ControllerConfig = Union[JointPDConfig, DualSpaceFeedforwardConfig, DualSpaceCompositeAdaptiveConfig,
                         DualSpaceAdaptiveConfig]
#: Controller tags of earlier scenario files -> the tag that replaces each (refused, naming it).
RENAMED_TAGS = {"JointPD": "JointPDConfig", "DualSpaceFeedforward": "DualSpaceFeedforwardConfig",
                "DualSpaceAdaptive": "DualSpaceAdaptiveConfig"}


def _paper_controllers():
    return {"pd": JointPDConfig(), "feedforward": DualSpaceFeedforwardConfig(), "adaptive": DualSpaceAdaptiveConfig()}


@dataclasses.dataclass
class Distribution:
    """One random parameter's distribution: set exactly one field."""

    # [low, high]: uniform on the interval.
    uniform: Optional[list[float]] = None
    # [mean, standard deviation]: Gaussian.
    normal: Optional[list[float]] = None
    # [low, high] with 0 < low: uniform in log(value) (gains, masses over decades).
    log_uniform: Optional[list[float]] = None
    # Equally likely values (numbers or names, e.g. controller names).
    choice: list[Union[float, str]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class RandomConfig:
    """Monte Carlo samples, drawn once and used at every grid point."""

    # Number of draws (0: no random parameters).
    samples: int = 0
    # Seed of the draws: the same seed gives the same runs (and run ids) everywhere.
    seed: int = 0
    # Scenario field path -> its distribution.
    parameters: dict[str, Distribution] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SweepConfig:
    """A sweep over scenario fields named by path (``payload.mass``, ``payload.com[0]``,
    ``plant.friction.dry``, ``controllers.adaptive.nominal.dry``, ``controller``)."""

    # Grid axes: path -> values (numbers or names); the runs are their Cartesian product.
    grid: dict[str, list[Union[float, str]]] = dataclasses.field(default_factory=dict)
    # More grid axes, whose values are whole lists (e.g. payload.com: [[0, 0, -0.3], ...]).
    vectors: dict[str, list[list[float]]] = dataclasses.field(default_factory=dict)
    # Random samples (at every grid point).
    random: RandomConfig = dataclasses.field(default_factory=RandomConfig)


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
    control_period: float = CONTROL_PERIOD
    # Tension distribution method: "polygon" (m = n + 2), "qp" or "brute_force".
    tension_method: str = "polygon"
    # Simulated duration [s] and the period of the logs metrics are computed from [s].
    duration: float = 60.0
    logging_period: float = 1e-3
    # Integrator settings, used when plant.time_step = 0 (continuous plant).
    simulator: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6,
                                                max_step_size=5e-4))
    # Faults and disturbances injected into the run (config.faults.FaultConfig; all off by default).
    faults: FaultConfig = dataclasses.field(default_factory=FaultConfig)
    # Many runs of this scenario with some fields changed (`cdpr-drake sweep`; config.sweep.SweepConfig):
    # grid axes and/or seeded random samples over fields named by path. None: no sweep.
    sweep: Optional[SweepConfig] = None
