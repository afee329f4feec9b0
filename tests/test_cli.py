"""The `cdpr-drake` command line, run in-process with `cli.main([...])` on short runs (<= 0.3 s).

- simulate: the results folder (metrics.json with the Table I and failure keys, logs.npz,
  signals.csv, plots, diagram.dot/.svg, scenario.yaml); `simulate OUT/scenario.yaml`
  reproduces the metrics exactly; the custom 8-cable QP robot runs cleanly.
- compare: compare.json keyed pd/feedforward/adaptive with the same keys (and the adaptive
  mass estimate), table_i.txt; no paper column for a robot that is not CoGiRo.
- Ctrl-C (a KeyboardInterrupt raised from the progress callback): partial metrics with the
  reason, exit code 130, and `compare` stops there.
- Errors: a bad scenario gives exit code 2 and one line naming the field; a bad --controller
  or graph format 2; an unexpected exception 1 with a one-line message and no traceback.
- diagram: DOT always, SVG with Graphviz, a clear message without it; --help for newcomers;
  the progress bar only on a terminal.
- examples/custom_controller.py runs (0.2 s) and its controller beats the plain joint PD.
"""

import csv
import json
import os
import runpy
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import cli
from cdpr_drake.results import graph_files
from conftest import find_program

ROOT = Path(__file__).resolve().parent.parent
STATIC_HOLD = str(ROOT / "scenarios" / "static_hold.yaml")
PAPER = str(ROOT / "scenarios" / "cogiro_pick_and_place.yaml")
CUBE8 = str(ROOT / "scenarios" / "cube8_qp.yaml")
SHORT = "{duration: 0.3}"
METRIC_KEYS = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad", "td_failures",
               "slack_events", "min_tension_n", "max_tension_n", "sim_time_s", "wall_time_s")
TIMING_KEYS = ("wall_time_s", "total_wall_time_s", "real_time_factor")
HAVE_DOT = find_program("dot") is not None


