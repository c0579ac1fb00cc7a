#!/usr/bin/env bash
# A throw-away single-node SLURM cluster on this machine (Debian slurm-wlm +
# munge), for running the workflow through snakemake-executor-plugin-slurm
# for real (tests/test_slurm.py; config/profiles/README.md).
#
#   tests/slurm_cluster.sh install   # apt-get install slurm-wlm munge (root)
#   tests/slurm_cluster.sh start     # install if missing, write config, start daemons, wait for idle
#   tests/slurm_cluster.sh status    # sinfo + squeue
#   tests/slurm_cluster.sh stop      # stop the daemons this script started (by pid file)
#
# The configuration goes to /etc/slurm/slurm.conf, the place every SLURM
# client looks (srun inside a batch job does not see a SLURM_CONF set by the
# submitter). The script refuses to overwrite a slurm.conf it did not write,
# so a real SLURM install is left alone. Everything else lives under
# $XENOLOOP_SLURM_DIR (default /tmp/xenoloop-slurm): spool/state dirs, logs,
# pid files and a job-completion record (log/jobcomp.log, one line per
# finished job with its JobState and ExitCode).
#
# Accounting: there is no slurmdbd here (AccountingStorageType=none), so
# `sacct` cannot answer; the SLURM executor must poll with
# `--slurm-status-command squeue`, which works because finished jobs stay in
# slurmctld (state COMPLETED/FAILED) for MinJobAge seconds (set to 3600 here;
# the plugin insists on >= 3 x its first status-check delay).
# Needs root (daemons run as root; SlurmUser=root). Checked on Debian 12,
# slurm-wlm 22.05.8, 2 cores.
set -euo pipefail

DIR=${XENOLOOP_SLURM_DIR:-/tmp/xenoloop-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# written by xenoloop tests/slurm_cluster.sh"
HOST=$(hostname -s)

die() { echo "slurm_cluster.sh: $*" >&2; exit 1; }

need_root() { [ "$(id -u)" = 0 ] || die "must run as root (starts munged, slurmctld, slurmd)"; }

have_slurm() { command -v sbatch >/dev/null && command -v slurmctld >/dev/null \
               && command -v slurmd >/dev/null && command -v munged >/dev/null; }

install() {
    need_root
    have_slurm && return 0
    command -v apt-get >/dev/null || die "apt-get not found: install slurm-wlm and munge by hand"
    echo "installing slurm-wlm munge (apt) ..." >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null \
        || { DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null \
             && DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null; } \
        || die "apt-get install slurm-wlm munge failed"
}

alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

write_conf() {
    local cpus mem_mb
    cpus=$(nproc)
    # RealMemory in MB, leaving 1 GB to the OS (slurmd drains a node that
    # reports less memory than configured)
    mem_mb=$(( $(awk '/MemTotal/ {print int($2/1024)}' /proc/meminfo) - 1024 ))
    if [ -e "$CONF" ] && ! head -n 1 "$CONF" | grep -qF "$MARK"; then
        die "$CONF exists and was not written by this script: not touching a real SLURM setup"
    fi
    mkdir -p "$DIR"/{ctld,d,log,run} "$(dirname "$CONF")"
    cat > "$CONF.tmp" <<EOF
$MARK: one-node cluster on $HOST
ClusterName=xenoloop
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$DIR/ctld
SlurmdSpoolDir=$DIR/d
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# no slurmdbd: keep finished jobs visible to squeue/scontrol for an hour,
# and write one completion record per job
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.log
MinJobAge=3600
SchedulerType=sched/backfill
SchedulerTimeSlice=5
InactiveLimit=0
KillWait=5
Waittime=0
NodeName=$HOST CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
    mv "$CONF.tmp" "$CONF"
}

wait_idle() {
    local i state
    for i in $(seq 1 60); do
        state=$(sinfo -h -n "$HOST" -o %t 2>/dev/null | head -1 || true)
        case "$state" in
            idle*|mix*|alloc*) echo "slurm node $HOST: $state" >&2; return 0 ;;
            drain*|down*)
                # ReturnToService=2 should bring it back; nudge it once
                scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
        esac
        sleep 1
    done
    sinfo >&2 || true
    tail -n 20 "$DIR"/log/*.log >&2 || true
    die "node $HOST did not become idle within 60 s (state: ${state:-none})"
}

start() {
    need_root
    have_slurm || install
    mkdir -p "$DIR/run"
    # munge: Debian's package ships a key; make one if it is missing
    if [ ! -s /etc/munge/munge.key ]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    if ! munge -n >/dev/null 2>&1; then
        su -s /bin/sh munge -c munged || die "munged did not start"
        # munged (user munge) writes /run/munge/munged.pid; remember that we
        # started it, so that `stop` stops it and nothing else
        for _ in $(seq 1 20); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
        cp /run/munge/munged.pid "$DIR/run/munged.pid"
        munge -n >/dev/null || die "munge does not answer"
    fi
    write_conf
    alive "$DIR/run/slurmctld.pid" || slurmctld || die "slurmctld did not start (see $DIR/log/slurmctld.log)"
    # slurmd registers with slurmctld; give the controller a moment to listen
    for _ in $(seq 1 20); do scontrol ping >/dev/null 2>&1 && break; sleep 0.5; done
    alive "$DIR/run/slurmd.pid" || slurmd || die "slurmd did not start (see $DIR/log/slurmd.log)"
    wait_idle
}

stop_one() {
    local name=$1 pidfile=$DIR/run/$1.pid pid i
    [ -s "$pidfile" ] || return 0
    pid=$(cat "$pidfile")
    if kill -0 "$pid" 2>/dev/null; then
        kill "$pid" 2>/dev/null || true
        for i in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
        echo "stopped $name ($pid)" >&2
    fi
    rm -f "$pidfile"
}

stop() {
    stop_one slurmd
    stop_one slurmctld
    # munged only if this script started it
    stop_one munged
}

case "${1:-}" in
    install) install ;;
    start) start ;;
    stop) stop ;;
    status) sinfo; squeue --states=all ;;
    *) echo "usage: $0 install|start|stop|status" >&2; exit 2 ;;
esac
