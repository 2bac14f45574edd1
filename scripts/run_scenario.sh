#!/usr/bin/env bash
# Run one scenario as the node suite: one process per node over DDS, record a bag, analyse it.
#
#   scripts/run_scenario.sh SCENARIO.yaml [--out DIR] [--realtime] [--no-bag] [--duration S]
#                                         [--namespace NS] [--composed]
#
# Starts bag_recorder, rnn_controller, trajectory_publisher, disturbance_injector and plant_sim
# with the scenario as their --params-file (`ros2 run PKG EXE` when a ROS 2 install provides the
# packages, else $RNN_VENV/bin (default .venv), else the console scripts on PATH), in lock-step
# unless --realtime. plant_sim ends the run after the scenario's duration (or S seconds); the
# others are then stopped with one SIGINT each, the bag is finalised, and `rnn-analyze` writes
# DIR/metrics.json and the figures. If any node exits early, the others are stopped at once, the
# recorder last so that the bag stays readable up to the failure, and its own error line (or the
# signal that killed it) is printed; exit code non-zero. (A node that hangs in lock-step makes
# plant_sim stop after its command_timeout, naming the silent topic and node.)
# Ctrl-C (exit 130) or SIGTERM (143) stops every process within
# about a second. DIR defaults to bags/<scenario>-<time>/; the bag is DIR/bag/. DIR must be new,
# empty, or an earlier output of this script (marked by DIR/.rnn-run), whose files it replaces.
# Refuses to start when nodes of the suite already run on the ROS_DOMAIN_ID you set; without
# one, it draws a random free one. --namespace NS runs the whole suite under NS (-r __ns:=NS:
# its topics are NS/joint_states, ..., its recorder records them, rnn-analyze reads them), so
# several suites can share one domain. --composed runs the four nodes in one process instead
# (`rnn-compose`, as a ROS 2 component container: one executor, intra-process delivery between
# them; log DIR/composed.log); the recorder stays a process of its own and records every topic
# over DDS as before. Exit code: 0, or the first failing step's.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
me=run_scenario.sh
usage() { sed -n '2,/^[^#]/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit "${1:-2}"; }
source "$root/scripts/common.sh"

[ $# -ge 1 ] || usage
scenario=""; out=""; realtime=0; bag=1; duration=""; ns=""; composed=0
while [ $# -gt 0 ]; do
    case "$1" in
        --out|--duration|--namespace)
            [ $# -ge 2 ] && [ -n "$2" ] || rnn_die 2 "$1 needs a value (see --help)"
            case "$1" in --out) out="$2" ;; --duration) duration="$2" ;; *) ns="$2" ;; esac
            shift 2 ;;
        --realtime) realtime=1; shift ;;
        --no-bag) bag=0; shift ;;
        --composed) composed=1; shift ;;
        -h|--help) usage 0 ;;
        -*) rnn_die 2 "unknown option '$1' (see --help)" ;;
        *) [ -z "$scenario" ] || rnn_die 2 "one scenario only, got '$scenario' and '$1'"
           scenario="$1"; shift ;;
    esac
done
[ -n "$scenario" ] || rnn_die 2 "no scenario file given (see --help)"
[ -f "$scenario" ] || rnn_die 2 "scenario file '$scenario' does not exist"
if [ -n "$duration" ]; then
    # ROS 2 types parameters by their literal: plant_sim's duration is a double, so 2 -> 2.0.
    duration="$(rnn_positive_double --duration "$duration")" || exit 2
fi
if [ -n "$ns" ]; then
    [[ "$ns" =~ ^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$ ]] || \
        rnn_die 2 "--namespace '$ns' is not a ROS 2 namespace (e.g. /left)"
    ns="/${ns#/}"
fi
scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"
name="$(basename "$scenario" .yaml)"

