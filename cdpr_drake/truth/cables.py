"""Elastic cables and the drawing points: the cable model of the realistic plant.

Each cable is a unilateral spring-damper from its drum over its drawing point A_i to B_i
(stretch s = l(x) + d - L with L = L0 - r q, eq. 1-3; t = k s + c s_dot, k = EA / L, c = beta k,
never negative), the drawing point a capstan t_drum = t exp(mu beta sigma); the plant steps
platform and winches (eq. 6-10) linearly implicitly, one 6 x 6 solve a step. Derived in
docs/theory/cables.md, (C1)-(C12). The compiled kernels (``*_into``) follow the conventions of
`_kernels`; the numpy functions beside them are the API.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import math

import numpy as np

from .. import _kernels
from .._kernels import _jit
from ..layouts import (CABLE_FORCES_SIZE, CAPSTAN_COLUMNS, CAPSTAN_MU, CAPSTAN_W,
                       CF_DAMPING, CF_DRUM_TENSION, CF_RATIO, CF_RATIO_SLOPE, CF_STIFFNESS,
                       CF_STRETCH, CF_TENSION, CF_WINDING_SLOPE, COL_A, COL_B, COL_DAMPING, COL_DRUM_SIDE, COL_EA, COL_ELASTIC_CAPSTAN,
                       COL_L0, COL_MOTOR_INERTIA, COL_R, ELASTIC_CABLES, PLANT_CABLE_STRETCH,
                       PLANT_DRUM_TENSIONS, PLANT_MEASURED_TENSIONS, PLANT_MOTOR_ANGLES,
                       PLANT_MOTOR_SPEEDS, PLANT_POSE, PLANT_SLACK, PLANT_STATE, PLANT_TENSIONS,
                       PLANT_TWIST, PLATFORM_STATE_SIZE, PS_GRAVITY, PS_SLIDING_SPEED, PS_THETA,
                       PS_TIME_STEP)
from ..model import per_cable, per_cable_field

@dataclasses.dataclass
class RigidCables:
    """Inextensible cables: the paper's model (eq. 1-10), the default plant."""

    @staticmethod
    def check_time_step(time_step: float) -> None:
        """The rigid plant's step [s]: 0 (continuous) or positive, else a ValueError."""
        if not (math.isfinite(time_step) and time_step >= 0):
            raise ValueError(f"time_step: {time_step!r} given; 0 (continuous) or a positive step [s] required")


@dataclasses.dataclass
class ElasticCables:
    """Unilateral spring-damper cables along their chords (docs/theory/cables.md, (C1)-(C7))."""

    # EA [N]: axial stiffness of the rope (Young's modulus times the metallic cross-section);
    # k_i = EA / L_i, L_i the unstretched length off the drum. One value, or one per cable.
    axial_stiffness: list[float] = per_cable_field(5.0e5)
    # beta [s]: stiffness-proportional damping, c_i = beta k_i (damping ratio beta w / 2 at w).
    # One value, or one per cable.
    damping: list[float] = per_cable_field(1.0e-2)
    # d [m]: cable length from the drum to the drawing point (stretches with the chord). One
    # value, or one per cable.
    drum_side_length: list[float] = per_cable_field(3.0)
    # rho [kg/m]: the cable's mass per length, lumped at its ends (`lumped_cable_mass`); 0: none.
    # One value, or one per cable.
    linear_mass: list[float] = per_cable_field(0.0)

    def check_time_step(self, time_step: float) -> None:
        """The elastic plant's step [s]: positive (it is discrete), else a ValueError."""
        if not (math.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step: {time_step!r} given with cables: !{type(self).__name__}; a positive "
                             "step required (the elastic plant is discrete; 0 is the rigid continuous model)")

    def per_cable(self, num_cables: int) -> dict:
        """{field: its (m,) values} of the four fields (EA > 0, the others >= 0), or a ValueError
        naming the bad field."""
        return {name: per_cable(f"cables.{name}", getattr(self, name), num_cables,
                                positive=name == "axial_stiffness")
                for name in ("axial_stiffness", "damping", "drum_side_length", "linear_mass")}


