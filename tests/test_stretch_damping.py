"""The stretch-aware reference closed with the tension damping (eq. D8-D9 of docs/studies/damping.md).

Independent references: the reference side's kernel (`_kernels.stretch_references_into`)
against eq. S2, S6-S8 and D8 written in numpy (numpy's pseudo-inverse for P_N and W^+, not the
kernel's normal equations); the damping kernel's unexplained tension (eq. D9) against eq. D3 in
numpy; the control-rate instability of K_d = 7 without the low-pass against the wrench
recursion of the controller alone (the plant left out: it does not move at 1 kHz).
"""

import numpy as np
import pytest

from cdpr_drake import _kernels, dynamics, kinematics, layouts, stretch, tension, vibration
from cdpr_drake.active_damping import tension_damping_into
from cdpr_drake.config import load_scenario
from cdpr_drake.config.scenario import DampingConfig, ScenarioError
from cdpr_drake.config.validation import damping_feedback
from cdpr_drake.model import cogiro
from cdpr_drake.systems.elastic_linearisation import sampled_system

STEP = 5e-4
REALISTIC = "scenarios/cogiro_realistic.yaml"
LAW = damping_feedback(DampingConfig())
POSE = np.array([-3.0, -1.5, 1.5, 0.0, 0.0, 0.0])   # the realistic trajectory's rest at 8-9 s
EA, DRUM_SIDE, KP = 2.5e5, 5.0, 30.0


@pytest.fixture(scope="module")
def model():
    return cogiro()


def platform(model):
    return dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)


def rest_tensions(model, pose, parameters):
    theta = dynamics.to_base_frame(np.asarray(parameters), kinematics.rotation(pose[3:6]))
    f = -dynamics.gravity_wrench(theta, model.gravity)
    return tension.distribute(kinematics.wrench_matrix(model, pose), f, model.tension_min, model.tension_max,
                              "polygon").tensions, theta, f


def reference_step(model, belief, distributed, tensions, q_d, state_values, theta):
    """One call of `_kernels.stretch_references_into` at POSE, at rest (desired twist and
    acceleration 0); returns (q_ref, qdot_ref, the state after)."""
    m = model.num_cables
    cables = layouts.CONTROLLER_CABLES.columns(
        m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths, r=model.winch_ratios,
        inv_r=1.0 / model.winch_ratios, kp=np.full(m, KP), kd=np.full(m, 7.0))
    inputs = layouts.measured_layout(m).extended(("measured_tensions", m), ("distributed_tensions", m))
    state = layouts.Layout(layouts.stretch_parts(m))
    measured = inputs.stack(pose_desired=POSE, q_desired=q_d, distributed_tensions=distributed)
    s = state.stack(**state_values)
    believed = belief.columns(m)
    jac = np.ascontiguousarray(kinematics.cable_geometry(model, POSE).jacobian)
    q_ref, qdot_ref = np.empty(m), np.empty(m)
    assert _kernels.stretch_references_into(
        cables, (believed, belief.settings(STEP), layouts.stretch_offsets(state)), jac, theta,
        model.gravity, tensions, measured, inputs.offsets(layouts.STRETCH_INPUT_FIELDS), s,
        (q_ref, qdot_ref, np.zeros(m)), (np.zeros(10), np.zeros(10), np.zeros(10)))
    return q_ref, qdot_ref, {name: s[state.rows[name]] for name in state.names}


