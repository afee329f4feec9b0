"""Tests of the wrench-feasible workspace: verdicts against brute force, the capacity margin and
the largest payload against independent LPs, the grid, its files, Ctrl-C, the pool, the CLI."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import cli, tension, workspace
from cdpr_drake.tension import distribution
from cdpr_drake.studies import workspace_results
from cdpr_drake.dynamics import body_parameters, gravity_wrench, platform_parameters, to_base_frame
from cdpr_drake.kinematics import rotation, wrench_matrix
from cdpr_drake.model import CdprModel
from conftest import BROWSER_ARGS, BROWSER_TIMEOUT_S

T_MAX = 5000.0
LOAD_COM = (0.0, 0.0, -0.3)


@pytest.fixture
def scenario_path():
    """The paper's scenario: a 110 kg pallet 0.3 m under P, the pick-and-place path."""
    return Path(__file__).resolve().parents[1] / "scenarios" / "cogiro_pick_and_place.yaml"


def random_poses(rng, count, tilt=0.3):
    """Positions over CoGiRo's whole frame box (most of it infeasible near the top and the
    posts) and orientations up to ``tilt`` rad."""
    return np.column_stack((rng.uniform(-7.4, 7.4, count), rng.uniform(-5.5, 5.5, count),
                            rng.uniform(0.0, 5.4, count), rng.uniform(-tilt, tilt, (count, 3))))


def corner_wrenches(model, pose, required):
    """Every wrench of the required set at ``pose`` (both masses, every box corner)."""
    return [workspace.static_wrench(model, pose, mu, required.payload_com)[0] + d
            for mu in required.masses for d in required.corners()]


def lp_margin(W, f, t_min=0.0, t_max=T_MAX):
    """The capacity margin of one wrench by the numpy enumeration of the min-max LP."""
    tp, N = tension.particular_and_null_space(W, f)
    work = np.column_stack((N, t_min - tp, t_max - tp, tp))
    return -distribution._min_max_violation(work)[2]


def test_static_wrench_is_minus_the_gravity_wrench(model):
    """f(x, mu) against dynamics' gravity wrench of the platform plus a payload body."""
    rng = np.random.default_rng(1)
    poses = random_poses(rng, 20)
    got = workspace.static_wrench(model, poses, 110.0, LOAD_COM)
    for pose, f in zip(poses, got):
        Q = rotation(pose[3:6])
        theta = platform_parameters(model.platform_mass, model.platform_com,
                                    model.platform_inertia, Q)
        theta = theta + to_base_frame(body_parameters(110.0, np.array(LOAD_COM), np.eye(3)), Q)
        np.testing.assert_allclose(f, -gravity_wrench(theta, model.gravity), atol=1e-9)


def test_feasible_matches_brute_force(model):
    """The verdict of 3000 random pose-wrench pairs (platform, 0-300 kg, a dynamic part)
    against brute force (every crossing of the bound lines): no mismatch; one broadcast
    wrench and other bounds too."""
    rng = np.random.default_rng(19)
    poses = random_poses(rng, 3000)
    wrenches = np.array([workspace.static_wrench(model, p, rng.uniform(0, 300), LOAD_COM)[0]
                         for p in poses]) + rng.uniform(-200.0, 200.0, (3000, 6))
    got = workspace.feasible(model, poses, wrenches)
    brute = np.array([tension.distribute(wrench_matrix(model, p), f, 0.0, T_MAX,
                                         "brute_force").feasible for p, f in zip(poses, wrenches)])
    assert (got == brute).all()
    assert 500 < got.sum() < 2500
    one = workspace.feasible(model, poses[:300], wrenches[0], t_min=50.0, t_max=3000.0)
    brute = [tension.distribute(wrench_matrix(model, p), wrenches[0], 50.0, 3000.0,
                                "brute_force").feasible for p in poses[:300]]
    assert (one == np.array(brute)).all() and 20 < one.sum() < 280


@pytest.fixture(scope="module")
def small_grid(model):
    """A coarse grid over the frame (a 1.2 m step, two orientations) for 0-200 kg with a
    dynamic box on x and z."""
    required = workspace.RequiredWrenches((0.0, 200.0), LOAD_COM, (80.0, 0, 150.0, 0, 0, 0))
    result = workspace.analyze(model, step=1.2, required=required,
                               orientations=((0, 0, 0), (0.1, -0.05, 0.2)))
    return required, result


