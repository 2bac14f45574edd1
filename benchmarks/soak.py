#!/usr/bin/env python3
"""Soak: the four-node real-time suite plus the recorder for many minutes (a benchmark, not a test).

    .venv/bin/python benchmarks/soak.py [--minutes 10] [--scenario scenarios/puma_butterfly.yaml]
        [--out DIR] [--sample 5]

Runs ``scripts/run_scenario.sh SCENARIO --realtime --duration 60·MINUTES --out DIR`` (one
process per node, DDS on loopback, the bag in DIR/bag, rnn-analyze's report in DIR) and prints:

- per node, the resident set size (VmRSS) at the start (the first sample once the plant has
  run for ``--warmup`` s: imports, compilation and the first allocations are done), at the end
  (the last sample before the plant finished), the growth and the peak; requirement: growth
  ≤ 10 MB per node;
- reliable messages lost: the joint states the plant published (its steps; it publishes one
  per step at the default rates) against those in the bag, and what the recorder counted as
  lost (stamp gaps; in real-time runs only streams on a stamp grid are counted);
  requirement 0;
- the tracking error at the end (the arm on the path), the controller's late periods (> 1.5
  control periods) and safe-command episodes (its last /diagnostics), commands without a
  state record (safe or blended), the longest command gap;
- the machine's load (``uptime``) at the start and at the end: on a shared 2-core machine the
  timing figures mostly measure the other load.

Exit code: 0 when the run completed (whatever the figures), else the run's.
``--minutes`` may be a fraction for trying (e.g. 0.5).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from ros2_runtime.dds.config import LOOPBACK_XML

ROOT = Path(__file__).resolve().parent.parent
NODES = ("plant_sim", "rnn_controller", "trajectory_publisher", "disturbance_injector",
         "bag_recorder")  # fmt: skip
GROWTH_LIMIT_MB = 10.0


def rss_kib(pid: int) -> int | None:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"^VmRSS:\s+(\d+) kB", text, re.M)
    return int(m.group(1)) if m else None


def uptime() -> str:
    try:
        return subprocess.run(
            ["uptime"], capture_output=True, text=True, check=False
        ).stdout.strip()
    except OSError:
        one, five, fifteen = os.getloadavg()
        return f"load average: {one:.2f}, {five:.2f}, {fifteen:.2f}"


class Sampler(threading.Thread):
    """Samples every node's RSS every ``period`` s (fixed memory: one row per sample)."""

    def __init__(self, out: Path, period: float) -> None:
        super().__init__(daemon=True)
        self.out, self.period = out, period
        self.rows: list[tuple[float, bool, dict[str, int]]] = []  # (time, plant running, rss)
        self.started_at: float | None = None
        self.stop = threading.Event()

    def pids(self) -> dict[str, int]:
        try:
            lines = (self.out / "pids").read_text().split("\n")
        except OSError:
            return {}
        found = {}
        for line in lines:
            parts = line.split()
            if len(parts) == 2 and parts[0] in NODES:
                found[parts[0]] = int(parts[1])
        return found

    def running(self) -> bool:
        try:
            log = (self.out / "plant_sim.log").read_text(errors="replace")
        except OSError:
            return False
        return " t = " in log and "done:" not in log

    def run(self) -> None:
        while not self.stop.wait(self.period):
            running = self.running()
            if running and self.started_at is None:
                self.started_at = time.monotonic()
            rss = {n: r for n, p in self.pids().items() if (r := rss_kib(p)) is not None}
            if rss:
                self.rows.append((time.monotonic(), running, rss))


