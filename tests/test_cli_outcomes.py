"""What the command line says about a run and its scenario, tried as a newcomer would.

- The realistic plant's sections are checked at load: a bad value (a negative cable mass) and a
  physically impossible truth (150 t of rope, a calibration error of metres) are refused before
  anything runs, exit code 2, naming the field and the limit; a valid but implausible value (a
  drawing-point mu of 5, a calibration error of centimetres) is run with a warning.
- A run that ran to the end with failures counted says so: the failure line `compare` prints,
  a warning, the status ``complete_with_failures`` and exit code 3.
- `--controller adaptve` gets a "did you mean"; an interrupted run of the paper's experiment is
  not printed beside the paper's 60 s column; the first run says it compiles the kernels.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import _cache, cli
from cdpr_drake.config import load_scenario
from cdpr_drake.results.metrics import FAILURE_COUNTS, compute_metrics

ROOT = Path(__file__).resolve().parent.parent
REALISTIC = str(ROOT / "scenarios" / "cogiro_realistic.yaml")
STATIC_HOLD = str(ROOT / "scenarios" / "static_hold.yaml")
PAPER = str(ROOT / "scenarios" / "cogiro_pick_and_place.yaml")
#: A 3 t payload picked at once by the static hold, run anyway: the cables go over t_max.
OVERLOADED = ("{duration: 0.2, payload: {mass: 3000.0, pick_time: 0.0, drop_time: 10.0, transition: 0.05}, "
              "faults: {allow_infeasible_trajectory: true}}")


def run(capsys, *argv):
    """(exit code, stdout, stderr) of `cdpr-drake ARGV`."""
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("text, needle", [
    ("{plant: {cables: !ElasticCables {linear_mass: [-0.1]}}}",
     "plant.cables.linear_mass = [-0.1]; one value or 8 values (finite, >= 0) required"),
    ("{plant: {cables: !ElasticCables {linear_mass: [1.0e4]}}}",
     "plant.cables.linear_mass = [10000.0]: the simulated truth cannot hold its platform at rest at "
     "the initial pose"),
    ("{plant: {geometry_error: {exit_points_std: 5.0}}}",
     "plant.geometry_error.exit_points_std = 5.0: a calibration error of 5 m; at most 5% of the robot's size"),
    ("{plant: {geometry_error: {exit_points_std: 0, attachment_points_std: 0, attachment_point_offsets: "
     "[[0, 0, 0.2], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]}}}",
     "plant.geometry_error.attachment_point_offsets = [[0.0, 0.0, 0.2], [0.0, 0.0, 0.0]"),
])
def test_an_impossible_truth_is_refused_at_load_naming_the_field(capsys, tmp_path, text, needle):
    code, stdout, stderr = run(capsys, "simulate", REALISTIC, "--scenario-text", text, "--out", tmp_path / "r")
    assert code == cli.EXIT_USAGE, stderr
    assert stderr.count("\n") == 1 and "scenario refused" in stderr and needle in stderr, stderr
    assert "internal error" not in stderr and not (tmp_path / "r").exists()   # nothing ran


def test_the_static_start_check_refuses_what_the_plant_could_not_hold():
    """The limit of the cable-mass check is the tension distribution's: the 8 cables carry the
    platform and their lumped mass up to t_max = 5000 N each (~3.1 t at the start with CoGiRo's
    geometry); 1 kg/m (a 7.5 m chord: ~30 kg on the platform) runs, 500 kg/m does not."""
    load_scenario(REALISTIC, overrides=["{plant: {cables: !ElasticCables {linear_mass: 1.0}}}"])
    with pytest.raises(ValueError, match="cannot hold its platform"):
        load_scenario(REALISTIC, overrides=["{plant: {cables: !ElasticCables {linear_mass: 500.0}}}"])


def test_implausible_values_run_with_a_warning_naming_the_field(capsys, tmp_path):
    code, _, stderr = run(capsys, "diagram", REALISTIC, "--scenario-text",
                          "{plant: {drawing_point_friction: {coefficient: 5.0}, "
                          "geometry_error: {exit_points_std: 0.05}}}", "--out", tmp_path / "d.dot")
    assert code == 0
    warnings = [line for line in stderr.splitlines() if line.startswith("cdpr-drake: warning: ")]
    assert len(warnings) == 2, stderr
    assert "plant.drawing_point_friction.coefficient = 5.0: above 1" in warnings[0]
    assert "plant.geometry_error.exit_points_std = 0.05: a calibration error of 0.05 m, above 2 cm" in warnings[1]
    code, _, stderr = run(capsys, "diagram", REALISTIC, "--out", tmp_path / "d.dot")
    assert code == 0 and "warning" not in stderr          # the shipped file's 0.08 and 3 mm


def test_a_run_with_failures_says_so_and_exits_3(capsys, tmp_path):
    code, stdout, stderr = run(capsys, "simulate", STATIC_HOLD, "--controller", "pd",
                               "--scenario-text", OVERLOADED, "--out", tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert code == cli.EXIT_WITH_FAILURES == 3
    assert metrics["status"] == "complete_with_failures" and metrics["partial"] is False
    assert metrics["overload_events"] > 0 and metrics["max_tension_n"] > 5000.0
    assert cli.failure_line("pd", metrics) in stdout          # compare's line
    assert f"samples over t_max {metrics['overload_events']}" in stdout
    assert f"completed with failures ({metrics['overload_events']} samples over t_max)" in stdout
    assert "cdpr-drake: warning: pd completed with failures" in stderr and "exit code 3" in stderr
    code, stdout, stderr = run(capsys, "compare", STATIC_HOLD, "--controllers", "pd", "--scenario-text",
                               OVERLOADED, "--out", tmp_path / "c")
    assert code == 3 and cli.failure_line("pd", json.loads((tmp_path / "c" / "compare.json").read_text())["pd"]) in stdout
    assert "cdpr-drake: warning: pd completed with failures" in stderr


def test_a_clean_run_exits_0_and_prints_its_zero_counts(capsys, tmp_path):
    code, stdout, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.1}",
                               "--out", tmp_path)
    assert code == 0 and "warning" not in stderr
    assert "TD failures 0, slack samples 0, samples over t_max 0, FK failures 0" in stdout
    assert "\ncomplete; " in stdout


def test_the_exit_code_is_the_worst_status():
    assert cli._exit_code(["complete", "complete"]) == 0
    assert cli._exit_code(["complete", "complete_with_failures"]) == cli.EXIT_WITH_FAILURES
    assert cli._exit_code(["complete_with_failures", "failed"]) == cli.EXIT_FAILED
    assert cli._exit_code(["failed", "interrupted"]) == cli.EXIT_INTERRUPTED
    assert "3 every run ran to the end but one counted failures" in " ".join(cli.EPILOG.split())


def test_a_drum_side_tension_over_t_max_is_an_overload(model):
    """Two samples, platform side within t_max, the drum side (past a drawing point's
    friction) of cable 3 over it in the second: one overload sample."""
    m, t = model.num_cables, np.array([0.0, 0.001])
    pose = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (2, 1))
    q = np.zeros((2, m))
    tensions = np.full((2, m), 1000.0)
    drum = tensions.copy()
    drum[1, 3] = model.tension_max[3] + 1.0
    logs = {"pose": (t, pose), "pose_desired": (t, pose), "q": (t, q), "q_desired": (t, q),
            "td_failures": (t, np.zeros((2, 1))), "slack_cables": (t, np.zeros((2, 1))),
            "fk_failures": (t, np.zeros((2, 1))), "tensions": (t, tensions),
            "motor_torque": (t, np.zeros((2, m)))}
    assert compute_metrics(model, logs)["overload_events"] == 0
    metrics = compute_metrics(model, {**logs, "drum_tensions": (t, drum)})
    assert metrics["overload_events"] == 1 and metrics["first_overload_s"] == 0.001
    assert set(FAILURE_COUNTS) - {"plant_solver_failures"} <= set(metrics)   # that one: catenary plants


def test_an_unknown_controller_gets_a_did_you_mean(capsys, tmp_path):
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--controller", "adaptve", "--out", tmp_path)
    assert code == cli.EXIT_USAGE and stderr.count("\n") == 1
    assert "--controller 'adaptve': not a controller of the scenario; did you mean 'adaptive'? one of" in stderr
    code, _, stderr = run(capsys, "compare", STATIC_HOLD, "--controllers", "pd", "fedforward", "--out", tmp_path)
    assert code == cli.EXIT_USAGE and "did you mean 'feedforward'?" in stderr


def test_an_interrupted_paper_run_is_not_shown_beside_the_papers_column(capsys, monkeypatch, tmp_path):
    """The paper's experiment interrupted at 1 s (Ctrl-C from the progress callback): no
    'paper' column beside its 1 s of metrics, and the note says why."""
    def progress(self, sim_time, wall):
        if sim_time >= 1.0 - 1e-9:
            raise KeyboardInterrupt
    monkeypatch.setattr(cli.Progress, "__call__", progress)
    code, stdout, _ = run(capsys, "simulate", PAPER, "--controller", "pd", "--out", tmp_path)
    assert code == cli.EXIT_INTERRUPTED
    assert "  paper" not in stdout
    assert "(no 'paper' column: the paper's Table I is for its whole 60 s pick-and-place; the run " \
           "stopped at t = 1.00 s)" in stdout


def test_the_first_run_says_it_compiles_the_kernels(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "kernels_cold", lambda: True)
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.05}",
                          "--out", tmp_path)
    assert code == 0
    assert stderr.count("cdpr-drake: compiling the kernels once, about a minute") == 1
    monkeypatch.undo()
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.05}",
                          "--out", tmp_path)
    assert code == 0 and "compiling" not in stderr         # compiled and cached by now


def test_cold_means_no_cached_index_of_any_compiled_module(tmp_path):
    (tmp_path / "sub" / "__pycache__").mkdir(parents=True)
    assert _cache.cold(tmp_path, ("a", "sub/b"))
    (tmp_path / "sub" / "__pycache__" / "b.kernel-12.py311.nbi").write_bytes(b"")
    assert not _cache.cold(tmp_path, ("a", "sub/b"))
    assert _cache.cold(tmp_path, ("a",))


@pytest.mark.parametrize("text, needle", [
    ("{plant: {friction: {mu: -1.0}}}", "plant.friction.mu: -1.0 given; a positive number"),
    ("{controllers: {pd: !JointPDConfig {}, feedforward: !DualSpaceFeedforwardConfig {nominal: {mu: 0.0}}}}",
     "controllers.feedforward.nominal.mu: 0.0 given; a positive number"),
    ("{controllers: {composite: !DualSpaceCompositeAdaptiveConfig {kappa: -1.0}}}",
     "controllers.composite.kappa: -1.0 given; a finite weight >= 0 required"),
])
def test_fields_once_checked_only_when_the_blocks_were_built_are_refused_at_load(capsys, tmp_path, text, needle):
    code, _, stderr = run(capsys, "diagram", PAPER, "--scenario-text", text, "--out", tmp_path / "d.dot")
    assert code == cli.EXIT_USAGE and "scenario refused" in stderr and needle in stderr, stderr


def test_a_sweep_with_a_run_that_counted_failures_exits_3(capsys, tmp_path):
    """The sweep's exit code is its worst run's: the overloaded run completes with failures."""
    text = OVERLOADED[:-1] + ", sweep: {grid: {payload.mass: [0.0, 3000.0], controller: [pd]}}}"
    code, stdout, stderr = run(capsys, "sweep", STATIC_HOLD, "--scenario-text", text, "--workers", "1",
                               "--out", tmp_path)
    rows = (tmp_path / "runs.csv").read_text().splitlines()
    assert code == cli.EXIT_WITH_FAILURES, stderr
    assert sum("complete_with_failures" in r for r in rows[1:]) == 1 and len(rows) == 3
    assert "0 not complete" in stdout
    assert "cdpr-drake: warning: 1 of 2 runs completed with failures" in stderr
