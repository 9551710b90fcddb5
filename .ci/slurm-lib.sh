#!/usr/bin/env bash
# Shared by slurm-up.sh and slurm-down.sh (sourced).

# True if PID is a live (non-zombie) process whose command name is NAME.
alive() {
    local pid="$1" name="$2" stat
    [ -r "/proc/$pid/stat" ] || return 1
    stat="$(cat "/proc/$pid/stat" 2>/dev/null)" || return 1
    # field 3 (after the parenthesised comm) is the state; Z = zombie, i.e. gone
    stat="${stat##*) }"
    [ "${stat%% *}" != Z ] || return 1
    [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ]
}
