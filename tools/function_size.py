#!/usr/bin/env python3
"""Function sizes, module by module: lines and parameters of every function of the package.

    python tools/function_size.py [PACKAGE_DIR]       (default: cdpr_drake next to this folder)

A function's lines run from its ``def`` to its last line (docstring and decorators' lines after
the ``def`` included); its parameters are the positional, keyword-only and ``*``/``**`` ones,
``self`` and ``cls`` not counted. A compiled kernel (decorated with ``_jit`` or a numba
decorator) may be longer than `MAX_LINES` (one fused loop a kernel, `_kernels`); no function may
take more than `MAX_PARAMETERS` (arguments that travel together are grouped, `layouts`). Prints
the longest functions and those with most parameters; exit status 1 when one is over.
"""

from __future__ import annotations

import ast
import dataclasses
import sys
from pathlib import Path

#: The most lines of a function outside the compiled kernels.
MAX_LINES = 60
#: The most parameters of any function.
MAX_PARAMETERS = 12


@dataclasses.dataclass(frozen=True)
class Function:
    """One function's size."""

    where: str          # path:line
    name: str
    lines: int
    parameters: int
    compiled: bool

    @property
    def over(self) -> bool:
        return self.parameters > MAX_PARAMETERS or (self.lines > MAX_LINES and not self.compiled)


def _parameters(args: ast.arguments) -> int:
    names = [a.arg for a in args.posonlyargs + args.args + args.kwonlyargs]
    n = len(names) + (args.vararg is not None) + (args.kwarg is not None)
    return n - (1 if names and names[0] in ("self", "cls") else 0)


def _compiled(node) -> bool:
    return any("jit" in ast.unparse(d) for d in node.decorator_list)


def functions(source: str, path: str) -> list:
    """The `Function` of every (nested too) function of the module text ``source``."""
    return [Function(f"{path}:{node.lineno}", node.name, node.end_lineno - node.lineno + 1,
                     _parameters(node.args), _compiled(node))
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]


def package_functions(root: Path) -> list:
    """Every function of the modules below ``root`` (paths relative to it)."""
    return [f for path in sorted(Path(root).rglob("*.py"))
            for f in functions(path.read_text(), str(path.relative_to(root)))]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "cdpr_drake"
    found = package_functions(root)
    print(f"longest outside the compiled kernels (limit {MAX_LINES} lines):")
    for f in sorted((f for f in found if not f.compiled), key=lambda f: -f.lines)[:5]:
        print(f"  {f.lines:4d} lines  {f.where} {f.name}")
    print(f"most parameters (limit {MAX_PARAMETERS}):")
    for f in sorted(found, key=lambda f: -f.parameters)[:5]:
        print(f"  {f.parameters:4d} params {f.where} {f.name}{' (compiled)' if f.compiled else ''}")
    bad = [f for f in found if f.over]
    for f in bad:
        print(f"OVER: {f.where} {f.name}: {f.lines} lines, {f.parameters} parameters")
    print(f"{len(bad)} of {len(found)} functions over")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
