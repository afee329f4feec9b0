"""Closed-loop tests of the realistic plant: the rigid limit of the elastic cables, the step
halving of `scenarios/cogiro_realistic.yaml`, and what the controllers see of the stretch.

Each run is a short piece of an experiment (a few seconds of simulated time), so the file stays
within the suite's budget; the 60 s figures are in the README.
"""

from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.config import build_model, default_scenario_path, load_scenario
from cdpr_drake.experiment import simulate

REALISTIC = Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_realistic.yaml"
#: A short pick: rest, a move to B, the 110 kg pallet lifted over 3.5-4 s, a move up and away.
SHORT_PICK = """{duration: 7.0, payload: {pick_time: 3.5, drop_time: 100.0, transition: 0.5},
 trajectory: [{time: 0.0, pose: [0, 0, 1, 0, 0, 0]}, {time: 0.5, pose: [0, 0, 1, 0, 0, 0]},
              {time: 3.0, pose: [-1.5, -1.5, 1.5, 0, 0, 0]}, {time: 4.5, pose: [-1.5, -1.5, 1.5, 0, 0, 0]},
              {time: 6.5, pose: [-0.5, -0.5, 1.8, 0, 0, 0]}]}"""
TABLE_I = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad",
           "est_max_pte_mm", "est_rms_pte_mm", "est_max_ote_rad", "est_rms_ote_rad")


def metrics(path, *texts, controller="adaptive"):
    result = simulate(load_scenario(path, overrides=list(texts)), controller=controller)
    assert result.status == "complete", result.reason
    return result.metrics


def relative_changes(a: dict, b: dict) -> dict:
    return {key: abs(b[key] - a[key]) / abs(a[key]) for key in TABLE_I}


def test_stiff_cables_give_the_rigid_plants_table_i():
    """The short pick with the adaptive controller, rigid cables against elastic ones
    (d = 5 m, beta = 1e-2 s): every Table I metric, true and estimated, within 1 % at
    EA = 1e9 N, and closer at 1e10 N. Measured: <= 0.35 % at 1e9 N, <= 0.04 % at 1e10 N."""
    rigid = metrics(default_scenario_path(), SHORT_PICK)
    worst = {}
    for EA in (1e9, 1e10):
        stiff = metrics(default_scenario_path(), SHORT_PICK, "{plant: {cables: !ElasticCables "
                        f"{{axial_stiffness: [{EA}], damping: [1.0e-2], drum_side_length: [5.0]}}}}}}")
        assert stiff["slack_events"] == 0
        worst[EA] = max(relative_changes(rigid, stiff).values())
    assert worst[1e9] < 0.01
    assert worst[1e10] < worst[1e9]


@pytest.mark.xdist_group("realistic step halving")   # minutes of simulation: a parallel unit of its own
def test_halving_the_step_of_the_realistic_plant_changes_table_i_by_less_than_one_percent():
    """The realistic scenario's whole 60 s run (its Table I), adaptive controller: the plant at
    0.25 ms instead of 0.5 ms (the controller stays at 2 kHz). Every Table I metric, true and
    estimated, moves by < 1 %. Measured: <= 0.12 % (the estimated max PTE). A shorter window is
    no proxy: in the first 10 s alone the estimated max OTE, a 6.5e-4 rad peak at the start of
    a move where the capstan's sign tanh(r q_dot / v0), v0 = 1 mm/s, switches within a few
    plant steps, moves by 8.8 % (0.36 % without the drawing-point friction)."""
    coarse = metrics(REALISTIC)
    fine = metrics(REALISTIC, "{plant: {time_step: 0.00025}}")
    changes = relative_changes(coarse, fine)
    assert max(changes.values()) < 0.01, changes


def test_unhomed_encoders_see_the_stretch_as_an_offset():
    """Realistic plant with the encoders zeroed at the unstretched lengths (`homing`), first
    2 s (the rest at home): each cable stretched by (l + d) t / (EA + t) (~18 mm at the file's
    EA, to 2 %: l the chords at home, the truth's geometry errors are mm), the true platform
    hangs 1-5 stretches low (about J^+ delta_l: the stretch the encoders cannot see; measured
    2.5) while the controller's estimate, the forward kinematics of the encoders, is within
    1 mm of the reference; its least-squares fit (residual ~0.3 mm: stretch and calibration
    errors) is accepted at every sample (`systems.controller.FK_RESIDUAL_TOLERANCE`)."""
    scenario = load_scenario(REALISTIC, overrides=["{duration: 2.0, plant: {encoder_homing: unstretched}}"])
    result = simulate(scenario, controller="adaptive")
    _, pose = result.logs["pose"]
    _, desired = result.logs["pose_desired"]
    _, estimate = result.logs["pose_estimate"]
    cables = scenario.plant.cables
    chords = kinematics.cable_lengths(build_model(scenario), desired[-1])
    t = result.logs["tensions"][1][-1]
    stretch = result.logs["cable_stretch"][1][-1]
    np.testing.assert_allclose(stretch, (chords + cables.drum_side_length[0]) * t / (cables.axial_stiffness[0] + t),
                               rtol=0.02)
    assert 1.0 < (desired[-1, 2] - pose[-1, 2]) / stretch.mean() < 5.0
    assert np.linalg.norm(estimate[-1, 0:3] - desired[-1, 0:3]) < 1e-3
    assert result.metrics["fk_failures"] == 0
