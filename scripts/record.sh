#!/usr/bin/env bash
# Record the suite's topics (msgs_conventions.md) into a rosbag2 bag until Ctrl-C, then print
# the per-topic counts. Extra arguments are appended after --ros-args (e.g. -p max_duration:=30.0,
# -p "topics:=[/joint_states,/effort_controller/commands]"). Uses rnn-record from `ros2 run`,
# $RNN_VENV/bin (default .venv) or PATH. Ctrl-C: bag finalised, exit 130 (SIGTERM: 143).
#
#   scripts/record.sh bags/my_run
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
me=record.sh
usage() { sed -n '2,/^[^#]/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit "${1:-2}"; }
source "$root/scripts/common.sh"
case "${1:-}" in -h|--help) usage 0 ;; "") usage ;; esac
out="$1"; shift
rnn_need experiments rnn-record; cmd=("${rnn_cmd[@]}")

on_exit() {
    local rc=$?
    trap '' INT TERM
    rnn_stop_all 2  # the recorder closes its open split file and metadata.yaml
    exit "$rc"
}
trap on_exit EXIT
trap 'trap "" INT TERM; echo "$me: stopping the recorder (SIGINT)" >&2; exit 130' INT
trap 'trap "" INT TERM; echo "$me: stopping the recorder (SIGTERM)" >&2; exit 143' TERM

source "$root/scripts/dds_env.sh"
echo "[record] into $out, ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, executable: ${cmd[*]}" \
    "(Ctrl-C to stop)" >&2
rnn_spawn bag_recorder - "${cmd[@]}" --ros-args -p "output:=$out" "$@"
rnn_wait "$rnn_pid"
exit "$rnn_rc"
