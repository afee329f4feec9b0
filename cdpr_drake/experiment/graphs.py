"""Graphs of a built diagram that a person can read: the paper's blocks at the top level (Drake's
`GetGraphvizString(max_depth=1)`: named ports, no plumbing), and the inside of each block that is
a Diagram as a graph of its own; class names without their module path, ids and edge order
normalised (`report.normalize_dot`), so that the same code always exports the same text."""

from __future__ import annotations

import re

from pydrake.systems.framework import Diagram

from ..results import report

_MODULE_PATH = re.compile(r"\b(?:cdpr_drake|pydrake)\.(?:\w+\.)*(?=\w)")


def _readable(dot_text: str) -> str:
    return report.normalize_dot(_MODULE_PATH.sub("", dot_text))


#: The top level's largest drawing [in]: Graphviz scales a wider graph down to it (a laptop
#: screen's width at ~12 px text).
TOP_LEVEL_SIZE = "16,8"


def top_level_dot(diagram: Diagram) -> str:
    """The diagram's blocks and their connections, one level deep."""
    return _readable(diagram.GetGraphvizString(max_depth=1)).replace(
        "digraph _1 {\n", f'digraph _1 {{\nsize="{TOP_LEVEL_SIZE}"\n', 1)


def block_dots(diagram: Diagram) -> dict:
    """{block name: the graph of its inside} for each block of ``diagram`` that is a Diagram."""
    return {system.get_name(): _readable(system.GetGraphvizString())
            for system in diagram.GetSystems() if isinstance(system, Diagram)}
