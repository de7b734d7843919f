#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests: munged on a private socket,
# slurmctld and slurmd from one slurm.conf, everything under one folder.
#
#   scripts/slurm/cluster.sh start DIR   # installs slurm-wlm and munge with apt if missing
#   export SLURM_CONF=DIR/slurm.conf      # then sbatch, squeue, sinfo … talk to it
#   scripts/slurm/cluster.sh stop DIR
#
# Runs as root (SlurmUser=root): meant for a CI machine or a container, not a real
# cluster. Ports: SLURM_CI_PORT (slurmctld, default 6817) and SLURM_CI_PORT + 1 (slurmd).
set -euo pipefail

need_packages() {
    command -v slurmctld >/dev/null && command -v slurmd >/dev/null &&
        command -v munged >/dev/null && command -v sbatch >/dev/null && return 0
    echo "installing slurm-wlm and munge with apt" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >&2
    apt-get install -y -qq slurm-wlm munge >&2
}

start() {
    local d="$1"
    need_packages
    mkdir -p "$d"
    d="$(cd "$d" && pwd)"
    chmod 0700 "$d"
    mkdir -p "$d/munge" "$d/state" "$d/spool" "$d/log"
    chmod 0700 "$d/munge"
    local host cpus port
    host="$(hostname -s)"
    cpus="$(nproc)"
    port="${SLURM_CI_PORT:-6817}"
    # munge: a fresh key, a private socket.
    dd if=/dev/urandom of="$d/munge/munge.key" bs=1024 count=1 status=none
    chmod 0400 "$d/munge/munge.key"
    munged --force \
        --socket="$d/munge/munge.socket" \
        --key-file="$d/munge/munge.key" \
        --pid-file="$d/munge/munged.pid" \
        --seed-file="$d/munge/munged.seed" \
        --log-file="$d/log/munged.log"
    cat >"$d/slurm.conf" <<CONF
ClusterName=regionmap-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$d/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$d/slurm.conf"
    slurmctld -f "$SLURM_CONF"
    slurmd -f "$SLURM_CONF"
    # Wait (at most 60 s) for the node to be idle.
    local i state
    for i in $(seq 1 120); do
        state="$(sinfo -h -N -o '%t' 2>/dev/null | head -n 1 || true)"
        if [ "$state" = "idle" ]; then
            echo "slurm: node $host idle after $((i / 2)) s (SLURM_CONF=$SLURM_CONF)" >&2
            return 0
        fi
        sleep 0.5
    done
    echo "slurm: the node did not become idle in 60 s (state '$state'); logs in $d/log" >&2
    tail -n 20 "$d/log/slurmctld.log" "$d/log/slurmd.log" >&2 || true
    return 1
}

stop() {
    local d="$1"
    local f pid
    for f in slurmd.pid slurmctld.pid munge/munged.pid; do
        if [ -f "$d/$f" ]; then
            pid="$(cat "$d/$f")"
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
        fi
    done
}

case "${1:-}" in
    start) start "${2:?usage: $0 start DIR}" ;;
    stop) stop "${2:?usage: $0 stop DIR}" ;;
    *) echo "usage: $0 start|stop DIR" >&2; exit 2 ;;
esac
