"""The workflow as a whole: config validation at start-up, and
resume after killing snakemake mid-cycle without redoing finished runs, and
cycle N's build filter and protocol jobs reading cycle N-1's constraints."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path


ROOT = Path(__file__).parents[1]
TINY = ("generator={runs: 3, generations: 6, population: 4, seconds: 1.0, settle: 0.2, "
        "checkpoint_every: 1}")


def test_config_typo_fails_at_start_naming_the_key(snakemake):
    p = snakemake("-n", "--config", "generator={generatoins: 3}")
    assert p.returncode != 0
    assert "generatoins" in (p.stdout + p.stderr)
    p = snakemake("-n", "--config", "robustness={copies: 0}")
    assert p.returncode != 0 and "copies" in (p.stdout + p.stderr)


def _wait_for(condition, proc, what: str, guard_s: float = 600.0) -> None:
    """Wait until ``condition()`` holds (an event in the file system), or fail
    when the process ends first; ``guard_s`` only turns a hang into a failure."""
    deadline = time.monotonic() + guard_s
    while not condition():
        assert proc.poll() is None, f"snakemake exited (rc {proc.returncode}) before {what}"
        assert time.monotonic() < deadline, f"still waiting for {what} after {guard_s:.0f} s"
        time.sleep(0.05)


def test_kill_and_rerun_resumes_without_redoing_finished_runs(tmp_path, snakemake):
    """Ctrl-C mid-cycle, then the same command again (README): finished runs
    are kept, the rest are done. The interruption is placed by events, not by
    time: the test freezes snakemake and its jobs (SIGSTOP) the moment
    snakemake records its first finished job -- the next run has then just
    started, and with --cores 1 the third cannot have -- notes the finished
    runs, and sends Ctrl-C while they are frozen."""
    target = "results/cycle1/champions/champions.csv"
    cmd = [sys.executable, "-m", "snakemake", target, "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(tmp_path), "--configfile", str(ROOT / "config/config.yaml"),
           "--cores", "1", "--config", TINY]
    champions = "results/cycle1/generator/run*/champion.design.json"
    with open(tmp_path / "first_attempt.log", "w") as log:
        # its own process group: snakemake and the jobs it spawns
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            # snakemake itself has recorded a finished job ("1 of N steps"):
            # a champion file alone is not enough, its job may still be writing
            logf = tmp_path / "first_attempt.log"
            _wait_for(lambda: "1 of " in logf.read_text(), proc, "snakemake recorded a finished job")
            os.killpg(proc.pid, signal.SIGSTOP)       # nothing moves from here on
            finished = {p.parent.name: p.stat().st_mtime_ns for p in tmp_path.glob(champions)}
            os.killpg(proc.pid, signal.SIGINT)        # Ctrl-C, delivered on...
            os.killpg(proc.pid, signal.SIGCONT)       # ...resuming
            try:
                proc.wait(timeout=300)
            except subprocess.TimeoutExpired:         # a hard kill leaves snakemake's lock:
                os.killpg(proc.pid, signal.SIGKILL)   # `--unlock` clears it (README)
                proc.wait()
                assert snakemake("--unlock").returncode == 0
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    assert finished, (tmp_path / "first_attempt.log").read_text()[-2000:]
    assert len(finished) < 3 and not (tmp_path / target).exists(), finished
    p = snakemake("--config", TINY, targets=[target])
    assert p.returncode == 0, p.stderr[-2000:]
    for run, mtime in finished.items():               # finished runs not redone
        assert (tmp_path / f"results/cycle1/generator/{run}/champion.design.json").stat().st_mtime_ns == mtime
    assert (tmp_path / target).exists()
    runs = sorted(p.parent.name for p in tmp_path.glob(champions))
    assert runs == ["run1", "run2", "run3"]
    p = snakemake("-n", "--config", TINY, targets=[target])
    assert p.returncode == 0 and "Nothing to be done" in (p.stdout + p.stderr)


def _jobs(dry_run_stdout):
    """{(rule, cycle): (input line, shell command)} from `snakemake -n -p`."""
    import re

    jobs, cur = {}, None
    for line in dry_run_stdout.splitlines():
        m = re.match(r"^(?:rule|checkpoint|localrule) (\w+):$", line.strip())
        if m:
            cur = {"rule": m.group(1), "input": "", "shell": "", "cycle": None}
        elif cur is not None and line.strip().startswith("input:"):
            cur["input"] = line.strip()
        elif cur is not None and line.strip().startswith("wildcards:"):
            c = re.search(r"cycle=(\d+)", line)
            cur["cycle"] = int(c.group(1)) if c else None
        elif cur is not None and line.startswith("Shell command:"):
            cur["shell"] = line
            jobs[(cur["rule"], cur["cycle"])] = cur
            cur = None
    return jobs


def test_cycle2_build_filter_and_protocol_read_cycle1_constraints(tmp_path, snakemake):
    """Cycle N > 1's build filter and protocol jobs take cycle N-1's
    transfer/constraints.yaml as an input and pass it on (as the generator's
    runs do); the settings document goes in as --settings, below it."""
    import numpy as np
    import yaml

    from pipeline.design import make_design

    body = np.ones((6, 6, 4), np.int8)
    body[1:-1, 1:-1, 1:-1] = 2
    for cycle in (1, 2):
        d = tmp_path / f"results/cycle{cycle}/champions/designs"
        d.mkdir(parents=True)
        make_design(body, id=f"c{cycle}-r001").save(d / f"c{cycle}-r001.design.json")
    sel = tmp_path / "results/cycle2/build_filter/selected"      # as the checkpoint left it
    sel.mkdir(parents=True)
    make_design(body, id="c2-r001").save(sel / "c2-r001.design.json")
    (sel.parent / "build_filter.csv").write_text("id,selected\nc2-r001,yes\n")
    cons = tmp_path / "results/cycle1/transfer/constraints.yaml"
    cons.parent.mkdir(parents=True)
    cons.write_text(yaml.safe_dump({"format": "xenoloop.constraints/1", "cycle": 1, "constraints": [
        {"id": "precise-build-method", "key": "protocol.build_method", "value": "dissociated"}]}))
    targets = ["results/cycle1/build_filter/build_filter.csv", "results/cycle2/build_filter/build_filter.csv",
               "results/cycle2/protocols/c2-r001/protocol.pdf"]
    # --config last: it takes every word
    p = snakemake("-n", "-p", "--config", "protocol={build_method: stacked}", targets=targets, timeout=170)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    jobs = _jobs(p.stdout)
    want = "results/cycle1/transfer/constraints.yaml"
    for rule in ("build_filter", "protocol"):
        job = jobs[(rule, 2)]
        assert want in job["input"], job
        assert f"--constraints {want}" in job["shell"], job
        assert "--settings" in job["shell"]
    assert '"build_method": "stacked"' in jobs[("protocol", 2)]["shell"]
    assert '"passive_threshold": 0.5' in jobs[("build_filter", 2)]["shell"]
    first = jobs[("build_filter", 1)]                  # cycle 1 has nothing fed back
    assert "constraints" not in first["input"] and "--constraints" not in first["shell"]