@pytest.mark.parametrize("bandwidth", [None, 20.0])
def test_the_reference_side_is_eq_s8_with_the_internal_low_pass_of_d8(model, bandwidth):
    """The kernel's q_ref, q_dot_ref, filter states and model tensions t_m against eq. S2,
    S6-S8 (and D8: v = H_i[P_N t_TD], t_m = P_N v + W^+ f_d) in numpy, to 1e-9."""
    m = model.num_cables
    rng = np.random.default_rng(3)
    t0, theta, f_d = rest_tensions(model, POSE, platform(model))
    distributed = t0 + rng.normal(scale=30.0, size=m)
    tensions = t0 + rng.normal(scale=20.0, size=m)
    q_d = kinematics.motor_angles(model, kinematics.cable_lengths(model, POSE))
    values = dict(stretch_started=[1.0], homing_stretch=rng.uniform(0.01, 0.02, m),
                  filtered_tensions=t0 + rng.normal(scale=10.0, size=m),
                  filtered_model_tensions=t0 + rng.normal(scale=10.0, size=m),
                  filtered_reference_stretch=rng.uniform(0.01, 0.02, m),
                  filtered_internal_tensions=rng.normal(scale=40.0, size=m), model_tensions=np.zeros(m))
    belief = stretch.CableStretchBelief(axial_stiffness=[EA], drum_side_length=[DRUM_SIDE],
                                        internal_tension_bandwidth=bandwidth)
    q_ref, qdot_ref, after = reference_step(model, belief, distributed, tensions, q_d, values, theta)
    W = kinematics.wrench_matrix(model, POSE)
    pinv = np.linalg.pinv(W)
    internal = np.eye(m) - pinv @ W
    if bandwidth is None:
        t_m = internal @ distributed + pinv @ f_d
    else:
        bi = np.exp(-bandwidth * STEP)
        v = bi * values["filtered_internal_tensions"] + (1 - bi) * internal @ distributed
        np.testing.assert_allclose(after["filtered_internal_tensions"], v, rtol=1e-9)
        t_m = internal @ v + pinv @ f_d
    slow = np.exp(-STEP / belief.tension_time_constant)
    ht = slow * values["filtered_tensions"] + (1 - slow) * tensions
    hm = slow * values["filtered_model_tensions"] + (1 - slow) * t_m
    t_d = ht + t_m - hm
    r = model.winch_ratios
    chord = model.reference_lengths - r * q_d
    D = (chord + DRUM_SIDE) * t_d / (EA + t_d) - values["homing_stretch"]
    beta = np.exp(-belief.rate_bandwidth * STEP)
    np.testing.assert_allclose(after["model_tensions"], t_m, rtol=1e-9)
    np.testing.assert_allclose(q_ref, q_d + D / r, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(qdot_ref, (1 - beta) / STEP * (D - values["filtered_reference_stretch"]) / r,
                               rtol=1e-7, atol=1e-12)


def damping_kernel(model, settings, u_tensions, s_values, state, inputs):
    m = model.num_cables
    cables = layouts.DAMPING_CABLES.columns(
        m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths, r=model.winch_ratios,
        inv_r=1.0 / model.winch_ratios, kp=np.full(m, KP), capstan=np.zeros((m, 4)))
    u = inputs.stack(measured_tensions=u_tensions, pose_desired=POSE)
    s = state.stack(**s_values)
    rows = np.append(state.offsets(layouts.DAMPING_FIELDS), state.offsets(layouts.DAMPING_STRETCH_READS))
    shifted = np.empty(inputs.size)
    tension_damping_into(LAW.packed(STEP), cables, settings, inputs.offsets(layouts.DAMPING_READS), rows, u, s,
                         shifted)
    return {name: s[state.rows[name]] for name in state.names}


@pytest.mark.parametrize("started", [0.0, 1.0])
def test_the_damping_yields_to_the_unexplained_tension(model, started):
    """Eq. D9: with ``yield_to: unexplained`` the filter of eq. D3 reads t - t_m (t_m the law's
    model tensions of the sample before), and 0 before the law has started."""
    m = model.num_cables
    rng = np.random.default_rng(11)
    nf = LAW.packed(STEP).shape[0] - 1
    state = layouts.Layout(layouts.damping_parts(m, nf) + (("stretch_started", 1), ("model_tensions", m)))
    inputs = layouts.measured_layout(m).extended(("measured_tensions", m))
    t, t_m = rng.uniform(300.0, 900.0, m), rng.uniform(300.0, 900.0, m)
    f = rng.normal(size=m * nf)
    after = damping_kernel(model, layouts.DAMPING_SETTINGS.stack(sliding_speed=1e-3, unexplained=1.0), t,
                           dict(damping_filter=f, stretch_started=[started], model_tensions=t_m), state, inputs)
    a, b, c, d = LAW.discrete(STEP)
    y = (t - t_m) * started
    F = f.reshape(m, nf)
    np.testing.assert_allclose(after["damping_filter"].reshape(m, nf), F @ a.T + np.outer(y, b[:, 0]), rtol=1e-12)
    np.testing.assert_allclose(after["reference_shift"], model.winch_ratios / KP * (F @ c[0] + d[0, 0] * y),
                               rtol=1e-12, atol=1e-15)


def reference_loop(model, pose, parameters, *, kd, bandwidth, damping, unexplained=False):
    open_loop = vibration.at_rest(model, pose, parameters, _elastic(), kp=0.0, kd=0.0)
    distribution = vibration.distribution_at_rest(model, pose, parameters)
    t0, _, _ = rest_tensions(model, pose, parameters)
    slope = vibration.stretch_slope(model, pose, t0, axial_stiffness=EA, drum_side_length=DRUM_SIDE)
    reference = vibration.StretchReference(slope, 20.0, 3.0, bandwidth, unexplained)
    loop = dict(period=STEP, kp=KP, kd=kd, winch_ratios=model.winch_ratios, encoder_delay=1,
                feedback=LAW if damping else None, distribution=distribution, reference=reference)
    return vibration.sampled_loop(open_loop, **loop)[0], sampled_system(open_loop, **loop), distribution, slope


def _elastic():
    from cdpr_drake.truth.cables import ElasticCables
    return ElasticCables(axial_stiffness=[EA], damping=[1e-2], drum_side_length=[DRUM_SIDE])


def test_the_exported_linear_system_has_the_modes_of_the_combined_loop(model):
    """The sampled LinearSystem of the combined law (the PD through the distribution, the
    stretch reference, the damping on the unexplained tension) has `vibration.sampled_loop`'s
    eigenvalues to 1e-9, and its slowest platform modes are damped beyond 0.3 (eq. D8-D9)."""
    a, system, _, _ = reference_loop(model, POSE, platform(model), kd=7.0, bandwidth=20.0, damping=True,
                                     unexplained=True)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(system.A())), np.sort_complex(np.linalg.eigvals(a)),
                               rtol=0, atol=1e-9)
    assert system.time_period() == STEP
    modes = vibration.sampled_modes(system.A(), STEP)
    platform_modes = (modes.frequencies > 0.5) & (modes.frequencies < 2.0)
    assert platform_modes.any() and np.all(modes.damping_ratios[platform_modes] > 0.3)
    assert np.abs(np.linalg.eigvals(a)).max() < 1.0


