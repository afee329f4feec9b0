"""Layouts: the rows of every stacked vector the blocks exchange, defined once.

A `Layout` is the ordered parts (name, size) of one vector: the plant's one state group
(`plant_layout`), a controller's one state group (`controller_layout`), the trajectory's
``desired`` output (`desired_layout`) and a controller's stacked input (`measured_layout`).
The systems split, stack and export ports by these layouts; the compiled kernels read the
same rows through an int64 array of part starts (`Layout.offsets`), passed in as data (numba
freezes module globals at compile time, so a literal row number there would silently outlive
a change of layout). Each kernel reads the parts named in one tuple below (``*_FIELDS``): entry
k of its offsets array is the first row of part ``FIELDS[k]``, and the kernels index that
array with the ``*_FIELDS.index`` constants, never with a row number.

The rule: a vector with named rows has its layout here, and nothing else knows its row
numbers. A new block (an elastic plant, another controller) extends a layout with its own parts
(`Layout.extended`) and names the parts its kernels read in a tuple of its own.
"""

from __future__ import annotations

import numpy as np

class Layout:
    """The ordered parts (name, size) of a stacked vector."""

    def __init__(self, parts):
        self.parts = tuple((str(name), int(size)) for name, size in parts)
        names = [name for name, _ in self.parts]
        if len(set(names)) != len(names):
            repeated = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"layout parts: {repeated} given twice; each name once required")
        if any(size < 0 for _, size in self.parts):
            raise ValueError(f"layout parts: {self.parts} given; sizes >= 0 required")
        self.rows = {}
        start = 0
        for name, size in self.parts:
            self.rows[name] = slice(start, start + size)
            start += size
        self.size = start

    @property
    def names(self) -> tuple:
        return tuple(name for name, _ in self.parts)

    @property
    def sizes(self) -> list:
        return [size for _, size in self.parts]

    def extended(self, *parts) -> "Layout":
        """This layout with ``parts`` (name, size) appended."""
        return Layout(self.parts + tuple(parts))

    def reordered(self, names) -> "Layout":
        """The same parts in the order ``names`` (all of them)."""
        sizes = dict(self.parts)
        if sorted(names) != sorted(sizes):
            raise ValueError(f"reordered: {list(names)} given; a permutation of {list(sizes)} required")
        return Layout((name, sizes[name]) for name in names)

    def starts(self, *names) -> tuple:
        """The first row of each part named, in that order: index constants bound by name."""
        return tuple(self.rows[name].start for name in names)

    def offsets(self, fields) -> np.ndarray:
        """The first row of each part named in ``fields``, in that order (int64): the array a
        kernel reading those parts takes."""
        missing = [name for name in fields if name not in self.rows]
        if missing:
            raise ValueError(f"layout: no part {missing}; parts {list(self.rows)}")
        return np.array([self.rows[name].start for name in fields], dtype=np.int64)

    def stack(self, **values) -> np.ndarray:
        """The vector from its parts by name (missing parts are 0)."""
        out = np.zeros(self.size)
        for name, value in values.items():
            if name not in self.rows:
                raise ValueError(f"{name}: not a part of this layout; one of {list(self.rows)} allowed")
            out[self.rows[name]] = value
        return out

    def columns(self, num_rows: int, **values) -> np.ndarray:
        """The (num_rows, size) float64 array whose columns of part ``name`` hold ``values[name]``
        (a vector of num_rows for a one-column part, else (num_rows, part size)): every part given,
        each exactly once."""
        if sorted(values) != sorted(self.rows):
            raise ValueError(f"columns: {sorted(values)} given; exactly the parts {list(self.rows)} required")
        out = np.empty((int(num_rows), self.size))
        for name, rows in self.rows.items():
            block = np.asarray(values[name], dtype=float)
            width = rows.stop - rows.start
            if block.shape not in ((num_rows, width),) + (((num_rows,),) if width == 1 else ()):
                raise ValueError(f"columns: {name} has shape {block.shape}; {num_rows} rows of {width} required")
            out[:, rows] = block.reshape(num_rows, width)
        return np.ascontiguousarray(out)

    def split(self, vector) -> dict:
        """name -> its rows of ``vector`` (views)."""
        return {name: vector[rows] for name, rows in self.rows.items()}

    def __eq__(self, other):
        return isinstance(other, Layout) and self.parts == other.parts

    def __hash__(self):
        return hash(self.parts)

    def __repr__(self):
        return f"Layout({list(self.parts)})"


