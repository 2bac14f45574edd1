#!/usr/bin/env bash
# Run one node of the suite with a scenario's parameters (e.g. only the controller, against a
# real arm or another simulator). Extra arguments are appended after --ros-args.
#
#   scripts/run_node.sh rnn_controller scenarios/puma_butterfly.yaml -p lockstep:=false \
#       -r /effort_controller/commands:=/arm_effort_controller/commands
#
# Nodes: trajectory_publisher disturbance_injector rnn_controller plant_sim. Executable: `ros2
# run` where ROS 2 knows the package, else $RNN_VENV/bin (default .venv), else PATH. DDS stays
# on 127.0.0.1 unless CYCLONEDDS_URI is set or RNN_DDS_USE_NETWORK=1 (scripts/dds_env.sh).
# Refuses to start a node whose name already runs on the domain. Ctrl-C: exit 130, SIGTERM: 143.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
me=run_node.sh
usage() { sed -n '2,/^[^#]/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit "${1:-2}"; }
source "$root/scripts/common.sh"
case "${1:-}" in -h|--help) usage 0 ;; esac
[ $# -ge 2 ] || usage
node="$1"; scenario="$2"; shift 2
case "$node" in
    trajectory_publisher|disturbance_injector|rnn_controller|plant_sim) ;;
    *) rnn_die 2 "unknown node '$node' (trajectory_publisher, disturbance_injector, \
rnn_controller, plant_sim)" ;;
esac
[ -f "$scenario" ] || rnn_die 2 "scenario file '$scenario' does not exist"
rnn_need "$node" "$node"; cmd=("${rnn_cmd[@]}")
rnn_need ros2_runtime ros2-dds; rnn_cmd_dds=("${rnn_cmd[@]}")

on_exit() {
    local rc=$?
    trap '' INT TERM
    rnn_stop_all
    rnn_cleanup_tmp
    exit "$rc"
}
trap on_exit EXIT
trap 'trap "" INT TERM; echo "$me: interrupted by SIGINT: stopping $node" >&2; exit 130' INT
trap 'trap "" INT TERM; echo "$me: interrupted by SIGTERM: stopping $node" >&2; exit 143' TERM

source "$root/scripts/dds_env.sh"
if rnn_domain_busy "$node"; then
    rnn_die 1 "a node '$node' already runs on ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}: stop it or \
choose another ROS_DOMAIN_ID"
fi
echo "[run_node] $node, ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, executable: ${cmd[*]}" >&2
echo "[run_node] to reach it from another shell: $(rnn_paste_line)" >&2
rnn_spawn "$node" - "${cmd[@]}" --ros-args --params-file "$scenario" \
    -p "base_dir:=$(cd "$(dirname "$scenario")" && pwd)" "$@"
rnn_wait "$rnn_pid"
exit "$rnn_rc"
