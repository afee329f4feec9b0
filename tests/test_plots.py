"""The figures (plots.py): what marks the payload events, the COM in the platform frame, and the
helper processes of `Painter` drawing the very same files as this process."""

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.results import plots
from cdpr_drake.config import default_scenario_path, load_scenario
from cdpr_drake.experiment.simulation import simulate


@pytest.fixture(scope="module")
def short_run():
    scenario = load_scenario(default_scenario_path(), overrides=["{duration: 0.2}"])
    return scenario, simulate(scenario, controller="adaptive", keep_diagram=True)


def test_payload_events_are_the_scenario_pick_drop_and_fall():
    scenario = load_scenario(default_scenario_path())
    assert plots.payload_events(scenario) == [("pick", 19.0, 1.0), ("drop", 40.0, 1.0)]
    fall = load_scenario(default_scenario_path(), overrides=[
        "{faults: {payload_drop_time: 30.0, payload_drop_duration: 0.01}}"])
    assert plots.payload_events(fall) == [("pick", 19.0, 1.0), ("falls", 30.0, 0.01)]
    short = load_scenario(default_scenario_path(), overrides=["{duration: 5.0}"])
    assert plots.payload_events(short) == []  # neither happens within 5 s
    empty = load_scenario(default_scenario_path(), overrides=["{payload: {mass: 0.0}}"])
    assert plots.payload_events(empty) == []


def test_com_in_platform_frame_inverts_the_base_frame_first_moment(rng):
    """theta holds m and the base-frame first moment m Q delta (eq. 23); Q^T (m Q delta) / m."""
    n, m = 50, 8
    pose = rng.uniform(-0.4, 0.4, size=(n, 6))
    delta = rng.uniform(-0.3, 0.3, size=(n, 3))
    mass = rng.uniform(50.0, 300.0, size=n)
    theta = np.zeros((n, 2 * m + 10))
    theta[:, 2 * m] = mass
    theta[:, 2 * m + 1:2 * m + 4] = [mk * kinematics.rotation(x[3:6]) @ d for mk, x, d in zip(mass, pose, delta)]
    np.testing.assert_allclose(plots.com_in_platform_frame(pose, theta, m), delta, rtol=0, atol=1e-14)


def test_helper_processes_draw_the_same_files(short_run, tmp_path):
    scenario, run = short_run
    figures = plots.RunFigures.of(scenario, run.handles.model, "adaptive")
    names = {}
    for workers in (0, 2):
        out = tmp_path / f"workers{workers}"
        out.mkdir()
        painter = plots.Painter(workers)
        painter.draw(plots.run_jobs(figures, run.logs, out))
        names[workers] = painter.finish()
    expected = ["tracking_errors.png", "parameter_estimates.png", "cable_tensions.png", "pose_estimate.png",
                "motor_torques.png"]
    assert names[0] == expected and sorted(names[2]) == sorted(expected)
    for name in expected:
        assert (tmp_path / "workers2" / name).read_bytes() == (tmp_path / "workers0" / name).read_bytes(), name


def test_a_helper_that_fails_says_why_and_one_never_used_stops(tmp_path):
    painter = plots.Painter(1)
    painter.draw([(["x.png"], plots.motor_torques, ("pd", {}, tmp_path / "x.png", ()))])
    with pytest.raises(RuntimeError, match="drawing the figures failed: KeyError: 'motor_torque'"):
        painter.finish()
    idle = plots.Painter(1)
    assert idle.finish() == [] and idle.processes[0].returncode is not None


def test_helpers_share_the_figures_by_cost_the_same_way_every_time():
    """The costliest figure first, each to the least loaded helper: with Fig. 10 the two
    helpers get 6 and 6 (of `FIGURES`' costs), without it 4 and 4."""
    jobs = [([name], None, ()) for name in plots.FIGURES]
    for names in (jobs, [j for j in jobs if j[0] != ["parameter_estimates.png"]]):
        shares = plots._deal(names, 2)
        loads = [sum(plots.FIGURES[j[0][0]] for j in share) for share in shares]
        assert max(loads) - min(loads) == 0 and sum(len(s) for s in shares) == len(names)
        assert [[j[0] for j in s] for s in plots._deal(list(names), 2)] == [[j[0] for j in s] for s in shares]
