"""Closed-loop runs of the whole diagram (experiment.diagram.make_diagram, experiment.simulation.simulate).

- Swapping controllers: the same scenario builds with ``controller="pd" | "feedforward" |
  "adaptive"`` and with a user's own System that has the controller ports (a CdprController
  with a user's ControlLaw, and a plain LeafSystem written from the port contract alone).
- A short run with motion (a few waypoints within 2.5 s) and a payload picked at 0.5 s and
  dropped at 2.0 s (0.5 s transitions), per controller: status complete, finite logs, max PTE
  < 50 mm, tensions in [0, 5000] N, no TD failure, no slack cable, no FK failure; and RMS PTE
  of the joint PD worse than the dual-space feedforward's.
- Reproducibility: two runs of one scenario give bitwise-equal metrics and logs.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

from cdpr_drake import dynamics
from cdpr_drake.experiment.diagram import make_diagram
from cdpr_drake.config import ScenarioError, default_scenario_path, load_scenario, validate_scenario
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.controller import CdprController, ControlLaw, JointPD
from cdpr_drake.systems.feedforward import DualSpaceFeedforward
from controller_inputs import PAPER_GAINS, contract_inputs

#: The paper's scenario, cut to 2.5 s: rest, a move up and sideways with a yaw, a move back,
#: the 110 kg pallet picked at 0.5 s and dropped at 2.0 s.
SHORT_MOTION = """
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 0.25, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 1.5, pose: [0.3, -0.2, 1.2, 0.0, 0.0, 0.03]}
  - {time: 2.5, pose: [0.1, 0.1, 1.1, 0.0, 0.0, 0.0]}
payload: {mass: 110.0, pick_time: 0.5, drop_time: 2.0, transition: 0.5}
duration: 2.5
controllers: {adaptive: !DualSpaceAdaptiveConfig {s_x_form: as_printed}}
"""
CONTROLLERS = ("pd", "feedforward", "adaptive")
#: Metrics that measure the machine, not the run.
TIMING_KEYS = ("wall_time_s", "real_time_factor")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(default_scenario_path(), overrides=[SHORT_MOTION])


def scenario_model(scenario):
    """The robot of a scenario (`config.validate_scenario` builds and checks it)."""
    return validate_scenario(scenario)


@pytest.fixture(scope="module")
def runs(scenario):
    """One short run per shipped controller (shared by the tests below)."""
    return {name: simulate(scenario, controller=name) for name in CONTROLLERS}


class GravityCompensation(ControlLaw):
    """A user's law: the nominal weight, f_ff = -f_g(x), tau_ff = 0 (with the joint PD)."""

    def __init__(self, model, *, mass):
        self.model = model
        self._theta_body = dynamics.body_parameters(mass, model.platform_com, model.platform_inertia)

    def feedforward(self, sample, state):
        theta = dynamics.to_base_frame(self._theta_body, sample.geometry.Q)
        return -dynamics.gravity_wrench(theta, self.model.gravity), np.zeros(self.model.num_cables)


def GravityCompensatedPD(model, *, mass, name="gravity_pd"):  # noqa: N802 (a controller's name)
    return CdprController(model, GravityCompensation(model, mass=mass), gains=PAPER_GAINS, name=name)


class ConstantHold(LeafSystem):
    """A controller written from the port contract alone (no CdprController): it ignores its
    inputs and holds the wrench that carries the platform's weight at the home pose."""

    def __init__(self, model, wrench):
        super().__init__()
        m = model.num_cables
        for name, size in contract_inputs(m):
            self.DeclareVectorInputPort(name, size)
        nothing = {self.nothing_ticket()}
        for name, value in (("wrench_command", np.asarray(wrench, dtype=float)),
                            ("joint_feedforward", np.zeros(m)),
                            ("pose_estimate", np.array(model.reference_pose)),
                            ("fk_failures", np.zeros(1))):
            self.DeclareVectorOutputPort(
                name, value.size, lambda context, output, v=value: output.SetFromVector(v),
                prerequisites_of_calc=nothing)


# --- swapping controllers --------------------------------------------------------------------

@pytest.mark.parametrize("name, system_type", [("pd", JointPD), ("feedforward", DualSpaceFeedforward),
                                               ("adaptive", DualSpaceAdaptive)])
def test_make_diagram_with_each_shipped_controller(name, system_type, scenario):
    handles = make_diagram(scenario, controller=name)
    diagram = handles.diagram
    assert handles.controller_name == name
    assert diagram.get_name() == f"cdpr_cogiro_{name}"
    controller = diagram.GetSubsystemByName("controller")
    assert type(controller) is system_type
    for system in ("cdpr_plant", "winch_friction", "payload_schedule", "trajectory",
                   "tension_distribution", "motor_torque"):
        diagram.GetSubsystemByName(system)
    assert ("parameter_estimates" in handles.signals) == (name == "adaptive")
    # Every controller input is wired (a context can be made and evaluated without FixValue).
    context = diagram.CreateDefaultContext()
    controller_context = controller.GetMyContextFromRoot(context)
    for i in range(controller.num_input_ports()):
        assert np.all(np.isfinite(controller.get_input_port(i).Eval(controller_context)))


def test_make_diagram_refuses_an_unknown_controller(scenario):
    with pytest.raises(ScenarioError, match="controller"):
        make_diagram(scenario, controller="lqr")