# --- the platform's state x and the plant's one state group ------------------------------------------------------------------

#: The platform's state x: position p (3), attitude quaternion [w x y z] (4), p_dot (3),
#: omega (3, base frame); a rigid body's state, the same for every plant (the compiled plant
#: kernels index x in this fixed order).
PLATFORM_STATE = Layout((("position", 3), ("quaternion", 4), ("velocity", 3), ("omega", 3)))
PLATFORM_STATE_SIZE = PLATFORM_STATE.size
#: The twist [p_dot; omega] in x: the velocity rows, then omega's.
PLATFORM_TWIST = slice(PLATFORM_STATE.rows["velocity"].start, PLATFORM_STATE.rows["omega"].stop)

#: Parts of the plant's state group the plant step kernels read and write.
PLANT_FIELDS = ("state", "tensions", "motor_angles", "motor_speeds", "pose", "twist", "slack_cables",
                "drum_tensions", "measured_tensions")
PLANT_STATE, PLANT_TENSIONS, PLANT_MOTOR_ANGLES, PLANT_MOTOR_SPEEDS, PLANT_POSE, PLANT_TWIST, \
    PLANT_SLACK, PLANT_DRUM_TENSIONS, PLANT_MEASURED_TENSIONS = (PLANT_FIELDS.index(name) for name in PLANT_FIELDS)
#: The elastic-cable plant's kernels read these too (`cables`): q and q_dot are then state.
ELASTIC_FIELDS = PLANT_FIELDS + ("cable_stretch",)
PLANT_CABLE_STRETCH = ELASTIC_FIELDS.index("cable_stretch")
#: The catenary plant's kernels read these too (`truth.catenary`): each cable's last solution
#: (H, V) at A, Newton's warm start, and the solver's running counts (iterations, the most in
#: one solve, failures).
CATENARY_FIELDS = ELASTIC_FIELDS + ("catenary_solution", "solver_iterations", "solver_max_iterations",
                                    "solver_failures")
PLANT_CATENARY, PLANT_SOLVER_ITERATIONS, PLANT_SOLVER_MAX_ITERATIONS, PLANT_SOLVER_FAILURES = (
    CATENARY_FIELDS.index(name) for name in CATENARY_FIELDS[len(ELASTIC_FIELDS):])


def plant_layout(num_cables: int) -> Layout:
    """The discrete rigid-cable plant's one state group: its output ports in their order (each
    part is the port of the same name), the state x last: the outputs are written with x."""
    m = int(num_cables)
    return Layout((("motor_angles", m), ("motor_speeds", m), ("pose", 6), ("twist", 6),
                   ("tensions", m), ("slack_cables", 1), ("drum_tensions", m), ("measured_tensions", m),
                   ("state", PLATFORM_STATE_SIZE)))


def elastic_plant_layout(num_cables: int) -> Layout:
    """The elastic-cable plant's one state group (`cables`): the rigid plant's parts, where
    ``motor_angles`` and ``motor_speeds`` are integrated state, and ``cable_stretch``."""
    return plant_layout(num_cables).extended(("cable_stretch", int(num_cables)))


def catenary_plant_layout(num_cables: int) -> Layout:
    """The catenary plant's one state group (`truth.catenary`): the elastic plant's parts, then
    ``catenary_solution`` (m x (H, V)) and the solver's counts, each a port too."""
    m = int(num_cables)
    return elastic_plant_layout(m).extended(("catenary_solution", 2 * m), ("solver_iterations", 1),
                                            ("solver_max_iterations", 1), ("solver_failures", 1))


