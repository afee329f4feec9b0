"""The online compliance estimate of the stretch-aware controllers (`stretch.ComplianceEstimate`,
eq. S30-S34 of docs/theory/stretch.md): the chord's sensitivity to kappa against finite
differences of eq. S3-S5, the estimate on a static pose of an ideal plant against the truth, the
closed loop on the ideal elastic plant with EA believed 30 % low, the believed capstan of the
drum-side readings (eq. S35), and the refusal of a bad setting.

Independent references: finite differences of the chords; the truth's kappa = EA_believed / EA
of a plant built here from its own tension law and homing (`truth.homing`)."""

import numpy as np
import pytest

from cdpr_drake import _kernels, kinematics, layouts, stretch
from cdpr_drake.config import ScenarioError, load_scenario
from cdpr_drake.experiment import simulate
from cdpr_drake.model import cogiro
from cdpr_drake.truth.cables import DrawingPointFriction
from cdpr_drake.truth.homing import drum_lengths_at_zero
from test_stretch import HOLD, IDEAL, REALISTIC

EA_TRUE, D = 2.5e5, 5.0


def _settings(memory=20.0, prior=1e-12):
    return stretch.CableStretchBelief(compliance_estimate=stretch.ComplianceEstimate(
        memory=memory, prior_information=prior)).settings(5e-4)


def _encoders(model, pose0, t0, pose, t):
    """The motor angles of an ideal elastic plant (EA_TRUE, the nominal geometry) homed under load
    at (pose0, t0) and standing at ``pose`` under the tensions ``t``: L = L0 - r q (eq. 1, H5)."""
    def unstretched(chords, tensions):
        return chords + D - stretch.stretch_at_length(np.full(8, EA_TRUE), chords + D, tensions)
    chords0 = kinematics.cable_lengths(model, pose0)
    L0 = drum_lengths_at_zero("under_load", model.reference_lengths, D, chords0, unstretched(chords0, t0))
    return (L0 - unstretched(kinematics.cable_lengths(model, pose), t)) / model.winch_ratios


def _chords(model, EA, q0, t0, q, t):
    """Eq. S3-S5 with EA: the homing stretch at (q0, t0), the chords at (q, t)."""
    l0, r = model.reference_lengths, model.winch_ratios
    homing = stretch.stretch_at_length(EA, l0 - r * q0 + D, t0)
    out = np.empty(8)
    _kernels.stretched_chords_into(l0, r, EA, np.full(8, D), homing, q, t, out)
    return out


def test_the_chords_sensitivity_to_the_compliance_is_their_derivative():
    """Eq. S31 against central differences of eq. S3-S5 in kappa (EA / kappa), homed under load
    and unstretched, to 1e-9 m."""
    model = cogiro()
    rng = np.random.default_rng(5)
    q0, q = rng.normal(scale=0.5, size=8), rng.normal(scale=5.0, size=8)
    t0, t = rng.uniform(100.0, 400.0, 8), rng.uniform(100.0, 1200.0, 8)
    EA = rng.uniform(1.5e5, 4e5, 8)
    l0, r = model.reference_lengths, model.winch_ratios
    for kappa in (0.7, 1.0, 1.3):
        h = 1e-5
        numeric = (_chords(model, EA / (kappa + h), q0, t0, q, t) - _chords(model, EA / (kappa - h), q0, t0, q, t)) / (2 * h)
        exact = [_kernels.chord_compliance_sensitivity(EA[i], kappa, l0[i] - r[i] * q0[i] + D, t0[i],
                                                       l0[i] - r[i] * q[i], D, t[i], True) for i in range(8)]
        assert np.abs(np.array(exact) - numeric).max() < 1e-9
        unstretched = [_kernels.chord_compliance_sensitivity(EA[i], kappa, 0.0, 0.0, l0[i] - r[i] * q[i], D,
                                                             t[i], False) for i in range(8)]
        assert np.allclose(unstretched, t * (l0 - r * q + D) / EA, rtol=1e-12)


