"""The stretch-aware controllers (`cdpr_drake.stretch`): their stretch model against the
plant's, the static hold on an ideal elastic plant (exact EA, no calibration error, exact
sensors), the rigid limit EA -> inf, and the refusal of a bad belief.

Independent references: the plant's own tension law (`truth.cables.cable_tension`) and static
start (`truth.cables.equilibrium_lengths`), the plant's true pose, the uncompensated controller.
"""

from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import kinematics, stretch
from cdpr_drake.config import ScenarioError, default_scenario_path, load_scenario
from cdpr_drake.model import GRAVITY, cogiro
from cdpr_drake.experiment import make_diagram, simulate
from cdpr_drake.payload import pallet
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.feedforward import NominalDynamics
from cdpr_drake.truth.cables import cable_tension, equilibrium_lengths
from controller_inputs import PAPER_GAINS, adaptation, fix_inputs

REALISTIC = Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_realistic.yaml"
#: The realistic file made ideal but for the elastic cables: the truth's geometry is the
#: nominal one, the sensors read the platform-side tension exactly, no drawing-point friction.
IDEAL = """{plant: {geometry_error: {exit_points_std: 0.0, attachment_points_std: 0.0},
 tension_sensors: {at: platform, noise_std: 0.0, resolution: 0.0},
 drawing_point_friction: {coefficient: 0.0}},
 faults: {encoder_counts_per_turn: 0, sensor_delay_samples: 0},
 controllers: {composite: !DualSpaceCompositeAdaptiveConfig {drawing_point_friction: {sensors_at: platform}},
  composite+elastic: !DualSpaceCompositeAdaptiveConfig {drawing_point_friction: {sensors_at: platform}},
  composite+damping: !DualSpaceCompositeAdaptiveConfig {drawing_point_friction: {sensors_at: platform}}}}"""
#: A static hold at home, the pallet lifted over 2-2.3 s and held to the end.
HOLD = """{duration: 22.0, payload: {pick_time: 2.0, drop_time: 100.0, transition: 0.3},
 trajectory: [{time: 0.0, pose: [0, 0, 1, 0, 0, 0]}, {time: 22.0, pose: [0, 0, 1, 0, 0, 0]}]}"""


def test_the_controllers_stretch_is_the_plants():
    """Eq. S1 and S2 against the plant's tension law t = (EA / L) s (damping off, taut): the
    same EA, lengths and tensions give the same stretch to 1e-9 m, over the ropes and lengths of
    the realistic file and beyond; and S2 at the plant's static start (its unstretched lengths
    from `equilibrium_lengths`) is that start's stretch."""
    rng = np.random.default_rng(3)
    EA = rng.uniform(1e5, 1e6, 200)
    L = rng.uniform(5.0, 25.0, 200)
    s = rng.uniform(1e-4, 0.08, 200)
    t = np.array([cable_tension(e, 0.0, length, si, 0.0)[0] for e, length, si in zip(EA, L, s)])
    assert np.abs(stretch.stretch(EA, L, t) - s).max() < 1e-9
    assert np.abs(stretch.stretch_at_length(EA, L + s, t) - s).max() < 1e-9
    chords, d = rng.uniform(8.0, 16.0, 8), 5.0
    L0 = equilibrium_lengths(chords, t[:8], EA[:8], d)
    assert np.abs(stretch.stretch_at_length(EA[:8], chords + d, t[:8]) - (chords + d - L0)).max() < 1e-9


def _hold(controller, *texts):
    result = simulate(load_scenario(REALISTIC, overrides=[IDEAL, HOLD, *texts]), controller=controller)
    assert result.status == "complete", result.reason
    m = result.metrics
    assert m["td_failures"] == 0 and m["slack_events"] == 0 and m["fk_failures"] == 0
    return result


@pytest.mark.parametrize("controller", ["adaptive+elastic", "composite+elastic"])
def test_a_static_hold_is_where_the_stretch_aware_controller_says(controller):
    """On the ideal elastic plant (`IDEAL`: exact EA, no calibration error, exact sensors) the
    stretch-aware pose estimate is the true pose to 0.1 mm at rest without the pallet (1.5-2 s)
    and with it (the last second), and the reference compensation holds the platform, with the
    pallet on, within 0.5 mm of the target; the same controller without the stretch model
    (its rigid twin) hangs centimetres low."""
    result = _hold(controller)
    t, pose = result.logs["pose"]
    estimate, desired = result.logs["pose_estimate"][1], result.logs["pose_desired"][1]
    before, end = (t > 1.5) & (t < 2.0), t > t[-1] - 1.0
    for rows in (before, end):
        assert np.abs(estimate[rows, 0:3] - pose[rows, 0:3]).max() < 1e-4
    assert np.linalg.norm(pose[end, 0:3] - desired[end, 0:3], axis=1).max() < 5e-4
    rigid = _hold(controller.split("+")[0])
    t, pose = rigid.logs["pose"]
    assert np.linalg.norm(pose[t > t[-1] - 1.0, 0:3] - desired[end, 0:3], axis=1).min() > 1e-2


