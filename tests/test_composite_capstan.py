"""The drawing-point friction estimate of composite adaptation (`prediction_error`, "The capstan";
`systems.composite.CapstanEstimate`): its term and regressor column against the capstan law of
the plant computed here independently, finite differences in mu, the motors' compensation, the
estimate's convergence in closed loop and its projection, and the scenario's checks.
"""

import dataclasses

import numpy as np
import pytest

from cdpr_drake import _composite_kernels, _kernels, layouts
from cdpr_drake.config import ScenarioError, default_scenario_path, load_scenario
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.systems.composite import CapstanEstimate, CompositeGains

from test_composite import DEFAULT, NO_ADAPTATION, composite, fix_tensions, nominal, play, wrench  # noqa: F401
from test_controllers import POSE, moving_inputs, outputs, pinned, rot, step

MU = 0.2          # the plant's coefficient in these tests
V0 = 1e-3         # m/s, the plant's default sliding speed
DOWN = np.array([0.0, 0.0, -1.0])


def estimate(sensors_at, **fields):
    """A CapstanEstimate with the plant's winch directions (straight down) and sliding speed."""
    values = dict(sensors_at=sensors_at, gamma=0.0, lower=0.0, upper=0.5, delta=0.01, initial=MU,
                  winch_directions=np.tile(DOWN, (8, 1)), sliding_speed=V0)
    return CapstanEstimate(**{**values, **fields})


def with_capstan(model, nominal, capstan, adaptation=NO_ADAPTATION, kappa=DEFAULT.kappa):
    return composite(model, nominal, adaptation=adaptation,
                     composite=CompositeGains(kappa=kappa, bandwidth=DEFAULT.bandwidth, capstan=capstan))


def capstan_ratio(model, pose, qdot, mu=MU):
    """t_drum / t = exp(mu beta sigma) of the plant's capstan law (`cables` docstring), written
    out: u from A_i toward B_i, beta = pi - acos(w . u), sigma = tanh(r q_dot / v0)."""
    vec = pose[0:3] + model.attachment_points @ rot(pose[3:6]).T - model.exit_points
    u = vec / np.linalg.norm(vec, axis=1)[:, None]
    beta = np.pi - np.arccos(np.clip(u @ DOWN, -1.0, 1.0))
    ratio = np.exp(mu * beta * np.tanh(model.winch_ratios * qdot / V0))
    # the plant's own kernel (`_kernels.capstan_into`, called by the elastic plant's step) agrees
    plant, slope = np.empty(8), np.empty(8)
    _kernels.capstan_into(np.tile(DOWN, (8, 1)), np.full(8, mu), model.winch_ratios.copy(), V0,
                          np.ascontiguousarray(u), np.asarray(qdot, dtype=float).copy(), plant, slope)
    np.testing.assert_allclose(ratio, plant, rtol=1e-14)
    return ratio


# --- the term and its column, on the kernel ------------------------------------------------------

@pytest.mark.parametrize("at", ["drum", "platform"])
def test_capstan_term_and_column_against_the_capstan_law(at, model, rng):
    """At a pose with every cable sliding: g(mu) = W (t_drum - t) exactly (the exponential kept,
    to 1e-9 relative), dg / dmu equals central differences of g (h = 1e-6, to 1e-7 relative),
    and the first-order model mu dg(0) = mu W (beta sigma t) is off by the stated
    linearisation error, at most sum_i |W_ki| t_i (mu x_i)^2 e^(mu |x_i|) / 2."""
    W = np.ascontiguousarray(wrench(POSE, model))
    qdot = rng.choice([-1.0, 1.0], 8) * rng.uniform(0.05, 0.5, 8)
    readings = rng.uniform(200.0, 2000.0, 8)
    sign = _composite_kernels.CAPSTAN_DRUM if at == "drum" else _composite_kernels.CAPSTAN_PLATFORM
    inv_r = 1.0 / model.winch_ratios
    w = np.tile(DOWN, (8, 1))

    def term(mu):
        loss, g, dg = np.empty(8), np.empty(6), np.empty(6)
        _composite_kernels.capstan_wrench_into(W, w, inv_r, V0, sign, mu, qdot, readings, loss, g, dg)
        return loss, g, dg

    ratio = capstan_ratio(model, POSE, qdot)
    # drum: the platform gets t = reading / ratio; platform: the winch pulls t_drum = reading ratio
    drum_minus_platform = readings * (1.0 - 1.0 / ratio) if at == "drum" else readings * (ratio - 1.0)
    loss, g, dg = term(MU)
    np.testing.assert_allclose(loss, drum_minus_platform, rtol=1e-12)
    np.testing.assert_allclose(g, W @ drum_minus_platform, rtol=1e-9, atol=1e-9)
    assert np.abs(g).max() > 100.0
    h = 1e-6
    np.testing.assert_allclose(dg, (term(MU + h)[1] - term(MU - h)[1]) / (2 * h), rtol=1e-7, atol=1e-6)
    x = np.log(ratio) / MU                               # beta sigma
    first_order = MU * (W @ (x * readings))
    np.testing.assert_allclose(term(0.0)[2], W @ (x * readings), rtol=1e-12, atol=1e-9)
    bound = np.abs(W) @ (readings * (MU * x) ** 2 * np.exp(MU * np.abs(x)) / 2)
    error = np.abs(g - first_order)
    assert np.all(error <= bound) and error.max() > 0.1 * bound.max()   # the bound is not loose


