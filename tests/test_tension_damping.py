"""Active damping from the tension sensors (`active_damping`, `systems.tension_damping`).

Independent references: Drake's DiscreteTimeApproximation for the sampled filter (eq. D3); a
numpy recursion of eq. D3 for the compiled kernel; and, for the damped loop, the elastic plant's
own compiled step (`test_cables.Rig`) under the joint PD and the damping kernel with the
diagram's delays (a one-sample encoder register, the controller's hold, the damping block's
hold), started along the slowest mode of the sampled linearisation (`vibration.sampled_loop`):
its modal coordinate then decays as a damped sinusoid whose frequency and damping ratio are
compared with the eigenvalue's.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import DiscreteTimeApproximation
from pydrake.systems.primitives import LinearSystem

from cdpr_drake import kinematics, layouts, vibration
from cdpr_drake.active_damping import TensionFeedback, tension_damping_into
from cdpr_drake.config import load_scenario
from cdpr_drake.config.scenario import DampingConfig, ScenarioError
from cdpr_drake.config.validation import damping_feedback
from cdpr_drake.model import cogiro
from cdpr_drake.truth.cables import DrawingPointFriction
from test_cables import HOME, STEP, Rig
from test_vibration import BETA, DRUM_SIDE, EA, KD, KP, platform_theta

LAW = damping_feedback(DampingConfig())      # the shipped gains
KD_DAMPED = 7.0                              # the joint damping they were designed with
REALISTIC = "scenarios/cogiro_realistic.yaml"


@pytest.fixture(scope="module")
def model():
    return cogiro()


def kernel_constants(model, friction=DrawingPointFriction(), law=LAW):
    """The kernel's constants and a damped controller's input and state layouts (the damping's
    parts only in the state)."""
    m = model.num_cables
    cables = layouts.DAMPING_CABLES.columns(
        m, b=model.attachment_points, a=model.exit_points, l0=model.reference_lengths, r=model.winch_ratios,
        inv_r=1.0 / model.winch_ratios, kp=np.full(m, KP), capstan=friction.columns(m))
    inputs = layouts.measured_layout(m).extended(("measured_tensions", m))
    state = layouts.Layout(layouts.damping_parts(m, law.packed(STEP).shape[0] - 1))
    return cables, inputs, state


def damping_step(filt, cables, settings, inputs, state, u, s):
    """One call of the kernel; returns the shifted input it wrote."""
    shifted = np.empty(inputs.size)
    rows = np.append(state.offsets(layouts.DAMPING_FIELDS), np.zeros(2, dtype=np.int64))   # no model tensions
    tension_damping_into(filt, cables, settings, inputs.offsets(layouts.DAMPING_READS), rows, u, s, shifted)
    return shifted


def test_sampled_filter_is_drakes_zero_order_hold():
    a, b, c, d = LAW.continuous()
    drake = DiscreteTimeApproximation(LinearSystem(a, b, c, d), STEP)
    af, bf, cf, df = LAW.discrete(STEP)
    np.testing.assert_allclose(af, drake.A(), atol=1e-12)
    np.testing.assert_allclose(bf, drake.B(), atol=1e-12 * np.abs(drake.B()).max())
    np.testing.assert_array_equal(cf, drake.C())
    # G(s) has no static gain: at rest under any tension the torque is 0
    f = LAW.rest_state(STEP, [500.0])[0]
    assert abs((cf @ f + df[:, 0] * 500.0)[0]) < 1e-9 * 500.0


def test_kernel_is_the_sampled_law(model):
    """`tension_damping_into` against eq. D3 in numpy over 200 samples of random inputs: the
    held shift and torque, the filter states, and the input handed on, the desired motor
    angles shifted by the shift held from the sample before and every other row as read."""
    m = model.num_cables
    cables, inputs, state = kernel_constants(model)
    rng = np.random.default_rng(3)
    af, bf, cf, df = LAW.discrete(STEP)
    scale = model.winch_ratios / KP
    s = state.stack(damping_filter=LAW.rest_state(STEP, np.full(m, 400.0)).ravel())
    f = LAW.rest_state(STEP, np.full(m, 400.0))
    settings = layouts.DAMPING_SETTINGS.stack(speed_gain=0.7, sliding_speed=1e-3)     # a k_v, to see its torque
    held = np.zeros(m)
    for _ in range(200):
        u = inputs.stack(measured_tensions=400.0 + 50.0 * rng.standard_normal(m),
                         motor_speeds=rng.standard_normal(m), qdot_desired=rng.standard_normal(m),
                         q_desired=rng.standard_normal(m), motor_angles=rng.standard_normal(m))
        t, qdot, qdot_d = (u[inputs.rows[k]] for k in ("measured_tensions", "motor_speeds", "qdot_desired"))
        shift = scale * (f @ cf[0] + df[0, 0] * t)
        f = f @ af.T + np.outer(t, bf[:, 0])
        shifted = damping_step(LAW.packed(STEP), cables, settings, inputs, state, u, s)
        expected = u.copy()
        expected[inputs.rows["q_desired"]] += held
        np.testing.assert_array_equal(shifted, expected)
        np.testing.assert_allclose(s[state.rows["damping_torque"]], 0.7 * (qdot_d - qdot), rtol=1e-12)
        np.testing.assert_allclose(s[state.rows["reference_shift"]], shift, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(s[state.rows["damping_filter"]], f.ravel(), rtol=1e-10, atol=1e-9)
        held = s[state.rows["reference_shift"]].copy()


def test_drum_readings_lose_the_plants_capstan_ratio(model):
    """Sensors at the drum: the kernel divides the plant's own drum tension (capstan mu = 0.08,
    a winch hauling in or paying out) back to the platform-side tension, to rounding."""
    friction = DrawingPointFriction(coefficient=0.08, sliding_speed=1e-3)
    rig = Rig(model, axial_stiffness=EA, damping=BETA, mu=0.08)
    rig.kick(np.zeros(6), qdot=0.05 * np.linspace(-1.0, 1.0, model.num_cables))
    assert np.abs(rig["drum_tensions"] / rig["tensions"] - 1.0).max() > 0.05
    fast = TensionFeedback(0.0, 1.0, 0.0, 1.0 / STEP, 0.0)    # reads the law's input through B_f
    cables, inputs, state = kernel_constants(model, friction, fast)
    u = inputs.stack(measured_tensions=rig["drum_tensions"], motor_speeds=rig["motor_speeds"],
                     pose_desired=HOME)
    s = np.zeros(state.size)
    damping_step(fast.packed(STEP), cables, layouts.DAMPING_SETTINGS.stack(sliding_speed=1e-3, at_drum=1.0), inputs, state, u, s)
    # from rest, each cable's filter state after one sample is B_f y: y = the platform-side tension
    bf = fast.discrete(STEP)[1][:, 0]
    seen = s[state.rows["damping_filter"]].reshape(model.num_cables, -1) / bf
    np.testing.assert_allclose(seen, np.outer(rig["tensions"], np.ones(bf.size)), rtol=1e-12)


def modal_state(rig, model, q0, register, held_pd, filt_state, held_shift, held_damping, parts):
    """X of eq. V5 (`vibration.sampled_parts`) from the emulated loop's signals."""
    m = model.num_cables
    n = 6 + m
    x = np.zeros(2 * n)
    x[0:3] = rig.x[0:3] - HOME[0:3]
    Q = kinematics.quaternion_to_rotation(rig.x[3:7])
    x[3:6] = 0.5 * np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])   # small rotation
    x[6:n] = rig["motor_angles"] - q0
    x[n:n + 6] = rig.x[7:13]
    x[n + 6:] = rig["motor_speeds"]
    return parts.stack(x=x, e=register, p=held_pd, f=filt_state, h=held_shift, w=held_damping)


