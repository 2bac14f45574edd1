"""Node-fault campaign: a real-time suite on the PUMA butterfly (plant_sim, rnn_controller,
trajectory_publisher, disturbance_injector as separate processes, tests/fault_suite.py) in which
each node in turn is killed with SIGKILL mid-run and restarted with the same command line, and
the controller is stopped (SIGSTOP) for a while and continued, one fault after the other.

    .venv/bin/python benchmarks/fault_campaign.py [--faults plant_sim,rnn_controller,...]
        [--down 0.5] [--stop 2.0] [--hold 1.0] [--no-anchor] [--rate 1000] [--recorder]
        [--out DIR]

The publishers get ``epoch`` (their t = 0, the wall time at launch) on their command line, so
a restarted one resumes where its path is (``--no-anchor``: it starts the path again).
``--recorder`` adds rnn-record (into DIR/bag), killed and restarted last; its own lines about
the bag (resuming, written, lost) are printed at the end. Before each fault the tracking level
is measured over 2 s: max(1e-3 m, 1.2 × the largest ‖e‖), since a loaded machine tracks worse
without any fault. Per fault it prints: the time from the
restart (or SIGCONT) to the first command of the controller and to the first *control*
instant (a command computed from a joint state and the reference: a ``/rnn_controller/state``
record; the safe command has none); the time until ‖e‖ is back under the level and under
1e-3 m, each for ``--hold`` s without a break; the largest ‖e‖ from the fault to then; the
largest distance between the reference the controller used and the path at that state's
stamp ("path off"); whether a joint left its angle or velocity limits or a command its torque
limits; whether any process exited (other than the one killed) or a stream (joint states,
reference, control records, commands) stayed silent for 10 s once the arm was back. For SIGSTOP
also how many records after SIGCONT answer a joint state that was older than the state
timeout at SIGCONT, and how old the oldest was (a backlog would be many, up to the stop's
length old; the one command the controller was computing when it was stopped is finished
and sent after SIGCONT: at most one). The machine's load (``uptime``) is printed per fault,
before and after.
Exit status 1 if a requirement is missed (no command within 2 s of the restart, not back
within 60 s, a bound exceeded, a crash or a silent stream). Under load the plant steps late
and the arm tracks worse without any fault; the figures are the machine's as much as the
suite's: compare them with the load printed beside them.
Needs the loopback DDS environment (``source scripts/dds_env.sh`` with a private domain).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fault_suite import NODES, RECORDER, CommandMonitor, Suite  # noqa: E402

import ros2_runtime as rt  # noqa: E402
from node_suite import QOS_RELIABLE, wait_until  # noqa: E402

#: Faults in campaign order: a node name is kill -9 + restart; ``stop:NODE`` is SIGSTOP/SIGCONT.
FAULTS = (*NODES, "stop:rnn_controller")
ON_PATH_M = 1e-3
RESUME_S = 2.0  # the requirement: commands again within this of the restart
STATE_TIMEOUT_S = 0.1  # the controller's state_timeout (its default, the scenario's)
SILENT_S = 10.0  # a stream with nothing for this long (awaited) counts as a hang
STREAMS = ("joint_states", "reference", "record", "commands")


@dataclass
class FaultResult:
    fault: str
    down_s: float
    first_command_s: float | None = None  # restart → first controller command
    first_control_s: float | None = None  # restart → first control instant (state record)
    level_m: float = ON_PATH_M  # max(1e-3 m, the tracking level before the fault)
    back_s: float | None = None  # restart → ‖e‖ < level (and staying there)
    on_path_s: float | None = None  # restart → ‖e‖ < 1e-3 m (and staying there)
    max_error_m: float = 0.0
    bounds: list[str] = field(default_factory=list)
    #: the largest excess beyond an angle [rad] / velocity [rad/s] limit (0: none)
    excess: dict[str, float] = field(default_factory=lambda: {"angle": 0.0, "velocity": 0.0})
    crashes: list[str] = field(default_factory=list)
    silent: list[str] = field(default_factory=list)
    acted_age_s: float | None = None  # SIGSTOP: oldest state acted on after SIGCONT
    #: SIGSTOP: records after SIGCONT on states already older than the state timeout then
    stale_acts: int = 0
    path_offset_m: float | None = None  # after the restart: max ‖r_d − path(stamp − epoch)‖
    load: str = ""
    t_restart: float = 0.0  # monotonic time of the restart (SIGCONT)
    #: the restarted node's start-up phases from its log: s after the launch (started: matched)
    startup: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return (
            self.first_command_s is not None
            and self.first_command_s <= RESUME_S
            and self.back_s is not None
            and not self.bounds
            and not self.crashes
            and not self.silent
        )


class Watch:
    """What the campaign observes from its own node: the controller's commands (checked by
    :class:`CommandMonitor`), its state records (‖e‖, the state stamp acted on), the plant's
    joint states (angle and velocity limits) and the reference (that it flows)."""

    def __init__(self, node: Any) -> None:
        from rnn_controller.state_record import parse_state_record

        self.node = node
        self.cmds = CommandMonitor(node)
        #: per record: (monotonic, ‖e‖, state age at reception [s], state stamp [s], r_d)
        self.errors: list[tuple[float, float, float, float, list[float]]] = []
        #: level [m] → since when every record had ‖e‖ under it (None: the newest did not)
        self.below_since: dict[float, float | None] = {ON_PATH_M: None}
        self.last: dict[str, float] = {}
        self.violations: list[tuple[str, float, str]] = []  # (kind, excess, what)
        F = rt.get_message_type("std_msgs/msg/Float64MultiArray")

        def on_record(m: Any) -> None:
            now = time.monotonic()
            rec = parse_state_record([(d.label, d.size) for d in m.layout.dim], m.data)
            e = rec["e"]
            stamp = float(rec["stamp_ns"][0]) * 1e-9
            norm = math.sqrt(sum(x * x for x in e))
            self.errors.append((now, norm, time.time() - stamp, stamp, list(rec["r_d"])))
            for level, since in self.below_since.items():
                if norm >= level:
                    self.below_since[level] = None
                elif since is None:
                    self.below_since[level] = now
            self.last["record"] = now

        def on_state(m: Any) -> None:
            now = time.monotonic()
            self.last["joint_states"] = now
            cfg = self.cmds.config
            if cfg is None:
                return
            lim = cfg["limits"]
            for what, vals, lo, hi in (
                ("angle", m.position, lim["position_lower"], lim["position_upper"]),
                ("velocity", m.velocity, lim["velocity_lower"], lim["velocity_upper"]),
            ):
                for i, (v, a, b) in enumerate(zip(vals, lo, hi)):
                    if not a - 1e-6 <= v <= b + 1e-6:
                        over = max(a - v, v - b)
                        self.violations.append((what, over, f"joint {i + 1} {what} {v:.4f}"))

        def on_ref(_m: Any) -> None:
            self.last["reference"] = time.monotonic()

        node.create_subscription(F, "/rnn_controller/state", on_record, QOS_RELIABLE(100))
        node.create_subscription(
            rt.get_message_type("sensor_msgs/msg/JointState"),
            "/joint_states",
            on_state,
            QOS_RELIABLE(10),
        )
        node.create_subscription(
            rt.get_message_type("trajectory_msgs/msg/MultiDOFJointTrajectory"),
            "/reference",
            on_ref,
            QOS_RELIABLE(100),
        )

    def spin(self, cond: Any, timeout: float) -> bool:
        return wait_until(cond, [self.node], timeout)

    def watch_level(self, level: float) -> None:
        self.below_since.setdefault(level, None)

    def restart_levels(self) -> None:
        """From now on: every level's run of records under it starts with the next record."""
        for level in self.below_since:
            self.below_since[level] = None

    def under_since(self, t0: float, hold: float, level: float = ON_PATH_M) -> float | None:
        """The first time ≥ t0 from which ‖e‖ < ``level`` (one of :meth:`watch_level`'s) has
        held for ``hold`` s up to the newest record without a break (None if not yet)."""
        since = self.below_since[level]
        if since is None or not self.errors:
            return None
        start = max(since, t0)
        return start if self.errors[-1][0] - start >= hold else None

    def level(self, window: float) -> float:
        """max(1e-3 m, 1.2 × the largest ‖e‖ of the last ``window`` s): what "on the path"
        means on this machine now (a loaded machine tracks worse without any fault)."""
        self.spin(lambda: not self.quiet(time.monotonic()), SILENT_S)  # records flow
        self.errors.clear()
        self.spin(lambda: False, window)
        worst = max((e for _, e, *_ in self.errors), default=math.inf)
        return max(ON_PATH_M, 1.2 * worst)

    def quiet(self, t: float) -> list[str]:
        """The streams with nothing received in the 0.5 s before monotonic time ``t``."""
        last = {**self.last, "commands": self.cmds.last_rx}
        return [k for k in STREAMS if t - last.get(k, 0.0) > 0.5]

    def silent(self, timeout: float) -> list[str]:
        """Awaits every stream flowing (a sample within 0.5 s) for up to ``timeout`` s; the
        ones that did not (a hung or dead node; a starved one gets there)."""
        self.spin(lambda: not self.quiet(time.monotonic()), timeout)
        return self.quiet(time.monotonic())

    def first_command_after(self, t0: float) -> float | None:
        for t, _ in self.cmds.times:
            if t >= t0:
                return t
        return None


