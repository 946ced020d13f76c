"""The import graph of truckcool's top-level parts has no cycle (the layering is the pipeline's).

Every module under ``src/truckcool`` is parsed with :mod:`ast` and every import counts, the ones
inside functions too (a lazy import is still a dependency). A node is a top-level part of the
package: a subpackage (``truckcool.cycles``) or a top-level module (``truckcool.params``). The
layering follows the pipeline: ``cycles`` (cycle data and files) -> ``vehicle`` (a drive over a
cycle, drivetrain and heat loads) -> ``thermal`` -> ``control`` ... ; a lower layer never imports a
higher one, not even lazily.

Run as a script to print the adjacency list: ``python tests/test_architecture.py``.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "truckcool"


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imported_modules(path: Path, module: str) -> set[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_pkg else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            # ``from truckcool import cycles`` names a part, not an attribute of the root
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def _part(name: str, parts: set[str]) -> str | None:
    """The top-level part (``truckcool.X``) a module name belongs to, or None."""
    pieces = name.split(".")
    if pieces[0] != PACKAGE or len(pieces) < 2:
        return None
    node = f"{PACKAGE}.{pieces[1]}"
    return node if node in parts else None


def package_import_graph(src: Path = SRC) -> dict[str, set[str]]:
    """Adjacency list between truckcool's top-level parts: part -> parts it imports."""
    root = src / PACKAGE
    parts = {f"{PACKAGE}.{p.stem}" for p in root.iterdir()
             if (p.is_dir() and (p / "__init__.py").is_file())
             or (p.suffix == ".py" and p.name != "__init__.py")}
    graph: dict[str, set[str]] = {p: set() for p in parts}
    for path in sorted(root.rglob("*.py")):
        module = _module_name(path, src)
        here = _part(module, parts)
        if here is None:  # the package root's __init__
            continue
        for name in _imported_modules(path, module):
            there = _part(name, parts)
            if there is not None and there != here:
                graph[here].add(there)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a closed path ``[a, b, ..., a]``, or None."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_graph_sees_lazy_and_relative_imports(tmp_path):
    pkg = tmp_path / PACKAGE
    for sub in ("a", "b", "c"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "m.py").write_text("def f():\n    from truckcool.b.x import y\n")
    (pkg / "b" / "__init__.py").write_text("from ..c import z\n")
    (pkg / "c" / "n.py").write_text("import truckcool.a.m\nfrom . import n\n")
    graph = package_import_graph(tmp_path)
    assert graph == {"truckcool.a": {"truckcool.b"}, "truckcool.b": {"truckcool.c"},
                     "truckcool.c": {"truckcool.a"}}
    assert find_cycle(graph) == ["truckcool.a", "truckcool.b", "truckcool.c", "truckcool.a"]


def test_no_cycle_between_top_level_parts():
    graph = package_import_graph()
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_cycles_is_below_vehicle():
    graph = package_import_graph()
    assert "truckcool.vehicle" not in graph["truckcool.cycles"]


def format_graph(graph: dict[str, set[str]]) -> str:
    """The adjacency list, one part per line."""
    return "\n".join(f"{p.removeprefix(PACKAGE + '.')}: "
                     f"{', '.join(sorted(q.removeprefix(PACKAGE + '.') for q in graph[p])) or '-'}"
                     for p in sorted(graph))


if __name__ == "__main__":
    g = package_import_graph()
    print(format_graph(g))
    print("cycle:", find_cycle(g))