# --- the plants' scalar settings ---------------------------------------------------------------

#: The plant kernels' scalar settings (packed by `Layout.stack`, indexed with ``PS_*``): g, the
#: step h (0: continuous), the capstan's v0, the rigid plant's slack tolerance, theta_platform.
PLANT_SETTINGS = Layout((("gravity", 1), ("time_step", 1), ("sliding_speed", 1), ("slack_tolerance", 1),
                         ("theta_platform", 10)))
PS_GRAVITY, PS_TIME_STEP, PS_SLIDING_SPEED, PS_SLACK_TOLERANCE, PS_THETA = PLANT_SETTINGS.starts(
    "gravity", "time_step", "sliding_speed", "slack_tolerance", "theta_platform")


# --- the per-cable constants of the compiled plants and controllers -----------------------------

#: The columns of the per-cable constants (one row a cable) that each compiled block takes as
#: one float64 array, packed by `Layout.columns`: a head every block shares (attachment point b
#: and exit point a, the cable length at q = 0 (the rigid chord l0; the elastic plant's unstretched
#: L0 = l0 + d), the winch ratio r and 1 / r), then the block's own:
#: the controllers' PD gains; the plants' motor inertia and drawing-point capstan (`capstan_into`:
#: the winch direction w (3) and mu); the elastic plant's axial stiffness EA, damping ratio and
#: drum-side length too (`cables`). The kernels index the columns with the ``COL_*`` constants.
CABLE_HEAD = (("b", 3), ("a", 3), ("l0", 1), ("r", 1), ("inv_r", 1))
#: A drawing point's capstan columns (`truth.cables.DrawingPointFriction.columns`): w toward the winch, mu.
CAPSTAN_COLUMNS = Layout((("winch_direction", 3), ("coefficient", 1)))
CAPSTAN_W, CAPSTAN_MU = CAPSTAN_COLUMNS.starts("winch_direction", "coefficient")
CAPSTAN_COLUMNS_SIZE = CAPSTAN_COLUMNS.size
CONTROLLER_CABLES = Layout(CABLE_HEAD + (("kp", 1), ("kd", 1)))
RIGID_CABLES = Layout(CABLE_HEAD + (("motor_inertia", 1), ("capstan", CAPSTAN_COLUMNS.size)))
ELASTIC_CABLES = Layout(CABLE_HEAD + (("motor_inertia", 1), ("EA", 1), ("damping", 1),
                                      ("drum_side_length", 1), ("capstan", CAPSTAN_COLUMNS.size)))
COL_B, COL_A, COL_L0, COL_R, COL_INV_R = (ELASTIC_CABLES.rows[name].start for name, _ in CABLE_HEAD)
COL_KP, COL_KD = CONTROLLER_CABLES.rows["kp"].start, CONTROLLER_CABLES.rows["kd"].start
COL_MOTOR_INERTIA = ELASTIC_CABLES.rows["motor_inertia"].start      # the same in RIGID_CABLES
COL_RIGID_CAPSTAN = RIGID_CABLES.rows["capstan"].start
COL_EA, COL_DAMPING, COL_DRUM_SIDE, COL_ELASTIC_CAPSTAN = (
    ELASTIC_CABLES.rows[name].start for name in ("EA", "damping", "drum_side_length", "capstan"))
#: The catenary plant's constants add each cable's weight per unstretched length w = rho g [N/m].
CATENARY_CABLES = ELASTIC_CABLES.extended(("weight", 1))
COL_WEIGHT = CATENARY_CABLES.rows["weight"].start

#: The rows (of m) of the elastic plants' per-cable forces (`truth.cables.elastic_cables_into`):
#: t, t_drum, the stretch, k = dt/dl, c = dt/ds_dot, dt/dq, the capstan ratio and its slope.
CABLE_FORCES = Layout((("tension", 1), ("drum_tension", 1), ("stretch", 1), ("stiffness", 1), ("damping", 1),
                       ("winding_slope", 1), ("capstan_ratio", 1), ("capstan_slope", 1)))