def test_a_users_control_law_runs_in_the_diagram(scenario, runs):
    handles = make_diagram(scenario, controller=GravityCompensatedPD(
        scenario_model(scenario), mass=91.058))
    assert handles.controller_name == "gravity_pd"
    controller = handles.diagram.GetSubsystemByName("controller")
    assert isinstance(controller, CdprController) and isinstance(controller.law, GravityCompensation)
    result = simulate(scenario, controller=GravityCompensatedPD(scenario_model(scenario), mass=91.058))
    assert result.controller == "gravity_pd"
    check_bounded(result)
    # The platform's weight, the bulk of the feedforward here (the payload is in neither):
    # as good as the full feedforward to 10 %, clearly better than the joint PD alone.
    pd, ff = runs["pd"].metrics["rms_pte_mm"], runs["feedforward"].metrics["rms_pte_mm"]
    assert result.metrics["rms_pte_mm"] < 0.8 * pd
    assert abs(result.metrics["rms_pte_mm"] - ff) < 0.1 * ff


def test_a_plain_leaf_system_with_the_ports_runs_in_the_diagram(scenario):
    model = scenario_model(scenario)
    theta = dynamics.platform_parameters(model.platform_mass, model.platform_com, model.platform_inertia)
    hold = ConstantHold(model, -dynamics.gravity_wrench(theta, model.gravity))
    handles = make_diagram(scenario, controller=hold)
    assert handles.controller_name == "custom"  # an unnamed system gets a name
    simulator = Simulator(handles.diagram)
    simulator.AdvanceTo(0.05)
    context = simulator.get_context()
    plant = handles.diagram.GetSubsystemByName("cdpr_plant")
    pose = plant.GetOutputPort("pose").Eval(plant.GetMyContextFromRoot(context))
    # Holding the weight at the home pose: the platform stays within 0.1 mm of it.
    np.testing.assert_allclose(pose, model.reference_pose, atol=1e-4)


# --- short runs with motion and a payload ----------------------------------------------------

def check_bounded(result):
    m = result.metrics
    assert result.status == "complete", result.reason
    assert m["sim_time_s"] == pytest.approx(2.5)
    for signal, (times, values) in result.logs.items():
        assert len(times) > 2000 and np.all(np.isfinite(values)), signal
    assert 0.0 < m["max_pte_mm"] < 50.0
    assert 0.0 < m["rms_pte_mm"] <= m["max_pte_mm"]
    assert m["max_ote_rad"] < 0.02
    assert 0.0 <= m["min_tension_n"] and m["max_tension_n"] <= 5000.0
    tensions = result.logs["td_tensions"][1]
    assert tensions.min() >= 0.0 and tensions.max() <= 5000.0
    assert m["td_failures"] == 0 and m["first_td_failure_s"] is None
    assert np.all(result.logs["td_feasible"][1] == 1.0)
    assert m["slack_events"] == 0
    assert m["fk_failures"] == 0


@pytest.mark.parametrize("name", CONTROLLERS)
def test_short_run_is_bounded(name, runs):
    result = runs[name]
    assert result.controller == name
    check_bounded(result)
    # The payload was carried: the true tensions rose by roughly its weight (110 kg) mid-run.
    t, tensions = result.logs["tensions"]
    total = tensions.sum(axis=1)
    loaded = total[(t > 1.1) & (t < 1.9)].mean()
    empty = total[t < 0.45].mean()
    assert loaded - empty > 0.5 * 110.0 * 9.81


def test_feedforward_tracks_better_than_joint_pd(runs):
    pd, ff = runs["pd"].metrics, runs["feedforward"].metrics
    assert ff["rms_pte_mm"] < 0.8 * pd["rms_pte_mm"]
    assert ff["max_pte_mm"] < pd["max_pte_mm"]


def test_adaptive_on_the_short_run(runs):
    """Reported, with loose bounds: in 2.5 s with Table II's gains ("as_printed" s_x) the
    adaptive controller already tracks better than the feedforward, and its mass estimate
    follows the load: measured 196 kg at 1.0 s, 203 kg at 1.5 s (truth 91.058 + 110 = 201.06),
    84 kg at 2.5 s after the drop (still settling back to 91)."""
    ad, ff = runs["adaptive"].metrics, runs["feedforward"].metrics
    assert ad["rms_pte_mm"] < ff["rms_pte_mm"]
    t, theta = runs["adaptive"].logs["parameter_estimates"]
    mass = theta[:, 16]
    loaded = mass[(t > 1.2) & (t < 2.0)]
    assert np.all((loaded > 180.0) & (loaded < 220.0))
    assert mass[-1] < 120.0


# --- reproducibility -------------------------------------------------------------------------

def test_two_runs_give_identical_metrics(scenario, runs):
    again = simulate(scenario, controller="adaptive")
    first = runs["adaptive"]
    assert set(again.metrics) == set(first.metrics)
    for key, value in first.metrics.items():
        if key in TIMING_KEYS:
            continue
        assert type(again.metrics[key]) is type(value), key
        assert again.metrics[key] == value, (key, value, again.metrics[key])   # bitwise: ==, no tolerance
    for signal, (times, values) in first.logs.items():
        np.testing.assert_array_equal(again.logs[signal][0], times)
        np.testing.assert_array_equal(again.logs[signal][1], values, err_msg=signal)
