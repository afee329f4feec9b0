"""The layouts of the stacked vectors (`cdpr_drake.layouts`) and the kernels reading them.

The compiled kernels take the rows of every part as data (`Layout.offsets`): with the parts of
the plant's state group, of a controller's state group, of its stacked input and of the
``desired`` vector stored in another order, every kernel must write exactly the same values
into the same named parts (bitwise), so no kernel depends on where a part is stored.
"""

import numpy as np
import pytest

from cdpr_drake import _kernels, dynamics, kinematics, layouts, stretch
from cdpr_drake.layouts import Layout
from cdpr_drake.model import cogiro
from cdpr_drake.systems.plant import initial_state

POSE = np.array([0.3, -0.2, 2.1, 0.02, -0.03, 0.05])


@pytest.fixture(scope="module")
def model():
    return cogiro()


def reversed_layout(layout: Layout) -> Layout:
    return layout.reordered(layout.names[::-1])


def parts(layout: Layout, vector) -> dict:
    return {name: np.array(value) for name, value in layout.split(vector).items()}


def assert_same_parts(first: Layout, a, second: Layout, b):
    pa, pb = parts(first, a), parts(second, b)
    assert pa.keys() == pb.keys()
    for name in pa:
        np.testing.assert_array_equal(pa[name], pb[name], err_msg=name)