def run(capsys, *argv):
    """(exit code, stdout, stderr) of `cdpr-drake ARGV`."""
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def cpu_seconds(pid: int) -> float:
    """The user + system CPU time [s] a process has used so far (Linux /proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def metrics_of(folder) -> dict:
    return json.loads((Path(folder) / "metrics.json").read_text())


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """`cdpr-drake compare` of the pick-and-place cut to 0.3 s (shared by several tests)."""
    out = tmp_path_factory.mktemp("compare")
    code = cli.main(["compare", PAPER, "--scenario-text", SHORT, "--out", str(out)])
    return code, out


def test_compare_writes_one_folder_per_controller_and_compare_json(compared):
    code, out = compared
    assert code == 0
    results = json.loads((out / "compare.json").read_text())
    assert list(results) == ["pd", "feedforward", "adaptive", "composite"]
    for name, metrics in results.items():
        for key in METRIC_KEYS:
            assert isinstance(metrics[key], (int, float)), (name, key)
        assert metrics["status"] == "complete" and metrics["partial"] is False
        assert metrics["sim_time_s"] == pytest.approx(0.3)
        assert metrics["td_failures"] == 0 and metrics["slack_events"] == 0
        assert metrics == metrics_of(out / name)
    assert 80.0 < results["adaptive"]["final_mass_estimate_kg"] < 100.0
    assert 80.0 < results["composite"]["final_mass_estimate_kg"] < 100.0
    assert "final_mass_estimate_kg" not in results["pd"]
    table = (out / "table_i.txt").read_text()
    assert "maximum PTE [mm]" in table and "sim" in table and "composite adaptive" in table
    # a 0.3 s cut of the paper's experiment is not the paper's: no paper column, and why
    assert "  paper" not in table and "the paper's Table I is for its 60 s pick-and-place" in table


def test_results_folder_contents(compared):
    _, out = compared
    folder = out / "adaptive"
    expected = {"metrics.json", "logs.npz", "tracking_errors.png", "motor_torques.png", "cable_tensions.png",
                "parameter_estimates.png", "pose_estimate.png", "diagram.dot", "scenario.yaml"} | ({"diagram.svg"} if HAVE_DOT else set())
    assert expected <= {p.name for p in folder.iterdir()}
    assert "parameter_estimates.png" not in {p.name for p in (out / "pd").iterdir()}
    assert "signals.csv" not in {p.name for p in folder.iterdir()}  # only with --csv
    for name in expected:
        assert (folder / name).stat().st_size > 0, name
    for name in ("compare_errors.png", "compare_mass_estimates.png"):
        assert (out / name).stat().st_size > 0, name
    logs = np.load(folder / "logs.npz")
    # every 5 ms of the 1 ms log: 0, 0.005, ..., 0.3
    np.testing.assert_allclose(logs["pose_t"], np.arange(61) * 0.005, rtol=0, atol=1e-12)
    assert logs["pose"].shape == (61, 6)
    metrics = metrics_of(folder)
    assert metrics["total_wall_time_s"] > metrics["wall_time_s"] > 0
    assert "name=cdpr_cogiro_adaptive" in (folder / "diagram.dot").read_text()
    assert "controller: adaptive" in (folder / "scenario.yaml").read_text()
    assert not list(folder.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_resolved_scenario_reproduces_the_metrics(compared, capsys, tmp_path):
    _, out = compared
    code, stdout, _ = run(capsys, "simulate", out / "feedforward" / "scenario.yaml", "--out", tmp_path)
    assert code == 0 and "complete" in stdout
    again, before = metrics_of(tmp_path), metrics_of(out / "feedforward")
    assert again["controller"] == "feedforward"  # scenario.yaml names the run's controller
    for key in set(before) | set(again):
        if key not in TIMING_KEYS:
            assert again[key] == before[key], key


def test_full_logs_and_csv_keep_every_sample(capsys, tmp_path):
    """--full-logs writes every logged sample; the default file holds exactly every 5th of them
    (bitwise: the same float64 values, not a resampling); --csv writes signals.csv at those."""
    argv = ("simulate", STATIC_HOLD, "--scenario-text", SHORT, "--controller", "adaptive")
    code, _, stderr = run(capsys, *argv, "--out", tmp_path / "sparse")
    assert code == 0 and "adaptive: writing results to" in stderr and "logs.npz (61 samples)" in stderr
    code, _, stderr = run(capsys, *argv, "--out", tmp_path / "full", "--full-logs", "--csv")
    assert code == 0 and "logs.npz (301 samples, signals.csv)" in stderr
    sparse, full = np.load(tmp_path / "sparse" / "logs.npz"), np.load(tmp_path / "full" / "logs.npz")
    assert sparse.files == full.files and full["pose"].shape == (301, 6)
    for key in full.files:
        assert full[key].dtype == np.float64
        np.testing.assert_array_equal(full[key][::5], sparse[key], err_msg=key)
    lines = (tmp_path / "full" / "signals.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:7] == ["t", "x", "y", "z", "phi", "theta", "psi"] and "t8" in header
    assert len(lines) == 302
    body = np.loadtxt(lines[1:], delimiter=",")
    np.testing.assert_allclose(body[:, 1:7], full["pose"], rtol=1e-8, atol=1e-12)
    hat = header.index("x_hat")
    assert header[hat:hat + 6] == ["x_hat", "y_hat", "z_hat", "phi_hat", "theta_hat", "psi_hat"]
    np.testing.assert_allclose(body[:, hat:hat + 6], full["pose_estimate"], rtol=1e-8, atol=1e-12)
    assert metrics_of(tmp_path / "full") == {**metrics_of(tmp_path / "sparse"), **{
        k: metrics_of(tmp_path / "full")[k] for k in TIMING_KEYS}}  # metrics use every sample either way


def test_custom_qp_robot_simulates_cleanly(capsys, tmp_path):
    code, stdout, _ = run(capsys, "simulate", CUBE8, "--scenario-text", "{duration: 0.2}",
                          "--controller", "adaptive", "--out", tmp_path)
    assert code == 0
    metrics = metrics_of(tmp_path)
    assert metrics["td_failures"] == 0 and metrics["fk_failures"] == 0
    assert metrics["max_pte_mm"] < 2.0 and metrics["max_tension_n"] < 400.0
    assert "paper" not in stdout  # CoGiRo's Table I is not shown beside another robot


@pytest.fixture
def interrupt_at(monkeypatch):
    """Makes the progress callback raise KeyboardInterrupt once simulated time reaches t."""
    def install(t):
        def progress(self, sim_time, wall):
            if sim_time >= t - 1e-9:
                raise KeyboardInterrupt
        monkeypatch.setattr(cli.Progress, "__call__", progress)
    return install


def test_interrupted_run_keeps_partial_metrics(interrupt_at, capsys, tmp_path):
    interrupt_at(0.1)
    code, stdout, _ = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", SHORT, "--out", tmp_path)
    assert code == cli.EXIT_INTERRUPTED
    metrics = metrics_of(tmp_path)
    assert metrics["partial"] is True and metrics["status"] == "interrupted"
    assert "Ctrl-C" in metrics["reason"]
    assert metrics["sim_time_s"] == pytest.approx(0.1, abs=0.01) and metrics["duration_s"] == 0.3
    assert np.isfinite(metrics["max_pte_mm"])  # the metrics of what was logged
    assert (tmp_path / "logs.npz").is_file() and (tmp_path / "scenario.yaml").is_file()
    assert "interrupted at t = 0.10 s" in stdout and "partial" in stdout


def test_interrupted_compare_stops_and_writes_what_ran(interrupt_at, capsys, tmp_path):
    interrupt_at(0.05)
    code, stdout, _ = run(capsys, "compare", STATIC_HOLD, "--scenario-text", SHORT, "--out", tmp_path)
    assert code == cli.EXIT_INTERRUPTED
    results = json.loads((tmp_path / "compare.json").read_text())
    assert list(results) == ["pd"] and results["pd"]["partial"] is True
    assert "not run (interrupted): feedforward, adaptive" in stdout


@pytest.mark.parametrize("text, needle", [
    ("{duraton: 1.0}", "unknown field 'duraton'"),
    ("{payload: {mass: -1.0}}", "payload.mass = -1.0"),
    ("{robot: {tension_min: 900.0, tension_max: 800.0}}", "robot.tension_min = 900.0"),
    ("{duration: soon}", "duration = 'soon'"),
])
def test_bad_scenario_exit_code_2_and_one_line_naming_the_field(capsys, tmp_path, text, needle):
    code, stdout, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", text, "--out", tmp_path)
    assert code == 2
    assert stderr.count("\n") == 1 and stderr.startswith("cdpr-drake: scenario refused:")
    assert needle in stderr and "Traceback" not in stderr
    assert not (tmp_path / "metrics.json").exists()  # refused before simulating


def test_bad_scenario_file_is_named(capsys, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("robot:\n  tension_max: -5.0\n")
    code, _, stderr = run(capsys, "diagram", path, "--out", tmp_path / "d.dot")
    assert code == 2 and str(path) in stderr and "robot.tension_" in stderr


@pytest.mark.parametrize("argv, needle", [
    (["simulate", STATIC_HOLD, "--controller", "nope", "--out", "{tmp}"], "--controller 'nope'"),
    (["diagram", STATIC_HOLD, "--out", "{tmp}/graph.jpg"], "unknown graph format '.jpg'"),
    (["simulate", "missing.yaml", "--out", "{tmp}"], "missing.yaml: no such scenario file"),
    (["simulate", STATIC_HOLD], "required: --out"),
    (["frobnicate"], "invalid choice"),
])
def test_usage_errors_exit_code_2(capsys, tmp_path, argv, needle):
    code, _, stderr = run(capsys, *[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and needle in stderr and "Traceback" not in stderr


def test_unexpected_error_is_one_line_with_a_hint(capsys, monkeypatch, tmp_path):
    def broken(*args, **kwargs):
        raise RuntimeError("something\ninside broke")
    monkeypatch.setattr(cli, "run_one", broken)
    monkeypatch.delenv("CDPR_DRAKE_TRACEBACK", raising=False)
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--out", tmp_path)
    assert code == 1 and stderr.count("\n") == 1
    assert "internal error (RuntimeError: something inside broke)" in stderr
    assert "CDPR_DRAKE_TRACEBACK=1" in stderr and "Traceback" not in stderr


def test_diagram_writes_dot(capsys, tmp_path):
    code, stdout, _ = run(capsys, "diagram", STATIC_HOLD, "--controller", "pd", "--out", tmp_path / "pd.dot")
    assert code == 0 and "wrote" in stdout
    assert (tmp_path / "pd.dot").read_text().startswith("digraph _1 {")


@pytest.mark.requires_program("dot")
def test_diagram_writes_dot_and_svg(capsys, tmp_path):
    code, stdout, _ = run(capsys, "diagram", STATIC_HOLD, "--controller", "pd", "--out", tmp_path / "pd.svg")
    assert code == 0 and "wrote" in stdout
    assert (tmp_path / "pd.dot").read_text().startswith("digraph _1 {")
    assert b"<svg" in (tmp_path / "pd.svg").read_bytes()


def test_diagram_without_graphviz_fails_naming_what_to_install(capsys, monkeypatch, tmp_path):
    """`diagram --out x.png` without Graphviz: the .dot is written, the exit code is 1 and the
    one-line message names the program and the package; a results folder still completes."""
    monkeypatch.setattr(graph_files.shutil, "which", lambda name: None)
    code, stdout, stderr = run(capsys, "diagram", STATIC_HOLD, "--out", tmp_path / "g.png")
    assert code == cli.EXIT_FAILED and (tmp_path / "g.dot").is_file() and not (tmp_path / "g.png").exists()
    assert stderr.count("\n") == 1 and "needs Graphviz's `dot` program, not found" in stderr
    assert "apt-get install graphviz" in stderr and "brew install graphviz" in stderr
    code, _, _ = run(capsys, "diagram", STATIC_HOLD, "--out", tmp_path / "g2.dot")  # DOT needs nothing
    assert code == 0 and (tmp_path / "g2.dot").is_file()
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.05}",
                          "--out", tmp_path / "run")
    assert code == 0 and (tmp_path / "run" / "diagram.dot").is_file()
    assert "diagram.svg needs Graphviz's `dot`: apt-get install graphviz" in stderr


def test_help_explains_commands_scenarios_and_exit_codes(capsys):
    code, stdout, _ = run(capsys, "--help")
    assert code == 0
    for text in ("simulate", "compare", "diagram", "--scenario-text", "scenarios/", "metrics.json",
                 "Ctrl-C", "exit codes"):
        assert text in stdout, text
    code, stdout, _ = run(capsys, "simulate", "--help")
    assert code == 0 and "--controller NAME" in stdout and "--out DIR" in stdout


def test_progress_bar_only_on_a_terminal(capsys):
    cli.Progress("pd", 2.0, enabled=False)(1.0, 0.5)
    assert capsys.readouterr().err == ""
    bar = cli.Progress("pd", 2.0, enabled=True)
    bar(1.0, 0.5)
    err = capsys.readouterr().err
    assert "1.00/2.00 s simulated" in err and "x2.00 real time" in err and not err.endswith("\n")
    bar.finish()
    assert capsys.readouterr().err == "\n"


def test_custom_controller_example(capsys):
    namespace = runpy.run_path(str(ROOT / "examples" / "custom_controller.py"), run_name="example")
    metrics = namespace["main"](["--duration", "0.2"])
    out = capsys.readouterr().out
    assert "gravity_pd" in out and "cdpr_cogiro_gravity_pd" in out
    assert set(metrics) == {"pd", "gravity_pd"}
    for m in metrics.values():
        assert m["status"] == "complete" and m["td_failures"] == 0 and m["fk_failures"] == 0
    # gravity compensation removes most of the joint PD's sag
    assert metrics["gravity_pd"]["max_pte_mm"] < 0.5 * metrics["pd"]["max_pte_mm"]


# --- the rough edges a new user found (each with the command they ran) ----------------------

def test_a_run_whose_logs_would_not_fit_in_memory_is_refused_before_it_starts(capsys, tmp_path):
    code, stdout, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 1e30}",
                               "--out", tmp_path)
    refusal = stderr.splitlines()[-1]  # after "NAME: simulating 1e+30 s ..."
    assert code == 2 and refusal.startswith("cdpr-drake: scenario refused:") and "Traceback" not in stderr
    assert "duration = 1e+30 s with logging_period = 0.001 s" in stderr and "GB of memory" in stderr
    assert "--scenario-text '{logging_period:" in stderr
    assert not (tmp_path / "metrics.json").exists()


def test_log_memory_limit_is_the_estimate():
    """(duration / logging_period + 1) samples x columns x 8 bytes x LOG_MEMORY_FACTOR."""
    from cdpr_drake.config import ScenarioError
    from cdpr_drake.experiment.simulation import LOG_MEMORY_FACTOR, check_log_memory
    scenario = cli.load_scenario(STATIC_HOLD, overrides=["{duration: 1.0}"])
    needed = LOG_MEMORY_FACTOR * 8 * 100 * 1001
    check_log_memory(scenario, 100, available=needed)
    with pytest.raises(ScenarioError, match=r"logging_period >= 0\.001"):
        check_log_memory(scenario, 100, available=needed - 1)


def test_ctrl_c_stops_a_long_run_promptly_and_keeps_its_results(tmp_path):
    """A real SIGINT, as a terminal's Ctrl-C sends it, to `cdpr-drake simulate` of a 28-hour
    run: it stops at once (the interrupt is raised inside the next sample's Python code),
    writes its partial results and exits 130."""
    out = tmp_path / "long"
    process = subprocess.Popen(
        [sys.executable, "-m", "cdpr_drake.cli", "simulate", STATIC_HOLD, "--out", str(out),
         "--scenario-text", "{duration: 100000.0, logging_period: 0.5}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    try:
        started = process.stderr.readline().decode()  # "NAME: simulating 100000 s ...", then it runs
        assert "simulating 100000 s" in started
        # 2 s of its CPU time (the diagram built, the kernels loaded, simulating): on a loaded
        # machine 2 s of wall time can end before it simulates, and Ctrl-C then keeps nothing
        begun = cpu_seconds(process.pid)
        while process.poll() is None and cpu_seconds(process.pid) - begun < 2.0:
            time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        stdout, _ = process.communicate(timeout=60)
    finally:  # never leave a 28-hour run behind
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == cli.EXIT_INTERRUPTED
    metrics = metrics_of(out)
    assert metrics["status"] == "interrupted" and metrics["partial"] is True
    assert 0.0 < metrics["sim_time_s"] < 1000.0
    assert "interrupted at t =" in stdout.decode()


def test_compare_names_the_option_it_was_given(capsys, tmp_path):
    code, _, stderr = run(capsys, "compare", STATIC_HOLD, "--controllers", "pd", "pid", "--out", tmp_path)
    assert code == 2 and "--controllers 'pid': not a controller of the scenario" in stderr


@pytest.mark.parametrize("text", ["", "\n\n", "# nothing yet\n", "---\n# only a comment\n"])
def test_an_empty_scenario_file_is_refused(capsys, tmp_path, text):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    code, _, stderr = run(capsys, "simulate", path, "--out", tmp_path / "out")
    assert code == 2 and str(path) in stderr and "sets no field" in stderr and "`{}`" in stderr
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_an_explicit_empty_mapping_runs_the_defaults(capsys, tmp_path):
    path = tmp_path / "defaults.yaml"
    path.write_text("{}\n")
    code, stdout, _ = run(capsys, "diagram", path, "--out", tmp_path / "d.dot")
    assert code == 0 and "wrote" in stdout


def test_the_paper_column_only_beside_the_paper_experiment(capsys, tmp_path):
    assert cli._paper_column(cli.load_scenario(PAPER))
    assert cli._paper_column(cli.load_scenario(PAPER, overrides=["{controllers: {pd: !JointPDConfig {kp: 40.0}}}"]))
    # the pallet's transfer duration is not the paper's to give; its mass, time and path are
    assert cli._paper_column(cli.load_scenario(PAPER, overrides=["{payload: {transition: 3.0}}"]))
    assert cli._paper_column(cli.load_scenario(str(ROOT / "scenarios" / "cogiro_realistic.yaml")))
    for text in ("{duration: 5.0}", "{payload: {mass: 50.0}}", "{payload: {pick_time: 18.0}}"):
        assert not cli._paper_column(cli.load_scenario(PAPER, overrides=[text])), text
    assert not cli._paper_column(cli.load_scenario(CUBE8))
    code, stdout, _ = run(capsys, "simulate", PAPER, "--scenario-text", "{duration: 0.1}", "--controller", "pd",
                          "--out", tmp_path)
    assert code == 0 and "  paper" not in stdout and "its 60 s pick-and-place" in stdout


def test_sweep_help_describes_it_and_the_developer_command_is_gone(capsys):
    code, stdout, _ = run(capsys, "sweep", "--help")
    assert code == 0 and "Cartesian product" in stdout and "runs.csv" in stdout and "resumes" in stdout
    code, stdout, _ = run(capsys, "--help")
    assert code == 0 and "diagrams-update" not in stdout
    code, _, stderr = run(capsys, "diagrams-update")
    assert code == 2 and "invalid choice" in stderr


@pytest.mark.parametrize("command", ["sweep", "workspace"])
@pytest.mark.parametrize("workers", ["-1", "0", "two"])
def test_workers_below_one_is_a_usage_error(capsys, tmp_path, command, workers):
    code, _, stderr = run(capsys, command, STATIC_HOLD, "--out", tmp_path, "--workers", workers)
    assert code == 2 and "argument --workers" in stderr and "a whole number >= 1 required" in stderr
    assert "internal error" not in stderr


def test_every_shipped_scenario_and_study_is_listed_in_the_readme():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Scenarios"):]
    section = section[:section.index("\n## ", 1)]
    for path in sorted((ROOT / "scenarios").rglob("*.yaml")):
        assert f"`{path.relative_to(ROOT / 'scenarios')}`" in section, path.name


def test_meshcat_writes_a_replay_coloured_over_the_run_tensions(capsys, tmp_path):
    """--meshcat adds replay.html to the results folder; its legend gives this run's tension
    range (metrics.json's min and max tension) and where t_min and t_max lie."""
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.1}",
                          "--meshcat", "--out", tmp_path)
    assert code == 0 and "replay.html" in stderr
    html, metrics = (tmp_path / "replay.html").read_text(), metrics_of(tmp_path)
    assert (f"cable tension {metrics['min_tension_n']:.0f} N" in html
            and f"{metrics['max_tension_n']:.0f} N (this run's range)" in html)
    assert "t_min = 0 N (below the scale)" in html and "t_max = 5000 N (above the scale)" in html


