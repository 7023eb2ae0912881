"""The package drawn from its own imports (issue 35): which module imports which, the
layers the subpackages stand in, and the two rules the drawing must keep: no import
circle, no arrow up a layer.

Run ``python3 tests/import_graph.py`` to print the drawing (docs/architecture.md is that
output; tests/test_imports.py checks it is current).
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "ancf_opt"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("core",),
    ("element", "targets"),
    ("loads",),
    ("model",),
    ("statics",),
    ("contact", "friction"),
    ("inverse",),
    ("scene",),
    ("output",),
    ("study", "validation", "calibration"),
    ("bench",),
    ("cli",),
)
"""The subpackages from the ground floor up; a module may import its own package and
the floors below, never a floor above or a neighbour on its own floor."""


@dataclass(frozen=True)
class Arrow:
    """``source`` imports ``target`` (dotted module names) at ``line``; ``module_level``:
    at import time (TYPE_CHECKING blocks included), not inside a function."""

    source: str
    target: str
    line: int
    module_level: bool


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted name -> file of every module of ``package`` (a package is its __init__)."""
    found = {}
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package.parent).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def _module_level_nodes(tree: ast.Module) -> set[int]:
    """ids of the import statements that run at import time: the module body and the
    bodies of its if / try blocks (TYPE_CHECKING included)."""
    ids, stack = set(), list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.If, ast.Try)):
            stack += node.body + node.orelse + getattr(node, "finalbody", [])
            stack += [n for h in getattr(node, "handlers", []) for n in h.body]
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            ids.add(id(node))
    return ids


def arrows(package: Path = PACKAGE) -> list[Arrow]:
    """Every import of one module of ``package`` by another. ``from P import x`` is an
    arrow to the module P.x where x is a submodule, else to P."""
    known = modules(package)
    root = package.name
    found = []
    for name, path in known.items():
        tree = ast.parse(path.read_text())
        at_import = _module_level_nodes(tree)
        base = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.ImportFrom):
                parts = base.split(".")
                if node.level:
                    parts = parts[:len(parts) - node.level + 1]
                    origin = ".".join(parts + ([node.module] if node.module else []))
                else:
                    origin = node.module or ""
                for alias in node.names:
                    sub = f"{origin}.{alias.name}"
                    targets.append(sub if sub in known else origin)
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for target in targets:
                if (target == root or target.startswith(root + ".")) and target != name:
                    if target not in known:
                        raise ValueError(f"{name}:{node.lineno}: imports {target}, "
                                         "which is no module of the package")
                    found.append(Arrow(name, target, node.lineno, id(node) in at_import))
    return sorted(set(found), key=lambda a: (a.source, a.target, a.line))


def circles(found: list[Arrow]) -> list[list[str]]:
    """The import circles among module-level arrows: every strongly connected set of
    more than one module (Tarjan), each sorted."""
    graph: dict[str, set[str]] = {}
    for a in found:
        if a.module_level:
            graph.setdefault(a.source, set()).add(a.target)
            graph.setdefault(a.target, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def package_of(module: str) -> str | None:
    """The subpackage a module belongs to (its first name below the root), None for the
    root's __init__."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def floor(package: str, layers=LAYERS) -> int:
    """The floor (0 = ground) of a subpackage; KeyError for one no floor names."""
    for level, names in enumerate(layers):
        if package in names:
            return level
    raise KeyError(package)


def upward(found: list[Arrow], layers=LAYERS) -> list[Arrow]:
    """Arrows to a higher floor or to a neighbour on the same floor (function-level
    imports included: a lazy import up a layer is the same dependency)."""
    bad = []
    for a in found:
        source, target = package_of(a.source), package_of(a.target)
        if source is None or target is None or source == target:
            continue
        if floor(target, layers) >= floor(source, layers):
            bad.append(a)
    return bad


def drawing(package: Path = PACKAGE) -> str:
    """The markdown page: per floor, its packages, their modules and what they import."""
    known = modules(package)
    found = arrows(package)
    uses: dict[str, dict[str, int]] = {}
    for a in found:
        source, target = package_of(a.source), package_of(a.target)
        if source and target and source != target:
            uses.setdefault(source, {}).setdefault(target, 0)
            uses[source][target] += 1
    lines = ["# The package drawn from its imports", "",
             "Generated by `python3 tests/import_graph.py > docs/architecture.md` from the "
             "import statements of `ancf_opt/` (module level, TYPE_CHECKING blocks and "
             "imports inside functions included); `tests/test_imports.py` fails on an "
             "import circle, on an arrow up a floor or to a neighbour on the same floor, "
             "and when this page is stale.", "",
             f"{len(known)} modules, {len(found)} arrows "
             f"({sum(a.module_level for a in found)} at import time), "
             f"{len(circles(found))} circles, {len(upward(found))} arrows up a floor.", "",
             "Floors from the top down; a package may import the floors below it (the "
             "counts are its arrows into each).", "",
             "| floor | package | modules | imports from (arrows) |",
             "|---|---|---|---|"]
    for level in reversed(range(len(LAYERS))):
        for name in LAYERS[level]:
            members = sorted(m.rpartition(".")[2] for m in known
                             if package_of(m) == name and m != f"{package.name}.{name}")
            into = ", ".join(f"{t} ({n})" for t, n in
                             sorted(uses.get(name, {}).items(), key=lambda kv: -floor(kv[0])))
            lines.append(f"| {level} | `{name}` | {', '.join(members)} | {into or '-'} |")
    lines += ["", "What each package owns is the first paragraph of its `__init__.py`."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(drawing(), end="")
