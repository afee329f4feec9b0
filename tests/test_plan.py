"""Tests of the planner (`cdpr_drake.planning`, `cdpr-drake plan`): the rows against the polygon
tension distribution, the path coefficients against the trajectory and finite differences, the
time-optimal bound against a closed form and against a second formulation, the minimum-jerk
duration against the re-evaluation in time, the command's files and its bad input."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import cli, dynamics, kinematics, planning, tension
from cdpr_drake.config import load_scenario
from cdpr_drake.model import CdprModel, cogiro
from cdpr_drake.payload import pallet
from cdpr_drake.studies import plan as plan_study
from cdpr_drake.trajectory import Trajectory, Waypoint, minimum_jerk

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "cogiro_pick_and_place.yaml"
FRICTION = dict(viscous=0.03, dry=1.2)


def _theta(model, payload=True):
    theta = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    return theta + (pallet().body_parameters() if payload else 0.0)


def _segment(model, start, end, margin=100.0, payload=True):
    limits = planning.Limits.of(model, margin=margin, **FRICTION)
    return planning.SegmentPath(model, np.asarray(start, float), np.asarray(end, float),
                                _theta(model, payload), limits)


# a move that also turns (phi, theta, psi change): a2 and the Euler-rate terms are exercised
TURNING = ([-1.5, -1.5, 1.5, 0.0, 0.0, 0.0], [2.5, 1.5, 2.0, 0.08, -0.06, 0.3])


def test_path_coefficients_are_the_trajectory_s_dynamics():
    """W t = A s_ddot + B s_dot^2 + G (P2) equals eq. 6 from the trajectory's own pose, twist and
    acceleration at the same instant; l' s_dot is J x_dot (eq. 3); l'' matches central finite
    differences of the cable lengths along s."""
    model = cogiro()
    path = _segment(model, *TURNING)
    duration = 4.0
    trajectory = Trajectory([Waypoint(0.0, TURNING[0]), Waypoint(duration, TURNING[1])])
    for t in (0.3, 1.1, 2.0, 3.4):
        s, ds, dds = minimum_jerk(t / duration)
        sdot, sddot = ds / duration, dds / duration ** 2
        rows = path.rows([s])
        pose, twist, accel = trajectory.evaluate(t)
        np.testing.assert_allclose(path.pose([s])[0], pose, atol=1e-12)
        geometry = kinematics.cable_geometry(model, pose)
        theta = dynamics.to_base_frame(path.theta_body, geometry.Q)
        wrench = dynamics.inverse_dynamics(theta, twist, accel, gravity=model.gravity)
        planned = rows.A[0] * sddot + rows.B[0] * sdot ** 2 + rows.G[0]
        np.testing.assert_allclose(planned, wrench, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(rows.W[0], kinematics.wrench_matrix(model, pose), atol=1e-14)
        np.testing.assert_allclose(rows.lp[0] * sdot, geometry.jacobian @ twist, atol=1e-12)
        h = 1e-4
        lengths = [kinematics.cable_lengths(model, path.pose([s + d])[0]) for d in (-h, 0.0, h)]
        np.testing.assert_allclose(rows.lpp[0], (lengths[0] - 2 * lengths[1] + lengths[2]) / h ** 2,
                                   rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("torque_limit", [np.inf, 28.0])
def test_rows_agree_with_the_polygon_distribution(torque_limit):
    """(u, x) satisfies every row exactly when the polygon tension distribution finds tensions in
    the box of (P4)-(P6) for that (u, x): checked 1 % inside and 1 % outside the boundary along
    12 directions at 4 points of a turning move, with the motor torque limit off and binding."""
    model = cogiro(motor_torque_limit=torque_limit)
    path = _segment(model, *TURNING, payload=False)
    lim = path.limits
    rows = path.rows([0.1, 0.4, 0.7, 0.95])
    checked = 0
    for i in range(len(rows.s)):
        for angle in np.linspace(0.0, 2 * np.pi, 12, endpoint=False):
            d = np.array([np.cos(angle) * 5.0, abs(np.sin(angle)) + 0.05])  # (u, x), x >= 0
            coef = rows.a[i] * d[0] + rows.b[i] * d[1]
            with np.errstate(divide="ignore"):
                radius = np.min(np.where(coef > 0, rows.c[i] / coef, np.inf))
            if not math.isfinite(radius):
                continue
            for factor, expected in ((0.99, True), (1.01, False)):
                u, x = factor * radius * d
                inside = bool(np.all(rows.a[i] * u + rows.b[i] * x <= rows.c[i]))
                lddot = rows.lp[i] * u + rows.lpp[i] * x
                lo = np.maximum(lim.lo, -lim.torque_cap + lim.inertia_ratio * lddot)
                hi = np.minimum(lim.hi, lim.torque_cap + lim.inertia_ratio * lddot)
                wrench = rows.A[i] * u + rows.B[i] * x + rows.G[i]
                feasible = bool(np.all(lo <= hi)) and tension.distribute(rows.W[i], wrench, lo,
                                                                          hi).feasible
                assert inside == expected and feasible == expected, (i, angle, factor)
                checked += 1
    assert checked > 60


def _symmetric_robot(t_max):
    """An 8-cable robot with the symmetry of a square (the group D4 acting on one cable): on
    the vertical axis the cables all make the same angle, so equal tensions give a vertical
    force and no moment."""
    a0 = np.array([6.0 * np.cos(0.5), 6.0 * np.sin(0.5), 6.0])
    b0 = np.array([0.5 * np.cos(1.0), 0.5 * np.sin(1.0), 0.0])
    images = []
    for k in range(4):
        c, s = np.cos(k * np.pi / 2), np.sin(k * np.pi / 2)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        for mirror in (np.array([1.0, 1.0, 1.0]), np.array([1.0, -1.0, 1.0])):
            images.append((Rz @ (a0 * mirror), Rz @ (b0 * mirror)))
    model = CdprModel(exit_points=[a for a, _ in images], attachment_points=[b for _, b in images],
                      winch_ratios=0.02, motor_inertia=0.0, tension_min=0.0, tension_max=t_max,
                      platform_mass=100.0, platform_com=[0.0, 0.0, 0.2],
                      platform_inertia=np.diag([10.0, 10.0, 10.0]))
    return model, float(np.hypot(*(a0 - b0)[:2])), a0[2] - b0[2]


def test_time_optimal_vertical_move_is_the_closed_form_bang_bang():
    """A rest-to-rest rise z0 -> z1 on the axis of the symmetric robot, no motor limits: the
    optimum pulls every cable at t_max (vertical force F(z) = 8 t_max e / L, e = h - z,
    L = sqrt(d^2 + e^2)), then lets the platform coast up in free fall (every cable at t_min = 0,
    the one wrench that needs no tension). So v^2 = 2 (8 t_max / m)(L(z0) - L(z)) - 2 g (z - z0)
    up to the switch and 2 g (z1 - z) after it; the time is the integral of dz / v. TOPP-RA's
    time (200 intervals) within 0.5 % of it, and its profile within 1 %."""
    t_max = 1000.0
    model, d, h = _symmetric_robot(t_max)
    mass, g, z0, z1 = model.platform_mass, model.gravity, 1.0, 3.0
    L = lambda z: np.sqrt(d * d + (h - z) ** 2)  # noqa: E731
    rise = lambda z: 2.0 * ((8.0 * t_max / mass) * (L(z0) - L(z)) - g * (z - z0))  # noqa: E731
    coast = lambda z: 2.0 * g * (z1 - z)  # noqa: E731
    lo, hi = z0, z1
    for _ in range(100):                         # the switch: rise(z) = coast(z)
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rise(mid) < coast(mid) else (lo, mid)
    zs = 0.5 * (lo + hi)
    nodes, weights = np.polynomial.legendre.leggauss(100)
    w = 0.5 * math.sqrt(zs - z0) * (nodes + 1.0)     # z = z0 + w^2 takes out 1/sqrt at z0
    exact = float(np.sum(0.5 * math.sqrt(zs - z0) * weights * 2.0 * w / np.sqrt(rise(z0 + w * w)))
                  + math.sqrt(2.0 * (z1 - zs) / g))
    limits = planning.Limits.of(model, margin=0.0, viscous=0.0, dry=0.0)
    path = planning.SegmentPath(model, [0, 0, z0, 0, 0, 0], [0, 0, z1, 0, 0, 0],
                                dynamics.body_parameters(mass, model.platform_com,
                                                         model.platform_inertia), limits)
    result = planning.time_optimal(path, 200)
    assert abs(result.duration - exact) / exact < 0.005
    z = z0 + result.s * (z1 - z0)
    reference = np.where(z < zs, rise(z), coast(z)) / (z1 - z0) ** 2
    assert np.max(np.abs(result.x - reference)) < 0.01 * reference.max()


def test_time_optimal_formulations_agree_with_the_motor_limits_binding():
    """TOPP-RA on the projected rows and the convex program with the tensions as variables give
    the same bound within 0.5 % on a loaded CoGiRo move where a motor's torque limit (28 N m
    here) and the motors' speed limit bind along the way."""
    model = cogiro(motor_torque_limit=28.0)
    path = _segment(model, [-1.5, -1.5, 1.5, 0, 0, 0], [2.5, 1.5, 2.0, 0, 0, 0], payload=False)
    topp = planning.time_optimal(path, 150)
    convex = planning.time_optimal_convex(path, 150)
    assert abs(topp.duration - convex.duration) / convex.duration < 0.005
    words = " ".join(what for _, _, what in topp.phases())
    assert "torque" in words and "speed" in words