# --- --controller-module: a user's class from a file ------------------------------------------

EXAMPLE = f"{ROOT / 'examples' / 'custom_controller.py'}:GravityCompensatedPD"
MISSING_PORT = '''
import numpy as np
from pydrake.systems.framework import LeafSystem
from cdpr_drake.layouts import desired_layout

class NoFkCount(LeafSystem):
    """The contract without fk_failures and with a 5-value wrench."""
    def __init__(self, model, *, period, initial_pose):
        super().__init__()
        m = model.num_cables
        for name, size in (("motor_angles", m), ("motor_speeds", m), ("desired", desired_layout(m).size)):
            self.DeclareVectorInputPort(name, size)
        for name, size in (("wrench_command", 5), ("joint_feedforward", m), ("pose_estimate", 6)):
            self.DeclareVectorOutputPort(name, size, lambda context, out: out.SetZero())
'''


def test_controller_module_gets_the_same_results_folder(capsys, tmp_path):
    code, stdout, _ = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.2}",
                          "--controller-module", EXAMPLE, "--out", tmp_path / "mine")
    assert code == 0 and "gravity_pd" in stdout
    code, _, _ = run(capsys, "simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.2}",
                     "--controller", "pd", "--out", tmp_path / "pd")
    assert code == 0
    mine, pd = metrics_of(tmp_path / "mine"), metrics_of(tmp_path / "pd")
    assert set(mine) == set(pd) | {"controller_module"} and mine["controller"] == "gravity_pd"
    assert mine["status"] == "complete" and mine["max_pte_mm"] < 0.5 * pd["max_pte_mm"]  # gravity compensated
    files = {p.name for p in (tmp_path / "mine").iterdir()}
    assert files == {p.name for p in (tmp_path / "pd").iterdir()}
    assert "name=cdpr_cogiro_gravity_pd" in (tmp_path / "mine" / "diagram.dot").read_text()
    assert (tmp_path / "mine" / "scenario.yaml").read_text().startswith(
        f"# controller: {EXAMPLE} (--controller-module")
    code, _, _ = run(capsys, "diagram", STATIC_HOLD, "--controller-module", EXAMPLE, "--out", tmp_path / "g.dot")
    assert code == 0 and "gravity_pd" in (tmp_path / "g.dot").read_text()