# -- executables ----------------------------------------------------------------------------
rnn_need rnn_controller rnn_controller; cmd_ctrl=("${rnn_cmd[@]}")
rnn_need trajectory_publisher trajectory_publisher; cmd_traj=("${rnn_cmd[@]}")
rnn_need disturbance_injector disturbance_injector; cmd_dist=("${rnn_cmd[@]}")
rnn_need plant_sim plant_sim; cmd_plant=("${rnn_cmd[@]}")
if [ $composed = 1 ]; then rnn_need node_suite rnn-compose; cmd_compose=("${rnn_cmd[@]}"); fi
if [ $bag = 1 ]; then
    rnn_need experiments rnn-record; cmd_rec=("${rnn_cmd[@]}")
    rnn_need experiments rnn-analyze; cmd_analyze=("${rnn_cmd[@]}")
fi
rnn_need ros2_runtime ros2-dds; rnn_cmd_dds=("${rnn_cmd[@]}")

# -- cleanup on every path ------------------------------------------------------------------
finished=0
on_exit() {
    local rc=$?
    trap '' INT TERM
    rnn_stop_all
    rnn_cleanup_tmp
    [ "$finished" = 0 ] || rnn_mark_outputs
    exit "$rc"
}
on_signal() {  # on_signal NAME CODE
    trap '' INT TERM
    echo "$me: interrupted by SIG$1: stopping every process$([ -n "$out" ] && [ "$finished" = 1 ] \
        && echo "; logs$([ $bag = 1 ] && echo " and bag") in $out")" >&2
    exit "$2"
}
trap on_exit EXIT
trap 'on_signal INT 130' INT
trap 'on_signal TERM 143' TERM

# -- output directory: new, empty, or an earlier output of this script ----------------------
marker=.rnn-run
[ -n "$out" ] || out="$root/bags/$name-$(date +%Y%m%d-%H%M%S)"
if [ -e "$out" ] && [ ! -d "$out" ]; then rnn_die 2 "--out '$out' exists and is not a directory"; fi
if [ -d "$out" ] && [ ! -f "$out/$marker" ] && [ -n "$(ls -A -- "$out")" ]; then
    rnn_die 2 "'$out' is not empty and not an output of $me (no $marker in it): \
choose another --out or empty it"
fi

# -- DDS domain: never join a domain where nodes of the suite already run --------------------
ours=()
for n in trajectory_publisher disturbance_injector rnn_controller plant_sim bag_recorder; do
    ours+=("${ns#/}${ns:+/}$n")
done
chosen=0
[ -n "${ROS_DOMAIN_ID:-}" ] || [ "${RNN_DDS_USE_NETWORK:-0}" = 1 ] && chosen=1
source "$root/scripts/dds_env.sh"
if [ $chosen = 1 ]; then
    if rnn_domain_busy "${ours[@]}"; then
        rnn_die 1 "nodes of a running suite are already on ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0} \
($rnn_busy): stop that run or choose another ROS_DOMAIN_ID"
    fi
else
    for try in 1 2 3 4 5; do
        rnn_domain_busy "${ours[@]}" || break
        [ $try -lt 5 ] || rnn_die 1 "nodes of other runs on every ROS_DOMAIN_ID tried (last \
$ROS_DOMAIN_ID: $rnn_busy): set a free ROS_DOMAIN_ID yourself"
        unset ROS_DOMAIN_ID
        source "$root/scripts/dds_env.sh"
    done
fi

mkdir -p -- "$out" 2>/dev/null || rnn_die 2 "cannot create the output directory '$out'"
out="$(cd "$out" && pwd)" || rnn_die 2 "cannot enter the output directory '$out'"
[ -w "$out" ] || rnn_die 2 "the output directory '$out' is not writable"
if [ -f "$out/$marker" ]; then
    # Replace only what the earlier run wrote (listed in the marker), nothing of anyone else's.
    while IFS= read -r entry; do
        [[ "$entry" =~ ^[A-Za-z0-9_+-][A-Za-z0-9_.+-]*$ ]] || continue
        rm -rf -- "${out:?}/$entry" || rnn_die 1 "cannot remove '$out/$entry' of an earlier run"
    done < <(grep -v '^#' "$out/$marker")
