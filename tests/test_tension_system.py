"""Tests of the TensionDistribution block: ports, caching, failure count in the Context."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from cdpr_drake import tension
from cdpr_drake.dynamics import gravity_wrench, platform_parameters
from cdpr_drake.kinematics import rotation, wrench_matrix
from cdpr_drake.systems.tension_distribution import TensionDistribution

POSE = np.array([0.5, -0.3, 1.8, 0.05, -0.02, 0.1])
PUSH = np.array([0.0, 0.0, -5000.0, 0.0, 0.0, 0.0])     # cables would have to push: infeasible


def hold_wrench(model, pose, payload=0.0):
    theta = platform_parameters(model.platform_mass, model.platform_com, model.platform_inertia,
                                rotation(pose[3:6]))
    f_g = gravity_wrench(theta, model.gravity)
    f_g[2] -= payload * model.gravity
    return -f_g


def fixed_context(system, wrench, pose):
    context = system.CreateDefaultContext()
    system.GetInputPort("wrench").FixValue(context, wrench)
    system.GetInputPort("pose").FixValue(context, pose)
    return context


def test_ports_and_name(model):
    system = TensionDistribution(model)
    assert system.get_name() == "tension_distribution"
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == \
        ["wrench", "pose"]
    assert [system.get_output_port(i).get_name() for i in range(system.num_output_ports())] == \
        ["tensions", "feasible", "failures"]
    assert system.GetOutputPort("tensions").size() == 8
    # tensions/feasible follow the inputs; the failure count is state: no feedthrough
    failures = system.GetOutputPort("failures").get_index()
    for i in range(2):
        assert system.HasDirectFeedthrough(i, 0)
        assert not system.HasDirectFeedthrough(i, failures)
    assert TensionDistribution(model, name="td2").get_name() == "td2"


@pytest.mark.parametrize("method", tension.METHODS)
def test_outputs_match_distribute(model, method):
    system = TensionDistribution(model, method)
    f = hold_wrench(model, POSE, 120.0)
    context = fixed_context(system, f, POSE)
    expected = tension.distribute(wrench_matrix(model, POSE), f, model.tension_min,
                                  model.tension_max, method)
    np.testing.assert_allclose(system.GetOutputPort("tensions").Eval(context), expected.tensions,
                               atol=1e-9)
    assert system.GetOutputPort("feasible").Eval(context)[0] == 1.0
    assert system.GetOutputPort("failures").Eval(context)[0] == 0.0
    assert system.result(context).method == method
    system.GetInputPort("wrench").FixValue(context, PUSH)
    assert system.GetOutputPort("feasible").Eval(context)[0] == 0.0
    assert np.all(np.isfinite(system.GetOutputPort("tensions").Eval(context)))


def test_computed_once_per_input_change(model, monkeypatch):
    system = TensionDistribution(model)
    calls = []
    inner = tension.PolygonDistribution.into

    def counting(self, W, wrench, out):
        calls.append(1)
        return inner(self, W, wrench, out)

    monkeypatch.setattr(tension.PolygonDistribution, "into", counting)   # the block's solver
    context = fixed_context(system, hold_wrench(model, POSE), POSE)
    tensions = system.GetOutputPort("tensions")
    feasible = system.GetOutputPort("feasible")
    first = tensions.Eval(context).copy()
    for _ in range(5):
        tensions.Eval(context)
        feasible.Eval(context)
    assert len(calls) == 1
    context.SetTime(0.37)                            # time is no prerequisite
    context.get_mutable_discrete_state_vector().SetAtIndex(0, 41.0)   # nor the count (state)
    tensions.Eval(context)
    assert system.GetOutputPort("failures").Eval(context)[0] == 41.0
    assert len(calls) == 1
    system.GetInputPort("wrench").FixValue(context, hold_wrench(model, POSE, 50.0))
    second = tensions.Eval(context)
    feasible.Eval(context)
    assert len(calls) == 2 and not np.allclose(first, second)
    system.GetInputPort("pose").FixValue(context, POSE + 0.01)
    tensions.Eval(context)
    assert len(calls) == 3


def test_failure_counter_counts_infeasible_periods(model):
    system = TensionDistribution(model, period=5e-4)
    context = fixed_context(system, PUSH, POSE)
    simulator = Simulator(system, context)
    simulator.AdvanceTo(3.5 * 5e-4)                  # updates at 0, 0.5, 1.0, 1.5 ms
    assert system.GetOutputPort("failures").Eval(context)[0] == 4.0
    system.GetInputPort("wrench").FixValue(context, hold_wrench(model, POSE))
    simulator.AdvanceTo(7.5 * 5e-4)                  # 4 feasible periods: no increment
    assert system.GetOutputPort("failures").Eval(context)[0] == 4.0
    # the count lives in the Context: a fresh context starts from zero
    assert system.GetOutputPort("failures").Eval(system.CreateDefaultContext())[0] == 0.0


def test_in_a_diagram_with_a_discrete_source(model):
    builder = DiagramBuilder()
    td = builder.AddNamedSystem("tension_distribution", TensionDistribution(model, period=1e-3))
    wrench = builder.AddNamedSystem("wrench", ConstantVectorSource(hold_wrench(model, POSE, 300.0)))
    pose = builder.AddNamedSystem("pose", ConstantVectorSource(POSE))
    builder.Connect(wrench.get_output_port(), td.GetInputPort("wrench"))
    builder.Connect(pose.get_output_port(), td.GetInputPort("pose"))
    builder.ExportOutput(td.GetOutputPort("tensions"), "tensions")
    builder.ExportOutput(td.GetOutputPort("failures"), "failures")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.01)
    context = simulator.get_context()
    t = diagram.GetOutputPort("tensions").Eval(context)
    np.testing.assert_allclose(wrench_matrix(model, POSE) @ t, hold_wrench(model, POSE, 300.0),
                               atol=1e-6)
    assert diagram.GetOutputPort("failures").Eval(context)[0] == 0.0


def test_bad_arguments(model):
    with pytest.raises(ValueError, match="method"):
        TensionDistribution(model, "simplex")
    with pytest.raises(ValueError, match="period"):
        TensionDistribution(model, period=0.0)
