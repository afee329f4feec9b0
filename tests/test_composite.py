"""DualSpaceCompositeAdaptive (systems.composite) and the prediction error it adapts on
(prediction_error), one discrete update at a time and in closed loop.

The expected numbers are computed here from the equations of `prediction_error`'s docstring,
independently of the kernels: the plant a sample sees is played by the test (the tensions of
the step that ended at the sample, from the torques of the outputs two samples before), the
filters are written out as recursions, the regressors are `dynamics`' (tested on their own
against M x_ddot + C x_dot - f_g).
"""

import dataclasses

import numpy as np
import pytest

from cdpr_drake import dynamics, kinematics, layouts
from cdpr_drake.config import DualSpaceCompositeAdaptiveConfig, default_scenario_path, load_scenario
from cdpr_drake.experiment.blocks import composite_gains
from cdpr_drake.projection import projected_step
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.composite import CompositeGains, DualSpaceCompositeAdaptive
from cdpr_drake.systems.controller import CONTROL_PERIOD
from cdpr_drake.systems.feedforward import NominalDynamics

from controller_inputs import PAPER_GAINS, adaptation, contract_inputs
from test_adaptation import STATIC_HOLD, TRUE_MASS
from test_controllers import (DRY, POSE, VISCOUS, adaptive_reference, angles, initial_estimates,
                              jac, moving_inputs, outputs, pinned, step, table_ii_vectors)

T = CONTROL_PERIOD
MASS = 16  # column of m in theta = [F_s (8), F_v (8), m, m d (3), h (6)]
NO_ADAPTATION = adaptation(gamma_dry=0.0, gamma_viscous=0.0, gamma_x=(0.0,) * 10)


@pytest.fixture(scope="module")
def nominal(model):
    return NominalDynamics.of(model, viscous=VISCOUS, dry=DRY, mu=1000.0, mass=85.0)


#: The scenario's default prediction settings, as the diagram builder makes them.
DEFAULT = composite_gains(DualSpaceCompositeAdaptiveConfig(), 8)


def composite(model, nominal, **kwargs):
    return DualSpaceCompositeAdaptive(model, nominal, **{"adaptation": adaptation(), "composite": DEFAULT,
                                                         "gains": PAPER_GAINS, **kwargs})


def fix_tensions(system, context, tensions):
    system.GetInputPort("measured_tensions").FixValue(context, np.asarray(tensions, dtype=float))


def held(system, context):
    """The controller's held outputs and poses (pose estimate, the one before) in ``context``."""
    out = outputs(system, context)
    state = system.state_vector(context)
    return out, state[system.state_rows["pose_before"]]


def wrench(pose, model):
    return -jac(model, pose).T


# --- the port contract -------------------------------------------------------------------------