def test_grid_margin_is_the_least_lp_margin_and_decides_feasibility(model, small_grid):
    required, result = small_grid
    assert result.required.count == 8 and not result.interrupted and result.done.all()
    assert result.unusable == 0 and result.lp_failures == 0
    x, y, z = result.axes
    checked = 0
    for i, j, k in np.ndindex(result.margin.shape):
        if (i + 2 * j + 3 * k) % 5:
            continue                       # a fifth of the grid keeps the test fast
        for o, angles in enumerate(result.orientations):
            pose = np.r_[x[i], y[j], z[k], angles]
            W = wrench_matrix(model, pose)
            fs = corner_wrenches(model, pose, required)
            expect = min(lp_margin(W, f) for f in fs)
            assert result.margin_by_orientation[i, j, k, o] == pytest.approx(expect, rel=1e-9,
                                                                             abs=1e-6)
            verdict = all(tension.distribute(W, f, 0.0, T_MAX, "brute_force").feasible
                          for f in fs)
            assert verdict == (expect >= -result.tolerance)
            checked += 1
    assert checked > 100
    assert result.margin.shape == result.feasible.shape == (len(x), len(y), len(z))
    np.testing.assert_array_equal(result.margin, result.margin_by_orientation.min(axis=-1))
    # the cells tile the box: the volume is a midpoint rule of the feasible set in it
    low, high = workspace.frame_box(model)
    for w, lo, hi in zip(result.cell_widths(), low, high):
        assert w.sum() == pytest.approx(hi - lo) and np.all(w > 0) and np.all(w <= 1.2 + 1e-12)
    cells = np.multiply.outer(np.multiply.outer(*result.cell_widths()[:2]), result.cell_widths()[2])
    assert result.volume == pytest.approx(cells[result.feasible].sum()) and result.volume > 0


def test_largest_payload_is_where_feasibility_ends(model, small_grid):
    """Just below the reported mass every corner is feasible, just above one is not."""
    required, result = small_grid
    x, y, z = result.axes
    seen = 0
    for i, j, k in zip(*np.nonzero(result.feasible)):
        if seen == 25:
            break
        for o, angles in enumerate(result.orientations):
            mu = result.payload_by_orientation[i, j, k, o]
            pose = np.r_[x[i], y[j], z[k], angles]
            W = wrench_matrix(model, pose)

            def held(mass):
                return all(tension.distribute(W, workspace.static_wrench(
                    model, pose, mass, LOAD_COM)[0] + d, 0.0, T_MAX, "brute_force").feasible
                    for d in required.corners())

            assert mu >= 200.0 - 1e-6             # feasible for the whole range
            assert held(mu - 1e-3 * max(1.0, mu)) and not held(mu + 1e-3 * max(1.0, mu))
        seen += 1
    assert seen == 25
    assert np.all(result.payload[result.feasible] >= 200.0 - 1e-6)