@dataclasses.dataclass
class ElasticCatenaryCables(ElasticCables):
    """Elastic cables that sag: Irvine's elastic catenary per cable, in the vertical plane
    through A_i and B_i (`catenary`). The fields of `ElasticCables`; the linear mass is the
    catenary's weight w = rho g per length (not lumped on the platform; on the winches as
    `lumped_cable_mass`'s inertia)."""

    # rho [kg/m]: the cable's mass per length (CoGiRo's 4 mm steel rope: 0.064); 0 gives the
    # straight elastic cable.
    linear_mass: list[float] = dataclasses.field(default_factory=lambda: [0.064])


@dataclasses.dataclass
class DrawingPointFriction:
    """The capstan law at each drawing point (docs/theory/cables.md, (C8)-(C9)); off with coefficient 0."""

    # mu: friction coefficient of the cable on its eyelet or pulley (t_drum = t e^(mu beta sigma)).
    coefficient: float = 0.0
    # w: unit direction from each drawing point toward its winch, one [x, y, z] or one per
    # drawing point (normalised); straight down a post by default.
    winch_directions: list[list[float]] = dataclasses.field(default_factory=lambda: [[0.0, 0.0, -1.0]])
    # v0 [m/s]: cable speed of the smooth sign sigma = tanh(r q_dot / v0).
    sliding_speed: float = 1.0e-3

    def columns(self, num_cables: int) -> np.ndarray:
        """[w (3), mu] per cable (m, `layouts.CAPSTAN_COLUMNS`), or a ValueError naming the field."""
        if not (math.isfinite(self.coefficient) and self.coefficient >= 0):
            raise ValueError(f"drawing_point_friction.coefficient: {self.coefficient!r} given; a finite "
                             "value >= 0 required (0: no friction)")
        if not (math.isfinite(self.sliding_speed) and self.sliding_speed > 0):
            raise ValueError(f"drawing_point_friction.sliding_speed: {self.sliding_speed!r} given; a "
                             "positive speed [m/s] required")
        directions = winch_direction_rows(self.winch_directions, num_cables)
        return CAPSTAN_COLUMNS.columns(num_cables, winch_direction=directions,
                                       coefficient=np.full(num_cables, float(self.coefficient)))


def check_plant_step(time_step: float, cables) -> None:
    """``cables`` one of the cable models and the plant's step [s] one its model allows (its
    ``check_time_step``); else a ValueError naming the field."""
    if not isinstance(cables, (RigidCables, ElasticCables)):
        raise ValueError(f"cables: {cables!r} given; RigidCables(), ElasticCables(...) or "
                         "ElasticCatenaryCables(...) required")
    cables.check_time_step(time_step)


# --- compiled kernels ------------------------------------------------------------------------------

@_jit
def cable_tension(EA, beta, L, s, s_dot):
    """The tension law of one cable ((C7) of docs/theory/cables.md): (t, k, c) with k = EA / L,
    c = beta k, t = k s + c s_dot when s > 0 and that is > 0; else (0, 0, 0), the derivatives of
    a slack cable (t = 0 whatever the state nearby)."""
    k = EA / L
    c = beta * k
    f = k * s + c * s_dot
    if s > 0.0 and f > 0.0:
        return f, k, c
    return 0.0, 0.0, 0.0


