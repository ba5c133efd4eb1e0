"""The layout tells the architecture: no import cycle among the core's Rust modules (their
``use crate::...`` lines and inline ``crate::`` paths, plus calls of inherent methods that
another module's ``impl`` block defines) nor among the Python package's modules (every
import, also inside functions, except ``if TYPE_CHECKING:`` blocks)."""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
from pathlib import Path

import pytest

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


def _rust_modules(src: Path) -> dict[str, str]:
    """Module path (``dynamics::mass``) -> its code without comments and unit-test modules
    (lib.rs left out)."""
    modules: dict[str, str] = {}
    for f in src.rglob("*.rs"):
        parts = list(f.relative_to(src).with_suffix("").parts)
        if parts[-1] == "mod":
            parts = parts[:-1]
        if parts == ["lib"]:
            continue
        code = "\n".join(ln.split("//", 1)[0] for ln in f.read_text().splitlines())
        # Unit tests (``#[cfg(test)] mod tests { ... }``) build models to test; not layering.
        while m := re.search(r"#\[cfg\(test\)\]\s*(?:pub(?:\([\w:]+\))?\s+)?mod\s+\w+\s*\{", code):
            code = code[: m.start()] + code[m.end() + len(_block(code, m.end() - 1)) + 1 :]
        modules["::".join(parts)] = code
    return modules


def _block(code: str, open_brace: int) -> str:
    """The text between the brace at ``open_brace`` and its match."""
    depth = 0
    for k in range(open_brace, len(code)):
        depth += {"{": 1, "}": -1}.get(code[k], 0)
        if depth == 0:
            return code[open_brace + 1 : k]
    return code[open_brace + 1 :]


def rust_methods(modules: dict[str, str]) -> dict[tuple[str, str], set[str]]:
    """``(Type, method)`` -> the modules whose inherent ``impl Type { ... }`` blocks define it
    (trait impls left out: a trait call resolves through the trait's module, a ``use``)."""
    methods: dict[tuple[str, str], set[str]] = {}
    for name, code in modules.items():
        for m in re.finditer(r"\bimpl(?:\s*<[^>{]*>)?\s+(\w+)(?:<[^>{]*>)?\s*\{", code):
            for fn in re.findall(r"\bfn\s+(\w+)", _block(code, m.end() - 1)):
                methods.setdefault((m.group(1), fn), set()).add(name)
    return methods


def _unit(a: str, b: str) -> bool:
    """A module, its submodules and its parent are one unit."""
    return a == b or a.startswith(b + "::") or b.startswith(a + "::")


def rust_graph(src: Path) -> dict[str, set[str]]:
    """Module -> the modules it depends on: ``use crate::`` and inline ``crate::`` paths, and
    calls of inherent methods defined in another module's ``impl`` block (an ``impl Model``
    spread over modules hides such edges from the ``use`` lines): ``Type::f(`` resolves
    through the type, ``.f(`` by name when exactly one module defines an inherent ``f`` of a
    type the caller names."""
    modules = _rust_modules(src)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, code in modules.items():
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
            if target is not None and not _unit(target, name):
                graph[name].add(target)
    methods = rust_methods(modules)
    for name, code in modules.items():
        targets: set[str] = set()
        for ty, fn in re.findall(r"\b([A-Z]\w*)::(\w+)\s*[(:<]", code):
            targets |= methods.get((ty, fn), set())
        # A method call ``.f(`` on a type the module names (``Model``, not a ``Vec`` whose
        # ``len`` shares its name with some type's inherent ``len``).
        by_name: dict[str, set[str]] = {}
        for (ty, fn), defs in methods.items():
            if re.search(rf"\b{ty}\b", code):
                by_name.setdefault(fn, set()).update(defs)
        for fn in re.findall(r"\.(\w+)\s*(?:::<[^>]*>)?\(", code):
            if len(by_name.get(fn, ())) == 1:
                targets |= by_name[fn]
        graph[name] |= {t for t in targets if not _unit(t, name)}
    return graph


def test_rust_graph_sees_a_cycle_through_an_impl_spread_over_modules(tmp_path: Path) -> None:
    """No ``use`` line closes the cycle: ``Model::new`` (in a) calls ``find_home``, defined by
    b's ``impl Model``, and b uses a."""
    (tmp_path / "lib.rs").write_text("pub mod a;\npub mod b;\n")
    (tmp_path / "a.rs").write_text(
        "pub struct Model { x: f64 }\n"
        "impl Model {\n    pub fn new() -> Model {\n        let m = Model { x: 0.0 };\n"
        "        m.find_home();\n        m\n    }\n}\n"
    )
    (tmp_path / "b.rs").write_text(
        "use crate::a::Model;\n"
        "impl Model {\n    pub(crate) fn find_home(&self) -> f64 { self.x }\n}\n"
    )
    graph = rust_graph(tmp_path)
    assert graph == {"a": {"b"}, "b": {"a"}}
    assert _cycle(graph) == ["a", "b", "a"]
    # A call through the type's path counts too; a trait method of the same name does not.
    (tmp_path / "a.rs").write_text(
        "pub struct Model;\npub trait Home { fn find_home(&self); }\n"
        "impl Home for Model { fn find_home(&self) {} }\n"
        "pub fn build() { Model::find_home(&Model); }\n"
    )
    assert rust_graph(tmp_path) == {"a": {"b"}, "b": {"a"}}
    (tmp_path / "a.rs").write_text("pub struct Model;\n")
    assert _cycle(rust_graph(tmp_path)) is None


