"""Scenarios as a user meets them: loading, layering, refusals before simulating, round trips.

- Bad input is refused by `load_scenario` with a message naming the file (or the override),
  the field, the value and what is allowed: a misspelled key (top level and nested, with a
  suggestion), a wrong type, an unknown controller tag, an untagged override that would turn a
  controller into a JointPDConfig, a YAML syntax error, a missing file, fewer than 6 cables, a
  rank-deficient geometry, a negative mass, t_min > t_max, and a trajectory leaving the
  wrench-feasible workspace (named by its first infeasible time and pose, also when only the
  payload makes it so), checked within 0.5 s for the 60 s paper scenario.
- Layering: defaults, then the file, then each --scenario-text in order; mappings merge, lists
  replace.
- Round trip: dump_scenario -> yaml_load_typed gives the same values (SimulatorConfig has no
  __eq__: compared by fields), for every shipped scenario; every shipped scenario validates.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from cdpr_drake.config import (JointPDConfig, Scenario, ScenarioError, default_scenario_path,
                                 dump_scenario, first_infeasible_point, load_scenario,
                                 validate_scenario)

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"
SCENARIOS = sorted(SCENARIO_DIR.glob("*.yaml"))
PAPER = default_scenario_path()


def refused(text, filename=PAPER) -> str:
    """The message of the ScenarioError raised by loading ``filename`` with override ``text``."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(filename, overrides=[text])
    message = str(info.value)
    assert "\n" not in message
    return message


# --- refusals ------------------------------------------------------------------------------

def test_misspelled_top_level_key_is_named_with_a_suggestion():
    message = refused("{duraton: 5.0}")
    assert "--scenario-text '{duraton: 5.0}'" in message
    assert "unknown field 'duraton'" in message and "did you mean 'duration'" in message


