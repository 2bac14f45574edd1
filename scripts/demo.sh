#!/usr/bin/env bash
# The main job: set up .venv, run the PUMA 560 butterfly scenario as the node suite (one process
# per node over DDS on 127.0.0.1, lock-step), record its bag, and print the report.
#   bash scripts/demo.sh [OUT_DIR]        (default out/demo; the bag is OUT_DIR/bag)
# OUT_DIR must be new, empty or an earlier output of run_scenario.sh (nothing else is deleted).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
me=demo.sh
source "$root/scripts/common.sh"
case "${1:-}" in -h|--help) sed -n '2,5p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
[ $# -le 1 ] || rnn_die 2 "one output directory at most, got $#"
out="${1:-$root/out/demo}"

on_exit() {
    local rc=$?
    trap '' INT TERM
    rnn_stop_all 5  # run_scenario.sh stops its own nodes within its own bounded time
    exit "$rc"
}
trap on_exit EXIT
trap 'exit 130' INT   # run_scenario.sh prints the one line about it
trap 'rnn_first_signal=TERM; exit 143' TERM

step() {  # step CMD...: run one step (interruptible at once), stop at the first failing one
    rnn_spawn "$1" - "$@"
    rnn_wait "$rnn_pid"
    [ "$rnn_rc" = 0 ] || exit "$rnn_rc"
}
echo "[demo] checking the project's .venv (scripts/setup.sh; a few minutes the first time)"
step bash "$root/scripts/setup.sh"
echo "[demo] PUMA 560 butterfly, 20 s of simulated time, one process per node (≈ 40 s)"
step bash "$root/scripts/run_scenario.sh" "$root/scenarios/puma_butterfly.yaml" --out "$out"
echo "figures: $out/overview.png (and $out/*.png); metrics: $out/metrics.json; bag: $out/bag"
