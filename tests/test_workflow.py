"""The workflow as a whole (issue 8): config validation at start-up, and
resume after killing snakemake mid-cycle without redoing finished runs."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
TINY = ("generator={runs: 3, generations: 2, population: 4, seconds: 0.5, settle: 0.2, "
        "checkpoint_every: 1}")


def _snakemake(tmp_path, *args, **kw):
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(tmp_path), "--configfile", str(ROOT / "config/config.yaml"),
           "--cores", "1", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, **kw)


def test_config_typo_fails_at_start_naming_the_key(tmp_path):
    p = _snakemake(tmp_path, "-n", "--config", "generator={generatoins: 3}")
    assert p.returncode != 0
    assert "generatoins" in (p.stdout + p.stderr)
    p = _snakemake(tmp_path, "-n", "--config", "robustness={copies: 0}")
    assert p.returncode != 0 and "copies" in (p.stdout + p.stderr)


def test_kill_and_rerun_resumes_without_redoing_finished_runs(tmp_path):
    target = "results/cycle1/champions/champions.csv"
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(tmp_path), "--configfile", str(ROOT / "config/config.yaml"),
           "--cores", "1", "--config", TINY, target]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    first = tmp_path / "results/cycle1/generator/run1/champion.design.json"
    deadline = time.time() + 240
    while not first.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
    assert first.exists(), "the first run never finished"
    os.killpg(proc.pid, signal.SIGKILL)           # kill snakemake and its job mid-cycle
    proc.wait()
    mtime = first.stat().st_mtime_ns
    done_before = {p.parent.name for p in tmp_path.glob("results/cycle1/generator/run*/champion.design.json")}
    assert "run1" in done_before and len(done_before) < 3
    p = _snakemake(tmp_path, "--config", TINY, target)
    assert p.returncode == 0, p.stderr[-2000:]
    assert first.stat().st_mtime_ns == mtime      # finished run not redone
    assert (tmp_path / target).exists()
    runs = sorted(p.parent.name for p in tmp_path.glob("results/cycle1/generator/run*/champion.design.json"))
    assert runs == ["run1", "run2", "run3"]
    p = _snakemake(tmp_path, "-n", "--config", TINY, target)
    assert p.returncode == 0 and "Nothing to be done" in (p.stdout + p.stderr)