def test_compare_with_a_controller_module_adds_its_run(capsys, tmp_path):
    code, _, _ = run(capsys, "compare", STATIC_HOLD, "--scenario-text", "{duration: 0.1}",
                     "--controllers", "pd", "adaptive", "--controller-module", EXAMPLE, "--out", tmp_path)
    assert code == 0
    assert list(json.loads((tmp_path / "compare.json").read_text())) == ["pd", "adaptive", "gravity_pd"]
    assert (tmp_path / "compare_errors.png").stat().st_size > 0


def test_a_controller_module_without_a_contract_port_is_refused(capsys, tmp_path):
    path = tmp_path / "mine.py"
    path.write_text(MISSING_PORT)
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--controller-module", f"{path}:NoFkCount",
                          "--out", tmp_path / "out")
    assert code == 2 and stderr.count("\n") == 1
    assert "not the controller port contract for 8 cables" in stderr
    assert "no output port 'fk_failures' (1 values)" in stderr
    assert "output port 'wrench_command' has 5 values, 6 required" in stderr
    assert not (tmp_path / "out").exists()  # refused before anything runs


@pytest.mark.parametrize("spec, needle", [
    ("examples/custom_controller.py", "FILE.py:ClassName required"),
    ("nowhere.py:Thing", "no such file 'nowhere.py'"),
    (f"{ROOT / 'examples' / 'custom_controller.py'}:Nope", "has no class 'Nope'; its classes: GravityCompensatedPD"),
])
def test_controller_module_mistakes_are_one_line(capsys, tmp_path, spec, needle):
    code, _, stderr = run(capsys, "simulate", STATIC_HOLD, "--controller-module", spec, "--out", tmp_path)
    assert code == 2 and needle in stderr and stderr.count("\n") == 1