def test_damped_ring_down_matches_the_sampled_linearisation(model):
    """The slowest mode of the damped loop (the shipped gains and K_d, a one-sample encoder delay),
    started along its eigenvector on the elastic plant's step: frequency within 2 %, damping
    ratio within 10 % of the eigenvalue's (fitted to the modal coordinate's log over 1.5 s)."""
    m = model.num_cables
    rig = Rig(model, axial_stiffness=EA, damping=BETA)
    open_loop = vibration.linearise(model, HOME, platform_theta(model), rig.t0, axial_stiffness=EA, damping=BETA,
                                    drum_side_length=DRUM_SIDE, kp=0.0, kd=0.0)
    a, *_ = vibration.sampled_loop(open_loop, period=STEP, kp=KP, kd=KD_DAMPED, winch_ratios=model.winch_ratios,
                                   encoder_delay=1, feedback=LAW)
    values, vectors = np.linalg.eig(a)
    modes = vibration.sampled_modes(a, STEP)
    assert modes.damping_ratios[0] > 0.3 and modes.frequencies[0] < 3.0   # the damped cable-motor mode
    f0, zeta0 = modes.frequencies[0], modes.damping_ratios[0]
    slowest = 2 * np.pi * f0 * (1j - zeta0 / np.sqrt(1 - zeta0 ** 2))
    k = int(np.argmin(np.abs(np.log(values.astype(complex)) / STEP - slowest)))
    left = np.linalg.inv(vectors)[k]
    nf = LAW.packed(STEP).shape[0] - 1
    parts = vibration.sampled_parts(m, 1, nf)
    start = (vectors[:, k] / np.abs(vectors[parts.rows["x"], k][0:3]).max()).real * 2e-3   # 2 mm
    rows = parts.rows
    q0 = rig["motor_angles"].copy()
    z = start[rows["x"]]
    rig.x[0:3] += z[0:3]
    rig.x[7:13] = z[14:20]
    rig["motor_angles"][:] += z[6:14]
    rig["motor_speeds"][:] = z[20:28]
    rig.refresh()          # the small rotation z[3:6] is left out: a few 1e-5 rad at most
    register, held_pd = start[rows["e"]].copy(), start[rows["p"]].copy()
    cables, inputs, state = kernel_constants(model)
    s = state.stack(damping_torque=start[rows["w"]], reference_shift=start[rows["h"]],
                    damping_filter=start[rows["f"]] + LAW.rest_state(STEP, rig.t0).ravel())
    settings = layouts.DAMPING_SETTINGS.stack(speed_gain=LAW.speed_gain, sliding_speed=1e-3)
    filt = LAW.packed(STEP)
    tau0, rest_filter = rig.tau.copy(), LAW.rest_state(STEP, rig.t0).ravel()
    eta = []
    for _ in range(int(1.5 / STEP)):
        held_shift = s[state.rows["reference_shift"]].copy()
        eta.append(left @ modal_state(rig, model, q0, register, held_pd, s[state.rows["damping_filter"]] - rest_filter,
                                      held_shift, s[state.rows["damping_torque"]], parts))
        rig.tau = tau0 + held_pd + s[state.rows["damping_torque"]]
        q_read, qdot_read = register[:m], register[m:]
        new_pd = -KP * (q_read - held_shift) - KD_DAMPED * qdot_read
        u = inputs.stack(measured_tensions=rig["measured_tensions"], motor_speeds=qdot_read, pose_desired=HOME)
        damping_step(filt, cables, settings, inputs, state, u, s)
        register = np.r_[rig["motor_angles"] - q0, rig["motor_speeds"]]
        held_pd = new_pd
        rig.step()
    eta = np.array(eta)
    t = STEP * np.arange(eta.size)
    keep = t > 0.05              # after the other modes the start touched have died out
    sigma = -np.polyfit(t[keep], np.log(np.abs(eta[keep])), 1)[0]
    omega_d = np.polyfit(t[keep], np.unwrap(np.angle(eta[keep])), 1)[0]
    f_sim = abs(omega_d) / (2 * np.pi)
    zeta_sim = sigma / np.hypot(sigma, omega_d)
    f_model, zeta_model = modes.frequencies[0], modes.damping_ratios[0]
    assert abs(f_sim - f_model) < 0.02 * f_model, (f_sim, f_model)
    assert abs(zeta_sim - zeta_model) < 0.1 * zeta_model, (zeta_sim, zeta_model)


