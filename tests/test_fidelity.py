"""Tests of the fidelity study: the study file, the table arithmetic, and the shipped table
against a re-run of two of its rows."""

import math
import re
from pathlib import Path

import pytest

from cdpr_drake.studies import fidelity
from cdpr_drake.results.report import PAPER_TABLE_I, ROWS
from cdpr_drake.experiment import simulate

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "scenarios" / "studies" / "cogiro_fidelity.yaml"
SHIPPED = ROOT / "docs" / "fidelity" / "ablation.csv"


@pytest.fixture(scope="module")
def study():
    return fidelity.load_study(STUDY)


def test_shipped_study_resolves_every_case(study):
    assert study.cases[0].effect == "rigid" and study.cases[0].text == ""
    assert len({c.case_id for c in study.cases}) == len(study.cases)
    for case in study.cases:
        scenario = fidelity.case_scenario(study, case)
        assert scenario.sweep.grid == {"controller": list(study.controllers)}
    delay = next(c for c in study.cases if c.case_id == "sensor_delay_2_samples")
    assert fidelity.case_scenario(study, delay).faults.sensor_delay_samples == 2


@pytest.mark.parametrize("text, field", [
    ("base: cogiro_pick_and_place.yaml\nextra: 1\ncases: []\n", "unknown field 'extra'"),
    ("base: cogiro_pick_and_place.yaml\ncontrollers: pd\n", "controllers = 'pd'; a list required"),
    ("base: cogiro_pick_and_place.yaml\ntable: cell\n", "table = 'cell'"),
    ("base: cogiro_pick_and_place.yaml\ncontrollers: [pd]\ntable: final_mass_estimate\n", "controllers = ['pd']"),
    ("base: cogiro_pick_and_place.yaml\ncases: [{effect: rigid, level: a, text: 0.5}]\n", "cases[0].text"),
    ("base: cogiro_pick_and_place.yaml\nfit: none.yaml\ncases: []\n", "fit = 'none.yaml'"),
    ("base: cogiro_pick_and_place.yaml\ncases: []\nstages: []\n", "`cases` beside"),
    ("base: nowhere.yaml\ncases: []\n", "base = 'nowhere.yaml'"),
    ("base: cogiro_pick_and_place.yaml\nerrors: measured\n", "errors = 'measured'"),
    ("base: cogiro_pick_and_place.yaml\ncases: [{effect: delay, level: '1', text: '{}'}]\n", "cases[0]"),
    ("base: cogiro_pick_and_place.yaml\ncases: [{effect: rigid, level: a, text: ''}, "
     "{effect: rigid, level: a, text: '{}'}]\n", "cases[1]"),
    ("base: cogiro_pick_and_place.yaml\ncases: [{effect: rigid, level: a}]\n", "cases[0]"),
])
def test_bad_study_is_refused_naming_the_field(tmp_path, text, field):
    path = tmp_path
    (path / "cogiro_pick_and_place.yaml").write_text((STUDY.parent.parent / "cogiro_pick_and_place.yaml").read_text())
    (path / "study.yaml").write_text(text)
    with pytest.raises(fidelity.StudyError, match=re.escape(field)):
        fidelity.load_study(path / "study.yaml")


