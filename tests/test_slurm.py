"""Scale-out on a real engine (issue 8): the generator's evolutionary runs
(thesis S5.1: independent AFPO trials, one per seed) go through
snakemake-executor-plugin-slurm to a real single-node SLURM cluster started on
this machine (tests/slurm_cluster.sh), each run one SLURM job with the
threads / memory / runtime its rule declares (workflow/rules/generator.smk).

Needs root (apt-get install slurm-wlm munge if missing, daemons as root);
skips with the reason otherwise. About 1.5-2 minutes on 2 loaded cores.
Run alone with:  python -m pytest -m slurm -s tests/test_slurm.py
"""
from __future__ import annotations

import csv
import fcntl
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.design import load_design

ROOT = Path(__file__).resolve().parents[1]
CLUSTER = ROOT / "tests" / "slurm_cluster.sh"
PROFILE = ROOT / "config" / "profiles" / "slurm"
SLURM_DIR = Path(os.environ.get("XENOLOOP_SLURM_DIR", "/tmp/xenoloop-slurm"))
JOBCOMP = SLURM_DIR / "log" / "jobcomp.log"
LOCK = Path("/tmp/xenoloop-slurm-test.lock")
SLURM_CONFS = (Path("/etc/slurm/slurm.conf"), Path("/etc/slurm/slurmdbd.conf"))
MARK = "# written by xenoloop tests/slurm_cluster.sh"

# the quick cycle's evolution, shrunk: 2 runs x 2 generations x population 4
# x 0.5 s evaluations (each run ~3 s of CPU; the rest is job start-up)
TINY = """\
generator:
  runs: 2
  generations: 2
  population: 4
  checkpoint_every: 1
  seconds: 0.5
  settle: 0.2
"""
RUNS = 2
ACCOUNT = "xenoloop"  # made by slurm_cluster.sh (slurmdbd accounting)

pytestmark = pytest.mark.slurm


def _skip_reason() -> str | None:
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return "needs root: installs slurm-wlm/munge and runs slurmctld/slurmd as root"
    have = all(shutil.which(t) for t in ("sbatch", "slurmctld", "slurmd", "munged"))
    if not have and not shutil.which("apt-get"):
        return "slurm-wlm/munge not installed and apt-get unavailable"
    for conf in SLURM_CONFS:
        if conf.exists() and not conf.read_text().startswith(MARK):
            return f"{conf} belongs to a real SLURM install: not replacing it"
    return None


def _ensure_plugin() -> None:
    """The SLURM executor plugin is in the `slurm` extra; install it when
    this environment lacks it (CI installs only `test`)."""
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is not None:
        return
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "snakemake-executor-plugin-slurm>=1.0"],
        capture_output=True, text=True, timeout=300,
    )
    if r.returncode != 0:
        pytest.skip(f"cannot install snakemake-executor-plugin-slurm: {r.stderr.strip()[-300:]}")


def _pid_alive(name: str) -> bool:
    pidfile = SLURM_DIR / "run" / f"{name}.pid"
    try:
        os.kill(int(pidfile.read_text().strip()), 0)
        return True
    except (OSError, ValueError):
        return False