# --- through the controller ----------------------------------------------------------------------

@pytest.mark.parametrize("at, part", [("drum", "platform"), ("platform", "winch")])
def test_prediction_error_vanishes_with_the_true_mu(at, part, model, nominal):
    """Readings of the capstan plant (sensors at the drum: the platform equation is the one
    they leave inexact; at the platform: the winch equation), the estimates held at the truth
    (mu = 0.2): eps of that equation is 0 to 1e-9 at every sample of a random motion, though the
    filtered capstan term is hundreds of newtons; the estimate at mu +- h gives eps differing by
    -/+ h times the column the controller outputs (to 1e-6 relative: exact up to O(h^2))."""
    def sensors(tensions, pose_held, pose_before, qdot):
        if at == "drum":     # W(x_{k-1}) t = Y_x theta_x; the sensor reads t e^(mu beta sigma)
            return tensions * capstan_ratio(model, pose_held, qdot)
        return tensions / capstan_ratio(model, pose_before, qdot)   # reads t_drum e^(-mu beta sigma)

    rows = slice(6, 12) if part == "platform" else slice(0, 6)
    runs = {}
    for mu in (MU, MU - 1e-5, MU + 1e-5):
        system = with_capstan(model, nominal, estimate(at, initial=mu))
        context = pinned(system, **moving_inputs(model, np.random.default_rng(3)))
        errors, _ = play(model, system, context, np.random.default_rng(4), 40, part, sensors=sensors)
        runs[mu] = errors[:, rows], system, context
    errors, system, context = runs[MU]
    assert np.abs(errors).max() < 1e-9
    assert np.abs(outputs(system, context)["filtered_capstan_wrench"]).max() > 100.0
    column = outputs(system, context)["filtered_capstan_regressor"]
    difference = (runs[MU + 1e-5][0][-1] - runs[MU - 1e-5][0][-1]) / 2e-5
    np.testing.assert_allclose(difference, -column, rtol=1e-6, atol=1e-6)
    assert np.abs(column).max() > 100.0


def test_the_motors_pay_the_loss(model, nominal, rng):
    """One update from pinned inputs with every estimate held: the joint feedforward with the
    capstan estimate is the one without plus R (t_drum - t), t = reading e^(-mu beta sigma) at
    the sample's pose estimate and the desired speeds (sensors at the drum); with
    ``compensate`` off, none."""
    inputs = moving_inputs(model, rng)
    readings = rng.uniform(200.0, 2000.0, 8)
    feedforward = {}
    for label, capstan in (("off", None), ("on", estimate("drum")),
                           ("estimate only", estimate("drum", compensate=False))):
        system = with_capstan(model, nominal, capstan)
        context = pinned(system, **inputs)
        fix_tensions(system, context, readings)
        after = step(system, context)
        feedforward[label] = after["joint_feedforward"]
    ratio = capstan_ratio(model, after["pose_estimate"], inputs["qdot_desired"])
    loss = readings * (1.0 - 1.0 / ratio)
    np.testing.assert_allclose(feedforward["on"] - feedforward["off"], model.winch_ratios * loss,
                               rtol=1e-9, atol=1e-9)
    assert np.abs(model.winch_ratios * loss).min() > 0.1
    np.testing.assert_array_equal(feedforward["estimate only"], feedforward["off"])


def test_projection_keeps_mu_in_its_boundary_layer(model, nominal, rng):
    """Readings no capstan explains (every cable at 4000 N, then at 0) with a gain 500 x the
    default's over 1500 updates: mu stays in [a - delta, b + delta] = [-0.01, 0.51] at every
    update and is pushed into the layer past a bound."""
    capstan = estimate("drum", gamma=1.0, initial=0.1)
    system = with_capstan(model, nominal, capstan, kappa=0.2)
    inputs = moving_inputs(model, rng)
    reached = []
    for load in (4000.0, 0.0):
        context = pinned(system, **inputs)
        fix_tensions(system, context, np.full(8, load))
        for _ in range(1500):
            mu = step(system, context)["parameter_estimates"][26]
            assert capstan.lower - capstan.delta <= mu <= capstan.upper + capstan.delta
        reached.append(mu)
    assert max(reached) > capstan.upper or min(reached) < capstan.lower, reached