(CF_TENSION, CF_DRUM_TENSION, CF_STRETCH, CF_STIFFNESS, CF_DAMPING, CF_WINDING_SLOPE, CF_RATIO,
 CF_RATIO_SLOPE) = CABLE_FORCES.starts("tension", "drum_tension", "stretch", "stiffness", "damping", "winding_slope",
                                       "capstan_ratio", "capstan_slope")
CABLE_FORCES_SIZE = CABLE_FORCES.size

#: `truth.catenary.span_into`'s output: Irvine's projections (X, Z) of a span, their derivatives
#: in (H, V, L_s) (dX/dV = dZ/dH), T_A, T_B and the integral of T over the unstretched arc.
SPAN = Layout((("X", 1), ("Z", 1), ("dX_dH", 1), ("dX_dV", 1), ("dZ_dV", 1), ("dX_dL", 1), ("dZ_dL", 1),
               ("T_A", 1), ("T_B", 1), ("tension_integral", 1)))
(SPAN_X, SPAN_Z, SPAN_DX_DH, SPAN_DX_DV, SPAN_DZ_DV, SPAN_DX_DL, SPAN_DZ_DL, SPAN_T_A, SPAN_T_B,
 SPAN_TENSION_INTEGRAL) = (SPAN.rows[name].start for name in SPAN.names)
SPAN_SIZE = SPAN.size
#: One cable's row of `truth.catenary.end_forces_into` (and of the plant's per-cable work): the
#: force on the platform at B and its stiffness dF_B/dB (3 x 3, row-major) and dF_B/dL, the
#: tensions at A and B with their gradients in B and L, the unit tangents at A and B (into the
#: cable), the stretched arc and unstretched length of the span; then the plant's: the damped
#: force on the platform and winch tension, and whether each end is taut (1) or held at 0 by the
#: damper (0).
CATENARY_END = Layout((("force", 3), ("stiffness", 9), ("length_stiffness", 3), ("tension_a", 1),
                       ("tension_a_position", 3), ("tension_a_length", 1), ("tension_b", 1),
                       ("tension_b_position", 3), ("tension_b_length", 1), ("tangent_a", 3), ("tangent_b", 3),
                       ("arc_length", 1), ("span_length", 1), ("platform_force", 3), ("winch_tension", 1),
                       ("active_b", 1), ("active_a", 1)))
(CE_FORCE, CE_STIFFNESS, CE_LENGTH_STIFFNESS, CE_TENSION_A, CE_TENSION_A_POSITION, CE_TENSION_A_LENGTH,
 CE_TENSION_B, CE_TENSION_B_POSITION, CE_TENSION_B_LENGTH, CE_TANGENT_A, CE_TANGENT_B, CE_ARC, CE_SPAN,
 CE_PLATFORM_FORCE, CE_WINCH_TENSION, CE_ACTIVE_B, CE_ACTIVE_A) = (CATENARY_END.rows[name].start
                                                                   for name in CATENARY_END.names)
CATENARY_END_SIZE = CATENARY_END.size
#: The tension damping's (`systems.tension_damping`): the head, the PD's K_p and the believed
#: capstan.
DAMPING_CABLES = Layout(CABLE_HEAD + (("kp", 1), ("capstan", CAPSTAN_COLUMNS.size)))
COL_DAMPING_KP, COL_DAMPING_CAPSTAN = DAMPING_CABLES.rows["kp"].start, DAMPING_CABLES.rows["capstan"].start


# --- the trajectory's ``desired`` vector ----------------------------------------------------------

#: Parts of ``desired``: x_d, x_dot_d, x_ddot_d, q_d, q_dot_d.
DESIRED_FIELDS = ("pose_desired", "twist_desired", "accel_desired", "q_desired", "qdot_desired")
DESIRED_POSE, DESIRED_TWIST, DESIRED_ACCEL, DESIRED_Q, DESIRED_QDOT = \
    (DESIRED_FIELDS.index(name) for name in DESIRED_FIELDS)


