#!/usr/bin/env bash
# One-node Slurm cluster on this machine, from Debian's packages (Slurm 22.05 on bookworm), for
# tests and for running job arrays locally. Accounting (slurmdbd + MariaDB) is included, so sacct works.
#   scripts/local-slurm.sh start    install what is missing (root only), start every daemon, wait for the node
#   scripts/local-slurm.sh stop     stop slurmd, slurmctld, slurmdbd, MariaDB and munged
#   scripts/local-slurm.sh status   show the daemons and sinfo; exit 0 only if the cluster can take jobs
#   scripts/local-slurm.sh cancel-lost   cancel the jobs listed as running whose processes are gone
#                                        (start does it too)
# Daemons are started directly (no systemd needed: works in containers and VMs without an init).
# Logs: /var/log/slurm/{slurmctld,slurmd,slurmdbd,mariadb}.log and /var/log/munge/munged.log.
set -euo pipefail

PACKAGES=(slurm-wlm slurmdbd munge mariadb-server)
CLUSTER=local
NODE=$(hostname -s 2>/dev/null || echo localhost)
LOGDIR=/var/log/slurm
CONF=/etc/slurm/slurm.conf
DBDCONF=/etc/slurm/slurmdbd.conf
MYSOCK=/run/mysqld/mysqld.sock
DAEMONS=(munged mariadbd slurmdbd slurmctld slurmd)   # start order; stop goes the other way

say() { echo "local-slurm: $*" >&2; }
die() { say "ERROR: $*"; exit 1; }
running() { pgrep -x "$1" >/dev/null 2>&1; }

# sinfo's compact state of our node: idle, mix, alloc, ... ; "idle*" means not responding.
node_state() { sinfo -h -N -n "$NODE" -o '%t' 2>/dev/null | head -n 1; }
healthy() {
  local d
  for d in "${DAEMONS[@]}"; do running "$d" || return 1; done
  [[ $(node_state) =~ ^(idle|mix|alloc|comp)$ ]]
}

# Poll a command four times a second until it succeeds or $1 seconds have passed.
wait_for() {
  local secs=$1 i; shift
  for ((i = 0; i < secs * 4; i++)); do "$@" >/dev/null 2>&1 && return 0; sleep 0.25; done
  return 1
}
not_running() { ! running "$1"; }

# Writes stdin to $1 (mode $2) unless the file already has that content; returns 0 if it changed.
write_if_changed() {
  local tmp; tmp=$(mktemp)
  cat >"$tmp"
  if [[ -f $1 ]] && cmp -s "$tmp" "$1"; then rm -f "$tmp"; return 1; fi
  install -m "$2" -o root -g root "$tmp" "$1"; rm -f "$tmp"; return 0
}

# Stops every process whose name is exactly $1: SIGTERM to each pid, then SIGKILL to stragglers
# after 30 s. Pids are always signalled one by one -- never by (negative) process-group id.
stop_daemon() {
  local name=$1
  running "$name" || return 0
  say "stopping $name"
  signal_each TERM "$name"
  wait_for 30 not_running "$name" && return 0
  say "$name ignored SIGTERM for 30 s, sending SIGKILL"
  signal_each KILL "$name"
}
signal_each() {
  local pid
  for pid in $(pgrep -x "$2"); do
    if [[ $pid =~ ^[0-9]+$ && $pid -gt 1 ]]; then kill -s "$1" "$pid" 2>/dev/null || true; fi
  done
}