def test_on_rigid_cables_the_stretch_vanishes_as_ea_goes_to_infinity():
    """The paper's scenario (rigid cables) for 3 s, the adaptive controller with and without
    a belief of EA = 1e30 N: every Table I metric equal to 1e-9 (the stretch terms are ~1e-27 m)."""
    short = "{duration: 3.0}"
    plain = simulate(load_scenario(default_scenario_path(), overrides=[short]), controller="adaptive")
    believing = simulate(load_scenario(default_scenario_path(), overrides=[short, """{controllers: {stiff:
        !DualSpaceAdaptiveConfig {elasticity: {axial_stiffness: [1.0e30], drum_side_length: [5.0]}}}}"""]),
        controller="stiff")
    for key in ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad", "est_max_pte_mm", "est_rms_pte_mm"):
        assert abs(plain.metrics[key] - believing.metrics[key]) <= 1e-9 * max(1.0, abs(plain.metrics[key])), key


@pytest.mark.parametrize("belief, field", [
    ("{axial_stiffness: [0.0]}", "elasticity.axial_stiffness"),
    ("{axial_stiffness: [-2.5e5]}", "elasticity.axial_stiffness"),
    ("{axial_stiffness: [.inf]}", "elasticity.axial_stiffness"),
    ("{axial_stiffness: [1.0e5, 2.0e5, 3.0e5]}", "elasticity.axial_stiffness"),
    ("{drum_side_length: [.nan]}", "elasticity.drum_side_length"),
    ("{encoder_homing: sideways}", "elasticity.encoder_homing"),
    ("{rate_bandwidth: 0.0}", "elasticity.rate_bandwidth"),
    ("{tension_time_constant: -1.0}", "elasticity.tension_time_constant")])
def test_a_bad_belief_is_refused_naming_the_field(belief, field):
    with pytest.raises(ScenarioError, match=f"controllers.adaptive\\+elastic.{field}"):
        load_scenario(REALISTIC, overrides=[f"{{controllers: {{adaptive+elastic: !DualSpaceAdaptiveConfig "
                                            f"{{elasticity: {belief}}}}}}}"])


def test_the_belief_is_off_by_default():
    """An adaptive entry without ``elasticity`` builds the paper's controller: no tension
    inputs, no stretch state; the realistic file's stretch-aware entries are its two new ones."""
    scenario = load_scenario(REALISTIC)
    believing = sorted(name for name, c in scenario.controllers.items() if getattr(c, "elasticity", None))
    assert believing == ["adaptive+elastic", "composite+elastic"]
    handles = make_diagram(scenario, controller="adaptive", log=False)
    ctrl = handles.diagram.GetSubsystemByName("controller")
    assert not ctrl.HasInputPort("measured_tensions") and not ctrl.HasOutputPort("homing_stretch")
    ctrl = make_diagram(scenario, controller="adaptive+elastic", log=False).diagram.GetSubsystemByName("controller")
    assert ctrl.HasInputPort("distributed_tensions") and ctrl.HasOutputPort("homing_stretch")


def _one_update(model, pose, accel, known_payload):
    """The wrench command of a stretch-aware adaptive controller (reference side off, payload
    schedule known) after its first sample, at rest at ``pose`` on rigid chords (no tension
    read: no stretch), the desired acceleration ``accel`` and the payload ``known_payload``."""
    belief = stretch.CableStretchBelief(axial_stiffness=[2.5e5], drum_side_length=[5.0], reference=False,
                                        payload_schedule=True)
    nominal = NominalDynamics.of(model, viscous=0.03, dry=1.2)
    system = DualSpaceAdaptive(model, nominal, adaptation=adaptation(), gains=PAPER_GAINS,
                               initial_pose=pose, elasticity=belief)
    context = system.CreateDefaultContext()
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, pose))
    fix_inputs(system, context, dict(motor_angles=q, pose_desired=pose, accel_desired=accel, q_desired=q))
    m = model.num_cables
    for name, value in (("measured_tensions", np.zeros(m)), ("distributed_tensions", np.zeros(m)),
                        ("known_payload", known_payload)):
        system.GetInputPort(name).FixValue(context, value)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    return np.array(system.GetOutputPort("wrench_command").Eval(context)), kinematics.rotation(
        np.array(system.GetOutputPort("pose_estimate").Eval(context))[3:6])


def test_the_known_payload_is_fed_forward_as_its_newton_euler_wrench():
    """Eq. S9-S10: with the schedule known, the feedforward adds Y_x(x_dot, x_ddot_r, x_dot_r)
    theta_p,x, which at rest (x_dot = 0, e_q = 0) is the payload's Newton-Euler wrench about P
    at the desired acceleration, written here from its mass, COM and inertia (not the regressor):
    F = m (a + alpha x c + g e_z), M = I_P alpha + m c x (a + g e_z), c = Q c_b, I_P = Q I_G Q^T +
    m (|c|^2 I - c c^T); the wrench command with and without the payload differs by it to 1e-9."""
    model = cogiro()
    pose = np.array([0.5, -0.3, 1.5, 0.05, -0.02, 0.1])
    accel = np.array([0.3, -0.2, 0.5, 0.2, -0.1, 0.15])
    load = pallet(mass=110.0, com=(0.1, -0.05, -0.3))
    bare, _ = _one_update(model, pose, accel, np.zeros(10))
    carried, Q = _one_update(model, pose, accel, load.body_parameters())
    c = Q @ load.com
    inertia = Q @ load.inertia_at_com @ Q.T + load.mass * (c @ c * np.eye(3) - np.outer(c, c))
    linear = accel[0:3] + np.array([0.0, 0.0, GRAVITY])
    expected = np.concatenate((load.mass * (linear + np.cross(accel[3:6], c)),
                               inertia @ accel[3:6] + load.mass * np.cross(c, linear)))
    np.testing.assert_allclose(carried - bare, expected, rtol=0, atol=1e-9)
