#!/usr/bin/env python3
"""Lock-step speed of the node suite, one process per node vs the four nodes composed in one
process (``run_scenario.sh --composed``), with the bag recorded, as plant_sim states it (its
closing ``(N.NNx real time)`` line); the load average before and after each run.

    .venv/bin/python benchmarks/bench_composed.py [--scenario scenarios/puma_butterfly.yaml]
        [--duration 10] [--repeat 1] [--no-bag] [--cpu-baseline S]

``--cpu-baseline S`` also runs each mode for S s of sim time and prints the CPU time (user +
system) all processes of the run spent per lock-step step, as the difference between the two
runs (so start-up, loading, compiling and the analysis of the bag cancel out): unlike the
speed, this hardly depends on what else loads the machine.

Each run goes into a new temporary directory (removed afterwards) on a random free
``ROS_DOMAIN_ID`` over loopback (``scripts/dds_env.sh``)."""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEED = re.compile(r"done: .*\(([0-9.]+)x real time\)(.*)")


def load() -> str:
    with open("/proc/loadavg", encoding="ascii") as f:
        return " / ".join(f.read().split()[:3])


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(scenario: Path, duration: str, composed: bool, bag: bool) -> tuple[float, str, str, float]:
    with tempfile.TemporaryDirectory(prefix="bench_composed_") as tmp:
        out = Path(tmp) / "out"
        cmd = ["bash", str(ROOT / "scripts" / "run_scenario.sh"), str(scenario), "--out", str(out)]
        cmd += ["--duration", duration] + (["--composed"] if composed else [])
        cmd += [] if bag else ["--no-bag"]
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        before, cpu0 = load(), children_cpu()
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        after, cpu = load(), children_cpu() - cpu0
        log = out / ("composed.log" if composed else "plant_sim.log")
        text = log.read_text(errors="replace") if log.exists() else ""
        if r.returncode != 0:
            sys.exit(f"run failed (exit {r.returncode}): {r.stderr.strip()[-500:]}")
        m = SPEED.search(text)
        if m is None:
            sys.exit(f"no '(N.NNx real time)' line in {log.name}")
        return float(m.group(1)), m.group(2).strip("; "), f"{before} → {after}", cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "puma_butterfly.yaml"))
    ap.add_argument("--duration", default="10")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--no-bag", action="store_true")
    ap.add_argument("--cpu-baseline", type=float, default=0.0, metavar="S")
    a = ap.parse_args()
    scenario = Path(a.scenario).resolve()
    print(
        f"{scenario.stem}, lock-step, {a.duration} s of sim time, "
        f"{'no bag' if a.no_bag else 'bag recorded'}; load average 1/5/15 min before → after"
    )
    steps = (float(a.duration) - a.cpu_baseline) * 1000.0  # 1 kHz lock-step
    for i in range(a.repeat):
        for composed in (False, True):
            speed, rest, ld, cpu = run(scenario, a.duration, composed, not a.no_bag)
            what = "composed (one process)" if composed else "one process per node"
            print(f"  run {i + 1} {what:<24} {speed:5.2f}x real time  ({rest})  load {ld}")
            if a.cpu_baseline > 0:
                base = run(scenario, str(a.cpu_baseline), composed, not a.no_bag)[3]
                per_step = (cpu - base) / steps * 1e6
                print(f"        CPU of all its processes: {per_step:.0f} µs per step")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
