"""The shipped diagram graphs in diagrams/ are current (`make diagrams` regenerates them).

- diagrams/NAME.dot equals what the code exports now for each controller of the paper scenario
  (pd, feedforward, adaptive, composite), compared as text after `report.normalize_dot`, the one function
  the exporter uses too (Drake's node ids count the systems created in the process, and its
  edge order varies between runs).
- diagrams/NAME.svg exists, is a non-empty SVG, and records the sha256 of the DOT it was
  rendered from (so a stale SVG is caught without comparing Graphviz versions' output); with
  Graphviz installed, the current DOT renders.
- normalize_dot: the same text for two builds in one process, idempotent.
"""

import shutil
from pathlib import Path

import pytest

from cdpr_drake import cli, report
from cdpr_drake.experiment.diagram import make_diagram
from cdpr_drake.config import default_scenario_path, load_scenario

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"
HOW_TO_FIX = "the shipped diagram graphs are stale: run `make diagrams` and commit diagrams/"


@pytest.fixture(scope="module")
def exported():
    return cli.shipped_diagrams()


def test_one_shipped_diagram_per_paper_scenario_controller(exported):
    assert set(exported) == {"pd", "feedforward", "adaptive", "composite"}


@pytest.mark.parametrize("name", cli.SHIPPED_DIAGRAM_CONTROLLERS)
def test_shipped_dot_matches_the_code(exported, name):
    path = DIAGRAMS / f"{name}.dot"
    assert path.is_file(), f"{path} missing; {HOW_TO_FIX}"
    assert path.read_text() == exported[name], f"{path} differs from the code's export; {HOW_TO_FIX}"
    assert f"name=cdpr_cogiro_{name}" in exported[name]


@pytest.mark.parametrize("name", cli.SHIPPED_DIAGRAM_CONTROLLERS)
def test_shipped_svg_exists_and_was_rendered_from_the_shipped_dot(name):
    svg = (DIAGRAMS / f"{name}.svg")
    assert svg.is_file() and svg.stat().st_size > 0, f"{svg} missing or empty; {HOW_TO_FIX}"
    data = svg.read_bytes()
    assert b"<svg" in data
    assert report.svg_source_digest(data) == report.dot_digest((DIAGRAMS / f"{name}.dot").read_text()), \
        f"{svg} was not rendered from {name}.dot; {HOW_TO_FIX}"


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz `dot` not installed (CI installs it)")
def test_current_dot_renders_to_svg(exported, tmp_path):
    out = tmp_path / "pd.svg"
    message = cli.render_graph(exported["pd"], out)
    assert "wrote" in message and out.stat().st_size > 0
    data = out.read_bytes()
    assert b"<svg" in data and report.svg_source_digest(data) == report.dot_digest(exported["pd"])
    assert (tmp_path / "pd.dot").read_text() == exported["pd"]


def test_normalize_dot_is_stable_within_a_process_and_idempotent():
    scenario = load_scenario(default_scenario_path())
    raw = [make_diagram(scenario, controller="pd", log=False).diagram.GetGraphvizString() for _ in range(2)]
    assert raw[0] != raw[1]  # Drake's ids differ between the two builds
    normalised = [report.normalize_dot(text) for text in raw]
    assert normalised[0] == normalised[1]
    assert report.normalize_dot(normalised[0]) == normalised[0]
    assert normalised[0].startswith("digraph _1 {")
