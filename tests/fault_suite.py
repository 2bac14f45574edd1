"""A real-time suite as separate processes, plus what fault tests need around it: raw samples
of each topic, forged senders (``rtps_forge``) and a monitor of the controller's commands.

Used by tests/test_malformed_bytes.py and benchmarks/fuzz.py. The caller's environment must
already be the loopback one (tests/conftest.py, or ``source scripts/dds_env.sh``).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rtps_forge import Forger

import ros2_runtime as rt
from node_suite import QOS_LATCHED, QOS_RELIABLE, wait_until

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
NODES = ("plant_sim", "rnn_controller", "trajectory_publisher", "disturbance_injector")
RECORDER = "rnn-record"  # optional (``Suite(recorder=BAG)``)

#: topic -> (ROS type, QoS depth): every topic the controller or the plant subscribes to.
TOPICS = {
    "/joint_states": ("sensor_msgs/msg/JointState", 10),
    "/reference": ("trajectory_msgs/msg/MultiDOFJointTrajectory", 100),
    "/disturbance": ("geometry_msgs/msg/AccelStamped", 100),
    "/effort_controller/commands": ("std_msgs/msg/Float64MultiArray", 10),
}


class Suite:
    """plant_sim, rnn_controller, trajectory_publisher, disturbance_injector in real time
    (``lockstep:=false``; the publishers follow the plant's /clock), logs in ``out``; with
    ``recorder`` also rnn-record recording into that bag."""

    def __init__(
        self,
        out: Path,
        scenario: str = "puma_butterfly",
        duration: float = 60.0,
        extra: Sequence[str] = (),
        env: dict[str, str] | None = None,
        recorder: Path | None = None,
    ) -> None:
        f = ROOT / "scenarios" / f"{scenario}.yaml"
        common = [
            "--ros-args",
            "--params-file",
            str(f),
            "-p",
            f"base_dir:={f.parent}",
            "-p",
            f"duration:={duration}",
            "-p",
            "lockstep:=false",
            *extra,
        ]
        names = (*NODES, RECORDER) if recorder is not None else NODES
        self.logs = {n: out / f"{n}.log" for n in names}
        self.env = env or dict(os.environ)
        self.argv: dict[str, list[str]] = {}
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.restarts: dict[str, int] = {n: 0 for n in names}
        for name in NODES:
            sim = [] if name in ("rnn_controller", "plant_sim") else ["-p", "use_sim_time:=true"]
            self.argv[name] = [str(BIN / name), *common, *sim]
            self._launch(name, "wb")
        if recorder is not None:  # rnn-record, its default topics, into the bag ``recorder``
            self.argv[RECORDER] = [
                str(BIN / "rnn-record"),
                "--ros-args",
                "-p",
                f"output:={recorder}",
            ]
            self._launch(RECORDER, "wb")

    def _launch(self, name: str, mode: str) -> None:
        with open(self.logs[name], mode) as log:
            self.procs[name] = subprocess.Popen(
                self.argv[name],
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )

    def kill(self, name: str) -> int:
        """``kill -9`` one node and reap it; its exit code (-9 unless it had already exited)."""
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
        return p.wait()

    def restart(self, name: str) -> None:
        """Start a node again with the same command line (its log goes on in the same file)."""
        if self.procs[name].poll() is None:
            raise RuntimeError(f"{name} is still running")
        self.restarts[name] += 1
        with open(self.logs[name], "ab") as log:
            log.write(f"\n--- restart {self.restarts[name]} ---\n".encode())
        self._launch(name, "ab")

    def alive(self) -> dict[str, int | None]:
        """Exit code per node (None: still running)."""
        return {n: p.poll() for n, p in self.procs.items()}

    def log(self, name: str) -> str:
        return self.logs[name].read_text(errors="replace")

    def stop(self) -> dict[str, int | None]:
        """SIGINT to each node, bounded wait, then SIGKILL; the exit codes. The bound is for a
        node that hangs: one that stops cleanly takes a second, several on a loaded machine."""
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 60.0
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        return {n: p.returncode for n, p in self.procs.items()}


class CommandMonitor:
    """Checks every command the *controller* sends: finite, of the right length, inside its
    torque limits (read from its latched /rnn_controller/config). Forged commands on the
    same topic are told apart by their writer (``sample_info.publication_handle``): the
    monitor learns the controller's writer from the commands seen before any forging."""

    def __init__(self, node: Any) -> None:
        self.node = node
        F = rt.get_message_type("std_msgs/msg/Float64MultiArray")
        S = rt.get_message_type("std_msgs/msg/String")
        self.config: dict[str, Any] | None = None
        self.controller_handles: set[int] = set()
        self.learning = True
        self.count = 0
        self.bad: list[str] = []
        self.last_rx = 0.0
        self.times: list[tuple[float, list[float]]] = []  # (monotonic s, tau) when recording
        self.recording = False
        node.create_subscription(S, "/rnn_controller/config", self._on_config, QOS_LATCHED)
        node.create_subscription(F, "/effort_controller/commands", self._on_cmd, QOS_RELIABLE(100))

    def _on_config(self, msg: Any) -> None:
        self.config = json.loads(msg.data)

    def _on_cmd(self, msg: Any) -> None:
        handle = msg.sample_info.publication_handle
        if self.learning:
            self.controller_handles.add(handle)
        elif handle not in self.controller_handles:
            return
        self.count += 1
        self.last_rx = time.monotonic()
        tau = list(msg.data)
        if self.recording:
            self.times.append((self.last_rx, tau))
        cfg = self.config
        if cfg is None:
            return
        lo, hi = cfg["limits"]["torque_lower"], cfg["limits"]["torque_upper"]
        if len(tau) != len(lo):
            self.bad.append(f"length {len(tau)}")
        elif not all(math.isfinite(v) for v in tau):
            self.bad.append(f"non-finite {tau}")
        elif any(v < a - 1e-9 or v > b + 1e-9 for v, a, b in zip(tau, lo, hi)):
            self.bad.append(f"outside limits {tau}")


def capture_raw(node: Any, topics: Sequence[str], timeout: float = 30.0) -> dict[str, bytes]:
    """One serialized sample (encapsulation header included) per topic, as the suite sends it."""
    got: dict[str, bytes] = {}
    subs = []
    for topic in topics:

        def keep(s: Any, topic: str = topic) -> None:
            got.setdefault(topic, bytes(s.data))

        subs.append(
            node.create_subscription(
                rt.get_message_type(TOPICS[topic][0]),
                topic,
                keep,
                QOS_RELIABLE(TOPICS[topic][1]),
                raw=True,
            )
        )
    wait_until(lambda: len(got) == len(topics), [node], timeout)
    for s in subs:
        s.destroy()
    return got


def forgers(
    node: Any, topics: Sequence[str], domain_id: int, participants: int = 32
) -> dict[str, Forger]:
    return {
        t: Forger(
            node,
            rt.get_message_type(TOPICS[t][0]),
            t,
            domain_id,
            QOS_RELIABLE(TOPICS[t][1]),
            participants,
        )
        for t in topics
    }
