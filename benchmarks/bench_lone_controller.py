#!/usr/bin/env python3
"""The real-arm drop-in alone: ``rnn_controller`` and ``trajectory_publisher`` in real-time mode
against an arm stand-in (tests/arm_standin.py: plain cyclonedds, ``/joint_states`` at 1 kHz on
the wall clock), measured at the arm.

    .venv/bin/python benchmarks/bench_lone_controller.py [--duration 20]

Printed: command rate [Hz]; period p50/p99/max between consecutive commands at the arm [ms];
state→command latency p50/p99 [ms] (the arm's publish time of the state a command answers,
i.e. the ``stamp_ns`` of the controller's ``/rnn_controller/state`` record whose τ the command
is, → the command's arrival); the share of safe commands (commands that are no record's τ: the
safe command or a blend into or out of it); the machine's load average before and after.
DDS on loopback only, on ``ROS_DOMAIN_ID`` (default 83).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ros2_runtime.dds.config import LOOPBACK_XML

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
SCENARIO = ROOT / "scenarios" / "puma_butterfly.yaml"
COMMAND_TOPIC = "/effort_controller/commands"
STATE_TOPIC = "/rnn_controller/state"
LATE_S = 1.5e-3  # a period longer than this is late [s]
START_TIMEOUT_S = 120.0

sys.path.insert(0, str(ROOT / "tests"))
from arm_standin import ArmStandin, Float64MultiArray  # noqa: E402


@dataclass
class Run:
    """What the arm saw in one run."""

    arrivals: np.ndarray  # command arrival times, monotonic [s]
    commands: np.ndarray  # (k, n) commanded torques [N m]
    paired: np.ndarray  # (k,) bool: the command is a state record's τ
    latency: np.ndarray  # state publish → command arrival of the paired commands [s]
    load_before: tuple[float, float, float]
    load_after: tuple[float, float, float]

    @property
    def periods(self) -> np.ndarray:
        return np.diff(self.arrivals)

    @property
    def rate_hz(self) -> float:
        return (len(self.arrivals) - 1) / (self.arrivals[-1] - self.arrivals[0])

    @property
    def safe_share(self) -> float:
        return float(np.mean(~self.paired))

    @property
    def safe_episodes(self) -> int:
        """Runs of consecutive commands that are no record's τ."""
        unpaired = (~self.paired).astype(int)
        return int(np.sum(np.diff(np.concatenate([[0], unpaired])) == 1))

    @property
    def max_step_nm(self) -> float:
        """Largest change of any joint's torque between consecutive commands [N m]."""
        return float(np.max(np.abs(np.diff(self.commands, axis=0))))

    def max_step_split_nm(self) -> tuple[float, float]:
        """Largest step [N m] between two controlled commands (the control's own), and largest
        step with a safe or blended command on either side (0 if there is none)."""
        steps = np.max(np.abs(np.diff(self.commands, axis=0)), axis=1)
        both = self.paired[1:] & self.paired[:-1]
        own = float(steps[both].max()) if both.any() else 0.0
        safe = float(steps[~both].max()) if (~both).any() else 0.0
        return own, safe

    @property
    def late(self) -> int:
        return int(np.sum(self.periods > LATE_S))


class Inbox:
    """Samples of one topic with their arrival times [s, monotonic]."""

    def __init__(self) -> None:
        self.samples: list[tuple[float, Float64MultiArray]] = []
        self.cond = threading.Condition()

    def put(self, msg: Float64MultiArray, t: float) -> None:
        with self.cond:
            self.samples.append((t, msg))
            self.cond.notify_all()


def dds_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        CYCLONEDDS_URI=LOOPBACK_XML,
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=str(domain_id),
    )
    return env


def record_fields(msg: Float64MultiArray) -> dict[str, np.ndarray]:
    """A labelled record (msgs_conventions.md) split by its layout's labels."""
    data = np.asarray(msg.data, dtype=float)
    out: dict[str, np.ndarray] = {}
    at = msg.layout.data_offset
    for d in msg.layout.dim:
        out[d.label] = data[at : at + d.size]
        at += d.size
    return out


def stop(proc: subprocess.Popen) -> None:
    """SIGINT, as Ctrl-C does; killed if it does not exit."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)


def last_lines(procs: list[subprocess.Popen], logs: list[Path]) -> str:
    """Each node's exit code (None: running) and the last line of its log, on one line."""
    out = []
    for proc, log in zip(procs, logs):
        tail = [t for t in log.read_text(errors="replace").splitlines() if t.strip()][-1:]
        out.append(f"{log.stem}: exit {proc.poll()}, {' '.join(tail) or 'no output'}")
    return "; ".join(out)