@pytest.mark.parametrize("text, field", [
    ("{damping: {tension_gain: .nan}}", "controllers.adaptive+damping.damping.tension_gain"),
    ("{damping: {speed_gain: .inf}}", "controllers.adaptive+damping.damping.speed_gain"),
    ("{damping: {bandwidth: 1500.0}}", "controllers.adaptive+damping.damping.bandwidth"),
    ("{damping: {high_pass: 0.0}}", "controllers.adaptive+damping.damping.high_pass"),
    ("{damping: {rate_gain: 1.0}}", "controllers.adaptive+damping.damping = "),       # unstable loop
    ("{damping: {speed_gain: -8.0}}", "controllers.adaptive+damping.damping = "),     # K_d + k_v < 0
    ("{damping: {drawing_point_friction: {coefficient: -0.1}}}", "controllers.adaptive+damping.damping.drawing_point_friction.coefficient"),
])
def test_bad_damping_is_refused_at_load_naming_the_field(text, field):
    with pytest.raises(ScenarioError) as error:
        load_scenario(REALISTIC, overrides=["{controllers: {adaptive+damping: !DualSpaceAdaptiveConfig %s}}" % text])
    assert field in str(error.value), str(error.value)
    if field.endswith("= "):
        assert "linearised loop is stable" in str(error.value)