def desired_layout(num_cables: int) -> Layout:
    """The ``desired`` output of `systems.trajectory_source.TrajectorySource`."""
    m = int(num_cables)
    return Layout((("pose_desired", 6), ("twist_desired", 6), ("accel_desired", 6),
                   ("q_desired", m), ("qdot_desired", m)))


# --- a controller's stacked input and its one state group ------------------------------------------

#: Parts of a controller's stacked input the fused updates read: the encoders, then ``desired``.
MEASURED_FIELDS = ("motor_angles", "motor_speeds") + DESIRED_FIELDS
MEASURED_Q, MEASURED_QDOT, MEASURED_POSE_D, MEASURED_TWIST_D, MEASURED_ACCEL_D, MEASURED_Q_D, \
    MEASURED_QDOT_D = (MEASURED_FIELDS.index(name) for name in MEASURED_FIELDS)

#: The input ports of every controller, in the order its Multiplexer stacks them.
CONTROLLER_INPUTS = ("motor_angles", "motor_speeds", "desired")


def measured_layout(num_cables: int, desired: Layout | None = None) -> Layout:
    """A controller's stacked input [q; q_dot; desired] (``desired``: its layout, default
    `desired_layout`)."""
    m = int(num_cables)
    desired = desired_layout(m) if desired is None else desired
    return Layout((("motor_angles", m), ("motor_speeds", m)) + desired.parts)


#: A damped controller's (`systems.tension_damping`): the parts of its stacked input the
#: damping kernel reads, and the parts of its state group it writes: the held torque, the held
#: shift of the desired motor angles (added to the trajectory's before the law reads them),
#: each cable's filter state.
DAMPING_READS = ("measured_tensions", "motor_speeds", "qdot_desired", "pose_desired", "q_desired")
DR_TENSIONS, DR_QDOT, DR_QDOT_D, DR_POSE_D, DR_Q_D = (DAMPING_READS.index(name) for name in DAMPING_READS)
DAMPING_FIELDS = ("damping_torque", "reference_shift", "damping_filter")
#: The stretch-aware law's parts eq. D9 reads (after `DAMPING_FIELDS` in the kernel's rows).
DAMPING_STRETCH_READS = ("model_tensions", "stretch_started")
D_TORQUE, D_SHIFT, D_FILTER, D_MODEL_TENSIONS, D_STARTED = (
    (DAMPING_FIELDS + DAMPING_STRETCH_READS).index(name) for name in DAMPING_FIELDS + DAMPING_STRETCH_READS)
#: The damping kernel's scalar settings (``DS_*``): the speed gain k_v of eq. D2, the believed
#: capstan's sliding speed v0, the sensors at the drum (1: eq. D4) or not (0), the yield to the
#: unexplained tension (1: eq. D9) or to the tension (0).
DAMPING_SETTINGS = Layout((("speed_gain", 1), ("sliding_speed", 1), ("at_drum", 1), ("unexplained", 1)))
DS_SPEED_GAIN, DS_SLIDING_SPEED, DS_AT_DRUM, DS_UNEXPLAINED = DAMPING_SETTINGS.starts(
    "speed_gain", "sliding_speed", "at_drum", "unexplained")


def damping_parts(num_cables: int, filter_order: int) -> tuple:
    """The parts `DAMPING_FIELDS` a damped controller adds to its state group: held torque (m),
    reference shift (m), filter (m x filter_order)."""
    m = int(num_cables)
    return (("damping_torque", m), ("reference_shift", m), ("damping_filter", m * int(filter_order)))


#: Parts of every controller's state group the fused updates read and write: the held outputs,
#: then the sample before's pose estimate (the forward kinematics' warm start).
CONTROLLER_FIELDS = ("wrench_command", "joint_feedforward", "pose_estimate", "fk_failures",
                     "pose_before")
CTRL_WRENCH, CTRL_FEEDFORWARD, CTRL_POSE, CTRL_FK_FAILURES, CTRL_POSE_BEFORE = \
    (CONTROLLER_FIELDS.index(name) for name in CONTROLLER_FIELDS)
