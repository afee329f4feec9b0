"""Installing the package: no setuptools deprecation warning (the SPDX `license` string of
PEP 639, read by setuptools >= 77), and the constraints file pins every dependency.

The build runs pip in a subprocess on a copy of the package's sources (no caches), with pip's
build isolation fetching the setuptools pyproject.toml asks for: skipped without network.
"""

import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_building_the_package_prints_no_deprecation_warning(tmp_path):
    source = tmp_path / "src"
    shutil.copytree(ROOT / "cdpr_drake", source / "cdpr_drake",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-v", "-w", str(tmp_path / "wheel"),
                           str(source)], capture_output=True, text=True, timeout=600)
    output = done.stdout + done.stderr
    if done.returncode != 0 and re.search(r"Could not (find|fetch)|Network|Temporary failure", output):
        pytest.skip("no package index reachable for pip's isolated build")
    assert done.returncode == 0, output[-2000:]
    assert "deprecated" not in output.lower(), [l for l in output.splitlines() if "deprecat" in l.lower()]
    assert list((tmp_path / "wheel").glob("cdpr_drake-*.whl"))


def test_the_constraints_pin_every_dependency_within_its_bounds():
    """constraints.txt has one exact `name==version` per distribution, and includes each
    dependency of pyproject.toml (with its extras) at a version its lower bound allows."""
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and re.fullmatch(r"[A-Za-z0-9_.\-]+", name) and version, line
            pins[name.lower().replace("_", "-")] = tuple(int(p) for p in re.findall(r"\d+", version)[:3])
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = project["dependencies"] + [d for extra in project["optional-dependencies"].values() for d in extra]
    for requirement in wanted:
        name, low = re.fullmatch(r"([A-Za-z0-9_.\-]+)(?:\[[a-z,]+\])?>=([0-9.]+)",   # extras: name[x]>=v
                                 requirement.split("#")[0].strip()).groups()
        key = name.lower().replace("_", "-")
        assert key in pins, f"{name} is not pinned in constraints.txt"
        assert pins[key] >= tuple(int(p) for p in low.split(".")), (name, pins[key], low)
