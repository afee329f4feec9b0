"""The block structure of CdprPlant and CdprController: one leaf with ONE discrete state group,
split into the exported ports by a C++ Demultiplexer.

Plant: every exported output equals, after `set_platform_state`, an independent computation
(`plant.initial_state`, `kinematics.cable_lengths` -> `kinematics.motor_angles`, J twist), and,
after discrete steps, the rows of the state group (`layouts.plant_layout`) and the kinematics of the
``state`` rows; the continuous plant's ``state`` port equals its continuous state.
Controller: `state_rows` tiles `state_vector` exactly; `set_pose_estimate` writes the
pose_estimate / pose_before rows; a user law's `initial_state` becomes a port updated by its
`feedforward`, and its wrench is the JointPD's plus its f_ff; a name clash raises.
"""

import numpy as np
import pytest

from cdpr_drake import kinematics
from cdpr_drake.systems import plant as plant_module
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.controller import CdprController, ControlLaw, JointPD
from cdpr_drake.systems.feedforward import DualSpaceFeedforward, NominalDynamics
from cdpr_drake.layouts import plant_layout
from cdpr_drake.systems.plant import CdprPlant
from controller_inputs import PAPER_GAINS, adaptation, fix_inputs

M = 8
POSE = np.array([0.5, -0.3, 1.5, 0.05, -0.02, 0.1])
TWIST = np.array([0.1, -0.2, 0.05, 0.02, -0.03, 0.04])
BASE_ROWS = ["wrench_command", "joint_feedforward", "pose_estimate", "fk_failures", "pose_before"]


def rows_of(layout):
    stops = np.cumsum([size for _, size in layout])
    return {name: slice(stop - size, stop) for (name, size), stop in zip(layout, stops)}


def port(system, name, context):
    return np.array(system.GetOutputPort(name).Eval(context))


def expected_encoders(model, pose, twist):
    """(motor_angles, motor_speeds): q = (l0 - l(pose)) / r, q_dot = -J twist / r."""
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, pose))
    return q, -kinematics.jacobian(model, pose) @ twist / model.winch_ratios


def step(system, context):
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def pose_of_state(x):
    return np.r_[x[0:3], kinematics.euler_from_rotation(kinematics.quaternion_to_rotation(x[3:7]))]


# --- plant -----------------------------------------------------------------------------------

@pytest.mark.parametrize("pose, twist", [(POSE, TWIST), (POSE + [-1.0, 0.5, 0.8, -0.1, 0.1, 0.0], -TWIST)])
def test_discrete_plant_outputs_after_set_platform_state(model, pose, twist):
    plant = CdprPlant(model)
    context = plant.CreateDefaultContext()
    plant.set_platform_state(context, pose, twist)
    q, qdot = expected_encoders(model, pose, twist)
    x = plant_module.initial_state(pose, twist)
    np.testing.assert_allclose(port(plant, "motor_angles", context), q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(port(plant, "motor_speeds", context), qdot, rtol=0, atol=1e-9)
    np.testing.assert_allclose(port(plant, "pose", context), pose, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(port(plant, "twist", context), twist)
    np.testing.assert_array_equal(port(plant, "state", context), x)
    platform = plant.platform_state(context)
    np.testing.assert_array_equal(platform, x)
    platform[:] = 0.0  # a copy: the context is untouched
    np.testing.assert_array_equal(plant.platform_state(context), x)
    group = context.get_discrete_state(0).get_value()
    assert context.num_discrete_state_groups() == 1
    assert group.size == sum(size for _, size in plant_layout(M).parts) == 13 + 5 * M + 13
    np.testing.assert_array_equal(group[rows_of(plant_layout(M).parts)["state"]], x)


def test_discrete_plant_ports_are_the_rows_of_its_one_state_group(model):
    plant = CdprPlant(model, initial_pose=POSE)
    context = plant.CreateDefaultContext()
    plant.set_platform_state(context, POSE, TWIST)
    torque = 1500.0 * model.winch_ratios * (1.0 + 0.05 * np.arange(M))
    plant.GetInputPort("motor_torque").FixValue(context, torque)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M))
    rows = rows_of(plant_layout(M).parts)
    x0 = plant.platform_state(context)
    for k in range(4):
        step(plant, context)
        group = context.get_discrete_state(0).get_value().copy()
        for name, size in plant_layout(M).parts:
            assert plant.GetOutputPort(name).size() == size
            np.testing.assert_array_equal(port(plant, name, context), group[rows[name]],
                                          err_msg=f"{name} after step {k + 1}")
        x = group[rows["state"]]
        np.testing.assert_array_equal(plant.platform_state(context), x)
        pose = pose_of_state(x)
        q, qdot = expected_encoders(model, pose, x[7:13])
        np.testing.assert_allclose(group[rows["pose"]], pose, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(group[rows["twist"]], x[7:13])
        np.testing.assert_allclose(group[rows["motor_angles"]], q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(group[rows["motor_speeds"]], qdot, rtol=0, atol=1e-9)
        tensions = group[rows["tensions"]]
        assert group[rows["slack_cables"]][0] == np.count_nonzero(tensions < 0)
    assert np.linalg.norm(x - x0) > 1e-6  # the state did move: the comparisons were not trivial


def test_continuous_plant_state_port_is_its_continuous_state(model):
    plant = CdprPlant(model, time_step=0.0)
    context = plant.CreateDefaultContext()
    np.testing.assert_array_equal(port(plant, "state", context),
                                  plant_module.initial_state(model.reference_pose))
    plant.set_platform_state(context, POSE, TWIST)
    x = plant_module.initial_state(POSE, TWIST)
    np.testing.assert_array_equal(context.get_continuous_state_vector().CopyToVector(), x)
    np.testing.assert_array_equal(port(plant, "state", context), x)
    np.testing.assert_array_equal(plant.platform_state(context), x)
    quat = np.array([0.9, 0.1, -0.2, 0.3])
    other = np.r_[0.2, 0.1, 2.0, quat / np.linalg.norm(quat), 0.1 * np.arange(6.0)]
    context.SetContinuousState(other)
    np.testing.assert_array_equal(port(plant, "state", context), other)
    np.testing.assert_array_equal(plant.platform_state(context), other)
    np.testing.assert_allclose(port(plant, "pose", context), pose_of_state(other), rtol=0, atol=1e-12)


# --- controller ------------------------------------------------------------------------------

def make(kind, model):
    nominal = NominalDynamics.of(model, viscous=0.02, dry=1.5, mass=85.0)
    return {"pd": lambda: JointPD(model, gains=PAPER_GAINS), "feedforward": lambda: DualSpaceFeedforward(model, nominal, gains=PAPER_GAINS),
            "adaptive": lambda: DualSpaceAdaptive(model, nominal, adaptation=adaptation(), gains=PAPER_GAINS)}[kind]()


def inputs(model, k=0):
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, POSE))
    shift = 0.01 * (k + 1) * np.sin(np.arange(M) + k)
    return dict(motor_angles=q, motor_speeds=0.1 * np.cos(np.arange(M) + k), pose_desired=POSE,
                q_desired=q + shift, qdot_desired=0.5 * shift)


