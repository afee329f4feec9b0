"""The stretch-aware controllers (`cdpr_drake.stretch`): their stretch model against the
plant's, the static hold on an ideal elastic plant (exact EA, no calibration error, exact
sensors), the rigid limit EA -> inf, and the refusal of a bad belief.

Independent references: the plant's own tension law (`truth.cables.cable_tension`) and static
start (`truth.cables.equilibrium_lengths`), the plant's true pose, the uncompensated controller.
"""

from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import kinematics, layouts, stretch
from cdpr_drake.config import ScenarioError, default_scenario_path, load_scenario
from cdpr_drake.model import GRAVITY, cogiro
from cdpr_drake.experiment import make_diagram, simulate
from cdpr_drake.payload import pallet
from cdpr_drake.dynamics import inverse_dynamics, to_base_frame
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.composite import CompositeGains, DualSpaceCompositeAdaptive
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
  composite+damping: !DualSpaceCompositeAdaptiveConfig {drawing_point_friction: {sensors_at: platform}},
  composite+elastic+damping: !DualSpaceCompositeAdaptiveConfig {drawing_point_friction: {sensors_at: platform}}}}"""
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
    inputs, no stretch state; the realistic file's stretch-aware entries are its four new ones
    (two of them damped, docs/studies/damping.md)."""
    scenario = load_scenario(REALISTIC)
    believing = sorted(name for name, c in scenario.controllers.items() if getattr(c, "elasticity", None))
    assert believing == ["adaptive+elastic", "adaptive+elastic+damping", "composite+elastic",
                         "composite+elastic+damping"]
    handles = make_diagram(scenario, controller="adaptive", log=False)
    ctrl = handles.diagram.GetSubsystemByName("controller")
    assert not ctrl.HasInputPort("measured_tensions") and not ctrl.HasOutputPort("homing_stretch")
    ctrl = make_diagram(scenario, controller="adaptive+elastic", log=False).diagram.GetSubsystemByName("controller")
    assert ctrl.HasInputPort("distributed_tensions") and ctrl.HasOutputPort("homing_stretch")


def _one_update(model, pose, accel, known_payload, *, tensions=None, samples=1, composite=False):
    """A stretch-aware adaptive (or ``composite``) controller (reference side off, payload
    schedule known) after ``samples`` samples at rest at ``pose`` (no tension read by default:
    no stretch; else ``tensions``, believed on cables too stiff to stretch), the desired
    acceleration ``accel`` and the payload ``known_payload``: (the system, its context, the
    rotation of its pose estimate)."""
    belief = stretch.CableStretchBelief(axial_stiffness=[2.5e5 if tensions is None else 1e30],
                                        drum_side_length=[5.0], reference=False, payload_schedule=True)
    nominal = NominalDynamics.of(model, viscous=0.03, dry=1.2)
    if composite:
        system = DualSpaceCompositeAdaptive(model, nominal, adaptation=adaptation(),
                                            composite=CompositeGains(kappa=2e-3, bandwidth=30.0),
                                            gains=PAPER_GAINS, initial_pose=pose, elasticity=belief)
    else:
        system = DualSpaceAdaptive(model, nominal, adaptation=adaptation(), gains=PAPER_GAINS,
                                   initial_pose=pose, elasticity=belief)
    context = system.CreateDefaultContext()
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, pose))
    fix_inputs(system, context, dict(motor_angles=q, pose_desired=pose, accel_desired=accel, q_desired=q))
    m = model.num_cables
    for name, value in (("measured_tensions", np.zeros(m) if tensions is None else tensions),
                        ("distributed_tensions", np.zeros(m)), ("known_payload", known_payload)):
        system.GetInputPort(name).FixValue(context, value)
    for _ in range(samples):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    return system, context, kinematics.rotation(np.array(system.GetOutputPort("pose_estimate").Eval(context))[3:6])