def test_the_readme_controller_runs_as_written(capsys, tmp_path):
    """The minimal controller of the README ("Your own controller, from the command line"),
    copied out as a user would, runs with --controller-module and holds the platform better than
    the joint PD alone (its gravity compensation removes the PD's static sag)."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Your own controller, from the command line"):]
    code_block = section[section.index("```python\n") + len("```python\n"):]
    (tmp_path / "gravity_pd.py").write_text(code_block[:code_block.index("```")])
    argv = ("simulate", STATIC_HOLD, "--scenario-text", "{duration: 0.2}")
    code, _, _ = run(capsys, *argv, "--controller-module", f"{tmp_path / 'gravity_pd.py'}:GravityPD",
                     "--out", tmp_path / "mine")
    assert code == 0
    code, _, _ = run(capsys, *argv, "--controller", "pd", "--out", tmp_path / "pd")
    mine, pd = metrics_of(tmp_path / "mine"), metrics_of(tmp_path / "pd")
    assert mine["controller"] == "gravity_pd" and mine["status"] == "complete"
    assert mine["max_pte_mm"] < 0.5 * pd["max_pte_mm"]


def test_the_readme_sweep_section_runs_as_written(capsys, tmp_path):
    """The `sweep` block of the README ("Sweeps and Monte Carlo"), copied into a scenario file
    on the paper scenario, is accepted by `cdpr-drake sweep` (its axes do not overlap); an
    override shrinks each axis to one value and the random draws to one sample: one run."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Sweeps and Monte Carlo"):]
    block = section[section.index("```yaml\n") + len("```yaml\n"):]
    (tmp_path / "swept.yaml").write_text(f"{Path(PAPER).read_text()}\n{block[:block.index('```')]}")
    shrink = ('{duration: 0.05, sweep: {grid: {payload.mass: [0.0], "payload.com[0]": [0.0], '
              'controller: [adaptive]}, vectors: {controllers.adaptive.nominal.dry: [[1.5]]}, '
              'random: {samples: 1}}}')
    code, _, stderr = run(capsys, "sweep", tmp_path / "swept.yaml", "--scenario-text", shrink,
                          "--workers", "1", "--out", tmp_path / "runs")
    assert code == 0 and "sweep: 1 runs on 1 local worker processes" in stderr
    row, = csv.DictReader((tmp_path / "runs" / "runs.csv").open())
    assert row["status"] == "complete" and row["controllers.adaptive.nominal.dry"] == "[1.5]"
    assert 1.5 <= float(row["plant.friction.dry"]) <= 2.5


