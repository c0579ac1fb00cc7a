"""The import layering of docs/architecture.md: the library (pipeline/)
never imports the application layer (stages/) or Snakemake, so every piece
of science can be used and tested without either."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = ("stages", "snakemake")


def _imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module


def test_library_imports_neither_stages_nor_snakemake():
    bad = [f"{p.relative_to(ROOT)}:{line}: import {name}"
           for p in sorted((ROOT / "pipeline").rglob("*.py"))
           for line, name in _imports(p)
           if name.split(".")[0] in FORBIDDEN]
    assert not bad, "pipeline/ must not import stages/ or snakemake:\n" + "\n".join(bad)


def test_the_check_sees_an_offending_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from stages.evolve import run\n")
    assert [n for _, n in _imports(f)] == ["stages.evolve"]
