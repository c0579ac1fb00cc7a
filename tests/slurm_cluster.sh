#!/usr/bin/env bash
# A throw-away single-node SLURM cluster on this machine (Debian slurm-wlm,
# munge, and for job accounting slurmdbd on a private MariaDB), for running
# the workflow through snakemake-executor-plugin-slurm for real
# (tests/test_slurm.py; config/profiles/README.md).
#
#   tests/slurm_cluster.sh install   # apt-get install the packages (root)
#   tests/slurm_cluster.sh start     # install if missing, write config, start daemons, wait for idle
#   tests/slurm_cluster.sh status    # sinfo, squeue, sacct
#   tests/slurm_cluster.sh stop      # stop the daemons this script started (by pid file)
#
# Accounting (XENOLOOP_SLURM_ACCOUNTING):
#   slurmdbd (default): slurmdbd + MariaDB, so `sacct` works as on a real
#       cluster and the SLURM executor polls job states with sacct, its default;
#   none: no database; `sacct` fails ("accounting storage is disabled"), so
#       run Snakemake with `--slurm-status-command squeue` (finished jobs stay
#       in slurmctld for MinJobAge=3600 s, above the plugin's 3 x first-check
#       threshold).
# Either way slurmctld also writes one completion line per job (JobState,
# ExitCode, TimeLimit, Tres) to $XENOLOOP_SLURM_DIR/log/jobcomp.log.
#
# The configuration goes to /etc/slurm/{slurm,slurmdbd}.conf, where every
# SLURM client looks (srun inside a batch job does not see a SLURM_CONF set by
# the submitter). The script refuses to overwrite a file it did not write, so
# a real SLURM install is left alone. Everything else lives under
# $XENOLOOP_SLURM_DIR (default /tmp/xenoloop-slurm): spool/state dirs, the
# database, logs and pid files. MariaDB listens on 127.0.0.1:3307 only.
# Needs root (SlurmUser=root). Checked on Debian 12, slurm-wlm 22.05.8,
# MariaDB 10.11, 2 cores.
set -euo pipefail

DIR=${XENOLOOP_SLURM_DIR:-/tmp/xenoloop-slurm}
ACCOUNTING=${XENOLOOP_SLURM_ACCOUNTING:-slurmdbd}
CONF=/etc/slurm/slurm.conf
DBDCONF=/etc/slurm/slurmdbd.conf
MARK="# written by xenoloop tests/slurm_cluster.sh"
HOST=$(hostname -s)
CLUSTER=xenoloop
DBPORT=3307
export DEBIAN_FRONTEND=noninteractive

die() { echo "slurm_cluster.sh: $*" >&2; exit 1; }
say() { echo "slurm_cluster.sh: $*" >&2; }

need_root() { [ "$(id -u)" = 0 ] || die "must run as root (starts munged, slurmctld, slurmd)"; }

case "$ACCOUNTING" in slurmdbd|none) ;; *) die "XENOLOOP_SLURM_ACCOUNTING must be slurmdbd or none, not '$ACCOUNTING'" ;; esac

packages() {
    echo slurm-wlm munge
    [ "$ACCOUNTING" = slurmdbd ] && echo slurmdbd mariadb-server
    return 0
}

have_all() {
    local t tools="sbatch slurmctld slurmd munged"
    [ "$ACCOUNTING" = slurmdbd ] && tools="$tools slurmdbd mariadbd mariadb-install-db"
    for t in $tools; do command -v "$t" >/dev/null || [ -x "/usr/sbin/$t" ] || return 1; done
}

install() {
    need_root
    have_all && return 0
    command -v apt-get >/dev/null || die "apt-get not found: install $(packages | xargs) by hand"
    say "installing $(packages | xargs) (apt) ..."
    # shellcheck disable=SC2046
    apt-get install -y -q $(packages) >/dev/null 2>&1 \
        || { apt-get update -q >/dev/null && apt-get install -y -q $(packages) >/dev/null; } \
        || die "apt-get install $(packages | xargs) failed"
}

alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

ours_or_absent() {
    if [ -e "$1" ] && ! head -n 1 "$1" | grep -qF "$MARK"; then
        die "$1 exists and was not written by this script: not touching a real SLURM setup"
    fi
}

write_conf() {
    local cpus mem_mb acct
    cpus=$(nproc)
    # RealMemory in MB, leaving 1 GB to the OS (slurmd drains a node that
    # reports less memory than configured)
    mem_mb=$(( $(awk '/MemTotal/ {print int($2/1024)}' /proc/meminfo) - 1024 ))
    ours_or_absent "$CONF"
    mkdir -p "$DIR"/{ctld,d,log,run} "$(dirname "$CONF")"
    if [ "$ACCOUNTING" = slurmdbd ]; then
        acct="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=6819
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=30"
    else
        acct="AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none"
    fi
    cat > "$CONF.tmp" <<EOF
$MARK: one-node cluster on $HOST
ClusterName=$CLUSTER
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
# accounting: $ACCOUNTING
$acct
# finished jobs stay visible to squeue/scontrol for an hour, and each gets
# one completion record
MinJobAge=3600
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.log
SchedulerType=sched/backfill
InactiveLimit=0
KillWait=5
Waittime=0
NodeName=$HOST CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
    mv "$CONF.tmp" "$CONF"
}

