#!/usr/bin/env bash
# Starts a single-node Slurm cluster on this machine (Debian's slurm-wlm and munge, as
# root), for the sweep's job-array test: munged, slurmctld and slurmd with every core in one
# partition, state under $SLURM_DIR (default /tmp/swarmlight-slurm). Prints the SLURM_CONF
# to export. Stop it with: kill $(cat $SLURM_DIR/*.pid) $(cat /run/munge/munged.pid)
#
#   apt-get install -y slurm-wlm munge
#   export SLURM_CONF=$(bash assets/scripts/slurm-single-node.sh)
set -euo pipefail
dir=${SLURM_DIR:-/tmp/swarmlight-slurm}
mkdir -p "$dir/state" "$dir/spool"
host=$(hostname -s)
cpus=$(nproc)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
cat > "$dir/slurm.conf" <<CONF
ClusterName=swarmlight
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
mkdir -p /etc/munge /var/log/munge /run/munge /var/lib/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
fi
chown -R munge:munge /etc/munge /var/log/munge /run/munge /var/lib/munge
chmod 400 /etc/munge/munge.key
if ! munge -n >/dev/null 2>&1; then
  runuser -u munge -- munged >&2 || munged --force >&2
fi
export SLURM_CONF="$dir/slurm.conf"
pgrep -x slurmctld >/dev/null || slurmctld -f "$SLURM_CONF" >&2
pgrep -x slurmd >/dev/null || slurmd -f "$SLURM_CONF" >&2
for _ in $(seq 1 60); do
  if sinfo -h -o %T 2>/dev/null | grep -q idle; then
    echo "$SLURM_CONF"
    exit 0
  fi
  sleep 1
done
echo "slurm did not come up within 60 s; see $dir/*.log" >&2
exit 1
