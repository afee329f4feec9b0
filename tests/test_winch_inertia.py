"""The winch-inertia feedforward of the dual-space controllers (`systems.feedforward`, (F1)-(F2)):
tau_ff += I_m q_ddot_d with a believed ``nominal.motor_inertia``, off by default.

- Against the plant's own eq. 10 (its forward dynamics, (M + JR^T I_m JR) x_ddot = ..., checked
  against Drake's free body in tests/test_plant.py): on the reference of a moving point, with no
  friction and the exact model, the motor torque the controller commands (tau_ff + R t for a t
  with W t = f) gives the plant the desired acceleration to 1e-9; without the term it does not.
- In the closed loop on a fast move (rigid plant, no friction): without the term the PD's
  wrench pays for it, f_PD ~ W R^-1 I_m q_ddot_d (W t = f_ff + f_PD + W R^-1 (tau_ff - I_m q_ddot)
  with the platform on its reference); with it, the PD's wrench drops by that much.
"""

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.config import ScenarioError, default_scenario_path, load_scenario
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.composite import CompositeGains, DualSpaceCompositeAdaptive
from cdpr_drake.systems.controller import CdprController
from cdpr_drake.systems.feedforward import DualSpaceFeedforward, NominalDynamics
from cdpr_drake.systems.plant import CdprPlant
from controller_inputs import PAPER_GAINS, adaptation, fix_inputs

KINDS = ("feedforward", "adaptive", "composite")


def controller(kind, model, motor_inertia, pose):
    """A controller of ``kind`` believing the exact platform, no friction and ``motor_inertia``,
    started at ``pose`` (where the adaptive laws' base-frame estimates are the platform's)."""
    nominal = NominalDynamics.of(model, viscous=0.0, dry=0.0, motor_inertia=motor_inertia)
    if kind == "feedforward":
        return DualSpaceFeedforward(model, nominal, gains=PAPER_GAINS, initial_pose=pose)
    # the adaptive laws' bounds must hold the frictionless initial estimates
    law = adaptation(dry_bounds=[0.0, 5.0], viscous_bounds=[0.0, 0.03])
    if kind == "adaptive":
        return DualSpaceAdaptive(model, nominal, adaptation=law, gains=PAPER_GAINS, initial_pose=pose)
    return DualSpaceCompositeAdaptive(model, nominal, adaptation=law, gains=PAPER_GAINS, initial_pose=pose,
                                      composite=CompositeGains(kappa=2e-3, bandwidth=30.0))


def reference_points(rng, count=4):
    """Poses in the workspace with planned-move speeds and accelerations (~1 m/s, ~5 m/s^2)."""
    for _ in range(count):
        pose = np.r_[rng.uniform([-2.0, -1.5, 1.0], [2.0, 1.5, 2.5]), rng.uniform(-0.1, 0.1, 3)]
        yield pose, np.r_[rng.normal(size=3), 0.2 * rng.normal(size=3)], \
            np.r_[5.0 * rng.normal(size=3), rng.normal(size=3)]


def commanded_acceleration(model, kind, motor_inertia, pose, twist, accel):
    """The plant's acceleration (its eq. 6-10, no friction) under the motor torque the
    controller commands on the reference (q = q_d, q_dot = q_dot_d, the pose estimate x_d)."""
    r = model.winch_ratios
    J = kinematics.cable_geometry(model, pose).jacobian
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, pose))
    qdot = -J @ twist / r
    system = controller(kind, model, motor_inertia, pose)
    context = system.CreateDefaultContext()
    fix_inputs(system, context, dict(motor_angles=q, motor_speeds=qdot, pose_desired=pose,
                                     twist_desired=twist, accel_desired=accel, q_desired=q, qdot_desired=qdot))
    if kind == "composite":
        system.GetInputPort("measured_tensions").FixValue(context, np.full(8, 500.0))
    system.set_pose_estimate(context, pose)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    f = system.GetOutputPort("wrench_command").Eval(context)
    tau_ff = system.GetOutputPort("joint_feedforward").Eval(context)
    t = np.linalg.lstsq(-J.T, f, rcond=None)[0]            # any t with W t = f
    plant = CdprPlant(model, time_step=0.0)
    plant_context = plant.CreateDefaultContext()
    plant.set_platform_state(plant_context, pose, twist)
    plant.GetInputPort("motor_torque").FixValue(plant_context, tau_ff + r * t)
    plant.GetInputPort("friction").FixValue(plant_context, np.zeros(16))
    return plant.platform_acceleration(plant_context)


@pytest.mark.parametrize("kind", KINDS)
def test_feedforward_torque_is_the_plants_inverse_dynamics(kind, model, rng):
    assert np.all(model.motor_inertia == 0.03)
    for pose, twist, accel in reference_points(rng):
        exact = commanded_acceleration(model, kind, model.motor_inertia, pose, twist, accel)
        np.testing.assert_allclose(exact, accel, rtol=0, atol=1e-9)
        # the paper's law (I_m neglected) does not give the plant the desired acceleration
        neglected = commanded_acceleration(model, kind, 0.0, pose, twist, accel)
        assert np.linalg.norm(neglected - accel) > 0.1 * np.linalg.norm(accel)


