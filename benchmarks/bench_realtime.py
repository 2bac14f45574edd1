#!/usr/bin/env python3
"""Real-time and lock-step speed of the node suite (one process per node, DDS on loopback).

    .venv/bin/python benchmarks/bench_realtime.py [--duration 60] \
        [--scenario scenarios/puma_butterfly.yaml]

0. The machine's floor (``--floor-duration``, 30 s): a bare Python loop sleeping to each 1 ms
   deadline, nothing of the suite running (its periods > 1.5 ms are what no software here
   keeps); a spinning loop's gaps > 0.5 ms (the vCPU taken away); the median
   ``Controller.step`` back to back and after each 1 ms sleep (cooled caches).
1. Real-time mode at 1 kHz for ``--duration`` s: the plant integrates on a wall-clock timer and
   publishes ``/joint_states``; the controller acts on each state as it arrives, its timer the
   deadline (msgs_conventions.md, "Real-time"); the trajectory publisher sends a horizon of
   1 ms knots every ``horizon_period`` (10 ms). ``--clock wall`` (default, as on a real arm):
   every node on the wall clock, the publishers' and the plant's t = 0 one shared ``epoch``
   (``--lead`` s after launch), no ``/clock``; ``--clock sim``: the publishers on the plant's
   ``/clock`` (use_sim_time, as ``run_scenario.sh --realtime``), a wake-up per /clock. Printed
   from the controller's own measurements (its last ``/diagnostics``; periods while its joint
   state was fresh): achieved command rate, period p50/p99/max and |period − 1 ms| p99
   (intervals between consecutive commands), periods longer than 1.5 ms ("missed
   deadlines"), commands the deadline sent and states superseded, state-receive→
   command-publish latency inside the controller; from the plant: end-to-end
   state-publish→command-receive latency and its own late periods; each process's CPU per
   period; and the load average before and after.
2. Lock-step mode over the scenario's duration: sim time / wall time (the plant's "done" line).

Times are wall clock on whatever machine runs it; on a shared 2-core machine other load shows
in the tails. Not measured: a real-time kernel, CPU pinning, the rclpy backend.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ros2_runtime.dds.config import LOOPBACK_XML as LOOPBACK

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def run_suite(
    scenario: Path,
    realtime: bool,
    duration: float,
    env: dict,
    diag_out: Path | None,
    priority: int = 0,
    trigger: str = "state",
    cpu_out: dict[str, float] | None = None,
    clock: str = "wall",
    lead: float = 8.0,
) -> str:
    common = [
        "--ros-args",
        "--params-file",
        str(scenario),
        "-p",
        f"base_dir:={scenario.parent}",
        "-p",
        f"duration:={duration}",
        "-p",
        f"lockstep:={'false' if realtime else 'true'}",
        "-p",
        f"sched_fifo_priority:={priority}",
    ]
    if realtime and clock == "sim":  # the publishers follow the plant's wall-paced /clock
        sim = ["-p", "use_sim_time:=true"]
        plant_extra: list[str] = []
    elif realtime:  # every node on the wall clock, t = 0 at one shared epoch (no /clock)
        epoch = ["-p", f"epoch:={time.time() + lead:.6f}"]
        sim = epoch
        plant_extra = [*epoch, "-p", "publish_clock:=false"]
    else:
        sim = plant_extra = []
    procs = []
    for exe in ("rnn_controller", "trajectory_publisher", "disturbance_injector"):
        # The controller runs its own wall-clock timer (as on a real arm).
        extra = ["-p", f"command_trigger:={trigger}"] if exe == "rnn_controller" else sim
        procs.append(
            subprocess.Popen(
                [str(BIN / exe), *common, *extra],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
    spy = None
    if diag_out is not None:
        spy = subprocess.Popen(
            [
                str(BIN / "ros2-dds"),
                "topic",
                "echo",
                "/diagnostics",
                "diagnostic_msgs/msg/DiagnosticArray",
            ],
            env=env,
            stdout=open(diag_out, "w"),
            stderr=subprocess.DEVNULL,
        )
    with tempfile.TemporaryFile("w+") as log:
        plant = subprocess.Popen(
            [str(BIN / "plant_sim"), *common, *plant_extra], env=env, stderr=log, text=True
        )
        names = ["rnn_controller", "trajectory_publisher", "disturbance_injector", "plant_sim"]
        cpu = CpuWindow(dict(zip(names, [p.pid for p in procs] + [plant.pid])), duration)
        deadline = time.monotonic() + duration * 20 + 120
        while plant.poll() is None:
            if time.monotonic() > deadline:
                plant.kill()
                break
            log.seek(0)
            cpu.observe(log.read())
            time.sleep(0.2)
        log.seek(0)
        stderr = log.read()
    if cpu_out is not None:
        cpu_out.update(cpu.per_period_us())
    for p in procs + ([spy] if spy else []):
        p.send_signal(signal.SIGINT)
    for p in procs + ([spy] if spy else []):
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
    if plant.returncode != 0:
        raise SystemExit(f"plant_sim failed ({plant.returncode}):\n{stderr[-2000:]}")
    return stderr


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time [s] of a live process (its threads included), from /proc."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class CpuWindow:
    """CPU time of each process over the steady part of a real-time run: from the plant's
    progress line at ≥ 20 % of the run (start-up, matching and compilation are over) to its
    last progress line before the end."""

    PROGRESS = re.compile(r"t = +([0-9.]+) / ([0-9.]+) s")

    def __init__(self, pids: dict[str, int], duration: float) -> None:
        self.pids, self.duration = pids, duration
        self.first: tuple[float, dict[str, float | None]] | None = None
        self.last: tuple[float, dict[str, float | None]] | None = None
        self.seen = -1.0

    def observe(self, log: str) -> None:
        hits = self.PROGRESS.findall(log)
        if not hits:
            return
        t = float(hits[-1][0])
        if t == self.seen:
            return
        self.seen = t
        sample = (time.monotonic(), {k: cpu_seconds(p) for k, p in self.pids.items()})
        if self.first is None and t >= 0.2 * self.duration:
            self.first = sample
        elif self.first is not None and t < self.duration:
            self.last = sample

    def per_period_us(self) -> dict[str, float]:
        """CPU [µs] each process spent per 1 ms of wall time in the window."""
        if self.first is None or self.last is None or self.last[0] <= self.first[0]:
            return {}
        wall = self.last[0] - self.first[0]
        out = {}
        for k in self.pids:
            a, b = self.first[1][k], self.last[1][k]
            if a is not None and b is not None:
                out[k] = (b - a) / wall * 1e3  # s per s of wall → µs per ms
        return out


def machine_floor(duration: float, period_ns: int = 1_000_000) -> dict[str, float]:
    """The machine's own 1 kHz timer, nothing of the suite running: a bare loop that sleeps to
    each period's deadline (absolute, no drift; the nodes' 1 µs timer slack) for ``duration``
    s, and the intervals between its wake-ups measured as the controller measures its periods.
    On a VM the hypervisor takes the vCPU away now and then (ms at a time); this is the share
    of periods no software on this machine can keep."""
    from node_suite import set_timer_slack

    set_timer_slack(1_000)  # as every node runs (node_suite.tune_for_realtime)
    n = max(int(duration * 1e9 / period_ns), 2)
    wake = np.zeros(n, dtype=np.int64)
    t0 = time.monotonic_ns()
    for k in range(n):
        left = t0 + (k + 1) * period_ns - time.monotonic_ns()
        if left > 0:
            time.sleep(left * 1e-9)
        wake[k] = time.monotonic_ns()
    per = np.diff(wake) / 1e3
    late = (wake - (t0 + period_ns * np.arange(1, n + 1))) / 1e3
    return {
        "late_pct": 100.0 * float(np.mean(per > 1.5 * period_ns / 1e3)),
        "period_p99_us": float(np.percentile(per, 99)),
        "period_max_us": float(per.max()),
        "wake_p50_us": float(np.percentile(late, 50)),
        "wake_p999_us": float(np.percentile(late, 99.9)),
    }


def spin_gaps(duration: float) -> tuple[int, float]:
    """A loop that never sleeps, reading the clock for ``duration`` s: (gaps > 0.5 ms, the
    longest [µs]) — the times the vCPU was taken away, which no scheduling setting inside the
    VM prevents."""
    end = time.monotonic_ns() + int(duration * 1e9)
    prev = time.monotonic_ns()
    n, longest = 0, 0
    while prev < end:
        t = time.monotonic_ns()
        if t - prev > 500_000:
            n += 1
            longest = max(longest, t - prev)
        prev = t
    return n, longest / 1e3


def paced_step_us(scenario: Path, n: int = 2000) -> tuple[float, float]:
    """Median ``Controller.step`` [µs] of the scenario's controller on one state, back to back
    and with a 1 ms sleep before each call (the 1 kHz duty cycle): how much slower the same
    work is when the caches have cooled for a period."""
    import yaml

    from rnn_controller.config import ControllerConfig
    from rnn_controller.controller import Controller, Reference
    from robot_model import RobotModel

    doc = yaml.safe_load(scenario.read_text())
    common = doc["/**"]["ros__parameters"]
    params = doc.get("/**/rnn_controller", {}).get("ros__parameters", {})
    model = RobotModel.from_name(common["robot"])
    ctrl = Controller(model, ControllerConfig.from_params(model, params))
    q = np.zeros(model.n)
    m = model.forward_kinematics(q).size
    ref = Reference(model.forward_kinematics(q), np.zeros(m), np.zeros(m))
    out = []
    for pause in (0.0, 1e-3):
        ts = np.zeros(n)
        for k in range(n + 200):  # 200 to warm up
            if pause:
                time.sleep(pause)
            a = time.perf_counter_ns()
            ctrl.step(k * 1e-3, q, q, ref, None)
            if k >= 200:
                ts[k - 200] = time.perf_counter_ns() - a
        out.append(float(np.median(ts)) / 1e3)
    return out[0], out[1]


def last_controller_diag(path: Path) -> dict[str, str]:
    text = path.read_text()
    docs = [d for d in text.split("\n---") if "rnn_controller" in d and "timer_rate_hz" in d]
    if not docs:
        return {}
    vals = dict(re.findall(r"key: '?([a-z0-9_]+)'?\s+value: '?([0-9.]+)'?", docs[-1]))
    return vals


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "puma_butterfly.yaml"))
    ap.add_argument("--duration", type=float, default=60.0, help="real-time run length [s]")
    ap.add_argument("--lockstep-duration", type=float, default=None, help="default: the scenario's")
    ap.add_argument(
        "--sched-fifo",
        type=int,
        default=0,
        help="SCHED_FIFO priority for every node (0: normal scheduling; needs root)",
    )
    ap.add_argument(
        "--clock",
        choices=("wall", "sim"),
        default="wall",
        help="real-time run: the publishers and the plant on the wall clock with one shared "
        "epoch, as on a real arm (default), or the publishers on the plant's /clock "
        "(use_sim_time, as run_scenario.sh --realtime does): a wake-up per /clock, 1 kHz",
    )
    ap.add_argument(
        "--lead",
        type=float,
        default=8.0,
        help="--clock wall: the shared epoch is this many seconds after launch (the nodes load "
        "and match before it; the plant says if they were late)",
    )
    ap.add_argument(
        "--floor-duration",
        type=float,
        default=30.0,
        help="first measure the machine's own 1 kHz timer alone for this long [s] (0: skip)",
    )
    ap.add_argument(
        "--command-trigger",
        choices=("state", "timer"),
        default="state",
        help="the controller's command_trigger parameter (real-time run)",
    )
    args = ap.parse_args()
    env = dict(os.environ)
    env.setdefault("CYCLONEDDS_URI", LOOPBACK)
    env.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    scenario = Path(args.scenario).resolve()
    diag = Path(f"/tmp/bench_realtime_diag_{os.getpid()}.yaml")

    if args.floor_duration > 0:
        print(
            f"machine floor: a bare 1 kHz sleep loop, nothing else of the suite, "
            f"{args.floor_duration:g} s ...",
            flush=True,
        )
        print("  load average before        " + " / ".join(f"{x:.2f}" for x in os.getloadavg()))
        f = machine_floor(args.floor_duration)
        print(
            f"  periods > 1.5 ms           {f['late_pct']:.3f} %; on time "
            f"{100 - f['late_pct']:.3f} % (the most any 1 kHz loop here can keep)"
        )
        print(
            f"  period p99 / max           {f['period_p99_us']:.1f} / {f['period_max_us']:.1f} µs; "
            f"wake-up late p50 {f['wake_p50_us']:.0f} µs, p99.9 {f['wake_p999_us']:.0f} µs"
        )
        gaps, longest = spin_gaps(min(10.0, args.floor_duration))
        print(
            f"  a spinning loop, {min(10.0, args.floor_duration):g} s: {gaps} gaps > 0.5 ms, "
            f"longest {longest:.0f} µs (the vCPU taken away)"
        )
        hot, cold = paced_step_us(scenario)
        print(
            f"  Controller.step median     {hot:.1f} µs back to back, {cold:.1f} µs after each "
            f"1 ms sleep ({cold / max(hot, 1e-9):.1f}x: a 1 kHz loop runs on cold caches)"
        )
    print(f"real-time run: {scenario.name}, {args.duration:g} s at 1 kHz ...", flush=True)
    print("  load average before        " + " / ".join(f"{x:.2f}" for x in os.getloadavg()))
    t0 = time.monotonic()
    sched = f"SCHED_FIFO priority {args.sched_fifo}" if args.sched_fifo else "normal (CFS)"
    print(f"  scheduling: {sched}")
    print(f"  command_trigger: {args.command_trigger}")
    print(
        "  clock: "
        + (
            f"wall, one epoch {args.lead:g} s after launch for the publishers and the plant"
            if args.clock == "wall"
            else "sim (the publishers on the plant's /clock)"
        )
    )
    cpu: dict[str, float] = {}
    log = run_suite(
        scenario,
        True,
        args.duration,
        env,
        diag,
        args.sched_fifo,
        args.command_trigger,
        cpu,
        args.clock,
        args.lead,
    )
    late = re.search(r"peers ready ([0-9.]+) s after the epoch", log)
    if late:
        print(f"  (the nodes were ready {late.group(1)} s after the epoch: raise --lead)")
    d = last_controller_diag(diag)
    diag.unlink(missing_ok=True)
    m = re.search(
        r"done: .*?\(([0-9.]+)x real time\).*?state→command ([0-9]+) µs median, ([0-9]+) µs p99",
        log,
    )
    print(f"  wall {time.monotonic() - t0:.1f} s")
    print("  load average after         " + " / ".join(f"{x:.2f}" for x in os.getloadavg()))
    if d:
        periods = int(d.get("periods", "0"))
        missed = int(d.get("missed_deadlines", "0"))
        print(
            f"  controller timer rate      {float(d['timer_rate_hz']):8.1f} Hz over {periods} "
            f"periods (while its joint state was fresh)"
        )
        print(
            f"  period p50 / p99 / max     {d['period_p50_us']} / {d['period_p99_us']} / "
            f"{d['period_max_us']} µs"
        )
        print(f"  |period − 1 ms| p99        {d['period_jitter_p99_us']} µs")
        print(
            f"  periods > 1.5 ms (missed)  {missed} ({100.0 * missed / max(periods, 1):.3f} %); "
            f"on time {100.0 * (1 - missed / max(periods, 1)):.3f} %"
        )
        print(
            f"  state rx → command tx      {d.get('latency_p50_us', '?')} µs median, "
            f"{d.get('latency_p99_us', '?')} µs p99 (inside the controller)"
        )
        if "deadline_commands" in d:
            print(
                f"  sent by the deadline       {d['deadline_commands']} commands; "
                f"{d.get('superseded_states', '0')} states superseded before their command"
            )
    else:
        print("  (no controller diagnostics received)")
    if m:
        print(
            f"  plant: sim/wall            {m.group(1)}x; state tx → command rx {m.group(2)} µs "
            f"median, {m.group(3)} µs p99 (end to end)"
        )
    arm = re.search(r"; ([0-9]+) of ([0-9]+) state periods > ([0-9.]+) ms", log)
    if arm:
        late, n = int(arm.group(1)), int(arm.group(2))
        print(
            f"  plant: its own periods     {late} of {n} joint-state intervals > "
            f"{arm.group(3)} ms ({100.0 * late / max(n, 1):.3f} %: the arm stand-in's share)"
        )
    if cpu:
        print(
            "  CPU per 1 ms period        "
            + ", ".join(f"{k} {v:.0f} µs" for k, v in cpu.items())
            + f" (sum {sum(cpu.values()):.0f} of the {1000 * (os.cpu_count() or 1)} µs "
            f"{os.cpu_count()} cores have; steady part of the run)"
        )

    sc_dur = args.lockstep_duration
    if sc_dur is None:
        import yaml

        sc_dur = float(
            yaml.safe_load(scenario.read_text())["/**"]["ros__parameters"].get("duration", 20.0)
        )
    print(f"lock-step run: {scenario.name}, {sc_dur:g} s of sim time ...", flush=True)
    log = run_suite(scenario, False, sc_dur, env, None, args.sched_fifo)
    m = re.search(r"done: .*? in ([0-9.]+) s of wall time \(([0-9.]+)x real time\)", log)
    if m:
        print(
            f"  lock-step speed            {m.group(2)}x real time ({sc_dur:g} s in {m.group(1)} s)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
