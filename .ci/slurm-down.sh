#!/usr/bin/env bash
# Stop exactly the daemons that .ci/slurm-up.sh started, as listed in $SLURM_SCRATCH/pids
# ("PID NAME" lines): TERM, wait up to 10 s, then KILL. Never fails because one is gone.
# A PID is only signalled while it still names the same program (guards against PID reuse).
set -euo pipefail

SCRATCH="${SLURM_SCRATCH:-/tmp/wheelflat-slurm}"
PIDS="$SCRATCH/pids"

log() { echo "slurm-down: $*" >&2; }

# alive PID NAME: a live (non-zombie) process of that name.
. "$(cd "$(dirname "$0")" && pwd)/slurm-lib.sh"

if [ ! -s "$PIDS" ]; then
    log "nothing to stop ($PIDS missing or empty)"
    rm -f "$PIDS"
    exit 0
fi

# Read "PID NAME" lines; stop in reverse start order (slurmd, slurmctld, munged).
pids=(); names=()
while read -r pid name _; do
    case "$pid" in '' | *[!0-9]*) continue ;; esac
    pids=("$pid" "${pids[@]}"); names=("${name:-}" "${names[@]}")
done < "$PIDS"

for i in "${!pids[@]}"; do
    if alive "${pids[$i]}" "${names[$i]}"; then
        log "TERM ${names[$i]} (pid ${pids[$i]})"
        kill -TERM "${pids[$i]}" 2>/dev/null || true
    fi
done

# Wait up to 10 s for all of them, then KILL the rest.
for ((t = 0; t < 20; t++)); do
    left=0
    for i in "${!pids[@]}"; do
        if alive "${pids[$i]}" "${names[$i]}"; then left=1; fi
    done
    [ "$left" -eq 0 ] && break
    sleep 0.5
done
for i in "${!pids[@]}"; do
    if alive "${pids[$i]}" "${names[$i]}"; then
        log "KILL ${names[$i]} (pid ${pids[$i]}) after 10 s"
        kill -KILL "${pids[$i]}" 2>/dev/null || true
    fi
done

rm -f "$PIDS"
log "stopped"
