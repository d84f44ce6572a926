#!/usr/bin/env bash
# A one-node SLURM cluster on localhost for the cluster tests, from Debian's
# slurm-wlm and munge: a fresh munge key, munged, slurmctld and slurmd, all
# as root, with proctrack/linuxproc and task/none (no cgroups), their state,
# sockets and logs under one folder and their ports chosen free.
#   source slurm_cluster.sh; slurm_start WORK_DIR; ...; slurm_stop
# slurm_start exports SLURM_CONF for sbatch and squeue. slurm_stop ends the
# three daemons by the process ids they were started with, and nothing else.
# slurm_missing prints what is missing (empty when all is there).

slurm_missing() {
  local missing=()
  for c in munged slurmctld slurmd sbatch sinfo scontrol; do
    command -v "$c" >/dev/null 2>&1 || missing+=("$c")
  done
  [ "$(id -u)" -eq 0 ] || missing+=("root (slurmd runs jobs as root here)")
  echo "${missing[*]}"
}

# A TCP port on 127.0.0.1 that nothing listens on.
_slurm_free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

_slurm_wait() {  # _slurm_wait SECONDS WHAT COMMAND...: polls until COMMAND succeeds
  local seconds=$1 what=$2
  shift 2
  for _ in $(seq $((seconds * 5))); do
    if "$@" >/dev/null 2>&1; then return 0; fi
    sleep 0.2
  done
  echo "slurm_cluster: $what did not come up in ${seconds} s; logs in $SLURM_WORK" >&2
  tail -20 "$SLURM_WORK"/*.log >&2 || true
  return 1
}

slurm_start() {
  SLURM_WORK=$1
  rm -rf "$SLURM_WORK"
  mkdir -p "$SLURM_WORK"/{munge,state,spool}
  chmod 700 "$SLURM_WORK/munge"
  dd if=/dev/urandom of="$SLURM_WORK/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$SLURM_WORK/munge/munge.key"
  local socket=$SLURM_WORK/munge/munge.socket
  munged --force --foreground --key-file="$SLURM_WORK/munge/munge.key" --socket="$socket" \
    --pid-file="$SLURM_WORK/munge/munged.pid" --seed-file="$SLURM_WORK/munge/munged.seed" \
    --log-file="$SLURM_WORK/munged.log" >>"$SLURM_WORK/munged.log" 2>&1 &
  SLURM_MUNGED_PID=$!
  _slurm_wait 20 munged test -S "$socket" || return 1

  local host ctld_port slurmd_port
  host=$(hostname -s)
  ctld_port=$(_slurm_free_port)
  slurmd_port=$(_slurm_free_port)
  export SLURM_CONF=$SLURM_WORK/slurm.conf
  cat >"$SLURM_CONF" <<CONF
ClusterName=calibtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdParameters=config_overrides
StateSaveLocation=$SLURM_WORK/state
SlurmdSpoolDir=$SLURM_WORK/spool
SlurmctldPidFile=$SLURM_WORK/slurmctld.pid
SlurmdPidFile=$SLURM_WORK/slurmd.pid
SlurmctldLogFile=$SLURM_WORK/slurmctld.log
SlurmdLogFile=$SLURM_WORK/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=calib Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  slurmctld -D -i -f "$SLURM_CONF" >>"$SLURM_WORK/slurmctld.out" 2>&1 &
  SLURM_CTLD_PID=$!
  _slurm_wait 30 slurmctld scontrol ping || return 1
  slurmd -D -f "$SLURM_CONF" >>"$SLURM_WORK/slurmd.out" 2>&1 &
  SLURM_SLURMD_PID=$!
  _slurm_wait 60 "the node ($host idle)" sh -c "sinfo -h -N -o %T | grep -qx idle" || return 1
}

slurm_stop() {
  local pid
  for pid in ${SLURM_SLURMD_PID:-} ${SLURM_CTLD_PID:-} ${SLURM_MUNGED_PID:-}; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in ${SLURM_SLURMD_PID:-} ${SLURM_CTLD_PID:-} ${SLURM_MUNGED_PID:-}; do
    wait "$pid" 2>/dev/null || true
  done
  SLURM_SLURMD_PID= SLURM_CTLD_PID= SLURM_MUNGED_PID=
}