def test_layout_rows_offsets_and_errors():
    layout = Layout((("a", 2), ("b", 3), ("c", 1)))
    assert layout.size == 6 and layout.sizes == [2, 3, 1]
    assert layout.rows == {"a": slice(0, 2), "b": slice(2, 5), "c": slice(5, 6)}
    np.testing.assert_array_equal(layout.offsets(("c", "a")), [5, 0])
    assert layout.offsets(("b",)).dtype == np.int64
    moved = layout.reordered(("c", "a", "b"))
    assert moved.rows == {"c": slice(0, 1), "a": slice(1, 3), "b": slice(3, 6)}
    assert layout.extended(("d", 4)).rows["d"] == slice(6, 10)
    stacked = layout.stack(b=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(stacked, [0, 0, 1, 2, 3, 0])
    with pytest.raises(ValueError, match=r"\['a'\] given twice"):
        Layout((("a", 1), ("a", 2)))
    with pytest.raises(ValueError, match="a permutation of"):
        layout.reordered(("a", "b"))
    with pytest.raises(ValueError, match=r"no part \['z'\]"):
        layout.offsets(("z",))
    with pytest.raises(ValueError, match="z: not a part of this layout"):
        layout.stack(z=1.0)


def test_shipped_layouts_have_the_fields_their_kernels_read():
    m = 8
    assert set(layouts.PLANT_FIELDS) <= set(layouts.plant_layout(m).names)
    assert set(layouts.DESIRED_FIELDS) == set(layouts.desired_layout(m).names)
    assert set(layouts.MEASURED_FIELDS) == set(layouts.measured_layout(m).names)
    assert layouts.controller_layout(m).names == layouts.CONTROLLER_FIELDS
    assert layouts.plant_layout(m).size == 13 + 5 * m + 13
    assert layouts.desired_layout(m).size == 18 + 2 * m
    # an elastic plant adds its own parts after the rigid ones: the rigid rows do not move
    elastic = layouts.elastic_plant_layout(m)
    assert set(layouts.ELASTIC_FIELDS) <= set(elastic.names)
    np.testing.assert_array_equal(elastic.offsets(layouts.PLANT_FIELDS),
                                  layouts.plant_layout(m).offsets(layouts.PLANT_FIELDS))


def test_plant_step_reads_and_writes_the_named_parts_in_any_order(model):
    m = model.num_cables
    rng = np.random.default_rng(3)
    cables = np.ascontiguousarray(np.column_stack((
        model.attachment_points, model.exit_points, model.reference_lengths, model.winch_ratios,
        1.0 / model.winch_ratios, model.motor_inertia, np.tile([0.0, 0.0, -1.0], (m, 1)),
        np.full(m, 0.2))), dtype=np.float64)
    theta = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    settings = layouts.PLANT_SETTINGS.stack(gravity=model.gravity, time_step=5e-4, sliding_speed=1e-3,
                                            theta_platform=theta)
    sensor = np.r_[1.0, 2.0, 0.5, 7.0, np.arange(m)]    # at the drum, noise, quantum, seed, bias
    x = initial_state(POSE, rng.normal(scale=0.05, size=6))
    tau = 40.0 + rng.normal(size=m)
    friction = np.r_[rng.normal(size=m), np.abs(rng.normal(size=m))]
    payload, external = np.zeros(10), rng.normal(size=6)
    results = []
    for layout in (layouts.plant_layout(m), reversed_layout(layouts.plant_layout(m))):
        s = layout.stack(state=x)
        assert _kernels.plant_step_into(cables, settings, sensor, 11, layout.offsets(layouts.PLANT_FIELDS), payload,
                                        tau, friction, external, s)
        results.append((layout, s))
    (first, a), (second, b) = results
    assert first.rows["state"] != second.rows["state"]
    assert_same_parts(first, a, second, b)
    written = parts(first, a)
    assert not np.array_equal(written["state"], x)                  # the step moved the platform
    np.testing.assert_array_equal(written["twist"], written["state"][layouts.PLATFORM_TWIST])
    q_expected = kinematics.motor_angles(model, kinematics.cable_lengths(model, written["pose"]))
    np.testing.assert_allclose(written["motor_angles"], q_expected, rtol=0, atol=1e-9)


def test_desired_vector_parts_in_any_order(model):
    m = model.num_cables
    b, a = model.attachment_points.copy(), model.exit_points.copy()
    times = np.array([0.0, 2.0])
    starts = np.array([POSE, POSE + [0.2, 0.1, -0.1, 0.01, 0.02, 0.0]])
    deltas = starts[1:] - starts[:1]
    outputs = []
    for layout in (layouts.desired_layout(m), reversed_layout(layouts.desired_layout(m))):
        out = np.full(layout.size, np.nan)
        _kernels.desired_into(times, starts, deltas, np.array([True]), 0.7, b, a,
                              model.reference_lengths.copy(), model.winch_ratios.copy(),
                              layout.offsets(layouts.DESIRED_FIELDS), out)
        outputs.append((layout, out))
    (first, x), (second, y) = outputs
    assert_same_parts(first, x, second, y)
    desired = parts(first, x)
    q_d = kinematics.motor_angles(model, kinematics.cable_lengths(model, desired["pose_desired"]))
    np.testing.assert_allclose(desired["q_desired"], q_d, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["joint_pd", "feedforward", "adaptive", "stretch"])
def test_controller_updates_read_the_named_parts_in_any_order(model, kind):
    m = model.num_cables
    rng = np.random.default_rng(7)
    kp, kd = np.full(m, 30.0), np.full(m, 1.0)
    cables = np.ascontiguousarray(np.column_stack((
        model.attachment_points, model.exit_points, model.reference_lengths, model.winch_ratios,
        1.0 / model.winch_ratios, kp, kd)), dtype=np.float64)
    fk = np.array([1e-12, 1e-10, 30.0])
    true_pose = POSE + rng.normal(scale=1e-3, size=6)
    q = kinematics.motor_angles(model, kinematics.cable_lengths(model, true_pose))
    values = dict(motor_angles=q, motor_speeds=rng.normal(scale=0.1, size=m), pose_desired=POSE,
                  twist_desired=rng.normal(scale=0.1, size=6), accel_desired=rng.normal(scale=0.1, size=6),
                  q_desired=q + rng.normal(scale=1e-2, size=m), qdot_desired=rng.normal(scale=0.1, size=m))
    stretching = kind == "stretch"
    if stretching:   # tensions that a rope of EA = 1e30 N does not stretch: the FK is still of q
        values.update(measured_tensions=rng.uniform(200.0, 400.0, m), distributed_tensions=rng.uniform(200.0, 400.0, m))
    nt = layouts.theta_layout(m).size
    theta = np.r_[np.full(m, 1.2), np.full(m, 0.03), dynamics.to_base_frame(
        dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia),
        kinematics.rotation(POSE[3:6]))]
    adaptive = kind in ("adaptive", "stretch")
    extra = (("parameter_estimates", nt),) if adaptive else ()
    extra += layouts.stretch_parts(m) if stretching else ()
    state_values = dict(pose_estimate=POSE, pose_before=POSE, fk_failures=2.0,
                        **({"parameter_estimates": theta} if adaptive else {}))
    fields = layouts.ADAPTIVE_FIELDS if adaptive else layouts.CONTROLLER_FIELDS
    believed = np.column_stack((np.full(m, 1e30), np.full(m, 5.0)))
    stretch_settings = stretch.CableStretchBelief(axial_stiffness=[1e30]).settings(5e-4) if stretching \
        else stretch.STRETCH_OFF
    bounds = np.vstack((np.ones(nt), theta - 10.0, theta + 10.0, np.full(nt, 0.01)))
    settings = layouts.ADAPTIVE_SETTINGS.stack(lambda0=10.0, friction_mu=1000.0, gravity=model.gravity,
                                               unit_consistent=1.0, period=5e-4)
    theta_body = dynamics.body_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    motor_inertia = np.full(m, 0.03)   # the winch-inertia term reads x_d, x_dot_d, x_ddot_d too
    results = []
    desired = layouts.desired_layout(m)
    for order in (1, -1):
        inputs = layouts.measured_layout(m, desired.reordered(desired.names[::order]))
        if stretching:
            inputs = inputs.extended(("measured_tensions", m), ("distributed_tensions", m))
        inputs = inputs.reordered(inputs.names[::order])
        state = layouts.controller_layout(m, extra)
        state = state.reordered(state.names[::order])
        measured, s = inputs.stack(**values), state.stack(**state_values)
        args = (cables, fk, inputs.offsets(layouts.STRETCH_INPUT_FIELDS if stretching else layouts.MEASURED_FIELDS),
                state.offsets(fields))
        srows = layouts.stretch_offsets(state)
        if kind == "joint_pd":
            _kernels.joint_pd_update_into(*args, measured, s)
        elif kind == "feedforward":
            assert _kernels.feedforward_update_into(*args, theta_body, np.full(m, 0.03), np.full(m, 1.2),
                                                    1000.0, model.gravity, motor_inertia, measured, s)
        else:
            belief = (believed, stretch_settings, srows, np.ascontiguousarray(theta[2 * m:]), motor_inertia)
            assert _kernels.adaptive_update_into(*args, bounds, settings, belief, measured, s) == 0
        results.append((state, s))
    (first, a), (second, b) = results
    assert first.rows["wrench_command"] != second.rows["wrench_command"]
    assert_same_parts(first, a, second, b)
    written = parts(first, a)
    np.testing.assert_allclose(written["pose_estimate"], true_pose, rtol=0, atol=1e-8)  # FK of q
    np.testing.assert_array_equal(written["pose_before"], POSE)
    assert written["fk_failures"][0] == 2.0
    if adaptive:
        assert not np.array_equal(written["parameter_estimates"], theta)   # the estimates moved
    if stretching:   # homed at this sample; the model tensions' filter started at them
        assert written["stretch_started"][0] == 1.0
        np.testing.assert_array_equal(written["filtered_tensions"], values["measured_tensions"])