def test_a_sweep_override_drops_an_axis_with_an_empty_list(capsys, tmp_path):
    """The file's grid is payload.mass x payload.com[0] x controller (45 runs); an override
    merges axis by axis, and [] drops one: here one run is left."""
    sweep_file = str(ROOT / "scenarios" / "cogiro_payload_sweep.yaml")
    text = '{duration: 0.1, sweep: {grid: {"payload.com[0]": [], payload.mass: [110.0], controller: [pd]}}}'
    code, _, stderr = run(capsys, "sweep", sweep_file, "--scenario-text", text, "--workers", "1",
                          "--out", tmp_path)
    assert code == 0 and "sweep: 1 runs on 1 local worker processes" in stderr
    header = (tmp_path / "runs.csv").read_text().splitlines()[0].split(",")
    assert "payload.mass" in header and "controller" in header and "payload.com[0]" not in header


def test_sweep_figure_axes_have_units():
    from cdpr_drake.experiment.sweep_results import axis_label
    assert axis_label("payload.mass") == "payload.mass [kg]"
    assert axis_label("payload.com[0]") == "payload.com[0] [m]"
    assert axis_label("controllers.adaptive.nominal.dry") == "controllers.adaptive.nominal.dry [N m]"
    assert axis_label("plant.friction.viscous") == "plant.friction.viscous [N m s/rad]"


