"""The desired trajectory: waypoints, C^2 joints, eq. 4 twists, Fig. 5's task, TrajectorySource."""

import numpy as np
import pytest

from cdpr_drake import _kernels, kinematics
from cdpr_drake.kinematics import euler_rate_matrix
from cdpr_drake.layouts import DESIRED_FIELDS, desired_layout
from cdpr_drake.systems.trajectory_source import TrajectorySource
from cdpr_drake.trajectory import (DROP_TIME, MINIMUM_JERK_COEFFICIENTS, PICK_TIME, Trajectory,
                                   Waypoint, minimum_jerk, pick_and_place)

#: A trajectory that translates and rotates, with a rest in the middle and unequal durations.
ROTATING = Trajectory([
    Waypoint(0.0, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
    Waypoint(2.0, [1.0, -0.5, 1.5, 0.2, -0.1, 0.3]),
    Waypoint(3.0, [1.0, -0.5, 1.5, 0.2, -0.1, 0.3]),
    Waypoint(4.5, [-0.5, 0.5, 2.0, -0.15, 0.2, -0.25]),
    Waypoint(7.0, [0.0, 0.0, 1.0, 0.1, 0.0, 0.0]),
])
JOINTS = [w.time for w in ROTATING.waypoints]


def test_minimum_jerk_coefficients_are_the_function():
    """The coefficient form (the payload schedule's exact polynomial) and the evaluated form."""
    s = np.polynomial.Polynomial(MINIMUM_JERK_COEFFICIENTS)
    for tau in np.linspace(0.0, 1.0, 101):
        value, rate, curvature = minimum_jerk(tau)
        assert value == pytest.approx(s(tau), abs=1e-15)
        assert rate == pytest.approx(s.deriv()(tau), abs=1e-13)
        assert curvature == pytest.approx(s.deriv(2)(tau), abs=1e-12)


def test_minimum_jerk_endpoints_and_clamp():
    assert minimum_jerk(0.0) == (0.0, 0.0, 0.0)
    assert minimum_jerk(1.0) == (1.0, 0.0, 0.0)
    assert minimum_jerk(-3.0) == (0.0, 0.0, 0.0)
    assert minimum_jerk(7.0) == (1.0, 0.0, 0.0)
    assert minimum_jerk(0.5)[0] == pytest.approx(0.5)
    # The derivatives are those of the polynomial (central differences).
    h = 1e-6
    for tau in (0.1, 0.37, 0.8):
        s_m, ds_m, _ = minimum_jerk(tau - h)
        s_p, ds_p, _ = minimum_jerk(tau + h)
        _, ds, dds = minimum_jerk(tau)
        assert ds == pytest.approx((s_p - s_m) / (2 * h), rel=1e-7)
        assert dds == pytest.approx((ds_p - ds_m) / (2 * h), rel=1e-6)


def test_passes_through_waypoints_at_rest():
    for w in ROTATING.waypoints:
        pose, twist, accel = ROTATING.evaluate(w.time)
        np.testing.assert_allclose(pose, w.pose, atol=1e-15)
        np.testing.assert_array_equal(twist, 0.0)
        np.testing.assert_array_equal(accel, 0.0)


def test_holds_the_end_poses_outside_the_time_span():
    for t, w in ((-5.0, ROTATING.waypoints[0]), (100.0, ROTATING.waypoints[-1])):
        pose, twist, accel = ROTATING.evaluate(t)
        np.testing.assert_array_equal(pose, w.pose)
        np.testing.assert_array_equal(twist, 0.0)
        np.testing.assert_array_equal(accel, 0.0)
    assert (ROTATING.start_time, ROTATING.end_time) == (0.0, 7.0)


def test_single_waypoint_is_a_constant_pose():
    still = Trajectory([Waypoint(1.0, [0.5, 0, 1, 0, 0, 0])])
    for t in (0.0, 1.0, 9.0):
        np.testing.assert_array_equal(still.evaluate(t)[0], [0.5, 0, 1, 0, 0, 0])


@pytest.mark.parametrize("t_joint", JOINTS)
def test_c2_across_segment_joints(t_joint):
    before = ROTATING.evaluate(t_joint - 1e-9)
    after = ROTATING.evaluate(t_joint + 1e-9)
    for a, b, tol in zip(before, after, (1e-12, 1e-12, 1e-7)):
        np.testing.assert_allclose(a, b, rtol=0, atol=tol)


@pytest.mark.parametrize("t", np.linspace(-0.5, 7.5, 33))
def test_twist_and_acceleration_match_finite_differences(t):
    h = 1e-5
    pose_m, twist_m, _ = ROTATING.evaluate(t - h)
    pose_p, twist_p, _ = ROTATING.evaluate(t + h)
    pose, twist, accel = ROTATING.evaluate(t)
    rates = (pose_p - pose_m) / (2 * h)
    np.testing.assert_allclose(twist[0:3], rates[0:3], atol=1e-8)
    np.testing.assert_allclose(twist[3:6], euler_rate_matrix(pose[3:6]) @ rates[3:6], atol=1e-8)
    # C^2 but not C^3: across a joint the jerk jumps, so the difference is only O(h) there.
    at_joint = min(abs(t - j) for j in JOINTS) < h
    tolerance = 1e2 * h if at_joint else 1e-7
    np.testing.assert_allclose(accel, (twist_p - twist_m) / (2 * h), atol=tolerance)


def test_accelerations_within_max_acceleration():
    bound = ROTATING.max_acceleration()
    h = 1e-4
    for t in np.linspace(0.0, 7.0, 3001):
        pose, _, accel = ROTATING.evaluate(t)
        assert np.all(np.abs(accel[0:3]) <= bound[0:3] * (1 + 1e-12))
        # The last entries bound the Euler-angle accelerations (second difference of the angles).
        o_ddot = (ROTATING.evaluate(t + h)[0] - 2 * pose + ROTATING.evaluate(t - h)[0])[3:6] / h**2
        assert np.all(np.abs(o_ddot) <= bound[3:6] + 1e-5)
    # The bound is the peak, attained at tau = (3 - sqrt 3)/6 of the fastest x segment (3 -> 4.5 s).
    tau = (3 - np.sqrt(3)) / 6
    _, _, accel = ROTATING.evaluate(3.0 + 1.5 * tau)
    assert abs(accel[0]) == pytest.approx(bound[0], rel=1e-12)


def test_pick_and_place_of_fig5():
    task = pick_and_place()
    assert (task.start_time, task.end_time) == (0.0, 60.0)
    assert task.max_acceleration()[2] <= 0.3
    times = np.arange(0.0, 60.0, 0.01)
    z_ddot = np.array([task.evaluate(t)[2][2] for t in times])
    assert np.max(np.abs(z_ddot)) <= 0.3
    expected = {"0": (0, 0, 1.0), "A": (-3.0, -1.5, 1.5), "B": (-1.5, -1.5, 1.5),
                "C": (2.5, 1.5, 2.0), "D": (1.0, 1.5, 2.0)}
    for name, (t0, t1) in {"0": (0.0, 2.0), "A": (8.0, 9.0), "B": (14.0, 21.0),
                           "C": (31.0, 42.0), "D": (46.0, 47.0)}.items():
        for t in np.linspace(t0, t1, 50):
            pose, twist, accel = task.evaluate(t)
            np.testing.assert_allclose(pose, [*expected[name], 0, 0, 0], atol=1e-15)
            np.testing.assert_array_equal(twist, 0.0)
            np.testing.assert_array_equal(accel, 0.0)
    # Back home at the end; the pick and the drop (with their 1 s lifts) fall in the rests.
    np.testing.assert_array_equal(task.evaluate(58.0)[0], [0, 0, 1.0, 0, 0, 0])
    assert 14.0 <= PICK_TIME and PICK_TIME + 1.0 <= 21.0
    assert 31.0 <= DROP_TIME and DROP_TIME + 1.0 <= 42.0
    # The forward move A -> B is along +x only, the backward move C -> D along -x only.
    np.testing.assert_allclose(task.evaluate(11.5)[1][1:], 0.0, atol=1e-15)
    assert task.evaluate(11.5)[1][0] > 0
    np.testing.assert_allclose(task.evaluate(44.0)[1][1:], 0.0, atol=1e-15)
    assert task.evaluate(44.0)[1][0] < 0


def test_pick_and_place_points_can_be_moved():
    task = pick_and_place(c=(2.0, 1.0, 2.5))
    np.testing.assert_array_equal(task.evaluate(35.0)[0][0:3], (2.0, 1.0, 2.5))
    with pytest.raises(ValueError, match=r"c: \(2.0, 1.0\) given; a finite position \(x, y, z\)"):
        pick_and_place(c=(2.0, 1.0))
    with pytest.raises(ValueError, match=r"home: 'up' given"):
        pick_and_place(home="up")


def test_evaluate_returns_fresh_arrays():
    pose, _, _ = ROTATING.evaluate(100.0)
    pose[0] = 99.0
    assert ROTATING.evaluate(100.0)[0][0] == 0.0
    with pytest.raises(ValueError):
        ROTATING.waypoints[0].pose[0] = 1.0


@pytest.mark.parametrize("waypoints, match", [
    ([], r"waypoints: none given; at least one waypoint required"),
    ([(0.0, np.zeros(6)), (2.0, np.zeros(6)), (2.0, np.ones(6))],
     r"waypoints\[2\].time: 2.0 given after waypoints\[1\].time = 2.0; strictly increasing"),
    ([(1.0, np.zeros(6)), (0.5, np.zeros(6))],
     r"waypoints\[1\].time: 0.5 given after waypoints\[0\].time = 1.0"),
    ([(0.0, np.zeros(5))], r"waypoints\[0\]: pose: shape \(5,\) given; 6 entries"),
    ([(0.0, np.zeros(6)), (1.0, [0, 0, np.nan, 0, 0, 0])],
     r"waypoints\[1\]: pose: .*non-finite"),
    ([(np.inf, np.zeros(6))], r"waypoints\[0\]: time: inf given; a finite time required"),
    ([(0.0,)], r"waypoints\[0\]: "),
    ([("soon", np.zeros(6))], r"waypoints\[0\]: waypoint: time 'soon' .* is not numeric"),
])
def test_invalid_waypoints_are_rejected(waypoints, match):
    with pytest.raises(ValueError, match=match):
        Trajectory(waypoints)


def test_invalid_time_is_rejected():
    with pytest.raises(ValueError, match=r"t: nan given; a finite time required"):
        ROTATING.evaluate(np.nan)


# --- TrajectorySource (the LeafSystem) --------------------------------------------------------

def _source(model, trajectory=ROTATING):
    source = TrajectorySource(model, trajectory)
    return source, source.CreateDefaultContext()


def _outputs(source, context):
    """The parts of the ``desired`` output, in the order of `DESIRED_FIELDS`."""
    desired = source.GetOutputPort("desired").Eval(context)
    rows = desired_layout(8).rows
    return [desired[rows[name]] for name in DESIRED_FIELDS]


def test_desired_layout_and_stacking():
    rows = desired_layout(8).rows
    assert list(rows) == list(DESIRED_FIELDS)
    assert [(r.start, r.stop) for r in rows.values()] == [(0, 6), (6, 12), (12, 18), (18, 26), (26, 34)]
    stacked = desired_layout(8).stack(twist_desired=np.arange(6.0), qdot_desired=np.full(8, 2.0))
    assert stacked.shape == (34,)
    np.testing.assert_array_equal(stacked[6:12], np.arange(6.0))
    np.testing.assert_array_equal(stacked[26:34], 2.0)
    assert not stacked[0:6].any() and not stacked[12:26].any()
    with pytest.raises(ValueError, match=r"pose: not a part of this layout; one of"):
        desired_layout(8).stack(pose=np.zeros(6))


def test_source_outputs_equal_trajectory_and_kinematics(model):
    source, context = _source(model)
    assert source.get_name() == "trajectory"
    for t in (-1.0, 0.7, 2.5, 3.9, 6.2, 9.0):
        context.SetTime(t)
        pose, twist, accel, q, qdot = _outputs(source, context)
        expected = ROTATING.evaluate(t)
        for got, want in zip((pose, twist, accel), expected):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_allclose(
            q, kinematics.motor_angles(model, kinematics.cable_lengths(model, expected[0])),
            rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            qdot, -(kinematics.jacobian(model, expected[0]) @ expected[1]) / model.winch_ratios,
            rtol=0, atol=1e-12)
    assert q.shape == qdot.shape == (model.num_cables,)


def test_source_qdot_is_the_time_derivative_of_q(model):
    source, context = _source(model)
    h = 1e-6
    for t in (0.5, 1.3, 3.6, 5.0):
        context.SetTime(t + h)
        q_plus = _outputs(source, context)[3].copy()
        context.SetTime(t - h)
        q_minus = _outputs(source, context)[3].copy()
        context.SetTime(t)
        np.testing.assert_allclose(_outputs(source, context)[4], (q_plus - q_minus) / (2 * h),
                                   rtol=1e-6, atol=1e-6)


def test_source_computes_once_per_time(model, monkeypatch):
    source, context = _source(model, ROTATING)
    calls = []
    kernel = _kernels.desired_into

    def counting(*args):
        calls.append(args[4])
        kernel(*args)

    monkeypatch.setattr(_kernels, "desired_into", counting)     # what the source's port calls
    for t in (0.5, 1.0, 1.5):
        context.SetTime(t)
        for _ in range(3):
            _outputs(source, context)
    assert calls == [0.5, 1.0, 1.5]
    # The outputs depend on time only: no input ports, nothing else invalidates them.
    assert source.num_input_ports() == 0


def test_source_rejects_bad_arguments(model):
    with pytest.raises(ValueError, match=r"trajectory: list given; a Trajectory required"):
        TrajectorySource(model, [])
    with pytest.raises(ValueError, match=r"model: NoneType given; a CdprModel required"):
        TrajectorySource(None, ROTATING)
