"""The encoders homed under load at the elastic static start (`cdpr_drake.truth.homing`), in the
realistic experiment: what the controllers read at t = 0, and the start-up it gives.

Independent reference: the controllers' own forward kinematics (`kinematics.forward_kinematics`
with the nominal model) of the lengths l0 - r q the encoders give, against the initial pose.
"""

from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.config import ScenarioError, load_scenario
from cdpr_drake.experiment import make_diagram, simulate
from cdpr_drake.truth.calibration import true_model

REALISTIC = Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_realistic.yaml"


def controller_pose(model, q, guess):
    """The controllers' forward kinematics of the encoder angles q (nominal geometry)."""
    return kinematics.forward_kinematics(model, model.reference_lengths - model.winch_ratios * q, guess).pose


def test_homed_encoders_read_the_initial_pose_at_the_static_start():
    """`scenarios/cogiro_realistic.yaml` (elastic cables stretched ~8 mm, 2-3 mm geometry
    errors): at t = 0 the plant's motor angles, as the controllers' forward kinematics reads
    them, are the initial pose to 1e-9 m (and rad); the 20-bit encoders' quantised reading of
    the first sample after the start is within their resolution (r 2 pi / 2^20 = 1.3e-7 m of
    cable). Zeroed at the unstretched lengths instead, the same start reads centimetres off."""
    scenario = load_scenario(REALISTIC)
    pose0 = np.asarray(scenario.trajectory[0].pose, dtype=float)
    handles = make_diagram(scenario, log=False)
    plant = handles.diagram.GetSubsystemByName("cdpr_plant")
    context = handles.diagram.CreateDefaultContext()
    q0 = plant.GetOutputPort("motor_angles").Eval(plant.GetMyContextFromRoot(context))
    assert np.abs(plant.GetOutputPort("cable_stretch").Eval(plant.GetMyContextFromRoot(context))).min() > 5e-3
    assert np.abs(controller_pose(handles.model, q0, pose0 + 0.01) - pose0).max() < 1e-9

    result = simulate(load_scenario(REALISTIC, overrides=["{duration: 0.002}"]), controller="pd")
    q_read = result.logs["q_measured"][1]
    assert np.abs(controller_pose(handles.model, q_read[-1], pose0) - pose0).max() < 1e-6

    unhomed = load_scenario(REALISTIC, overrides=["{plant: {encoder_homing: unstretched}}"])
    handles = make_diagram(unhomed, log=False)
    plant = handles.diagram.GetSubsystemByName("cdpr_plant")
    context = handles.diagram.CreateDefaultContext()
    q0 = plant.GetOutputPort("motor_angles").Eval(plant.GetMyContextFromRoot(context))
    assert np.linalg.norm(controller_pose(handles.model, q0, pose0)[0:3] - pose0[0:3]) > 5e-3


@pytest.mark.parametrize("geometry_error", ["{exit_points_std: 0.0, attachment_points_std: 0.0}", None])
def test_homed_encoders_read_the_initial_pose_with_the_zero_away_from_it(geometry_error):
    """The under_load homing's term l0 - l(x0) (`homing.drum_lengths_at_zero`) vanishes when the
    reference pose (where q = 0) is the initial pose, as in the shipped file: here q = 0 is at
    [0.5, 0.3, 2.0, 0, 0, 0], 1.2 m from the start, so each encoder reads decimetres of cable
    at the static start. The forward kinematics of those readings is the true initial pose to
    1e-9 m: the controllers' (nominal geometry) without calibration error (a 0.999 on that term
    moves it by ~0.9 mm), the truth's (`calibration.true_model`) with the file's 2-3 mm errors,
    whose l0 are the truth's chords at the reference pose."""
    text = "{robot: {reference_pose: [0.5, 0.3, 2.0, 0.0, 0.0, 0.0]}}"
    if geometry_error:
        text = text[:-1] + f", plant: {{geometry_error: {geometry_error}}}}}"
    scenario = load_scenario(REALISTIC, overrides=[text])
    pose0 = np.asarray(scenario.trajectory[0].pose, dtype=float)
    handles = make_diagram(scenario, log=False)
    reader = true_model(handles.model, scenario.plant.geometry_error)
    assert (reader is handles.model) == bool(geometry_error)
    assert np.linalg.norm(reader.reference_pose[0:3] - pose0[0:3]) > 1.0
    plant = handles.diagram.GetSubsystemByName("cdpr_plant")
    context = plant.GetMyContextFromRoot(handles.diagram.CreateDefaultContext())
    q0 = plant.GetOutputPort("motor_angles").Eval(context)
    assert np.abs(reader.winch_ratios * q0).max() > 0.1                # the term is not 0 here
    assert np.abs(plant.GetOutputPort("cable_stretch").Eval(context)).min() > 5e-3
    assert np.abs(controller_pose(reader, q0, pose0 + 0.01) - pose0).max() < 1e-9


@pytest.mark.parametrize("controller", ["pd", "feedforward", "adaptive"])
def test_the_homed_realistic_start_has_no_td_failure(controller):
    """The first 100 ms of the realistic experiment, homed under load: no TD failure, no slack
    cable, no forward-kinematics failure (zeroed at the unstretched lengths, every controller
    has 31-63 TD failures from 2 ms on: README, "A realistic plant")."""
    result = simulate(load_scenario(REALISTIC, overrides=["{duration: 0.1}"]), controller=controller)
    assert result.status == "complete", result.reason
    assert result.metrics["td_failures"] == 0
    assert result.metrics["slack_events"] == 0
    assert result.metrics["fk_failures"] == 0


def test_an_unknown_homing_is_refused_naming_the_field():
    with pytest.raises(ScenarioError, match=r"plant\.encoder_homing: 'at_rest' given; one of "
                                            r"under_load, unstretched allowed"):
        load_scenario(REALISTIC, overrides=["{plant: {encoder_homing: at_rest}}"])
