"""Tests of the elastic catenary (`cdpr_drake.truth.catenary`): Drake's chain of point masses on
LinearSpringDampers, the limits (weightless: the straight elastic cable; rigid: the inextensible
catenary's closed form; vertical: T_A - T_B = w L), the stiffness against finite differences,
and Newton's method from cold and warm starts.

Independent references: Drake's MultibodyPlant (its force elements and gravity, brought to
static equilibrium by Newton's method on Drake's generalized forces, then simulated to check
that it rests), the inextensible catenary's closed form sqrt(L^2 - Z^2) = (2 H / w) sinh(w X / 2 H)
(solved by bisection here), the straight law t = EA (l + d - L) / L, and central differences.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import LinearSpringDamper, MultibodyForces, SpatialInertia
from pydrake.systems.analysis import Simulator

from cdpr_drake import kinematics, layouts
from cdpr_drake.model import cogiro
from cdpr_drake.systems.plant import CdprPlant
from cdpr_drake.truth import catenary
from cdpr_drake.truth.cables import ElasticCatenaryCables
from test_plant import FreeBody

EA = 2.5e5          # N, the realistic scenario's
RHO = 0.064         # kg/m, CoGiRo's 4 mm steel rope
G = 9.81
W = RHO * G         # N/m
HOME = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
END = layouts.CATENARY_END.rows


def cable_ends(pose=HOME, i=0):
    """A_i and B_i of CoGiRo's cable i at ``pose``."""
    model = cogiro()
    Q = kinematics.rotation(pose[3:6])
    return model.exit_points[i].copy(), pose[0:3] + Q @ model.attachment_points[i]


def angle_deg(u, v):
    return math.degrees(math.acos(min(1.0, abs(np.dot(u, v)) / np.linalg.norm(u) / np.linalg.norm(v))))


# --- Drake: a chain of point masses on LinearSpringDampers ----------------------------------------

def parabola_nodes(a, b, arc, segments):
    """The segments - 1 inner nodes, equally spaced in arc length, of the vertical parabola from
    a to b whose arc length is ``arc`` (its dip by bisection): the chain's start."""
    u = np.linspace(0.0, 1.0, 4001)[:, None]

    def curve(dip):
        points = a * (1 - u) + b * u - np.array([0.0, 0.0, 4.0 * dip]) * u * (1 - u)
        return points, np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]

    lo, hi = 0.0, arc
    for _ in range(100):
        dip = 0.5 * (lo + hi)
        lo, hi = (dip, hi) if curve(dip)[1][-1] < arc else (lo, dip)
    points, s = curve(0.5 * (lo + hi))
    targets = np.linspace(0.0, s[-1], segments + 1)[1:-1]
    return np.column_stack([np.interp(targets, s, points[:, k]) for k in range(3)])


