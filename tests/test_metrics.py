"""Tests of the Table I metrics (metrics.py) on synthetic logs whose answers are known by hand."""

import math

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.experiment.diagram import LOGGED_SIGNALS
from cdpr_drake.results.metrics import (METRIC_KEYS, compute_metrics, estimated_errors, max_rms,
                                        rotation_angles)
from cdpr_drake.model import cogiro

N = 1000          # samples; a multiple of 4, so a sine sampled over one period hits its peak
PERIOD = 1e-3     # s
TIMES = np.arange(N) * PERIOD
SIZES = {"pose": 6, "twist": 6, "q": 8, "qdot": 8, "tensions": 8, "drum_tensions": 8,
         "measured_tensions": 8, "slack_cables": 1,
         "pose_desired": 6, "twist_desired": 6, "q_desired": 8, "qdot_desired": 8, "payload": 10,
         "wrench_command": 6, "pose_estimate": 6, "fk_failures": 1, "td_tensions": 8,
         "td_feasible": 1, "td_failures": 1, "motor_torque": 8}


@pytest.fixture(scope="module")
def model():
    return cogiro()


@pytest.fixture
def rng():
    return np.random.default_rng(20130611)


def desired_poses() -> np.ndarray:
    """A slow pass through the workspace with a varying attitude (so Q_d is not the identity)."""
    s = TIMES / TIMES[-1]
    return np.column_stack([-1.0 + 2.0 * s, 0.5 * np.sin(math.pi * s), 1.5 + 0.3 * s,
                            0.05 * s, -0.04 * s, 0.1 * np.sin(math.pi * s)])


def make_logs(model, pose, pose_desired) -> dict:
    """A logs dict with every signal of diagram.LOGGED_SIGNALS, (TIMES, values (N, k)).

    The encoders read the true pose (q from eq. 1-2), the references read the desired one;
    tensions, torques and counters are set to known values.
    """
    assert set(SIZES) == set(LOGGED_SIGNALS)
    logs = {name: (TIMES.copy(), np.zeros((N, k))) for name, k in SIZES.items()}
    logs["pose"] = (TIMES.copy(), np.array(pose, dtype=float))
    logs["pose_desired"] = (TIMES.copy(), np.array(pose_desired, dtype=float))
    logs["q"] = (TIMES.copy(), np.array([
        kinematics.motor_angles(model, kinematics.cable_lengths(model, x)) for x in pose]))
    logs["q_desired"] = (TIMES.copy(), np.array([
        kinematics.motor_angles(model, kinematics.cable_lengths(model, x)) for x in pose_desired]))
    tensions = np.full((N, 8), 400.0)
    tensions[10, 3], tensions[20, 5] = -12.5, 4321.0
    logs["tensions"] = (TIMES.copy(), tensions)
    torque = np.full((N, 8), 9.0)
    torque[30, 1] = -17.25
    logs["motor_torque"] = (TIMES.copy(), torque)
    return logs


def with_position_offset(pose_desired, offset) -> np.ndarray:
    pose = pose_desired.copy()
    pose[:, 0:3] += offset
    return pose