@_jit
def elastic_cables_into(cables, v0, lengths, unit, jac, twist, q, qdot, forces):
    """Every cable's stretch, tensions (platform side t, drum side t_drum), and the derivatives
    the implicit step needs: k = dt/dl, c = dt/ds_dot, dt_dq = dt/dq = r (k + t / L) (k and c
    depend on L = L0 - r q), the capstan ratio and its slope d ratio / d q_dot, the rows of
    ``forces`` (`layouts.CABLE_FORCES` x m). False if an unstretched length L <= 0 (a cable
    wound in beyond its end)."""
    m = cables.shape[0]
    t, t_drum, stretch = forces[CF_TENSION], forces[CF_DRUM_TENSION], forces[CF_STRETCH]
    k, c, dt_dq = forces[CF_STIFFNESS], forces[CF_DAMPING], forces[CF_WINDING_SLOPE]
    ratio, ratio_slope = forces[CF_RATIO], forces[CF_RATIO_SLOPE]
    ok = True
    for i in range(m):
        r = cables[i, COL_R]
        L = cables[i, COL_L0] - r * q[i]
        if not L > 0.0:
            ok = False
        s = lengths[i] + cables[i, COL_DRUM_SIDE] - L
        sd = r * qdot[i]
        for j in range(6):
            sd += jac[i, j] * twist[j]
        ti, ki, ci = cable_tension(cables[i, COL_EA], cables[i, COL_DAMPING], L, s, sd)
        stretch[i] = s
        t[i] = ti
        k[i] = ki
        c[i] = ci
        dt_dq[i] = r * (ki + ti / L)
    winch = COL_ELASTIC_CAPSTAN + CAPSTAN_W
    _kernels.capstan_into(cables[:, winch:winch + 3], cables[:, COL_ELASTIC_CAPSTAN + CAPSTAN_MU], cables[:, COL_R], v0,
                          unit, qdot, ratio, ratio_slope)
    for i in range(m):
        t_drum[i] = ratio[i] * t[i]
    return ok


@_jit
def _geometry(cables, x):
    """(Q, l, u, J) of eq. 2-3 at the platform state x = [p, quaternion, ...]."""
    Q = np.empty((3, 3))
    _kernels.quaternion_to_rotation_into(x[3:7], Q)
    _, lengths, unit, jac = _kernels.cable_geometry(cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3], x[0:3], Q)
    return Q, lengths, unit, jac


@_jit
def elastic_step_into(cables, settings, sensor, sample, rows, payload, tau, friction, external, s):
    """One step of the elastic plant (`systems.plant`): platform (eq. 6-8) and winches (eq. 10)
    coupled by the cable springs, linearly implicit ((C11)-(C12) of docs/theory/cables.md), on the
    stacked state ``s`` whose parts start at ``rows``
    (`layouts.elastic_plant_layout(m).offsets(layouts.ELASTIC_FIELDS)`): the platform's x, q and
    q_dot are integrated; t, t_drum, the sensors' reading of plant sample ``sample``
    (`_kernels.tension_sensors_into` with ``sensor``), the stretch, pose, twist and slack count
    are written at the new state (`elastic_outputs_into`).

    ``cables`` (m, 17) per `layouts.ELASTIC_CABLES`; ``settings`` per `layouts.PLANT_SETTINGS`;
    ``friction`` = [tau_f; d tau_f / d q_dot] (2m) of the winches at the step's start. Returns
    False (``s`` unchanged) if the new state is not finite, a cable is wound in beyond its
    length or the step's matrix is singular."""
    m = cables.shape[0]
    r, im = cables[:, COL_R], cables[:, COL_MOTOR_INERTIA]
    h, v0 = settings[PS_TIME_STEP], settings[PS_SLIDING_SPEED]
    x, q, qdot = winch_state(s, rows, m)
    twist = x[7:13]
    # the forces at the start of the step
    Q, lengths, unit, jac = _geometry(cables, x)
    forces = np.empty((CABLE_FORCES_SIZE, m))
    ok = elastic_cables_into(cables, v0, lengths, unit, jac, twist, q, qdot, forces)
    t, t_drum, k, c = forces[CF_TENSION], forces[CF_DRUM_TENSION], forces[CF_STIFFNESS], forces[CF_DAMPING]
    dt_dq, e, de = forces[CF_WINDING_SLOPE], forces[CF_RATIO], forces[CF_RATIO_SLOPE]
    S, rhs = platform_system(settings, payload, Q, twist, external)
    # per cable: the winch row, eliminated into the 6 x 6 system (Schur complement)
    weight = np.empty(m)
    f_of = np.empty(m)                            # e_i f: the winch row's coupling, per J_i
    a_of = np.empty(m)
    bq = np.empty(m)
    hh4 = 0.25 * h * h
    for i in range(m):
        jx = 0.0
        for j in range(6):
            jx += jac[i, j] * twist[j]
        w = h * c[i] + hh4 * k[i]                 # -(h D + h^2/4 K) of the platform rows, per J_i^T J_i
        g = r[i] * h * c[i] + hh4 * dt_dq[i]      # platform row <- q_dot_i coupling, per J_i^T
        f = r[i] * w                              # winch row <- x_dot coupling, per e_i J_i
        z = k[i] * jx + dt_dq[i] * qdot[i]        # (K v)_i: the spring force's rate at the start
        ai = im[i] + h * (friction[m + i] + r[i] * t[i] * de[i]) + e[i] * r[i] * g
        bqi = h * (tau[i] - friction[i] - r[i] * t_drum[i]) - 0.5 * h * h * r[i] * e[i] * z
        weight[i] = w - e[i] * g * f / ai
        f_of[i], a_of[i], bq[i] = e[i] * f, ai, bqi
        coef = h * t[i] + 0.5 * h * h * z + g * bqi / ai   # rhs_x -= J_i^T coef
        for p in range(6):
            rhs[p] -= jac[i, p] * coef
    _kernels.add_weighted_gram_into(jac, weight, 1.0, S)
    dq, solved = winch_changes(S, rhs, jac, f_of, bq, a_of)
    new = s.copy()
    if not (advance_into(x, q, qdot, rhs, dq, h, rows, new) and ok and solved):
        return False
    if not elastic_outputs_into(cables, v0, sensor, sample, rows, new):
        return False
    s[:] = new
    return True


