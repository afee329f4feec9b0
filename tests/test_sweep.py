"""Tests of sweeps: expansion, run ids, override texts, local and Dask runs, failures, resuming."""

import concurrent.futures as cf
import csv
import dataclasses
import json
import math
from pathlib import Path

import pytest
from pydrake.common.yaml import yaml_load_typed

from cdpr_drake import cli
from cdpr_drake.config import sweep
from cdpr_drake.experiment import sweep_runner
from cdpr_drake.config import (DualSpaceAdaptiveConfig, JointPDConfig, ScenarioError, dump_scenario,
                                 load_scenario)
from cdpr_drake.config.scenario import Distribution, RandomConfig, SweepConfig
from cdpr_drake.config.sweep import SweepError

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
SWEEP_FILE = SCENARIOS / "cogiro_payload_sweep.yaml"


@pytest.fixture(scope="module")
def base():
    """The shipped sweep's scenario with an adaptive controller unlike the defaults, so that a
    merge that fell back to defaults would show."""
    return load_scenario(SWEEP_FILE, overrides=[
        "{controllers: {adaptive: !DualSpaceAdaptiveConfig {gamma_dry: 0.7, lambda0: 8.0, "
        "nominal: {viscous: [0.05], mass: 95.0}}}}"])


def _config(samples=3, seed=7, **extra):
    return SweepConfig(
        grid={"payload.mass": [0.0, 110.0], "controller": ["pd", "adaptive"]},
        random=RandomConfig(samples=samples, seed=seed, parameters={
            "plant.friction.dry": Distribution(uniform=[1.5, 2.5]),
            "controllers.adaptive.nominal.mass": Distribution(normal=[91.0, 5.0]), **extra}))


# --- expansion and ids -------------------------------------------------------------------------

def test_shipped_sweep_is_45_runs_over_mass_com_and_controller(base):
    specs = sweep.expand(base)
    assert len(specs) == 45 and len({s.run_id for s in specs}) == 45
    assert {s.inputs["controller"] for s in specs} == {"pd", "feedforward", "adaptive"}
    assert sorted({s.inputs["payload.mass"] for s in specs}) == [0.0, 50.0, 110.0, 200.0, 300.0]
    assert sorted({s.inputs["payload.com[0]"] for s in specs}) == [-0.3, 0.0, 0.3]


def test_grid_times_random_is_seeded_and_reproducible(base):
    specs = sweep.expand(base, _config())
    assert len(specs) == 2 * 2 * 3
    assert [s.index for s in specs] == list(range(12))
    # the first grid axis varies slowest, each grid point takes every random sample
    assert [s.inputs["payload.mass"] for s in specs] == [0.0] * 6 + [110.0] * 6
    assert [s.inputs["controller"] for s in specs[:6]] == ["pd"] * 3 + ["adaptive"] * 3
    # the same draws at every grid point (paired samples), inside their distributions
    draws = [s.inputs["plant.friction.dry"] for s in specs]
    assert draws[0:3] == draws[3:6] == draws[6:9] == draws[9:12]
    assert len(set(draws[0:3])) == 3 and all(1.5 <= d <= 2.5 for d in draws)
    # reproducible; another seed draws other values
    assert [s.inputs for s in sweep.expand(base, _config())] == [s.inputs for s in specs]
    assert sweep.expand(base, _config(seed=8))[0].inputs["plant.friction.dry"] != draws[0]
    # more samples keep the first draws (finished runs are then reused); a new parameter
    # leaves the others' draws alone
    more = sweep.expand(base, _config(samples=5))
    assert [s.inputs["plant.friction.dry"] for s in more[:3]] == draws[:3]
    assert {s.run_id for s in specs} <= {s.run_id for s in more}
    extra = sweep.expand(base, _config(**{"payload.com[0]": Distribution(choice=[-0.1, 0.1])}))
    assert [s.inputs["plant.friction.dry"] for s in extra] == draws


def test_random_only_and_duplicates_dropped(base):
    config = SweepConfig(random=RandomConfig(samples=20, seed=1, parameters={
        "controller": Distribution(choice=["pd", "adaptive"])}))
    specs = sweep.expand(base, config)
    assert sorted(s.inputs["controller"] for s in specs) == ["adaptive", "pd"]  # 20 draws, 2 runs


def test_run_ids_are_hashes_of_the_override_texts(base):
    assert sweep.run_id(["{payload: {mass: 50.0}}"]) == "70f59c209aa1"  # pinned: stable ids
    spec = sweep.expand(base)[7]
    assert spec.run_id == sweep.run_id(spec.overrides)
    # the same values give the same ids whatever the order of the grid axes
    grid = dict(reversed(list(base.sweep.grid.items())))
    swapped = sweep.expand(base, dataclasses.replace(base.sweep, grid=grid))
    assert {s.run_id for s in swapped} == {s.run_id for s in sweep.expand(base)}
    # and a dumped-and-reloaded scenario (its dict keys come back sorted: the runs in another
    # order) gives the same ids
    reloaded = load_scenario(overrides=[dump_scenario(base)])
    assert {s.run_id for s in sweep.expand(reloaded)} == {s.run_id for s in sweep.expand(base)}