def drake_chain_end_forces(a, b, length, tension, segments=60):
    """The forces on the fixed ends A and B of a chain in Drake's MultibodyPlant: ``segments``
    LinearSpringDampers (free length L / n, stiffness EA n / L) joining n - 1 free bodies of
    mass rho L / n, under gravity. Its static equilibrium by Newton's method on Drake's
    generalized forces (the force elements and gravity, `CalcForceElementsContribution`; the
    Jacobian by central differences, three colours of the tridiagonal chain), started from a
    parabola of the stretched length at about ``tension`` (`parabola_nodes`); then 1 ms of Drake's simulation must leave every mass within 1e-7 m (at rest).
    The end force is the first spring's force plus the weight of the half segment lumped at
    the support (the chain's discretisation of the end)."""
    plant = MultibodyPlant(time_step=0.0)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G])
    seg = length / segments
    n = segments - 1
    bodies = [plant.AddRigidBody(f"mass{j}", SpatialInertia.SolidSphereWithMass(RHO * seg, 1e-3))
              for j in range(n)]
    frames = [plant.world_body()] + bodies + [plant.world_body()]
    ends = {0: a, segments: b}
    for j in range(segments):
        plant.AddForceElement(LinearSpringDamper(frames[j], ends.get(j, np.zeros(3)), frames[j + 1],
                                                 ends.get(j + 1, np.zeros(3)), seg, EA / seg, 0.0))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    positions = np.array([[body.floating_positions_start() + 4 + k for k in range(3)] for body in bodies])
    velocities = np.array([[body.floating_velocities_start_in_v() + 3 + k for k in range(3)] for body in bodies])
    q = plant.GetPositions(context)

    def residual(x):
        q[positions.ravel()] = x.ravel()
        plant.SetPositions(context, q)
        plant.CalcForceElementsContribution(context, forces)
        return plant.CalcGeneralizedForces(context, forces)[velocities]

    x = parabola_nodes(a, b, length * (1.0 + tension / EA), segments)
    for _ in range(50):
        r = residual(x)
        if np.abs(r).max() < 1e-9 * EA:
            break
        jac = np.zeros((n, 3, n, 3))
        for colour in range(3):
            for k in range(3):
                plus, minus = x.copy(), x.copy()
                plus[colour::3, k] += 1e-7
                minus[colour::3, k] -= 1e-7
                column = (residual(plus) - residual(minus)) / 2e-7
                for i in range(n):
                    for j in (i - 1, i, i + 1):
                        if 0 <= j < n and j % 3 == colour:
                            jac[i, :, j, k] = column[i]
        dx = np.linalg.solve(jac.reshape(3 * n, 3 * n), r.ravel()).reshape(n, 3)
        step = 1.0
        while np.abs(residual(x - step * dx)).max() > np.abs(r).max() and step > 1e-3:
            step *= 0.5
        x = x - step * dx
    assert np.abs(residual(x)).max() < 1e-9 * EA
    simulator = Simulator(plant, context)
    simulator.AdvanceTo(1e-3)
    assert np.abs(plant.GetPositions(context)[positions.ravel()] - x.ravel()).max() < 1e-7

    def end_force(end, neighbour):
        u = neighbour - end
        stretch = np.linalg.norm(u) - seg
        return EA / seg * stretch * u / np.linalg.norm(u) + np.array([0.0, 0.0, -0.5 * RHO * seg * G])

    return end_force(a, x[0]), end_force(b, x[-1])


@pytest.mark.parametrize("tension", [1000.0, 60.0])
def test_end_forces_match_a_drake_chain_of_point_masses(tension):
    """CoGiRo's cable 0 at an off-centre pose (chord ~10 m), no drum side, with the tension
    ``tension`` at B (its unstretched length from `length_for_tension`): the forces on A and B
    of a 60-segment Drake chain of that length agree with the catenary's T_A u_A and F_B to
    1 % in magnitude and 0.2 deg in direction. Measured: 8e-8 and < 1e-5 deg (1000 N, 0.15 deg
    off the chord); 1.0e-4 and 2.6e-4 deg (60 N, 2.5 deg off the chord)."""
    a, b = cable_ends(np.array([-1.0, 0.3, 1.5, 0.0, 0.0, 0.0]))
    L, _, row = catenary.length_for_tension(a, b, tension, 0.0, EA, W)
    on_a, on_b = drake_chain_end_forces(a, b, L, tension)
    mine_a = row[END["tension_a"]][0] * row[END["tangent_a"]]
    mine_b = row[END["force"]]
    for drake, mine in ((on_a, mine_a), (on_b, mine_b)):
        assert abs(np.linalg.norm(drake) / np.linalg.norm(mine) - 1.0) < 0.01
        assert angle_deg(drake, mine) < 0.2
    assert row[END["tension_b"]][0] == pytest.approx(tension, rel=1e-12)
    assert angle_deg(mine_b, a - b) > (2.0 if tension < 100 else 0.1)    # off the chord: it sags