# --- closed loop ---------------------------------------------------------------------------------

SLOW = """
trajectory:
  - {time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 0.5, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 2.0, pose: [0.1, 0.0, 1.1, 0.0, 0.0, 0.0]}
  - {time: 3.5, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
  - {time: 4.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}
payload: {mass: 0.0}
plant: {drawing_point_friction: {coefficient: 0.2}, tension_sensors: {at: drum}}
controllers:
  composite: !DualSpaceCompositeAdaptiveConfig
    drawing_point_friction: {sensors_at: drum}
controller: composite
duration: 4.0
"""


def test_mu_converges_on_a_slow_motion_and_holds_still_at_rest(model):
    """Rigid plant, capstan mu = 0.2 at every drawing point, sensors at the drum, the platform
    held 0.5 s then moved 0.14 m and back over 3 s (cable speeds <= ~0.1 m/s): mu_hat, from 0,
    does not move while the cables are at rest (no sliding, no information), is within 3 % of
    0.2 from 1.5 s to the end, and moves by < 0.005 over the final 0.4 s of rest."""
    run = simulate(load_scenario(None, overrides=[SLOW]), controller="composite")
    assert run.status == "complete", run.reason
    assert run.metrics["td_failures"] == 0 and run.metrics["slack_events"] == 0
    t, theta = run.logs["parameter_estimates"]
    mu = theta[:, 26]
    assert np.abs(mu[t < 0.5]).max() < 1e-6
    assert np.abs(mu[t >= 1.5] - 0.2).max() < 0.03 * 0.2
    assert np.ptp(mu[t >= 3.6]) < 0.005


def test_option_with_its_gain_zero_from_zero_is_the_composite_law_bitwise(model):
    """0.5 s of the paper scenario: the composite entry estimating mu with gain 0 from 0 (so the
    term and the compensation are exactly 0) logs exactly what the entry without the option
    logs, and its 27th estimate stays 0."""
    on = ("{duration: 0.5, controllers: {composite: !DualSpaceCompositeAdaptiveConfig "
          "{drawing_point_friction: {sensors_at: platform, gamma: 0.0}}}}")
    runs = [simulate(load_scenario(default_scenario_path(), overrides=[text]), controller="composite").logs
            for text in ("{duration: 0.5}", on)]
    off, with_option = runs
    for signal in ("pose", "twist", "wrench_command", "motor_torque", "tensions", "prediction_error"):
        np.testing.assert_array_equal(with_option[signal][1], off[signal][1], err_msg=signal)
    np.testing.assert_array_equal(with_option["parameter_estimates"][1][:, :26], off["parameter_estimates"][1])
    assert np.all(with_option["parameter_estimates"][1][:, 26] == 0.0)


# --- bad settings ----------------------------------------------------------------------------------

@pytest.mark.parametrize("fields, named", [
    ("{sensors_at: drum}", "sensors_at"),                 # the paper plant's sensors are at the platform
    ("{sensors_at: platform, bounds: [-0.1, 0.5]}", "bounds"),
    ("{sensors_at: platform, bounds: [0.3, 0.1], initial: 0.2}", "bounds"),
    ("{sensors_at: platform, initial: 0.7}", "initial"),
    ("{sensors_at: platform, gamma: -1.0}", "gamma"),
    ("{sensors_at: platform, delta: 0.0}", "delta"),
    ("{sensors_at: platform, winch_directions: [[0.0, 0.0, 0.0]]}", "winch_directions"),
])
def test_bad_estimate_settings_are_refused_naming_the_field(fields, named):
    text = ("{controllers: {composite: !DualSpaceCompositeAdaptiveConfig "
            f"{{drawing_point_friction: {fields}}}}}}}")
    with pytest.raises(ScenarioError, match=f"controllers.composite.drawing_point_friction.*{named}"):
        load_scenario(default_scenario_path(), overrides=[text])


@pytest.mark.parametrize("field, value", [("sensors_at", "middle"), ("lower", -0.1), ("initial", 0.6),
                                          ("gamma", float("nan")), ("sliding_speed", 0.0)])
def test_bad_capstan_estimate_raises(field, value, model, nominal):
    with pytest.raises(ValueError, match="drawing_point_friction"):
        with_capstan(model, nominal, dataclasses.replace(estimate("drum"), **{field: value}))