def _payload_wrench(load, Q, accel):
    """The Newton-Euler wrench about P that holds ``load`` at rest (x_dot = 0) at the rotation
    ``Q`` and the acceleration ``accel`` = [a; alpha]: F = m (a + alpha x c + g e_z), M = I_P
    alpha + m c x (a + g e_z), c = Q c_b, I_P = Q I_G Q^T + m (|c|^2 I - c c^T)."""
    c = Q @ load.com
    inertia = Q @ load.inertia_at_com @ Q.T + load.mass * (c @ c * np.eye(3) - np.outer(c, c))
    linear = accel[0:3] + np.array([0.0, 0.0, GRAVITY])
    return np.concatenate((load.mass * (linear + np.cross(accel[3:6], c)),
                           inertia @ accel[3:6] + load.mass * np.cross(c, linear)))


def test_the_known_payload_is_fed_forward_as_its_newton_euler_wrench():
    """Eq. S9-S10: with the schedule known, the feedforward adds Y_x(x_dot, x_ddot_r, x_dot_r)
    theta_p,x, which at rest (x_dot = 0, e_q = 0) is the payload's Newton-Euler wrench about P
    at the desired acceleration (`_payload_wrench`, from its mass, COM and inertia, not the
    regressor): the wrench command with and without the payload differs by it to 1e-9."""
    model = cogiro()
    pose = np.array([0.5, -0.3, 1.5, 0.05, -0.02, 0.1])
    accel = np.array([0.3, -0.2, 0.5, 0.2, -0.1, 0.15])
    load = pallet(mass=110.0, com=(0.1, -0.05, -0.3))
    wrench = []
    for known in (np.zeros(10), load.body_parameters()):
        system, context, Q = _one_update(model, pose, accel, known)
        wrench.append(np.array(system.GetOutputPort("wrench_command").Eval(context)))
    np.testing.assert_allclose(wrench[1] - wrench[0], _payload_wrench(load, Q, accel), rtol=0, atol=1e-9)


def test_the_composite_predicts_the_tensions_of_the_known_payload():
    """Eq. S12 at rest: the sensors read the tensions W^+ (f_platform + f_payload) of the
    platform as the controller believes it (`dynamics.inverse_dynamics` of its initial
    estimates) and of the pallet (`_payload_wrench`, by hand): with the payload known the
    platform's prediction error eps_x vanishes, and stays 0 (the estimates have nothing to
    learn); unknown, it is the pallet's wrench at the first sample, which the estimates learn."""
    model = cogiro()
    pose = np.array([0.5, -0.3, 1.5, 0.05, -0.02, 0.1])
    load = pallet(mass=110.0, com=(0.1, -0.05, -0.3))
    Q = kinematics.rotation(pose[3:6])
    nominal = NominalDynamics.of(model, viscous=0.03, dry=1.2)
    platform = inverse_dynamics(to_base_frame(nominal.theta_body, Q), np.zeros(6), np.zeros(6))
    W = kinematics.wrench_matrix(model, pose)
    tensions = np.linalg.pinv(W) @ (platform + _payload_wrench(load, Q, np.zeros(6)))
    for known, expected, samples in ((load.body_parameters(), np.zeros(6), 3),
                                     (np.zeros(10), _payload_wrench(load, Q, np.zeros(6)), 1)):
        system, context, _ = _one_update(model, pose, np.zeros(6), known, tensions=tensions, samples=samples,
                                         composite=True)
        eps_x = np.array(system.GetOutputPort("prediction_error").Eval(context))[6:12]
        np.testing.assert_allclose(eps_x, expected, rtol=0, atol=1e-6)


def test_a_belief_may_give_one_number_for_every_cable():
    """The belief's per-cable fields are `model.per_cable_field`s, as the plant's: a plain number
    in the scenario is that value for every cable (the shipped file writes them so)."""
    scenario = load_scenario(REALISTIC, overrides=["{controllers: {adaptive+elastic: !DualSpaceAdaptiveConfig "
                                                   "{elasticity: {axial_stiffness: 3.0e5, drum_side_length: 4.0}}}}"])
    columns = scenario.controllers["adaptive+elastic"].elasticity.columns(8)
    np.testing.assert_array_equal(columns[:, [layouts.COL_BELIEVED_EA, layouts.COL_BELIEVED_DRUM_SIDE]],
                                  np.tile([3.0e5, 4.0], (8, 1)))