# --- limits --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [0.01, 0.05])
def test_weightless_cable_is_the_straight_elastic_cable(extra):
    """w = 1e-9 N/m: the end forces at A and B are the straight cable's t = EA (l + d - L) / L
    along the chord, to 1e-9 relative (force vectors, t from 250 N to 1200 N: L = (l + d) / (1 + x)
    of a stretch x), with a 5 m drum side; the arc length is the chord to 1e-9 m."""
    a, b = cable_ends()
    d = 5.0
    chord = np.linalg.norm(a - b)
    L = (chord + d) / (1.0 + extra / 10.0)
    straight = EA * (chord + d - L) / L
    _, row, _ = catenary.cable_state(a, b, L, d, EA, 1e-9)
    u = (a - b) / chord
    np.testing.assert_allclose(row[END["force"]], straight * u, rtol=0, atol=1e-9 * straight)
    np.testing.assert_allclose(row[END["tension_a"]][0] * row[END["tangent_a"]], -straight * u, rtol=0,
                               atol=1e-9 * straight)
    assert row[END["arc_length"]][0] == pytest.approx(chord, abs=1e-9)


def inextensible_horizontal_tension(X, Z, L, w):
    """H of the inextensible catenary: sqrt(L^2 - Z^2) = (2 H / w) sinh(w X / (2 H)), by
    bisection on log H (the right side falls monotonically toward X as H grows)."""
    target = math.sqrt(L * L - Z * Z)
    lo, hi = 1e-6, 1e9
    for _ in range(200):
        H = math.sqrt(lo * hi)
        if 2.0 * H / w * math.sinh(w * X / (2.0 * H)) > target:
            lo = H
        else:
            hi = H
    return math.sqrt(lo * hi)


@pytest.mark.parametrize("slack", [0.002, 0.05, 1.0])
def test_rigid_cable_is_the_inextensible_catenary(slack):
    """EA = 1e13 N (no drum side): H is the inextensible catenary's closed form to 1e-6, and
    T_A - T_B = w Z, V_A - V_B = w L (its identities) to 1e-6 of w L, for 2 mm, 5 cm and 1 m
    more cable than the chord."""
    a, b = cable_ends()
    dx = a - b
    X, Z = math.hypot(dx[0], dx[1]), dx[2]
    L = np.linalg.norm(dx) + slack
    (H, V), row, _ = catenary.cable_state(a, b, L, 0.0, 1e13, W)
    assert H == pytest.approx(inextensible_horizontal_tension(X, Z, L, W), rel=1e-6)
    assert row[END["tension_a"]][0] - row[END["tension_b"]][0] == pytest.approx(W * Z, abs=1e-6 * W * L)
    assert V - row[END["force"]][2] == pytest.approx(W * L, abs=1e-6 * W * L)


def test_vertical_cable_carries_its_weight():
    """A vertical cable (X = 0), 10 m below A, 9.99 m unstretched, 2 m drum side: H = 0,
    T_A - T_B = w L_s (the span's weight) to 1e-12 relative, the tangents vertical, and
    the span stretched by its mean tension: Z = L_s (1 + (T_A + T_B) / (2 EA))."""
    a = np.array([1.0, 2.0, 12.0])
    b = np.array([1.0, 2.0, 2.0])
    (H, V), row, _ = catenary.cable_state(a, b, 9.99 + 2.0, 2.0, EA, W)
    Ls = row[END["span_length"]][0]
    TA, TB = row[END["tension_a"]][0], row[END["tension_b"]][0]
    assert H == 0.0
    assert TA - TB == pytest.approx(W * Ls, rel=1e-12)
    np.testing.assert_allclose(row[END["tangent_b"]], [0.0, 0.0, 1.0], atol=1e-15)
    assert 10.0 == pytest.approx(Ls * (1.0 + 0.5 * (TA + TB) / EA), rel=1e-12)


