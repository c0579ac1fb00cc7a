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
TINY = ("generator={runs: 3, generations: 6, population: 4, seconds: 1.0, settle: 0.2, "
        "checkpoint_every: 1}")


def _snakemake(tmp_path, *args, target=None, **kw):
    # targets go before --config, which takes every following word
    cmd = [sys.executable, "-m", "snakemake", *([target] if target else []),
           "--snakefile", str(ROOT / "Snakefile"),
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
    cmd = [sys.executable, "-m", "snakemake", target, "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(tmp_path), "--configfile", str(ROOT / "config/config.yaml"),
           "--cores", "1", "--config", TINY]
    log = open(tmp_path / "first_attempt.log", "w")
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    champions = "results/cycle1/generator/run*/champion.design.json"
    deadline = time.time() + 240
    logf = tmp_path / "first_attempt.log"
    # wait until snakemake itself has recorded one finished job ("1 of N steps")
    while "1 of " not in logf.read_text() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    done = list(tmp_path.glob(champions))
    assert done, "no run finished: " + (tmp_path / "first_attempt.log").read_text()[-2000:]
    first = done[0]
    os.killpg(proc.pid, signal.SIGINT)            # Ctrl-C: snakemake and its running job
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:             # a hard kill leaves snakemake's lock:
        os.killpg(proc.pid, signal.SIGKILL)       # `--unlock` clears it (README)
        proc.wait()
        assert _snakemake(tmp_path, "--unlock").returncode == 0
    log.close()
    mtime = first.stat().st_mtime_ns
    done_before = {p.parent.name for p in tmp_path.glob(champions)}
    assert first.parent.name in done_before and len(done_before) < 3
    p = _snakemake(tmp_path, "--config", TINY, target=target)
    assert p.returncode == 0, p.stderr[-2000:]
    assert first.stat().st_mtime_ns == mtime      # finished run not redone
    assert (tmp_path / target).exists()
    runs = sorted(p.parent.name for p in tmp_path.glob("results/cycle1/generator/run*/champion.design.json"))
    assert runs == ["run1", "run2", "run3"]
    p = _snakemake(tmp_path, "-n", "--config", TINY, target=target)
    assert p.returncode == 0 and "Nothing to be done" in (p.stdout + p.stderr)
