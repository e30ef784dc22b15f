#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for testing the script that
# `cargo xtask experiments --emit slurm` writes (`cargo xtask slurm-check` drives it).
#
#   scripts/slurm-local.sh start    install slurm-wlm and munge if missing (as root, with apt-get),
#                                   write slurm.conf, start munged, slurmctld and slurmd, and wait
#                                   until the node is idle; a no-op when it is already up
#   scripts/slurm-local.sh stop     stop slurmd and slurmctld (and munged, if `start` started it)
#   scripts/slurm-local.sh status   print the daemons and `sinfo`; exit 0 when the node takes jobs
#   scripts/slurm-local.sh env      print the `export SLURM_CONF=...` line that sbatch, squeue,
#                                   scancel and scontrol need to find this cluster
#
# Everything lives in a state folder, $VTS_SLURM_STATE (default /tmp/vts-slurm): slurm.conf,
# cgroup.conf, the controller's saved state, the spool, the pid files and the logs. Nothing under
# /etc/slurm is written. The node is this host with its CPUs and memory; processes are tracked
# by process group (no cgroups, which containers often lack), and jobs run at the niceness
# $VTS_SLURM_NICE (default 10) so that they yield to interactive work.
#
# The daemons run as root: slurmd must, to start jobs for their users. Tested with Debian 12's
# slurm-wlm 22.05.
set -euo pipefail

# Absolute: the daemons change directory, and slurmstepd rereads the config by this path.
STATE="$(realpath -m "${VTS_SLURM_STATE:-/tmp/vts-slurm}")"
NICE="${VTS_SLURM_NICE:-10}"
CONF="$STATE/slurm.conf"
export SLURM_CONF="$CONF"
MUNGE_SOCKET=/run/munge/munge.socket.2

log() { echo "slurm-local: $*" >&2; }
die() {
  log "error: $*"
  exit 1
}

# The pid in a pid file, if that process is alive.
alive() {
  local pid
  pid="$(cat "$1" 2>/dev/null || true)"
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null
}

munge_up() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

node_state() { sinfo -h -N -o '%T' 2>/dev/null | head -n 1 || true; }

install_packages() {
  local missing=()
  for cmd in munged slurmctld slurmd sbatch; do
    command -v "$cmd" >/dev/null 2>&1 || missing+=("$cmd")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  [ "$(id -u)" -eq 0 ] || die "${missing[*]} not found: install slurm-wlm and munge (as root: apt-get install slurm-wlm munge)"
  command -v apt-get >/dev/null 2>&1 || die "${missing[*]} not found and no apt-get: install slurm-wlm and munge"
  log "installing slurm-wlm and munge with apt-get"
  DEBIAN_FRONTEND=noninteractive apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends slurm-wlm munge
}

write_config() {
  local host cpus mem line
  host="$(hostname -s)"
  # `slurmd -C` prints this node's line as slurm.conf wants it (CPUs, sockets, cores, memory).
  line="$(slurmd -C 2>/dev/null | head -n 1 || true)"
  if [[ "$line" != NodeName=* ]]; then
    cpus="$(nproc)"
    mem="$(free -m | awk '/^Mem:/ { print $2 }')"
    line="NodeName=$host CPUs=$cpus RealMemory=$mem"
  fi
  mkdir -p "$STATE/ctld" "$STATE/spool" "$STATE/log"
  cat >"$CONF.new" <<EOF
# Written by scripts/slurm-local.sh: a one-node cluster for testing job scripts.
ClusterName=vts-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire also delays a requeued job's restart (120 s by default).
AuthInfo=socket=$MUNGE_SOCKET,cred_expire=10
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MpiDefault=none
# Process groups, not cgroups: a container rarely lets slurmd manage cgroups.
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
# Without a database, finished jobs are listed in this file (sacct needs slurmdbd).
JobCompType=jobcomp/filetxt
JobCompLoc=$STATE/log/jobcomp.txt
SchedulerType=sched/backfill
# Look at pending jobs every few seconds (60 s by default), so a requeued job restarts soon.
SchedulerParameters=sched_interval=5,bf_interval=5
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# Forget ended jobs quickly, so that squeue shows only live ones; check --signal often.
MinJobAge=5
KillWait=10
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
JobRequeue=1
$line State=UNKNOWN NodeAddr=127.0.0.1
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  mv "$CONF.new" "$CONF"
  cat >"$STATE/cgroup.conf" <<EOF
# Written by scripts/slurm-local.sh. No plugin uses cgroups here (proctrack/pgid, task/none),
# but slurmd 22.05 loads a cgroup plugin regardless and has no "disabled" one yet.
CgroupPlugin=autodetect
EOF
}