@pytest.mark.parametrize("kappa_true", [0.7, 1.3])
def test_a_static_pose_gives_the_true_compliance(kappa_true):
    """On an ideal plant (exact geometry, sensors, encoders) at one pose, under tensions other than
    the homing's: the residual of the forward kinematics at EA believed = kappa EA is psi
    (kappa - kappa_true) to first order, so a step of eq. S33 without prior or memory (lambda = 0:
    a Gauss-Newton step) lands within 1e-3 of the truth's kappa and three more within 1e-9; the
    residual is then below 1e-9 m and the pose estimate the true pose to 1e-8 m. With a memory
    (lambda ~ 1) the same steps average: the estimate still moves toward the truth every step."""
    model = cogiro()
    rng = np.random.default_rng(11)
    pose0, pose = np.array([0.0, 0.0, 1.0, 0, 0, 0]), np.array([0.8, -0.5, 1.6, 0.02, -0.01, 0.03])
    t0, t = rng.uniform(100.0, 300.0, 8), rng.uniform(200.0, 1200.0, 8)
    q0, q = _encoders(model, pose0, t0, pose0, t0), _encoders(model, pose0, t0, pose, t)
    EA_b = np.full(8, kappa_true * EA_TRUE)
    l0, r = model.reference_lengths, model.winch_ratios

    def steps(settings, n):
        kappa, information, estimate, path = 1.0, settings[_kernels.STRETCH_COMPLIANCE_PRIOR], pose.copy(), []
        for _ in range(n):
            chords = _chords(model, EA_b / kappa, q0, t0, q, t)
            estimate = kinematics.forward_kinematics(model, chords, estimate, residual_tolerance=np.inf).pose
            residual = kinematics.cable_lengths(model, estimate) - chords
            sensitivity = np.array([_kernels.chord_compliance_sensitivity(
                EA_b[i], kappa, l0[i] - r[i] * q0[i] + D, t0[i], l0[i] - r[i] * q[i], D, t[i], True)
                for i in range(8)])
            kappa, information = _kernels.compliance_step(kinematics.jacobian(model, estimate), residual,
                                                          np.zeros(8), sensitivity, settings, 5e-4, kappa,
                                                          information)
            path.append(kappa)
        return np.array(path)

    newton = steps(_settings(memory=1e-6), 4)
    assert abs(newton[0] - kappa_true) < 1e-3 and abs(newton[-1] - kappa_true) < 1e-9
    fk = kinematics.forward_kinematics(model, _chords(model, EA_b / newton[-1], q0, t0, q, t), pose,
                                       residual_tolerance=np.inf)
    assert fk.residual < 1e-9 and np.abs(fk.pose - pose).max() < 1e-8
    averaged = np.abs(steps(_settings(), 4) - kappa_true)
    assert averaged[0] < 1e-3 and np.all(np.diff(averaged) < 0)


def test_the_ideal_plant_held_with_ea_believed_30_percent_low_finds_its_compliance():
    """The ideal elastic plant of tests/test_stretch.py held at home, the pallet lifted at 2 s,
    the adaptive entry believing EA = 1.75e5 N (the truth's 2.5e5 N: kappa = 0.7) with the
    estimate on: the lift's tension change at a fixed pose is the excitation; 10 s later the
    estimate is within 0.01 of 0.7 (0.7065: the prior I_0 still holds ~2 % of the step at this
    symmetric pose) and the platform within 0.5 mm of the target, where the same
    belief without the estimate leaves it 2 mm and more off (the stretch of the pallet's tensions
    believed 43 % too large)."""
    belief = "{{controllers: {{adaptive+elastic: !DualSpaceAdaptiveConfig {{elasticity: {{axial_stiffness: 1.75e5{}}}}}}}}}"
    results = []
    for extra in (", compliance_estimate: {}", ""):
        scenario = load_scenario(REALISTIC, overrides=[IDEAL, HOLD, "{duration: 12.0}", belief.format(extra)])
        result = simulate(scenario, controller="adaptive+elastic")
        assert result.status == "complete", result.reason
        assert result.metrics["fk_failures"] == 0 and result.metrics["slack_events"] == 0
        t, pose = result.logs["pose"]
        end = t > t[-1] - 0.5
        results.append(np.linalg.norm(pose[end, 0:3] - result.logs["pose_desired"][1][end, 0:3], axis=1))
        if extra:
            assert abs(result.logs["compliance_estimate"][1][-1, 0] - 0.7) < 0.01
        else:
            assert "compliance_estimate" not in result.logs
    assert results[0].max() < 5e-4 and results[1].min() > 2e-3


@pytest.mark.parametrize("setting, field", [
    ("{memory: 0.0}", "compliance_estimate.memory"),
    ("{memory: .inf}", "compliance_estimate.memory"),
    ("{prior_information: -1.0}", "compliance_estimate.prior_information"),
    ("{bounds: [1.2, 2.0]}", "compliance_estimate.bounds"),
    ("{bounds: [0.0, 2.0]}", "compliance_estimate.bounds"),
    ("{bounds: [0.5]}", "compliance_estimate.bounds"),
    ("{bounds: [.nan, 2.0]}", "compliance_estimate.bounds")])