def test_minimum_jerk_duration_is_the_shortest_feasible():
    """At the planned T* the trajectory re-evaluated in time on 2000 samples has every sample
    in the planned box; 1 % faster some sample is not (T* is the shortest, not a safe guess);
    the time-optimal bound is below T*."""
    model = cogiro()
    start, end = [-1.5, -1.5, 1.5, 0, 0, 0], [2.5, 1.5, 2.0, 0, 0, 0]
    path = _segment(model, start, end)
    retiming = planning.shortest_minimum_jerk(path, 200)
    counts = []
    for duration in (retiming.duration, 0.99 * retiming.duration):
        trajectory = Trajectory([Waypoint(0.0, start), Waypoint(duration, end)])
        v = planning.verify(model, trajectory, [(0, 0.0, duration, path.theta_body)], margin=100.0,
                            mu=1000.0, samples_per_move=2000, **FRICTION)
        counts.append(v.infeasible + v.speed_over)
    assert counts[0] == 0 and counts[1] > 0
    assert planning.time_optimal(path, 200).duration < retiming.duration


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """`cdpr-drake plan` on the shipped scenario at the default margin (grid 100)."""
    out = tmp_path_factory.mktemp("plan")
    code = cli.main(["plan", str(SCENARIO), "--out", str(out), "--grid", "100"])
    return code, out