# --- the stiffness ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [-0.01, 0.0, 0.05, 1.0])
def test_stiffness_is_the_derivative_of_the_end_forces(extra):
    """dF_B/dB, dF_B/dL, dT_A/dB, dT_A/dL, dT_B/dB, dT_B/dL of (C6) against central differences
    (1e-6 m) of re-solved catenaries, to 1e-6 relative, with a 5 m drum side, from a taut
    (L 1 cm short of l + d) to a slack cable (1 m long); dF_B/dB is symmetric to 1e-9."""
    a, b = cable_ends(np.array([1.5, -1.0, 2.0, 0.0, 0.0, 0.0]), 3)
    d = 5.0
    L = np.linalg.norm(a - b) + d + extra
    y, row, _ = catenary.cable_state(a, b, L, d, EA, W)

    def at(bb, LL):
        return catenary.cable_state(a, bb, LL, d, EA, W, y)[1]

    eps = 1e-6
    columns = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = eps
        columns.append((at(b + e, L) - at(b - e, L)) / (2 * eps))
    by_b = np.array(columns).T                     # d(row)/dB, column j
    by_l = (at(b, L + eps) - at(b, L - eps)) / (2 * eps)
    K = row[END["stiffness"]].reshape(3, 3)
    scale = np.abs(K).max()
    np.testing.assert_allclose(K, by_b[END["force"]], rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(row[END["length_stiffness"]], by_l[END["force"]], rtol=0, atol=1e-6 * scale)
    for name in ("tension_a", "tension_b"):
        np.testing.assert_allclose(row[END[f"{name}_position"]], by_b[END[name]][0], rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(row[END[f"{name}_length"]], by_l[END[name]], rtol=0, atol=1e-6 * scale)


# --- Newton's method ----------------------------------------------------------------------------------

def test_newton_converges_from_cold_and_warm_starts():
    """Over 500 random platform points and unstretched lengths from 3 % short of the chord plus
    drum side to 50 % long (taut to hanging), EA 2.5e5 and 1e9 N: every cold start converges
    (measured: at most 5 iterations), and from the solution at a point 1 mm away Newton takes
    at most 3 (measured: 3, at EA = 1e9 N, where 1 mm is 100 kN of tension)."""
    rng = np.random.default_rng(4)
    model = cogiro()
    span = np.empty(layouts.SPAN.size)
    worst_cold, worst_warm = 0, 0
    for _ in range(500):
        i = rng.integers(model.num_cables)
        a = model.exit_points[i]
        b = rng.uniform([-3.0, -3.0, 0.5], [3.0, 3.0, 3.0])
        d = float(rng.choice([0.0, 5.0]))
        stiffness = float(rng.choice([EA, 1e9]))
        L = (np.linalg.norm(a - b) + d) * rng.uniform(0.97, 1.5)
        y, _, cold = catenary.cable_state(a, b, L, d, stiffness, W)
        moved = b + 1e-3 * rng.normal(size=3) / math.sqrt(3)
        dx = a - moved
        warm = catenary.solve_into(math.hypot(dx[0], dx[1]), dx[2], L, d, W, stiffness, y, span)
        assert warm >= 0
        worst_cold, worst_warm = max(worst_cold, cold), max(worst_warm, warm)
    assert worst_cold <= 10
    assert worst_warm <= 3


# --- the catenary plant -----------------------------------------------------------------------------

OFF_CENTRE = np.array([1.5, -1.0, 2.0, 0.05, -0.03, 0.1])
KICK = np.array([0.002, -0.0015, 0.005, 0.002, -0.0015, 0.001])   # [m/s, rad/s]


def catenary_plant(model, *, damping=1e-2, drum_side=5.0, pose=OFF_CENTRE, step=5e-4):
    """A CdprPlant with catenary cables at ``pose``, its simulator and context, held by the
    winch tensions of its static start (tau = R T_A: no drawing-point friction, at rest)."""
    cables = ElasticCatenaryCables([EA], [damping], [drum_side], [RHO])
    plant = CdprPlant(model, initial_pose=pose, cables=cables, time_step=step)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    hold = model.winch_ratios * plant.GetOutputPort("drum_tensions").Eval(context)
    plant.GetInputPort("motor_torque").FixValue(context, hold)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * model.num_cables))
    return plant, simulator, context, hold


def port(plant, context, name):
    return plant.GetOutputPort(name).Eval(context).copy()


