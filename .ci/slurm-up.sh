#!/usr/bin/env bash
# Bring up a real single-node Slurm (Debian's packages) for CI, as root, without systemd.
#
# Usage:  bash .ci/slurm-up.sh && . "${SLURM_SCRATCH:-/tmp/wheelflat-slurm}/env"
#         ... sbatch / squeue / scontrol / sinfo ...
#         bash .ci/slurm-down.sh
#
# Idempotent: if the daemons it started earlier (listed in $SLURM_SCRATCH/pids) are still
# alive, answer, and use the same slurm.conf, they are reused; otherwise they are stopped
# and started afresh.
# Writes:  $SLURM_SCRATCH/slurm.conf   the config (Debian's default /etc/slurm/slurm.conf is not touched)
#          $SLURM_SCRATCH/env          `export SLURM_CONF=...` for the caller to source
#          $SLURM_SCRATCH/pids         "PID NAME" lines, in start order, for slurm-down.sh
#          $SLURM_SCRATCH/log/*.log    daemon logs (*.out: this start's stderr, shown on failure)
# On failure it prints why, stops what its pids file lists, and exits 1.
# Knobs:   SLURM_SCRATCH (default /tmp/wheelflat-slurm), SLURM_UP_TIMEOUT (seconds per wait, default 60),
#          SLURM_EXTRA_CONF (extra slurm.conf lines appended verbatim, e.g. "MinJobAge=10")
set -Eeuo pipefail

SCRATCH="${SLURM_SCRATCH:-/tmp/wheelflat-slurm}"
TIMEOUT="${SLURM_UP_TIMEOUT:-60}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
CONF="$SCRATCH/slurm.conf"
PIDS="$SCRATCH/pids"
LOG="$SCRATCH/log"
started=()   # slurm daemons started by this run (their *.out is shown on failure)

log() { echo "slurm-up: $*" >&2; }

# On failure: say why, show the daemons' output (their -D stderr, which also holds errors
# printed before the log file is opened, e.g. slurm.conf parse errors), stop whatever this
# scratch folder's pids file lists (so a failed start leaves nothing running), exit non-zero.
die() {
    # inside $(...) just fail; the outer shell reports and cleans up once
    if [ "$BASH_SUBSHELL" -gt 0 ]; then exit 1; fi
    trap - ERR
    set +e
    log "FAILED: $*"
    local d
    for d in "${started[@]}"; do
        if [ -s "$LOG/$d.out" ]; then
            echo "----- tail -n 25 $LOG/$d.out -----" >&2
            tail -n 25 "$LOG/$d.out" >&2
        fi
    done
    if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && [ -s /var/log/munge/munged.log ]; then
        echo "----- tail -n 15 /var/log/munge/munged.log -----" >&2
        tail -n 15 /var/log/munge/munged.log >&2
    fi
    bash "$HERE/slurm-down.sh"
    exit 1
}
trap 'die "command failed (line $LINENO): $BASH_COMMAND"' ERR

[ "$(id -u)" -eq 0 ] || die "must run as root"

# alive PID NAME: from slurm-lib.sh
. "$HERE/slurm-lib.sh"

# PIDs of live (non-zombie) processes named NAME, space-separated.
procs_named() {
    local d out=""
    for d in /proc/[0-9]*; do
        if alive "${d#/proc/}" "$1"; then out+="${d#/proc/} "; fi
    done
    echo "${out% }"
}

# Poll CMD (a string for eval) until it succeeds or TIMEOUT seconds pass.
wait_for() {
    local what="$1" cmd="$2" i
    for ((i = 0; i < TIMEOUT * 2; i++)); do
        if eval "$cmd" >/dev/null 2>&1; then
            log "$what after ~$((i / 2)) s"
            return 0
        fi
        sleep 0.5
    done
    return 1
}

# --- 1. packages -------------------------------------------------------------------
PKGS=(munge slurmctld slurmd slurm-client)
missing=()
for p in "${PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$' || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
    log "installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null || die "apt-get update failed"
    apt-get install -y -q --no-install-recommends "${PKGS[@]}" >/dev/null || die "apt-get install failed"
fi

mkdir -p "$SCRATCH" "$LOG" "$SCRATCH/state" "$SCRATCH/spool"

# --- 2. munge ----------------------------------------------------------------------
munged_pid=""
if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "munged already running"
    # keep ownership of a munged that an earlier run of this script started
    if [ -f "$PIDS" ]; then munged_pid="$(awk '$2 == "munged" {print $1}' "$PIDS")"; fi
    if [ -n "$munged_pid" ] && ! alive "$munged_pid" munged; then munged_pid=""; fi