def test_plan_command_writes_a_runnable_faster_scenario(planned):
    """Exit 0; the planned scenario loads and validates as it is (what simulate, compare and
    sweep read); its moves are >= 3x shorter than the shipped ones, its rests kept, the pick and
    the drop at the same offsets in their rests; 0 infeasible samples on the 10x grid."""
    code, out = planned
    assert code == 0
    shipped = load_scenario(SCENARIO)
    new = load_scenario(out / "scenario.yaml")
    report = json.loads((out / "plan.json").read_text())
    moves = report["moves"]
    assert len(moves) == 5
    assert sum(m["shipped_s"] for m in moves) >= 3.0 * sum(m["planned_s"] for m in moves)
    for m in moves:
        assert m["time_optimal_s"] <= m["minimum_jerk_s"] <= m["planned_s"] < m["shipped_s"]
        assert abs(m["time_optimal_s"] - m["time_optimal_convex_s"]) < 0.005 * m["time_optimal_s"]
    old_t = [w.time for w in shipped.trajectory]
    new_t = [w.time for w in new.trajectory]
    for k in range(len(old_t) - 1):
        if shipped.trajectory[k].pose == shipped.trajectory[k + 1].pose:
            assert new_t[k + 1] - new_t[k] == pytest.approx(old_t[k + 1] - old_t[k])
    # the pick at 19 s lies in the rest 14-21 s (waypoints 5-6), the drop at 40 s in 31-42 s
    assert new.payload.pick_time - new_t[4] == pytest.approx(19.0 - 14.0)
    assert new.payload.drop_time - new_t[6] == pytest.approx(40.0 - 31.0)
    assert report["verification"]["infeasible"] == 0
    assert report["verification"]["smallest_margin"] >= 100.0 - 1e-6
    # the plan's torques include I_m q_ddot: its dual-space controllers feed it forward, the
    # rest of each entry as shipped
    for name, entry in new.controllers.items():
        if hasattr(entry, "nominal"):
            assert entry.nominal.motor_inertia == [0.03], name
            assert shipped.controllers[name].nominal.motor_inertia == [0.0]
            assert entry.nominal.viscous == shipped.controllers[name].nominal.viscous
    assert sum(hasattr(entry, "nominal") for entry in new.controllers.values()) == 3
    assert {p.name for p in out.iterdir()} >= {"scenario.yaml", "plan.json", "summary.txt",
                                                "tensions.png", "phase_plane.png"}


