"""The shape of the code drawn from its imports: the library (``pipeline/``)
never imports the application (``stages/``), and no ``pipeline`` module
imports itself back through others.

Every module under ``pipeline/`` and ``stages/`` is parsed with :mod:`ast`
(nothing is imported). An edge A -> B is an import written in A:
``import B``, ``from B import name`` (B, or B.name where that is a module),
relative imports resolved, and ``importlib.import_module("B")`` /
``__import__("B")`` with a literal name. The implicit import of a parent
package (``import a.b`` runs ``a/__init__``) is not an edge: that is how
packages work, not a dependency someone wrote.

Two graphs: *module-level* imports (run when the module is imported,
``if TYPE_CHECKING:`` blocks excluded: they never run) and *all* imports,
also those inside functions. A loop made only of function-local imports does
not fail at import time, but it is still two modules that need each other;
both graphs must be free of loops.
"""

from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pipeline", "stages")


# -- the graph ------------------------------------------------------------------
def module_files(root: Path, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under the packages."""
    out: dict[str, Path] = {}
    for pkg in packages:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _walk(node: ast.AST, local: bool):
    """(import node, is it inside a function) for every import under node,
    skipping ``if TYPE_CHECKING:`` bodies."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and _is_type_checking(child.test):
            for n in child.orelse:
                yield from _walk_one(n, local)
            continue
        yield from _walk_one(child, local)


def _walk_one(node: ast.AST, local: bool):
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        yield node, local
    elif isinstance(node, ast.Call):
        yield node, local
    inner = local or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
    if isinstance(node, ast.If) and _is_type_checking(node.test):
        for n in node.orelse:
            yield from _walk_one(n, inner)
        return
    yield from _walk(node, inner)


def _dynamic_target(call: ast.Call) -> str | None:
    """The literal module name of ``importlib.import_module("x")`` /
    ``import_module("x")`` / ``__import__("x")``."""
    f = call.func
    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
    if name not in ("import_module", "__import__") or not call.args:
        return None
    a = call.args[0]
    return a.value if isinstance(a, ast.Constant) and isinstance(a.value, str) else None


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> list[tuple[str, bool]]:
    """(imported module, inside a function?) for every import written in
    module ``name`` (file ``path``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]   # the package a relative import starts from
    found: list[tuple[str, bool]] = []
    for node, local in _walk(tree, False):
        if isinstance(node, ast.Import):
            found += [(a.name, local) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:
                sub = f"{mod}.{a.name}"
                found.append((sub if sub in modules else mod, local))
        elif isinstance(node, ast.Call):
            target = _dynamic_target(node)
            if target:
                found.append((target, local))
    return found


@lru_cache(maxsize=None)
def _cached_graph(root: Path, packages: tuple[str, ...], local: bool) -> dict[str, frozenset[str]]:
    return {k: frozenset(v) for k, v in _import_graph(root, packages, local).items()}


def import_graph(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES,
                 local: bool = True) -> dict[str, set[str]]:
    """Module -> the modules of ``packages`` it imports (``local``: also
    imports inside functions); parsed once per root."""
    return {k: set(v) for k, v in _cached_graph(root, packages, local).items()}


def _import_graph(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES,
                 local: bool = True) -> dict[str, set[str]]:
    """Module -> the modules of ``packages`` it imports (``local``: also
    imports inside functions)."""
    modules = module_files(root, packages)
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        graph[name] = {m for m, is_local in imports_of(name, path, modules)
                       if (local or not is_local) and m.split(".")[0] in packages and m != name}
    return graph


def find_cycle(graph: dict[str, set[str]], within: str = "") -> list[str] | None:
    """One import loop among the modules whose name starts with ``within``
    (as [a, b, ..., a]), or None."""
    nodes = sorted(n for n in graph if n.startswith(within))
    state: dict[str, int] = {}   # 1: on the current path, 2: done
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if not m.startswith(within) or m not in graph:
                continue
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                loop = visit(m)
                if loop:
                    return loop
        stack.pop()
        state[n] = 2
        return None

    for n in nodes:
        if n not in state:
            loop = visit(n)
            if loop:
                return loop
    return None


# -- the checks -----------------------------------------------------------------
def test_the_library_never_imports_the_application():
    graph = import_graph()
    bad = sorted(f"{a} -> {b}" for a, deps in graph.items() if a.split(".")[0] == "pipeline"
                 for b in deps if b.split(".")[0] == "stages")
    assert not bad, "pipeline/ must not import stages/ (move the code into pipeline/):\n" + "\n".join(bad)


@pytest.mark.parametrize("local", [False, True], ids=["module-level", "with-function-local"])
def test_no_import_loop_in_the_library(local):
    loop = find_cycle(import_graph(local=local), within="pipeline")
    assert loop is None, "import loop: " + " -> ".join(loop)


def test_no_import_loop_at_all():
    loop = find_cycle(import_graph(local=True))
    assert loop is None, "import loop: " + " -> ".join(loop)


def subpackage_graph(graph: dict[str, set[str]], depth: int = 2) -> dict[str, set[str]]:
    """The graph between subpackages (``pipeline.sim``, ``pipeline.filters``,
    ...; a top-level module is its own node)."""
    def node(m: str) -> str:
        return ".".join(m.split(".")[:depth])
    out: dict[str, set[str]] = {}
    for a, deps in graph.items():
        out.setdefault(node(a), set()).update(node(b) for b in deps if node(b) != node(a))
    return out


def test_no_import_loop_between_library_subpackages():
    """Stronger than module loops: the subpackages (sim, filters, protocol,
    ...) form layers, none needing another that needs it back."""
    loop = find_cycle(subpackage_graph(import_graph()), within="pipeline")
    assert loop is None, "subpackage loop: " + " -> ".join(loop)


#: the layers that hold: the base (files, lattice, the design record, the
#: error types) needs nothing of the domain; the simulator (thesis S3, S5.2)
#: needs only the base -- so every filter, the generator and the viewer can
#: call it, and it can be tested and benchmarked alone
BASE = ("pipeline", "pipeline.errors", "pipeline.io", "pipeline.lattice", "pipeline.design")
LAYERS = {"base": BASE, "pipeline.sim": BASE + ("pipeline.sim",)}


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_layers(layer):
    allowed = LAYERS[layer]
    members = BASE if layer == "base" else (layer,)
    g = subpackage_graph(import_graph())
    bad = sorted(f"{a} -> {b}" for a in members if a in g for b in g[a] if b not in allowed)
    assert not bad, f"{layer} may import only {', '.join(allowed)}:\n" + "\n".join(bad)


def test_sim_results_are_a_leaf_of_api_and_engine():
    """Result types live in ``pipeline.sim.results`` (thesis S5.2, S6), so
    the public entry point (``api``) and the engine do not need each other."""
    g = import_graph()
    assert "pipeline.sim.results" in g["pipeline.sim.api"]
    assert "pipeline.sim.api" not in g["pipeline.sim.engine"]
    assert not {m for m in g["pipeline.sim.results"] if m.startswith("pipeline.sim.")} - {"pipeline.sim.quaternion"}


def test_stage_modules_are_registered_by_the_dispatcher():
    """Every command module the dispatcher names exists under stages/."""
    from stages.cli import COMMANDS

    modules = module_files(ROOT, ("stages",))
    assert {m for m, _ in COMMANDS.values()} <= set(modules)


# -- the check can fail -----------------------------------------------------------
def _package(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)


def test_a_synthetic_loop_and_a_library_to_application_import_are_found(tmp_path):
    _package(tmp_path, {
        "pipeline/__init__.py": "",
        "pipeline/a.py": "from pipeline.b import x\n",
        "pipeline/b.py": "def x():\n    from . import c\n",          # function-local, relative
        "pipeline/c.py": "import pipeline.a\n",
        "pipeline/d.py": "import importlib\nimportlib.import_module('stages.run')\n",
        "pipeline/e.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pipeline.a import x\n",
        "stages/__init__.py": "",
        "stages/run.py": "from pipeline import a\n",
    })
    module_level = import_graph(tmp_path, local=False)
    assert find_cycle(module_level, "pipeline") is None            # b -> c only inside a function
    assert module_level["pipeline.e"] == set()                     # TYPE_CHECKING never runs
    loop = find_cycle(import_graph(tmp_path), "pipeline")
    assert loop is not None and set(loop) == {"pipeline.a", "pipeline.b", "pipeline.c"}
    assert "stages.run" in import_graph(tmp_path)["pipeline.d"]
    assert import_graph(tmp_path)["stages.run"] == {"pipeline.a"}