def test_misspelled_nested_key_in_a_file(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text("robot:\n  name: cogiro\n  platfrom_mass: 90.0\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    assert "'robot.platfrom_mass'" in message and "did you mean 'platform_mass'" in message


def test_misspelled_key_inside_a_tagged_controller():
    message = refused("{controllers: {adaptive: !DualSpaceAdaptiveConfig {gama_dry: 1.0}}}")
    assert "'controllers.adaptive.gama_dry'" in message and "'gamma_dry'" in message


@pytest.mark.parametrize("text, field, value, allowed", [
    ("{duration: fast}", "duration", "'fast'", "a number required"),
    ("{payload: {mass: [1, 2]}}", "payload.mass", "[1, 2]", "a number required"),
    ("{controllers: {pd: !JointPDConfig {kp: [1, 2]}}}", "controllers.pd.kp", "[1, 2]", "a number required"),
    ("{trajectory: {time: 0}}", "trajectory", "{'time': 0}", "a list required"),
    ("{controller: 5}", "controller", "5", "a string required"),
])
def test_wrong_type_names_field_value_and_type(text, field, value, allowed):
    message = refused(text)
    assert f"{field} = {value}" in message and allowed in message


def test_unknown_controller_tag():
    message = refused("{controllers: {pd: !JointPDD {kp: 1.0}}}")
    assert "controllers.pd" in message and "!JointPDD" in message and "!JointPDConfig," in message


@pytest.mark.parametrize("old, new", [("JointPD", "JointPDConfig"),
                                      ("DualSpaceFeedforward", "DualSpaceFeedforwardConfig"),
                                      ("DualSpaceAdaptive", "DualSpaceAdaptiveConfig")])
def test_a_controller_tag_of_earlier_files_is_refused_naming_its_new_tag(old, new, tmp_path):
    path = tmp_path / "old.yaml"
    path.write_text(f"controllers:\n  mine: !{old} {{kp: 20.0}}\ncontroller: mine\n")
    with pytest.raises(ScenarioError, match=f"controllers.mine .*the tag !{old} is now !{new}"):
        load_scenario(path)
    path.write_text(path.read_text().replace(f"!{old} ", f"!{new} "))
    assert load_scenario(path).controllers["mine"].kp == 20.0


def test_untagged_override_of_a_tagged_controller_is_refused():
    # yaml_load_typed would silently make it a JointPDConfig (the union's first type)
    message = refused("{controllers: {adaptive: {kp: 5.0}}}")
    assert "controllers.adaptive" in message and "!DualSpaceAdaptiveConfig" in message
    assert "JointPDConfig" in message
    # an untagged entry of the first type stays fine (dump_scenario writes JointPDConfig untagged)
    assert load_scenario(PAPER, overrides=["{controllers: {pd: {kp: 5.0}}}"]).controllers["pd"].kp == 5.0


def test_yaml_syntax_error_is_one_line_with_its_position():
    message = refused("{duration: 5.0")
    assert "not valid YAML at line 1" in message


def test_duplicate_key_is_refused_naming_it_and_both_lines():
    message = refused("{duration: 5.0,\n duration: 50.0}")
    assert "not valid YAML at line 2" in message
    assert "the key 'duration' is given twice (first at line 1)" in message
    nested = refused("payload:\n  mass: 110.0\n  mass: 11.0\n")
    assert "line 3" in nested and "'mass' is given twice (first at line 2)" in nested
    # the same key in different mappings is fine
    load_scenario(PAPER, overrides=["{plant: {time_step: 5.0e-4}, payload: {mass: 110.0}}"])


def test_missing_file():
    with pytest.raises(ScenarioError, match="no_such.yaml: no such scenario file"):
        load_scenario("no_such.yaml")


def test_top_level_must_be_a_mapping():
    assert "a mapping of scenario fields required" in refused("[1, 2]")


def custom_robot(cables, attachments, **extra):
    robot = dict(name="test_robot", exit_points=cables, attachment_points=attachments,
                 winch_ratio=0.01, motor_inertia=1e-3, tension_min=10.0, tension_max=400.0,
                 platform_mass=10.0, platform_com=[0.0, 0.0, 0.0],
                 platform_inertia=[[0.3, 0, 0], [0, 0.3, 0], [0, 0, 0.3]])
    robot.update(extra)
    return "{robot: %s, tension_method: qp}" % robot


def cube_corners(half, z0=0.0):
    return [[sx * half, sy * half, z0 + sz * half] for sz in (-1, 1) for sx in (-1, 1) for sy in (-1, 1)]


def test_fewer_than_six_cables():
    message = refused(custom_robot(cube_corners(2.0)[:5], cube_corners(0.2)[:5]))
    assert "robot.exit_points has 5 cables" in message and "at least 6" in message


def test_geometry_with_fewer_than_six_independent_cables():
    # 8 cables all attached at P: no cable can produce a moment (rank 3)
    message = refused(custom_robot(cube_corners(2.0, 1.5), [[0.0, 0.0, 0.0]] * 8))
    assert "robot.exit_points/attachment_points" in message and "rank 3" in message
    assert "6 independent cables" in message


def test_custom_robot_missing_fields_named_with_scenario_names():
    message = refused("{robot: {name: mine, exit_points: %s, attachment_points: %s}}"
                      % (cube_corners(2.0), cube_corners(0.2)))
    assert "robot.winch_ratio: missing" in message and "platform_inertia" in message


@pytest.mark.parametrize("text, field, value", [
    ("{payload: {mass: -3.0}}", "payload.mass", "-3.0"),
    ("{robot: {platform_mass: -1.0}}", "robot.platform_mass", "-1.0"),
    ("{controllers: {feedforward: !DualSpaceFeedforwardConfig {nominal: {mass: -5.0}}}}",
     "controllers.feedforward.nominal.mass", "-5.0"),
])
def test_negative_mass(text, field, value):
    message = refused(text)
    assert str(PAPER) in message and "--scenario-text" in message
    assert f"{field} = {value}" in message and "mass" in message.split(";")[-1]


def test_tension_range_with_t_min_above_t_max():
    message = refused("{robot: {tension_min: 600.0, tension_max: 500.0}}")
    assert "robot.tension_min = 600.0" in message and "robot.tension_max = 500.0" in message
    assert "tension_min <= tension_max" in message


def test_friction_vector_of_the_wrong_length():
    message = refused("{plant: {friction: {dry: [1.0, 2.0]}}}")
    assert "plant.friction.dry = [1.0, 2.0]" in message and "8 values" in message


def test_trajectory_leaving_the_workspace_names_time_and_pose():
    # 3 m in 1 s: the acceleration needs more than gravity can give back on the slack side
    message = refused("{trajectory: [{time: 0.0, pose: [0, 0, 1, 0, 0, 0]},"
                      " {time: 1.0, pose: [3, 0, 1, 0, 0, 0]}], payload: {mass: 0.0}}")
    assert "trajectory leaves the wrench-feasible workspace at t = 0." in message
    assert "pose [" in message and "[0, 5000] N" in message


def test_payload_leaving_the_workspace_names_the_payload():
    message = refused("{robot: {tension_max: 400.0}}")
    assert "t = 19." in message and "110 kg payload" in message and "tension_max" in message


def test_the_paper_trajectory_is_wrench_feasible():
    scenario = load_scenario(PAPER, validate=False)
    assert first_infeasible_point(scenario, validate_scenario(scenario)) is None


def test_first_infeasible_point_checks_both_ends_of_a_pick():
    scenario = load_scenario(PAPER, overrides=["{robot: {tension_max: 400.0}}"], validate=False)
    scenario.faults.allow_infeasible_trajectory = True
    model = validate_scenario(scenario)
    point = first_infeasible_point(scenario, model)
    assert 19.0 < point.time <= 20.0 and point.payload_fraction == 1.0
    np.testing.assert_allclose(point.pose, [-1.5, -1.5, 1.5, 0, 0, 0])
    assert point.status == "empty" and point.max_violation > 0


# --- layering ------------------------------------------------------------------------------

def test_layering_defaults_file_then_overrides_in_order(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text("duration: 4.0\npayload: {mass: 0.0}\ncontroller: pd\n"
                    "trajectory:\n  - {time: 0.0, pose: [0, 0, 1, 0, 0, 0]}\n")
    scenario = load_scenario(path, overrides=["{duration: 2.0, robot: {tension_max: 4000.0}}",
                                              "{duration: 1.5}", ""])
    assert scenario.duration == 1.5                      # the last override wins
    assert scenario.controller == "pd"                   # from the file
    assert scenario.payload.mass == 0.0 and scenario.payload.pick_time == 19.0  # merged mapping
    assert scenario.robot.tension_max == 4000.0 and scenario.robot.name == "cogiro"
    assert scenario.control_period == Scenario().control_period  # a default
    override = load_scenario(path, overrides=["{trajectory: [{time: 0.0, pose: [0, 0, 1.2, 0, 0, 0]}]}"])
    assert [w.pose for w in override.trajectory] == [[0, 0, 1.2, 0, 0, 0]]  # lists replace


def test_override_of_a_tagged_controller_merges_its_fields():
    scenario = load_scenario(PAPER, overrides=["{controllers: {adaptive: !DualSpaceAdaptiveConfig {gamma_dry: 0.25}}}"])
    adaptive = scenario.controllers["adaptive"]
    assert adaptive.gamma_dry == 0.25 and adaptive.kp == 30.0
    assert isinstance(scenario.controllers["pd"], JointPDConfig)


# --- every shipped scenario ----------------------------------------------------------------

def test_the_shipped_scenarios_include_the_three_of_the_toolkit():
    names = {p.name for p in SCENARIOS}
    assert {"cogiro_pick_and_place.yaml", "static_hold.yaml", "cube8_qp.yaml"} <= names


def assert_same_scenario(a: Scenario, b: Scenario):
    for field in dataclasses.fields(Scenario):
        if field.name == "simulator":
            for f in type(a.simulator).__fields__:
                assert getattr(a.simulator, f.name) == getattr(b.simulator, f.name), f.name
        else:
            assert getattr(a, field.name) == getattr(b, field.name), field.name


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenario_loads_validates_and_round_trips(path, tmp_path):
    scenario = load_scenario(path)
    model = validate_scenario(scenario)
    assert model.num_cables >= 6
    text = dump_scenario(scenario)
    assert_same_scenario(yaml_load_typed(schema=Scenario, data=text), scenario)
    # and through load_scenario, as `cdpr-drake simulate OUT/scenario.yaml` reads it
    dumped = tmp_path / "scenario.yaml"
    dumped.write_text(text)
    assert_same_scenario(load_scenario(dumped), scenario)


def test_static_hold_holds_home_without_payload():
    scenario = load_scenario(SCENARIO_DIR / "static_hold.yaml")
    assert scenario.payload.mass == 0.0 and scenario.duration <= 5.0
    assert all(w.pose == scenario.trajectory[0].pose for w in scenario.trajectory)


def test_cube8_is_a_custom_qp_robot_carried_with_positive_tensions():
    scenario = load_scenario(SCENARIO_DIR / "cube8_qp.yaml")
    model = validate_scenario(scenario)
    assert scenario.robot.name != "cogiro" and scenario.tension_method == "qp"
    assert model.tension_min.min() > 0  # every cable taut along the whole trajectory (checked)


@pytest.mark.parametrize("section, field, value, where", [
    ("plant: {cables: !ElasticCables", "axial_stiffness", "3.0e5", lambda s: s.plant.cables),
    ("plant: {cables: !ElasticCables", "damping", "0.01", lambda s: s.plant.cables),
    ("plant: {cables: !ElasticCables", "drum_side_length", "5", lambda s: s.plant.cables),
    ("plant: {friction:", "viscous", "0.02", lambda s: s.plant.friction),
    ("plant: {tension_sensors:", "bias", "0", lambda s: s.plant.tension_sensors),
    ("controllers: {adaptive: !DualSpaceAdaptiveConfig {nominal:", "dry", "1.5",
     lambda s: s.controllers["adaptive"].nominal),
])
def test_a_per_cable_field_given_one_number_is_that_value_for_every_cable(section, field, value, where):
    """`axial_stiffness: 3.0e5` loads as `axial_stiffness: [3.0e5]` (one value for every cable)
    and the rest of the override as it is written."""
    closing = "}" * (section.count("{") + 1)
    realistic = SCENARIO_DIR / "cogiro_realistic.yaml"
    one = load_scenario(realistic, overrides=[f"{{{section} {{{field}: {value}}}{closing}"])
    listed = load_scenario(realistic, overrides=[f"{{{section} {{{field}: [{value}]}}{closing}"])
    assert getattr(where(one), field) == [float(value)]
    assert dump_scenario(one) == dump_scenario(listed)


def test_a_per_cable_field_given_a_wrong_number_or_a_vector_field_given_one_is_refused():
    with pytest.raises(ScenarioError, match=r"plant\.friction\.viscous = 'x'; a number required"):
        load_scenario(overrides=["{plant: {friction: {viscous: x}}}"])
    with pytest.raises(ScenarioError, match=r"payload\.com = 0\.1; a list required"):
        load_scenario(overrides=["{payload: {com: 0.1}}"])
    with pytest.raises(ScenarioError, match=r"plant\.friction\.viscous = \[-1\.0\]; one value or 8 values"):
        load_scenario(overrides=["{plant: {friction: {viscous: -1.0}}}"])
