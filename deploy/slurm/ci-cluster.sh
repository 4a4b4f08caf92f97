#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for CI and for trying deploy/slurm/ by hand.
#
#   deploy/slurm/ci-cluster.sh install   # apt-get install slurm-wlm munge (root; skipped if present)
#   deploy/slurm/ci-cluster.sh start     # munged, slurmctld, slurmd; waits until the node is idle
#   deploy/slurm/ci-cluster.sh status    # exit 0 if the cluster answers and the node is usable
#   deploy/slurm/ci-cluster.sh stop      # stops the daemons this script started (by their pids)
#   deploy/slurm/ci-cluster.sh env       # prints `export SLURM_CONF=...` for sbatch/squeue/scontrol
#
# The configuration is the one known to start and run job arrays on these machines (also inside a
# gVisor sandbox): ProctrackType=proctrack/linuxproc, TaskPlugin=task/none, no cgroup.conf,
# SlurmUser=root, one node with CPUs=$(nproc), no accounting database. Everything the cluster
# writes (slurm.conf, state, spool, logs, pid files) lives in $LUCH_SLURM_DIR (default
# /tmp/luch-slurm); the system's /etc/slurm is not touched. Clients find the cluster through
# SLURM_CONF=$LUCH_SLURM_DIR/slurm.conf (`eval "$(ci-cluster.sh env)"`).
#
# `start` is idempotent: daemons that already answer are kept. Every wait has a timeout; on any
# failure the script says which step failed, prints the daemons' logs and exits non-zero.
set -euo pipefail

DIR=${LUCH_SLURM_DIR:-/tmp/luch-slurm}
CONF=$DIR/slurm.conf
export SLURM_CONF=$CONF
NODE=$(hostname -s)
CPUS=$(nproc)
START_TIMEOUT=${LUCH_SLURM_START_TIMEOUT:-60} # seconds for each daemon to answer

say() { echo "ci-cluster: $*" >&2; }

print_logs() {
    local f
    for f in "$DIR/munged.log" "$DIR/slurmctld.log" "$DIR/slurmd.log"; do
        if [ -s "$f" ]; then
            echo "----- $f (last 60 lines) -----" >&2
            tail -n 60 "$f" >&2
        else
            echo "----- $f: missing or empty -----" >&2
        fi
    done
}

fail() {
    say "FAILED: $*"
    print_logs
    exit 1
}

# pid_alive FILE: the pid in FILE names a live process (not a zombie that init has yet to reap)
# whose command is the daemon the file is named after (a pid file left by an earlier boot may
# name a recycled pid).
pid_alive() {
    local pid state comm want
    [ -s "$1" ] || return 1
    pid=$(cat "$1")
    kill -0 "$pid" 2>/dev/null || return 1
    state=$(ps -o stat= -p "$pid" 2>/dev/null) || return 1
    case $state in Z* | "") return 1 ;; esac
    want=$(basename "$1")
    want=${want%%.*}
    comm=$(ps -o comm= -p "$pid" 2>/dev/null) || return 1
    [ "$comm" = "$want" ]
}

# wait_for SECONDS DESCRIPTION COMMAND...: retry COMMAND every 0.5 s until it succeeds.
wait_for() {
    local secs=$1 what=$2
    shift 2
    local deadline=$(($(date +%s) + secs))
    until "$@" >/dev/null 2>&1; do
        if [ "$(date +%s)" -ge "$deadline" ]; then
            return 1
        fi
        sleep 0.5
    done
    say "$what: ok"
}

install() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null &&
        command -v sbatch >/dev/null && command -v munged >/dev/null; then
        say "slurm-wlm and munge already installed ($(slurmctld -V))"
        return
    fi
    if [ "$(id -u)" != 0 ]; then
        say "FAILED: installing slurm-wlm and munge needs root (apt-get)"
        exit 1
    fi
    say "installing slurm-wlm and munge (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    timeout 600 apt-get update -q || { say "FAILED: apt-get update"; exit 1; }
    timeout 900 apt-get install -y -q slurm-wlm munge || { say "FAILED: apt-get install slurm-wlm munge"; exit 1; }
    say "installed $(slurmctld -V)"
}

write_conf() {
    mkdir -p "$DIR/state" "$DIR/spool"
    cat >"$CONF.tmp" <<EOF
# Written by deploy/slurm/ci-cluster.sh: a one-node cluster for CI (no accounting, no cgroups).
ClusterName=luchci
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
# Keep finished jobs visible to scontrol for 10 min (there is no accounting database).
MinJobAge=600
SlurmctldTimeout=60
SlurmdTimeout=60
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=ci Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    mv "$CONF.tmp" "$CONF"
}

munge_ok() { munge -n </dev/null | unmunge >/dev/null; }