def test_columns_pack_each_named_part_and_refuse_a_wrong_one():
    layout = Layout((("b", 3), ("r", 1)))
    packed = layout.columns(2, b=[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], r=[7.0, 8.0])
    np.testing.assert_array_equal(packed, [[1, 2, 3, 7], [4, 5, 6, 8]])
    assert packed.flags.c_contiguous and packed.dtype == np.float64
    with pytest.raises(ValueError, match=r"exactly the parts \['b', 'r'\]"):
        layout.columns(2, b=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="r has shape"):
        layout.columns(2, b=np.zeros((2, 3)), r=np.zeros(3))


def test_cable_columns_share_their_head_and_the_kernels_constants_name_them():
    head = [name for name, _ in layouts.CABLE_HEAD]
    for layout in (layouts.CONTROLLER_CABLES, layouts.RIGID_CABLES, layouts.ELASTIC_CABLES):
        assert layout.names[:len(head)] == tuple(head)
        assert [layout.rows[name].start for name in head] == [
            layouts.COL_B, layouts.COL_A, layouts.COL_L0, layouts.COL_R, layouts.COL_INV_R]
    assert layouts.RIGID_CABLES.rows["motor_inertia"] == layouts.ELASTIC_CABLES.rows["motor_inertia"]
    assert layouts.ELASTIC_CABLES.size == 17 and layouts.RIGID_CABLES.size == 14


