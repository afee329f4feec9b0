"""The stretch-aware controllers (`cdpr_drake.stretch`): their stretch model against the
plant's, the static hold on an ideal elastic plant (exact EA, no calibration error, exact
sensors), the rigid limit EA -> inf, and the refusal of a bad belief.

Independent references: the plant's own tension law (`truth.cables.cable_tension`) and static
start (`truth.cables.equilibrium_lengths`), the plant's true pose, the uncompensated controller.
"""

from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import _kernels, kinematics, layouts, stretch
from cdpr_drake.config import ScenarioError, default_scenario_path, load_scenario
from cdpr_drake.model import GRAVITY, cogiro
from cdpr_drake.experiment import make_diagram, simulate
from cdpr_drake.payload import PayloadSchedule, pallet
from cdpr_drake.dynamics import inverse_dynamics, to_base_frame
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.composite import CompositeGains, DualSpaceCompositeAdaptive
from cdpr_drake.systems.feedforward import NominalDynamics
from cdpr_drake.truth.cables import DrawingPointFriction, cable_tension, equilibrium_lengths
from controller_inputs import PAPER_GAINS, adaptation, fix_inputs

REALISTIC = Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_realistic.yaml"
#: The realistic file made ideal but for the elastic cables: the truth's geometry is the
#: nominal one, the sensors read the platform-side tension exactly (no capstan to believe), no
#: drawing-point friction.
IDEAL = """{plant: {geometry_error: {exit_points_std: 0.0, attachment_points_std: 0.0},
 tension_sensors: {at: platform, noise_std: 0.0, resolution: 0.0},
 drawing_point_friction: {coefficient: 0.0}},
 faults: {encoder_counts_per_turn: 0, sensor_delay_samples: 0},
 controllers: {adaptive+elastic: !DualSpaceAdaptiveConfig {elasticity: {drawing_point_friction: null}},
  composite: !DualSpaceCompositeAdaptiveConfig {drawing_point_friction: {sensors_at: platform}},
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
    ("{tension_time_constant: -1.0}", "elasticity.tension_time_constant"),
    ("{transfer_rates: true, payload_schedule: false}", "elasticity.transfer_rates"),
    ("{drawing_point_friction: {coefficient: -0.1}}", "elasticity.drawing_point_friction.coefficient")])
def test_a_bad_belief_is_refused_naming_the_field(belief, field):
    with pytest.raises(ScenarioError, match=f"controllers.adaptive\\+elastic.{field}"):
        load_scenario(REALISTIC, overrides=[f"{{controllers: {{adaptive+elastic: !DualSpaceAdaptiveConfig "
                                            f"{{elasticity: {belief}}}}}}}"])


@pytest.mark.parametrize("override", [
    "{controllers: {composite+elastic: !DualSpaceCompositeAdaptiveConfig {elasticity: {drawing_point_friction: {}}}}}",
    "{plant: {tension_sensors: {at: platform}}, controllers: {composite+elastic: !DualSpaceCompositeAdaptiveConfig "
    "{drawing_point_friction: {sensors_at: platform}}, composite+damping: !DualSpaceCompositeAdaptiveConfig "
    "{drawing_point_friction: {sensors_at: platform}}, composite: !DualSpaceCompositeAdaptiveConfig "
    "{drawing_point_friction: {sensors_at: platform}}}}"])
def test_a_believed_capstan_is_refused_where_it_has_no_drum_readings_to_correct(override):
    """Eq. S16 corrects drum-side readings for the adaptive law: refused for a composite entry
    (it estimates mu) and with the sensors at the platform, naming the field."""
    with pytest.raises(ScenarioError, match=r"controllers.\w+\+elastic.elasticity.drawing_point_friction"):
        load_scenario(REALISTIC, overrides=[override])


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


def test_the_stretch_slopes_are_s2s_derivatives():
    """Eq. S14-S15's slopes of S2 (`_kernels.stretch_slopes`) against central finite differences
    of S2 itself, over the ropes, lengths and tensions of the realistic file and beyond."""
    rng = np.random.default_rng(5)
    for EA, length, t in zip(rng.uniform(1e5, 1e6, 50), rng.uniform(5.0, 25.0, 50), rng.uniform(50.0, 3000.0, 50)):
        by_tension, by_length, curvature = _kernels.stretch_slopes(EA, length, t)
        s2 = _kernels.stretch_of_stretched
        h = 1e-2
        assert by_tension == pytest.approx((s2(EA, length, t + h) - s2(EA, length, t - h)) / (2 * h), rel=1e-8)
        assert by_length == pytest.approx((s2(EA, length + h, t) - s2(EA, length - h, t)) / (2 * h), rel=1e-8)
        h = 1.0
        fd = (s2(EA, length, t + h) - 2 * s2(EA, length, t) + s2(EA, length, t - h)) / h ** 2
        assert curvature == pytest.approx(fd, rel=1e-5)


def _reference_stretch(model, pose, schedule, time, state, filtered):
    """One call of the stretch references (`_kernels.stretch_references_into`, eq. S6-S8 and
    S14-S15) at rest at ``pose``, told the payload of ``schedule`` at ``time`` and its rates, on
    a copy of the stretch state ``state`` (its filter of the rest of the tensions set to
    ``filtered``): (D, D_dot, D_ddot, the filter's new value) per cable, D = r (q_d' - q_d)."""
    m = model.num_cables
    r = model.winch_ratios
    cables = layouts.CONTROLLER_CABLES.columns(m, b=model.attachment_points, a=model.exit_points,
                                               l0=model.reference_lengths, r=r, inv_r=1.0 / r, kp=np.full(m, 30.0),
                                               kd=np.ones(m))
    belief = stretch.CableStretchBelief(axial_stiffness=[2.5e5], drum_side_length=[5.0], payload_schedule=True,
                                        transfer_rates=True, tension_time_constant=1e9)
    parts = layouts.Layout(layouts.stretch_parts(m))
    srows = layouts.stretch_offsets(parts)
    s = state.copy()
    s[parts.rows["filtered_reference_tensions"]] = filtered
    Q = kinematics.rotation(pose[3:6])
    payload_x = to_base_frame(schedule.parameters(time), Q)
    rates = schedule.parameters_trajectory()
    transfer = (payload_x, to_base_frame(rates.EvalDerivative(time, 1)[:, 0], Q),
                to_base_frame(rates.EvalDerivative(time, 2)[:, 0], Q))
    nominal = NominalDynamics.of(model, viscous=0.03, dry=1.2)
    theta_x = to_base_frame(nominal.theta_body, Q) + payload_x
    q_d = kinematics.motor_angles(model, kinematics.cable_lengths(model, pose))
    inputs = layouts.measured_layout(m).extended(("measured_tensions", m), ("distributed_tensions", m),
                                                 ("known_payload", 10), ("known_payload_rates", 20))
    measured = inputs.stack(motor_angles=q_d, pose_desired=pose, q_desired=q_d,
                            distributed_tensions=np.linspace(300.0, 500.0, m))
    jac = kinematics.cable_geometry(model, pose).jacobian
    refs = (np.empty(m), np.empty(m), np.empty(m))
    assert _kernels.stretch_references_into(
        cables, (belief.columns(m), belief.settings(5e-4), srows), np.ascontiguousarray(jac), theta_x, GRAVITY,
        np.linspace(250.0, 450.0, m), measured, inputs.offsets(layouts.TRANSFER_INPUT_FIELDS), s, refs, transfer)
    return r * (refs[0] - q_d), r * refs[1], r * refs[2], s[parts.rows["filtered_reference_tensions"]]


def test_the_told_transfer_gives_the_reference_stretchs_rate_and_acceleration():
    """Eq. S14-S15 against central finite differences in time of the reference stretch D itself
    (eq. S6-S8) along the told lift of the pallet (0.3 s, minimum jerk), at rest with its
    slow filters held (T_t = 1e9 s) and the filter of the rest of the tensions at its level (so
    the dirty derivative of the rest reads 0): D_dot and D_ddot to 1e-5 of their peak."""
    model = cogiro()
    pose = np.array([-1.5, -1.5, 1.5, 0.0, 0.0, 0.0])
    schedule = PayloadSchedule(pallet(), pick_time=0.0, drop_time=10.0, transition=0.3)
    m = model.num_cables
    state = layouts.Layout(layouts.stretch_parts(m)).stack(
        stretch_started=[1.0], filtered_tensions=np.full(m, 300.0), filtered_model_tensions=np.full(m, 320.0))
    h, worst = 1e-4, np.zeros(2)
    peaks = np.zeros(2)
    for time in np.linspace(0.02, 0.28, 9):
        # the rest's filter at the rest w: one step of H from 0 is (1 - beta) w
        filtered = _reference_stretch(model, pose, schedule, time, state, np.zeros(m))[3] / (1.0 - np.exp(-20.0 * 5e-4))
        _, rate, accel, _ = _reference_stretch(model, pose, schedule, time, state, filtered)
        before, now, after = (_reference_stretch(model, pose, schedule, time + dt, state, filtered)[0]
                              for dt in (-h, 0.0, h))
        worst = np.maximum(worst, [np.abs(rate - (after - before) / (2 * h)).max(),
                                   np.abs(accel - (after - 2 * now + before) / h ** 2).max()])
        peaks = np.maximum(peaks, [np.abs(rate).max(), np.abs(accel).max()])
    assert peaks[0] > 0.05 and peaks[1] > 1.0      # m/s, m/s^2: the lift winds in centimetres
    assert np.all(worst <= 1e-5 * peaks), (worst, peaks)


def test_the_believed_capstan_gives_the_platform_side_tensions():
    """Eq. S16 (`_kernels.platform_side_tensions_into`) against the capstan law written by hand:
    each drum-side reading divided by exp(mu beta sigma), the wrap angle beta = pi - acos(w . u)
    between the direction w toward the winch and the chord's u from the exit point A toward the
    attachment point (p + Q b), sigma = sign(q_dot) where the cables slide (|r q_dot| >> v0); at
    rest (sigma 0) and with mu = 0 the readings unchanged."""
    model = cogiro()
    m = model.num_cables
    pose = np.array([0.5, -0.3, 1.5, 0.05, -0.02, 0.1])
    friction = DrawingPointFriction(coefficient=0.08, winch_directions=[[0.0, 0.0, -1.0]], sliding_speed=1e-3)
    r = model.winch_ratios
    cables = layouts.CONTROLLER_CABLES.columns(m, b=model.attachment_points, a=model.exit_points,
                                               l0=model.reference_lengths, r=r, inv_r=1.0 / r, kp=np.ones(m),
                                               kd=np.ones(m))
    readings = np.linspace(300.0, 900.0, m)
    chords = pose[0:3] + model.attachment_points @ kinematics.rotation(pose[3:6]).T - model.exit_points
    u = chords / np.linalg.norm(chords, axis=1)[:, None]
    beta = np.pi - np.arccos(u @ np.array([0.0, 0.0, -1.0]))
    qdot = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)       # 22 mm/s of cable: tanh(22.5) = 1
    for mu, speeds, expected in ((0.08, qdot, readings / np.exp(0.08 * beta * qdot)),
                                 (0.08, np.zeros(m), readings), (0.0, qdot, readings)):
        friction.coefficient = mu
        belief = stretch.CableStretchBelief(drawing_point_friction=friction)
        tensions = readings.copy()
        _kernels.platform_side_tensions_into(cables, belief.columns(m), friction.sliding_speed, pose, speeds,
                                             tensions)
        np.testing.assert_allclose(tensions, expected, rtol=1e-12, atol=0)
