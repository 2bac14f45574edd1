#!/usr/bin/env bash
# Run one node of the suite with a scenario's parameters (e.g. only the controller, against a
# real arm or another simulator). Extra arguments are appended after --ros-args.
#
#   scripts/run_node.sh rnn_controller scenarios/puma_butterfly.yaml -p lockstep:=false \
#       -r /effort_controller/commands:=/arm_effort_controller/commands
#
# Nodes: trajectory_publisher disturbance_injector rnn_controller plant_sim. DDS stays on
# 127.0.0.1 unless CYCLONEDDS_URI is set or RNN_DDS_USE_NETWORK=1 (scripts/dds_env.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ $# -ge 2 ] || { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
node="$1"; scenario="$2"; shift 2
case "$node" in
    trajectory_publisher|disturbance_injector|rnn_controller|plant_sim) ;;
    *) echo "run_node.sh: error: unknown node '$node'" >&2; exit 2 ;;
esac
[ -f "$scenario" ] || { echo "run_node.sh: error: scenario file '$scenario' does not exist" >&2; exit 2; }
source "$root/scripts/dds_env.sh"
echo "[run_node] $node, ROS_DOMAIN_ID=$ROS_DOMAIN_ID" >&2
exec "$root/.venv/bin/$node" --ros-args --params-file "$scenario" -p "base_dir:=$(cd "$(dirname "$scenario")" && pwd)" "$@"