def test_changes_of_every_cell_are_percent_of_the_reference():
    def rows(scale, failed=None):
        return [{"controller": c, "status": "failed" if c == failed else "complete",
                 **{"est_" + key: scale * (k + 1) * (j + 2) for k, (_, key) in enumerate(ROWS)},
                 **{key: 99.0 for _, key in ROWS}}
                for j, c in enumerate(fidelity.CONTROLLERS)]
    reference = fidelity.cell_values(rows(1.0), "est_")
    case = fidelity.cell_values(rows(1.25, failed="adaptive"), "est_")
    assert reference[("feedforward", "max_ote_rad")] == 2 * 3
    change = fidelity.changes(case, reference)
    assert len(change) == 12
    for cell, value in change.items():
        if cell[0] == "adaptive":
            assert math.isnan(value)          # a failed run is a failed cell, never a number
        else:
            assert value == pytest.approx(25.0, rel=1e-12)
    with pytest.raises(fidelity.StudyError, match="est_max_pte_mm"):
        fidelity.cell_values([{"controller": "pd", "status": "complete"}], "est_")
    table = fidelity.EffectTable("encoder_estimate", [fidelity.Case("rigid", "x", ""),
                                                      fidelity.Case("delay", "1", "{}")],
                                 [reference, case], [fidelity.changes(reference, reference), change])
    lines = fidelity.table_markdown(table).splitlines()
    assert len(lines) == 5 and lines[3].startswith("| paper |")
    assert lines[4].count("+25") == 8 and lines[4].count("failed") == 4
    # the paper row: the paper's value against the reference, e.g. PD max PTE 37 mm vs 2 mm
    assert lines[3].split("|")[3].strip() == f"{100 * (PAPER_TABLE_I['pd']['max_pte_mm'] - 2) / 2:+.0f}"


#: The study's controllers, the paper's three: one test (and one parallel unit) each.
STUDY_CONTROLLERS = ("pd", "feedforward", "adaptive")


@pytest.mark.parametrize("controller", [pytest.param(c, marks=pytest.mark.xdist_group(f"fidelity rerun {c}"))
                                        for c in STUDY_CONTROLLERS])
def test_shipped_table_matches_a_rerun_of_two_of_its_rows(study, controller):
    """Two whole rows of the shipped ablation table (docs/fidelity/ablation.csv, the README's),
    re-run at the full 60 s for one controller: the reference row (the rigid paper scenario) and
    the drawing-point friction at mu 0.16 (2 runs of the rigid plant). Every one of the 2 x 4
    shipped cells of the controller equals the re-run's to 1e-9, and each shipped change is
    100 (case - rigid) / rigid of the re-run values. The elastic rows cost ~2x a run each and
    are checked by the same code path, not re-run here."""
    assert tuple(study.controllers) == STUDY_CONTROLLERS
    errors, shipped = fidelity.read_table_csv(SHIPPED)
    by_id = {c.case_id: c for c in study.cases}
    rows = ("rigid_paper_scenario", "drawing_point_friction_mu_0_16")
    values = {}
    for case_id in rows:
        run = simulate(fidelity.case_scenario(study, by_id[case_id]), controller=controller)
        assert run.status == "complete"
        values[case_id] = fidelity.cell_values([{"controller": controller, "status": run.status, **run.metrics}],
                                               fidelity.ERROR_PREFIXES[errors])
    assert len(values[rows[1]]) == 4
    change = fidelity.changes(values[rows[1]], values[rows[0]])
    for cell, value in values[rows[1]].items():
        rigid = values[rows[0]][cell]
        assert shipped[(rows[0], *cell)] == pytest.approx((rigid, 0.0), rel=1e-9, abs=1e-12)
        assert shipped[(rows[1], *cell)][0] == pytest.approx(value, rel=1e-9)
        assert shipped[(rows[1], *cell)][1] == pytest.approx(change[cell], rel=1e-6, abs=1e-9)
        assert abs(change[cell]) > 1.0           # friction moves every cell (> 1 %)


# --- the fit to Table I ------------------------------------------------------------------------

