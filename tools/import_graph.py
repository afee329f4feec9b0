"""The package's import graph: its cycles and the imports that go against the layers.

    python tools/import_graph.py [PACKAGE_DIR]        (default: cdpr_drake next to this folder)

Reads every module's imports (at the top and inside functions; not those under
``if TYPE_CHECKING:``, which never run) with `ast`, keeps those between the package's own
modules, and prints the elementary cycles of that graph and each import that `LAYERS` does not
allow. Exit status 1 when there is either.

The layers, bottom up, are `LAYERS` (a module may import its own layer and those `ALLOWED`
lists for it). `docs/architecture.md` prints the same table (`layer_table()`;
tests/test_import_graph.py fails when the two differ).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

#: layer -> (the modules in it, what they are). A name ending in ".*": every module of that
#: subpackage.
LAYERS = {
    "kernels": (("layouts", "_cache", "_kernels", "_composite_kernels"),
                "the compiled per-sample math, its cache guard, the rows of every stacked vector"),
    "model": (("model",), "the robot's data (`CdprModel`)"),
    "math": (("kinematics", "dynamics", "trajectory", "payload", "projection", "prediction_error",
              "vibration", "active_damping", "workspace", "stretch", "tension", "tension.*", "truth", "truth.*",
              "planning", "planning.*"),
             "the paper's equations, the tension distribution, the plant's truth models and "
             "the path planner's constraints (no Drake systems)"),
    "results": (("results", "results.*"), "metrics of logs, figures, results files, Table I, DOT files"),
    "systems": (("systems", "systems.*"), "the Drake blocks, one a file"),
    "config": (("config", "config.*"), "the scenario: schema, loading, validation, faults, sweeps"),
    "experiment": (("experiment", "experiment.*"),
                   "scenario -> blocks -> diagram -> simulation, sweeps, a user's controller module, "
                   "the 3-D replay"),
    "studies": (("studies", "studies.*"), "long experiments over many runs with typed study files"),
    "interface": (("", "cli"), "the command line and the package's public names"),
}
#: layer -> the other layers its modules may import.
ALLOWED = {
    "kernels": (),
    "model": ("kernels",),
    "math": ("model", "kernels"),
    "results": ("math", "model", "kernels"),
    "systems": ("math", "model", "kernels"),
    "config": ("math", "model"),
    "experiment": ("config", "systems", "results", "math", "model", "kernels"),
    "studies": ("experiment", "config", "systems", "results", "math", "model", "kernels"),
    "interface": ("studies", "experiment", "config", "systems", "results", "math", "model", "kernels"),
}


def layer_table() -> str:
    """`LAYERS` and `ALLOWED` as the Markdown table of docs/architecture.md, top layer first."""
    def names(members):
        shown = [m for m in members if f"{m}.*" not in members]      # a package: its folder
        return ", ".join("`__init__`" if not m else f"`{m.replace('.*', '/')}`" for m in shown)
    rows = ["| layer | modules | what | may import |", "|---|---|---|---|"]
    for layer in reversed(list(LAYERS)):
        members, what = LAYERS[layer]
        rows.append(f"| {layer} | {names(members)} | {what} | {', '.join(ALLOWED[layer]) or 'nothing of the package'} |")
    return "\n".join(rows) + "\n"

def module_names(root: Path) -> dict:
    """Dotted module name relative to the package ("" for its __init__) -> file."""
    names = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """The Import and ImportFrom nodes that run (not under ``if TYPE_CHECKING:``)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(name: str, path: Path, modules: dict, package: str) -> set:
    """The package's modules that module ``name`` imports."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if name else []
    base = here if is_package else here[:-1]
    found = set()

    def add(dotted: str, member: str | None = None):
        if member is not None and (f"{dotted}.{member}" if dotted else member) in modules:
            found.add(f"{dotted}.{member}" if dotted else member)
        elif dotted in modules:
            found.add(dotted)

    for node in _imports(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == package or alias.name.startswith(package + "."):
                    add(alias.name[len(package) + 1:])
            continue
        if node.level:
            anchor = base[:len(base) - (node.level - 1)] if node.level > 1 else base
            dotted = ".".join(anchor + (node.module.split(".") if node.module else []))
        elif node.module and (node.module == package or node.module.startswith(package + ".")):
            dotted = node.module[len(package) + 1:]
        else:
            continue
        for alias in node.names:
            add(dotted, alias.name)
    found.discard(name)
    return found


def graph(root: Path) -> dict:
    """module -> the set of the package's modules it imports."""
    modules = module_names(root)
    return {name: imports_of(name, path, modules, root.name) for name, path in modules.items()}


def elementary_cycles(edges: dict) -> list:
    """Every elementary cycle of the directed graph ``edges`` (each once, starting at its
    smallest module), by depth-first search from each module over larger ones only."""
    cycles = []
    for start in sorted(edges):
        stack = [(start, iter(sorted(edges[start])))]
        path, on_path = [start], {start}
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                on_path.discard(path.pop())
                continue
            if child == start:
                cycles.append(list(path))
            elif child > start and child not in on_path and child in edges:
                path.append(child)
                on_path.add(child)
                stack.append((child, iter(sorted(edges[child]))))
    return cycles


def layer_of(name: str) -> str | None:
    for layer, (members, _) in LAYERS.items():
        for member in members:
            if name == member or (member.endswith(".*") and name.startswith(member[:-1])):
                return layer
    return None


def violations(edges: dict) -> list:
    """(importer, imported, why) of every import the layers do not allow."""
    bad = []
    for importer, imported in sorted((a, b) for a, targets in edges.items() for b in targets):
        upper, lower = layer_of(importer), layer_of(imported)
        if upper is None or lower is None:
            missing = importer if upper is None else imported
            bad.append((importer, imported, f"{missing or '__init__'} is in no layer (tools/import_graph.py LAYERS)"))
        elif upper != lower and lower not in ALLOWED[upper]:
            bad.append((importer, imported, f"{upper} may not import {lower}"))
    return bad


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "cdpr_drake"
    edges = graph(root)
    cycles = elementary_cycles(edges)
    bad = violations(edges)
    label = lambda name: f"{root.name}.{name}" if name else root.name  # noqa: E731
    print(f"{len(edges)} modules, {sum(map(len, edges.values()))} imports between them")
    print(f"{len(cycles)} import cycles")
    for cycle in cycles:
        print("  " + " -> ".join(label(n) for n in cycle + cycle[:1]))
    print(f"{len(bad)} imports against the layers")
    for importer, imported, why in bad:
        print(f"  {label(importer)} -> {label(imported)}: {why}")
    return 1 if cycles or bad else 0


if __name__ == "__main__":
    sys.exit(main())