@pytest.mark.parametrize("extra, words", [
    (["--margin", "2600"], ["--margin 2600 N", "is empty", "<= 2500 N"]),
    (["--margin", "2400"], ["move 1", "--margin 2400 N", "at rest", "s = "]),
    (["--scenario-text", "{payload: {pick_time: 20.5}}"], ["move 3", "overlaps"]),
    (["--scenario-text", "{trajectory: [{time: 0, pose: [0, 0, 1, 0, 0, 0]}, "
      "{time: 5, pose: [7.0, 5.2, 5.0, 0, 0, 0]}]}"],
     ["move 1", "leaves the wrench-feasible workspace", "s = ", "cable"]),
])
def test_plan_refuses_bad_input_and_writes_nothing(tmp_path, capsys, extra, words):
    """A margin emptying the box, a segment infeasible at rest with the margin, a pick during a
    move, a path out of the wrench-feasible workspace: exit 2, a message naming the move, the
    point and the constraint, and no results folder."""
    out = tmp_path / "plan"
    assert cli.main(["plan", str(SCENARIO), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, err
    assert not out.exists()


def test_study_moves_of_the_shipped_path():
    """Five moves; the third (B -> C) carries the 110 kg pallet, the others nothing."""
    scenario = load_scenario(SCENARIO)
    moves = plan_study.moves_of(scenario, cogiro())
    assert [m.carried_kg for m in moves] == [0.0, 0.0, 110.0, 0.0, 0.0]
    assert [m.shipped for m in moves] == [6.0, 5.0, 10.0, 4.0, 8.0]


def test_rests_set_by_option_carry_the_pick_and_the_drop():
    """With every rest 2 s, the pick keeps its place in its rest in proportion (the lift, 1 s,
    still inside it): B's rest was 14-21 s with the lift at 19-20 s, 5 of the 6 s a lift can
    start in; the drop's 40 s, in 31-42 s, was 9 of 10."""
    scenario = load_scenario(SCENARIO)
    durations = {1: 1.0, 3: 1.0, 5: 1.0, 7: 1.0, 9: 1.0}         # the five moves, 1 s each
    times = plan_study._retimed_times(scenario, durations, 2.0)
    assert np.diff(times).tolist() == [2.0, 1.0] * 5 + [2.0]
    pick = plan_study._moved(19.0, scenario, times, 1.0, 2.0)
    drop = plan_study._moved(40.0, scenario, times, 1.0, 2.0)
    assert pick - times[4] == pytest.approx(5.0 / 6.0)
    assert drop - times[6] == pytest.approx(0.9)