# --- override texts ---------------------------------------------------------------------------

SWEPT = {"payload.mass": 200.0, "payload.com[0]": 0.3, "payload.com[2]": -0.2,
         "plant.friction.dry": 1.6, "plant.friction.viscous[3]": 0.025,
         "controllers.adaptive.nominal.dry": 1.9, "controllers.adaptive.gamma_x[0]": 60.0,
         "controllers.feedforward.kd": 2.0, "controllers.pd.kp": 35.0,
         "controller": "feedforward", "duration": 2.5}


def test_overrides_resolve_to_the_base_except_the_swept_fields(base):
    texts = sweep.override_texts(base, SWEPT)
    assert "{controllers: {adaptive: !DualSpaceAdaptiveConfig {nominal: {dry: [1.9]}}}}" in texts
    assert "{payload: {com: [0.3, 0.0, -0.2]}}" in texts  # two elements of one list: one text
    resolved = sweep.resolve(sweep.base_text(base), texts)
    expected = {"plant.friction.dry": [1.6], "payload.com[0]": 0.3,
                "controllers.adaptive.nominal.dry": [1.9]}
    for path, value in SWEPT.items():
        assert sweep.get_path(resolved, path) == expected.get(path, value), path
    # put the base values back: everything else is the base scenario, field for field
    for path in SWEPT:
        sweep.set_path(resolved, path, sweep.get_path(base, path))
    assert dump_scenario(resolved) == sweep.base_text(base)
    assert resolved.controllers["adaptive"].gamma_dry == 0.7  # merged, not reset to defaults


def test_every_run_of_a_sweep_resolves_to_its_values(base):
    text = sweep.base_text(base)
    for spec in sweep.expand(base, _config(samples=2)):
        resolved = sweep.resolve(text, spec.overrides)
        for path, value in spec.inputs.items():
            got = sweep.get_path(resolved, path)
            assert got == ([value] if isinstance(got, list) else value), path
            sweep.set_path(resolved, path, sweep.get_path(base, path))
        assert dump_scenario(resolved) == text


def test_why_controller_overrides_carry_their_tag():
    """pydrake's yaml_load_typed(defaults=...): with the value's tag an override merges into
    it; untagged the entry becomes the union's first type (a JointPDConfig), with another tag a
    fresh controller of defaults. (load_scenario refuses the untagged form outright.)"""
    @dataclasses.dataclass
    class Holder:
        c: dict[str, JointPDConfig | DualSpaceAdaptiveConfig] = dataclasses.field(default_factory=dict)

    start = Holder({"a": DualSpaceAdaptiveConfig(gamma_dry=0.7)})
    tagged = yaml_load_typed(schema=Holder, data="{c: {a: !DualSpaceAdaptiveConfig {kp: 40}}}",
                             defaults=start)
    assert tagged.c["a"] == DualSpaceAdaptiveConfig(gamma_dry=0.7, kp=40.0)
    untagged = yaml_load_typed(schema=Holder, data="{c: {a: {kp: 40}}}", defaults=start)
    assert untagged.c["a"] == JointPDConfig(kp=40.0)
    with pytest.raises(ScenarioError, match="needs its tag"):
        load_scenario(SWEEP_FILE, overrides=["{controllers: {adaptive: {kp: 40}}}"])


@pytest.mark.parametrize("value", [1e-05, 2.5e16, -0.0, 1 / 3, math.inf, -math.inf, "it's \"x\"",
                                   [1.0, 1e-07]])
def test_yaml_values_read_back_exactly(value):
    @dataclasses.dataclass
    class Holder:
        v: (list[float] if isinstance(value, list) else str if isinstance(value, str)
            else float) = None
    assert yaml_load_typed(schema=Holder, data=f"{{v: {sweep.yaml_value(value)}}}").v == value
    assert math.isnan(yaml_load_typed(schema=Holder, data="{v: .nan}").v) if isinstance(
        value, float) else True


@pytest.mark.parametrize("path, message", [
    ("payload.weight", "has no field 'weight'; its fields: mass"),
    ("controllers.mpc.kp", "has no entry 'mpc'"),
    ("payload.com[5]", "has 3 elements"),
    ("trajectory[1].time", "an index is allowed only at the end"),
    ("plant.friction", "a whole FrictionConfig"),
    ("payload.mass.x", "it has no field 'x'"),
    ("payload..mass", "is not a field name"),
])
def test_bad_paths_are_refused_before_anything_runs(base, path, message):
    with pytest.raises(SweepError, match=message.replace("[", r"\[").replace(".", r"\.")):
        sweep.expand(base, SweepConfig(grid={path: [1.0]}))