fi
[ ! -e "$out/bag" ] || rnn_die 2 "'$out/bag' exists and was not written by $me"
mapfile -t before < <(ls -A -- "$out")
rnn_mark_outputs() {  # the marker lists what this run wrote (what the next run may replace)
    local entry keep
    {
        echo "# written by scripts/$me: what it wrote here, replaced by its next run into it"
        for entry in bag pids "${logs[@]}"; do echo "$entry"; done
        while IFS= read -r entry; do
            keep=1
            for b in "$marker" "$marker.tmp" bag pids "${logs[@]}" ${before[@]+"${before[@]}"}; do
                [ "$entry" != "$b" ] || keep=0
            done
            [ $keep = 0 ] || echo "$entry"
        done < <(ls -A -- "$out")
    } >"$out/$marker.tmp" && mv -f -- "$out/$marker.tmp" "$out/$marker"
}
logs=(bag_recorder.log rnn_controller.log trajectory_publisher.log disturbance_injector.log
      plant_sim.log composed.log)
finished=1
rnn_mark_outputs || rnn_die 1 "cannot write into '$out'"
rnn_pidfile="$out/pids"
: >"$rnn_pidfile" || rnn_die 1 "cannot write '$rnn_pidfile'"

# -- the run --------------------------------------------------------------------------------
common=(--ros-args --params-file "$scenario" -p "base_dir:=$(dirname "$scenario")")
[ -z "$ns" ] || common+=(-r "__ns:=$ns")
[ -z "$duration" ] || common+=(-p "duration:=$duration")
# Real-time: the publishers follow the plant's /clock (wall-paced sim time); the controller
# keeps its own wall-clock timer. Lock-step: stamps carry time; the publishers listen to
# /clock themselves and nobody else needs it.
if [ $realtime = 1 ]; then mode=(-p lockstep:=false); simtime=(-p use_sim_time:=true)
else mode=(-p lockstep:=true); simtime=(); fi
expected="[trajectory_publisher,disturbance_injector,rnn_controller$([ $bag = 1 ] && echo ,bag_recorder)]"

echo "[run_scenario] $name${ns:+ in $ns}: $([ $realtime = 1 ] && echo real-time || echo lock-step), \
$([ $composed = 1 ] && echo "four nodes in one process (composed), ")ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}, output $out"
echo "[run_scenario] executables: ${rnn_sources[*]}"
echo "[run_scenario] to use ros2-dds (or ros2) on this run from another shell: $(rnn_paste_line)"
echo "[run_scenario] starting the nodes; they load, compile the controller's solver and" \
    "discover each other before plant_sim starts the run (up to ~20 s the first time)"

nodes=()
declare -A node_of=()
start_node() {  # start_node NAME CMD...
    local n="$1"; shift
    : >"$out/$n.log" || rnn_die 1 "cannot write '$out/$n.log'"
    rnn_spawn "$n" "$out/$n.log" "$@"
    nodes+=("$rnn_pid"); node_of[$rnn_pid]="$n"
}
if [ $bag = 1 ]; then
    start_node bag_recorder "${cmd_rec[@]}" "${common[@]}" ${simtime[@]+"${simtime[@]}"} \
        -p "output:=$out/bag" \
        -p "ready_topics:=[$ns/joint_states,$ns/effort_controller/commands,$ns/reference,$ns/disturbance,$ns/rnn_controller/state,$ns/rnn_controller/config,/clock]"
    rec_pid=$rnn_pid
