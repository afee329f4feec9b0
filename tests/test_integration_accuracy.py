"""The integration choice is accurate: the discrete plant step (5e-4 s, implicit in the stiff winch
friction) gives Table I metrics that do not depend on the step, and that match the continuous
plant integrated with error control.

A short version of the paper's scenario (3 s, the 110 kg pallet picked at 0.5 s and dropped at
2 s, a few waypoints of motion) with the dual-space adaptive and feedforward controllers.

Measured at commit 17d2b35 (adaptive with s_x unit_consistent, the scenario's default;
discrete 5e-4 / discrete 2.5e-4 / continuous RK3 accuracy 1e-6, max step 5e-4):
max PTE 10.2921 / 10.2904 / 10.2864 mm, RMS PTE 5.5235 / 5.5205 / 5.5174 mm,
max OTE 2.7692e-3 / 2.7634e-3 / 2.7575e-3 rad, RMS OTE 8.9705e-4 / 8.9617e-4 / 8.9514e-4 rad.
Halving the step changes every metric by < 0.22 % (feedforward: < 0.2 %). The step is first
order: its difference to the continuous run halves with it (max OTE +0.43 % at 5e-4, +0.21 % at
2.5e-4), and the Richardson extrapolation 2 m(h/2) - m(h) matches the continuous run to 0.02 %.
(With s_x as_printed, the earlier default, max OTE was 1.05 % off at 5e-4, 0.51 % at 2.5e-4;
Radau3 at the same accuracy agreed with RK3 to 3e-5.)

The continuous run costs ~18-35 s of wall time for 3 s (the friction's stiffness, I_m / (F_s mu)
~ 15 us, caps RK3's step near q_dot = 0; discrete: ~4.5 s), so it runs only with
CDPR_SLOW_TESTS=1; benchmarks/integration.py measures all the alternatives.
"""

import os

from pathlib import Path

import pytest

from cdpr_drake.config import default_scenario_path, load_scenario
from cdpr_drake.experiment.simulation import simulate

#: The short scenario, an override of the paper's (shared with benchmarks/integration.py).
SHORT_SCENARIO = (Path(__file__).parent / "data" / "short_pick_and_place.yaml").read_text()
DISCRETE = {"discrete_5e-4": ["plant: {time_step: 0.0005}"],
            "discrete_2.5e-4": ["plant: {time_step: 0.00025}"]}
CONTINUOUS = {"continuous_rk3_1e-6": [
    "plant: {time_step: 0.0}",
    "simulator: {integration_scheme: runge_kutta3, accuracy: 1.0e-6, max_step_size: 0.0005}"]}
TRACKING = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad")
CONTROLLERS = ("adaptive", "feedforward")
SLOW = os.environ.get("CDPR_SLOW_TESTS", "") not in ("", "0")


@pytest.fixture(scope="module")
def runs():
    """Runs on demand, each once per module: runs(controller, variant) -> RunResult."""
    cache = {}

    def run(controller, variant):
        if (controller, variant) not in cache:
            overrides = {**DISCRETE, **CONTINUOUS}[variant]
            scenario = load_scenario(default_scenario_path(), overrides=[SHORT_SCENARIO, *overrides])
            result = simulate(scenario, controller=controller)
            assert result.status == "complete", result.reason
            cache[controller, variant] = result
        return cache[controller, variant]

    return run


def relative_change(a: dict, b: dict) -> dict:
    return {k: abs(a[k] - b[k]) / abs(b[k]) for k in TRACKING}


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_short_scenario_is_a_real_test(runs, controller):
    """It moves, lifts the pallet, and stays within the rigid-cable model (no slack, no TD failure)."""
    result = runs(controller, "discrete_5e-4")
    metrics = result.metrics
    assert result.sim_time_s == pytest.approx(3.0)
    _, pose_desired = result.logs["pose_desired"]
    assert pose_desired[:, 0].max() - pose_desired[:, 0].min() > 0.25
    _, payload = result.logs["payload"]
    assert payload[:, 0].max() == pytest.approx(110.0, rel=1e-6) and payload[-1, 0] == 0.0
    assert metrics["td_failures"] == 0 and metrics["slack_events"] == 0
    assert metrics["fk_failures"] == 0
    assert metrics["min_tension_n"] > 100.0
    assert 1.0 < metrics["max_pte_mm"] < 30.0  # tracking errors well above the comparison's 1 %


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_halving_the_plant_step_leaves_the_metrics_unchanged(runs, controller):
    coarse = runs(controller, "discrete_5e-4").metrics
    fine = runs(controller, "discrete_2.5e-4").metrics
    change = relative_change(coarse, fine)
    assert max(change.values()) < 0.01, change  # measured: < 0.6 % (max OTE), < 0.2 % the others


@pytest.mark.skipif(not SLOW, reason="the continuous run takes ~18 s (friction stiffness); "
                    "set CDPR_SLOW_TESTS=1, or see benchmarks/integration.py")
def test_discrete_plant_matches_the_continuous_plant(runs):
    coarse = runs("adaptive", "discrete_5e-4").metrics
    fine = runs("adaptive", "discrete_2.5e-4").metrics
    continuous = runs("adaptive", "continuous_rk3_1e-6").metrics
    change = relative_change(coarse, continuous)
    # Measured 0.06 %, 0.11 %, 0.43 %, 0.21 %: max OTE, a max over samples, is the most sensitive.
    assert max(change.values()) < 0.01, change
    # The discrete step converges to the continuous model at first order.
    extrapolated = {k: 2.0 * fine[k] - coarse[k] for k in TRACKING}
    assert max(relative_change(extrapolated, continuous).values()) < 0.002
    assert max(relative_change(fine, continuous).values()) < max(change.values())
