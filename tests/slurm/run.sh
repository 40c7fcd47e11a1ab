#!/usr/bin/env bash
# The sweep on a real Slurm: installs (only if missing) and starts a single-node Slurm without
# systemd (munged, slurmctld, slurmd; ../shared/notes/slurm-single-node.md), runs the small
# sweep tests/slurm/small.toml locally, submits it as a 4-task job array with
# deploy/slurm/sweep.sbatch, waits (with a timeout), merges the shards, checks that the merged
# runs.csv equals the local one (wall time aside), and stops the daemons by their pids.
# Needs root and apt-get (a Debian/Ubuntu container). Prints the local and Slurm wall times.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
TIMEOUT_S=${SLURM_TEST_TIMEOUT_S:-900}
TASKS=4

[ "$(id -u)" = 0 ] || { echo "tests/slurm/run.sh: needs root (it starts munged and Slurm)" >&2; exit 2; }
export DEBIAN_FRONTEND=noninteractive
missing=()
for pkg in slurmctld slurmd slurm-client munge; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if [ "${#missing[@]}" -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi
[ -x target/release/climb ] || cargo build --release -p climb-cli

work=$(mktemp -d /tmp/climb-slurm-test.XXXXXX)
started_pidfiles=()
stop_daemons() {
  # Stop what this script started, by pid: TERM, then KILL after 10 s.
  for pidfile in /run/slurm/slurmd.pid /run/slurm/slurmctld.pid /run/munge/munged.pid; do
    [ -f "$pidfile" ] || continue
    pid=$(cat "$pidfile")
    case " ${started_pidfiles[*]} " in *" $pidfile "*) ;; *) continue ;; esac
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 1 20); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
    kill -KILL "$pid" 2>/dev/null || true
  done
}
trap stop_daemons EXIT

host=$(hostname -s)
getent hosts "$host" >/dev/null || echo "127.0.0.1 $host" >>/etc/hosts

# munge: a key (the package makes one), its run folder, the daemon.
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  [ -f /etc/munge/munge.key ] || { mungekey --create; chown munge:munge /etc/munge/munge.key; chmod 0400 /etc/munge/munge.key; }
  install -d -o munge -g munge -m 0755 /run/munge
  runuser -u munge -- /usr/sbin/munged
  started_pidfiles+=(/run/munge/munged.pid)
  for _ in $(seq 1 50); do munge -n | unmunge >/dev/null 2>&1 && break; sleep 0.2; done
fi

# Slurm: folders, a one-node configuration, the two daemons.
install -d -o slurm -g slurm /var/spool/slurmctld /var/log/slurm /run/slurm
install -d /var/spool/slurmd
node=$(slurmd -C | head -n 1)
cat >/etc/slurm/slurm.conf <<CONF
ClusterName=ci
SlurmctldHost=$host
SlurmUser=slurm
AuthType=auth/munge
MpiDefault=none
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
$node State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
if ! scontrol ping >/dev/null 2>&1; then
  /usr/sbin/slurmctld
  started_pidfiles+=(/run/slurm/slurmctld.pid)
  sleep 1
  /usr/sbin/slurmd
  started_pidfiles+=(/run/slurm/slurmd.pid)
fi
for _ in $(seq 1 60); do
  state=$(sinfo -h -N -n "$host" -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || { echo "slurm node state '$state', not idle; see /var/log/slurm/" >&2; exit 1; }

sweep=tests/slurm/small.toml
# The local reference, on all cores.
t0=$(date +%s.%N)
target/release/climb sweep "$sweep" --out "$work/local"
t1=$(date +%s.%N)

# The same sweep as a job array, one shard per task.
export CLIMB=$root/target/release/climb
job=$(cd "$work" && sbatch --parsable --array=0-$((TASKS - 1)) "$root/deploy/slurm/sweep.sbatch" "$root/$sweep" "$work/slurm")
deadline=$(( $(date +%s) + TIMEOUT_S ))
while [ -n "$(squeue -h -j "$job" 2>/dev/null)" ]; do
  if [ "$(date +%s)" -gt "$deadline" ]; then
    echo "job $job still queued or running after ${TIMEOUT_S} s" >&2
    scancel "$job" || true
    exit 1
  fi
  sleep 1
done
t2=$(date +%s.%N)
for f in "$work"/climb-sweep-"$job"_*.out; do echo "--- $f"; cat "$f"; done
target/release/climb sweep merge "$work"/slurm/shard-* --out "$work/merged"

strip() { # runs.csv without the wall_time_s column
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_time_s") w = i }
           { out = ""; for (i = 1; i <= NF; i++) if (i != w) out = out (out == "" ? "" : ",") $i; print out }' "$1"
}
if ! diff <(strip "$work/local/runs.csv") <(strip "$work/merged/runs.csv"); then
  echo "FAIL: the Slurm sweep's table differs from the local one" >&2
  exit 1
fi
printf 'slurm sweep: ok (%s runs); local %.1f s, slurm array %.1f s (submit to last task done)\n' \
  "$(($(wc -l <"$work/local/runs.csv") - 1))" "$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')" "$(awk -v a="$t1" -v b="$t2" 'BEGIN { print b - a }')"
rm -rf "$work"
