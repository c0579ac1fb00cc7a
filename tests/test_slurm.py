"""Scale-out on a real engine: the generator's evolutionary runs
(thesis S5.1: independent AFPO trials, one per seed) go through
snakemake-executor-plugin-slurm to a real single-node SLURM cluster started on
this machine (tests/slurm_cluster.sh), each run one SLURM job with the
threads / memory / runtime its rule declares (workflow/rules/generator.smk).

Needs root (apt-get install slurm-wlm munge if missing, daemons as root);
skips with the reason otherwise. About 1.5-2 minutes on 2 loaded cores.
Not in the quick tier (README deselects the ``slurm`` marker): it installs
packages and starts daemons. CI runs it on its own, as ``.ci/run`` does:
    python -m pytest -q -m slurm tests/test_slurm.py

The cluster lives in a private temporary folder of this test session
(configuration, munge key and socket, database, logs, pid files; clients
find it through SLURM_CONF; only a marked copy of slurm.conf goes to
/etc/slurm, for the srun inside each job, and is removed afterwards),
start-up is bounded (``START_TIMEOUT_S``), and teardown stops every daemon
the start began, also when the start failed.
"""
from __future__ import annotations

import csv
import errno
import fcntl
import importlib.util
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.design import load_design

ROOT = Path(__file__).resolve().parents[1]
CLUSTER = ROOT / "tests" / "slurm_cluster.sh"
PROFILE = ROOT / "config" / "profiles" / "slurm"
#: slurm_cluster.sh puts a copy of its slurm.conf here for the srun inside
#: each job (the SLURM job step drops SLURM_CONF) and removes it on stop
SYSTEM_CONF = Path("/etc/slurm/slurm.conf")
MARK = "# written by xenoloop tests/slurm_cluster.sh"
#: one local cluster per machine at a time: its daemons use fixed ports
LOCK = Path("/tmp/xenoloop-slurm-test.lock")
#: the longest the cluster may take to start (packages already installed; the
#: script's own waits are bounded too), and to wait for another session's
LOCK_TIMEOUT_S = 600
START_TIMEOUT_S = 240
INSTALL_TIMEOUT_S = 600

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
    if SYSTEM_CONF.exists() and not SYSTEM_CONF.read_text().startswith(MARK):
        return f"{SYSTEM_CONF} belongs to a real SLURM install: not replacing it"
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


def _cluster(cmd: str, env: dict[str, str], timeout: float) -> subprocess.CompletedProcess:
    """Run ``slurm_cluster.sh cmd`` in its own process group; on timeout the
    whole group (the script and whatever it was waiting on) is killed."""
    proc = subprocess.Popen(["bash", str(CLUSTER), cmd], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        err += f"\nslurm_cluster.sh {cmd}: killed after {timeout:.0f} s"
        return subprocess.CompletedProcess(proc.args, -signal.SIGKILL, out, err)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _take_lock(timeout: float):
    """The machine-wide lock on the local cluster's ports, waited for at
    most ``timeout`` seconds (another test session's cluster)."""
    lock = open(LOCK, "w")
    deadline = time.monotonic() + timeout
    while True:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return lock
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES):
                raise
            if time.monotonic() > deadline:
                lock.close()
                pytest.fail(f"another session has held {LOCK} (the local SLURM cluster) for {timeout:.0f} s")
            time.sleep(1.0)


def _log_tail(folder: Path, lines: int = 15) -> str:
    out = []
    for log in sorted((folder / "log").glob("*.log")):
        text = log.read_text(errors="replace").splitlines()[-lines:]
        out.append(f"--- {log.name}\n" + "\n".join(text))
    return "\n".join(out)


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory):
    """A running one-node cluster in a private folder; yields (folder,
    environment for its clients). Stopped afterwards by its pid files --
    also after a failed or timed-out start, which may have left some
    daemons running. Holds the machine-wide lock meanwhile, so two test
    sessions take turns instead of colliding on the ports."""
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    _ensure_plugin()
    folder = tmp_path_factory.mktemp("slurm")
    env = {**os.environ, "XENOLOOP_SLURM_DIR": str(folder), "SLURM_CONF": str(folder / "etc" / "slurm.conf")}
    r = _cluster("install", env, INSTALL_TIMEOUT_S)
    if r.returncode != 0:
        pytest.skip(f"cannot install slurm-wlm/munge: {r.stderr.strip()[-500:]}")
    lock = _take_lock(LOCK_TIMEOUT_S)
    try:
        t0 = time.monotonic()
        r = _cluster("start", env, START_TIMEOUT_S)
        if r.returncode != 0:
            pytest.fail(f"slurm_cluster.sh start failed after {time.monotonic() - t0:.0f} s:\n"
                        f"{r.stdout}\n{r.stderr}\n{_log_tail(folder)}")
        print(f"\n[slurm] cluster up in {time.monotonic() - t0:.1f} s in {folder}: {r.stderr.strip()}")
        yield folder, env
    finally:
        r = _cluster("stop", env, 120)
        print(f"[slurm] {r.stderr.strip()}")
        lock.close()


def _jobcomp_records(jobcomp: Path) -> dict[str, dict[str, str]]:
    """slurmctld's completion record (JobCompType=jobcomp/filetxt): one
    `Key=Value ...` line per finished job, keyed by JobId."""
    records: dict[str, dict[str, str]] = {}
    if jobcomp.exists():
        for line in jobcomp.read_text().splitlines():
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


def _has_accounting(folder: Path) -> bool:
    """Whether slurm_cluster.sh set the cluster up with slurmdbd (the default;
    XENOLOOP_SLURM_ACCOUNTING=none leaves it out), i.e. whether sacct must work."""
    conf = (folder / "etc" / "slurm.conf").read_text()
    return "AccountingStorageType=accounting_storage/slurmdbd" in conf.split()


def test_evolution_runs_as_slurm_jobs(slurm_cluster, tmp_path):
    folder, env = slurm_cluster
    (tmp_path / "tiny.yaml").write_text(TINY)
    target = "results/cycle1/champions/champions.csv"
    accounting = _has_accounting(folder)
    cmd = [
        sys.executable, "-m", "snakemake", target,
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
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=420)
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
            env=env, capture_output=True, text=True, timeout=30,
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
            env=env, capture_output=True, text=True, timeout=30,
        )
        assert q.returncode == 0, q.stderr
        print("[slurm] squeue --states=all (JobID|Name|State|CPUs|Mem|TimeLimit):\n" + q.stdout.rstrip())
        states = {line.split("|")[0]: line.split("|")[2] for line in q.stdout.split()}
        assert all(states.get(j) == "COMPLETED" for j in jobs), states

    jobcomp = folder / "log" / "jobcomp.log"
    records = _jobcomp_records(jobcomp)
    print("[slurm] slurmctld job records (jobcomp):")
    for job_id, info in sorted(jobs.items(), key=lambda kv: int(kv[0])):
        rec = records.get(job_id)
        assert rec is not None, f"no completion record for SLURM job {job_id} in {jobcomp}"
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