def with_rotation_offset(pose_desired, axis, angle) -> np.ndarray:
    """Q = Q_d Rot(axis, angle), the desired orientation rotated by ``angle`` about ``axis``."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K  # Rodrigues
    pose = pose_desired.copy()
    for k in range(N):
        pose[k, 3:6] = kinematics.euler_from_rotation(kinematics.rotation(pose_desired[k, 3:6]) @ R)
    return pose


# --- position and orientation errors ---------------------------------------------------------

def test_constant_one_centimetre_offset(model):
    pose_d = desired_poses()
    offset = 0.01 * np.array([0.6, 0.0, -0.8])
    metrics = compute_metrics(model, make_logs(model, with_position_offset(pose_d, offset), pose_d))
    assert metrics["max_pte_mm"] == pytest.approx(10.0, abs=1e-9)
    assert metrics["rms_pte_mm"] == pytest.approx(10.0, abs=1e-9)
    assert metrics["max_ote_rad"] == pytest.approx(0.0, abs=1e-7)  # arccos near 1: ~1e-8 of rounding
    assert metrics["rms_ote_rad"] == pytest.approx(0.0, abs=1e-7)
    assert set(METRIC_KEYS) <= set(metrics)


def test_constant_orientation_offset(model):
    pose_d = desired_poses()
    pose = with_rotation_offset(pose_d, [1.0, -2.0, 0.5], 0.01)
    np.testing.assert_allclose(rotation_angles(pose_d, pose), 0.01, rtol=0, atol=1e-12)
    metrics = compute_metrics(model, make_logs(model, pose, pose_d))
    assert metrics["max_ote_rad"] == pytest.approx(0.01, abs=1e-12)
    assert metrics["rms_ote_rad"] == pytest.approx(0.01, abs=1e-12)
    assert metrics["max_pte_mm"] == pytest.approx(0.0, abs=1e-12)
    assert metrics["rms_pte_mm"] == pytest.approx(0.0, abs=1e-12)


def test_rotation_angles_is_symmetric_and_large_angles(rng):
    pose_d = np.tile([0.0, 0.0, 1.0, 0.1, -0.2, 0.3], (N, 1))
    for angle in (0.3, 1.0, 3.0):
        pose = with_rotation_offset(pose_d, rng.normal(size=3), angle)
        np.testing.assert_allclose(rotation_angles(pose_d, pose), angle, rtol=0, atol=1e-9)
        np.testing.assert_allclose(rotation_angles(pose, pose_d), angle, rtol=0, atol=1e-9)


def test_sinusoidal_error_has_rms_amplitude_over_root_two(model):
    pose_d = desired_poses()
    amplitude = 0.004  # m
    pose = pose_d.copy()
    pose[:, 1] += amplitude * np.sin(2 * math.pi * TIMES / (N * PERIOD))  # one full period
    metrics = compute_metrics(model, make_logs(model, pose, pose_d))
    assert metrics["max_pte_mm"] == pytest.approx(4.0, rel=1e-12)
    assert metrics["rms_pte_mm"] == pytest.approx(4.0 / math.sqrt(2.0), rel=1e-12)
    # The same by max_rms directly, with a sign change (max |v|, RMS of v).
    assert max_rms(-amplitude * np.sin(2 * math.pi * TIMES / (N * PERIOD))) == pytest.approx(
        (amplitude, amplitude / math.sqrt(2.0)), rel=1e-12)
    assert max_rms(np.array([3.0, -4.0])) == pytest.approx((4.0, math.sqrt(12.5)), rel=1e-15)


# --- events ----------------------------------------------------------------------------------

def test_failure_and_slack_counts_and_first_times(model):
    pose_d = desired_poses()
    logs = make_logs(model, pose_d, pose_d)
    failures = np.zeros((N, 1))  # the TD's cumulative counter: first failure at sample 250
    failures[250:, 0] = 1.0
    failures[400:, 0] = 2.0
    failures[401:, 0] = 5.0
    logs["td_failures"] = (TIMES.copy(), failures)
    slack = np.zeros((N, 1))     # cables slack at each sample (not cumulative)
    slack[123, 0] = 2.0
    slack[124, 0] = 1.0
    slack[700:705, 0] = 3.0
    logs["slack_cables"] = (TIMES.copy(), slack)
    fk = np.zeros((N, 1))
    fk[900:, 0] = 7.0
    logs["fk_failures"] = (TIMES.copy(), fk)
    metrics = compute_metrics(model, logs)
    assert metrics["td_failures"] == 5
    assert metrics["first_td_failure_s"] == pytest.approx(0.250, abs=1e-12)
    assert metrics["slack_events"] == 7          # samples with at least one slack cable
    assert metrics["first_slack_s"] == pytest.approx(0.123, abs=1e-12)
    assert metrics["fk_failures"] == 7
    assert metrics["min_tension_n"] == -12.5
    assert metrics["max_tension_n"] == 4321.0
    assert metrics["max_abs_torque_nm"] == 17.25
    assert metrics["overload_events"] == 0 and metrics["first_overload_s"] is None  # 4321 < 5000 N


def test_tensions_over_t_max_are_counted(model):
    pose_d = desired_poses()
    logs = make_logs(model, pose_d, pose_d)
    tensions = logs["tensions"][1]
    tensions[40, 2] = model.tension_max[2] + 0.5    # over the limit
    tensions[41, 6] = np.nan                        # garbage counts too
    tensions[42, 1] = model.tension_max[1]          # on the limit: admissible
    tensions[43, 0:3] = model.tension_max[0:3] + 1.0  # three cables over: one sample
    metrics = compute_metrics(model, logs)
    assert metrics["overload_events"] == 3
    assert metrics["first_overload_s"] == pytest.approx(TIMES[40], abs=1e-12)


def test_no_events_give_zero_counts_and_no_first_times(model):
    pose_d = desired_poses()
    metrics = compute_metrics(model, make_logs(model, pose_d, pose_d))
    assert metrics["td_failures"] == 0 and metrics["first_td_failure_s"] is None
    assert metrics["slack_events"] == 0 and metrics["first_slack_s"] is None
    assert metrics["fk_failures"] == 0
    assert "final_mass_estimate_kg" not in metrics


def test_final_mass_estimate_from_the_adaptive_parameters(model):
    pose_d = desired_poses()
    logs = make_logs(model, pose_d, pose_d)
    theta = np.zeros((N, 26))  # [f_s (8), f_v (8), theta_x (10)]: m is column 16
    theta[:, 16] = np.linspace(91.058, 195.5, N)
    logs["parameter_estimates"] = (TIMES.copy(), theta)
    assert compute_metrics(model, logs)["final_mass_estimate_kg"] == pytest.approx(195.5, abs=1e-12)


def test_drum_tension_and_cable_stretch_extremes(model):
    """The drum-side tension's maximum [N]; with elastic cables the stretch's extremes [mm]
    (a negative stretch is a slack cable, counted by slack_events from the plant's count)."""
    pose_d = desired_poses()
    logs = make_logs(model, pose_d, pose_d)
    drum = np.full((N, 8), 500.0)
    drum[40, 6] = 1234.5
    logs["drum_tensions"] = (TIMES.copy(), drum)
    metrics = compute_metrics(model, logs)
    assert metrics["max_drum_tension_n"] == 1234.5
    assert "min_cable_stretch_mm" not in metrics          # rigid cables: no stretch logged
    stretch = np.full((N, 8), 0.012)
    stretch[50, 2], stretch[60, 4] = -0.0005, 0.0301
    logs["cable_stretch"] = (TIMES.copy(), stretch)
    metrics = compute_metrics(model, logs)
    assert metrics["min_cable_stretch_mm"] == pytest.approx(-0.5, abs=1e-12)
    assert metrics["max_cable_stretch_mm"] == pytest.approx(30.1, abs=1e-12)


# --- the paper's estimate e_x = -J^+ R e_q ------------------------------------------------------

def test_estimated_errors_invert_a_linear_joint_error_exactly(model, rng):
    """q_d - q = -R^-1 J e_x (eq. 1 and 3 with l = l0 - r q) gives back e_x exactly."""
    pose = desired_poses()[::50]
    e_x = rng.normal(size=(len(pose), 6)) * [3e-3, 3e-3, 3e-3, 2e-3, 2e-3, 2e-3]
    q = rng.normal(size=(len(pose), 8))
    q_d = q - np.array([kinematics.jacobian(model, x) @ e for x, e in zip(pose, e_x)]) \
        / model.winch_ratios
    pos, ori = estimated_errors(model, pose, q_d, q)
    np.testing.assert_allclose(pos, np.linalg.norm(e_x[:, 0:3], axis=1), rtol=1e-9, atol=0)
    np.testing.assert_allclose(ori, np.linalg.norm(e_x[:, 3:6], axis=1), rtol=1e-9, atol=0)


@pytest.mark.parametrize("size", [1e-3, 1e-2])
def test_estimated_errors_recover_a_pose_error_to_first_order(model, size):
    """Encoders of the true pose x, references of x + e_x: the estimate is |e_x| + O(|e_x|^2)."""
    pose = desired_poses()
    direction = np.array([0.5, -0.3, 0.7, 0.0, 0.0, 0.0])
    e_x = size * direction / np.linalg.norm(direction)
    metrics = compute_metrics(model, make_logs(model, pose, pose + e_x))
    assert metrics["max_pte_mm"] == pytest.approx(1e3 * size, rel=1e-12)
    # The second-order remainder: l(x + e) - l(x) - J e ~ |e|^2 / l (l ~ 8 m), relative |e| / l.
    assert metrics["est_max_pte_mm"] == pytest.approx(1e3 * size, rel=0.05 * size / 1e-3)
    assert metrics["est_rms_pte_mm"] == pytest.approx(1e3 * size, rel=0.05 * size / 1e-3)
    assert metrics["est_max_ote_rad"] < 0.05 * size
    # An orientation error about z at o = 0, where S(o) = I (eq. 4): omega = e_o.
    pose0 = np.tile([0.0, 0.0, 1.5, 0.0, 0.0, 0.0], (N, 1))
    metrics = compute_metrics(model, make_logs(model, pose0, pose0 + [0, 0, 0, 0, 0, size]))
    assert metrics["max_ote_rad"] == pytest.approx(size, rel=1e-9)
    assert metrics["est_max_ote_rad"] == pytest.approx(size, rel=0.05 * size / 1e-3)
    assert metrics["est_max_pte_mm"] < 1e3 * 0.05 * size


def test_estimated_errors_match_a_per_sample_least_squares(model, rng):
    """The compiled pass agrees with numpy's per-sample lstsq of J e_x = -R e_q (an SVD solve) to
    1e-12 relative, over the workspace, with joint errors of the size a run produces."""
    low, high = np.array([-4.0, -3.0, 0.5, -0.2, -0.2, -0.2]), np.array([4.0, 3.0, 3.5, 0.2, 0.2, 0.2])
    pose = rng.uniform(low, high, size=(400, 6))
    q = rng.normal(size=(400, 8))
    q_d = q + rng.normal(scale=1e-2, size=(400, 8)) * rng.uniform(0.0, 1.0, size=(400, 1))
    pos, ori = estimated_errors(model, pose, q_d, q)
    for k in range(len(pose)):
        e_x = np.linalg.lstsq(kinematics.jacobian(model, pose[k]),
                              -model.winch_ratios * (q_d[k] - q[k]), rcond=None)[0]
        assert pos[k] == pytest.approx(np.linalg.norm(e_x[0:3]), rel=1e-12, abs=0)
        assert ori[k] == pytest.approx(np.linalg.norm(e_x[3:6]), rel=1e-12, abs=0)


def test_rotation_angles_are_the_per_sample_trace_formula(rng):
    """The vectorised angles equal arccos((tr(Q_d^T Q) - 1) / 2) sample by sample (3x3 products
    and np.trace): to 1e-12 relative above 1e-3 rad; near 0 to the rounding of arccos itself,
    which turns a rounding of c = cos(angle) by 2 eps into up to sqrt(4 eps) = 3e-8 rad."""
    pose_d, pose = rng.uniform(-0.5, 0.5, size=(300, 6)), rng.uniform(-0.5, 0.5, size=(300, 6))
    pose[:100, 3:6] = pose_d[:100, 3:6] + 1e-6 * rng.normal(size=(100, 3))  # near 0: arccos at 1
    one_by_one = np.array([np.arccos(min(1.0, max(-1.0, 0.5 * (np.trace(
        kinematics.rotation(od).T @ kinematics.rotation(o)) - 1.0))))
        for od, o in zip(pose_d[:, 3:6], pose[:, 3:6])])
    angles = rotation_angles(pose_d, pose)
    large = one_by_one > 1e-3
    assert large.sum() == 200
    np.testing.assert_allclose(angles[large], one_by_one[large], rtol=1e-12, atol=0)
    np.testing.assert_allclose(angles, one_by_one, rtol=0, atol=3e-8)


# --- refusals --------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_pose_raises_value_error(model, bad):
    pose_d = desired_poses()
    logs = make_logs(model, pose_d, pose_d)
    logs["pose"][1][500, 2] = bad
    with pytest.raises(ValueError, match="logs.pose"):
        compute_metrics(model, logs)


def test_empty_logs_raise_value_error(model):
    logs = {name: (np.zeros(0), np.zeros((0, k))) for name, k in SIZES.items()}
    with pytest.raises(ValueError, match="logs.pose"):
        compute_metrics(model, logs)


@pytest.mark.parametrize("paper", [True, False])
def test_table_i_columns_fit_the_longest_controller_title(paper):
    """Each value sits under its controller's title however long the titles are: every line
    of the table has the same length, and each row's values end where their column does."""
    from cdpr_drake.results.report import COLUMN_TITLES, table_i

    values = {"max_pte_mm": 12.345, "max_ote_rad": 1e-3, "rms_pte_mm": 1.5, "rms_ote_rad": 2e-4}
    names = ["pd", "feedforward", "adaptive", "composite"]
    lines = table_i({n: dict(values) for n in names}, paper=paper).splitlines()
    assert len({len(line) for line in lines}) == 1
    head = lines[0]
    for n in names:                     # each title is preceded by a blank: no two run together
        assert f" {COLUMN_TITLES.get(n, n)}" in head
    ends = [head.index(COLUMN_TITLES.get(n, n)) + len(COLUMN_TITLES.get(n, n)) for n in names]
    row = lines[2]
    for end in ends:                    # the column's last value ends under its title's end
        assert row[end - 1] != " " and (end == len(row) or row[end] == " ")


def test_ring_down_time_of_a_damped_sinusoid_after_a_load_step():
    """A tension that steps with the carried fraction and rings at 1.4 Hz decaying as
    e^(-sigma t): the ring-down time is the envelope's ln(10) / sigma from its first peak, to
    within half a period (|sin| reaches the 10 % level between its peaks); one that does not
    decay within the horizon is None; the events are the pick and the drop."""
    from cdpr_drake.results.metrics import RING_DOWN_HORIZON, payload_events, ring_down_times
    dt = 1e-3
    t = np.arange(0.0, 40.0, dt)
    mass = 110.0 * (np.clip((t - 10.0) / 0.3, 0, 1) - np.clip((t - 25.0) / 0.3, 0, 1))
    assert [name for name, _ in payload_events(t, mass)] == ["pick", "drop"]
    assert abs(payload_events(t, mass)[0][1] - 10.0) < 2 * dt
    w = 2 * np.pi * 1.4
    tensions = np.empty((t.size, 2))
    for i, sigma in enumerate((2.0, 0.05)):
        ring = np.where(t > 10.3, np.exp(-sigma * (t - 10.3)) * np.sin(w * (t - 10.3)), 0.0)
        ring += np.where(t > 25.3, np.exp(-sigma * (t - 25.3)) * np.sin(w * (t - 25.3)), 0.0)
        tensions[:, i] = 400.0 + 135.0 * mass / 110.0 + 60.0 * ring
    fast = ring_down_times(t, tensions[:, :1], mass)
    for event in ("pick", "drop"):
        assert abs(fast[event].time - np.log(10.0) / 2.0) < 0.5 / 1.4, fast[event].time
        assert 0.3 * 60.0 < fast[event].peaks[0] < 60.0    # the band-passed first swing
    assert ring_down_times(t, tensions, mass)["pick"].time is None      # the second cable rings on
    assert RING_DOWN_HORIZON > np.log(10.0) / 2.0