SWEEP_FILE = str(ROOT / "scenarios" / "cogiro_payload_sweep.yaml")
#: Two runs of 0.1 s: payload.mass 0 and 110 kg, no controller axis.
TWO_MASSES = '{duration: 0.1, sweep: {grid: {"payload.com[0]": [], payload.mass: [0.0, 110.0], controller: []}}}'


def test_sweep_runs_a_controller_module_in_its_workers(capsys, tmp_path):
    """Every run of the sweep simulates the user's class, imported by the worker process from
    its file, with the same metrics as `simulate --controller-module` of that run; the folder
    records the class, and resuming it without the module is refused."""
    out = tmp_path / "sweep"
    code, _, stderr = run(capsys, "sweep", SWEEP_FILE, "--scenario-text", TWO_MASSES, "--workers", "1",
                          "--controller-module", EXAMPLE, "--out", out)
    assert code == 0, stderr
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert [r["controller"] for r in rows] == ["gravity_pd", "gravity_pd"]
    assert [r["status"] for r in rows] == ["complete", "complete"]
    assert (out / "scenario.yaml").read_text().startswith(
        f"# controller: {ROOT / 'examples' / 'custom_controller.py'}:GravityCompensatedPD (--controller-module")
    code, _, _ = run(capsys, "simulate", SWEEP_FILE, "--scenario-text", "{duration: 0.1, payload: {mass: 110.0}}",
                     "--controller-module", EXAMPLE, "--out", tmp_path / "one")
    one = metrics_of(tmp_path / "one")
    heavy = next(r for r in rows if float(r["payload.mass"]) == 110.0)
    for key in ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "max_tension_n"):
        assert float(heavy[key]) == pytest.approx(one[key], rel=1e-12), key
    code, _, stderr = run(capsys, "sweep", SWEEP_FILE, "--scenario-text", TWO_MASSES, "--workers", "1",
                          "--out", out)
    assert code == 2 and "holds runs of another controller" in stderr


