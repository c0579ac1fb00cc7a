"""Shared fixtures."""

from __future__ import annotations

import pytest

from pipeline.sim import backend as sim_backend


@pytest.fixture(scope="module", params=["numpy", "numba"])
def each_backend(request):
    """Run a module's simulator tests once per backend: every simulate() /
    run_batch() call without an explicit backend uses this one."""
    if request.param == "numba" and not sim_backend.numba_available():
        pytest.skip("numba is not installed")
    sim_backend.configure(request.param, None)
    yield request.param
    sim_backend.configure(None, None)
