"""Khalil's smooth projection (eq. 19, 31): the properties that make it a safe adaptation law."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdpr_drake.projection import projected_rate, projected_step

LOWER = np.array([-1.0, 0.0, 50.0])
UPPER = np.array([1.0, 2.0, 200.0])
GAMMA = np.array([0.5, 3.0, 40.0])
DELTA = np.array([0.1, 0.5, 10.0])

finite = st.floats(-1e3, 1e3, allow_nan=False)


@given(st.lists(st.tuples(st.floats(0.0, 1.0), finite), min_size=3, max_size=3))
def test_plain_gradient_inside_the_bounds(samples):
    fraction, phi = np.array(samples).T
    theta = LOWER + fraction * (UPPER - LOWER)
    inside = (theta > LOWER) & (theta < UPPER)
    rate = projected_rate(theta, phi, GAMMA, LOWER, UPPER, DELTA)
    np.testing.assert_array_equal(rate[inside], (GAMMA * phi)[inside])


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(1e-4, 0.2))
def test_estimates_never_leave_the_boundary_layer(seed, dt):
    rng = np.random.default_rng(seed)
    theta = LOWER + rng.uniform(size=3) * (UPPER - LOWER)
    # Large, persistently outward-biased directions: the worst case for the bounds.
    for bias in rng.normal(scale=50.0, size=(2000, 3)) + 20.0 * rng.choice([-1.0, 1.0], size=3):
        theta = projected_step(theta, bias, GAMMA, LOWER, UPPER, DELTA, dt)
        assert np.all(theta >= LOWER - DELTA) and np.all(theta <= UPPER + DELTA)


@pytest.mark.parametrize("phi", [-3.0, 3.0])
@pytest.mark.parametrize("bound", ["lower", "upper"])
def test_rate_is_continuous_at_the_bounds(bound, phi):
    at = {"lower": LOWER, "upper": UPPER}[bound]
    eps = 1e-9
    phis = np.full(3, phi)
    left = projected_rate(at - eps, phis, GAMMA, LOWER, UPPER, DELTA)
    right = projected_rate(at + eps, phis, GAMMA, LOWER, UPPER, DELTA)
    exact = projected_rate(at, phis, GAMMA, LOWER, UPPER, DELTA)
    np.testing.assert_allclose(left, right, rtol=0, atol=1e-6)
    np.testing.assert_allclose(exact, left, rtol=0, atol=1e-6)


def test_outward_rate_vanishes_at_the_edge_of_the_layer():
    outward_up = projected_rate(UPPER + DELTA, np.ones(3), GAMMA, LOWER, UPPER, DELTA)
    outward_down = projected_rate(LOWER - DELTA, -np.ones(3), GAMMA, LOWER, UPPER, DELTA)
    np.testing.assert_allclose(outward_up, 0.0, atol=1e-12)
    np.testing.assert_allclose(outward_down, 0.0, atol=1e-12)
    # Halfway through the layer the outward gain is halved.
    half = projected_rate(UPPER + 0.5 * DELTA, np.ones(3), GAMMA, LOWER, UPPER, DELTA)
    np.testing.assert_allclose(half, 0.5 * GAMMA)


@given(st.floats(0.0, 1.0), st.floats(0.0, 1e3))
def test_inward_motion_has_full_gain(depth, magnitude):
    above = UPPER + depth * DELTA
    below = LOWER - depth * DELTA
    inward_down = projected_rate(above, -magnitude * np.ones(3), GAMMA, LOWER, UPPER, DELTA)
    inward_up = projected_rate(below, magnitude * np.ones(3), GAMMA, LOWER, UPPER, DELTA)
    np.testing.assert_array_equal(inward_down, -magnitude * GAMMA)
    np.testing.assert_array_equal(inward_up, magnitude * GAMMA)


def test_step_is_euler_inside_and_clamped_outside():
    theta = np.array([0.0, 1.0, 100.0])
    phi = np.array([1.0, -2.0, 3.0])
    step = projected_step(theta, phi, GAMMA, LOWER, UPPER, DELTA, 1e-3)
    np.testing.assert_allclose(step, theta + 1e-3 * GAMMA * phi)
    # A huge step from inside the layer would overshoot b + delta: the clamp stops it there.
    edge = projected_step(UPPER + 0.5 * DELTA, np.ones(3), GAMMA, LOWER, UPPER, DELTA, 1e3)
    np.testing.assert_array_equal(edge, UPPER + DELTA)


def test_scalar_options_broadcast_over_parameters():
    theta = np.array([0.5, 1.05, -1.02])
    phi = np.array([1.0, 1.0, -1.0])
    rate = projected_rate(theta, phi, 2.0, -1.0, 1.0, 0.1)
    np.testing.assert_allclose(rate, [2.0, 2.0 * 0.5, -2.0 * 0.8])


def test_infinite_bound_leaves_that_side_free():
    rate = projected_rate([1e6, -1e6], [1.0, -1.0], 1.0, [0.0, -np.inf], [np.inf, 0.0], 1.0)
    np.testing.assert_array_equal(rate, [1.0, -1.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(delta=0.0), r"delta: 0.0 given; a boundary layer delta > 0"),
    (dict(delta=[-1.0, 1.0, 1.0]), r"delta: .*delta > 0"),
    (dict(lower=[0.0, 3.0, 0.0]), r"lower/upper: .*lower <= upper"),
    (dict(gamma=-1.0), r"gamma: .*gains >= 0"),
    (dict(phi=np.ones(2)), r"phi: shape \(2,\) given; the shape of theta \(3,\)"),
    (dict(upper=np.ones(4)), r"upper: shape \(4,\) given; a scalar or the shape of theta"),
    (dict(theta=[0.0, np.nan, 0.0]), r"theta: .*non-finite"),
    (dict(phi=[0.0, 0.0, np.inf]), r"phi: .*non-finite"),
    (dict(lower=[0.0, np.nan, 0.0]), r"lower/upper"),
    (dict(gamma="fast"), r"gamma: 'fast' is not numeric"),
])
def test_bad_input_is_rejected_with_the_field_named(kwargs, match):
    args = dict(theta=np.zeros(3), phi=np.ones(3), gamma=1.0, lower=-np.ones(3), upper=np.ones(3),
                delta=0.1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        projected_rate(**args)
    with pytest.raises(ValueError, match=match):
        projected_step(**args, dt=1e-3)


@pytest.mark.parametrize("dt", [0.0, -1e-3, np.nan, [1e-3, 1e-3]])
def test_bad_step_is_rejected(dt):
    with pytest.raises(ValueError, match=r"dt: .*dt > 0"):
        projected_step(np.zeros(3), np.ones(3), 1.0, -1.0, 1.0, 0.1, dt)
