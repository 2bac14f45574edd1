#!/usr/bin/env bash
# Record the suite's topics (msgs_conventions.md) into a rosbag2 bag until Ctrl-C, then print
# the per-topic counts. Extra arguments are appended after --ros-args (e.g. -p max_duration:=30.0,
# -p "topics:=[/joint_states,/effort_controller/commands]").
#
#   scripts/record.sh bags/my_run
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ $# -ge 1 ] || { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
out="$1"; shift
source "$root/scripts/dds_env.sh"
echo "[record] into $out, ROS_DOMAIN_ID=$ROS_DOMAIN_ID (Ctrl-C to stop)" >&2
exec "$root/.venv/bin/rnn-record" --ros-args -p "output:=$out" "$@"
