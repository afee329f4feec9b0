#!/usr/bin/env python3
"""Prose against code, module by module: docstring and comment lines over code lines.

    python tools/comment_ratio.py [PACKAGE_DIR]       (default: cdpr_drake next to this folder)

A line is a docstring line when it belongs to the docstring of the module, a class or a
function; a comment line when it holds a comment and no code; a code line when it holds any
other token (a code line with a trailing comment counts as code). Blank lines count nowhere.
Derivations belong in docs/theory/, measurements in benchmarks/README.md: a module is within
`LIMIT` when its (docstring + comment) / code ratio is at most that. The scenario schema
(`EXEMPT`) is its fields' documentation, and a package's ``__init__`` with no code holds its
description only; both are reported and not judged. Prints one row a module, worst first;
exit status 1 when a module is over the limit.
"""

from __future__ import annotations

import ast
import dataclasses
import io
import sys
import tokenize
from pathlib import Path

#: The largest (docstring + comment lines) / code lines of a module.
LIMIT = 0.6
#: Modules (paths relative to the package) not judged: the scenario schema's field comments are
#: its documentation.
EXEMPT = ("config/scenario.py",)


@dataclasses.dataclass(frozen=True)
class Count:
    """One module's line counts."""

    path: str
    prose: int      # docstring and comment lines
    code: int

    @property
    def ratio(self) -> float:
        return self.prose / self.code if self.code else float("inf")

    @property
    def judged(self) -> bool:
        return self.path not in EXEMPT and self.code > 0


def _docstring_lines(tree: ast.Module) -> set:
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            first = node.body[0] if node.body else None
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                lines.update(range(first.lineno, first.end_lineno + 1))
    return lines


def count(source: str, path: str = "") -> Count:
    """The `Count` of one module's source text."""
    docstrings = _docstring_lines(ast.parse(source))
    comments, code = set(), set()
    layout = (tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER,
              tokenize.ENCODING)
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            comments.add(token.start[0])
        elif token.type not in layout:
            code.update(n for n in range(token.start[0], token.end[0] + 1) if n not in docstrings)
    return Count(path, len(docstrings) + len(comments - code), len(code))


def counts(root: Path) -> list:
    """The `Count` of every module below ``root``, worst ratio first."""
    found = [count(p.read_text(), p.relative_to(root).as_posix()) for p in sorted(root.rglob("*.py"))]
    return sorted(found, key=lambda c: (-c.ratio, c.path))


def over_limit(found: list) -> list:
    """The judged modules of ``found`` whose ratio exceeds `LIMIT`."""
    return [c for c in found if c.judged and c.ratio > LIMIT]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "cdpr_drake"
    found = counts(root)
    print(f"{'ratio':>6} {'prose':>6} {'code':>6}  module (limit {LIMIT})")
    for c in found:
        note = "" if c.judged else ("  (exempt)" if c.path in EXEMPT else "  (no code)")
        mark = "  OVER" if c in over_limit([c]) else ""
        print(f"{c.ratio:6.2f} {c.prose:6d} {c.code:6d}  {c.path}{note}{mark}")
    bad = over_limit(found)
    print(f"{len(bad)} of {sum(c.judged for c in found)} judged modules over {LIMIT}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
