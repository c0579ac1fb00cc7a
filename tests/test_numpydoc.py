"""Public functions of the simulator, evolution and filter packages document
their arguments and results in numpydoc sections (``Parameters`` /
``Returns``), as scikit-image writes them, so `help()` answers what a call
takes and gives without reading the code."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pipeline/sim", "pipeline/evolve", "pipeline/filters")
#: compiled-kernel entry points: dozens of raw arrays, documented at their caller
EXEMPT = {"pipeline/sim/numba_kernels.py"}


def _public_functions(pkg: str):
    for f in sorted((ROOT / pkg).glob("*.py")):
        rel = f.relative_to(ROOT).as_posix()
        if f.name.startswith("_") or rel in EXEMPT:
            continue
        for node in ast.parse(f.read_text()).body:
            if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
                yield rel, node


@pytest.mark.parametrize("pkg", PACKAGES)
def test_public_functions_have_parameters_or_returns_sections(pkg):
    missing = []
    for rel, fn in _public_functions(pkg):
        doc = ast.get_docstring(fn) or ""
        has_args = bool(fn.args.args or fn.args.kwonlyargs or fn.args.vararg or fn.args.kwarg)
        need = ["Parameters"] if has_args else []
        returns_value = not (isinstance(fn.returns, ast.Constant) and fn.returns.value is None)
        if returns_value:
            need.append("Returns")
        lacking = [s for s in need if not re.search(rf"^{s}\n-{{3,}}$", doc, re.M)]
        if lacking:
            missing.append(f"{rel}:{fn.lineno} {fn.name}: no {' / '.join(lacking)} section")
    assert not missing, "\n".join(missing)