fi
# The controller runs its own wall-clock timer in real-time mode, as on a real arm.
# Every node waits for its peers (the plant for every node's ready) up to 120 s: on a loaded
# machine loading and compiling may take longer than a node's default 30 s, and a node that
# fails ends the run at once anyway.
mode+=(-p match_timeout:=120.0)
plant_args=(-p "expected_nodes:=$expected")
if [ $composed = 1 ]; then
    # One process; the arguments after a --node NAME apply to that node alone. It ends when
    # the plant's run is over (closing and flushing the other three), like plant_sim alone.
    simnode=()
    [ $realtime = 0 ] || simnode=(--ros-args "${simtime[@]}")
    start_node composed "${cmd_compose[@]}" "${common[@]}" "${mode[@]}" \
        --node rnn_controller \
        --node trajectory_publisher ${simnode[@]+"${simnode[@]}"} \
        --node disturbance_injector ${simnode[@]+"${simnode[@]}"} \
        --node plant_sim --ros-args "${plant_args[@]}"
    main_name=composed
else
    start_node rnn_controller "${cmd_ctrl[@]}" "${common[@]}" "${mode[@]}"
    start_node trajectory_publisher "${cmd_traj[@]}" "${common[@]}" "${mode[@]}" \
        ${simtime[@]+"${simtime[@]}"}
    start_node disturbance_injector "${cmd_dist[@]}" "${common[@]}" "${mode[@]}" \
        ${simtime[@]+"${simtime[@]}"}
    start_node plant_sim "${cmd_plant[@]}" "${common[@]}" "${mode[@]}" "${plant_args[@]}"
    main_name=plant_sim
fi
plant_pid=$rnn_pid
# The plant's progress on the terminal, as it writes it.
rnn_spawn tail - tail -n +1 -s 0.1 --pid="$plant_pid" -f "$out/$main_name.log"
tail_pid=$rnn_pid

# Whichever node exits first decides: the plant at the end of the run, or a failure.
which=""
wait -n -p which "${nodes[@]}"; rc=$?
failed="${node_of[$which]:-}"
if [ "$failed" != "$main_name" ] || [ $rc != 0 ]; then
    # Every other process at once, then the recorder with the grace of a normal end, so that
    # it closes the bag: readable (rnn-analyze, any MCAP reader) up to the failure.
    others=()
    for p in "${rnn_pids[@]}"; do [ "$p" = "${rec_pid:-}" ] || others+=("$p"); done
    rnn_stop "$rnn_grace" "${others[@]}"
    [ -z "${rec_pid:-}" ] || rnn_stop 10 "$rec_pid"
    [ -n "$failed" ] || rnn_die 1 "lost track of the nodes (exit $rc); logs in $out"
    how="exited (code $rc)"
    if [ "$rc" -gt 128 ]; then
        how="was killed by SIG$(kill -l $((rc - 128)) 2>/dev/null || echo $((rc - 128))) (code $rc)"
    fi
    echo "$me: $failed $how before the run ended: $(rnn_error_line "$out/$failed.log")" >&2
    echo "$me: stopped every other process; logs in $out/*.log$([ $bag = 1 ] && \
        echo ", the bag (up to the failure) in $out/bag")" >&2
    [ $rc != 0 ] || rc=1
    exit "$rc"
fi
rnn_await 2 "$tail_pid" || rnn_stop 0 "$tail_pid"
others=()
for p in "${nodes[@]}"; do
    [ "$p" = "$plant_pid" ] || [ "$p" = "${rec_pid:-}" ] || others+=("$p")
done
rnn_stop 5 "${others[@]}"
if [ $bag = 1 ]; then
    rnn_stop 10 "$rec_pid"
    rnn_wait "$rec_pid"
    tail -n 2 "$out/bag_recorder.log"
    if [ "$rnn_rc" != 0 ]; then
        rnn_die "$rnn_rc" "bag_recorder exited with code $rnn_rc: \
$(rnn_error_line "$out/bag_recorder.log")"
    fi
    rnn_spawn rnn-analyze - "${cmd_analyze[@]}" "$out/bag" --out "$out" ${ns:+--namespace "$ns"}
    rnn_wait "$rnn_pid"
    [ "$rnn_rc" = 0 ] || rnn_die "$rnn_rc" "rnn-analyze failed (exit $rnn_rc)"
fi
echo "[run_scenario] done: $out"