def test_residual_is_the_rms_log_ratio_and_zero_at_the_paper():
    from cdpr_drake.studies import paper_fit
    paper = {(c, k): PAPER_TABLE_I[c][k] for c in fidelity.CONTROLLERS for _, k in ROWS}
    assert paper_fit.residual(paper, fidelity.CONTROLLERS) == 0.0
    # one cell 2x too large and one 2x too small among the 8 of two columns: sqrt(2 log(2)^2 / 8)
    off = dict(paper)
    off[("pd", "max_pte_mm")] *= 2.0
    off[("feedforward", "rms_ote_rad")] /= 2.0
    assert paper_fit.residual(off, ("pd", "feedforward")) == pytest.approx(math.log(2) / 2, rel=1e-12)
    assert paper_fit.residual(off, ("adaptive",)) == 0.0
    off[("adaptive", "rms_pte_mm")] = math.nan                 # a failed run is never the best
    assert paper_fit.residual(off, ("adaptive",)) == math.inf
    assert paper_fit.ratios(off)[("pd", "max_pte_mm")] == pytest.approx(2.0)
    # a point whose runs count a TD, slack or forward-kinematics failure is refused
    point = {"cells": paper, "failures": {"td_failures": 0, "slack_events": 0, "fk_failures": 0}}
    assert paper_fit.admissible_residual(point, fidelity.CONTROLLERS) == 0.0
    point["failures"]["fk_failures"] = 1
    assert paper_fit.admissible_residual(point, fidelity.CONTROLLERS) == math.inf
    rows = [{"td_failures": 2, "slack_events": None, "fk_failures": 5}, {"td_failures": 1, "fk_failures": 0}]
    assert paper_fit.failures(rows) == {"td_failures": 3, "slack_events": 0, "fk_failures": 5}


def test_refinement_candidates_stay_in_the_range():
    from cdpr_drake.studies import paper_fit
    ea = paper_fit.Parameter("EA", "plant.x", (5e5,), 2e5, 2e6, log=True)
    assert ea.neighbours(5e5, 4.0, 1) == [2.5e5, 1e6]            # round 1: sqrt(4)
    assert ea.neighbours(2e6, 2.0, 0) == [1e6]                   # the upper end is clipped away
    delay = paper_fit.Parameter("delay", "faults.x", (1,), 0, 2, integer=True)
    assert delay.neighbours(0, 1.5, 3) == [1] and delay.field_value(1.2) == 1.0
    mu = paper_fit.Parameter("mu", "plant.y", (0.08, 0.25), 0.0, 0.3)
    assert mu.neighbours(0.08, 1.6, 0) == pytest.approx([0.0, 0.165])   # half the grid spacing
    assert mu.neighbours(0.25, 1.6, 1) == pytest.approx([0.2075, 0.2925])
    gamma = paper_fit.Parameter("k", "controllers.adaptive.gamma_x", (1.0,), 1.0, 44.0, log=True,
                                scales=(120.0, 10.0))
    assert gamma.field_value(2.0) == [240.0, 20.0]


def test_fit_points_are_the_runs_of_their_values(tmp_path):
    """A 2 x 2 grid (an integer delay and a factor on the vector Gamma_x) on a 1 s pick: each
    point's cells are those of a direct simulation with its values, the fit keeps the point of
    least J, and the final values are re-run for the three controllers."""
    from cdpr_drake.studies import paper_fit
    from cdpr_drake.config import load_scenario
    text = (ROOT / "scenarios" / "cogiro_payload_sweep.yaml").read_text()
    (tmp_path / "short.yaml").write_text(text.replace("duration: 5.0", "duration: 1.0"))
    (tmp_path / "fit.yaml").write_text(
        "base: short.yaml\nerrors: true_pose\nparameters:\n"
        "  - {name: delay, path: faults.sensor_delay_samples, grid: [0, 2], range: [0, 2], integer: true, reason: r}\n"
        "  - {name: k, path: controllers.adaptive.gamma_x, scales: [120, 10, 10, 10, 1000, 1000, 1000, 1000, 1000, 1000],"
        " grid: [1.0, 30.0], range: [1.0, 44.0], log: true, reason: r}\n"
        "stages: [{name: s, controllers: [adaptive], parameters: [delay, k]}]\nrefine: {rounds: 0}\n")
    fit = paper_fit.load_fit(tmp_path / "fit.yaml")
    report = paper_fit.run_fit(fit, tmp_path / "out", workers=1)
    points = report["points"]
    assert [tuple(p["values"].values()) for p in points[:4]] == [(0, 1.0), (0, 30.0), (2, 1.0), (2, 30.0)]
    J = [paper_fit.residual({tuple(c.split(":")): v for c, v in p["cells"].items()}, ("adaptive",))
         for p in points[:4]]
    assert report["values"] == points[J.index(min(J))]["values"]
    assert len(points) == 5 and len(points[4]["cells"]) == 12      # the final run, every controller
    scenario = load_scenario(tmp_path / "short.yaml", overrides=[
        "{faults: {sensor_delay_samples: 2}}",
        "{controllers: {adaptive: !DualSpaceAdaptiveConfig {gamma_x: [3600.0, 300.0, 300.0, 300.0, "
        "30000.0, 30000.0, 30000.0, 30000.0, 30000.0, 30000.0]}}}"])
    direct = simulate(scenario, controller="adaptive").metrics
    for _, key in ROWS:
        assert points[3]["cells"][f"adaptive:{key}"] == direct[key]
    assert points[3]["cells"]["adaptive:rms_pte_mm"] != points[2]["cells"]["adaptive:rms_pte_mm"]


