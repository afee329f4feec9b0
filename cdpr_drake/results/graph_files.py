"""Graph files of a Drake diagram: the DOT text written at once, SVG/PNG/PDF through Graphviz's
``dot`` program, rendered in a separate process while the caller goes on."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from . import report


class GraphError(Exception):
    """An unknown graph format or a failed Graphviz run: one line (exit code 2)."""


#: Graph formats `render_graph` writes (DOT always; the others through Graphviz's `dot`).
GRAPH_FORMATS = (".dot", ".svg", ".png", ".pdf")


class GraphRender:
    """Writes ``out`` (.dot, .svg, .png or .pdf) and the .dot beside it. The .dot at once; the
    other formats through Graphviz's ``dot``, started at once as a separate process (so a
    results folder's SVG renders while the logs and plots are written) and collected by
    `finish`. An SVG records the hash of its DOT (`report.svg_with_source`)."""

    def __init__(self, dot_text: str, out: Path):
        out = Path(out)
        if out.suffix not in GRAPH_FORMATS:
            raise GraphError(f"--out {str(out)!r}: unknown graph format {out.suffix or '(none)'!r}; "
                             f"one of {', '.join(GRAPH_FORMATS)}")
        self.dot_text, self.out, self.process = dot_text, out, None
        report.write_atomic(out.with_suffix(".dot"), dot_text)
        self.missing = out.suffix != ".dot" and shutil.which("dot") is None
        if out.suffix != ".dot" and not self.missing:
            self.process = subprocess.Popen(["dot", f"-T{out.suffix[1:]}"], stdin=subprocess.PIPE,
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    def finish(self) -> str:
        """Waits for Graphviz and writes its output; returns what was written, for the user.
        Raises `GraphvizMissing` when ``dot`` is needed and not installed, `GraphError` when it fails."""
        out = self.out
        if self.missing:
            raise GraphvizMissing(
                f"wrote {out.with_suffix('.dot')} but not {out.name}: {out.suffix} needs Graphviz's "
                "`dot` program, not found (Debian/Ubuntu: apt-get install graphviz; macOS: brew "
                "install graphviz)")
        if self.process is None:
            return f"wrote {out}"
        stdout, stderr = self.process.communicate(self.dot_text.encode())
        if self.process.returncode != 0:
            raise GraphError(f"Graphviz `dot -T{out.suffix[1:]}` failed: "
                             f"{' '.join(stderr.decode(errors='replace').split())[:300]}")
        rendered = report.svg_with_source(stdout, self.dot_text) if out.suffix == ".svg" else stdout
        report.write_atomic(out, rendered)
        return f"wrote {out} and {out.with_suffix('.dot')}"


class GraphvizMissing(Exception):
    """A graph format other than DOT was asked for and Graphviz's ``dot`` is not installed."""


def render_graph(dot_text: str, out: Path) -> str:
    """`GraphRender` of ``dot_text`` to ``out``, waited for."""
    return GraphRender(dot_text, out).finish()