def scenario_path(scenario: str) -> Any:
    """The path the scenario's trajectory_publisher publishes (its parameters)."""
    import yaml

    from trajectory_publisher.paths import path_from_params

    doc = yaml.safe_load((ROOT / "scenarios" / f"{scenario}.yaml").read_text())
    params: dict[str, Any] = {}
    for key in ("/**", "/**/trajectory_publisher"):
        params.update(doc.get(key, {}).get("ros__parameters", {}))
    return path_from_params(params, ROOT / "scenarios")


def load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def run_campaign(
    out: Path,
    faults: tuple[str, ...] = FAULTS,
    down_s: float = 0.5,
    stop_s: float = 2.0,
    hold_s: float = 1.0,
    warmup_s: float = 8.0,
    level_window_s: float = 2.0,
    recover_timeout_s: float = 60.0,
    start_timeout_s: float = 120.0,
    anchor: bool = True,
    recorder: bool = False,
    extra: tuple[str, ...] = (),
    log: Any = print,
) -> dict[str, Any]:
    """Run the campaign; the results per fault and the load before and after. ``anchor``:
    the publishers get ``epoch`` (their t = 0) on their command line, so that a restart
    resumes the path where it is; otherwise a restarted publisher starts its path again."""
    res: dict[str, Any] = {"load_before": load(), "faults": [], "out": str(out)}
    duration = (len(faults) + 2) * (recover_timeout_s + 60.0)  # longer than any campaign
    epoch = time.time()
    args = [*extra, *(("-p", f"epoch:={epoch:.6f}") if anchor else ())]
    path = scenario_path("puma_butterfly")
    bag = out / "bag" if recorder else None
    suite = Suite(out, duration=duration, extra=args, recorder=bag)
    rt.init(["fault_campaign"], install_signal_handlers=False)
    node = rt.create_node("fault_campaign")
    try:
        w = Watch(node)
        w.cmds.recording = True
        t_start = time.monotonic()
        if not w.spin(lambda: bool(w.errors) and w.cmds.config is not None, start_timeout_s):
            raise RuntimeError(
                f"no control within {start_timeout_s:g} s of the start: "
                + "; ".join(f"{n}: {_tail(suite.log(n))}" for n in NODES)
            )
        res["start_s"] = time.monotonic() - t_start
        w.spin(lambda: False, warmup_s)  # the scenario's transient
        for fault in faults:
            level = w.level(level_window_s)
            r = _one_fault(suite, w, fault, level, down_s, stop_s, hold_s, recover_timeout_s)
            if anchor:  # the reference the controller used, against the path at its stamp
                r.path_offset_m = max(
                    (
                        math.dist(rd, path(stamp - epoch).r)
                        for t, _, _, stamp, rd in w.errors
                        if t >= r.t_restart
                    ),
                    default=None,
                )
            log(_row(r))
            res["faults"].append(r)
            if r.crashes:
                break
        res["bad_commands"] = list(w.cmds.bad)
        res["commands"] = w.cmds.count
    finally:
        res["alive"] = suite.alive()
        res["exit"] = suite.stop()
        if bag is not None:  # what the recorder said about its bag (resuming, wrote, lost)
            res["recorder"] = [
                ln.strip() for ln in suite.log(RECORDER).splitlines() if "bag_recorder:" in ln
            ]
        res["load_after"] = load()
        node.destroy_node()
        rt.shutdown()
    return res


