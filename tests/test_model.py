"""CdprModel and the CoGiRo data (Section V-A of the seed paper, data/cogiro.yaml)."""

import shutil

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump, yaml_load

from cdpr_drake import kinematics
from cdpr_drake.dynamics import body_parameters, inertia_from_h
from cdpr_drake.model import CdprModel, ModelError, cogiro, cogiro_data_path, products_to_tensor

FIELDS = ("exit_points", "attachment_points", "winch_ratios", "motor_inertia", "tension_min",
          "tension_max", "platform_mass", "platform_com", "platform_inertia", "reference_pose",
          "gravity", "reference_lengths")


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _kwargs(model, **overrides):
    """The constructor arguments of ``model``, with ``overrides``."""
    kw = {k: getattr(model, k) for k in ("exit_points", "attachment_points", "winch_ratios",
                                         "motor_inertia", "tension_min", "tension_max",
                                         "platform_mass", "platform_com", "platform_inertia")}
    kw.update(overrides)
    return kw


def _assert_same_model(a, b):
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


# --- the CoGiRo numbers --------------------------------------------------------------------

def test_cogiro_numbers(model):
    assert model.num_cables == 8
    assert model.exit_points.shape == (8, 3) and model.attachment_points.shape == (8, 3)
    np.testing.assert_allclose(model.winch_ratios, np.full(8, 0.0675 / 3), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(model.motor_inertia, np.full(8, 0.03))
    np.testing.assert_array_equal(model.tension_min, np.zeros(8))
    np.testing.assert_array_equal(model.tension_max, np.full(8, 5000.0))
    assert model.platform_mass == 91.058
    np.testing.assert_array_equal(model.platform_com, [-0.034, -0.013, 0.264])
    assert model.gravity == 9.81
    np.testing.assert_array_equal(model.reference_pose, [0, 0, 1, 0, 0, 0])
    # First cable, straight from the sheet.
    np.testing.assert_array_equal(model.exit_points[0], [-7.1775, -5.4361, 5.3911])
    np.testing.assert_array_equal(model.attachment_points[0], [0.5032, -0.4928, 0.0])


def test_cogiro_inertia_is_the_tensor_of_the_printed_products(model):
    # Printed with products of inertia: the tensor negates the off-diagonal entries.
    expected = np.array([[36.598, 0.453, -3.012], [0.453, 35.982, 1.539], [-3.012, 1.539, 25.439]])
    np.testing.assert_allclose(model.platform_inertia, expected, rtol=0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(model.platform_inertia) > 0)


def test_products_to_tensor():
    printed = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 5.0], [3.0, 5.0, 6.0]])
    np.testing.assert_array_equal(products_to_tensor(printed),
                                  [[1, -2, -3], [-2, 4, -5], [-3, -5, 6]])
    np.testing.assert_array_equal(products_to_tensor(products_to_tensor(printed)), printed)


def _parallel_axis_residual(mass, c, inertia_g, inertia_p):
    return inertia_g - mass * _skew(c) @ _skew(c) - inertia_p


