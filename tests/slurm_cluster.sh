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
#   tests/slurm_cluster.sh env       # SLURM_CONF=... for the clients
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
# Everything lives under $XENOLOOP_SLURM_DIR (default /tmp/xenoloop-slurm;
# tests/test_slurm.py gives each session a private one): the configuration
# ($DIR/etc/slurm.conf, slurmdbd.conf beside it), a private munged (own key,
# socket and pid file; slurm.conf points at it with AuthInfo), spool/state
# dirs, the database, logs and pid files. Clients find the cluster through
# SLURM_CONF=$DIR/etc/slurm.conf (`env` prints it). One file goes outside:
# a copy of slurm.conf at /etc/slurm/slurm.conf, because the srun that
# Snakemake's SLURM job step runs inside each job has every SLURM_* variable
# but the job's identity removed (snakemake-executor-plugin-slurm-jobstep),
# SLURM_CONF included, and so reads the default path. The script refuses to
# overwrite a file there that it did not write (a real SLURM install), and
# `stop` removes its copy again. Nothing is written to /run/munge. The daemons listen on ports of their own (17817-17819,
# MariaDB 3317 on 127.0.0.1) so they do not collide with a real cluster's.
# Every wait is bounded; `stop` stops only what this script started (the pid
# files under $DIR/run), also after a failed start.
# Needs root (SlurmUser=root). Checked on Debian 12, slurm-wlm 22.05.8,
# MariaDB 10.11, 2 cores.
set -euo pipefail

DIR=${XENOLOOP_SLURM_DIR:-/tmp/xenoloop-slurm}
ACCOUNTING=${XENOLOOP_SLURM_ACCOUNTING:-slurmdbd}
CONF=$DIR/etc/slurm.conf
DBDCONF=$DIR/etc/slurmdbd.conf
MUNGE_SOCKET=$DIR/run/munge.sock
MARK="# written by xenoloop tests/slurm_cluster.sh"
HOST=$(hostname -s)
CLUSTER=xenoloop
CTLD_PORT=17817
SLURMD_PORT=17818
DBD_PORT=17819
DBPORT=3317
export SLURM_CONF=$CONF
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

# wait_for SECONDS WHAT COMMAND...: retry COMMAND, a program (each try at most 10 s)
# every 0.5 s until it succeeds; fail naming WHAT after SECONDS
wait_for() {
    local secs=$1 what=$2 end
    shift 2
    end=$((SECONDS + secs))
    while [ "$SECONDS" -lt "$end" ]; do
        timeout 10 "$@" >/dev/null 2>&1 && return 0
        sleep 0.5
    done
    die "$what within $secs s"
}

write_conf() {
    local cpus mem_mb acct
    cpus=$(nproc)
    # RealMemory in MB, leaving 1 GB to the OS (slurmd drains a node that
    # reports less memory than configured)
    mem_mb=$(( $(awk '/MemTotal/ {print int($2/1024)}' /proc/meminfo) - 1024 ))
    mkdir -p "$DIR"/{ctld,d,log,run,etc}
    if [ "$ACCOUNTING" = slurmdbd ]; then
        acct="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=$DBD_PORT
# for connections to slurmdbd the munge socket is named here, not in AuthInfo
AccountingStoragePass=$MUNGE_SOCKET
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
AuthInfo=socket=$MUNGE_SOCKET
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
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
    publish_conf
}

# the copy at the default path for the job step's nested srun (see top)
SYSTEM_CONF=/etc/slurm/slurm.conf
publish_conf() {
    if [ -e "$SYSTEM_CONF" ] && ! head -n 1 "$SYSTEM_CONF" | grep -qF "$MARK"; then
        die "$SYSTEM_CONF exists and was not written by this script: not touching a real SLURM setup"
    fi
    mkdir -p "$(dirname "$SYSTEM_CONF")"
    cp "$CONF" "$SYSTEM_CONF.tmp"
    mv "$SYSTEM_CONF.tmp" "$SYSTEM_CONF"
}

unpublish_conf() {
    # only our own copy, for this folder's cluster
    if [ -f "$SYSTEM_CONF" ] && head -n 1 "$SYSTEM_CONF" | grep -qF "$MARK" \
        && grep -qxF "StateSaveLocation=$DIR/ctld" "$SYSTEM_CONF"; then
        rm -f "$SYSTEM_CONF"
        say "removed $SYSTEM_CONF"
    fi
}

start_munge() {
    # a private munged (run as root with --force: its key, socket, pid and
    # log files are in $DIR, which only root can enter)
    local key=$DIR/munge/munge.key
    mkdir -p "$DIR/munge"
    chmod 700 "$DIR/munge"
    if [ ! -s "$key" ]; then
        dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
        chmod 400 "$key"
    fi
    if ! alive "$DIR/run/munged.pid"; then
        munged --force --socket="$MUNGE_SOCKET" --key-file="$key" --pid-file="$DIR/run/munged.pid" \
            --log-file="$DIR/log/munged.log" --seed-file="$DIR/munge/munged.seed" \
            || die "munged did not start (see $DIR/log/munged.log)"
    fi
    wait_for 10 "munged did not answer on $MUNGE_SOCKET" munge -n --socket="$MUNGE_SOCKET"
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
    wait_for 60 "MariaDB did not start (see $DIR/log/mariadb.log)" mariadb --socket="$DIR/run/mysqld.sock" -e "select 1"
    db -e "CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY 'xenoloop';
           GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1'; FLUSH PRIVILEGES;"
    cat > "$DBDCONF.tmp" <<EOF
$MARK
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCKET
DbdHost=localhost
DbdPort=$DBD_PORT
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
    wait_for 60 "slurmdbd did not answer (see $DIR/log/slurmdbd.log)" sacctmgr -n list cluster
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
    local state="" end=$((SECONDS + 60))
    while [ "$SECONDS" -lt "$end" ]; do
        state=$(timeout 10 sinfo -h -n "$HOST" -o %t 2>/dev/null | head -1 || true)
        case "$state" in
            idle*|mix*|alloc*) say "node $HOST: $state (accounting: $ACCOUNTING)"; return 0 ;;
            drain*|down*)
                # ReturnToService=2 should bring it back; nudge it
                timeout 10 scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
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
    # slurmd registers with slurmctld; wait until the controller listens
    wait_for 30 "slurmctld did not answer (see $DIR/log/slurmctld.log)" sinfo -h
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
    rm -f "$MUNGE_SOCKET"
    unpublish_conf
}

case "${1:-}" in
    install) install ;;
    start) start ;;
    stop) stop ;;
    env) echo "SLURM_CONF=$CONF" ;;
    status) sinfo; squeue --states=all; [ "$ACCOUNTING" = slurmdbd ] && sacct -X -a -o JobID,JobName%20,Partition,Account,State,ExitCode ;;
    *) echo "usage: $0 install|start|stop|status|env" >&2; exit 2 ;;
esac