def run_once(duration: float, domain_id: int, log_dir: Path) -> Run:
    """Start the arm stand-in, the controller and the publisher; measure ``duration`` s [s]
    from the first command paired with a state record."""
    os.environ.update(dds_env(domain_id))  # the stand-in's participant: loopback too
    scenario = yaml.safe_load(SCENARIO.read_text())
    initial = scenario["/**/plant_sim"]["ros__parameters"]["initial_position"]
    held = {f"joint{i + 1}": float(q) for i, q in enumerate(initial)}
    commands, records = Inbox(), Inbox()
    arm = ArmStandin(domain_id, held, rate_hz=1000.0)
    arm.listen(COMMAND_TOPIC, commands.put)
    arm.listen(STATE_TOPIC, records.put)
    arm.start()
    common = ["--ros-args", "--params-file", str(SCENARIO), "-p", "lockstep:=false"]
    lines = [
        [str(BIN / "trajectory_publisher"), *common, "-p", f"duration:={duration + 60:g}"],
        [str(BIN / "rnn_controller"), *common, "-p", "robot:=puma560"],
    ]
    load_before = os.getloadavg()
    procs: list[subprocess.Popen] = []
    logs = [log_dir / f"{Path(line[0]).name}.log" for line in lines]
    try:
        for line, log_path in zip(lines, logs):
            with log_path.open("w") as log:
                procs.append(
                    subprocess.Popen(
                        line,
                        cwd=ROOT,
                        env=dds_env(domain_id),
                        stdout=log,
                        stderr=subprocess.STDOUT,
                        stdin=subprocess.DEVNULL,
                    )
                )
        with records.cond:
            ok = records.cond.wait_for(
                lambda: records.samples or any(p.poll() is not None for p in procs),
                timeout=START_TIMEOUT_S,
            )
        if not ok or not records.samples:
            raise RuntimeError(
                f"no controller record within {START_TIMEOUT_S:g} s ({last_lines(procs, logs)})"
            )
        t_start = time.monotonic()
        with commands.cond:
            commands.cond.wait_for(
                lambda: (
                    any(p.poll() is not None for p in procs)
                    or time.monotonic() >= t_start + duration
                ),
                timeout=duration + 5,
            )
        if any(p.poll() is not None for p in procs):
            raise RuntimeError(f"a node exited during the run ({last_lines(procs, logs)})")
    finally:
        for p in procs:
            stop(p)
        arm.stop()
    load_after = os.getloadavg()
    # Arrival times are monotonic; record stamps are wall clock [ns]: one offset converts.
    wall_minus_mono = time.time() - time.monotonic()
    with commands.cond, records.cond:
        cmds = [(t, np.asarray(m.data, dtype=float)) for t, m in commands.samples]
        recs = [record_fields(m) for _, m in records.samples]
    stamp_of = {tuple(r["tau"]): float(r["stamp_ns"][0]) for r in recs}
    window = [(t, d) for t, d in cmds if t_start <= t < t_start + duration]
    arrivals = np.array([t for t, _ in window])
    data = np.array([d for _, d in window])
    paired = np.array([tuple(d) in stamp_of for d in data])
    answered = [(t, stamp_of[tuple(d)]) for t, d in window if tuple(d) in stamp_of]
    latency = np.array([t + wall_minus_mono - stamp * 1e-9 for t, stamp in answered])
    return Run(arrivals, data, paired, latency, load_before, load_after)


def report(run: Run) -> list[tuple[str, str]]:
    """(measure, value) rows of one run."""
    p = run.periods * 1e3
    lat = run.latency * 1e3
    return [
        ("commands at the arm", f"{len(run.arrivals)}"),
        ("command rate", f"{run.rate_hz:.0f} Hz"),
        (
            "period p50 / p99 / max",
            f"{np.percentile(p, 50):.3f} / {np.percentile(p, 99):.2f} / {p.max():.1f} ms",
        ),
        ("periods late (> 1.5 ms)", f"{run.late} ({100 * run.late / len(p):.2f} %)"),
        (
            "state → command latency p50 / p99",
            f"{np.percentile(lat, 50):.2f} / {np.percentile(lat, 99):.2f} ms",
        ),
        ("safe-command share", f"{100 * run.safe_share:.2f} %"),
        ("safe-command episodes", f"{run.safe_episodes}"),
        ("largest step between commands", f"{run.max_step_nm:.3f} N m"),
        ("  of which control → control", f"{run.max_step_split_nm()[0]:.3f} N m"),
        ("  of which at a safe/blended command", f"{run.max_step_split_nm()[1]:.3f} N m"),
        ("load average before", " / ".join(f"{x:.2f}" for x in run.load_before)),
        ("load average after", " / ".join(f"{x:.2f}" for x in run.load_after)),
    ]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="measured span [s] (≤ 30)")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", 83)))
    args = ap.parse_args(argv)
    if not 0 < args.duration <= 30:
        ap.error("--duration must be in (0, 30] s")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            run = run_once(args.duration, args.domain_id, Path(tmp))
    except RuntimeError as exc:
        print(f"bench_lone_controller: {exc}", file=sys.stderr)
        return 1
    print(f"lone controller, real time, {args.duration:g} s, PUMA butterfly, arm stand-in 1 kHz")
    for name, value in report(run):
        print(f"  {name:<36} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
