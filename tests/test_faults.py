"""Faults and disturbances (`config.faults.FaultConfig`): for each, what must happen, checked.

Every closed-loop run here is short (<= 2 s simulated) and checked by `check_run`: it ends
"complete", "complete_with_failures" (its failure counts the reason) or "failed" with a
reason; every logged signal is finite (a blow-up stops the run, it never logs NaN); the
adaptive estimates stay within Khalil's [a - delta, b + delta].

What the runs showed (CoGiRo at its home pose (0, 0, 1) unless said otherwise; the numbers
are pinned below with margins):

- No fault enabled: the diagram has no fault block (the shipped graphs do not change).
- Encoders, 2**20 counts per turn plus 1e-4 rad / 1e-2 rad/s of noise: the hold stays within
  0.2 mm; two runs with the same seed are bitwise equal. A delay of k samples: the controller
  reads exactly what the plant measured k control periods earlier (20 samples = 10 ms on the
  short motion: max PTE 9.0 mm instead of 4.4 mm, adaptive).
- Torque saturation at the paper's 280 N m never acts (the largest torque is ~20 N m): the run
  is bitwise the unsaturated one. At 6 N m (below the ~8 N m the hold needs) the applied torque
  is clipped, the command is not, and the platform creeps down (dry friction slows it).
- A 2000 kg payload (the robot carries ~1.5 t at home): refused before simulating unless
  faults.allow_infeasible_trajectory; run on purpose, ~1000 TD failures from ~0.5 s (the lift
  is 0.2-0.5 s), the platform sags ~0.3-0.4 m (the plant has no tension limit: the best-effort
  tensions reach ~10 kN) and the adaptive mass estimate stops at its bound b + delta = 600.1 kg.
- The 110 kg pallet falling off in 1 ms: no slack cable, no TD failure; the adaptive mass
  estimate falls back toward the platform's 91 kg.
- Friction drifting +50 %/s: the adaptive dry-friction estimates rise with it.
- External force pulses, 0.2 s, on the hold (start 0.3 s):
  500 N along x: the adaptive PTE peaks at 0.57 mm (never above 1 mm) and decays slowly
  (0.53 mm 1 s later); the feedforward peaks at 1.69 mm and stays at 1.58 mm; the PD moves
  1.83 mm from its static sag of 10.7 mm and stays 1.76 mm away. The PD and the feedforward
  do not come back within 1 mm (of zero, of the sag): at rest their restoring torque is
  K_p e_q, and the true dry friction F_s = 2 N m holds the winches until K_p e_q > F_s
  (e_q ~ 0.07 rad, 1.5 mm of cable); nothing in them integrates the error. The adaptive's slow
  decay is its estimates learning.
  2000 N upward: cables go slack and the TD fails during the pulse (counted, first times
  reported in metrics.json); the adaptive PTE peaks at ~22 mm and is back below 1 mm 0.85 s
  after the pulse.
- A wrench of 1e300 N: the plant state becomes non-finite, the run stops "failed" naming
  NonFiniteStateError, and the results folder holds what was logged and a metrics.json with
  partial: true.

Results are written atomically: a failure while writing keeps the previous file and leaves
no temporary file.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from cdpr_drake import cli, layouts
from cdpr_drake.results import report
from cdpr_drake.config import faults
from cdpr_drake.experiment.diagram import LOGGED_SIGNALS, make_diagram
from cdpr_drake.config import DualSpaceAdaptiveConfig, ScenarioError, default_scenario_path, load_scenario
from cdpr_drake.config.validation import adaptation_vectors
from cdpr_drake.payload import SuddenDrop
from cdpr_drake.experiment import simulation
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.systems.disturbance import WrenchPulse
from cdpr_drake.systems.friction import WinchFriction
from cdpr_drake.systems.sensors import Encoders

#: CoGiRo holding its home pose, nothing carried.
HOLD = """
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
payload: {mass: 0.0}
"""
#: A move up and sideways with a yaw and back (the closed-loop tests' motion, faster).
MOTION = """
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 0.2, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 1.2, pose: [0.3, -0.2, 1.2, 0.0, 0.0, 0.03]}
  - {time: 2.0, pose: [0.1, 0.1, 1.1, 0.0, 0.0, 0.0]}
