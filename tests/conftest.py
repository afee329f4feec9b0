"""Shared fixtures of the math-core tests (fixtures only)."""

import numpy as np
import pytest

from cdpr_drake.model import cogiro


@pytest.fixture(scope="session")
def model():
    """The CoGiRo model from the shipped data file (built once: it is immutable)."""
    return cogiro()


@pytest.fixture
def rng():
    """A seeded generator, fresh for every test, so each test is reproducible on its own."""
    return np.random.default_rng(20130611)


@pytest.fixture
def random_pose(rng):
    """Draws a pose in the CoGiRo workspace of the tests.

    |x| <= 4, |y| <= 3, 0.5 <= z <= 3.5 m, each Euler angle in [-0.2, 0.2] rad.
    """
    low = np.array([-4.0, -3.0, 0.5, -0.2, -0.2, -0.2])
    high = np.array([4.0, 3.0, 3.5, 0.2, 0.2, 0.2])

    def draw():
        return rng.uniform(low, high)

    return draw