def test_rust_graph_finds_the_old_kinematics_config_cycle(tmp_path: Path) -> None:
    """On 279b0e0 (before model.rs) ``Model::new`` in kinematics.rs called ``find_home`` of
    config.rs, which uses kinematics: the check must fail on that tree."""
    git = shutil.which("git")
    old = "279b0e0"
    if (
        git is None
        or subprocess.run(
            [git, "-C", str(ROOT), "cat-file", "-e", old], capture_output=True
        ).returncode
    ):
        pytest.skip(f"git history with {old} not available")
    files = subprocess.run(
        [git, "-C", str(ROOT), "ls-tree", "-r", "--name-only", old, "crates/schoenflies/src"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    for f in files:
        out = tmp_path / Path(f).relative_to("crates/schoenflies/src")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(
            subprocess.run(
                [git, "-C", str(ROOT), "show", f"{old}:{f}"], capture_output=True, check=True
            ).stdout
        )
    graph = rust_graph(tmp_path)
    assert "config" in graph["kinematics"] and "kinematics" in graph["config"]
    assert _cycle(graph) is not None


def test_core_modules_have_no_import_cycle() -> None:
    graph = rust_graph(ROOT / "crates" / "schoenflies" / "src")
    assert {"params", "platform", "kinematics", "mode", "error"} <= set(graph)
    assert "mode" in graph["kinematics"] and "platform" in graph["kinematics"]
    # Construction sits above what it uses: model -> config (find_home calls usable) -> kinematics.
    assert {"config", "kinematics"} <= graph["model"] and "kinematics" in graph["config"]
    assert not any("model" in deps for deps in graph.values())
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph) or [])}"


def python_graph(pkg: Path) -> dict[str, set[str]]:
    """Modules of the package (``trajectory.check``, ...; the top ``__init__`` left out, a
    subpackage's ``__init__`` is the subpackage) and what each imports of the others:
    relative imports, absolute ones of the package itself (``from schoenflies.x import y``,
    ``import schoenflies.x``), at any depth (inside functions too)."""
    top = pkg.name

    def name_of(f: Path) -> str:
        parts = list(f.relative_to(pkg).with_suffix("").parts)
        return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)

    files = {name_of(f): f for f in pkg.rglob("*.py")}
    graph: dict[str, set[str]] = {n: set() for n in files if n}

    def add(name: str, target: str) -> None:
        while target and target not in graph:
            target = target.rpartition(".")[0]
        if target and target != name:
            graph[name].add(target)
        # Importing ``a.b`` runs ``a/__init__`` first: an edge to every enclosing package
        # the importer is not itself inside.
        parts = target.split(".")
        for k in range(1, len(parts)):
            pkg_name = ".".join(parts[:k])
            inside = name == pkg_name or name.startswith(pkg_name + ".")
            if pkg_name in graph and not inside:
                graph[name].add(pkg_name)

    def own(dotted: str) -> list[str] | None:
        """``schoenflies.a.b`` -> ``["a", "b"]``; None for another package."""
        parts = dotted.split(".")
        return parts[1:] if parts[0] == top else None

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
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                for alias in node.names:
                    rest = own(alias.name)
                    if rest:
                        add(name, ".".join(rest))
                continue
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level == 0:
                rest = own(node.module or "")
                if rest is None:
                    continue
                base = rest
            else:
                base = here[: len(here) - (node.level - 1)]
                base = [*base, *node.module.split(".")] if node.module else base
            if base:
                add(name, ".".join(base))
            # ``from .pkg import mod``: the names that are modules are edges of their own.
            for alias in node.names:
                sub = ".".join([*base, alias.name])
                if sub in graph:
                    add(name, sub)
    return graph


def test_python_graph_sees_every_kind_of_self_import(tmp_path: Path) -> None:
    """A synthetic package: a cycle closed only by a function-level absolute self-import is
    found, and so is one through ``import pkg.mod``; without them there is none."""
    pkg = tmp_path / "pkgx"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .sub import c\nimport numpy\n")
    (pkg / "sub" / "c.py").write_text("def f():\n    from .. import b\n")
    (pkg / "b.py").write_text("X = 1\n")
    graph = python_graph(pkg)
    assert graph["a"] == {"sub", "sub.c"} and graph["sub.c"] == {"b"}
    assert _cycle(graph) is None
    (pkg / "b.py").write_text("def g():\n    from pkgx.a import f\n    return f\n")
    graph = python_graph(pkg)
    assert "a" in graph["b"]
    assert _cycle(graph) == ["a", "sub.c", "b", "a"]
    (pkg / "b.py").write_text("def g():\n    import pkgx.a\n")
    assert _cycle(python_graph(pkg)) == ["a", "sub.c", "b", "a"]
    (pkg / "b.py").write_text("import pkgxy.a\nfrom pkgxy import a\n")  # another package
    assert _cycle(python_graph(pkg)) is None


def test_python_modules_have_no_import_cycle() -> None:
    graph = python_graph(ROOT / "python" / "schoenflies")
    assert "robot" in graph and "params" in graph["robot"]
    assert "trajectory.container" in graph["trajectory.cycle"]
    # simulation imports identify.logs, so it runs identify/__init__ too.
    assert "identify" in graph["simulation"]
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph) or [])}"


def test_the_version_is_one_number_everywhere():
    """The workspace version (Cargo.toml) is the package's and the one the install commands
    of docs/realtime.md write into the pkg-config file (bumped together, never stale)."""
    import tomllib

    import schoenflies as sf

    version = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["version"]
    assert sf.__version__ == version
    assert f'-e "s|@VERSION@|{version}|"' in (ROOT / "docs" / "realtime.md").read_text()