def test_catenary_plant_starts_in_static_equilibrium():
    """At an off-centre pose, 5 m drum sides: the initial tensions at B are those of
    `catenary.statics` (to 1e-9), whose tangents hold the platform's weight (sum of T_B u_B and
    their moments = the weight's, written out here, to 1e-9 of it), and held by R T_A the
    platform and winches stay at rest: |v| < 1e-6 over 0.1 s, no solver failure."""
    model = cogiro()
    plant, simulator, context, _ = catenary_plant(model)
    t0 = port(plant, context, "tensions")
    cables = ElasticCatenaryCables([EA], [1e-2], [5.0], [RHO])
    static = catenary.statics(model, OFF_CENTRE, cables)
    np.testing.assert_allclose(t0, static.tensions, rtol=1e-9)
    Q = kinematics.rotation(OFF_CENTRE[3:6])
    forces = static.tensions[:, None] * static.tangents
    weight = np.array([0.0, 0.0, -model.platform_mass * model.gravity])
    total = np.r_[forces.sum(axis=0), np.cross(model.attachment_points @ Q.T, forces).sum(axis=0)]
    expected = -np.r_[weight, np.cross(Q @ model.platform_com, weight)]
    np.testing.assert_allclose(total, expected, rtol=0, atol=1e-9 * model.platform_mass * model.gravity)
    assert np.all(static.chord_angles > 0.0) and np.all(static.sags > 0.0)
    worst = 0.0
    for t in np.arange(1, 201) * 5e-4:
        simulator.AdvanceTo(t)
        worst = max(worst, np.abs(port(plant, context, "twist")).max(),
                    np.abs(port(plant, context, "motor_speeds")).max())
    assert worst < 1e-6
    assert port(plant, context, "solver_failures")[0] == 0


def cable_energy(model, plant, context):
    """The potential energy of the catenary spans (no drum side): strain int T^2 / (2 EA) ds =
    [H^2 L + L (V^2 + V V_B + V_B^2) / 3] / (2 EA) and weight int w z ds = w z_B L +
    (int T ds - T_B L) + w (V_B L^2 / 2 + w L^3 / 6) / EA (z(s) = z_B + (T(s) - T_B) / w +
    (V_B s + w s^2 / 2) / EA), int T ds of `span_into` (written out here for the rest)."""
    y = port(plant, context, "catenary_solution").reshape(-1, 2)
    L = plant._leaf._cables[:, layouts.COL_L0] - model.winch_ratios * port(plant, context, "motor_angles")
    x = plant.platform_state(context)
    zb = x[2] + (kinematics.quaternion_to_rotation(x[3:7]) @ model.attachment_points.T)[2]
    total = 0.0
    span = np.empty(layouts.SPAN.size)
    for (H, V), Li, z in zip(y, L, zb):
        VB = V - W * Li
        catenary.span_into(H, V, Li, W, EA, span)
        TB = math.hypot(H, VB)
        total += (H * H * Li + Li * (V * V + V * VB + VB * VB) / 3.0) / (2.0 * EA)
        total += W * z * Li + (span[layouts.SPAN_TENSION_INTEGRAL] - TB * Li) + W * (VB * Li ** 2 / 2 + W * Li ** 3 / 6) / EA
    return total


def energy_run(damping, steps=2000):
    """Winches locked (I_m = 1e12 kg m^2), no drum side: the platform kicked, the energy
    (platform kinetic and gravity, Drake's free body; the catenaries' strain and weight,
    `cable_energy`; the locked winches' kinetic and -tau q) minus its value after the kick."""
    model = cogiro(motor_inertia=1e12)
    plant, simulator, context, hold = catenary_plant(model, damping=damping, drum_side=0.0)
    body = FreeBody(model)
    plant.set_platform_state(context, OFF_CENTRE, KICK)

    def energy():
        x = plant.platform_state(context)
        qdot = port(plant, context, "motor_speeds")
        return (body.energy(x[0:3], kinematics.quaternion_to_rotation(x[3:7]), x[7:13])
                + cable_energy(model, plant, context) + 0.5 * np.sum(model.motor_inertia * qdot ** 2)
                - hold @ port(plant, context, "motor_angles"))

    first = energy()
    out = []
    for k in range(1, steps + 1):
        simulator.AdvanceTo(k * 5e-4)
        out.append(energy() - first)
    kick = body.energy(OFF_CENTRE[0:3], kinematics.rotation(OFF_CENTRE[3:6]), KICK) - \
        body.energy(OFF_CENTRE[0:3], kinematics.rotation(OFF_CENTRE[3:6]), np.zeros(6))
    return np.array(out), kick