def last_diagnostics(bag: Path) -> dict[str, str]:
    """The values of the controller's last /diagnostics status in the bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    values: dict[str, str] = {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _, raw in reader.messages(connections=conns):
            for status in ts.deserialize_cdr(raw, conn.msgtype).status:
                kv = {k.key: k.value for k in status.values}
                if "instants" in kv:
                    values = kv
    return values


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="run length [min] (default 10)")
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "puma_butterfly.yaml"))
    ap.add_argument("--out", default=None, help="output folder (new); default out/soak-<time>")
    ap.add_argument("--sample", type=float, default=5.0, help="RSS sampling period [s]")
    ap.add_argument("--warmup", type=float, default=20.0, help="[s] of the run before 'start'")
    args = ap.parse_args()
    if not args.minutes > 0:
        ap.error("--minutes must be > 0")
    seconds = args.minutes * 60.0
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or ROOT / "out" / f"soak-{stamp}").resolve()
    if out.exists() and any(out.iterdir()):
        ap.error(f"--out {out} exists and is not empty")
    env = dict(os.environ)
    env.setdefault("CYCLONEDDS_URI", LOOPBACK_XML)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    log_path = out.with_name(out.name + ".log")
    load_start = uptime()
    print(f"soak: {Path(args.scenario).name}, real time, {seconds:g} s; output {out}")
    print(f"  load at the start: {load_start}", flush=True)
    sampler = Sampler(out, args.sample)
    sampler.start()
    t0 = time.monotonic()
    with log_path.open("w") as log:
        run = subprocess.run(
            ["bash", str(ROOT / "scripts" / "run_scenario.sh"), args.scenario, "--realtime",
             "--duration", f"{seconds:g}", "--out", str(out)],
            stdout=log, stderr=subprocess.STDOUT, env=env, check=False,
        )  # fmt: skip
    sampler.stop.set()
    sampler.join()
    load_end = uptime()
    print(f"  wall {time.monotonic() - t0:.0f} s; run_scenario.sh exit {run.returncode} "
          f"(log {log_path})")  # fmt: skip
    print(f"  load at the end:   {load_end}")

    # -- memory ------------------------------------------------------------------------------
    rows = sampler.rows
    begin = None if sampler.started_at is None else sampler.started_at + args.warmup
    during = [r for r in rows if r[1] and begin is not None and r[0] >= begin]
    worst = 0.0
    if len(during) >= 2:
        first, mid, last = during[0][2], during[len(during) // 2][2], during[-1][2]
        span = during[-1][0] - during[0][0]
        print(f"  RSS [MiB] over {span:.0f} s of the run (start = {args.warmup:g} s in; "
              "2nd half: end − the middle sample, a leak keeps growing there):")  # fmt: skip
        print(f"    {'node':22s} {'start':>8s} {'end':>8s} {'growth':>8s} {'2nd half':>9s} "
              f"{'peak':>8s}")  # fmt: skip
        for name in NODES:
            if name not in first or name not in last:
                continue
            peak = max(r[2].get(name, 0) for r in during)
            growth = (last[name] - first[name]) / 1024
            half = (last[name] - mid.get(name, last[name])) / 1024
            worst = max(worst, growth * 1.048576)  # MiB → MB for the requirement
            print(f"    {name:22s} {first[name] / 1024:8.1f} {last[name] / 1024:8.1f} "
                  f"{growth:+8.1f} {half:+9.1f} {peak / 1024:8.1f}")  # fmt: skip
        verdict = "ok" if worst <= GROWTH_LIMIT_MB else "OVER"
        print(
            f"    largest growth {worst:.1f} MB (requirement ≤ {GROWTH_LIMIT_MB:g} MB: {verdict})"
        )
    else:
        print("  RSS: fewer than two samples during the run (too short, or it did not start)")

    # -- messages, tracking, timing --------------------------------------------------------------
    plant_log = (out / "plant_sim.log").read_text(errors="replace") if out.is_dir() else ""
    done = re.search(r"done: (\d+) steps.*?\(([0-9.]+)x real time\)", plant_log)
    rec_log = (out / "bag_recorder.log").read_text(errors="replace") if out.is_dir() else ""
    wrote = re.search(r"bag_recorder: wrote .*?\((.*)\)\s*$", rec_log, re.M)
    counts = dict(re.findall(r"(/[\w/]+): (\d+)", wrote.group(1))) if wrote else {}
    lost_line = re.search(r"bag_recorder: (?:LOST|lost) (\d+) messages \((.*)\)", rec_log)
    if done:
        steps = int(done.group(1))
        recorded = int(counts.get("/joint_states", -1))
        print(f"  plant: {steps} steps ({done.group(2)}x real time); joint states in the bag "
              f"{recorded}: lost {steps - recorded} (requirement 0)")  # fmt: skip
    else:
        print("  plant: no 'done' line (the run did not finish)")
    if lost_line:
        print(f"  recorder: counted lost {lost_line.group(1)} ({lost_line.group(2)})")
    metrics: dict[str, Any] = {}
    if (out / "metrics.json").is_file():
        metrics = json.loads((out / "metrics.json").read_text())
    if metrics:
        rt_block = metrics.get("realtime") or {}
        print(f"  tracking error: final {metrics.get('tracking_error_final', float('nan')):.3e} m, "
              f"max {metrics.get('tracking_error_max', float('nan')):.3e} m, rms "
              f"{metrics.get('tracking_error_rms', float('nan')):.3e} m; infeasible instants "
              f"{metrics.get('infeasible_steps')} of {metrics.get('steps')}")  # fmt: skip
        print(
            f"  controller: {rt_block.get('late_periods')} of its last "
            f"{rt_block.get('periods')} periods (its timing window) "
            f"late (> 1.5 dt); {rt_block.get('safe_commands')} commands safe or blended; "
            f"longest command gap {1e3 * (rt_block.get('command_gaps_max_s') or 0):.1f} ms"
        )
    if (out / "bag").is_dir():
        try:
            diag = last_diagnostics(out / "bag")
        except Exception as exc:  # the figures above stand without it
            diag = {}
            print(f"  (diagnostics not read: {exc})")
        if diag:
            print(
                f"  controller diagnostics: safe-command episodes {diag.get('safe_episodes')}, "
                f"stale {diag.get('stale')}, missed deadlines {diag.get('missed_deadlines')} of "
                f"{diag.get('periods')} periods, timer {diag.get('timer_rate_hz')} Hz"
            )
    return run.returncode


if __name__ == "__main__":
    sys.exit(main())