def _one_fault(
    suite: Suite,
    w: Watch,
    fault: str,
    level: float,
    down_s: float,
    stop_s: float,
    hold_s: float,
    recover_timeout_s: float,
) -> FaultResult:
    stop = fault.startswith("stop:")
    name = fault.split(":", 1)[-1]
    if name not in suite.procs:
        raise ValueError(f"unknown fault {fault!r}: expected one of {', '.join(FAULTS)}")
    r = FaultResult(
        fault=("SIGSTOP " if stop else "kill -9 ") + name,
        down_s=stop_s if stop else down_s,
        level_m=level,
    )
    w.watch_level(level)
    others = {n: p for n, p in suite.procs.items() if n != name}
    n_viol = len(w.violations)
    n_bad = len(w.cmds.bad)
    w.cmds.times.clear()  # bounded memory: only this fault's commands and records are kept
    w.errors.clear()
    t_fault = time.monotonic()
    if stop:
        pid = suite.procs[name].pid
        os.kill(pid, signal.SIGSTOP)
        w.spin(lambda: False, stop_s)  # also drains what the controller sent before it
        cont_wall = time.time()
        os.kill(pid, signal.SIGCONT)
    else:
        suite.kill(name)
        w.spin(lambda: False, down_s)
        launch_wall = time.time()
        suite.restart(name)
    t0 = r.t_restart = time.monotonic()
    w.restart_levels()
    w.spin(lambda: w.under_since(t0, hold_s, level) is not None, recover_timeout_s)
    back = w.under_since(t0, hold_s, level)
    if back is not None and level > ON_PATH_M:  # under 1e-3 m too, if the machine allows
        w.spin(lambda: w.under_since(t0, hold_s) is not None, 10.0)
    on = w.under_since(t0, hold_s)
    t_end = time.monotonic()
    fc = w.first_command_after(t0)
    r.first_command_s = None if fc is None else fc - t0
    recs = [rec for rec in w.errors if rec[0] >= t0]
    r.first_control_s = recs[0][0] - t0 if recs else None
    r.back_s = None if back is None else back - t0
    r.on_path_s = None if on is None else on - t0
    r.max_error_m = max((e for t, e, *_ in w.errors if t_fault <= t <= t_end), default=0.0)
    viol = w.violations[n_viol:]
    r.bounds = [v for _, _, v in viol] + list(w.cmds.bad[n_bad:])
    for kind, over, _ in viol:
        r.excess[kind] = max(r.excess[kind], over)
    if stop:  # how old at SIGCONT the oldest joint state acted on after it was
        stamps = [rec[3] for rec in recs if rec[0] - recs[0][0] <= 0.5]  # its first 0.5 s
        r.acted_age_s = max(0.0, cont_wall - min(stamps)) if stamps else None
        r.stale_acts = sum(1 for st in stamps if cont_wall - st > STATE_TIMEOUT_S)
    r.crashes = [f"{n} exit {p.poll()}" for n, p in others.items() if p.poll() is not None]
    if suite.procs[name].poll() is not None:
        r.crashes.append(f"{name} (restarted) exit {suite.procs[name].poll()}")
    r.silent = w.silent(SILENT_S)
    r.load = load().split("load average:")[-1].strip()
    if not stop:
        r.startup = startup_phases(suite.log(name), launch_wall)
    return r


