#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for the cluster tests (issue 37): Debian's
# slurm-wlm and munge, the configuration, state and logs in one directory (munge's socket in
# one of its own under /tmp), the node's real CPU count, job completions in DIR/jobcomp.log.
#
#   conf=$(bash scripts/local-slurm.sh start DIR)   # starts munged, slurmctld, slurmd; prints DIR/slurm.conf
#   export SLURM_CONF=$conf                         # for sbatch, squeue, sweep --slurm ...
#   bash scripts/local-slurm.sh stop DIR            # stops them (their pid files are in DIR)
#
# Needs root (the daemons run as root, as CI does) and the packages `scripts/install-deps.sh test`
# installs. Exits non-zero with the daemons' log tail when the cluster does not come up.
set -euo pipefail
action=${1:-}
dir=${2:-}
[ -n "$action" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
conf=$dir/slurm.conf

stop() {
  local munge_dir
  munge_dir=$(cat "$dir/munge-dir" 2>/dev/null || true)
  for pid_file in "$dir/slurmd.pid" "$dir/slurmctld.pid" ${munge_dir:+"$munge_dir/munged.pid"}; do
    [ -s "$pid_file" ] || continue
    pid=$(cat "$pid_file")
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    rm -f "$pid_file"
  done
  [ -n "$munge_dir" ] && rm -rf "$munge_dir" "$dir/munge-dir"
  return 0
}

fail() {
  echo "local-slurm: $1" >&2
  for log in "${munge:-/nonexistent}/munged.log" "$dir/slurmctld.log" "$dir/slurmd.log"; do
    [ -s "$log" ] && { echo "--- $log" >&2; tail -n 15 "$log" >&2; }
  done
  stop
  exit 1
}

case $action in
  stop) stop; exit 0 ;;
  start) ;;
  *) echo "usage: $0 start|stop DIR" >&2; exit 2 ;;
esac

[ "$(id -u)" -eq 0 ] || { echo "local-slurm: needs root (the daemons run as root)" >&2; exit 1; }
for binary in munged slurmctld slurmd sbatch; do
  command -v $binary > /dev/null || { echo "local-slurm: $binary is missing: bash scripts/install-deps.sh test installs slurm-wlm and munge" >&2; exit 1; }
done
[ -s /etc/munge/munge.key ] || { echo "local-slurm: /etc/munge/munge.key is missing (the munge package creates it)" >&2; exit 1; }
stop
mkdir -p "$dir/state" "$dir/spool"
# munged runs as the munge user, which may not reach into DIR (a private temporary directory):
# its socket, log and pid live in a directory of their own under /tmp, searchable by all as it wants.
munge=$(mktemp -d /tmp/poce-munge.XXXXXX)
echo "$munge" > "$dir/munge-dir"
chown munge:munge "$munge"
chmod 0755 "$munge"
# Two free ports next to each other for the controller and the node daemon.
port=$(/usr/bin/python3 -c 'import socket
for p in range(16817, 17817, 2):
    try:
        a, b = socket.socket(), socket.socket()
        a.bind(("", p)); b.bind(("", p + 1)); a.close(); b.close(); print(p); break
    except OSError:
        pass')
host=$(hostname -s)
# cred_expire: a requeued job waits this long before it runs again (Slurm's default 120 s).
cat > "$conf" <<EOF
ClusterName=poce-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$munge/munge.socket,cred_expire=10
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/jobcomp.log
MinJobAge=3600
KillWait=10
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
su -s /bin/sh munge -c "munged --socket=$munge/munge.socket --pid-file=$munge/munged.pid --log-file=$munge/munged.log --seed-file=$munge/seed" \
  || fail "munged did not start"
slurmctld -f "$conf" || fail "slurmctld did not start"
slurmd -f "$conf" || fail "slurmd did not start"
for _ in $(seq 100); do
  SLURM_CONF=$conf sinfo -h -o %t 2>/dev/null | grep -q idle && { echo "$conf"; exit 0; }
  sleep 0.2
done
fail "the node did not come up idle within 20 s"
