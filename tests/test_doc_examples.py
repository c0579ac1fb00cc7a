"""The ``Examples`` sections of public docstrings run as written
(scikit-image style: an example that no longer works is a failing test)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["pipeline.sim.environment", "pipeline.angles"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name}: no examples found"
    assert result.failed == 0