def test_the_blocks_pack_the_model_into_the_named_columns(model):
    from cdpr_drake.truth.cables import DrawingPointFriction, ElasticCables, cable_constants
    from cdpr_drake.systems.controller import JointPD, PdGains
    from cdpr_drake.systems.plant import CdprPlant
    controller = JointPD(model, gains=PdGains(kp=3.0, kd=0.5))
    packed = controller._cables
    np.testing.assert_array_equal(packed[:, layouts.COL_A:layouts.COL_A + 3], model.exit_points)
    np.testing.assert_array_equal(packed[:, layouts.COL_L0], model.reference_lengths)
    np.testing.assert_array_equal(packed[:, layouts.COL_KD], 0.5)
    rigid_leaf = CdprPlant(model, drawing_point_friction=DrawingPointFriction(coefficient=0.1, sliding_speed=2e-3))._leaf
    rigid = rigid_leaf._cables
    settings = rigid_leaf._settings
    assert settings.size == layouts.PLANT_SETTINGS.size
    assert (settings[layouts.PS_GRAVITY], settings[layouts.PS_TIME_STEP], settings[layouts.PS_SLIDING_SPEED]) == (
        model.gravity, 5e-4, 2e-3)
    np.testing.assert_array_equal(settings[layouts.PS_THETA:layouts.PS_THETA + 10], dynamics.body_parameters(
        model.platform_mass, model.platform_com, model.platform_inertia))
    np.testing.assert_array_equal(rigid[:, layouts.COL_B:layouts.COL_B + 3], model.attachment_points)
    np.testing.assert_array_equal(rigid[:, layouts.COL_MOTOR_INERTIA], model.motor_inertia)
    np.testing.assert_array_equal(rigid[:, layouts.COL_RIGID_CAPSTAN + 3], 0.1)
    elastic = cable_constants(model, ElasticCables([4e5], [0.01], [2.0]))
    np.testing.assert_array_equal(elastic[:, layouts.COL_L0], model.reference_lengths + 2.0)
    np.testing.assert_array_equal(elastic[:, layouts.COL_EA], 4e5)
    np.testing.assert_array_equal(elastic[:, layouts.COL_DAMPING], 0.01)
    np.testing.assert_array_equal(elastic[:, layouts.COL_DRUM_SIDE], 2.0)
    np.testing.assert_array_equal(elastic[:, layouts.COL_R], model.winch_ratios)


@pytest.mark.parametrize("m", [1, 3, 4, 8, 12])
@pytest.mark.parametrize("capstan", [False, True])
def test_the_kernels_theta_rows_are_the_theta_layouts(m, capstan):
    theta = layouts.theta_layout(m, capstan=capstan)
    assert theta.size == 2 * m + 10 + capstan
    for part, name in ((layouts.TH_DRY, "dry_friction"), (layouts.TH_VISCOUS, "viscous_friction"),
                       (layouts.TH_BODY, "mass")):
        assert _kernels.theta_row(part, m) == theta.rows[name].start
    assert layouts.body_rows(theta) == slice(_kernels.theta_row(layouts.TH_BODY, m),
                                             _kernels.theta_row(layouts.TH_BODY, m) + 10)
    rows = [_kernels.friction_row(j, m) for j in range(2 * m)]   # Y_q's columns: dry, then viscous
    assert rows == list(range(*theta.rows["dry_friction"].indices(theta.size))) + list(
        range(*theta.rows["viscous_friction"].indices(theta.size)))
    if capstan:
        assert _kernels.theta_row(layouts.TH_CAPSTAN, m) == theta.rows["capstan_friction"].start == theta.size - 1
    else:   # the optional estimate is last: without it the other parts keep their rows
        assert _kernels.theta_row(layouts.TH_CAPSTAN, m) == theta.size


def test_short_runs_give_the_same_logs_with_the_kernels_layouts_in_another_order(tmp_path):
    """The kernels read the settings layouts and theta through index constants frozen at their
    compile time: `permuted_layouts` runs the rigid and the elastic plant with the adaptive and
    composite laws (the capstan estimate, active damping, stretch-aware) twice as Python, once
    with every such layout stored in another order; each log must be the same."""
    import os
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(root))
    runs = {order: subprocess.Popen([sys.executable, str(root / "tests" / "permuted_layouts.py"), order,
                                     str(tmp_path / f"{order}.npz")], cwd=root, env=env, stderr=subprocess.PIPE)
            for order in ("named", "permuted")}
    for order, process in runs.items():
        _, err = process.communicate(timeout=600)
        assert process.returncode == 0, f"{order}: {err.decode()[-3000:]}"
    named, permuted = (np.load(tmp_path / f"{order}.npz") for order in ("named", "permuted"))
    assert sorted(named.files) == sorted(permuted.files)
    orders = [name for name in named.files if name.startswith("order:")]
    assert len(orders) == 8
    for name in orders:   # every layout was stored in another order, with the same parts
        assert list(named[name]) != list(permuted[name]) and sorted(named[name]) == sorted(permuted[name]), name
    logs = [name for name in named.files if not name.startswith("order:")]
    assert {name.split(":")[1] for name in logs} == {"adaptive", "composite", "composite+damping",
                                                      "composite+elastic"}
    for name in logs:
        np.testing.assert_allclose(permuted[name], named[name], rtol=1e-12, atol=1e-12, err_msg=name)
    estimates = named["scenarios/cogiro_realistic.yaml:composite+damping:parameter_estimates"]
    assert estimates.shape[1] == 27 and not np.array_equal(estimates[0], estimates[-1])   # mu, and they moved
