"""The layout tells the architecture: no import cycle among the core's Rust modules (their
``use crate::...`` lines and inline ``crate::`` paths) nor among the Python package's modules
(every import, also inside functions, except ``if TYPE_CHECKING:`` blocks)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).parents[1]


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of a directed graph as a list of nodes, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return [*stack[stack.index(m) :], m]
            if m not in state and (c := visit(m)):
                return c
        state[n] = 2
        stack.pop()
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_cycle_finder_finds_a_cycle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def rust_graph(src: Path) -> dict[str, set[str]]:
    modules: dict[str, Path] = {}
    for f in src.rglob("*.rs"):
        rel = f.relative_to(src).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "mod":
            parts = parts[:-1]
        if parts == ["lib"]:
            continue
        modules["::".join(parts)] = f
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, f in modules.items():
        code = "\n".join(ln.split("//", 1)[0] for ln in f.read_text().splitlines())  # drop comments
        paths: list[str] = []
        for stmt in re.findall(r"\buse\s+crate::([^;]+);", code):
            stmt = re.sub(r"\s+", "", stmt)
            head, _, group = stmt.partition("{")
            if group:
                paths += [head + p for p in group.rstrip("}").split(",") if p]
            else:
                paths.append(stmt)
        paths += re.findall(r"(?<!use )\bcrate::((?:\w+::)*\w+)", code)
        for p in paths:
            segs = p.split("::")
            prefixes = ("::".join(segs[:k]) for k in range(len(segs), 0, -1))
            target = next((t for t in prefixes if t in modules), None)
            # A module, its submodules and its parent are one unit.
            if target is None or target == name:
                continue
            if target.startswith(name + "::") or name.startswith(target + "::"):
                continue
            graph[name].add(target)
    return graph


def test_core_modules_have_no_import_cycle() -> None:
    graph = rust_graph(ROOT / "crates" / "schoenflies" / "src")
    assert {"params", "platform", "kinematics", "mode", "error"} <= set(graph)
    assert "mode" in graph["kinematics"] and "platform" in graph["kinematics"]
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph) or [])}"


def python_graph(pkg: Path) -> dict[str, set[str]]:
    """Modules of the package (``trajectory.check``, ...; the top ``__init__`` left out, a
    subpackage's ``__init__`` is the subpackage) and what each imports of the others."""

    def name_of(f: Path) -> str:
        parts = list(f.relative_to(pkg).with_suffix("").parts)
        return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)

    files = {name_of(f): f for f in pkg.rglob("*.py")}
    graph: dict[str, set[str]] = {n: set() for n in files if n}
    for name, f in files.items():
        if not name:
            continue
        tree = ast.parse(f.read_text())
        skip: set[int] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                skip |= {id(n) for b in node.body for n in ast.walk(b)}
        here = name.split(".") if f.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(tree):
            if id(node) in skip or not isinstance(node, ast.ImportFrom) or node.level == 0:
                continue
            base = here[: len(here) - (node.level - 1)]
            mods = [node.module] if node.module else [a.name for a in node.names]
            for m in mods:
                target = ".".join([*base, *m.split(".")])
                while target and target not in graph:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
                # Importing ``a.b`` runs ``a/__init__`` first: an edge to every enclosing
                # package the importer is not itself inside.
                parts = target.split(".")
                for k in range(1, len(parts)):
                    pkg_name = ".".join(parts[:k])
                    inside = name == pkg_name or name.startswith(pkg_name + ".")
                    if pkg_name in graph and not inside:
                        graph[name].add(pkg_name)
    return graph


def test_python_modules_have_no_import_cycle() -> None:
    graph = python_graph(ROOT / "python" / "schoenflies")
    assert "robot" in graph and "params" in graph["robot"]
    assert "trajectory.container" in graph["trajectory.cycle"]
    # simulation imports identify.logs, so it runs identify/__init__ too.
    assert "identify" in graph["simulation"]
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph) or [])}"
