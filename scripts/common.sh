# Sourced by run_scenario.sh, run_node.sh, record.sh and demo.sh (needs $root and $me set):
# where the suite's executables are, and processes that each get exactly one signal and are
# all stopped, by pid, within a bounded time on every path out of the script.
#
# Executables, in this order: `ros2 run PKG EXE` where a ROS 2 install knows the package; else
# $RNN_VENV/bin (default: the project's .venv) if it holds EXE; else EXE on PATH (any pip or
# conda install of the project).

rnn_venv="${RNN_VENV:-$root/.venv}"
declare -A _rnn_ros2_pkg=()
rnn_sources=()

rnn_die() {  # rnn_die CODE MESSAGE: one error line, then the EXIT trap stops what was started
    echo "$me: error: $2" >&2
    exit "$1"
}

# rnn_resolve PKG EXE: sets the array rnn_cmd to the command line that starts EXE of PKG, and
# records where it came from (rnn_sources). Fails (status 1) when EXE is nowhere.
rnn_resolve() {
    local pkg="$1" exe="$2" src
    if [ -z "${_rnn_ros2_pkg[$pkg]+x}" ]; then
        _rnn_ros2_pkg[$pkg]=0
        if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix "$pkg" >/dev/null 2>&1; then
            _rnn_ros2_pkg[$pkg]=1
        fi
    fi
    if [ "${_rnn_ros2_pkg[$pkg]}" = 1 ]; then
        rnn_cmd=(ros2 run "$pkg" "$exe"); src="ros2 run"
    elif [ -x "$rnn_venv/bin/$exe" ]; then
        rnn_cmd=("$rnn_venv/bin/$exe"); src="$rnn_venv/bin"
    elif src="$(command -v "$exe")"; then
        rnn_cmd=("$src"); src="PATH ($(dirname "$src"))"
    else
        return 1
    fi
    case " ${rnn_sources[*]-} " in *" $src "*) ;; *) rnn_sources+=("$src") ;; esac
}

# rnn_need PKG EXE: rnn_resolve or one error line naming what to install.
rnn_need() {
    rnn_resolve "$1" "$2" || rnn_die 2 "'$2' not found (no ROS 2 package '$1', \
no $rnn_venv/bin/$2, not on PATH): run scripts/setup.sh, or pip install the project, or set RNN_VENV"
}

rnn_pids=()    # every process started by rnn_spawn, in start order
rnn_pidfile="" # if set, rnn_spawn appends "NAME PID" lines to it

# rnn_spawn NAME LOG CMD...: start CMD in the background in its own process group, with the
# default signal dispositions (a non-interactive shell would start it with SIGINT ignored), so
# that a terminal's Ctrl-C reaches only the script, which forwards exactly one SIGINT. Output
# goes to LOG ("-": the script's own stdout/stderr). Sets rnn_pid.
rnn_spawn() {
    local name="$1" log="$2"; shift 2
    set -m
    if [ "$log" = - ]; then "$@" </dev/null & else "$@" </dev/null >"$log" 2>&1 & fi
    rnn_pid=$!
    set +m
    rnn_pids+=("$rnn_pid")
    [ -z "$rnn_pidfile" ] || echo "$name $rnn_pid" >>"$rnn_pidfile"
}

rnn_alive() {  # rnn_alive PID: true while any process of PID's process group lives
    kill -0 -- "-$1" 2>/dev/null || kill -0 "$1" 2>/dev/null
}

# rnn_await GRACE PID...: true once every PID's process group is gone, false after GRACE s.
rnn_await() {
    local polls p alive
    polls=$(awk -v g="$1" 'BEGIN { printf "%d", g / 0.05 + 1 }'); shift
    while :; do
        alive=0
        for p in "$@"; do rnn_alive "$p" && { alive=1; break; }; done
        [ $alive = 1 ] || return 0
        polls=$((polls - 1))
        [ "$polls" -gt 0 ] || return 1
        sleep 0.05
    done
}