start_munge() {
    # Debian's package ships a key; make one if it is missing
    if [ ! -s /etc/munge/munge.key ]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    munge -n >/dev/null 2>&1 && return 0
    su -s /bin/sh munge -c munged || die "munged did not start"
    # munged (user munge) writes /run/munge/munged.pid; keep a copy so that
    # `stop` stops the munged we started and nothing else
    for _ in $(seq 1 20); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$DIR/run/munged.pid"
    munge -n >/dev/null || die "munge does not answer"
}

db() { mariadb --socket="$DIR/run/mysqld.sock" "$@"; }

start_accounting() {
    # a private MariaDB (own datadir, socket, port) for slurmdbd
    if [ ! -d "$DIR/mysql/mysql" ]; then
        mkdir -p "$DIR/mysql"
        mariadb-install-db --user=root --datadir="$DIR/mysql" --auth-root-authentication-method=socket \
            --skip-test-db >"$DIR/log/mariadb-install.log" 2>&1 \
            || die "mariadb-install-db failed (see $DIR/log/mariadb-install.log)"
    fi
    if ! alive "$DIR/run/mariadbd.pid"; then
        # slurmdbd wants innodb_lock_wait_timeout >= 900
        mariadbd --user=root --datadir="$DIR/mysql" --socket="$DIR/run/mysqld.sock" \
            --pid-file="$DIR/run/mariadbd.pid" --port=$DBPORT --bind-address=127.0.0.1 \
            --log-error="$DIR/log/mariadb.log" --innodb-buffer-pool-size=64M \
            --innodb-lock-wait-timeout=900 --skip-log-bin </dev/null >/dev/null 2>&1 &
        disown
    fi
    for _ in $(seq 1 60); do db -e "select 1" >/dev/null 2>&1 && break; sleep 0.5; done
    db -e "select 1" >/dev/null 2>&1 || die "MariaDB did not start (see $DIR/log/mariadb.log)"
    db -e "CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY 'xenoloop';
           GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1'; FLUSH PRIVILEGES;"
    ours_or_absent "$DBDCONF"
    cat > "$DBDCONF.tmp" <<EOF
$MARK
AuthType=auth/munge
DbdHost=localhost
DbdPort=6819
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$DBPORT
StorageUser=slurm
StoragePass=xenoloop
StorageLoc=slurm_acct_db
PidFile=$DIR/run/slurmdbd.pid
LogFile=$DIR/log/slurmdbd.log
DebugLevel=info
EOF
    chmod 600 "$DBDCONF.tmp"
    mv "$DBDCONF.tmp" "$DBDCONF"
    alive "$DIR/run/slurmdbd.pid" || slurmdbd || die "slurmdbd did not start (see $DIR/log/slurmdbd.log)"
    for _ in $(seq 1 60); do sacctmgr -n list cluster >/dev/null 2>&1 && break; sleep 0.5; done
    sacctmgr -n list cluster >/dev/null 2>&1 || die "slurmdbd does not answer (see $DIR/log/slurmdbd.log)"
    # the cluster, and an account for root (as sites have), so that the
    # executor's account checks (sacctmgr / sacct) have something to find
    sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER" \
        || sacctmgr -i add cluster "$CLUSTER" >/dev/null
    sacctmgr -n -P list account format=account | grep -qx "$CLUSTER" \
        || sacctmgr -i add account "$CLUSTER" cluster="$CLUSTER" description=xenoloop-tests organization=xenoloop >/dev/null
    sacctmgr -n -P list user format=user | grep -qx root \
        && sacctmgr -n -P list assoc user=root format=account | grep -qx "$CLUSTER" \
        || sacctmgr -i add user root account="$CLUSTER" cluster="$CLUSTER" >/dev/null
}

wait_idle() {
    local state=""
    for _ in $(seq 1 60); do
        state=$(sinfo -h -n "$HOST" -o %t 2>/dev/null | head -1 || true)
        case "$state" in
            idle*|mix*|alloc*) say "node $HOST: $state (accounting: $ACCOUNTING)"; return 0 ;;
            drain*|down*)
                # ReturnToService=2 should bring it back; nudge it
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
    have_all || install
    mkdir -p "$DIR"/{ctld,d,log,run}
    start_munge
    write_conf
    [ "$ACCOUNTING" = slurmdbd ] && start_accounting
    alive "$DIR/run/slurmctld.pid" || slurmctld || die "slurmctld did not start (see $DIR/log/slurmctld.log)"
    # slurmd registers with slurmctld; give the controller a moment to listen
    for _ in $(seq 1 20); do scontrol ping >/dev/null 2>&1 && break; sleep 0.5; done
    alive "$DIR/run/slurmd.pid" || slurmd || die "slurmd did not start (see $DIR/log/slurmd.log)"
    wait_idle
}

stop_one() {
    local name=$1 pidfile=$DIR/run/$1.pid pid
    [ -s "$pidfile" ] || return 0
    pid=$(cat "$pidfile")
    if kill -0 "$pid" 2>/dev/null; then
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid" 2>/dev/null || true; fi
        say "stopped $name ($pid)"
    fi
    rm -f "$pidfile"
}

stop() {
    # each only if this script started it (its pid file is under $DIR/run)
    stop_one slurmd
    stop_one slurmctld
    stop_one slurmdbd
    stop_one mariadbd
    stop_one munged
}

case "${1:-}" in
    install) install ;;
    start) start ;;
    stop) stop ;;
    status) sinfo; squeue --states=all; [ "$ACCOUNTING" = slurmdbd ] && sacct -X -a -o JobID,JobName%20,Partition,Account,State,ExitCode ;;
    *) echo "usage: $0 install|start|stop|status" >&2; exit 2 ;;
esac