@pytest.mark.parametrize("kind", ["pd", "feedforward", "adaptive"])
def test_state_rows_tile_the_state_vector_and_are_the_ports(kind, model):
    system = make(kind, model)
    extra = ["parameter_estimates"] if kind == "adaptive" else []
    assert list(system.state_rows) == BASE_ROWS + extra
    context = system.CreateDefaultContext()
    fix_inputs(system, context, inputs(model))
    slices = list(system.state_rows.values())
    assert [s.start for s in slices] == [0] + [s.stop for s in slices[:-1]]
    assert all(s.step is None and s.stop > s.start for s in slices)
    assert slices[-1].stop == system.state_vector(context).size
    names = [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    assert names == [n for n in system.state_rows if n != "pose_before"]
    for _ in range(2):
        step(system, context)
        state = system.state_vector(context).copy()
        for name in names:
            np.testing.assert_array_equal(port(system, name, context), state[system.state_rows[name]])


def test_set_pose_estimate_writes_the_estimate_and_the_sample_before(model):
    system = JointPD(model, gains=PAPER_GAINS)
    context = system.CreateDefaultContext()
    rows = system.state_rows
    initial = system.state_vector(context).copy()
    system.set_pose_estimate(context, POSE)
    state = system.state_vector(context)
    np.testing.assert_array_equal(port(system, "pose_estimate", context), POSE)
    np.testing.assert_array_equal(state[rows["pose_before"]], POSE)
    before = POSE + [0.01, 0.0, -0.02, 0.0, 0.001, 0.0]
    system.set_pose_estimate(context, POSE + 0.1, before=before)
    state = system.state_vector(context)
    np.testing.assert_array_equal(port(system, "pose_estimate", context), POSE + 0.1)
    np.testing.assert_array_equal(state[rows["pose_before"]], before)
    for name in ("wrench_command", "joint_feedforward", "fk_failures"):
        np.testing.assert_array_equal(state[rows[name]], initial[rows[name]])


F_FF = np.array([1.0, -2.0, 3.0, 0.1, -0.2, 0.3])
TAU_FF = 0.5 + np.arange(M)


class Counting(ControlLaw):
    """A user's law: a constant feedforward and a sample counter of its own."""

    def initial_state(self):
        return {"counter": [0.0]}

    def feedforward(self, sample, state):
        state["counter"] += 1.0
        return F_FF, TAU_FF


def test_user_law_state_is_a_port_updated_by_its_feedforward(model):
    user, pd = CdprController(model, Counting(), gains=PAPER_GAINS, name="counting"), JointPD(model, gains=PAPER_GAINS)
    assert not user.compiled and pd.compiled
    assert list(user.state_rows) == BASE_ROWS + ["counter"]
    assert user.GetOutputPort("counter").size() == 1
    cu, cp = user.CreateDefaultContext(), pd.CreateDefaultContext()
    np.testing.assert_array_equal(port(user, "counter", cu), [0.0])
    for k in range(1, 4):
        for system, context in ((user, cu), (pd, cp)):
            fix_inputs(system, context, inputs(model, k))
            step(system, context)
        np.testing.assert_array_equal(port(user, "counter", cu), [float(k)])
        np.testing.assert_array_equal(user.state_vector(cu)[user.state_rows["counter"]], [float(k)])
        f_pd = port(pd, "wrench_command", cp)
        assert np.linalg.norm(f_pd) > 1.0
        np.testing.assert_allclose(port(user, "wrench_command", cu), f_pd + F_FF, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(port(user, "joint_feedforward", cu), TAU_FF)
        np.testing.assert_array_equal(port(user, "pose_estimate", cu), port(pd, "pose_estimate", cp))


@pytest.mark.parametrize("name", ["pose_estimate", "pose_before"])
def test_law_state_name_clash_raises(model, name):
    class Clash(Counting):
        def initial_state(self):
            return {name: np.zeros(6)}

    with pytest.raises(ValueError, match="initial_state"):
        CdprController(model, Clash(), gains=PAPER_GAINS)