# rnn_stop GRACE PID...: SIGINT to each one's process group (exactly one signal for each process,
# as a terminal's Ctrl-C gives it: `ros2 run` waits only 0.25 s for a child that did not get the
# SIGINT too, then kills it), up to GRACE s for all of them to exit, then SIGTERM to the groups,
# up to 0.5 s, then SIGKILL. Returns when all are gone. A script that passes on a SIGTERM it got
# sets rnn_first_signal=TERM. Its stderr is closed off: bash reports a
# job it reaps after SIGTERM/SIGKILL ("Killed") at its next command, and that is no news here.
rnn_stop() {
    local grace="$1" p sig first=1; shift
    local left=()
    for p in "$@"; do rnn_alive "$p" && left+=("$p"); done
    [ ${#left[@]} -gt 0 ] || return 0
    for sig in "${rnn_first_signal:-INT}" TERM KILL; do
        if [ $first = 0 ]; then
            rnn_await "$grace" "${left[@]}" && return 0
            grace=0.5
        fi
        first=0
        for p in "${left[@]}"; do
            kill "-$sig" -- "-$p" 2>/dev/null || kill "-$sig" "$p" 2>/dev/null
        done
    done
    rnn_await 1 "${left[@]}"
    return 0
} 2>/dev/null

# rnn_stop_all [GRACE]: stop every process this script started (reverse order); GRACE
# defaults to $rnn_grace (0.6 s: a node answers SIGINT in ~0.1-0.3 s).
rnn_grace=0.6
rnn_stop_all() {
    local rev=() i
    for ((i = ${#rnn_pids[@]} - 1; i >= 0; i--)); do rev+=("${rnn_pids[i]}"); done
    [ ${#rev[@]} -eq 0 ] || rnn_stop "${1:-$rnn_grace}" "${rev[@]}"
}

# rnn_wait PID: wait for PID (signals still run their traps at once); sets rnn_rc.
rnn_wait() {
    rnn_rc=0
    wait "$1" || rnn_rc=$?
}

# rnn_error_line LOG: the node's own error line from its log ("NAME: error: ..."), else its
# last line.
rnn_error_line() {
    local line
    line="$(grep -E '^[A-Za-z0-9_-]+: error: ' "$1" 2>/dev/null | tail -n 1)"
    [ -n "$line" ] || line="$(grep -v '^[[:space:]]*$' "$1" 2>/dev/null | tail -n 1)"
    echo "${line:-(no output)}"
}

# rnn_positive_double NAME VALUE: VALUE as a ROS 2 double literal (2 -> 2.0), or an error line.
rnn_positive_double() {
    local v="$2"
    if ! [[ "$v" =~ ^([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?$ ]] \
        || ! awk -v d="$v" 'BEGIN { exit !(d + 0 > 0 && d + 0 < 1e300) }'; then
        rnn_die 2 "$1 expects a positive number of seconds, got '$v'"
    fi
    awk -v d="$v" 'BEGIN { s = sprintf("%.15g", d + 0); if (s !~ /[.e]/) s = s ".0";
        else if (s ~ /e/ && s !~ /\./) sub(/e/, ".0e", s); print s }'
}

# rnn_domain_busy NAME...: true if nodes of these names already run on this ROS_DOMAIN_ID
# (a short discovery with `ros2-dds node list`, command in rnn_cmd_dds); sets rnn_busy to them.
rnn_tmp=""
rnn_domain_busy() {
    local n
    [ -n "$rnn_tmp" ] || rnn_tmp="$(mktemp)" || rnn_die 1 "cannot create a temporary file"
    rnn_spawn ros2-dds "$rnn_tmp" "${rnn_cmd_dds[@]}" node list --spin-time 0.5
    rnn_wait "$rnn_pid"
    [ "$rnn_rc" = 0 ] || rnn_die 1 "'ros2-dds node list' failed: $(rnn_error_line "$rnn_tmp")"
    rnn_busy=""
    for n in "$@"; do
        ! grep -qFx "/$n" "$rnn_tmp" || rnn_busy+="${rnn_busy:+ }$n"
    done
    [ -n "$rnn_busy" ]
}

rnn_cleanup_tmp() { [ -z "$rnn_tmp" ] || rm -f -- "$rnn_tmp"; }

# rnn_paste_line: what to paste into another shell to reach this run's DDS domain.
rnn_paste_line() {
    if [ "${RNN_DDS_USE_NETWORK:-0}" = 1 ]; then
        printf 'export RNN_DDS_USE_NETWORK=1%s' "${ROS_DOMAIN_ID:+ ROS_DOMAIN_ID=$ROS_DOMAIN_ID}"
    else
        printf 'export ROS_DOMAIN_ID=%s' "$ROS_DOMAIN_ID"
    fi
    printf '; source %q\n' "$root/scripts/dds_env.sh"
}