_STAMP = re.compile(r"^\[\w+\] \[(\d+\.\d+)\] \[[^\]]+\]: (.*)$")


def startup_phases(log_text: str, launch_wall: float) -> dict[str, float]:
    """From the log after the last restart: seconds from the launch to the runtime's first line
    (interpreter and the runtime's imports), to the node's first own line (its imports and
    construction: robot model, compiled kernels, warm-up), and to "matched and started"."""
    text = log_text.rsplit("--- restart", 1)[-1]
    marks: list[tuple[str, float]] = []
    for line in text.splitlines():
        m = _STAMP.match(line.strip())
        if m is None:
            continue
        t = float(m.group(1)) - launch_wall
        if not marks:
            marks.append(("runtime", t))
        elif len(marks) == 1:
            marks.append(("constructed", t))
        if "matched and started" in m.group(2):
            marks.append(("started", t))
            break
    return dict(marks)


def _tail(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[-1] if lines else "(no output)"


def _fmt(v: float | None, unit: str = "s") -> str:
    return "never" if v is None else f"{v:.2f} {unit}"


HEADER = (
    f"{'fault':<28} {'down':>5} {'1st cmd':>8} {'control':>8} {'level':>9} {'back':>8} "
    f"{'<1e-3 m':>8} {'max ‖e‖':>10} {'path off':>9} {'bounds':>6} {'crash':>5}  load"
)


def _row(r: FaultResult) -> str:
    age = (
        ""
        if r.acted_age_s is None
        else f"  (states older than 0.1 s at SIGCONT acted on after it: {r.stale_acts}, "
        f"the oldest {r.acted_age_s * 1e3:.0f} ms)"
    )
    return (
        f"{r.fault:<28} {r.down_s:>4.1f}s {_fmt(r.first_command_s):>8} "
        f"{_fmt(r.first_control_s):>8} {r.level_m:>7.1e} m {_fmt(r.back_s):>8} "
        f"{_fmt(r.on_path_s):>8} {r.max_error_m:>8.2e} m "
        f"{'-' if r.path_offset_m is None else f'{r.path_offset_m:.1e}':>7} m "
        f"{'y' if r.bounds else 'n':>6} {'y' if r.crashes or r.silent else 'n':>5}  {r.load}{age}"
    )


def print_report(res: dict[str, Any]) -> None:
    print(f"load before: {res['load_before']}")
    print(f"on the path {res.get('start_s', float('nan')):.1f} s after the start")
    print(HEADER)
    for r in res["faults"]:
        print(_row(r))
    for r in res["faults"]:
        if r.startup:
            phases = ", ".join(f"{k} {v:.2f} s" for k, v in r.startup.items())
            print(f"  {r.fault}: after the launch, the restarted node's log: {phases}")
        for what, items in (("bounds", r.bounds), ("crash", r.crashes), ("silent", r.silent)):
            if items:
                print(f"  {r.fault}: {what}: {len(items)}, e.g. {'; '.join(items[:3])}")
        if r.bounds:
            a, v = r.excess["angle"], r.excess["velocity"]
            print(f"  {r.fault}: largest excess: angle {a:.2g} rad, velocity {v:.2g} rad/s")
    bad = len(res.get("bad_commands", []))
    print(f"controller commands checked: {res.get('commands', 0)}, bad: {bad}")
    for line in res.get("recorder", []):
        print(f"  {RECORDER}: {line}")
    print(f"load after:  {res['load_after']}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--faults", default=None, help=f"comma-separated, in order (default: {','.join(FAULTS)})"
    )
    ap.add_argument(
        "--recorder",
        action="store_true",
        help=f"also run {RECORDER} (into DIR/bag) and, by default, kill -9 and restart it last",
    )
    ap.add_argument("--down", type=float, default=0.5, help="s between kill -9 and restart")
    ap.add_argument("--stop", type=float, default=2.0, help="s between SIGSTOP and SIGCONT")
    ap.add_argument(
        "--no-anchor",
        action="store_true",
        help="no epoch for the publishers: a restarted one starts its path again",
    )
    ap.add_argument(
        "--rate", type=float, default=1000.0, help="control, plant and publishing rate [Hz]"
    )
    ap.add_argument(
        "--hold", type=float, default=1.0, help="s under the level (1e-3 m) to count as back"
    )
    ap.add_argument("--out", type=Path, default=None, help="node logs (default: a temp folder)")
    args = ap.parse_args()
    known = (*NODES, RECORDER) if args.recorder else NODES
    default = ",".join((*FAULTS, RECORDER) if args.recorder else FAULTS)
    faults = tuple(f for f in (args.faults or default).split(",") if f)
    unknown = [f for f in faults if f.split(":", 1)[-1] not in known]
    if unknown or not faults:
        print(
            f"fault_campaign.py: error: unknown faults {unknown}; faults: {', '.join(FAULTS)}",
            file=sys.stderr,
        )
        return 2
    out = args.out or Path(tempfile.mkdtemp(prefix="faults_"))
    out.mkdir(parents=True, exist_ok=True)
    print(HEADER)
    rate = ("-p", f"control_rate_hz:={args.rate}", "-p", f"publish_rate_hz:={args.rate}")
    res = run_campaign(
        out,
        faults,
        args.down,
        args.stop,
        args.hold,
        anchor=not args.no_anchor,
        recorder=args.recorder,
        extra=rate if args.rate != 1000.0 else (),
    )
    print()
    print_report(res)
    print(f"node logs: {out}")
    ok = (
        all(r.ok for r in res["faults"])
        and not res["bad_commands"]
        and len(res["faults"]) == len(faults)
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