def test_overlapping_paths_and_empty_sweeps_are_refused(base):
    with pytest.raises(SweepError, match="overlap"):
        sweep.expand(base, SweepConfig(grid={"payload.com[0]": [0.1]},
                                       vectors={"payload.com": [[0.0, 0.0, 0.0]]}))
    with pytest.raises(SweepError, match="no grid axes"):
        sweep.expand(base, SweepConfig())
    with pytest.raises(SweepError, match="exactly one of"):
        sweep.expand(base, SweepConfig(random=RandomConfig(samples=2, parameters={
            "payload.mass": Distribution(uniform=[0.0, 1.0], normal=[0.0, 1.0])})))


def test_the_sweep_section_loads_from_yaml_with_names_and_vectors():
    s = load_scenario(SWEEP_FILE, overrides=[
        "{sweep: {vectors: {payload.box: [[1.0, 1.0, 0.2]]}, random: {samples: 2, parameters: "
        "{controller: {choice: [pd, 1.0]}}}}}"])
    assert s.sweep.grid["controller"] == ["pd", "feedforward", "adaptive"]
    assert s.sweep.vectors == {"payload.box": [[1.0, 1.0, 0.2]]}
    with pytest.raises(ScenarioError, match="one of float, str required"):
        load_scenario(SWEEP_FILE, overrides=["{sweep: {grid: {payload.mass: [true]}}}"])


# --- running ----------------------------------------------------------------------------------

def _tiny(tmp_path, grid, duration=0.2) -> Path:
    """A scenario file: the shipped sweep's robot and controllers, `duration` s, the payload
    lifted at once, with ``grid``."""
    s = load_scenario(SWEEP_FILE)
    s = dataclasses.replace(s, duration=duration, sweep=SweepConfig(grid=grid),
                            payload=dataclasses.replace(s.payload, pick_time=0.02, transition=0.1))
    path = tmp_path / "tiny.yaml"
    path.write_text(dump_scenario(s))
    return path


def _rows(out: Path) -> list[dict]:
    with open(out / "runs.csv", newline="") as f:
        return list(csv.DictReader(f))


class NoSubmit(cf.Executor):
    def submit(self, fn, *args, **kwargs):
        raise AssertionError("a finished run was submitted again")


def test_recycling_pool_replaces_workers_and_isolates_a_crash():
    """ProcessPoolExecutor(max_tasks_per_child=4) hangs here (CPython gh-115634) after 2 x 4
    queued tasks; the sweep's pool recycles its workers, and a dying worker fails its task only."""
    import os
    pool = sweep_runner.RecyclingProcessPool(2, max_tasks_per_child=4)
    try:
        first = [pool.submit(os.getpid) for _ in range(11)]
        crash = pool.submit(os._exit, 3)
        after = [pool.submit(os.getpid) for _ in range(3)]
        pids = [f.result(timeout=60) for f in first + after]
        assert max(pids.count(p) for p in pids) <= 4 and len(set(pids)) >= 4
        with pytest.raises(cf.process.BrokenProcessPool):
            crash.result(timeout=60)
    finally:
        pool.shutdown()


def test_recycling_pool_terminate_stops_running_work_at_once():
    """What Ctrl-C does to a sweep: the runs in progress are killed, not waited for."""
    import time
    pool = sweep_runner.RecyclingProcessPool(1)
    running, queued = pool.submit(time.sleep, 60), pool.submit(time.sleep, 60)
    time.sleep(0.5)
    start = time.perf_counter()
    pool.terminate()
    with pytest.raises(cf.process.BrokenProcessPool):
        running.result(timeout=20)
    assert queued.cancelled() and time.perf_counter() - start < 20


