"""The package's imports (tools/import_graph.py): no cycle, every arrow downward through the
layers; and the tool finds a planted cycle and a planted upward import."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
import_graph = importlib.util.module_from_spec(spec)
spec.loader.exec_module(import_graph)


@pytest.fixture(scope="module")
def edges():
    return import_graph.graph(ROOT / "cdpr_drake")


def test_no_import_cycle(edges):
    assert import_graph.elementary_cycles(edges) == []


def test_every_import_goes_down_the_layers(edges):
    assert import_graph.violations(edges) == []
    # the arrows the layering is for
    assert "model" in edges["kinematics"] and "kinematics" not in edges["model"]
    assert "config" in edges["experiment.diagram"]
    assert not any(target.startswith("config") for name, targets in edges.items()
                   if name.startswith("systems") for target in targets)


def test_the_docs_print_the_tools_layer_table():
    assert import_graph.layer_table() in (ROOT / "docs" / "architecture.md").read_text()


def test_the_tool_finds_a_planted_cycle_and_an_upward_import(tmp_path):
    pkg = tmp_path / "cdpr_drake"
    (pkg / "systems").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "systems" / "__init__.py").write_text("")
    (pkg / "model.py").write_text("from . import kinematics\n")
    (pkg / "kinematics.py").write_text("from .model import CdprModel\n")
    (pkg / "dynamics.py").write_text("def f():\n    from .systems.plant import CdprPlant\n")
    (pkg / "systems" / "plant.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..config import Scenario\n"
        "from .. import dynamics\n")
    edges = import_graph.graph(pkg)
    assert edges["systems.plant"] == {"dynamics"}           # the TYPE_CHECKING import never runs
    assert import_graph.elementary_cycles(edges) == [["dynamics", "systems.plant"], ["kinematics", "model"]]
    assert {(a, b) for a, b, _ in import_graph.violations(edges)} == {
        ("model", "kinematics"), ("dynamics", "systems.plant")}
    assert import_graph.main([str(pkg)]) == 1
