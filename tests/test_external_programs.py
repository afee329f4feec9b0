"""The tests that run a program outside the Python environment (`conftest.PROGRAMS`: Graphviz's
`dot`, a Chromium) skip, naming the program and its Debian package, on a machine without it.

Checked by running them in a pytest subprocess whose PATH is every program of this one's but
those (`tools/hide_programs.py`): each must skip with that reason, none may fail or error.
"""

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import PROGRAMS, REQUIRE_PROGRAMS

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("hide_programs", ROOT / "tools" / "hide_programs.py")
hide_programs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(hide_programs)

HIDDEN = sorted({name for _, names in PROGRAMS.values() for name in names})


def pytest_in(bin_dir: str, *args, **env) -> subprocess.CompletedProcess:
    """pytest ARGS (the project's addopts replaced by ``-rs``) with PATH = ``bin_dir``."""
    base = {k: v for k, v in os.environ.items() if k != REQUIRE_PROGRAMS}
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-o", "addopts=-rs",
                           *args], cwd=ROOT, env={**base, "PATH": bin_dir, **env},
                          capture_output=True, text=True)


def test_hidden_programs_are_not_found_and_the_others_are():
    folder, bin_dir = hide_programs.path_without(HIDDEN)
    with folder:
        assert all(shutil.which(name, path=bin_dir) is None for name in HIDDEN)
        for name in ("sh", "env", "ls"):
            assert os.path.samefile(shutil.which(name, path=bin_dir), shutil.which(name))


def test_without_the_programs_each_test_that_runs_one_skips_naming_its_package():
    folder, bin_dir = hide_programs.path_without(HIDDEN)
    with folder:
        done = pytest_in(bin_dir, "-v", "-m", "requires_program", "tests")
    outcomes = re.findall(r"^tests/\S+::\S+ (\w+)", done.stdout, re.MULTILINE)
    assert len(outcomes) >= 7, done.stdout[-3000:]      # dot: 2, chromium: 5 (and those added since)
    assert set(outcomes) == {"SKIPPED"} and done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    reasons = re.findall(r"^SKIPPED \[\d+\] \S+: (.*)$", done.stdout, re.MULTILINE)
    assert reasons and all(re.fullmatch(r"needs the program `(\w+)`, not on PATH \(Debian: apt-get "
                                        r"install (\w+)\)", r) for r in reasons), reasons
    assert {"dot`, not on PATH (Debian: apt-get install graphviz)",
            "chromium`, not on PATH (Debian: apt-get install chromium)"} == {r.split("`", 1)[1] for r in reasons}


def test_with_require_programs_set_a_missing_program_fails_the_test():
    """CI installs every program, so there (`.ci/run` sets it) a missing one is an error."""
    folder, bin_dir = hide_programs.path_without(HIDDEN)
    with folder:
        done = pytest_in(bin_dir, "-q", "tests/test_diagrams.py::test_current_dot_renders_to_svg",
                         **{REQUIRE_PROGRAMS: "1"})
    assert done.returncode == 1 and "1 error" in done.stdout, done.stdout[-2000:]   # in its setup
    assert "needs the program `dot`" in done.stdout
