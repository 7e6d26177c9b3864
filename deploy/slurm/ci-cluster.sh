#!/usr/bin/env bash
# Bring up a single-node Slurm cluster on this machine, for CI and the Slurm end-to-end test
# (tests/tests/fleet_slurm.rs). Debian 12, run as root; no systemd needed (daemons are started
# by hand). Idempotent: a second run finds everything up and changes nothing.
#
#   sudo bash deploy/slurm/ci-cluster.sh          # install, configure, start, wait for the node
#   sudo bash deploy/slurm/ci-cluster.sh --stop   # stop the daemons (by their pid files)
set -euo pipefail

log() { echo "ci-cluster: $*" >&2; }
[ "$(id -u)" = 0 ] || { log "run as root"; exit 1; }

CONF=/etc/slurm/slurm.conf
PIDS=/run/slurm

stop_pidfile() {
  local f=$1
  if [ -s "$f" ]; then
    local pid
    pid=$(cat "$f")
    if kill -0 "$pid" 2>/dev/null; then kill "$pid" && log "stopped $(basename "$f" .pid) ($pid)"; fi
    rm -f "$f"
  fi
}

if [ "${1:-}" = "--stop" ]; then
  stop_pidfile $PIDS/slurmd.pid
  stop_pidfile $PIDS/slurmctld.pid
  stop_pidfile /run/munge/munged.pid
  exit 0
fi

# 1. Packages (apt starts no services here: policy-rc.d / no systemd).
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  log "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

# 2. munge: key, runtime dir, daemon.
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  log "creating the munge key"
  mungekey --create
  chown munge:munge /etc/munge/munge.key
  chmod 0400 /etc/munge/munge.key
fi
# A pid file counts only if its process is alive (not a zombie) and is the daemon it names:
# after a machine's processes were killed, stale pid files may point at reused pids.
running() {
  local pid
  [ -s "$1" ] || return 1
  pid=$(cat "$1")
  [ -r "/proc/$pid/stat" ] || return 1
  [ "$(awk '{print $3}' "/proc/$pid/stat")" != Z ] || return 1
  case "$(cat "/proc/$pid/comm" 2>/dev/null)" in "$(basename "$1" .pid)"*) return 0 ;; esac
  return 1
}
if ! running /run/munge/munged.pid; then
  log "starting munged"
  runuser -u munge -- /usr/sbin/munged
fi
for _ in $(seq 1 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
munge -n | unmunge >/dev/null || { log "munge does not work"; exit 1; }

# 3. Slurm directories and configuration.
install -d -o slurm -g slurm -m 0755 $PIDS /var/spool/slurmd /var/spool/slurmctld /var/log/slurm
host=$(hostname -s)
# The node line exactly as slurmd detects it (a larger RealMemory would drain the node).
node=$(slurmd -C | head -n 1)
case "$node" in NodeName=*) ;; *) log "unexpected 'slurmd -C' output: $node"; exit 1 ;; esac
new=$(mktemp)
cat >"$new" <<CONF
# Written by deploy/slurm/ci-cluster.sh: one node, no cgroups, no accounting.
ClusterName=grainfrac-ci
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=slurm
SlurmdUser=root
AuthType=auth/munge
CryptoType=crypto/munge
MpiDefault=none
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=/var/log/slurm/jobcomp.log
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
SlurmctldPidFile=$PIDS/slurmctld.pid
SlurmdPidFile=$PIDS/slurmd.pid
SlurmdSpoolDir=/var/spool/slurmd
StateSaveLocation=/var/spool/slurmctld
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=60
MinJobAge=300
KillWait=30
${node} NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
changed=0
if ! cmp -s "$new" "$CONF"; then
  install -d /etc/slurm
  install -m 0644 "$new" "$CONF"
  changed=1
  log "wrote $CONF"
fi
rm -f "$new"

# 4. Daemons (they detach); restart them if the configuration changed.
if [ $changed = 1 ]; then
  stop_pidfile $PIDS/slurmd.pid
  stop_pidfile $PIDS/slurmctld.pid
  sleep 0.5
fi
if ! running $PIDS/slurmctld.pid; then log "starting slurmctld"; /usr/sbin/slurmctld; fi
if ! running $PIDS/slurmd.pid; then log "starting slurmd"; /usr/sbin/slurmd; fi

# 5. Wait for the controller and an idle node (resume it if an earlier run left it drained).
for i in $(seq 1 100); do
  out=$(scontrol ping 2>/dev/null || true)
  case "$out" in *UP*) break ;; esac
  [ "$i" = 100 ] && { log "slurmctld does not answer; see /var/log/slurm/slurmctld.log"; exit 1; }
  sleep 0.2
done
for i in $(seq 1 150); do
  state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1 || true)
  case "$state" in
    idle*|mixed*|allocated*|completing*) log "up: node $host is $state"; exit 0 ;;
    drain*|down*) scontrol update NodeName="$host" State=RESUME 2>/dev/null || true ;;
  esac
  sleep 0.2
done
log "node never became idle (state: ${state:-unknown}); see /var/log/slurm/slurmd.log"
exit 1