#: The adaptive controller's state adds its estimates theta (2m + 10).
ADAPTIVE_FIELDS = CONTROLLER_FIELDS + ("parameter_estimates",)
CTRL_ESTIMATES = ADAPTIVE_FIELDS.index("parameter_estimates")
#: Rows of the controller state that are not output ports.
CONTROLLER_INTERNAL = ("pose_before",)


def controller_layout(num_cables: int, extra=()) -> Layout:
    """A controller's one state group: `CONTROLLER_FIELDS`, then the controller's own parts
    ``extra`` (name, size)."""
    m = int(num_cables)
    return Layout((("wrench_command", 6), ("joint_feedforward", m), ("pose_estimate", 6),
                   ("fk_failures", 1), ("pose_before", 6)) + tuple(extra))


# --- the adaptive controllers' estimates theta -----------------------------------------------------

#: The platform's part theta_x of the estimates, its body parameters (eq. 23, the order of
#: `dynamics.body_parameters`): the mass m, the first moment m d (3) and h of the inertia I_P (6).
BODY_PARAMETERS = (("mass", 1), ("first_moment", 3), ("inertia", 6))


#: theta's parts in order, (name, rows per cable a, fixed rows b): a m + b rows with m cables;
#: the optional capstan estimate last, so that the others' rows do not depend on it.
THETA_PARTS = ((("dry_friction", 1, 0), ("viscous_friction", 1, 0))
               + tuple((name, 0, size) for name, size in BODY_PARAMETERS)
               + (("capstan_friction", 0, 1),))


def theta_layout(num_cables: int, capstan: bool = False) -> Layout:
    """The adaptive controllers' estimates theta (eq. 17, 23): the winches' dry and viscous
    friction (eq. 15), theta_x and, with ``capstan`` (`systems.composite.CapstanEstimate`), mu."""
    m = int(num_cables)
    return Layout((name, per_cable * m + fixed) for name, per_cable, fixed in THETA_PARTS
                  if capstan or name != "capstan_friction")


def _theta_start(name: str) -> tuple:
    """The first row of theta's part ``name`` as (rows per cable, fixed rows), `THETA_PARTS`'."""
    before = THETA_PARTS[:[part[0] for part in THETA_PARTS].index(name)]
    return sum(part[1] for part in before), sum(part[2] for part in before)


#: The first rows (a, b) of theta's parts for the kernels (`_kernels.theta_row`); theta_x's 10 in order.
TH_DRY, TH_VISCOUS, TH_BODY, TH_CAPSTAN = (_theta_start(name) for name in (
    "dry_friction", "viscous_friction", BODY_PARAMETERS[0][0], "capstan_friction"))


def body_rows(theta: Layout) -> slice:
    """The rows of theta_x (10) in the estimates' layout ``theta`` (`theta_layout`)."""
    return slice(theta.rows[BODY_PARAMETERS[0][0]].start, theta.rows[BODY_PARAMETERS[-1][0]].stop)


def theta_vector(theta: Layout, dry, viscous, body, **others) -> np.ndarray:
    """A vector of the estimates' layout ``theta`` (`theta_layout`) from its parts: the dry and
    viscous friction (m each), theta_x (10, eq. 23) and ``others`` by name (``capstan_friction``)."""
    out = theta.stack(dry_friction=dry, viscous_friction=viscous, **others)
    out[body_rows(theta)] = body
    return out


#: The adaptive law's scalar settings (`systems.adaptive`; indexed with ``AS_*``): lambda0 of
#: eq. 18, mu of the dry friction tanh(mu q_dot), g, s_x unit-consistent (1) or as printed (0), T.
ADAPTIVE_SETTINGS = Layout((("lambda0", 1), ("friction_mu", 1), ("gravity", 1), ("unit_consistent", 1),
                            ("period", 1)))
AS_LAMBDA0, AS_MU, AS_GRAVITY, AS_UNIT_CONSISTENT, AS_PERIOD = ADAPTIVE_SETTINGS.starts(
    "lambda0", "friction_mu", "gravity", "unit_consistent", "period")