@pytest.mark.xdist_group("composite on the realistic file")   # minutes of simulation: a parallel unit of its own
def test_on_the_realistic_file_the_estimate_beats_the_adaptive_law():
    """The shipped cogiro_realistic.yaml (sensors at the drum, mu = 0.08), its first 25 s (start,
    first motions, the lift): the composite entry, which estimates mu, tracks with < 0.6 times
    the adaptive law's RMS error of the encoder estimate (measured 0.45 here; 0.59 over the
    whole 60 s, the README's table), ends with mu_hat within 10 % of the plant's, and has no TD
    failure or slack cable."""
    scenario = load_scenario(default_scenario_path().parent / "cogiro_realistic.yaml",
                             overrides=["{duration: 25.0}"])
    assert scenario.controllers["composite"].drawing_point_friction.sensors_at == "drum"
    runs = {name: simulate(scenario, controller=name) for name in ("adaptive", "composite")}
    for run in runs.values():
        assert run.status == "complete", run.reason
        assert run.metrics["td_failures"] == 0 and run.metrics["slack_events"] == 0
    assert runs["composite"].metrics["est_rms_pte_mm"] < 0.6 * runs["adaptive"].metrics["est_rms_pte_mm"]
    mu = scenario.plant.drawing_point_friction.coefficient
    assert abs(runs["composite"].logs["parameter_estimates"][1][-1, 26] - mu) < 0.1 * mu


def test_the_estimates_have_a_layout_with_the_capstan_last_and_bounds_for_each(model, nominal):
    law = with_capstan(model, nominal, estimate("drum", initial=0.17)).law
    theta = law.adaptive.theta
    assert theta == layouts.theta_layout(8, capstan=True) and theta.size == 2 * 8 + 11
    assert theta.names[-1] == "capstan_friction" and layouts.theta_layout(8).size == 2 * 8 + 10
    theta0 = law.initial_state()["parameter_estimates"]
    assert theta0.shape == (theta.size,) and theta0[theta.rows["capstan_friction"]][0] == 0.17
    assert theta0[theta.rows["mass"]][0] == nominal.theta_body[0]       # the mass: the same in any frame
    np.testing.assert_array_equal(theta0[theta.rows["dry_friction"]], nominal.dry)
    np.testing.assert_array_equal(law.adaptive.model_theta(), theta0[layouts.body_rows(theta)])
    assert law.adaptive.bounds.shape == (4, theta.size)
    assert law.adaptive.bounds[:, theta.rows["capstan_friction"].start].tolist() == [0.0, 0.0, 0.5, 0.01]


@pytest.mark.parametrize("sensors_at, inertia", [(None, False), ("drum", False), ("platform", True)])
def test_the_generic_update_equals_the_compiled_one(model, nominal, sensors_at, inertia):
    """``compiled=False`` takes the generic path (the law's `feedforward`, with the tensions read
    and the held outputs of its `Sample`): over changing inputs the same outputs and state as
    the compiled update, bit for bit, with and without the capstan's estimate and the believed
    winch inertia."""
    from cdpr_drake.systems.controller import CdprController
    from controller_inputs import PAPER_GAINS, adaptation, fix_inputs
    rng = np.random.default_rng(5)
    capstan = None if sensors_at is None else estimate(sensors_at, gamma=0.05)
    believed = dataclasses.replace(nominal, motor_inertia=model.motor_inertia) if inertia else nominal
    fused = with_capstan(model, believed, capstan, adaptation=adaptation())
    generic = CdprController(model, fused.law, gains=PAPER_GAINS, compiled=False)
    assert fused.compiled and not generic.compiled
    inputs = moving_inputs(model, rng)
    tensions = rng.uniform(200.0, 900.0, 8)
    systems = (fused, generic)
    contexts = [pinned(system, **inputs) for system in systems]
    for k in range(5):
        if k:  # new readings and references every sample
            for name in ("motor_speeds", "q_desired", "qdot_desired"):
                inputs[name] = inputs[name] + rng.uniform(-0.01, 0.01, 8)
            tensions = tensions + rng.uniform(-5.0, 5.0, 8)
        for system, context in zip(systems, contexts):
            fix_inputs(system, context, inputs)
            fix_tensions(system, context, tensions)
        out_f, out_g = (step(system, context) for system, context in zip(systems, contexts))
        for name in out_f:
            np.testing.assert_array_equal(out_f[name], out_g[name], err_msg=f"{name} after update {k + 1}")
    assert not np.array_equal(out_f["prediction_error"], 0.0)
