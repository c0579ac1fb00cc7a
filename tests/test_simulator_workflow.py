"""The workflow hands every simulating job its simulator and exactly the
threads Snakemake gave it (docs/simulator.md): `--cores 2` runs one
evolution job on two threads or two on one each, never more."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _dry_run(tmp_path, cores, config):
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "-p", "--cores", cores,
                          "--config", f"workspace={tmp_path}/ws", *config],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    text = out.stdout + out.stderr
    # the backend reaches the job in its settings document, its threads as
    # the job's own allocation (--threads)
    jobs = re.findall(r'xenoloop evolve .*?"simulator": \{"backend": "(\w+)"\}.*?--threads (\d+)', text)
    assert jobs, text[-2000:]
    return {(b, int(t)) for b, t in jobs}


@pytest.mark.parametrize("cores,config,want", [
    ("2", [], {("auto", 1)}),                                  # the quick config: one thread per job
    ("2", ["simulator={threads: null}"], {("auto", 2)}),      # null: the cores of the run
    ("1", ["simulator={threads: null}"], {("auto", 1)}),
    ("2", ["simulator={threads: 2}"], {("auto", 2)}),
    ("2", ["simulator={backend: numpy, threads: null}"], {("numpy", 1)}),
])
def test_evolve_jobs_get_the_backend_and_their_threads(tmp_path, cores, config, want):
    assert _dry_run(tmp_path, cores, config) == want