def test_parallel_axis_theorem_between_the_two_printed_matrices():
    """I_P = I_G - m [c]x[c]x between the two printed matrices, read as products of inertia.

    With the COM exactly as printed (1 mm digits) the xz entry misses by 0.0103 kg m^2: the
    term m c_x c_z moves by m |c_z| 0.5 mm = 0.012 kg m^2 within the COM's rounding. So the
    0.01 kg m^2 check is made with the COM the two matrices imply, which must round to the
    printed COM; the printed COM itself must agree to within what its rounding explains.
    """
    data = yaml_load(filename=str(cogiro_data_path()))
    platform = data["platform"]
    mass = platform["mass"]
    c = np.array(platform["com"])
    inertia_g = products_to_tensor(platform["inertia_at_com"])
    inertia_p = products_to_tensor(platform["inertia_at_P"])

    # The COM implied by the theorem (Gauss-Newton on the 9 entries), from the printed COM.
    fit = c.copy()
    for _ in range(5):
        r = _parallel_axis_residual(mass, fit, inertia_g, inertia_p).ravel()
        jac = np.column_stack([(_parallel_axis_residual(mass, fit + 1e-6 * e, inertia_g, inertia_p)
                                .ravel() - r) / 1e-6 for e in np.eye(3)])
        fit -= np.linalg.lstsq(jac, r, rcond=None)[0]
    np.testing.assert_array_equal(np.round(fit, 3), c)  # it rounds to the printed COM
    residual = _parallel_axis_residual(mass, fit, inertia_g, inertia_p)
    np.testing.assert_allclose(residual, 0.0, rtol=0, atol=0.01)
    np.testing.assert_allclose(residual, 0.0, rtol=0, atol=1e-3)  # the printed inertias' digit

    # The printed COM: each entry within the printed digits (1e-3 for the two inertias) plus
    # the first-order effect of the COM's +-0.5 mm rounding on m ([c]x[c]x)_ij.
    residual = _parallel_axis_residual(mass, c, inertia_g, inertia_p)
    sensitivity = np.abs(np.column_stack([
        (_parallel_axis_residual(mass, c + 1e-6 * e, inertia_g, inertia_p) - residual).ravel() / 1e-6
        for e in np.eye(3)]))
    bound = 1e-3 + sensitivity @ np.full(3, 0.5e-3)
    assert np.all(np.abs(residual).ravel() <= bound)
    assert np.abs(residual).max() < 0.011
    # The other reading (printed entries taken as the tensor) fails by far more than that.
    wrong = _parallel_axis_residual(mass, c, np.array(platform["inertia_at_com"]),
                                    np.array(platform["inertia_at_P"]))
    assert np.abs(wrong).max() > 0.5
    # body_parameters (eq. 23 in the platform frame) forms I_P = I_G - m [c]x[c]x.
    theta = body_parameters(mass, c, inertia_g)
    np.testing.assert_allclose(inertia_from_h(theta[4:10]), inertia_g - mass * _skew(c) @ _skew(c),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(theta[0:4], mass * np.concatenate(([1.0], c)), rtol=1e-15)


def test_reference_lengths_are_the_lengths_at_the_reference_pose(model):
    np.testing.assert_array_equal(model.reference_lengths,
                                  kinematics.cable_lengths(model, model.reference_pose))
    # Pose (0, 0, 1): all eight cables are 9.4-10.2 m long on CoGiRo.
    assert np.all((model.reference_lengths > 9.4) & (model.reference_lengths < 10.2))


def test_overrides_and_scalar_broadcast(model):
    m0 = cogiro(motor_inertia=0.0, tension_max=[4000.0] * 8)
    np.testing.assert_array_equal(m0.motor_inertia, np.zeros(8))
    np.testing.assert_array_equal(m0.tension_max, np.full(8, 4000.0))
    m1 = CdprModel(**_kwargs(model, winch_ratios=0.05, reference_pose=[0, 0, 2, 0, 0, 0]))
    np.testing.assert_array_equal(m1.winch_ratios, np.full(8, 0.05))
    np.testing.assert_array_equal(m1.reference_lengths,
                                  kinematics.cable_lengths(model, [0, 0, 2, 0, 0, 0]))


def test_arrays_are_copied(model):
    exit_points = model.exit_points.copy()
    m = CdprModel(**_kwargs(model, exit_points=exit_points))
    exit_points[0, 0] = 100.0
    assert m.exit_points[0, 0] == model.exit_points[0, 0]


# --- validation ----------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("platform_mass", -91.058),
    ("platform_mass", 0.0),
    ("platform_mass", float("nan")),
    ("platform_mass", "heavy"),
    ("platform_mass", None),
    ("exit_points", np.zeros((8, 2))),
    ("exit_points", np.zeros((8, 3, 1))),
    ("exit_points", [[0.0, 0.0, 5.0]] * 7 + [[0.0, 5.0]]),  # ragged
    ("exit_points", [[0.0, 0.0, float("inf")]] * 8),
    ("attachment_points", np.zeros((7, 3))),
    ("winch_ratios", [0.0225] * 7),
    ("winch_ratios", -0.0225),
    ("winch_ratios", "thin"),
    ("motor_inertia", -0.03),
    ("tension_min", -1.0),
    ("platform_com", [0.0, 0.0]),
    ("platform_inertia", np.eye(2)),
    ("platform_inertia", [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),  # not symmetric
    ("platform_inertia", np.diag([1.0, 1.0, -1.0])),  # not positive semi-definite
    ("reference_pose", [0.0, 0.0, 1.0]),
    ("gravity", "down"),
])
def test_bad_field_raises_model_error_naming_it(model, field, value):
    with pytest.raises(ModelError, match=field):
        CdprModel(**_kwargs(model, **{field: value}))


