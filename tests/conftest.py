"""Shared fixtures of the tests, and the `requires_program` marker of the tests that run a
program outside the Python environment."""

import os
import shutil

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


#: Programs outside the Python environment that tests run: marker name -> (Debian package,
#: the names it may have on PATH). `.ci/run` installs the packages.
PROGRAMS = {
    "dot": ("graphviz", ("dot",)),
    "chromium": ("chromium", ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")),
}
#: Limits of one headless-browser run of tools/check_replay.py in the tests: Chromium's own
#: --timeout [ms] (the page is captured once loaded, at the latest then) and the wall-clock limit
#: of the run [s]. Idle, a run takes seconds; on a 2-core machine shared with other jobs the
#: browser's start alone took over a minute, so these only stop a browser that hangs.
BROWSER_WAIT_MS, BROWSER_TIMEOUT_S = 60_000, 400.0
BROWSER_ARGS = ("--wait-ms", str(BROWSER_WAIT_MS), "--timeout", str(BROWSER_TIMEOUT_S))
#: Set (to anything) to fail, instead of skip, a test whose program is missing: CI has them all.
REQUIRE_PROGRAMS = "CDPR_DRAKE_REQUIRE_PROGRAMS"


def find_program(name: str) -> str | None:
    """The path of program ``name`` of `PROGRAMS` (any of its names), None when not on PATH."""
    return next((p for p in map(shutil.which, PROGRAMS[name][1]) if p), None)


def pytest_addoption(parser):
    parser.addoption("--reverse", action="store_true",
                     help="run the tests in the reverse of their collected order (with "
                     "--random-order, the other order check: tests that need what ran before them)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "requires_program(name): the test runs the program NAME (a key of "
        "conftest.PROGRAMS); skipped, naming it and its Debian package, when it is not on PATH")


def _missing(item) -> str | None:
    """Why ``item`` cannot run here: the first program of its `requires_program` marks that is not
    on PATH, named with its Debian package; None when it can."""
    for mark in item.iter_markers("requires_program"):
        (name,) = mark.args
        if find_program(name) is None:
            return f"needs the program `{name}`, not on PATH (Debian: apt-get install {PROGRAMS[name][0]})"
    return None


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """A test whose program is missing is skipped (as a skip mark: before any fixture runs, and
    listed by -rs under its own name) unless `REQUIRE_PROGRAMS` is set.

    And the unit of the parallel run (pytest-xdist's ``--dist loadgroup``, the project's addopts):
    a test file, so that its module fixtures (a simulation several tests read) are built once, on
    one worker; a test marked ``xdist_group`` (the documentation pages, each a few minutes of
    commands) is its own unit. Before xdist's own hook, which reads the marks. With
    ``--reverse``, the order is reversed first."""
    if config.getoption("--reverse"):
        items.reverse()
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))
    if os.environ.get(REQUIRE_PROGRAMS):
        return
    for item in items:
        reason = _missing(item)
        if reason:
            item.add_marker(pytest.mark.skip(reason=reason))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """With `REQUIRE_PROGRAMS` set, a test whose program is missing fails before its fixtures."""
    reason = _missing(item) if os.environ.get(REQUIRE_PROGRAMS) else None
    if reason:
        pytest.fail(f"{reason}; {REQUIRE_PROGRAMS} is set")