@pytest.fixture(scope="module")
def slurm_cluster():
    """A running one-node cluster; stopped afterwards (by pid files) unless it
    was already running before the test. Holds an exclusive lock meanwhile, so
    two test sessions on one machine take turns instead of one stopping the
    cluster under the other's jobs."""
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    _ensure_plugin()
    lock = open(LOCK, "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    was_running = _pid_alive("slurmctld") and _pid_alive("slurmd")
    t0 = time.monotonic()
    r = subprocess.run(["bash", str(CLUSTER), "start"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"slurm_cluster.sh start failed:\n{r.stdout}\n{r.stderr}"
    print(f"\n[slurm] cluster up in {time.monotonic() - t0:.1f} s: {r.stderr.strip()}")
    try:
        yield
    finally:
        if not was_running:
            r = subprocess.run(["bash", str(CLUSTER), "stop"], capture_output=True, text=True, timeout=60)
            print(f"[slurm] {r.stderr.strip()}")
        lock.close()


def _jobcomp_records() -> dict[str, dict[str, str]]:
    """slurmctld's completion record (JobCompType=jobcomp/filetxt): one
    `Key=Value ...` line per finished job, keyed by JobId."""
    records: dict[str, dict[str, str]] = {}
    if JOBCOMP.exists():
        for line in JOBCOMP.read_text().splitlines():
            fields = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
            if "JobId" in fields:
                records[fields["JobId"]] = fields
    return records


def _submitted_jobs(log: str) -> dict[str, dict]:
    """SLURM job id -> rule, wildcards and declared resources, from
    Snakemake's own log ("rule X: ... jobid: N ... resources: ..." blocks and
    "Job N has been submitted with SLURM jobid M" lines)."""
    blocks: dict[str, dict] = {}
    for block in re.split(r"\n(?=rule \w+:)", log):
        m_rule = re.match(r"rule (\w+):", block)
        m_job = re.search(r"^\s+jobid: (\d+)$", block, re.M)
        m_res = re.search(r"^\s+resources: (.*)$", block, re.M)
        m_wc = re.search(r"^\s+wildcards: (.*)$", block, re.M)
        if m_rule and m_job and m_res:
            res = dict(kv.strip().split("=", 1) for kv in m_res.group(1).split(","))
            blocks[m_job.group(1)] = {
                "rule": m_rule.group(1),
                "resources": res,
                "wildcards": m_wc.group(1) if m_wc else "",
            }
    jobs = {}
    for sm_id, slurm_id in re.findall(r"Job (\d+) has been submitted with SLURM jobid (\d+)", log):
        jobs[slurm_id] = blocks[sm_id]
    return jobs


def _has_accounting() -> bool:
    """Whether slurm_cluster.sh set the cluster up with slurmdbd (the default;
    XENOLOOP_SLURM_ACCOUNTING=none leaves it out), i.e. whether sacct must work."""
    conf = SLURM_CONFS[0].read_text()
    return "AccountingStorageType=accounting_storage/slurmdbd" in conf.split()


def test_evolution_runs_as_slurm_jobs(slurm_cluster, tmp_path):
    (tmp_path / "tiny.yaml").write_text(TINY)
    target = "results/cycle1/champions/champions.csv"
    accounting = _has_accounting()
    cmd = [
        "snakemake", target,
        "--executor", "slurm",
        "--profile", str(PROFILE),
        "--directory", str(tmp_path),
        "--snakefile", str(ROOT / "Snakefile"),
        # the Snakefile's `configfile:` is relative to --directory, so name
        # the project's config explicitly, then the tiny overrides
        "--configfile", str(ROOT / "config" / "config.yaml"), str(tmp_path / "tiny.yaml"),
        "--slurm-init-seconds-before-status-checks", "5",
        "--seconds-between-status-checks", "5",
        "--retries", "0",
    ]
    if accounting:
        # as on a site: jobs charged to an account (checked by the executor
        # with sacctmgr), states polled with sacct (the executor's default)
        cmd += ["--set-resources", f"evolve_run:slurm_account={ACCOUNT}",
                f"gather_champions:slurm_account={ACCOUNT}"]
    else:
        # no slurmdbd (XENOLOOP_SLURM_ACCOUNTING=none): poll with squeue;
        # finished jobs stay visible for MinJobAge=3600 s
        cmd += ["--slurm-status-command", "squeue"]
    t0 = time.monotonic()
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=420)
    wall = time.monotonic() - t0
    log = r.stdout + r.stderr
    (tmp_path / "snakemake.log").write_text(log)
    assert r.returncode == 0, f"snakemake --executor slurm failed after {wall:.0f} s:\n{log[-4000:]}"
    print(f"[slurm] snakemake --executor slurm finished in {wall:.1f} s (status via {'sacct' if accounting else 'squeue'})")

    # the champions exist and are valid designs, one per run
    with open(tmp_path / target, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(int(row["run"]) for row in rows) == list(range(1, RUNS + 1))
    for seed in range(1, RUNS + 1):
        champ = load_design(tmp_path / f"results/cycle1/generator/run{seed}/champion.design.json")
        assert champ.body.shape == (8, 8, 7)
        assert (champ.body > 0).sum() >= 0.5 * champ.body.size  # min_fill (S4)

    # every job, each evolutionary run included, was a real SLURM job
    jobs = _submitted_jobs(log)
    evolve = {j: info for j, info in jobs.items() if info["rule"] == "evolve_run"}
    assert len(evolve) == RUNS, f"expected {RUNS} evolve_run SLURM jobs, got {jobs}"
    assert {info["wildcards"] for info in evolve.values()} == {f"cycle=1, seed={s}" for s in range(1, RUNS + 1)}
    ids = ",".join(jobs)

    if accounting:
        q = subprocess.run(
            ["sacct", "-n", "-X", "-P", "-j", ids,
             "-o", "JobID,JobName,Account,State,ExitCode,Timelimit,ReqTRES,Elapsed"],
            capture_output=True, text=True, timeout=30,
        )
        assert q.returncode == 0, q.stderr
        print("[slurm] sacct -n -X -P -j " + ids
              + " -o JobID,JobName,Account,State,ExitCode,Timelimit,ReqTRES,Elapsed:\n" + q.stdout.rstrip())
        acct = {line.split("|")[0]: line.split("|") for line in q.stdout.splitlines()}
        for job_id in jobs:
            assert job_id in acct, f"sacct does not know SLURM job {job_id}"
            _, name, account, state, exit_code, *_ = acct[job_id]
            assert (account, state, exit_code) == (ACCOUNT, "COMPLETED", "0:0"), acct[job_id]
            assert len(name) == 36  # the executor names every job after its run's UUID
    else:
        q = subprocess.run(
            ["squeue", "--states=all", "--noheader", "-j", ids, "--format=%i|%j|%T|%C|%m|%l"],
            capture_output=True, text=True, timeout=30,
        )
        assert q.returncode == 0, q.stderr
        print("[slurm] squeue --states=all (JobID|Name|State|CPUs|Mem|TimeLimit):\n" + q.stdout.rstrip())
        states = {line.split("|")[0]: line.split("|")[2] for line in q.stdout.split()}
        assert all(states.get(j) == "COMPLETED" for j in jobs), states

    records = _jobcomp_records()
    print("[slurm] slurmctld job records (jobcomp):")
    for job_id, info in sorted(jobs.items(), key=lambda kv: int(kv[0])):
        rec = records.get(job_id)
        assert rec is not None, f"no completion record for SLURM job {job_id} in {JOBCOMP}"
        print(f"  JobId={job_id} rule={info['rule']} {info['wildcards']} JobState={rec['JobState']}"
              f" ExitCode={rec['ExitCode']} TimeLimit={rec['TimeLimit']} Tres={rec['Tres']}"
              f" Start={rec['StartTime']} End={rec['EndTime']}")
        assert rec["JobState"] == "COMPLETED" and rec["ExitCode"] == "0:0", rec
        assert rec["WorkDir"] == str(tmp_path)
        # the rule's declared resources reached sbatch: --time (minutes), --mem, --cpus-per-task
        res = info["resources"]
        tres = dict(kv.split("=", 1) for kv in rec["Tres"].split(","))
        assert int(rec["TimeLimit"]) == int(res["runtime"]), (rec, res)
        assert tres["mem"] == f"{int(res['mem_mb'])}M", (rec, res)
        assert int(tres["cpu"]) >= 1