def test_t_min_above_t_max_raises(model):
    with pytest.raises(ModelError, match="tension_min"):
        CdprModel(**_kwargs(model, tension_min=3000.0, tension_max=2000.0))
    with pytest.raises(ModelError, match="tension_max"):
        CdprModel(**_kwargs(model, tension_min=[0.0] * 7 + [6000.0]))


def test_fewer_than_six_cables_raises(model):
    with pytest.raises(ModelError, match=r"exit_points: 5 cables"):
        CdprModel(**_kwargs(model, exit_points=model.exit_points[:5],
                            attachment_points=model.attachment_points[:5]))


def test_rank_deficient_geometry_raises(model):
    # All cables on one platform point: no cable can exert a moment about it (rank 3).
    with pytest.raises(ModelError, match=r"attachment_points.*rank 3"):
        CdprModel(**_kwargs(model, attachment_points=np.zeros((8, 3))))
    # Six cables, but pairs share exit and attachment points: rank 3 again.
    a = np.repeat(model.exit_points[[0, 2, 4]], 2, axis=0)
    b = np.repeat(model.attachment_points[[0, 2, 4]], 2, axis=0)
    with pytest.raises(ModelError, match=r"exit_points.*rank 3"):
        CdprModel(**_kwargs(model, exit_points=a, attachment_points=b, winch_ratios=0.0225,
                            motor_inertia=0.03, tension_min=0.0, tension_max=5000.0))
    # Model errors are ValueErrors, for callers that catch those.
    assert issubclass(ModelError, ValueError)


def test_from_dict_missing_field_is_named():
    data = yaml_load(filename=str(cogiro_data_path()))
    del data["winch"]["drum_radius"]
    with pytest.raises(ModelError, match="drum_radius"):
        CdprModel.from_dict(data)


# --- YAML round trip -----------------------------------------------------------------------

def test_from_yaml_round_trip_of_a_copy(tmp_path, model):
    copy = tmp_path / "copy_of_cogiro.yaml"
    shutil.copyfile(cogiro_data_path(), copy)
    loaded = CdprModel.from_yaml(copy)
    assert loaded.name == "copy_of_cogiro"
    _assert_same_model(loaded, model)
    overridden = CdprModel.from_yaml(copy, motor_inertia=0.0, name="x")
    assert overridden.name == "x"
    np.testing.assert_array_equal(overridden.motor_inertia, np.zeros(8))


def test_from_yaml_reads_the_written_values(tmp_path, model):
    data = yaml_load(filename=str(cogiro_data_path()))
    data["platform"]["mass"] = 120.5
    data["winch"]["gear_ratio"] = 5
    data["tension_limits"] = [10.0, 3000.0]
    data["exit_points"][3] = [-7.0, 5.5, 5.5]
    path = tmp_path / "edited.yaml"
    path.write_text(yaml_dump(data))
    loaded = CdprModel.from_yaml(path)
    assert loaded.platform_mass == 120.5
    np.testing.assert_allclose(loaded.winch_ratios, np.full(8, 0.0675 / 5), rtol=1e-15)
    np.testing.assert_array_equal(loaded.tension_min, np.full(8, 10.0))
    np.testing.assert_array_equal(loaded.tension_max, np.full(8, 3000.0))
    np.testing.assert_array_equal(loaded.exit_points[3], [-7.0, 5.5, 5.5])
    np.testing.assert_array_equal(loaded.exit_points[[0, 1, 2, 4, 5, 6, 7]],
                                  model.exit_points[[0, 1, 2, 4, 5, 6, 7]])
    np.testing.assert_array_equal(loaded.platform_inertia, model.platform_inertia)
    # Written back unchanged, the dumped dict loads to the same model as the shipped file.
    same = tmp_path / "same.yaml"
    same.write_text(yaml_dump(yaml_load(filename=str(cogiro_data_path()))))
    _assert_same_model(CdprModel.from_yaml(same), model)