#: A fast lateral move on the rigid plant without friction (peak 4.5 m/s^2, a planned move's):
#: the controllers believe the exact platform and no friction.
FAST_MOVE = """
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 0.2, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 1.0, pose: [0.5, 0.0, 1.1, 0.0, 0.0, 0.0]}
payload: {mass: 0.0}
duration: 1.2
plant: {friction: {viscous: [0.0], dry: [0.0]}}
controllers:
  feedforward: !DualSpaceFeedforwardConfig {nominal: {viscous: [0.0], dry: [0.0], motor_inertia: [%s]}}
"""


def pd_and_inertial_wrenches(model, run):
    """Per logged sample of the move: f_PD = W R^-1 (K_p e_q + K_d e_q_dot) (eq. 12) and
    W R^-1 I_m q_ddot_d, q_ddot_d by central differences of the logged q_dot_d."""
    logs = run.logs
    t, q = logs["q"]
    qdot, q_d, qdot_d = logs["qdot"][1], logs["q_desired"][1], logs["qdot_desired"][1]
    pose = logs["pose"][1]
    qddot_d = np.gradient(qdot_d, t, axis=0)
    r = model.winch_ratios
    pd, inertial = [], []
    for k in np.flatnonzero((t > 0.25) & (t < 0.95)):
        W = -kinematics.cable_geometry(model, pose[k]).jacobian.T
        pd.append(W @ ((30.0 * (q_d[k] - q[k]) + 1.0 * (qdot_d[k] - qdot[k])) / r))
        inertial.append(W @ (model.motor_inertia * qddot_d[k] / r))
    return np.array(pd), np.array(inertial)


def test_the_pd_wrench_drops_by_the_inertial_torque_on_a_fast_move(model):
    runs = {im: simulate(load_scenario(default_scenario_path(), overrides=[FAST_MOVE % im]),
                         controller="feedforward") for im in (0.0, 0.03)}
    # neglected, the PD pays the winches' inertia, f_PD ~ W R^-1 I_m q_ddot_d, and that pushes
    # the tension distribution out of its box in the braking
    assert runs[0.0].metrics["td_failures"] > 0 and runs[0.03].metrics["td_failures"] == 0
    pd_off, inertial = pd_and_inertial_wrenches(model, runs[0.0])
    pd_on, _ = pd_and_inertial_wrenches(model, runs[0.03])
    rms = lambda a: np.sqrt(np.mean(a ** 2))   # noqa: E731
    assert rms(inertial[:, 0]) > 500.0                     # 8 winches of 59 kg, ~m/s^2 along x
    for part in (slice(0, 3), slice(3, 6)):
        assert rms(pd_off[:, part] - inertial[:, part]) < 0.15 * rms(inertial[:, part])
        # fed forward, the PD's wrench drops by it
        assert rms(pd_on[:, part]) < 0.02 * rms(pd_off[:, part])
    assert runs[0.03].metrics["max_pte_mm"] < 0.05 * runs[0.0].metrics["max_pte_mm"]


@pytest.mark.parametrize("kind", ("feedforward", "adaptive"))
def test_compiled_update_equals_the_generic_path_with_the_term(kind, model, rng):
    """The compiled update and the generic one (`CdprController(..., compiled=False)`) add the
    same I_m q_ddot_d, bit for bit, over samples with changing references."""
    fused = controller(kind, model, model.motor_inertia, model.reference_pose)
    generic = CdprController(model, fused.law, gains=PAPER_GAINS, compiled=False)
    assert fused.compiled and not generic.compiled
    pose, twist, accel = next(reference_points(rng))
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, pose))
    inputs = dict(motor_angles=q, motor_speeds=rng.normal(size=8), pose_desired=pose, twist_desired=twist,
                  accel_desired=accel, q_desired=q + 0.01 * rng.normal(size=8), qdot_desired=rng.normal(size=8))
    contexts = [system.CreateDefaultContext() for system in (fused, generic)]
    for k in range(4):
        inputs["accel_desired"] = inputs["accel_desired"] + rng.normal(size=6)
        inputs["twist_desired"] = inputs["twist_desired"] + 0.1 * rng.normal(size=6)
        outs = []
        for system, context in zip((fused, generic), contexts):
            fix_inputs(system, context, inputs)
            context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
            outs.append(system.GetOutputPort("joint_feedforward").Eval(context).copy())
        np.testing.assert_array_equal(outs[0], outs[1], err_msg=f"update {k + 1}")
    assert np.abs(outs[0]).max() > 1.0      # the term is there: ~I_m x 100 rad/s^2


def test_a_negative_believed_inertia_is_refused_at_load():
    with pytest.raises(ScenarioError, match=r"controllers\.feedforward\.nominal\.motor_inertia = \[-0\.03\].*>= 0"):
        load_scenario(default_scenario_path(), overrides=[
            "controllers: {feedforward: !DualSpaceFeedforwardConfig {nominal: {motor_inertia: [-0.03]}}}"])