# --- composite adaptation (`systems.composite`, `prediction_error`) ---------------------------------

#: The prediction state of composite adaptation, in order: a started flag; the last sample's
#: x_dot, q_dot and held outputs f, tau_ff; the filters H[x_dot], H[Y_x(x_dot, 0)] (6 x 10,
#: row-major), H[W t], H[u], H[P Y_q] (6 x 2m, row-major); the last errors [eps_q; eps_x].
PREDICTION_FIELDS = ("prediction_started", "twist_before", "qdot_before", "wrench_before",
                     "feedforward_before", "filtered_twist", "filtered_regressor",
                     "filtered_wrench", "filtered_motor_wrench", "filtered_friction_regressor",
                     "prediction_error")
(Z_STARTED, Z_TWIST_BEFORE, Z_QDOT_BEFORE, Z_WRENCH_BEFORE, Z_FEEDFORWARD_BEFORE,
 Z_FILTERED_TWIST, Z_FILTERED_REGRESSOR, Z_FILTERED_WRENCH, Z_FILTERED_MOTOR_WRENCH,
 Z_FILTERED_FRICTION_REGRESSOR, Z_ERROR) = (PREDICTION_FIELDS.index(name) for name in PREDICTION_FIELDS)
#: The composite controller's stacked input adds the cable-tension sensors' readings.
COMPOSITE_INPUT_FIELDS = MEASURED_FIELDS + ("measured_tensions",)
MEASURED_TENSIONS = COMPOSITE_INPUT_FIELDS.index("measured_tensions")


def composite_settings(num_cables: int) -> Layout:
    """The composite law's settings (indexed with ``CS_*``): kappa, the filter's beta = exp(-a T)
    and rate (1 - beta) / T (`prediction_error.filter_coefficients`), the motor inertias I_m."""
    return Layout((("kappa", 1), ("beta", 1), ("rate", 1), ("motor_inertia", int(num_cables))))


#: (I_m, of m rows, last: the scalars' rows are the same for every m.)
CS_KAPPA, CS_BETA, CS_RATE, CS_MOTOR_INERTIA = composite_settings(1).starts("kappa", "beta", "rate", "motor_inertia")
#: The capstan estimate's settings (`systems.composite.CapstanEstimate`; ``CP_*``): the sign s
#: of its term (`_composite_kernels.CAPSTAN_OFF`: none), the sliding speed v0, compensate (1).
CAPSTAN_SETTINGS = Layout((("sign", 1), ("sliding_speed", 1), ("compensate", 1)))
CP_SIGN, CP_SLIDING_SPEED, CP_COMPENSATE = CAPSTAN_SETTINGS.starts("sign", "sliding_speed", "compensate")


def prediction_parts(num_cables: int) -> tuple:
    """(name, size) of the prediction state's parts, in the order of `PREDICTION_FIELDS`."""
    m = int(num_cables)
    return tuple(zip(PREDICTION_FIELDS, (1, 6, m, 6, m, 6, 60, 6, 6, 12 * m, 12)))


#: With the drawing-point friction estimated (docs/theory/prediction_error.md, "The capstan"), the prediction
#: state adds the filtered capstan wrench H[g(mu_hat)] and its regressor column H[dg / d mu].
CAPSTAN_FIELDS = ("filtered_capstan_wrench", "filtered_capstan_regressor")
Z_CAPSTAN_WRENCH, Z_CAPSTAN_REGRESSOR = (CAPSTAN_FIELDS.index(name) for name in CAPSTAN_FIELDS)
CAPSTAN_PARTS = tuple((name, 6) for name in CAPSTAN_FIELDS)


# --- stretch-aware kinematics (`stretch`, the adaptive controllers' ``elasticity``) -----------------