def test_ports(model, nominal):
    system = composite(model, nominal)
    inputs = [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
              for i in range(system.num_input_ports())]
    assert inputs == list(contract_inputs(8)) + [("measured_tensions", 8)]
    names = [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    assert names[:5] == ["wrench_command", "joint_feedforward", "pose_estimate", "fk_failures",
                         "parameter_estimates"]
    assert names[5:] == list(layouts.PREDICTION_FIELDS)
    assert system.GetOutputPort("prediction_error").size() == 12
    assert not system.HasAnyDirectFeedthrough()


# --- the prediction error is exactly zero with the true parameters -----------------------------

def play(model, system, context, rng, samples, part, sensors=None):
    """Steps ``system`` over a random motion whose measured tensions are exactly those of the
    plant equations with the controller's (fixed) estimates as the truth: the platform's
    (``part`` = "platform") or the winch's ("winch"); ``sensors(tensions, pose_held,
    pose_before, q_dot)`` turns them into the readings (default: read as they are); returns the
    prediction errors and the filtered measured side per sample."""
    theta = outputs(system, context)["parameter_estimates"][:26]   # without a capstan estimate
    r = model.winch_ratios
    pose, qdot = POSE.copy(), rng.uniform(-0.5, 0.5, 8)
    history = [held(system, context)[0]] * 2        # outputs before the first sample
    twist_before = qdot_before = None
    errors, measured_side = [], []
    for k in range(samples):
        pose = pose + rng.uniform(-1e-4, 1e-4, 6)
        qdot = qdot + rng.uniform(-0.02, 0.02, 8)
        q = angles(model, pose)
        out, pose_before = held(system, context)
        # x_dot_k exactly as the controller computes it: its warm-started FK, then -J^+ R q_dot
        fk = kinematics.forward_kinematics(model, model.reference_lengths - r * q,
                                           2.0 * out["pose_estimate"] - pose_before)
        J = kinematics.jacobian(model, fk.pose)
        twist = -np.linalg.solve(J.T @ J, J.T @ (r * qdot))
        if twist_before is None:
            twist_before, qdot_before = twist, qdot
        if part == "platform":    # W(x_{k-1}) t = Y_x(x_dot_{k-1}, x_ddot) theta_x, any null part
            W = wrench(out["pose_estimate"], model)
            need = dynamics.platform_regressor(twist_before, (twist - twist_before) / T) @ theta[16:]
            null = np.linalg.svd(W)[2][6:].T
            tensions = np.linalg.pinv(W) @ need + null @ rng.uniform(-50.0, 50.0, 2)
        else:                     # R t = tau_ff + R t_TD - tau_f - I_m q_ddot, W(x_{k-2}) t_TD = f
            W_drive = wrench(pose_before, model)
            null = np.linalg.svd(W_drive)[2][6:].T
            t_td = np.linalg.pinv(W_drive) @ history[-2]["wrench_command"] + null @ rng.uniform(-50, 50, 2)
            tau_m = history[-2]["joint_feedforward"] + r * t_td
            friction = theta[8:16] * qdot + theta[:8] * np.tanh(1000.0 * qdot)
            tensions = (tau_m - friction - model.motor_inertia * (qdot - qdot_before) / T) / r
        system.GetInputPort("motor_angles").FixValue(context, q)
        system.GetInputPort("motor_speeds").FixValue(context, qdot)
        fix_tensions(system, context, tensions if sensors is None else
                     sensors(tensions, out["pose_estimate"], pose_before, qdot))
        after = step(system, context)
        np.testing.assert_array_equal(after["pose_estimate"], fk.pose)
        errors.append(after["prediction_error"])
        measured_side.append(after["filtered_motor_wrench" if part == "winch" else "filtered_wrench"])
        history.append(after)
        twist_before, qdot_before = twist, qdot
    return np.array(errors), np.array(measured_side)


@pytest.mark.parametrize("part", ["platform", "winch"])
def test_prediction_error_vanishes_with_the_true_parameters(part, model, nominal, rng):
    """eps = 0 (to 1e-9 N, N m) at every sample of a random motion when the measured tensions
    are those of the model with the estimates as the truth (estimates held: Gamma = 0), while
    the filtered measured side is hundreds of newtons and moves by newtons."""
    system = composite(model, nominal, adaptation=NO_ADAPTATION)
    context = pinned(system, **moving_inputs(model, rng))
    errors, measured = play(model, system, context, rng, 60, part)
    rows = slice(6, 12) if part == "platform" else slice(0, 6)
    assert np.abs(errors[:, rows]).max() < 1e-9
    assert np.abs(measured).max() > 100.0
    assert np.ptp(measured, axis=0).max() > 1.0
    # the other part's tensions are not this model's: its error is not zero (the parts are separate)
    other = slice(0, 6) if part == "platform" else slice(6, 12)
    assert np.abs(errors[:, other]).max() > 1.0


def test_a_wrong_mass_gives_its_weight_as_the_prediction_error(model, nominal, rng):
    """Held at rest carrying a platform 40 kg heavier than believed: eps_x = the missing weight's
    wrench, [0, 0, 40 g, 40 g d_y, -40 g d_x, 0] for the extra mass at the platform's COM (to
    1e-9), from the first sample on (the filter starts at its input)."""
    system = composite(model, nominal, adaptation=NO_ADAPTATION)
    pose0 = model.reference_pose
    context = pinned(system, motor_angles=angles(model, pose0), pose_desired=pose0,
                     q_desired=angles(model, pose0))
    theta = outputs(system, context)["parameter_estimates"]
    heavier = theta[16:] + 40.0 / 85.0 * theta[16:]
    heavier[4:] = theta[20:]    # the weight's error does not depend on the inertia
    W = wrench(pose0, model)
    tensions = np.linalg.pinv(W) @ -dynamics.gravity_wrench(heavier)
    fix_tensions(system, context, tensions)
    d = theta[17:20] / theta[16]
    for _ in range(5):
        eps_x = step(system, context)["prediction_error"][6:]
        np.testing.assert_allclose(eps_x, 40.0 * 9.81 * np.array([0, 0, 1, d[1], -d[0], 0]),
                                   rtol=0, atol=1e-9)


# --- one update by hand ----------------------------------------------------------------------

def test_two_updates_by_hand(model, nominal, rng):
    """Two updates from pinned inputs: theta+ = projected_step(theta, Y^T s + kappa Y_f^T eps)
    with the filters written out: at the first sample they start at their inputs (H[x_ddot] =
    0); at the second, H = beta H + (1 - beta) u and H[x_ddot] = c (x_dot_2 - x_dot_1)."""
    kappa, a = 5e-3, 40.0
    beta = np.exp(-a * T)
    c = (1.0 - beta) / T
    system = composite(model, nominal, composite=CompositeGains(kappa=kappa, bandwidth=a))
    inputs = moving_inputs(model, rng)
    context = pinned(system, **inputs)
    tensions = rng.uniform(200.0, 600.0, 8)
    fix_tensions(system, context, tensions)
    r = model.winch_ratios
    gamma, lower, upper, delta = table_ii_vectors()
    before = outputs(system, context)
    theta = initial_estimates(model)
    pose_held = pose_before = model.reference_pose
    f_b, tau_b = before["wrench_command"], before["joint_feedforward"]

    def sides(pose_held, pose_before, twist, twist_before, qdot, qdot_before, f_b, tau_b):
        """The raw (unfiltered) measured sides and regressors of one sample."""
        W, Wd = wrench(pose_held, model), wrench(pose_before, model)
        P = Wd / r
        u = f_b + P @ (tau_b - model.motor_inertia * (qdot - qdot_before) / T) - Wd @ tensions
        Phi = np.hstack((P * np.tanh(1000.0 * qdot), P * qdot))
        return W @ tensions, dynamics.platform_regressor(twist_before, np.zeros(6)), u, Phi

    J = jac(model, POSE)
    twist = -np.linalg.pinv(J) @ (r * inputs["motor_speeds"])
    qdot = inputs["motor_speeds"]
    wt, Yv, u, Phi = sides(pose_held, pose_before, twist, twist, qdot, qdot, f_b, tau_b)
    eps = np.concatenate((u - Phi @ theta[:16], wt - Yv @ theta[16:]))
    phi_c = np.concatenate((Phi.T @ eps[:6], Yv.T @ eps[6:]))
    out = step(system, context)
    f_ff, tau_ff, _, ref = adaptive_reference(model, inputs, theta, "unit_consistent")
    theta1 = projected_step(theta, ref["phi"] + kappa * phi_c, gamma, lower, upper, delta, T)
    np.testing.assert_allclose(out["prediction_error"], eps, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(out["parameter_estimates"], theta1, rtol=1e-10, atol=1e-12)
    assert abs(kappa * phi_c[MASS]) > 0.1 * abs(ref["phi"][MASS])   # the term matters here
    np.testing.assert_allclose(out["joint_feedforward"], tau_ff, rtol=1e-10, atol=1e-12)

    # second sample: new speeds, the same pose; the "before" values are the first sample's
    inputs2 = dict(inputs, motor_speeds=qdot + rng.uniform(-0.05, 0.05, 8))
    system.GetInputPort("motor_speeds").FixValue(context, inputs2["motor_speeds"])
    qdot2 = inputs2["motor_speeds"]
    twist2 = -np.linalg.pinv(J) @ (r * qdot2)
    wt2, Yv2, u2, Phi2 = sides(out["pose_estimate"], model.reference_pose, twist2, twist, qdot2, qdot,
                               before["wrench_command"], before["joint_feedforward"])
    low = lambda old, new: beta * old + (1.0 - beta) * new  # noqa: E731
    accel = c * (twist2 - twist)
    Yf = dynamics.platform_regressor(np.zeros(6), accel, np.zeros(6), 0.0) + low(Yv, Yv2)
    Phif = low(Phi, Phi2)
    eps2 = np.concatenate((low(u, u2) - Phif @ theta1[:16], low(wt, wt2) - Yf @ theta1[16:]))
    out2 = step(system, context)
    _, _, _, ref2 = adaptive_reference(model, inputs2, theta1, "unit_consistent")
    theta2 = projected_step(theta1, ref2["phi"] + kappa * np.concatenate((Phif.T @ eps2[:6], Yf.T @ eps2[6:])),
                            gamma, lower, upper, delta, T)
    np.testing.assert_allclose(out2["prediction_error"], eps2, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(out2["parameter_estimates"], theta2, rtol=1e-10, atol=1e-12)


# --- kappa = 0 is the paper's law ------------------------------------------------------------

def test_kappa_zero_is_the_adaptive_controller_bitwise(model, nominal, rng):
    """Over 200 updates of changing inputs and tensions, the composite controller with kappa =
    0 holds exactly the adaptive controller's outputs and estimates."""
    adaptive = DualSpaceAdaptive(model, nominal, adaptation=adaptation(), gains=PAPER_GAINS)
    comp = composite(model, nominal, composite=CompositeGains(kappa=0.0, bandwidth=DEFAULT.bandwidth))
    inputs = moving_inputs(model, rng)
    ca, cc = pinned(adaptive, **inputs), pinned(comp, **inputs)
    for k in range(200):
        if k % 20 == 0:
            inputs = moving_inputs(model, rng)
            for system, context in ((adaptive, ca), (comp, cc)):
                for name in ("motor_angles", "motor_speeds"):
                    system.GetInputPort(name).FixValue(context, inputs[name])
            fix_tensions(comp, cc, rng.uniform(0.0, 2000.0, 8))
        oa, oc = step(adaptive, ca), step(comp, cc)
        for name in oa:
            np.testing.assert_array_equal(oc[name], oa[name])
    assert np.abs(oc["prediction_error"]).max() > 1.0   # the errors were there, unused


def test_kappa_zero_closed_loop_logs_are_the_adaptive_controllers(model):
    """0.5 s of the paper scenario (the pick-and-place's start): the composite entry with kappa
    = 0 logs exactly what the adaptive entry logs (pose, commands, estimates)."""
    scenario = load_scenario(default_scenario_path(), overrides=[
        "{duration: 0.5, controllers: {composite: !DualSpaceCompositeAdaptiveConfig {kappa: 0.0}}}"])
    adaptive, comp = (simulate(scenario, controller=name).logs for name in ("adaptive", "composite"))
    for signal in ("pose", "twist", "wrench_command", "motor_torque", "tensions", "parameter_estimates"):
        np.testing.assert_array_equal(comp[signal][1], adaptive[signal][1], err_msg=signal)
    assert np.abs(comp["prediction_error"][1]).max() > 0.0


# --- the projection ----------------------------------------------------------------------------

def test_projection_keeps_the_estimates_in_the_boundary_layer(model, nominal, rng):
    """Tensions that no platform explains (every cable at 4000 N, then at 0) with kappa 100 x the
    default, over 1500 updates: every estimate stays in [a - delta, b + delta] at every update,
    and those pushed outward settle in the layer."""
    gamma, lower, upper, delta = table_ii_vectors()
    system = composite(model, nominal, composite=CompositeGains(kappa=0.2, bandwidth=DEFAULT.bandwidth))
    inputs = moving_inputs(model, rng)
    for load in (4000.0, 0.0):
        context = pinned(system, **inputs)
        fix_tensions(system, context, np.full(8, load))
        for _ in range(1500):
            theta = step(system, context)["parameter_estimates"]
            assert np.all(theta >= lower - delta) and np.all(theta <= upper + delta)
        outside = (theta > upper) | (theta < lower)
        assert outside.sum() >= 3, outside
        if load > 0:   # 32 kN upward: the weight the mass would need is far beyond b = 600 kg
            assert upper[MASS] < theta[MASS] <= upper[MASS] + delta[MASS]
        else:
            assert lower[MASS] - delta[MASS] <= theta[MASS] < lower[MASS]


# --- bad settings ----------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [("kappa", -1e-3), ("kappa", float("nan")),
                                          ("bandwidth", 0.0), ("bandwidth", float("inf"))])
def test_bad_composite_gains_raise(field, value, model, nominal):
    with pytest.raises(ValueError, match=field):
        composite(model, nominal, composite=dataclasses.replace(DEFAULT, **{field: value}))


def test_non_finite_tensions_raise_naming_the_input(model, nominal, rng):
    system = composite(model, nominal)
    context = pinned(system, **moving_inputs(model, rng))
    fix_tensions(system, context, np.r_[np.nan, np.full(7, 400.0)])
    with pytest.raises(ValueError, match="measured_tensions"):
        step(system, context)


# --- closed loop -----------------------------------------------------------------------------

def static_hold(model, scenario, kappa):
    """The adaptive controller of ``STATIC_HOLD`` (mass believed 40 kg low) with composite
    adaptation of weight ``kappa``."""
    c = scenario.controllers["adaptive"]
    nominal = NominalDynamics.of(model, viscous=0.0, dry=0.0, mass=c.nominal.mass)
    return composite(model, nominal, composite=CompositeGains(kappa=kappa, bandwidth=DEFAULT.bandwidth),
                     initial_pose=scenario.trajectory[0].pose)


def test_static_hold_with_a_40_kg_mass_error_converges_in_half_a_second(model):
    """The platform held at home, the mass believed 40 kg low: the composite estimate is within
    5 % of the truth before 0.5 s and stays there; the adaptive law alone is still > 20 kg off
    then; the composite position error is the smaller."""
    scenario = load_scenario(None, overrides=[STATIC_HOLD.format(s_x_form="unit_consistent"),
                                              "{duration: 1.0}"])
    runs = {kappa: simulate(scenario, controller=static_hold(model, scenario, kappa))
            for kappa in (DEFAULT.kappa, 0.0)}
    for run in runs.values():
        assert run.status == "complete", run.reason
    t, theta = runs[DEFAULT.kappa].logs["parameter_estimates"]
    within = np.abs(theta[:, MASS] - TRUE_MASS) <= 0.05 * TRUE_MASS
    first = t[np.flatnonzero(within)[0]]
    assert first < 0.5 and np.all(within[t >= first])
    _, theta0 = runs[0.0].logs["parameter_estimates"]
    assert abs(theta0[np.searchsorted(t, 0.5), MASS] - TRUE_MASS) > 20.0
    assert (runs[DEFAULT.kappa].metrics["max_pte_mm"]
            < 0.5 * runs[0.0].metrics["max_pte_mm"])
