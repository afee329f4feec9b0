"""The shipped diagram graphs in diagrams/ are current (`make diagrams` regenerates them), and
readable.

- diagrams/NAME.dot equals what the code exports now: the top level of the paper scenario's
  diagram for each controller (pd, feedforward, adaptive, composite), and
  diagrams/blocks/BLOCK.dot the inside of each block, compared as text after `report.normalize_dot`, the one function the
  exporter uses too (Drake's node ids count the systems created in the process, and its edge
  order varies between runs).
- Each .svg exists, is a non-empty SVG, and records the sha256 of the DOT it was rendered from
  (so a stale SVG is caught without comparing Graphviz versions' output); with Graphviz
  installed, the current DOT renders, and the top level fits a laptop screen (at most 16 x 8
  inches) with every block of the paper's figure and none of their plumbing.
- normalize_dot: the same text for two builds in one process, idempotent.
"""

import re
from pathlib import Path

import pytest

from cdpr_drake import cli
from cdpr_drake.results import report
from cdpr_drake.experiment.diagram import make_diagram
from cdpr_drake.config import default_scenario_path, load_scenario

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"
HOW_TO_FIX = "the shipped diagram graphs are stale: run `make diagrams` and commit diagrams/"


@pytest.fixture(scope="module")
def exported():
    return cli.shipped_diagrams()


#: The blocks of the paper's figure, the top level of every shipped diagram.
BLOCKS = {"trajectory", "controller", "tension_distribution", "motor_torque", "cdpr_plant",
          "winch_friction", "payload_schedule", "log"}


def test_one_top_level_per_paper_controller_and_one_inside_per_block(exported):
    names = set(cli.SHIPPED_DIAGRAM_CONTROLLERS)
    assert names <= set(exported)
    assert {key for key in exported if key.startswith("blocks/")} == {
        "blocks/cdpr_plant", "blocks/payload_schedule", "blocks/tension_distribution", "blocks/motor_torque",
        "blocks/log"} | {f"blocks/controller_{name}" for name in names}


def test_shipped_dots_match_the_code(exported):
    for name, dot_text in exported.items():
        path = DIAGRAMS / f"{name}.dot"
        assert path.is_file(), f"{path} missing; {HOW_TO_FIX}"
        assert path.read_text() == dot_text, f"{path} differs from the code's export; {HOW_TO_FIX}"
    for name in cli.SHIPPED_DIAGRAM_CONTROLLERS:
        assert f"name=cdpr_cogiro_{name}" in exported[name]


def test_the_top_level_shows_the_papers_blocks_not_their_plumbing(exported):
    for name in cli.SHIPPED_DIAGRAM_CONTROLLERS:
        top = exported[name]
        assert set(re.findall(r"^name=(\w+)$", top, re.MULTILINE)) == BLOCKS | {f"cdpr_cogiro_{name}"}
        for plumbing in ("Demultiplexer", "Multiplexer", "_Dynamics", "_ControlLaw", "cdpr_drake."):
            assert plumbing not in top, (name, plumbing)
        assert "Demultiplexer" in exported["blocks/cdpr_plant"]        # the inside, on its own


def test_shipped_svgs_exist_and_were_rendered_from_the_shipped_dots(exported):
    for name in exported:
        svg = DIAGRAMS / f"{name}.svg"
        assert svg.is_file() and svg.stat().st_size > 0, f"{svg} missing or empty; {HOW_TO_FIX}"
        data = svg.read_bytes()
        assert b"<svg" in data
        assert report.svg_source_digest(data) == report.dot_digest((DIAGRAMS / f"{name}.dot").read_text()), \
            f"{svg} was not rendered from {name}.dot; {HOW_TO_FIX}"


def test_the_top_level_fits_a_laptop_screen():
    for name in cli.SHIPPED_DIAGRAM_CONTROLLERS:
        svg = (DIAGRAMS / f"{name}.svg").read_text()
        width, height = (float(v) for v in re.search(r'<svg width="([\d.]+)pt" height="([\d.]+)pt"', svg).groups())
        assert width <= 16 * 72 and height <= 8 * 72, (name, width, height)
        assert width >= 8 * 72      # scaled to the screen, not shrunk to a stamp


@pytest.mark.requires_program("dot")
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


def test_the_diagram_command_draws_one_blocks_inside(exported, tmp_path, capsys):
    paper = str(default_scenario_path())
    assert cli.main(["diagram", paper, "--controller", "pd", "--block", "cdpr_plant",
                     "--out", str(tmp_path / "plant.dot")]) == 0
    assert (tmp_path / "plant.dot").read_text() == exported["blocks/cdpr_plant"]
    assert cli.main(["diagram", paper, "--block", "winch_friction", "--out", str(tmp_path / "x.dot")]) != 0
    assert "--block: 'winch_friction'; one of cdpr_plant" in capsys.readouterr().err