def test_catenary_energy_is_conserved_without_damping():
    """No damping, a kick: |E - E0| <= 0.1 % of the kick's kinetic energy over 1 s (the
    catenaries' energy from their own closed form, so this checks F_B = -dU/dB too)."""
    drift, kick = energy_run(0.0)
    assert kick > 1e-3
    assert np.abs(drift).max() < 1e-3 * kick


def test_catenary_damping_never_adds_energy():
    """With damping 1e-2 s the energy never increases (step by step, to 1e-9 of the kick) and
    falls by much of the kick in 1 s."""
    drift, kick = energy_run(1e-2)
    assert np.all(np.diff(drift) <= 1e-9 * kick)
    assert drift[-1] < -0.3 * kick


def test_halving_the_catenary_step_converges_at_second_order():
    """Undamped, kicked (platform and winches free): the platform's path over 0.25 s at h = 0.5,
    0.25 and 0.125 ms: the difference between successive halvings shrinks by 3-5x (the
    trapezoidal step's second order), and is below 1e-6 m at 0.5 ms."""
    model = cogiro()
    paths = []
    for step in (5e-4, 2.5e-4, 1.25e-4):
        plant, simulator, context, _ = catenary_plant(model, damping=0.0, step=step)
        plant.set_platform_state(context, OFF_CENTRE, KICK)
        path = []
        for t in np.arange(1, 51) * 5e-3:
            simulator.AdvanceTo(t)
            path.append(plant.platform_state(context)[0:3])
        paths.append(np.array(path))
    coarse = np.abs(paths[0] - paths[1]).max()
    fine = np.abs(paths[1] - paths[2]).max()
    assert coarse < 1e-6
    assert 3.0 < coarse / fine < 5.0


def test_a_paid_out_cable_hangs_is_counted_and_retensions():
    """Cable 0 paid out by 2 m at the static start, its winch held by the start's torque: over
    the first 0.5 s it hangs, its tension at B falls toward the weight of its dip, below its
    span's weight w L_s ~ 8 N (counted in slack_cables) but stays > 0 (its own weight keeps it
    taut); the winch winds it back until it snaps taut (> 1000 N; rebounding, the damper may
    hold it at 0, never below); the state stays finite and the solver never fails. Measured:
    3.9 N at the lowest while hanging; 8 Newton iterations at the most."""
    model = cogiro()
    plant, simulator, context, _ = catenary_plant(model)
    state = context.get_mutable_discrete_state(0)
    value = state.get_value().copy()
    value[plant.layout.rows["motor_angles"].start] -= 2.0 / model.winch_ratios[0]
    state.SetFromVector(value)
    slack, hanging, lowest, highest = 0, np.inf, np.inf, 0.0
    for k in range(1, 3001):
        simulator.AdvanceTo(k * 5e-4)
        t = port(plant, context, "tensions")[0]
        if k <= 1000:
            hanging = min(hanging, t)
        lowest, highest = min(lowest, t), max(highest, t)
        slack += port(plant, context, "slack_cables")[0] >= 1
    assert slack > 10
    assert 0.0 < hanging < W * 10.0
    assert lowest >= 0.0
    assert highest > 1000.0
    assert np.all(np.isfinite(plant.platform_state(context)))
    assert port(plant, context, "solver_failures")[0] == 0


def test_sagging_workspace_at_a_central_position_is_the_statics():
    """At the centre (z = 1 m) the platform is held with straight and with sagging cables, and
    `sagging_workspace`'s largest tangent-to-chord angle is about `statics`' (to 5 %: its lower
    bounds w l_i move the polygon's centroid a little), a fraction of a degree."""
    model = cogiro()
    cables = ElasticCatenaryCables([EA], [1e-2], [5.0], [RHO])
    result = catenary.sagging_workspace(model, cables, HOME[None, 0:3], (0.0,), (0.0, 0.0, 0.0))
    assert result["straight"][0] and result["sagging"][0]
    static = catenary.statics(model, HOME, cables)
    assert result["max_chord_angle_rad"] == pytest.approx(static.chord_angles.max(), rel=0.05)
    assert 0.0 < result["max_chord_angle_rad"] < math.radians(1.0)
