#!/usr/bin/env bash
# A one-node SLURM on this machine, for rehearsing cluster sweeps and for the tests (issue 46):
#
#   jobs/slurm_local.sh start    # slurmctld + slurmd, one partition "pact" with this machine's CPUs
#   jobs/slurm_local.sh status   # sinfo of the rehearsal cluster (exit 1 when it is down)
#   jobs/slurm_local.sh env      # the SLURM_CONF line to export before sbatch / sinfo / submitit
#   jobs/slurm_local.sh stop     # stops both daemons; nothing is left running
#
# Needs Debian's slurm-wlm (22.05: `apt-get install slurm-wlm`); munge is not needed: the rehearsal
# cluster authenticates with auth/none, which only a single-user machine should use. It runs as
# the current user (no root needed): the daemons, their state and logs live under
# PACT_SLURM_DIR (default /tmp/pact-slurm-$USER), and every job runs as that user.
set -euo pipefail
DIR="${PACT_SLURM_DIR:-/tmp/pact-slurm-$(id -un)}"
CONF="$DIR/slurm.conf"
NODE="$(hostname -s)"

need() {
  for tool in slurmctld slurmd sinfo; do
    if ! command -v "$tool" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$tool" ]; then
      echo "slurm_local: $tool not found; install Debian's slurm-wlm (apt-get install slurm-wlm)" >&2
      exit 2
    fi
  done
}

write_conf() {
  mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log"
  local cpus mem_mb user
  cpus="$(nproc)"
  mem_mb="$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)"  # 10 % for the OS
  user="$(id -un)"
  cat >"$CONF" <<EOF
# written by jobs/slurm_local.sh: a one-node rehearsal cluster, nothing else reads it
ClusterName=pact-local
SlurmctldHost=$NODE
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/none
CredType=cred/none
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
SlurmctldPort=${PACT_SLURM_PORT:-16817}
SlurmdPort=$(( ${PACT_SLURM_PORT:-16817} + 1 ))
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
NodeName=$NODE CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=pact Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
}

running() { [ -f "$DIR/$1.pid" ] && kill -0 "$(cat "$DIR/$1.pid")" 2>/dev/null; }

case "${1:-}" in
  start)
    need
    if running slurmctld && running slurmd; then
      echo "slurm_local: already running (SLURM_CONF=$CONF)"; exit 0
    fi
    write_conf
    PATH="$PATH:/usr/sbin"
    SLURM_CONF="$CONF" slurmctld -f "$CONF" -i
    SLURM_CONF="$CONF" slurmd -f "$CONF"
    for _ in $(seq 1 60); do  # the node reports in within a few seconds
      if SLURM_CONF="$CONF" sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
        echo "slurm_local: up, partition pact on $NODE ($(nproc) CPUs); export SLURM_CONF=$CONF"
        exit 0
      fi
      sleep 1
    done
    echo "slurm_local: the node did not come up; logs in $DIR/log" >&2
    exit 1
    ;;
  status)
    running slurmctld && running slurmd || { echo "slurm_local: down"; exit 1; }
    SLURM_CONF="$CONF" sinfo
    ;;
  env)
    echo "export SLURM_CONF=$CONF"
    ;;
  stop)
    for daemon in slurmd slurmctld; do
      if running "$daemon"; then
        kill "$(cat "$DIR/$daemon.pid")"
        for _ in $(seq 1 30); do running "$daemon" || break; sleep 0.5; done
        running "$daemon" && kill -9 "$(cat "$DIR/$daemon.pid")"
      fi
      rm -f "$DIR/$daemon.pid"
    done
    # jobs it had started and that outlived it (slurmstepd), by this cluster's spool dir
    pkill -u "$(id -u)" -f "slurmstepd.*$DIR" 2>/dev/null || true
    echo "slurm_local: stopped"
    ;;
  *)
    echo "usage: jobs/slurm_local.sh start|status|env|stop" >&2
    exit 2
    ;;
esac