@_jit
def winch_changes(S, rhs, coupling, scale, bq, a):
    """The linearly implicit step's velocity changes: dv from S dv = rhs (the platform's rows,
    the winches' eliminated; solved in place in ``rhs``), then each winch's dq_i = (bq_i - scale_i
    coupling_i . dv) / a_i. Returns (dq, whether S was regular)."""
    ok = _kernels.lu_solve_vector(S, rhs)
    m = bq.shape[0]
    dq = np.empty(m)
    for i in range(m):
        acc = 0.0
        for p in range(6):
            acc += coupling[i, p] * rhs[p]
        dq[i] = (bq[i] - scale[i] * acc) / a[i]
    return dq, ok


@_jit
def winch_state(s, rows, m):
    """(x, q, q_dot) of the elastic plants' stacked state ``s`` (parts at ``rows``), views: the
    platform's state and the winches', which the elastic plants integrate."""
    return (_kernels._part(s, rows, PLANT_STATE, PLATFORM_STATE_SIZE), _kernels._part(s, rows, PLANT_MOTOR_ANGLES, m),
            _kernels._part(s, rows, PLANT_MOTOR_SPEEDS, m))


@_jit
def platform_system(settings, payload, Q, twist, external):
    """(M, h (f_g - C x_dot + f_ext)) of the platform (eq. 6-8) with the payload's parameters
    added (``settings`` per `layouts.PLANT_SETTINGS`, as `elastic_step_into`'s): the
    mass-matrix block and the platform rows' right side of a linearly implicit step."""
    gravity, h = settings[PS_GRAVITY], settings[PS_TIME_STEP]
    theta_body = np.empty(10)
    for j in range(10):
        theta_body[j] = settings[PS_THETA + j] + payload[j]
    theta = np.empty(10)
    _kernels.to_base_frame_into(theta_body, Q, theta)
    S = np.empty((6, 6))
    _kernels.mass_matrix_into(theta, S)
    cor = np.empty(6)
    _kernels.coriolis_wrench_into(theta, twist, twist, cor)
    fg = np.empty(6)
    _kernels.gravity_wrench_into(theta, gravity, fg)
    rhs = np.empty(6)
    for p in range(6):
        rhs[p] = h * (fg[p] - cor[p] + external[p])
    return S, rhs