start_munge() {
    if munge_ok 2>/dev/null; then
        say "munged already answers: kept"
        return
    fi
    if [ ! -s /etc/munge/munge.key ]; then
        say "creating /etc/munge/munge.key"
        mungekey --create --keyfile=/etc/munge/munge.key || fail "mungekey --create"
        chown munge:munge /etc/munge/munge.key
        chmod 0400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge
    chown munge:munge /run/munge
    chmod 0755 /run/munge
    : >"$DIR/munged.log"
    chown munge:munge "$DIR/munged.log"
    # A stale socket from a killed munged makes a new one refuse to start: --force takes it over.
    runuser -u munge -- munged --force --log-file="$DIR/munged.log" \
        --pid-file=/run/munge/munged.pid ||
        fail "munged did not start (see $DIR/munged.log)"
    cp /run/munge/munged.pid "$DIR/munged.pid.ours"
    wait_for "$START_TIMEOUT" "munged" munge_ok || fail "munged does not answer after ${START_TIMEOUT}s"
}

ctld_ok() { timeout 10 scontrol ping | grep -q "is UP"; }

start_slurmctld() {
    if pid_alive "$DIR/slurmctld.pid" && ctld_ok 2>/dev/null; then
        say "slurmctld already answers: kept"
        return
    fi
    # -c: start with no jobs (a pending job left in $DIR/state by an earlier run must not wake
    # up in this one); -i: ignore unreadable state left by a crash. A CI cluster keeps nothing.
    slurmctld -c -i >>"$DIR/slurmctld.log" 2>&1 || fail "slurmctld exited at start"
    wait_for "$START_TIMEOUT" "slurmctld" ctld_ok || fail "slurmctld does not answer after ${START_TIMEOUT}s"
    # The answer must come from this slurmctld (not another cluster's on the same port).
    sleep 1
    pid_alive "$DIR/slurmctld.pid" || fail "slurmctld exited after starting (see its log)"
}

node_state() { timeout 10 sinfo -h -N -n "$NODE" -o %T 2>/dev/null | head -n 1; }
node_idle() { case "$(node_state)" in idle* | mixed* | allocated*) return 0 ;; *) return 1 ;; esac; }

start_slurmd() {
    if ! pid_alive "$DIR/slurmd.pid"; then
        slurmd -N "$NODE" >>"$DIR/slurmd.log" 2>&1 || fail "slurmd exited at start"
    else
        say "slurmd already running: kept"
    fi
    sleep 1
    pid_alive "$DIR/slurmd.pid" || fail "slurmd exited after starting (see its log)"
    if ! wait_for "$START_TIMEOUT" "node $NODE ($CPUS CPUs) idle" node_idle; then
        # A node remembered as down or drained from an earlier run: bring it back once.
        timeout 10 scontrol update NodeName="$NODE" State=RESUME >/dev/null 2>&1 || true
        wait_for 20 "node $NODE idle after RESUME" node_idle ||
            fail "node $NODE is '$(node_state)', not idle, ${START_TIMEOUT}s after slurmd started"
    fi
}

start() {
    for cmd in munged munge unmunge slurmctld slurmd sbatch scontrol sinfo; do
        command -v "$cmd" >/dev/null || {
            say "FAILED: $cmd not found: run '$0 install' first (Debian packages slurm-wlm munge)"
            exit 1
        }
    done
    [ "$(id -u)" = 0 ] || { say "FAILED: this one-node cluster runs its daemons as root (SlurmUser=root)"; exit 1; }
    mkdir -p "$DIR"
    write_conf
    start_munge
    start_slurmctld
    start_slurmd
    say "cluster up: SLURM_CONF=$CONF, node $NODE, $CPUS CPUs, partition ci"
}

status() {
    munge_ok 2>/dev/null || { say "munged does not answer"; return 1; }
    [ -s "$CONF" ] || { say "no $CONF"; return 1; }
    ctld_ok || { say "slurmctld does not answer"; return 1; }
    node_idle || { say "node $NODE is '$(node_state)'"; return 1; }
    say "up: node $NODE $(node_state)"
}

# stop_pid NAME PIDFILE: TERM the daemon, wait up to 15 s, then KILL it.
stop_pid() {
    local name=$1 file=$2 pid
    if ! pid_alive "$file"; then
        return 0
    fi
    pid=$(cat "$file")
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 30); do
        kill -0 "$pid" 2>/dev/null || { say "$name (pid $pid) stopped"; return 0; }
        sleep 0.5
    done
    say "$name (pid $pid) did not stop in 15 s: KILL"
    kill -KILL "$pid" 2>/dev/null || true
}

stop() {
    stop_pid slurmd "$DIR/slurmd.pid"
    stop_pid slurmctld "$DIR/slurmctld.pid"
    # munged only if this script started it (a system munged is left running).
    if [ -s "$DIR/munged.pid.ours" ]; then
        stop_pid munged "$DIR/munged.pid.ours"
        rm -f "$DIR/munged.pid.ours"
    fi
}

case "${1:-}" in
install) install ;;
start) start ;;
status) status ;;
stop) stop ;;
logs) print_logs ;;
env) echo "export SLURM_CONF=$CONF" ;;
*)
    echo "usage: $0 install|start|status|stop|logs|env" >&2
    exit 2
    ;;
esac