payload: {mass: 0.0}
"""
CONTROLLERS = ("pd", "feedforward", "adaptive")
FAULT_BLOCKS = {"encoders", "torque_saturation", "external_wrench"}
PERIOD = 5e-4


def scenario_of(*texts, duration):
    return load_scenario(default_scenario_path(), overrides=[*texts, f"{{duration: {duration}}}"])


def pte_mm(run):
    t, pose = run.logs["pose"]
    return t, 1e3 * np.linalg.norm(run.logs["pose_desired"][1][:, 0:3] - pose[:, 0:3], axis=1)


def adaptive_bounds(config: DualSpaceAdaptiveConfig, m: int = 8):
    """[a - delta, b + delta] of the 2m + 10 estimates of an adaptive controller entry."""
    theta = layouts.theta_layout(m)
    _, lower, upper, delta = (layouts.theta_vector(theta, *groups) for groups in adaptation_vectors(config, m))
    return lower - delta, upper + delta


def check_run(run, scenario, *, status="complete"):
    """The run ended as expected and said why; nothing logged is NaN; estimates within bounds."""
    assert run.status == status, (run.status, run.reason)
    assert (run.reason == "") == (status == "complete"), run.reason
    for name, (t, values) in run.logs.items():
        assert np.all(np.isfinite(values)), f"{name} has non-finite samples"
        assert np.all(np.isfinite(t))
    if "parameter_estimates" in run.logs:
        low, high = adaptive_bounds(scenario.controllers[run.controller])
        theta = run.logs["parameter_estimates"][1]
        assert np.all(theta >= low - 1e-9) and np.all(theta <= high + 1e-9)


# --- configuration and wiring ------------------------------------------------------------------

def test_no_fault_by_default_and_no_fault_block():
    scenario = load_scenario(default_scenario_path())
    assert scenario.faults == faults.FaultConfig()
    assert faults.enabled_faults(scenario.faults) == []
    handles = make_diagram(scenario, controller="adaptive")
    names = {s.get_name() for s in handles.diagram.GetSystems()}
    assert not names & FAULT_BLOCKS
    assert set(handles.signals) == set(LOGGED_SIGNALS) | {"parameter_estimates"}
    plant = handles.diagram.GetSubsystemByName("cdpr_plant")
    context = plant.GetMyContextFromRoot(handles.diagram.CreateDefaultContext())
    assert not plant.GetInputPort("external_wrench").HasValue(context)


@pytest.mark.parametrize("text, blocks, signals", [
    ("{faults: {encoder_counts_per_turn: 1048576}}", {"encoders"}, {"q_measured", "qdot_measured"}),
    ("{faults: {encoder_noise_std: 1.0e-4}}", {"encoders"}, {"q_measured", "qdot_measured"}),
    ("{faults: {sensor_delay_samples: 3}}", {"encoders"}, {"q_measured", "qdot_measured"}),
    ("{faults: {torque_limit: 280.0}}", {"torque_saturation"}, {"motor_torque_applied"}),
    ("{faults: {external_wrench: {start: 0.1, duration: 0.2, wrench: [500, 0, 0, 0, 0, 0]}}}",
     {"external_wrench"}, {"external_wrench"}),
    ("{faults: {friction_drift_per_s: 0.1}}", set(), set()),
    ("{faults: {payload_drop_time: 30.0}}", set(), set()),
])
def test_each_fault_adds_its_block_and_its_logs(text, blocks, signals):
    handles = make_diagram(load_scenario(default_scenario_path(), overrides=[text]), controller="pd")
    systems = handles.diagram.GetSystems()
    assert {s.get_name() for s in systems} & FAULT_BLOCKS == blocks
    assert set(handles.signals) == set(LOGGED_SIGNALS) | signals


@pytest.mark.parametrize("field, value", [
    ("encoder_counts_per_turn", -1), ("encoder_noise_std", -1.0e-3), ("encoder_noise_std", ".nan"),
    ("encoder_speed_noise_std", ".inf"), ("noise_seed", -3), ("sensor_delay_samples", -1),
    ("sensor_delay_samples", 1000000), ("torque_limit", 0.0), ("torque_limit", -280.0),
    ("payload_drop_time", ".nan"), ("payload_drop_duration", 0.0), ("friction_drift_per_s", -1.0),
    ("friction_drift_per_s", ".inf"), ("external_wrench", "{duration: -0.1}"),
    ("external_wrench", "{start: .nan}"), ("external_wrench", "{wrench: [1, 2, 3]}"),
    ("external_wrench", "{wrench: [1, 2, 3, 4, 5, .nan]}"),
])
def test_bad_fault_settings_are_refused_naming_the_field(field, value):
    # friction_drift_per_s -1.0 over the 60 s scenario would make the friction negative
    with pytest.raises(ScenarioError, match=f"faults.{field}") as error:
        load_scenario(default_scenario_path(), overrides=[f"{{faults: {{{field}: {value}}}}}"])
    assert "cogiro_pick_and_place.yaml" in str(error.value)


# --- the blocks on their own ---------------------------------------------------------------------

def test_encoder_quantisation_and_noise_are_deterministic_per_sample():
    m = 8
    quantised = Encoders(m, period=PERIOD, counts_per_turn=2 ** 20)
    q = np.random.default_rng(1).uniform(-50.0, 50.0, m)
    measured = quantised.measure(q, np.ones(m), 7)
    assert np.all(np.abs(measured[0:m] - q) <= 0.5 * 2 * np.pi / 2 ** 20 + 1e-12)
    assert np.allclose(np.round(measured[0:m] / (2 * np.pi / 2 ** 20)), measured[0:m] / (2 * np.pi / 2 ** 20),
                       rtol=0, atol=1e-6)
    assert np.array_equal(measured[m:], np.ones(m))

    noisy = Encoders(m, period=PERIOD, angle_noise_std=1e-3, speed_noise_std=1e-2, seed=5)
    a, b = noisy.measure(q, np.zeros(m), 10), noisy.measure(q, np.zeros(m), 10)
    assert np.array_equal(a, b)  # the same sample, the same noise (nothing kept in the system)
    assert not np.array_equal(a, noisy.measure(q, np.zeros(m), 11))
    other_seed = Encoders(m, period=PERIOD, angle_noise_std=1e-3, speed_noise_std=1e-2, seed=6)
    assert not np.array_equal(a, other_seed.measure(q, np.zeros(m), 10))
    draws = np.array([noisy.measure(np.zeros(m), np.zeros(m), k) for k in range(500)])
    assert np.std(draws[:, 0:m]) == pytest.approx(1e-3, rel=0.1)
    assert np.std(draws[:, m:]) == pytest.approx(1e-2, rel=0.1)
    # evaluated through a context: the noise of the sample of the context's time
    context = noisy.CreateDefaultContext()
    context.SetTime(10 * PERIOD)
    noisy.GetInputPort("motor_angles").FixValue(context, q)
    noisy.GetInputPort("motor_speeds").FixValue(context, np.zeros(m))
    assert np.array_equal(noisy.GetOutputPort("motor_angles").Eval(context), a[0:m])


@pytest.mark.parametrize("k", [1, 3])
def test_encoder_delay_is_k_control_periods(k):
    m = 8
    encoders = Encoders(m, period=PERIOD, delay_samples=k, initial_angles=np.full(m, -1.0))
    context = encoders.CreateDefaultContext()
    angles = encoders.GetInputPort("motor_angles").FixValue(context, np.zeros(m))
    encoders.GetInputPort("motor_speeds").FixValue(context, np.zeros(m))
    seen = []
    for j in range(8):  # sample j: the plant's angles are j; the controller reads, then the update
        context.SetTime(j * PERIOD)
        angles.GetMutableData().set_value(np.full(m, float(j)))
        seen.append(encoders.GetOutputPort("motor_angles").Eval(context)[0])
        context.SetDiscreteState(encoders.EvalUniquePeriodicDiscreteUpdate(context).value())
    assert seen == [-1.0] * k + [float(j) for j in range(8 - k)]


@pytest.mark.parametrize("noise", [0.0, 1e-4])
def test_delayed_encoders_read_the_measurement_of_k_samples_ago(noise):
    """The delayed encoders' reading at sample j is `Encoders.measure` of sample j - k's inputs,
    bitwise, whether quantised alone (the compiled update) or noisy too (the numpy one)."""
    m, k = 8, 2
    rng = np.random.default_rng(4)
    encoders = Encoders(m, period=PERIOD, counts_per_turn=2 ** 20, angle_noise_std=noise,
                        speed_noise_std=noise, seed=3, delay_samples=k)
    context = encoders.CreateDefaultContext()
    angles = encoders.GetInputPort("motor_angles").FixValue(context, np.zeros(m))
    speeds = encoders.GetInputPort("motor_speeds").FixValue(context, np.zeros(m))
    inputs = []
    for j in range(6):
        context.SetTime(j * PERIOD)
        inputs.append((rng.normal(size=m), rng.normal(size=m)))
        angles.GetMutableData().set_value(inputs[-1][0])
        speeds.GetMutableData().set_value(inputs[-1][1])
        if j >= k:
            expected = encoders.measure(*inputs[j - k], j - k)
            read = np.r_[encoders.GetOutputPort("motor_angles").Eval(context),
                         encoders.GetOutputPort("motor_speeds").Eval(context)]
            np.testing.assert_array_equal(read, expected)
        context.SetDiscreteState(encoders.EvalUniquePeriodicDiscreteUpdate(context).value())


def test_wrench_pulse_and_friction_drift_blocks():
    pulse = WrenchPulse([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], start=0.5, duration=0.2)
    context = pulse.CreateDefaultContext()
    for t, on in ((0.0, False), (0.4999, False), (0.5, True), (0.6999, True), (0.7, False)):
        context.SetTime(t)
        assert np.array_equal(pulse.get_output_port().Eval(context), pulse.wrench * on)
    friction = WinchFriction(8, viscous=0.02, dry=2.0, drift_per_s=0.5)
    steady = WinchFriction(8, viscous=0.02, dry=2.0)
    for system in (friction, steady):
        system.CreateDefaultContext()
    qdot = np.linspace(-1.0, 1.0, 8)
    out = {}
    for name, system in (("drift", friction), ("steady", steady)):
        context = system.CreateDefaultContext()
        system.get_input_port(0).FixValue(context, qdot)
        context.SetTime(2.0)
        friction = system.GetOutputPort("friction").Eval(context)
        out[name] = (friction[:8], friction[8:])
    assert np.allclose(out["drift"][0], 2.0 * out["steady"][0], rtol=1e-14)
    assert np.allclose(out["drift"][1], 2.0 * out["steady"][1], rtol=1e-14)


def test_sudden_drop_schedule():
    scenario = load_scenario(default_scenario_path(), overrides=[
        "{faults: {payload_drop_time: 30.0, payload_drop_duration: 0.001}}"])
    from cdpr_drake.experiment.blocks import scenario_payload
    schedule = scenario_payload(scenario)
    assert isinstance(schedule, SuddenDrop)
    assert schedule.fraction(25.0) == 1.0 and schedule.fraction(30.0) == 1.0
    assert 0.0 < schedule.fraction(30.0005) < 1.0
    assert schedule.fraction(30.001) == 0.0 and schedule.fraction(50.0) == 0.0
    assert schedule.fraction(19.5) == pytest.approx(0.5)  # the lift is the scenario's


# --- closed-loop runs, one per fault ------------------------------------------------------------

ENCODERS = ("{faults: {encoder_counts_per_turn: 1048576, encoder_noise_std: 1.0e-4, "
            "encoder_speed_noise_std: 1.0e-2, noise_seed: 7}}")


def test_noisy_quantised_encoders_hold_and_rerun_identically():
    scenario = scenario_of(HOLD, ENCODERS, duration=0.5)
    first, second = simulate(scenario, controller="adaptive"), simulate(scenario, controller="adaptive")
    check_run(first, scenario)
    q, measured = first.logs["q"][1], first.logs["q_measured"][1]
    quantum = 2 * np.pi / 2 ** 20
    assert np.max(np.abs(measured - q)) < 6 * 1e-4 + quantum
    assert np.std(measured - q) == pytest.approx(1e-4, rel=0.2)
    assert first.metrics["max_pte_mm"] < 0.2
    for name in first.logs:
        assert np.array_equal(first.logs[name][1], second.logs[name][1]), name
    timing = ("wall_time_s", "real_time_factor")
    assert {k: v for k, v in first.metrics.items() if k not in timing} == {
        k: v for k, v in second.metrics.items() if k not in timing}


def test_sensor_delay_shifts_what_the_controller_reads():
    k = 4  # 2 ms: two logging periods
    scenario = scenario_of(MOTION, f"{{faults: {{sensor_delay_samples: {k}}}}}", duration=0.6)
    run = simulate(scenario, controller="adaptive")
    check_run(run, scenario)
    q, measured = run.logs["q"][1], run.logs["q_measured"][1]
    shift = round(k * PERIOD / scenario.logging_period)
    assert np.array_equal(measured[shift + 1:], q[1:-shift])
    assert run.metrics["max_pte_mm"] < 10.0


def test_torque_saturation():
    base = scenario_of(HOLD, duration=0.4)
    paper = scenario_of(HOLD, "{faults: {torque_limit: 280.0}}", duration=0.4)
    low = scenario_of(HOLD, "{faults: {torque_limit: 6.0}}", duration=0.4)
    free, at_paper, clipped = (simulate(s, controller="pd") for s in (base, paper, low))
    for run, scenario in ((free, base), (at_paper, paper), (clipped, low)):
        check_run(run, scenario)
    # 280 N m is far above what the hold needs: nothing changes, bit for bit
    assert free.metrics["max_abs_torque_nm"] < 20.0
    assert np.array_equal(free.logs["pose"][1], at_paper.logs["pose"][1])
    # 6 N m: the applied torque is clipped, the command is not; the platform sinks slowly
    applied = clipped.logs["motor_torque_applied"][1]
    assert np.max(np.abs(applied)) <= 6.0
    assert clipped.metrics["max_abs_torque_nm"] > 6.0
    assert clipped.metrics["max_abs_applied_torque_nm"] <= 6.0
    assert clipped.metrics["saturated_samples"] == int(np.count_nonzero(
        np.any(applied != clipped.logs["motor_torque"][1], axis=1))) > 0
    assert at_paper.metrics["saturated_samples"] == 0 and "saturated_samples" not in free.metrics
    assert clipped.logs["pose"][1][-1, 2] < free.logs["pose"][1][-1, 2]


HEAVY = """
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
payload: {mass: 2000.0, pick_time: 0.2, drop_time: 5.0, transition: 0.3}
"""


def test_payload_heavier_than_the_robot_can_carry(tmp_path):
    with pytest.raises(ScenarioError, match="allow_infeasible_trajectory"):
        scenario_of(HEAVY, duration=1.0)
    scenario = scenario_of(HEAVY, "{faults: {allow_infeasible_trajectory: true}}", duration=1.0)
    metrics = cli.run_one(scenario, "adaptive", tmp_path, progress=False)
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written["status"] == "complete_with_failures" and written["partial"] is False
    assert written["td_failures"] > 500 and f"{written['td_failures']} TD failures" in written["reason"]
    assert 0.2 < written["first_td_failure_s"] < 0.7
    assert written == json.loads(json.dumps(report._jsonable(metrics)))
    logs = np.load(tmp_path / "logs.npz")
    assert np.all(np.isfinite(logs["pose"]))
    theta = logs["parameter_estimates"]
    low, high = adaptive_bounds(scenario.controllers["adaptive"])
    assert np.all(theta >= low - 1e-9) and np.all(theta <= high + 1e-9)
    assert theta[:, 16].max() == pytest.approx(high[16], abs=0.2)  # the mass estimate at b + delta


def test_sudden_payload_drop():
    scenario = scenario_of(HOLD, "{payload: {mass: 110.0, pick_time: 0.05, drop_time: 5.0, transition: 0.2}}",
                           "{faults: {payload_drop_time: 0.6, payload_drop_duration: 0.001}}", duration=1.2)
    run = simulate(scenario, controller="adaptive")
    check_run(run, scenario)
    assert run.metrics["td_failures"] == 0 and run.metrics["slack_events"] == 0
    t, payload = run.logs["payload"]
    assert payload[np.searchsorted(t, 0.5), 0] == pytest.approx(110.0)
    assert payload[np.searchsorted(t, 0.602), 0] == 0.0
    mass = run.logs["parameter_estimates"][1][:, 16]
    at_drop = mass[np.searchsorted(t, 0.6)]
    assert at_drop > 110.0 and mass[-1] < at_drop - 15.0


def test_friction_drift():
    scenario = scenario_of(MOTION, "{faults: {friction_drift_per_s: 0.5}}", duration=1.5)
    run = simulate(scenario, controller="adaptive")
    check_run(run, scenario, status="complete_with_failures")       # TD failures as the friction grows
    assert run.reason == f"{run.metrics['td_failures']} TD failures"
    dry = run.logs["parameter_estimates"][1][:, 0:8]
    # the truth rises from ~2 to ~2.75 N m; the estimates, from 1.2, follow upward
    assert dry[-1].mean() > 1.45
    assert run.metrics["max_pte_mm"] < 15.0


def pulse_text(start, force):
    return (f"{{faults: {{external_wrench: {{start: {start}, duration: 0.2, "
            f"wrench: {list(map(float, force)) + [0.0, 0.0, 0.0]}}}}}}}")


@pytest.fixture(scope="module")
def pulse_runs():
    scenario = scenario_of(HOLD, pulse_text(0.3, (500.0, 0.0, 0.0)), duration=1.5)
    return scenario, {name: simulate(scenario, controller=name) for name in CONTROLLERS}


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_500_n_pulse_on_the_hold(name, pulse_runs):
    scenario, runs = pulse_runs
    run = runs[name]
    check_run(run, scenario)
    assert run.metrics["td_failures"] == 0 and run.metrics["slack_events"] == 0
    t, pte = pte_mm(run)
    before, during, after = pte[t < 0.3], pte[(t >= 0.3) & (t < 0.5)], pte[t >= 0.5]
    pose = run.logs["pose"][1][:, 0:3]
    moved = 1e3 * np.linalg.norm(pose - pose[np.searchsorted(t, 0.3) - 1], axis=1)[t >= 0.3]
    if name == "adaptive":   # never leaves 1 mm (peak 0.57 mm), decays slowly (0.53 mm at 1.5 s)
        assert before.max() < 0.01 and pte.max() < 1.0
        assert after[-1] < pte.max()
    elif name == "feedforward":  # peak 1.69 mm, then held by the dry friction (1.58 mm at 1.5 s)
        assert before.max() < 0.01 and 1.0 < pte.max() < 2.5
        assert 1.0 < after[-1] < pte.max()
    else:  # from its static sag of 10.7 mm (no gravity compensation): moved 1.83 mm, held at 1.76
        assert 9.0 < before.max() < 12.0
        assert 1.0 < moved.max() < 3.0 and 1.0 < moved[-1] < moved.max()
    assert during.size == 200


def test_a_2000_n_upward_pulse_slackens_cables_and_the_adaptive_recovers(tmp_path):
    scenario = scenario_of(HOLD, pulse_text(0.3, (0.0, 0.0, 2000.0)), duration=2.0)
    metrics = cli.run_one(scenario, "adaptive", tmp_path, progress=False)
    written = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("td_failures", "first_td_failure_s", "slack_events", "first_slack_s"):
        assert written[key] == metrics[key]
    assert written["status"] == "complete_with_failures" and written["partial"] is False
    assert written["slack_events"] > 50 and 0.3 <= written["first_slack_s"] < 0.4
    assert written["td_failures"] > 50 and 0.3 <= written["first_td_failure_s"] < 0.4
    logs = np.load(tmp_path / "logs.npz")
    t = logs["pose_t"]
    pte = 1e3 * np.linalg.norm(logs["pose_desired"][:, 0:3] - logs["pose"][:, 0:3], axis=1)
    assert pte.max() > 10.0
    above = np.flatnonzero((t >= 0.5) & (pte >= 1.0))
    recovery = t[above[-1]] - 0.5 if above.size else 0.0
    print(f"2000 N pulse: adaptive PTE peak {pte.max():.1f} mm, below 1 mm {recovery:.3f} s after")
    assert recovery < 1.2, recovery  # measured 0.85 s
    assert np.all(np.isfinite(logs["pose"]))


# --- failed and interrupted runs keep their results ---------------------------------------------

def test_a_blow_up_fails_with_a_reason_and_keeps_what_was_logged(tmp_path, capsys):
    text = (HOLD + "\nduration: 0.2\nfaults: {external_wrench: {start: 0.05, duration: 0.01, "
            "wrench: [1.0e300, 0, 0, 0, 0, 0]}}")
    out = tmp_path / "run"
    with np.errstate(all="ignore"):
        code = cli.main(["simulate", str(default_scenario_path()), "--controller", "pd",
                         "--out", str(out), "--scenario-text", text])
    captured = capsys.readouterr()
    assert code == cli.EXIT_FAILED
    assert "Traceback" not in captured.out + captured.err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["partial"] is True and metrics["status"] == "failed"
    assert "NonFiniteStateError" in metrics["reason"]
    assert metrics["sim_time_s"] == pytest.approx(0.05, abs=1e-3)
    logs = np.load(out / "logs.npz")
    assert logs["pose_t"][-1] <= 0.05 + 1e-9 and np.all(np.isfinite(logs["pose"]))
    assert (out / "scenario.yaml").is_file()


class InterruptedSimulator(Simulator):
    """A Simulator whose user presses Ctrl-C at 0.1 s."""

    def AdvanceTo(self, t):  # noqa: N802 (Drake's name)
        super().AdvanceTo(min(t, 0.1))
        if t > 0.1:
            raise KeyboardInterrupt


def test_an_interrupted_run_writes_partial_metrics(tmp_path, monkeypatch):
    monkeypatch.setattr(simulation, "Simulator", InterruptedSimulator)
    scenario = scenario_of(HOLD, duration=1.0)
    metrics = cli.run_one(scenario, "pd", tmp_path, progress=False)
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written["partial"] is True and written["status"] == "interrupted"
    assert "Ctrl-C" in written["reason"]
    assert written["sim_time_s"] == pytest.approx(0.1)
    assert metrics["status"] == "interrupted"
    assert np.load(tmp_path / "logs.npz")["pose_t"][-1] == pytest.approx(0.1)


# --- atomic writes ------------------------------------------------------------------------------

def leftovers(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.name != "metrics.json")


@pytest.mark.parametrize("failure", ["replace", "write", "interrupt", "encode"])
def test_a_failure_while_writing_keeps_the_previous_file(failure, tmp_path, monkeypatch):
    target = tmp_path / "metrics.json"
    report.write_atomic(target, '{"old": true}\n')
    data = '{"new": true}\n'
    if failure == "replace":
        def broken_replace(src, dst):
            raise OSError(28, "No space left on device")
        monkeypatch.setattr(os, "replace", broken_replace)
        expected = OSError
    elif failure in ("write", "interrupt"):
        real_fdopen = os.fdopen
        error = OSError(28, "No space left on device") if failure == "write" else KeyboardInterrupt()

        class HalfWriter:
            def __init__(self, fd, mode):
                self.f = real_fdopen(fd, mode)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.f.close()

            def write(self, b):
                self.f.write(b[: len(b) // 2])  # half of it reaches the disk, then the failure
                self.f.flush()
                raise error
        monkeypatch.setattr(os, "fdopen", HalfWriter)
        expected = type(error)
    else:
        data = '{"new": "\ud800"}'  # a lone surrogate: not encodable as UTF-8
        expected = UnicodeEncodeError
    with pytest.raises(expected):
        report.write_atomic(target, data)
    monkeypatch.undo()
    assert target.read_text() == '{"old": true}\n'
    assert leftovers(tmp_path) == []