@pytest.mark.parametrize("text, spec, needle", [
    (TWO_MASSES, "nowhere.py:Thing", "no such file 'nowhere.py'"),
    ("{duration: 0.1}", EXAMPLE, "the sweep cannot vary `controller`"),  # the file's grid does
])
def test_sweep_refuses_a_bad_controller_module_before_running(capsys, tmp_path, text, spec, needle):
    code, _, stderr = run(capsys, "sweep", SWEEP_FILE, "--scenario-text", text, "--workers", "1",
                          "--controller-module", spec, "--out", tmp_path)
    assert code == 2 and needle in stderr and not (tmp_path / "runs.csv").exists()


def test_figure_helpers_only_beside_a_free_core(monkeypatch):
    """A long run draws its figures in helper processes when a core is free beside the
    simulation; on one core (or for a short run) it draws them itself, after the run."""
    from cdpr_drake.config import load_scenario
    long_run, short_run = (load_scenario(PAPER, overrides=[f"{{duration: {d}}}"]) for d in (60.0, 5.0))
    monkeypatch.setattr(cli.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert cli._figure_helpers(long_run, 2) == 2 and cli._figure_helpers(short_run, 2) == 0
    monkeypatch.setattr(cli.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert cli._figure_helpers(long_run, 2) == 0