@_jit
def advance_into(x, q, qdot, dv, dq, h, rows, new):
    """The positions and velocities of a linearly implicit step (module docstring, "The step")
    written into the stacked state ``new``: velocity += (dv, dq), position += h (velocity +
    change / 2) (the attitude by `_kernels.quaternion_step_into`). False (``new`` unchanged) if
    they are not finite."""
    m = q.shape[0]
    twist = x[7:13]
    x_new = np.empty(PLATFORM_STATE_SIZE)
    mid = np.empty(6)
    for j in range(6):
        mid[j] = h * (twist[j] + 0.5 * dv[j])
        x_new[7 + j] = twist[j] + dv[j]
    for j in range(3):
        x_new[j] = x[j] + mid[j]
    _kernels.quaternion_step_into(x[3:7], mid[3:6], x_new[3:7])
    q_new = np.empty(m)
    qdot_new = np.empty(m)
    ok = True
    for i in range(m):
        q_new[i] = q[i] + h * (qdot[i] + 0.5 * dq[i])
        qdot_new[i] = qdot[i] + dq[i]
        if not (math.isfinite(q_new[i]) and math.isfinite(qdot_new[i])):
            ok = False
    for j in range(PLATFORM_STATE_SIZE):
        if not math.isfinite(x_new[j]):
            ok = False
    if not ok:
        return False
    _kernels._part(new, rows, PLANT_STATE, PLATFORM_STATE_SIZE)[:] = x_new
    _kernels._part(new, rows, PLANT_MOTOR_ANGLES, m)[:] = q_new
    _kernels._part(new, rows, PLANT_MOTOR_SPEEDS, m)[:] = qdot_new
    return True


@_jit
def elastic_outputs_into(cables, v0, sensor, sample, rows, s):
    """The outputs that are functions of the elastic plant's state, written into its stacked
    state ``s`` (parts at ``rows``, as in `elastic_step_into`): t, t_drum, the sensors' reading
    of plant sample ``sample``, the stretch, pose, twist and the count of slack cables (t not
    > 0: a stretch <= 0, a damper that would push, or NaN). False if a cable's unstretched
    length L <= 0."""
    m = cables.shape[0]
    x = _kernels._part(s, rows, PLANT_STATE, PLATFORM_STATE_SIZE)
    Q, lengths, unit, jac = _geometry(cables, x)
    forces = np.empty((CABLE_FORCES_SIZE, m))
    ok = elastic_cables_into(cables, v0, lengths, unit, jac, x[7:13], _kernels._part(s, rows, PLANT_MOTOR_ANGLES, m),
                             _kernels._part(s, rows, PLANT_MOTOR_SPEEDS, m), forces)
    t, drum = forces_into(forces, rows, s)
    _kernels.tension_sensors_into(sensor, sample, t, drum, _kernels._part(s, rows, PLANT_MEASURED_TENSIONS, m))
    pose_outputs_into(x, Q, rows, s)
    count = 0
    for i in range(m):
        if not t[i] > 0.0:
            count += 1
    _kernels._part(s, rows, PLANT_SLACK, 1)[0] = count
    return ok


@_jit
def forces_into(forces, rows, s):
    """The tensions t, t_drum and the stretch of ``forces`` (`layouts.CABLE_FORCES` x m) into
    the stacked state ``s`` (parts at ``rows``); returns the views (t, t_drum) there."""
    m = forces.shape[1]
    t = _kernels._part(s, rows, PLANT_TENSIONS, m)
    drum = _kernels._part(s, rows, PLANT_DRUM_TENSIONS, m)
    t[:] = forces[CF_TENSION]
    drum[:] = forces[CF_DRUM_TENSION]
    _kernels._part(s, rows, PLANT_CABLE_STRETCH, m)[:] = forces[CF_STRETCH]
    return t, drum