def test_kd_7_on_the_stretch_reference_is_unstable_at_the_control_rate_without_d8(model):
    """K_d = 7 on the raw reference: an eigenvalue outside the unit circle at the Nyquist
    frequency, the controller's own loop f -> t_TD -> P_N -> D -> f (its spectral radius from the
    wrench recursion alone, to 5 %); with the low-pass of eq. D8 no eigenvalue above 100 Hz is
    outside; K_d = 1 (the shipped undamped entries) has none either."""
    a, _, distribution, slope = reference_loop(model, POSE, platform(model), kd=7.0, bandwidth=None, damping=False)
    z = np.linalg.eigvals(a)
    worst = z[np.argmax(np.abs(z))]
    assert abs(worst) > 1.2 and abs(np.angle(worst)) > 0.9 * np.pi
    # the wrench recursion: f_{k+1} = W R^-2 [(K_p + K_d a') D_k - K_d a' H[D]_{k-1}], D = sigma P_N T_f f
    m, r = model.num_cables, model.winch_ratios
    beta = np.exp(-20.0 * STEP)
    rate = (1 - beta) / STEP
    S = np.diag(slope) @ distribution.internal() @ distribution.jacobian
    to_wrench = distribution.wrench_matrix @ np.diag(r ** -2.0)
    recursion = np.block([[to_wrench @ ((KP + 7.0 * rate) * S), -7.0 * rate * to_wrench],
                          [(1 - beta) * S, beta * np.eye(m)]])
    radius = np.abs(np.linalg.eigvals(recursion)).max()
    assert abs(abs(worst) - radius) < 0.05 * radius, (abs(worst), radius)
    shipped = vibration.StretchReference(slope, 20.0, 3.0, None)
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(vibration.reference_recursion(
        distribution, shipped, period=STEP, kp=KP, kd=7.0, winch_ratios=r))).max(), radius, rtol=1e-12)

    def fast(a):
        z = np.linalg.eigvals(a)
        return np.abs(z[np.abs(np.angle(z)) > 2 * np.pi * 100.0 * STEP]).max()
    assert fast(reference_loop(model, POSE, platform(model), kd=7.0, bandwidth=20.0, damping=False)[0]) < 1.0
    assert fast(reference_loop(model, POSE, platform(model), kd=1.0, bandwidth=None, damping=False)[0]) < 1.0


@pytest.mark.parametrize("text, field, words", [
    ("{adaptive+elastic+damping: !DualSpaceAdaptiveConfig {elasticity: {internal_tension_bandwidth: null}}}",
     "controllers.adaptive+elastic+damping.kd = 7.0", "internal_tension_bandwidth"),
    ("{adaptive+elastic: !DualSpaceAdaptiveConfig {kd: 7.0}}",          # the divergence of the last session
     "controllers.adaptive+elastic.kd = 7.0", "at the waypoint of t = 8 s"),
    ("{adaptive+elastic+damping: !DualSpaceAdaptiveConfig {damping: {rate_gain: 1.0}}}",
     "controllers.adaptive+elastic+damping.damping = ", "linearised loop is stable"),
    ("{adaptive+elastic+damping: !DualSpaceAdaptiveConfig {elasticity: {internal_tension_bandwidth: -1.0}}}",
     "controllers.adaptive+elastic+damping.elasticity.internal_tension_bandwidth", "positive"),
    ("{adaptive+damping: !DualSpaceAdaptiveConfig {damping: {yield_to: unexplained}}}",
     "controllers.adaptive+damping.damping.yield_to", "elasticity"),
    ("{adaptive+elastic+damping: !DualSpaceAdaptiveConfig {damping: {yield_to: strain}}}",
     "controllers.adaptive+elastic+damping.damping.yield_to", "tension, unexplained"),
])
def test_a_bad_combined_law_is_refused_at_load_naming_the_field(text, field, words):
    with pytest.raises(ScenarioError) as error:
        load_scenario(REALISTIC, overrides=["{controllers: %s}" % text])
    assert field in str(error.value) and words in str(error.value), str(error.value)