else
    install -d -o munge -g munge -m 755 /run/munge
    install -d -o munge -g munge -m 700 /var/log/munge /var/lib/munge
    if [ ! -s /etc/munge/munge.key ]; then   # the package normally creates it
        install -d -o munge -g munge -m 700 /etc/munge
        runuser -u munge -- /usr/sbin/mungekey --create || die "cannot create /etc/munge/munge.key"
    fi
    runuser -u munge -- /usr/sbin/munged || die "munged did not start"
    wait_for "munge works" 'munge -n | unmunge' || die "munge -n | unmunge still fails"
    munged_pid="$(cat /run/munge/munged.pid 2>/dev/null || true)"
    log "started munged (pid ${munged_pid:-?})"
    if [ -n "$munged_pid" ]; then   # record it at once, first line, so it is stopped last
        { echo "$munged_pid munged"; grep -v ' munged$' "$PIDS" 2>/dev/null || true; } > "$PIDS.tmp"
        mv "$PIDS.tmp" "$PIDS"
    fi
fi

# --- 3. slurm.conf -----------------------------------------------------------------
host="$(hostname -s 2>/dev/null || hostname)"
node="$(slurmd -C | head -n1)"                       # "NodeName=HOST CPUs=... RealMemory=..."
case "$node" in NodeName=*) ;; *) die "unexpected 'slurmd -C' output: $node" ;; esac
new_conf="$(cat <<EOF
# Generated by .ci/slurm-up.sh: single-node Slurm for CI, no cgroups, no accounting.
ClusterName=wheelflat
MailProg=/bin/true
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=$SCRATCH/state
SlurmdSpoolDir=$SCRATCH/spool
SlurmctldPidFile=$SCRATCH/slurmctld.pid
SlurmdPidFile=$SCRATCH/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
${node} NodeAddr=127.0.0.1
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
${SLURM_EXTRA_CONF:-}
EOF
)"

# Daemons and clients all read $SLURM_CONF (Debian's compiled-in default is /etc/slurm/slurm.conf).
export SLURM_CONF="$CONF"
printf 'export SLURM_CONF=%q\n' "$CONF" > "$SCRATCH/env"

# --- 4. reuse running daemons if they are ours, healthy and on the same config ----------
ctld_pid=""; slurmd_pid=""
if [ -f "$PIDS" ]; then
    ctld_pid="$(awk '$2 == "slurmctld" {print $1}' "$PIDS")"
    slurmd_pid="$(awk '$2 == "slurmd" {print $1}' "$PIDS")"
fi
if [ -n "$ctld_pid" ] && [ -n "$slurmd_pid" ] \
    && alive "$ctld_pid" slurmctld && alive "$slurmd_pid" slurmd \
    && [ -f "$CONF" ] && [ "$(cat "$CONF")" = "$new_conf" ] \
    && scontrol ping 2>/dev/null | grep -q 'is UP' \
    && [ "$(sinfo -h -N -o %T 2>/dev/null)" = idle ]; then
    log "reusing running slurmctld (pid $ctld_pid) and slurmd (pid $slurmd_pid)"
    exit 0
fi

# Not reusable: stop whatever an earlier run left (keeping our munged), then start afresh.
if [ -f "$PIDS" ] && grep -qv ' munged$' "$PIDS"; then
    log "stopping daemons of an earlier run"
    grep -v ' munged$' "$PIDS" > "$PIDS.tmp" || true
    mv "$PIDS.tmp" "$PIDS"
    bash "$HERE/slurm-down.sh"
fi
for name in slurmctld slurmd; do
    others="$(procs_named "$name")"
    if [ -n "$others" ]; then
        die "a $name not started by this script is running (pid $others); stop it first"
    fi
done

printf '%s\n' "$new_conf" > "$CONF"
: > "$PIDS"
if [ -n "$munged_pid" ]; then echo "$munged_pid munged" >> "$PIDS"; fi

# --- 5. start the daemons ------------------------------------------------------------
# start NAME ARGS...: runs the daemon NAME in the background, detached from the caller's stdio so a
# CI pipe is not held open (*.out is this start's output), records its pid in $PIDS and in $pid.
start() {
    local name=$1
    shift
    "$name" "$@" </dev/null >"$LOG/$name.out" 2>&1 &
    pid=$!
    echo "$pid $name" >> "$PIDS"
    started+=("$name")
    log "started $name (pid $pid)"
}

start slurmctld -D -i
ctld_pid=$pid
# shellcheck disable=SC2016  # expanded later by eval
wait_for "slurmctld UP" 'alive $ctld_pid slurmctld && scontrol ping | grep -q "is UP"' \
    || die "slurmctld not UP within ${TIMEOUT} s ($(scontrol ping 2>&1 | head -n1 || true))"

start slurmd -D
slurmd_pid=$pid
# shellcheck disable=SC2016
wait_for "node idle" 'alive $slurmd_pid slurmd && [ "$(sinfo -h -N -o %T)" = idle ]' \
    || die "node not idle within ${TIMEOUT} s (state: $(sinfo -h -N -o %T 2>&1 | tr '\n' ' ' || true))"

log "Slurm is up; now run: . $SCRATCH/env"
