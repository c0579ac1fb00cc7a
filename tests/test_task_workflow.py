"""The S10 task configs (config/tasks/*.yaml): each is a valid generator
config for its task, and `snakemake -n --configfile config/tasks/{task}.yaml`
plans generator -> filters -> protocol plus the task replay, without the
transfer stage (no lab data for the tasks)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.evolve.config import load_config
from pipeline.evolve.run import make_encoding
from pipeline.tasks import TASKS

ROOT = Path(__file__).parents[1]
APPS = [t for t in TASKS if t != "locomotion"]


@pytest.mark.parametrize("task", APPS)
def test_task_config_is_valid(task):
    cfg = load_config(ROOT / f"config/tasks/{task}.yaml")
    assert cfg.task == task
    enc = make_encoding(cfg)
    if task == "transport":
        assert cfg.lattice == (10, 10, 9) and len(enc.empty_cells) == 64
    if task == "expulsion":
        assert cfg.phase_mode == "cppn" and ("surface_to_volume", "max") in cfg.objectives
        assert cfg.build_constraints == ()


@pytest.mark.parametrize("task", ["transport", "aggregation"])
def test_task_workflow_dry_run(tmp_path, task):
    cmd = [sys.executable, "-m", "snakemake", "-n", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(tmp_path), "--configfile", str(ROOT / "config/config.yaml"),
           str(ROOT / f"config/tasks/{task}.yaml"), "--cores", "2"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    stats = dict(re.findall(r"^(\w+)\s+(\d+)$", p.stdout, re.M))
    assert stats.get("evolve_run") == "2" and stats.get("task_replay") == "1"
    for rule in ("gather_champions", "robustness_filter", "build_filter", "protocols"):
        assert rule in stats
    assert "transfer" not in stats
    assert f"results/tasks/{task}/cycle1/task/{task}.csv" in p.stdout