#: The believed per-cable constants of the stretch model (`stretch`): the rope's axial stiffness
#: EA, the drum-side length d and the believed drawing point's capstan (`CAPSTAN_COLUMNS`; mu 0:
#: the readings are the platform-side tensions), one row a cable.
STRETCH_CABLES = Layout((("EA", 1), ("drum_side_length", 1), ("capstan", CAPSTAN_COLUMNS.size)))
COL_BELIEVED_EA, COL_BELIEVED_DRUM_SIDE, COL_BELIEVED_CAPSTAN = (STRETCH_CABLES.rows[name].start
                                                                 for name in ("EA", "drum_side_length", "capstan"))
#: The stretch-aware controller's stacked input adds the tension sensors' readings and the
#: tension distribution's last output (the internal tensions of eq. S8 of `stretch`).
STRETCH_INPUT_FIELDS = COMPOSITE_INPUT_FIELDS + ("distributed_tensions",)
MEASURED_DISTRIBUTED = STRETCH_INPUT_FIELDS.index("distributed_tensions")
#: With the payload schedule known (``elasticity.payload_schedule``) it also reads the payload's
#: parameters theta_p (10, platform frame, eq. 23) carried at each sample (eq. S9 of `stretch`).
PAYLOAD_INPUT_FIELDS = STRETCH_INPUT_FIELDS + ("known_payload",)
MEASURED_KNOWN_PAYLOAD = PAYLOAD_INPUT_FIELDS.index("known_payload")
#: With ``elasticity.transfer_rates``, also [theta_p_dot; theta_p_ddot] (20; eq. S14-S15).
TRANSFER_INPUT_FIELDS = PAYLOAD_INPUT_FIELDS + ("known_payload_rates",)
MEASURED_KNOWN_PAYLOAD_RATES = TRANSFER_INPUT_FIELDS.index("known_payload_rates")
#: Its own state: a started flag (set at the homing sample), the homing stretch s_h, the slow
#: filters H_T of the platform-side tensions and of the model tensions, the filter H of the
#: reference stretch (eq. S3, S7-S8 of `stretch`), the low-passed internal tensions (eq. D8),
#: the last model tensions t_m (read by eq. D9), the filter H of the tensions less the told
#: payload's and the capstan's sliding speeds (eq. S14, S16); with the online compliance
#: estimate also `COMPLIANCE_FIELDS` (eq. S30-S34).
STRETCH_FIELDS = ("stretch_started", "homing_stretch", "filtered_tensions", "filtered_model_tensions",
                  "filtered_reference_stretch", "filtered_internal_tensions", "model_tensions",
                  "filtered_reference_tensions", "sliding_speeds")
COMPLIANCE_FIELDS = ("homing_lengths", "homing_tensions", "homing_residual", "compliance_estimate",
                     "compliance_information")
(S_STARTED, S_HOMING, S_TENSIONS, S_MODEL_TENSIONS, S_FILTERED, S_INTERNAL, S_MODEL_LAST, S_FILTERED_TENSIONS,
 S_SLIDING_SPEEDS, S_HOMING_LENGTHS, S_HOMING_TENSIONS, S_HOMING_RESIDUAL, S_COMPLIANCE,
 S_COMPLIANCE_INFORMATION) = range(len(STRETCH_FIELDS + COMPLIANCE_FIELDS))


def stretch_parts(num_cables: int, compliance: bool = False) -> tuple:
    """(name, size) of the stretch state's parts, in the order of `STRETCH_FIELDS` (and, with
    ``compliance``, `COMPLIANCE_FIELDS`)."""
    m = int(num_cables)
    parts = tuple(zip(STRETCH_FIELDS, (1, m, m, m, m, m, m, m, m)))
    return parts + (tuple(zip(COMPLIANCE_FIELDS, (m, m, m, 1, 1))) if compliance else ())


def stretch_offsets(state: Layout) -> np.ndarray:
    """The first rows of `STRETCH_FIELDS` and `COMPLIANCE_FIELDS` in ``state`` (the stretch
    kernels' ``srows``, indexed by S_STARTED ...), 0 for a part ``state`` does not have (the
    kernels do not read it)."""
    return np.array([state.rows[name].start if name in state.rows else 0
                     for name in STRETCH_FIELDS + COMPLIANCE_FIELDS], dtype=np.int64)
