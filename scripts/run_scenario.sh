#!/usr/bin/env bash
# Run one scenario as the node suite: one process per node over DDS, record a bag, analyse it.
#
#   scripts/run_scenario.sh SCENARIO.yaml [--out DIR] [--realtime] [--no-bag] [--duration S]
#
# Starts bag_recorder, rnn_controller, trajectory_publisher, disturbance_injector and plant_sim
# with the scenario as their --params-file (`ros2 run PKG EXE` when a ROS 2 install provides the
# packages, else the console scripts of .venv), in lock-step unless --realtime. plant_sim ends the
# run after the scenario's duration; the others are then stopped with SIGINT, the bag is
# finalised, and `rnn-analyze` writes DIR/metrics.json and the figures. DIR defaults to
# bags/<scenario>-<time>/; the bag is DIR/bag/. Exit code: 0, or the first failing step's.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
[ $# -ge 1 ] || usage
scenario="$1"; shift
out=""; realtime=0; bag=1; duration=""
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out="$2"; shift 2 ;;
        --realtime) realtime=1; shift ;;
        --no-bag) bag=0; shift ;;
        --duration) duration="$2"; shift 2 ;;
        -h|--help) usage ;;
        *) echo "run_scenario.sh: unknown argument $1" >&2; usage ;;
    esac
done
[ -f "$scenario" ] || { echo "run_scenario.sh: error: scenario file '$scenario' does not exist" >&2; exit 2; }
scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"
name="$(basename "$scenario" .yaml)"
[ -n "$out" ] || out="$root/bags/$name-$(date +%Y%m%d-%H%M%S)"
if [ -e "$out/bag" ]; then echo "run_scenario.sh: error: $out/bag exists already" >&2; exit 2; fi
mkdir -p "$out"
out="$(cd "$out" && pwd)"
source "$root/scripts/dds_env.sh"
bin="$root/.venv/bin"

# One command line per node; `ros2 run` where the ROS 2 index knows the package.
runner() {  # runner PKG EXE
    if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix "$1" >/dev/null 2>&1; then
        echo "ros2 run $1 $2"
    else
        echo "$bin/$2"
    fi
}
common=(--ros-args --params-file "$scenario" -p "base_dir:=$(dirname "$scenario")")
[ -n "$duration" ] && common+=(-p "duration:=$duration")
# Real-time: the publishers follow the plant's /clock (wall-paced sim time); the controller
# keeps its own wall-clock timer. Lock-step: stamps carry time; the publishers listen to
# /clock themselves and nobody else needs it.
if [ $realtime = 1 ]; then mode=(-p lockstep:=false); simtime=(-p use_sim_time:=true)
else mode=(-p lockstep:=true); simtime=(); fi
expected="[trajectory_publisher,disturbance_injector,rnn_controller$([ $bag = 1 ] && echo ,bag_recorder)]"

pids=()
stop_all() {
    for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
}
trap 'echo "run_scenario.sh: interrupted" >&2; kill -INT "${plant_pid:-}" 2>/dev/null; stop_all; exit 130' INT TERM

echo "[run_scenario] $name: $([ $realtime = 1 ] && echo real-time || echo lock-step), ROS_DOMAIN_ID=$ROS_DOMAIN_ID, output $out"
if [ $bag = 1 ]; then
    $(runner experiments rnn-record) "${common[@]}" ${simtime[@]+"${simtime[@]}"} -p "output:=$out/bag" \
        -p "ready_topics:=[/joint_states,/effort_controller/commands,/reference,/disturbance,/rnn_controller/state,/rnn_controller/config,/clock]" \
        > "$out/bag_recorder.log" 2>&1 &
    rec_pid=$!
fi
# The controller runs its own wall-clock timer in real-time mode, as on a real arm.
$(runner rnn_controller rnn_controller) "${common[@]}" "${mode[@]}" > "$out/rnn_controller.log" 2>&1 &
pids+=($!)
$(runner trajectory_publisher trajectory_publisher) "${common[@]}" "${mode[@]}" ${simtime[@]+"${simtime[@]}"} > "$out/trajectory_publisher.log" 2>&1 &
pids+=($!)
$(runner disturbance_injector disturbance_injector) "${common[@]}" "${mode[@]}" ${simtime[@]+"${simtime[@]}"} > "$out/disturbance_injector.log" 2>&1 &
pids+=($!)
$(runner plant_sim plant_sim) "${common[@]}" "${mode[@]}" -p "expected_nodes:=$expected" \
    > >(tee "$out/plant_sim.log") 2>&1 &
plant_pid=$!
wait "$plant_pid"; rc=$?
stop_all
if [ $bag = 1 ]; then
    kill -INT "$rec_pid" 2>/dev/null; wait "$rec_pid"; rrc=$?
    tail -n 2 "$out/bag_recorder.log"
    [ $rc = 0 ] && rc=$rrc
fi
if [ $rc != 0 ]; then
    echo "run_scenario.sh: a node failed (exit $rc); logs in $out/*.log" >&2
    exit $rc
fi
if [ $bag = 1 ]; then
    "$bin/rnn-analyze" "$out/bag" --out "$out" || exit $?
fi
echo "[run_scenario] done: $out"