def test_ctrl_c_keeps_what_is_done(model, monkeypatch):
    real = workspace._chunk_task
    calls = []

    def interrupted_at_the_third(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(workspace, "_chunk_task", interrupted_at_the_third)
    result = workspace.analyze(model, step=0.8, chunk=300)
    assert result.interrupted and result.done.sum() == 600
    assert np.isnan(result.margin[~result.done]).all() and not result.feasible[~result.done].any()
    monkeypatch.setattr(workspace, "_chunk_task", real)
    whole = workspace.analyze(model, step=0.8, chunk=300)
    np.testing.assert_array_equal(whole.margin[result.done], result.margin[result.done])


def test_process_pool_gives_the_same_grid(model):
    from cdpr_drake.experiment.sweep_runner import process_pool
    here = workspace.analyze(model, step=1.0, chunk=400)
    pool = process_pool(1, max_tasks_per_child=100)      # one spawned worker: the path
    try:
        pooled = workspace.analyze(model, step=1.0, chunk=400, executor=pool)
    finally:
        pool.shutdown(wait=True)
    assert pooled.margin.tobytes() == here.margin.tobytes()
    assert pooled.payload.tobytes() == here.payload.tobytes()


@pytest.fixture(scope="module")
def run_folder(model, tmp_path_factory):
    """The results folder of a coarse (1 m) analysis of the paper's scenario, 0-110 kg."""
    from cdpr_drake.config import load_scenario
    out = tmp_path_factory.mktemp("workspace")
    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "cogiro_pick_and_place.yaml"
    path = workspace_results.path_positions(load_scenario(scenario))
    summary = workspace_results.run(model, out, path=path, step=1.0,
                                    required=workspace.RequiredWrenches((0.0, 110.0), LOAD_COM))
    return out, path, summary


def test_run_writes_every_output(run_folder):
    tmp_path, path, summary = run_folder
    data = np.load(tmp_path / "workspace.npz")
    assert float(data["volume_m3"]) == pytest.approx(summary["volume_m3"])
    assert data["feasible"].sum() == summary["feasible_positions"]
    rows = np.loadtxt(tmp_path / "poses.csv", delimiter=",", skiprows=1)
    assert len(rows) == data["done"].size
    assert (rows[:, 8] == (rows[:, 6] >= -summary["tolerance_n"])).all()
    assert rows[:, 8].sum() == summary["feasible_positions"]
    assert json.loads((tmp_path / "summary.json").read_text())["volume_m3"] == summary["volume_m3"]
    assert [s["z_m"] for s in summary["slices"]] == [1.0, 1.5, 2.0]     # the path's heights
    for s in summary["slices"]:
        assert (tmp_path / s["file"]).stat().st_size > 10_000
    assert summary["path_samples_feasible"] == [len(path), len(path)]
    assert 'id="cdpr-legend"' in (tmp_path / "workspace.html").read_text()


@pytest.mark.requires_program("chromium")
def test_point_cloud_renders_in_headless_chromium(run_folder, tmp_path):
    """workspace.html through the replay's browser check (tools/check_replay.py): no console
    error, Meshcat's canvas and the legend in the DOM, a screenshot with the coloured cloud."""
    out, _, _ = run_folder
    tool = Path(__file__).resolve().parents[1] / "tools" / "check_replay.py"
    done = subprocess.run([sys.executable, str(tool), str(out / "workspace.html"), "--screenshot",
                           str(tmp_path / "cloud.png"), *BROWSER_ARGS], capture_output=True, text=True,
                          timeout=BROWSER_TIMEOUT_S + 60)
    assert done.returncode == 0 and "check_replay: PASS" in done.stdout, done.stdout + done.stderr


def test_bad_inputs_are_refused_with_the_field(model):
    with pytest.raises(ValueError, match="poses"):
        workspace.feasible(model, np.zeros((3, 5)), np.zeros(6))
    with pytest.raises(ValueError, match="poses: non-finite"):
        workspace.feasible(model, np.full(6, np.nan), np.zeros(6))
    with pytest.raises(ValueError, match="wrenches: 2 given for 3 poses"):
        workspace.feasible(model, np.zeros((3, 6)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match="t_min <= t_max"):
        workspace.feasible(model, np.zeros(6), np.zeros(6), t_min=10.0, t_max=5.0)
    with pytest.raises(ValueError, match="masses"):
        workspace.RequiredWrenches((50.0, 10.0))
    with pytest.raises(ValueError, match="dynamic"):
        workspace.RequiredWrenches(dynamic=(1.0, -1.0, 0, 0, 0, 0))
    with pytest.raises(ValueError, match="step"):
        workspace.analyze(model, step=0.0)
    seven = CdprModel(exit_points=model.exit_points[:7], attachment_points=model.attachment_points[:7],
                      winch_ratios=0.02, motor_inertia=0.0, tension_min=0.0, tension_max=T_MAX,
                      platform_mass=90.0, platform_com=np.zeros(3), platform_inertia=np.eye(3))
    with pytest.raises(ValueError, match="8 cables required"):
        workspace.feasible(seven, np.zeros(6), np.zeros(6))


def test_cli_workspace(scenario_path, tmp_path, capsys):
    out = tmp_path / "ws"
    code = cli.main(["workspace", str(scenario_path), "--out", str(out), "--step", "1.5",
                     "--mass-max", "300", "--slice", "2.0", "--workers", "1"])
    assert code == 0
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["masses_kg"] == [0.0, 300.0] and summary["payload_com_m"] == [0.0, 0.0, -0.3]
    assert f"{summary['volume_m3']:.1f} m^3" in text and (out / "slice_z2.00.png").is_file()
    assert cli.main(["workspace", str(scenario_path), "--out", str(out), "--step", "-1"]) == 2
    assert "step" in capsys.readouterr().err