def test_the_damping_is_wired_only_when_asked(model):
    """Off by default: the diagram is the one without damping (MotorTorque's Adder of two, no
    tension input to the adaptive controller); on, the controller reads the sensors, shifts its
    own references and adds its torque, both logged, the shift ~0 at the static start."""
    from cdpr_drake.experiment.diagram import make_diagram
    from pydrake.systems.analysis import Simulator
    scenario = load_scenario(REALISTIC, overrides=["{duration: 0.02}"])
    plain = make_diagram(scenario, controller="adaptive", log=False).diagram
    assert plain.GetSubsystemByName("motor_torque").num_input_ports() == 2
    assert not plain.GetSubsystemByName("controller").HasInputPort("measured_tensions")
    handles = make_diagram(scenario, controller="adaptive+damping")
    damped = handles.diagram
    assert damped.GetSubsystemByName("motor_torque").num_input_ports() == 3
    assert {"damping_torque", "reference_shift"} <= set(handles.signals)
    simulator = Simulator(damped)
    simulator.AdvanceTo(0.02)
    ctrl = damped.GetSubsystemByName("controller")
    shift = ctrl.GetOutputPort("reference_shift").Eval(ctrl.GetMyContextFromRoot(simulator.get_context()))
    # at rest only the sensors' noise (2 N) moves the reference: r |G| / K_p <= 0.006 rad per N
    assert 0 < np.abs(shift).max() < 0.05


def test_the_damped_controller_shifts_the_laws_references(model):
    """A damped controller's law reads the trajectory's desired motor angles plus the held shift:
    with the same inputs and the damped controller's state copied into an undamped one whose
    desired motor angles carry that shift, the two updates give the same outputs to rounding."""
    from cdpr_drake.systems.controller import CdprController, JointPD, JointPDLaw, PdGains
    from cdpr_drake.systems.tension_damping import TensionDamping
    m = model.num_cables
    t0 = np.full(m, 900.0)
    gains = PdGains(kp=KP, kd=KD_DAMPED)
    damped = CdprController(model, JointPDLaw(m), gains=gains, damping=TensionDamping(LAW, t0))
    plain = JointPD(model, gains=gains)
    rng = np.random.default_rng(5)
    desired = layouts.desired_layout(m)
    q0 = kinematics.motor_angles(model, kinematics.cable_lengths(model, model.reference_pose))
    d = desired.stack(pose_desired=model.reference_pose, q_desired=q0 + 1e-3 * rng.standard_normal(m))
    q = q0 + 1e-3 * rng.standard_normal(m)
    shift = 1e-3 * rng.standard_normal(m)
    out = {}
    for name, ctrl in (("damped", damped), ("plain", plain)):
        ctx = ctrl.CreateDefaultContext()
        ctrl.GetInputPort("motor_angles").FixValue(ctx, q)
        ctrl.GetInputPort("motor_speeds").FixValue(ctx, np.zeros(m))
        if name == "damped":
            ctrl.GetInputPort("desired").FixValue(ctx, d)
            ctrl.GetInputPort("measured_tensions").FixValue(ctx, t0 + 50.0)
            leaf_ctx = ctrl.GetSubsystemContext(ctrl.GetSubsystemByName("control_law"), ctx)
            state = leaf_ctx.get_discrete_state(0).get_value().copy()
            state[ctrl.state_rows["reference_shift"]] = shift
            leaf_ctx.SetDiscreteState(0, state)
        else:
            shifted = d.copy()
            shifted[desired.rows["q_desired"]] += shift
            ctrl.GetInputPort("desired").FixValue(ctx, shifted)
        new = ctrl.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()
        out[name] = new
    rows = damped.state_rows
    for key in ("wrench_command", "joint_feedforward", "pose_estimate"):
        np.testing.assert_array_equal(out["damped"][rows[key]], out["plain"][plain.state_rows[key]])
    # and the damping term moved on: the new shift is eq. D3's from the rest state under t0
    af, bf, cf, df = LAW.discrete(STEP)
    f = LAW.rest_state(STEP, t0)
    expected = model.winch_ratios / KP * (f @ cf[0] + df[0, 0] * (t0 + 50.0))
    np.testing.assert_allclose(out["damped"][rows["reference_shift"]], expected, rtol=1e-10)