def test_local_sweep_two_workers_failure_recorded_and_resume(tmp_path, capsys):
    scenario_file = _tiny(tmp_path, {"payload.mass": [110.0, float("nan")],
                                     "controller": ["pd", "adaptive"]})
    out = tmp_path / "out"
    code = cli.main(["sweep", str(scenario_file), "--out", str(out), "--workers", "2"])
    assert code == 1  # two runs failed
    rows = _rows(out)
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    assert rows[0].keys() >= {"run_id", "payload.mass", "controller", "status", "reason",
                              "max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad",
                              "td_failures", "slack_events", "min_tension_n", "max_tension_n",
                              "wall_time_s"}
    by_status = {}
    for r in rows:
        by_status.setdefault(r["status"], []).append(r)
    assert len(by_status["complete"]) == 2 and len(by_status["failed"]) == 2
    for r in by_status["failed"]:
        assert r["payload.mass"] == "nan" and "payload.mass = nan" in r["reason"]
        assert "base scenario" in r["reason"] and "robot:" not in r["reason"]
    for r in by_status["complete"]:
        assert 0 < float(r["max_pte_mm"]) < 50 and float(r["min_tension_n"]) > 0
        assert float(r["sim_time_s"]) == pytest.approx(0.2)
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["pd", "adaptive"]
    assert summary["pd"]["runs"] == 2 and summary["pd"]["failed"] == 1
    assert summary["pd"]["metrics"]["max_pte_mm"]["worst"] == pytest.approx(
        float(next(r for r in by_status["complete"] if r["controller"] == "pd")["max_pte_mm"]))
    assert (out / "summary.csv").read_text().startswith("controller,runs,complete,failed")
    assert (out / "summary.png").stat().st_size > 10_000
    assert "pd" in capsys.readouterr().out

    # the same command again: nothing runs, the files are rewritten identically
    scenario = load_scenario(scenario_file)
    before = (out / "runs.csv").read_text()
    again = sweep_runner.run_sweep(scenario, out, executor=NoSubmit(), progress=False)
    assert (again.ran, again.skipped) == (0, 4)
    assert (out / "runs.csv").read_text() == before
    # a run missing from runs.csv (an interrupted sweep) runs; failed ones only when asked
    kept = [line for line in before.splitlines() if not line.startswith(rows[1]["run_id"])]
    (out / "runs.csv").write_text("\n".join(kept) + "\n")
    with cf.ThreadPoolExecutor(max_workers=1) as executor:  # any Executor will do
        resumed = sweep_runner.run_sweep(scenario, out, executor=executor, progress=False)
        assert (resumed.ran, resumed.skipped) == (1, 3)
        retried = sweep_runner.run_sweep(scenario, out, executor=executor, retry_failed=True,
                                  progress=False)
        assert (retried.ran, retried.skipped) == (2, 2)
    assert [r["status"] for r in _rows(out)] == [r["status"] for r in rows]
    # another base scenario in the same folder is refused
    with pytest.raises(SweepError, match="different base scenario"):
        sweep_runner.run_sweep(dataclasses.replace(scenario, duration=0.3), out, executor=NoSubmit())


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    scenario_file = _tiny(tmp_path, {"controller": ["pd", "feedforward"]}, duration=0.1)
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        code = cli.main(["sweep", str(scenario_file), "--out", str(out),
                         "--scheduler", cluster.scheduler_address])
    assert code == 0
    rows = _rows(out)
    assert [r["controller"] for r in rows] == ["pd", "feedforward"]
    assert all(r["status"] == "complete" and float(r["max_pte_mm"]) >= 0 for r in rows)
    assert (out / "summary.json").is_file()


def test_scheduler_without_distributed_says_what_to_install(monkeypatch, tmp_path):
    import builtins
    real_import = builtins.__import__

    def no_distributed(name, *args, **kwargs):
        if name == "distributed":
            raise ImportError("No module named 'distributed'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    with pytest.raises(SweepError, match=r"pip install 'cdpr-drake\[dask\]'"):
        sweep_runner.dask_executor("tcp://127.0.0.1:1")


def test_summary_plot_gives_no_column_to_a_single_valued_axis(tmp_path):
    """An axis narrowed to one value (e.g. by an override) is run but not plotted: the figure of
    a sweep over (mass, com[0] = 0) is the figure of the sweep over mass alone, and a second
    varying axis widens it."""
    from matplotlib import image
    from cdpr_drake.experiment.sweep_results import plot_summary

    def rows(coms):
        return [{"index": i, "status": "complete", "controller": "pd",
                 "inputs": {"payload.mass": mass, "payload.com[0]": com},
                 "max_pte_mm": 1.0 + mass / 100 + com, "rms_pte_mm": 0.5, "max_ote_rad": 1e-3,
                 "max_tension_n": 900.0 + mass}
                for i, (mass, com) in enumerate((m, c) for m in (0.0, 110.0, 300.0) for c in coms)]

    widths = {}
    for name, coms, paths in (("mass", [0.0], ["payload.mass"]),
                              ("mass, one com", [0.0], ["payload.mass", "payload.com[0]", "controller"]),
                              ("mass, two coms", [0.0, 0.3], ["payload.mass", "payload.com[0]"])):
        assert plot_summary(rows(coms), paths, tmp_path / f"{name}.png")
        widths[name] = image.imread(str(tmp_path / f"{name}.png")).shape[1]
    assert widths["mass, one com"] == widths["mass"] < widths["mass, two coms"]
    assert not plot_summary(rows([0.0]), ["payload.com[0]", "controller"], tmp_path / "none.png")