def test_a_bad_estimate_setting_is_refused_naming_the_field(setting, field):
    with pytest.raises(ScenarioError, match=f"controllers.adaptive\\+elastic.elasticity.{field}"):
        load_scenario(REALISTIC, overrides=["{controllers: {adaptive+elastic: !DualSpaceAdaptiveConfig "
                                            f"{{elasticity: {{compliance_estimate: {setting}}}}}}}}}"])


def test_the_estimate_is_off_by_default():
    """The shipped stretch-aware entries believe EA as given: no estimate in their settings."""
    scenario = load_scenario(REALISTIC)
    for name in ("adaptive+elastic", "composite+elastic"):
        belief = scenario.controllers[name].elasticity
        assert belief.compliance_estimate is None
        assert belief.settings(5e-4)[_kernels.STRETCH_COMPLIANCE] == 0.0


def test_the_believed_capstan_gives_back_the_platform_side_tensions():
    """Eq. S35 against the capstan law written here (C8 of docs/theory/cables.md): drum-side
    readings t e^(mu beta sigma), beta = pi - acos(w . u) at the pose, sigma = tanh(r q_dot / v0),
    divided back to t to 1e-9 N; mu = 0 leaves them as they are."""
    model = cogiro()
    rng = np.random.default_rng(2)
    pose = np.array([0.5, -0.3, 1.4, 0.01, 0.02, -0.03])
    t, qdot = rng.uniform(100.0, 1200.0, 8), rng.normal(scale=0.05, size=8)
    w, mu, v0 = np.array([0.0, 0.0, -1.0]), 0.08, 1e-3
    unit = kinematics.cable_geometry(model, pose).unit
    beta = np.pi - np.arccos(unit @ w)
    drum = t * np.exp(mu * beta * np.tanh(model.winch_ratios * qdot / v0))
    cables = layouts.CONTROLLER_CABLES.columns(
        8, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths, r=model.winch_ratios,
        inv_r=1.0 / model.winch_ratios, kp=np.full(8, 30.0), kd=np.ones(8))
    for coefficient, expected in ((mu, t), (0.0, drum)):
        belief = stretch.CableStretchBelief(drawing_point_friction=DrawingPointFriction(
            coefficient=coefficient, winch_directions=[w.tolist()], sliding_speed=v0))
        readings = drum.copy()
        _kernels.platform_side_tensions_into(cables, belief.columns(8), v0, pose, qdot, readings)
        assert np.abs(readings - expected).max() < 1e-9


@pytest.mark.parametrize("texts, message", [
    (["{controllers: {composite+elastic: !DualSpaceCompositeAdaptiveConfig {elasticity: {drawing_point_friction: "
      "{coefficient: 0.08}}}}}"], "composite\\+elastic.elasticity.drawing_point_friction = 'given'; not with a composite"),
    ([IDEAL, "{controllers: {adaptive+elastic: !DualSpaceAdaptiveConfig {elasticity: {drawing_point_friction: "
      "{coefficient: 0.08}}}}}"], "only with the sensors at the drum"),
    (["{controllers: {adaptive+elastic: !DualSpaceAdaptiveConfig {elasticity: {drawing_point_friction: "
      "{coefficient: -0.1}}}}}"], "adaptive\\+elastic.elasticity.drawing_point_friction.coefficient")])
def test_a_believed_capstan_where_it_cannot_apply_is_refused(texts, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario(REALISTIC, overrides=texts)


def test_with_a_believed_capstan_the_estimate_waits_for_every_cable_to_slide():
    """Eq. S35's gate: updates while min |r q_dot| >= 5 v0 (sigma = tanh(5) = 0.9999), not below;
    always without a believed capstan."""
    model = cogiro()
    cables = layouts.CONTROLLER_CABLES.columns(
        8, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths, r=model.winch_ratios,
        inv_r=1.0 / model.winch_ratios, kp=np.full(8, 30.0), kd=np.ones(8))
    believing = stretch.CableStretchBelief(drawing_point_friction=DrawingPointFriction(coefficient=0.08)).settings(5e-4)
    v0 = believing[_kernels.STRETCH_CAPSTAN_SLIDING]
    speeds = np.full(8, 5.01 * v0) / model.winch_ratios * np.array([1, -1] * 4)
    assert _kernels.sliding(cables, believing, speeds)
    speeds[3] = 4.99 * v0 / model.winch_ratios[3]
    assert not _kernels.sliding(cables, believing, speeds)
    assert _kernels.sliding(cables, stretch.CableStretchBelief().settings(5e-4), np.zeros(8))
