"""Shared fixtures: the simulator backend, example and reference designs,
environments, and a workflow runner over a temporary workspace.

One home for what several test modules used to define each for itself:

``each_backend``       run a module's simulator tests once per backend
``repo_root``          the repository root (a Path)
``example_design``     ``example_design("blob-example")``: a fresh Design from
                       ``examples/designs/`` (a fresh copy each call: tests
                       may change it)
``single_voxel``       a fresh one-voxel passive design
``voxelyze_data``      ``tests/data/voxelyze`` (the Voxelyze 0.9.92 reference
                       cases and unit checks, docs/physics.md 3 and 5.7)
``voxelyze_case``      ``voxelyze_case(name)`` -> (design, environment at the
                       reference's dt, the reference's JSON)
``short_env``          ``short_env("water", steps=300, **changes)``: a preset
                       with no settling and ``steps`` evaluation steps
``snakemake``          run the workflow on a temporary workspace:
                       ``snakemake(*args, targets=(...))``
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pytest

from pipeline.design import Design, load_design, make_design
from pipeline.sim import Environment, load_environment
from pipeline.sim import backend as sim_backend

ROOT = Path(__file__).resolve().parents[1]
VOXELYZE_DATA = ROOT / "tests" / "data" / "voxelyze"


@pytest.fixture(scope="module", params=["numpy", "numba"])
def each_backend(request):
    """Run a module's simulator tests once per backend: every simulate() /
    run_batch() call without an explicit backend uses this one."""
    if request.param == "numba" and not sim_backend.numba_available():
        pytest.skip("numba is not installed")
    sim_backend.configure(request.param, None)
    yield request.param
    sim_backend.configure(None, None)


# ---------------------------------------------------------------- designs
@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture
def example_design() -> Callable[[str], Design]:
    """``example_design(name)``: ``examples/designs/{name}.design.json``,
    loaded afresh (``blob-example``, ``bar422-wave``, ...)."""
    def load(name: str) -> Design:
        return load_design(ROOT / "examples" / "designs" / f"{name}.design.json")
    return load


@pytest.fixture
def single_voxel() -> Design:
    """One passive voxel (floor, friction and drag checks)."""
    return make_design(np.ones((1, 1, 1), int))


# ----------------------------------------------- Voxelyze reference data
@pytest.fixture(scope="session")
def voxelyze_data() -> Path:
    return VOXELYZE_DATA


@pytest.fixture(scope="session")
def voxelyze_case() -> Callable[[str], tuple[Design, Environment, dict]]:
    """``voxelyze_case(name)`` -> (design, environment, reference): the
    environment is the case's ``*.env.json`` at the reference run's dt."""
    def case(name: str) -> tuple[Design, Environment, dict]:
        ref = json.loads((VOXELYZE_DATA / f"{name}.voxelyze.json").read_text())
        env = load_environment(VOXELYZE_DATA / f"{name}.env.json").with_(dt=ref["dt"])
        return load_design(VOXELYZE_DATA / f"{name}.design.json"), env, ref
    return case


# ------------------------------------------------------------ environments
@pytest.fixture(scope="session")
def short_env() -> Callable[..., Environment]:
    """``short_env(preset, steps, settle_steps=0, **changes)``: a preset
    environment with ``changes`` applied, then ``settle_steps`` settling and
    ``steps`` evaluation steps at its own time step."""
    def make(preset: str = "water", steps: int = 300, settle_steps: int = 0, **changes) -> Environment:
        env = load_environment(preset).with_(**changes) if changes else load_environment(preset)
        dt = env.time_step
        return env.with_(settle_time=settle_steps * dt, eval_time=steps * dt)
    return make


# --------------------------------------------------------------- workflow
@pytest.fixture
def simulate_cli(capsys) -> Callable[..., tuple[int, list[dict]]]:
    """``xenoloop simulate ARGS...`` in this process: (exit code, the JSON
    lines it printed, one per design / body / object)."""
    def run(*args) -> tuple[int, list[dict]]:
        from stages.cli import main

        code = main(["simulate", *map(str, args)])
        out = capsys.readouterr().out.strip().splitlines()
        return code, [json.loads(line) for line in out]
    return run


@pytest.fixture
def snakemake(tmp_path: Path) -> Callable[..., subprocess.CompletedProcess]:
    """Run the repository's workflow with the running interpreter's
    snakemake (none needed on PATH) on a temporary workspace::

        snakemake(*args, targets=(), directory=tmp_path, cores=1,
                  configfile=True, timeout=None)

    The command is ``python -m snakemake TARGETS --snakefile Snakefile
    --directory DIR [--configfile config/config.yaml] --cores N ARGS``,
    run in DIR; put ``--config`` last in ARGS (it takes every word after
    it). Returns the CompletedProcess (text output captured)."""
    def run(*args: str, targets: Sequence[str] = (), directory: Path | None = None,
            cores: int | str = 1, configfile: bool = True,
            timeout: float | None = None) -> subprocess.CompletedProcess:
        wd = Path(directory) if directory is not None else tmp_path
        cmd = [sys.executable, "-m", "snakemake", *targets, "--snakefile", str(ROOT / "Snakefile"),
               "--directory", str(wd),
               *(["--configfile", str(ROOT / "config" / "config.yaml")] if configfile else []),
               "--cores", str(cores), *args]
        return subprocess.run(cmd, capture_output=True, text=True, cwd=wd, timeout=timeout)
    return run