# --- `cdpr-drake study` ---------------------------------------------------------------------------

TINY = ROOT / "tests" / "data" / "tiny_study.yaml"


def test_study_command_gives_the_same_table_on_local_workers_and_on_a_dask_cluster(tmp_path):
    """tests/data/tiny_study.yaml (2 cases x 2 controllers, 0.3 s runs) by `cdpr-drake study`
    on 2 local worker processes and on a Dask LocalCluster: the same ablation.csv byte for byte,
    every run complete, the delay's change a real number; run again, it resumes (nothing
    re-runs) and gives the same table."""
    from cdpr_drake import cli
    from cdpr_drake.experiment.sweep_results import read_runs_csv
    distributed = pytest.importorskip("distributed")
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert cli.main(["study", str(TINY), "--out", str(local), "--workers", "2"]) == 0
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        assert cli.main(["study", str(TINY), "--out", str(dask), "--scheduler", cluster.scheduler_address]) == 0
    table = (local / "ablation.csv").read_text()
    assert table == (dask / "ablation.csv").read_text()
    errors, cells = fidelity.read_table_csv(local / "ablation.csv")
    assert errors == "true_pose" and len(cells) == 2 * 2 * 4
    study = fidelity.load_study(TINY)
    for case in study.cases:
        rows = read_runs_csv(local / case.folder / "runs.csv").values()
        assert sorted(r["controller"] for r in rows) == ["feedforward", "pd"]
        assert all(r["status"] == "complete" for r in rows)
    delay = cells[("sensor_delay_1_sample", "pd", "max_pte_mm")]
    assert delay[0] > 0 and math.isfinite(delay[1]) and delay[1] != 0.0
    resumed = fidelity.run_study(study, local, workers=1)
    assert [(r.ran, r.skipped) for r in resumed.values()] == [(0, 2), (0, 2)]
    assert fidelity.table_csv(fidelity.effect_table(study, local)) == table


def test_study_command_refuses_a_bad_file_with_exit_code_2(tmp_path, capsys):
    from cdpr_drake import cli
    (tmp_path / "tiny_study_scenario.yaml").write_text((TINY.parent / "tiny_study_scenario.yaml").read_text())
    bad = tmp_path / "study.yaml"
    bad.write_text(TINY.read_text().replace("errors: true_pose", "errors: true_pose\ncontroller: [pd]"))
    assert cli.main(["study", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "study refused" in err and "unknown field 'controller'" in err and "did you mean 'controllers'" in err
    assert not (tmp_path / "out").exists()
    assert cli.main(["study", str(TINY), "--out", str(tmp_path / "out"), "--cases", "nothing"]) == 2
    assert "--cases 'nothing': not a case of the study" in capsys.readouterr().err