start_munge() {
  if munge_up; then
    return 0
  fi
  [ "$(id -u)" -eq 0 ] || die "munged is not running, and starting it needs root"
  if [ ! -s /etc/munge/munge.key ]; then
    log "creating /etc/munge/munge.key"
    install -d -o munge -g munge -m 0700 /etc/munge
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
  fi
  install -d -o munge -g munge -m 0755 /run/munge
  log "starting munged"
  runuser -u munge -- munged
  touch "$STATE/started-munged"
  for _ in $(seq 1 50); do
    munge_up && return 0
    sleep 0.2
  done
  die "munged did not come up (see /var/log/munge/munged.log)"
}

start() {
  install_packages
  mkdir -p "$STATE"
  if alive "$STATE/slurmctld.pid" && alive "$STATE/slurmd.pid"; then
    case "$(node_state)" in
    idle | mixed | allocated)
      log "already up ($(node_state)); export SLURM_CONF=$CONF"
      return 0
      ;;
    esac
  fi
  [ "$(id -u)" -eq 0 ] || die "starting slurmctld and slurmd needs root"
  # The daemons read the config only at start, so it is rewritten only while they are down.
  if ! alive "$STATE/slurmctld.pid" && ! alive "$STATE/slurmd.pid"; then
    write_config
  fi
  start_munge
  if ! alive "$STATE/slurmctld.pid"; then
    log "starting slurmctld"
    slurmctld -f "$CONF" || die "slurmctld did not start; see $STATE/log/slurmctld.log"
  fi
  if ! alive "$STATE/slurmd.pid"; then
    log "starting slurmd (jobs at nice $NICE)"
    nice -n "$NICE" slurmd -f "$CONF" || die "slurmd did not start; see $STATE/log/slurmd.log"
  fi
  local state=""
  for _ in $(seq 1 120); do
    state="$(node_state)"
    case "$state" in
    idle | mixed | allocated)
      log "up: node $(hostname -s) $state; export SLURM_CONF=$CONF"
      return 0
      ;;
    down* | drain* | fail*)
      # A node saved as down by an earlier controller: it is back.
      scontrol update NodeName="$(hostname -s)" State=RESUME >/dev/null 2>&1 || true
      ;;
    esac
    sleep 1
  done
  die "the node is '${state:-not listed}' after 120 s; see $STATE/log/slurmctld.log and slurmd.log"
}

stop_pidfile() {
  local name="$1" file="$2" pid
  if alive "$file"; then
    pid="$(cat "$file")"
    log "stopping $name ($pid)"
    kill "$pid"
    for _ in $(seq 1 50); do
      kill -0 "$pid" 2>/dev/null || return 0
      sleep 0.2
    done
    log "$name ($pid) ignored SIGTERM; sending SIGKILL"
    kill -9 "$pid" 2>/dev/null || true
  fi
}

stop() {
  stop_pidfile slurmd "$STATE/slurmd.pid"
  stop_pidfile slurmctld "$STATE/slurmctld.pid"
  if [ -f "$STATE/started-munged" ]; then
    stop_pidfile munged /run/munge/munged.pid
    rm -f "$STATE/started-munged"
  fi
  log "stopped"
}

status() {
  local up=0
  for d in slurmctld slurmd; do
    if alive "$STATE/$d.pid"; then
      echo "$d: running ($(cat "$STATE/$d.pid"))"
    else
      echo "$d: not running"
      up=1
    fi
  done
  if munge_up; then echo "munged: running"; else
    echo "munged: not running"
    up=1
  fi
  if [ $up -eq 0 ]; then
    echo "SLURM_CONF=$CONF"
    sinfo -N -l || up=1
    case "$(node_state)" in idle | mixed | allocated) ;; *) up=1 ;; esac
  fi
  return $up
}

case "${1:-}" in
start) start ;;
stop) stop ;;
status) status ;;
env) echo "export SLURM_CONF=$CONF" ;;
*)
  echo "usage: $0 start|stop|status|env   (state in \$VTS_SLURM_STATE, default /tmp/vts-slurm)" >&2
  exit 2
  ;;
esac
