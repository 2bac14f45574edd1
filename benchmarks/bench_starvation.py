#!/usr/bin/env python3
"""The lone controller (benchmarks/bench_lone_controller.py) starved of CPU: the same set-up run
twice, once as is and once with a busy process spinning on each of the machine's two cores for
the run's duration (bounded: they stop by themselves at a deadline).

    .venv/bin/python benchmarks/bench_starvation.py [--duration 20]

Printed side by side: periods late (> 1.5 ms between commands at the arm), safe-command
episodes (runs of commands that are no state record's τ: the safe command and the blends into
and out of it), and the largest change of a joint's torque between consecutive commands [N m].
The controller blends into and out of the safe command over ``safe_blend_time`` (50 ms), so
starvation should show no torque step larger than the control's own.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lone_controller import Run, report, run_once

SPINNERS = 2  # one per core of the 2-core machine
START_MARGIN_S = 60.0  # the spinners also cover the nodes' start-up (bounded) [s]


def spin(deadline: float) -> None:
    """Busy until ``deadline`` (time.time(), [s]), then return."""
    x = 0
    while time.time() < deadline:
        x += 1


def run_loaded(duration: float, domain_id: int, log_dir: Path) -> Run:
    """:func:`run_once` with ``SPINNERS`` busy processes beside it, stopped by their deadline
    (and joined, or terminated, when the run is over)."""
    deadline = time.time() + START_MARGIN_S + duration
    spinners = [mp.Process(target=spin, args=(deadline,), daemon=True) for _ in range(SPINNERS)]
    for p in spinners:
        p.start()
    try:
        return run_once(duration, domain_id, log_dir)
    finally:
        for p in spinners:
            p.terminate()  # the run is over: no need to wait for the deadline
            p.join(timeout=5)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="measured span per run [s]")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", 83)))
    args = ap.parse_args(argv)
    if not 0 < args.duration <= 30:
        ap.error("--duration must be in (0, 30] s")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            idle = run_once(args.duration, args.domain_id, Path(tmp))
            loaded = run_loaded(args.duration, args.domain_id, Path(tmp))
    except RuntimeError as exc:
        print(f"bench_starvation: {exc}", file=sys.stderr)
        return 1
    print(f"lone controller, real time, {args.duration:g} s each, PUMA butterfly")
    print(f"  {'measure':<36} {'as is':<28} {f'{SPINNERS} busy processes beside it'}")
    for (name, a), (_, b) in zip(report(idle), report(loaded)):
        print(f"  {name:<36} {a:<28} {b}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
