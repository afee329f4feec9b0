"""Tests of the calibration errors (`cdpr_drake.truth.calibration`): the truth's exit and attachment
points, seeded and explicit, the homing at the reference pose, and refused fields."""

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.truth.calibration import GeometryError, true_model
from cdpr_drake.model import cogiro

M = 8


@pytest.fixture(scope="module")
def model():
    return cogiro()


def test_no_error_is_the_nominal_model(model):
    assert true_model(model, GeometryError()) is model


def test_seeded_offsets_are_the_documented_draw_and_reproducible(model):
    error = GeometryError(exit_points_std=0.003, attachment_points_std=0.002, seed=5)
    truth = true_model(model, error)
    rng = np.random.default_rng(5)
    np.testing.assert_array_equal(truth.exit_points, model.exit_points + 0.003 * rng.standard_normal((M, 3)))
    np.testing.assert_array_equal(truth.attachment_points,
                                  model.attachment_points + 0.002 * rng.standard_normal((M, 3)))
    again = true_model(model, GeometryError(exit_points_std=0.003, attachment_points_std=0.002, seed=5))
    np.testing.assert_array_equal(again.exit_points, truth.exit_points)
    other = true_model(model, GeometryError(exit_points_std=0.003, attachment_points_std=0.002, seed=6))
    assert not np.allclose(other.exit_points, truth.exit_points)
    offsets = np.r_[truth.exit_points - model.exit_points].ravel()
    assert 0.001 < np.std(offsets) < 0.006          # millimetres, not metres or microns


def test_explicit_offsets_and_homing_at_the_reference_pose(model):
    """The truth's l0 are its own chords at the reference pose: the encoders read q = 0 with the
    true platform there, while at another pose the nominal model's lengths are off."""
    da = np.tile([0.004, -0.002, 0.001], (M, 1)) * np.arange(1, M + 1)[:, None] / M
    db = np.tile([-0.001, 0.003, 0.0], (M, 1))
    truth = true_model(model, GeometryError(exit_point_offsets=da.tolist(), attachment_point_offsets=db.tolist()))
    np.testing.assert_allclose(truth.exit_points - model.exit_points, da, rtol=0, atol=1e-15)
    np.testing.assert_allclose(truth.attachment_points - model.attachment_points, db, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(truth.reference_pose, model.reference_pose)
    chords = np.linalg.norm(model.reference_pose[0:3] + truth.attachment_points - truth.exit_points, axis=1)
    np.testing.assert_allclose(truth.reference_lengths, chords, rtol=1e-14)
    elsewhere = np.array([1.0, 1.0, 2.0, 0.0, 0.0, 0.0])
    assert np.abs(kinematics.cable_lengths(truth, elsewhere) - kinematics.cable_lengths(model, elsewhere)).max() > 1e-3


@pytest.mark.parametrize("kwargs, message", [
    (dict(exit_points_std=-0.001), r"geometry_error.exit_points_std: -0.001 given"),
    (dict(seed=-1), r"geometry_error.seed: -1 given"),
    (dict(attachment_point_offsets=[[0.0, 0.0, 0.0]]), r"geometry_error.attachment_point_offsets: shape \(1, 3\)"),
    (dict(exit_points_std=0.001, exit_point_offsets=[[0.0] * 3] * M), r"geometry_error.exit_point_offsets: given with"),
])
def test_bad_fields_are_refused_by_name(model, kwargs, message):
    with pytest.raises(ValueError, match=message):
        true_model(model, GeometryError(**kwargs))
