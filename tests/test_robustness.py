"""Robustness of the numerics: property tests on random but valid inputs (hypothesis, derandomized).

- Forward kinematics from random poses and starts: the round trip recovers the pose; the
  ``converged`` flag is honest (when it says converged, the pose reproduces the lengths, checked
  here by evaluating them again); unreachable lengths never raise and are not called converged.
- The tension distribution on near-degenerate problems: t_max at, just above and just below
  the smallest achievable largest tension t* (computed here by an independent LP: the polygon
  shrinks to a point or a segment with a vertex on the bound), and a cable whose tension is
  pinned (t_min = t_max: the polygon is a segment). Feasible answers satisfy W t = f and the
  bounds; infeasible ones are flagged with a finite best effort whose violation is at most
  t* - t_max; polygon, brute force and QP agree.
- The controllers' discrete update on random valid inputs: finite outputs, adaptive estimates
  within [a - delta, b + delta], and the TD of the commanded wrench, when feasible, within the
  cable limits.
- A non-finite wrench is never called feasible by the TD (a regression: it once was).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydrake.solvers import MathematicalProgram, Solve

from cdpr_drake import dynamics, kinematics, tension
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.controller import JointPD
from cdpr_drake.systems.feedforward import DualSpaceFeedforward, NominalDynamics
from controller_inputs import PAPER_GAINS, adaptation, fix_inputs

SETTINGS = settings(max_examples=60, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
#: For the cheap math-only properties.
MORE = settings(SETTINGS, max_examples=150)

#: Poses of the CoGiRo test workspace (as tests/conftest.py): |x| <= 4, |y| <= 3,
#: 0.5 <= z <= 3.5 m, Euler angles within 0.2 rad.
poses = st.tuples(st.floats(-4, 4), st.floats(-3, 3), st.floats(0.5, 3.5),
                  *[st.floats(-0.2, 0.2)] * 3).map(np.array)
small = st.tuples(*[st.floats(-1, 1)] * 6).map(np.array)


def lengths_residual(model, pose, lengths) -> float:
    """RMS of l(pose) - lengths [m], evaluated from scratch."""
    r = kinematics.cable_lengths(model, pose) - lengths
    return float(np.sqrt(np.mean(r * r)))


# --- forward kinematics --------------------------------------------------------------------------

@MORE
@given(pose=poses, direction=small, size=st.sampled_from([0.0, 1e-4, 1e-2, 0.1, 0.3]))
def test_forward_kinematics_round_trip_from_a_perturbed_start(model, pose, direction, size):
    lengths = kinematics.cable_lengths(model, pose)
    start = pose + size * direction * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    fk = kinematics.forward_kinematics(model, lengths, start)
    if fk.converged:
        assert lengths_residual(model, fk.pose, lengths) <= 1e-6
        np.testing.assert_allclose(fk.pose, pose, atol=1e-6)
    assert size > 0.05 or fk.converged  # within 5 cm / 2.5 deg of the answer it always converges


@MORE
@given(pose=poses)
def test_forward_kinematics_from_the_home_pose_finds_any_workspace_pose(model, pose):
    lengths = kinematics.cable_lengths(model, pose)
    fk = kinematics.forward_kinematics(model, lengths, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    assert fk.converged, (fk.residual, fk.iterations)
    assert lengths_residual(model, fk.pose, lengths) <= 1e-6
    np.testing.assert_allclose(fk.pose, pose, atol=1e-6)


@MORE
@given(pose=poses, noise=st.tuples(*[st.floats(-1, 1)] * 8).map(np.array),
       size=st.sampled_from([1e-4, 1e-3, 1e-2, 0.1, 1.0]))
def test_forward_kinematics_of_unreachable_lengths_is_not_converged(model, pose, noise, size):
    lengths = kinematics.cable_lengths(model, pose) + size * noise
    fk = kinematics.forward_kinematics(model, lengths, pose)
    truth = lengths_residual(model, fk.pose, lengths) if np.all(np.isfinite(fk.pose)) else np.inf
    assert np.isfinite(fk.residual) or not fk.converged
    if fk.converged:  # honest: the lengths are met (the perturbation lay in the range of J)
        assert truth <= 1e-6
    if truth > 1e-6:  # the same, said the other way: lengths no pose meets are not "converged"
        assert not fk.converged


# --- tension distribution near degeneracy ---------------------------------------------------------

def static_wrench(model, pose, payload, extra):
    """The wrench the cables apply to hold the platform plus ``payload`` kg at P, plus ``extra``."""
    theta = dynamics.platform_parameters(model.platform_mass, model.platform_com,
                                         model.platform_inertia, kinematics.rotation(pose[3:6]))
    theta[0] += payload
    return -dynamics.gravity_wrench(theta, model.gravity) + extra


def smallest_max_tension(W, f):
    """t* = min over t >= 0 with W t = f of max_i t_i, by an LP (independent of `tension`)."""
    prog = MathematicalProgram()
    t = prog.NewContinuousVariables(W.shape[1], "t")
    s = prog.NewContinuousVariables(1, "s")[0]
    prog.AddLinearEqualityConstraint(W, f, t)
    prog.AddBoundingBoxConstraint(0.0, np.inf, t)
    for ti in t:
        prog.AddLinearConstraint(ti - s <= 0.0)
    prog.AddLinearCost(s)
    result = Solve(prog)
    assert result.is_success()
    return float(result.GetSolution(s))


extras = st.tuples(*[st.floats(-200, 200)] * 3, *[st.floats(-20, 20)] * 3).map(np.array)


@MORE
@given(pose=poses, payload=st.floats(0, 300), extra=extras,
       offset=st.sampled_from([-1e-3, -1e-6, 0.0, 1e-6, 1e-4, 1e-2]))
def test_tension_distribution_with_t_max_at_the_smallest_achievable(model, pose, payload, extra, offset):
    W = kinematics.wrench_matrix(model, pose)
    f = static_wrench(model, pose, payload, extra)
    t_star = smallest_max_tension(W, f)
    t_max = t_star * (1.0 + offset)
    results = {m: tension.distribute(W, f, 0.0, t_max, m) for m in tension.METHODS}
    for method, r in results.items():
        assert np.all(np.isfinite(r.tensions)), method
        assert r.status in ("ok", "empty"), (method, r.status)
        assert np.linalg.norm(W @ r.tensions - f) <= 1e-7 * np.linalg.norm(f), method
        if r.feasible:
            assert np.all(r.tensions >= -1e-6) and np.all(r.tensions <= t_max + 1e-6), method
        else:
            assert 0.0 < r.max_violation <= max(0.0, t_star - t_max) + 1e-5, method
        if offset >= 0.0:  # at t* exactly the polygon is a point: feasible, its tensions
            assert r.feasible, method
        if offset == 0.0:
            assert r.tensions.max() == pytest.approx(t_star, rel=1e-6), method
        if offset <= -1e-6:
            assert not r.feasible, method
    polygon, brute = results["polygon"], results["brute_force"]
    assert polygon.feasible == brute.feasible
    if polygon.feasible:  # the same centroid (the polygon is at most ~1 % of t* wide here)
        np.testing.assert_allclose(polygon.tensions, brute.tensions, atol=1e-6 * t_star + 1e-6)


@MORE
@given(pose=poses, payload=st.floats(0, 300), extra=extras, cable=st.integers(0, 7))
def test_tension_distribution_with_a_pinned_cable_is_a_segment(model, pose, payload, extra, cable):
    W = kinematics.wrench_matrix(model, pose)
    f = static_wrench(model, pose, payload, extra)
    free = tension.distribute(W, f, 0.0, model.tension_max)
    assert free.feasible
    t_min, t_max = np.zeros(8), model.tension_max.copy()
    t_min[cable] = t_max[cable] = free.tensions[cable]   # a line through the polygon's centroid
    for method in tension.METHODS:
        r = tension.distribute(W, f, t_min, t_max, method)
        assert r.feasible, method
        assert r.tensions[cable] == pytest.approx(free.tensions[cable], abs=1e-6), method
        assert np.all(r.tensions >= -1e-6) and np.all(r.tensions <= t_max + 1e-6), method
        assert np.linalg.norm(W @ r.tensions - f) <= 1e-7 * np.linalg.norm(f), method
    polygon = tension.distribute(W, f, t_min, t_max, "polygon")
    brute = tension.distribute(W, f, t_min, t_max, "brute_force")
    np.testing.assert_allclose(polygon.tensions, brute.tensions, atol=1e-5)


# --- the controllers' update ---------------------------------------------------------------------



def make_controllers(model, initial_pose):
    """Each controller, its pose estimate starting at ``initial_pose`` (the loop's warm start)."""
    nominal = NominalDynamics.of(model, viscous=0.03, dry=1.2, mu=1000.0)
    gains = PAPER_GAINS
    return {"pd": JointPD(model, gains=gains, initial_pose=initial_pose),
            "feedforward": DualSpaceFeedforward(model, nominal, gains=gains, initial_pose=initial_pose),
            "adaptive": DualSpaceAdaptive(model, nominal, gains=gains, initial_pose=initial_pose,
                                          adaptation=adaptation(s_x_form="as_printed")),
            "adaptive_unit": DualSpaceAdaptive(model, nominal, gains=gains, initial_pose=initial_pose,
                                               adaptation=adaptation(s_x_form="unit_consistent"))}


@SETTINGS
@given(pose=st.tuples(st.floats(-3, 3), st.floats(-2, 2), st.floats(0.7, 3.0),
                      *[st.floats(-0.15, 0.15)] * 3).map(np.array),
       error=small, twist=small, accel=small, qdot=st.tuples(*[st.floats(-1, 1)] * 8).map(np.array),
       steps=st.integers(1, 3))
def test_controller_updates_on_random_valid_inputs(model, pose, error, twist, accel, qdot, steps):
    """Encoders of a pose, speeds up to 2 rad/s, references up to 2 cm / 0.01 rad away moving at
    up to 0.5 m/s, 2 m/s^2; outputs finite, estimates within bounds, admissible TD when feasible."""
    pose_d = pose + error * np.array([0.02, 0.02, 0.02, 0.01, 0.01, 0.01])
    twist_d, accel_d = 0.5 * twist, 2.0 * accel
    geometry = kinematics.cable_geometry(model, pose_d)
    values = {"motor_angles": kinematics.motor_angles(model, kinematics.cable_lengths(model, pose)),
              "motor_speeds": 2.0 * qdot, "pose_desired": pose_d, "twist_desired": twist_d,
              "accel_desired": accel_d,
              "q_desired": kinematics.motor_angles(model, geometry.lengths),
              "qdot_desired": -(geometry.jacobian @ twist_d) / model.winch_ratios}
    for name, system in make_controllers(model, pose).items():
        context = system.CreateDefaultContext()
        fix_inputs(system, context, values)
        for _ in range(steps):
            context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        out = {system.get_output_port(i).get_name(): system.get_output_port(i).Eval(context)
               for i in range(system.num_output_ports())}
        for port, value in out.items():
            assert np.all(np.isfinite(value)), (name, port)
        assert out["fk_failures"][0] == 0, name
        np.testing.assert_allclose(out["pose_estimate"], pose, atol=1e-6)
        if name.startswith("adaptive"):
            _, lower, upper, delta = system.law.adaptation.checked(8)
            theta = out["parameter_estimates"]
            assert np.all(theta >= lower - delta) and np.all(theta <= upper + delta), name
        W = kinematics.wrench_matrix(model, out["pose_estimate"])
        r = tension.distribute(W, out["wrench_command"], model.tension_min, model.tension_max)
        assert np.all(np.isfinite(r.tensions)), name
        if r.feasible:
            assert np.all(r.tensions >= model.tension_min - 1e-6), name
            assert np.all(r.tensions <= model.tension_max + 1e-6), name
            f = out["wrench_command"]
            assert np.linalg.norm(W @ r.tensions - f) <= 1e-7 * max(1.0, np.linalg.norm(f)), name


# --- regression: a non-finite wrench ---------------------------------------------------------------

@pytest.mark.parametrize("method", ["polygon", "brute_force"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_wrench_is_never_feasible(model, method, bad):
    W = kinematics.wrench_matrix(model, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    f = static_wrench(model, np.zeros(6), 0.0, np.zeros(6))
    f[0] = bad
    try:
        r = tension.distribute(W, f, 0.0, model.tension_max, method)
    except ValueError:
        return  # refusing it is fine too
    assert not r.feasible and r.status != "ok"