@_jit
def pose_outputs_into(x, Q, rows, s):
    """The pose [p; Euler angles of Q] and twist outputs of the platform state x (rotation Q)
    into the stacked state ``s`` (parts at ``rows``)."""
    pose = _kernels._part(s, rows, PLANT_POSE, 6)
    twist = _kernels._part(s, rows, PLANT_TWIST, 6)
    for j in range(3):
        pose[j] = x[j]
    _kernels.euler_from_rotation_into(Q, pose[3:6])
    for j in range(6):
        twist[j] = x[7 + j]


# --- numpy API --------------------------------------------------------------------------------------

def winch_direction_rows(value, m: int) -> np.ndarray:
    """The unit directions w_i from each drawing point toward its winch, (m, 3): one direction
    for all (a 3-vector, or a list of one) or one per drawing point (normalised), or a
    ValueError naming the field."""
    w = np.asarray(value, dtype=float)
    w = np.broadcast_to(w.reshape(3), (m, 3)).copy() if w.shape in ((3,), (1, 3)) else w
    n = np.linalg.norm(w, axis=-1) if w.ndim == 2 else None
    if w.shape != (m, 3) or not np.all(np.isfinite(w)) or np.any(n < 1e-12):
        raise ValueError(f"drawing_point_friction.winch_directions: {np.asarray(value).tolist()} given; "
                         f"one nonzero 3-vector or {m} of them required (default [0, 0, -1], straight down)")
    return w / n[:, None]


def equilibrium_lengths(chords, tensions, axial_stiffness, drum_side_length) -> np.ndarray:
    """L_i = (l_i + d_i) / (1 + t_i / EA_i): the unstretched lengths off the drums that carry
    the tensions t_i at the chords l_i (t = EA s / L, s = l + d - L; (C10) of
    docs/theory/cables.md)."""
    chords = np.asarray(chords, dtype=float)
    return (chords + drum_side_length) / (1.0 + np.asarray(tensions, dtype=float) / axial_stiffness)


def lumped_cable_mass(model, pose, elastic: ElasticCables) -> tuple[np.ndarray, np.ndarray]:
    """The cables' mass rho_i lumped at their ends, at ``pose`` (held constant over a run):
    half of each chord's mass rho_i l_i / 2 a point mass at B_i, carried by the platform (its
    body parameters, eq. 23, (10,)); the other half and the drum side's rho_i d_i move with the
    winch at r q_dot, so each adds rho_i (l_i / 2 + d_i) r_i^2 to the motor inertia ((m,)). The
    drum side's weight acts on the post and the drum, not on the dynamics modelled here."""
    from .. import dynamics, kinematics
    m = model.num_cables
    values = elastic.per_cable(m)
    rho, d = values["linear_mass"], values["drum_side_length"]
    half = 0.5 * rho * kinematics.cable_lengths(model, pose)
    theta = sum((dynamics.body_parameters(half[i], model.attachment_points[i], np.zeros((3, 3)))
                 for i in range(m) if half[i] > 0), np.zeros(10))
    return theta, (half + rho * d) * model.winch_ratios ** 2


def cable_constants(model, elastic: ElasticCables, friction: DrawingPointFriction = DrawingPointFriction(),
                    extra_inertia=0.0) -> np.ndarray:
    """The (m, 17) per-cable constants of the elastic kernels (`layouts.ELASTIC_CABLES`) of ``model`` with
    the cables ``elastic``, the drawing points ``friction`` and ``extra_inertia`` [kg m^2] added
    to each motor's (`lumped_cable_mass`). Its l0 column holds L0 = l0 + d of L = L0 - r q: the encoders' l0 - r q
    is then the unstretched chord (the rigid plant's winding law)."""
    m = model.num_cables
    values = elastic.per_cable(m)
    d = values["drum_side_length"]
    return ELASTIC_CABLES.columns(
        m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths + d,
        r=model.winch_ratios, inv_r=1.0 / model.winch_ratios, motor_inertia=model.motor_inertia + extra_inertia,
        EA=values["axial_stiffness"], damping=values["damping"], drum_side_length=d,
        capstan=friction.columns(m))
