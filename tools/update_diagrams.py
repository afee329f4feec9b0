#!/usr/bin/env python3
"""Regenerates diagrams/ (`make diagrams`): NAME.dot and NAME.svg, the top level of the paper
scenario's diagram with each shipped controller (pd, feedforward, adaptive, composite), and
blocks/BLOCK.dot and .svg, the inside of each block; tests/test_diagrams.py fails when they
are stale. A developer's command, not the user's: it rewrites files of the checkout.

    python tools/update_diagrams.py
"""

from __future__ import annotations

import sys

from cdpr_drake import cli


def main() -> int:
    missing = None
    for name, dot_text in cli.shipped_diagrams().items():
        (cli.DIAGRAMS_DIR / name).parent.mkdir(parents=True, exist_ok=True)
        try:
            print(cli.render_graph(dot_text, cli.DIAGRAMS_DIR / f"{name}.svg"))
        except cli.GraphvizMissing as e:
            missing = e
            print(f"wrote {cli.DIAGRAMS_DIR / name}.dot")
    if missing is not None:
        print(f"update_diagrams: the SVGs in diagrams/ were not updated: {missing}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
