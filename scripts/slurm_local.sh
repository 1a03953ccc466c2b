#!/usr/bin/env bash
# A single-node Slurm cluster on localhost, for tests/slurm.rs and for
# trying scripts/slurm_montecarlo.sh by hand (see the Monte Carlo section
# of GUIDE.md).
#
#   scripts/slurm_local.sh STATE_DIR COMMAND [ARG...]
#
# As root: installs munge, slurmctld, slurmd and slurm-client from the
# distribution's packages (apt-get, only those missing), writes a munge key
# and a minimal slurm.conf (no accounting database) under STATE_DIR, starts
# munged, slurmctld and slurmd on their own socket, ports and spool
# directories there, waits until the node is idle, then runs COMMAND with
# SLURM_CONF pointing at the cluster (sbatch, squeue, scontrol work in it).
# On exit, whatever COMMAND did, it stops exactly the daemons it started
# (by the process ids they wrote) and returns COMMAND's exit status.
# Exit status 77 (and nothing started) when it cannot run: not root, no
# apt-get.
set -euo pipefail

if [ $# -lt 2 ]; then
    echo "usage: $0 STATE_DIR COMMAND [ARG...]" >&2
    exit 2
fi
state=$(mkdir -p "$1" && cd "$1" && pwd)
shift

if [ "$(id -u)" -ne 0 ]; then
    echo "slurm_local.sh: not root: cannot install or start Slurm" >&2
    exit 77
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "slurm_local.sh: no apt-get: cannot install Slurm" >&2
    exit 77
fi

need=()
for pair in munged:munge slurmctld:slurmctld slurmd:slurmd sbatch:slurm-client; do
    command -v "${pair%%:*}" >/dev/null 2>&1 || need+=("${pair#*:}")
done
if [ ${#need[@]} -gt 0 ]; then
    echo "slurm_local.sh: installing ${need[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >&2
    # The packages' own services are not started (policy-rc.d), so only
    # the daemons below run, on this script's configuration.
    policy=/usr/sbin/policy-rc.d
    restore_policy=
    if [ ! -e "$policy" ]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy"
        chmod +x "$policy"
        restore_policy=1
    fi
    apt-get install -y -q --no-install-recommends "${need[@]}" >&2
    if [ -n "$restore_policy" ]; then rm -f "$policy"; fi
fi

# Fresh state: a run of this script never sees another's jobs.
for d in spool/ctld spool/d log munge run; do
    rm -rf "${state:?}/$d"
    mkdir -p "$state/$d"
done
chmod 700 "$state/munge"

host=$(hostname -s)
cpus=$(nproc)
# Memory in MB the node advertises: what the machine has, less a margin.
mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
# Ports of their own, derived from the state directory, so two clusters
# (or a system Slurm on the default 6817/6818) do not meet.
sum=$(printf '%s' "$state" | cksum | cut -d' ' -f1)
ctld_port=$((20000 + sum % 20000 * 2))
d_port=$((ctld_port + 1))

dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$state/munge/munge.key"
socket="$state/run/munge.socket"

cat >"$state/slurm.conf" <<EOF
# Written by scripts/slurm_local.sh: one node, this host, no accounting.
ClusterName=dfacs-local
SlurmctldHost=$host
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$state/spool/ctld
SlurmdSpoolDir=$state/spool/d
SlurmctldPidFile=$state/run/slurmctld.pid
SlurmdPidFile=$state/run/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MaxArraySize=10001
KillWait=5
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$state/slurm.conf"

started=()
stop() {
    local status=$?
    # Newest first: slurmd, slurmctld, then munged.
    for ((k = ${#started[@]} - 1; k >= 0; k--)); do
        local pidfile=${started[k]}
        if [ -s "$pidfile" ]; then
            local pid
            pid=$(cat "$pidfile")
            kill -TERM "$pid" 2>/dev/null || true
            for _ in $(seq 1 50); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            kill -KILL "$pid" 2>/dev/null || true
        fi
    done
    exit "$status"
}
trap stop EXIT
trap 'exit 143' TERM
trap 'exit 130' INT

wait_for() {
    local what=$1 seconds=$2
    shift 2
    for _ in $(seq 1 $((seconds * 10))); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 0.1
    done
    echo "slurm_local.sh: $what did not come up in $seconds s; logs in $state/log" >&2
    return 1
}

munged --key-file="$state/munge/munge.key" --socket="$socket" \
    --pid-file="$state/run/munged.pid" --log-file="$state/log/munged.log" \
    --seed-file="$state/munge/munge.seed" -f
started+=("$state/run/munged.pid")
wait_for munged 10 test -S "$socket"

slurmctld -f "$SLURM_CONF"
started+=("$state/run/slurmctld.pid")
wait_for slurmctld 30 scontrol ping
slurmd -f "$SLURM_CONF"
started+=("$state/run/slurmd.pid")
node_idle() { sinfo -h -N -o '%T' | grep -qx idle; }
wait_for "the node (idle)" 60 node_idle
echo "slurm_local.sh: node $host idle ($cpus CPUs), SLURM_CONF=$SLURM_CONF" >&2

set +e
"$@"
status=$?
set -e
exit "$status"