install_missing() {
  local missing=() p
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  if [[ $(id -u) != 0 ]]; then
    say "missing packages: ${missing[*]}; as root run:"
    echo "  sudo apt-get update && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${PACKAGES[*]}" >&2
    echo "  sudo bash $0 start" >&2
    exit 1
  fi
  say "installing ${missing[*]} (a minute or two)"
  # Keep the packages' maintainer scripts from starting daemons themselves: this script starts them.
  local policy=/usr/sbin/policy-rc.d
  if [[ ! -e $policy ]]; then
    printf '#!/bin/sh\nexit 101\n' >"$policy"; chmod 755 "$policy"
    trap 'rm -f /usr/sbin/policy-rc.d' EXIT   # removed even if apt-get fails
  fi
  apt-get update -qq
  # No recommends: slurm-wlm-plugins would pull in HDF5, InfluxDB, ... plugins a test cluster does not use.
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

start_munge() {
  if [[ ! -s /etc/munge/munge.key ]]; then
    say "creating /etc/munge/munge.key"
    if command -v mungekey >/dev/null; then mungekey --create --keyfile=/etc/munge/munge.key
    else dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; fi
  fi
  chown munge:munge /etc/munge/munge.key; chmod 0400 /etc/munge/munge.key
  install -d -o munge -g munge -m 0755 /run/munge   # systemd's RuntimeDirectory would make it
  running munged && return 0
  say "starting munged"
  runuser -u munge -- /usr/sbin/munged
  wait_for 10 bash -c 'munge -n | unmunge' || die "munge does not work; see /var/log/munge/munged.log"
}

start_mariadb() {
  install -d -o mysql -g mysql -m 0755 /run/mysqld
  if ! running mariadbd; then
    [[ -d /var/lib/mysql/mysql ]] || mariadb-install-db --user=mysql --datadir=/var/lib/mysql >/dev/null
    say "starting mariadbd"
    # The InnoDB settings are the ones slurmdbd checks for (it logs an error otherwise).
    setsid -f mariadbd --user=mysql --socket="$MYSOCK" --innodb-buffer-pool-size=1024M \
      --innodb-lock-wait-timeout=900 >>"$LOGDIR/mariadb.log" 2>&1 </dev/null
  fi
  wait_for 30 mariadb-admin --socket="$MYSOCK" ping || die "MariaDB did not come up; see $LOGDIR/mariadb.log"
}

start_slurmdbd() {
  # Keep the database password across runs (so the file does not change); make one the first time.
  local pass
  pass=$(sed -n 's/^StoragePass=//p' "$DBDCONF" 2>/dev/null || true)
  [[ -n $pass ]] || pass=$(head -c 18 /dev/urandom | base64 | tr -d '/+=')
  mariadb --socket="$MYSOCK" -u root <<SQL
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$pass';
ALTER USER 'slurm'@'localhost' IDENTIFIED BY '$pass';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
SQL
  # slurmdbd refuses a config file that others can read or that is not owned by its SlurmUser.
  if dbd_conf_text "$pass" | write_if_changed "$DBDCONF" 600; then stop_daemon slurmdbd; fi
  if ! running slurmdbd; then say "starting slurmdbd"; slurmdbd; fi
  wait_for 60 sacctmgr -n list cluster || die "slurmdbd does not answer; see $LOGDIR/slurmdbd.log"
  # slurmctld's ClusterName must be known to slurmdbd before slurmctld starts.
  if ! sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER"; then
    say "registering cluster '$CLUSTER' in the accounting database"
    sacctmgr -i add cluster "$CLUSTER" >/dev/null
  fi
}

dbd_conf_text() {
  cat <<EOF
# Written by scripts/local-slurm.sh
AuthType=auth/munge
DbdHost=localhost
DbdAddr=127.0.0.1
SlurmUser=root
LogFile=$LOGDIR/slurmdbd.log
PidFile=/run/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=localhost
StoragePort=3306
StorageUser=slurm
StoragePass=$1
StorageLoc=slurm_acct_db
EOF
}

slurm_conf_text() {
  local cpus mem_mb
  cpus=$(nproc)
  # RealMemory a bit below the machine's, or slurmd reports less than configured and the node drains.
  mem_mb=$(awk '/^MemTotal:/ { m = int($2 / 1024); print (m > 2048 ? m - 1024 : int(m * 0.9)) }' /proc/meminfo)
  cat <<EOF
# Written by scripts/local-slurm.sh: a one-node test cluster.
ClusterName=$CLUSTER
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# Without a default, a job that asks for no memory gets the whole node and array tasks run one by one.
DefMemPerCPU=$((mem_mb / cpus))
MailProg=/bin/true
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOGDIR/slurmctld.log
SlurmdLogFile=$LOGDIR/slurmd.log
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
JobAcctGatherType=jobacct_gather/linux
JobCompType=jobcomp/none
# Slurm's default timeouts: on a small machine busy with tests, a slurmd that answers a ping
# late must not be marked DOWN (its running tasks would be killed, the rest left pending).
SlurmctldTimeout=120
SlurmdTimeout=300
MessageTimeout=10
KillWait=5
InactiveLimit=0
MinJobAge=300
Waittime=0
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
}

# Jobs Slurm still lists as running whose processes are gone: the machine's processes ended (a
# restart, or a session's end) while the Slurm state on disk survived. The recovered controller
# would count them as running until their time limit, holding the node's CPUs, so nothing else
# (CI's test jobs included) could start. Each such job is cancelled and named; `dempar matrix`
# resubmits its tasks, and a loading task resumes from its checkpoint. A job younger than 10 s
# may not have its slurmstepd yet, so it is left alone.
cancel_lost_jobs() {
  local id shown start now lost=()
  now=$(date +%s)
  while read -r id shown start; do
    [[ $id =~ ^[0-9]+$ ]] || continue
    start=$(date -d "$start" +%s 2>/dev/null) || continue
    ((now - start >= 10)) || continue
    pgrep -f "^slurmstepd: \[$id\." >/dev/null 2>&1 && continue
    lost+=("$id"); say "job $shown is listed as running but none of its processes exists: cancelling it"
  done < <(squeue -h -t RUNNING,COMPLETING,SUSPENDED,CONFIGURING -o '%A %i %S' 2>/dev/null)
  ((${#lost[@]})) || return 0
  scancel "${lost[@]}" || say "scancel failed for ${lost[*]}"
  # Cancelled jobs pass through COMPLETING; the node takes jobs again once they are gone.
  wait_for 60 bash -c "! squeue -h -t RUNNING,COMPLETING -j $(IFS=,; echo "${lost[*]}") | grep -q ." ||
    say "after 60 s Slurm still lists ${lost[*]} as running or completing"
  local pending; pending=$(squeue -h -t PENDING -o '%i' 2>/dev/null | tr '\n' ' ')
  [[ -z $pending ]] || say "still queued, and ahead of any new job: $pending"
}

cmd_start() {
  if healthy; then
    if cmp -s <(slurm_conf_text) "$CONF"; then say "already running and healthy"; cancel_lost_jobs; sinfo >&2; return 0; fi
    [[ $(id -u) == 0 ]] || { say "running, but $CONF is outdated: run as root to apply it"; return 0; }
  fi
  install_missing
  [[ $(id -u) == 0 ]] || { say "the cluster is not running; as root run:  sudo bash $0 start"; exit 1; }
  install -d -m 0755 "$LOGDIR" /var/spool/slurmctld /var/spool/slurmd
  # slurm.conf first: every Slurm command, sacctmgr included, reads it. A changed one needs the
  # Slurm daemons restarted to take effect.
  if slurm_conf_text | write_if_changed "$CONF" 644; then stop_daemon slurmd; stop_daemon slurmctld; fi
  start_munge
  start_mariadb
  start_slurmdbd
  if ! running slurmctld; then say "starting slurmctld"; slurmctld; fi
  if ! running slurmd; then say "starting slurmd"; slurmd; fi
  say "waiting for node $NODE to be idle"
  local state='' i
  for ((i = 0; i < 60; i++)); do
    state=$(node_state)
    if [[ $state =~ ^(idle|mix|alloc|comp)$ ]]; then
      cancel_lost_jobs
      say "cluster '$CLUSTER' is up ($((SECONDS))s)"; sinfo >&2; return 0
    fi
    sleep 1
  done
  scontrol show node "$NODE" 2>/dev/null | grep -i reason >&2 || true
  die "node $NODE is '${state:-unknown}' after 60 s; see $LOGDIR/slurmctld.log and $LOGDIR/slurmd.log"
}

cmd_stop() {
  local i
  if [[ $(id -u) != 0 ]]; then
    for i in "${DAEMONS[@]}"; do running "$i" && die "only root can stop the daemons; run:  sudo bash $0 stop"; done
  fi
  for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
    # A mysqld_safe wrapper (from the package's init script) would restart mariadbd: stop it first.
    [[ ${DAEMONS[i]} == mariadbd ]] && stop_daemon mysqld_safe
    stop_daemon "${DAEMONS[i]}"
  done
  say "stopped"
}

cmd_status() {
  local d
  for d in "${DAEMONS[@]}"; do
    if running "$d"; then printf '%-10s running (pid %s)\n' "$d" "$(pgrep -x "$d" | tr '\n' ' ' | sed 's/ $//')"
    else printf '%-10s not running\n' "$d"; fi
  done
  if running slurmctld; then sinfo 2>&1 || true; fi
  if healthy; then echo "cluster can take jobs"; return 0; fi
  echo "cluster is NOT ready (start it with: sudo bash $0 start)"; return 1
}

case ${1:-} in
  start) cmd_start ;;
  stop) cmd_stop ;;
  status) cmd_status ;;
  cancel-lost) cancel_lost_jobs ;;
  *) echo "usage: $0 start|stop|status|cancel-lost" >&2; exit 2 ;;
esac
