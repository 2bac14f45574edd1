"""Two hosts and a partition: the suite split over two network namespaces joined by a veth
pair, discovery through ROS_STATIC_PEERS only (no multicast).

- host A (namespace ``rnnfault90a``, 10.231.90.1): plant_sim and the bag recorder;
- host B (``rnnfault90b``, 10.231.90.2): rnn_controller, trajectory_publisher,
  disturbance_injector.

Each host's environment is what a user would set on two machines: ROS_DOMAIN_ID, the default
discovery range (SUBNET), ROS_STATIC_PEERS with both addresses (the host's own too: without
multicast, participants of one host find each other only through a peer entry), and a
CYCLONEDDS_URI that names the veth interface and turns multicast off; the runtime turns the
first three into Cyclone's XML as rmw_cyclonedds does (ros2_runtime/dds/config.py).

1. Lock-step over the link: the metrics of the recorded bag equal rnn-sim's on a 1.5 s PUMA
   butterfly.
2. Real time: the link goes down for 1 s and comes back. The controller sends its safe
   command (logged) once its state timeout has passed without a state; the plant brakes
   (stale_command brake: velocities exactly 0) once its command is stale; commands reach the
   plant again within 2 s of the link's return. On each host the controller's commands and
   the plant's states go on through the cut (no write blocks on the cut link: longest pause
   below 100 ms, the stale timeouts' scale).

All the while a raw capture on every interface of the host's own namespace sees no RTPS, no
multicast, no IGMP: the traffic stays on the veth link and the namespaces' loopback.
Needs root (namespaces, raw sockets); skipped with the reason otherwise.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest
from runtime.test_loopback_capture import Capture, _can_capture, _interfaces

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
NS = {"a": "rnnfault90a", "b": "rnnfault90b"}
VETH = {"a": "rf90a", "b": "rf90b"}
ADDR = {"a": "10.231.90.1", "b": "10.231.90.2"}
DOMAIN = "90"
TOPICS = (
    "[/joint_states,/effort_controller/commands,/reference,/disturbance,"
    "/rnn_controller/state,/rnn_controller/config,/clock]"
)

pytestmark = [pytest.mark.slow, pytest.mark.integration]


def _why_not() -> str | None:
    if os.geteuid() != 0:
        return "network namespaces need root"
    if shutil.which("ip") is None:
        return "iproute2's ip is not installed"
    if not _can_capture():
        return "raw packet capture needs CAP_NET_RAW"
    return None


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


def _teardown() -> None:
    for ns in NS.values():
        subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10, check=False)


@pytest.fixture
def two_hosts() -> Iterator[None]:
    reason = _why_not()
    if reason:
        pytest.skip(reason)
    _teardown()  # a namespace left by an interrupted earlier run
    try:
        for ns in NS.values():
            _ip("netns", "add", ns)
    except subprocess.CalledProcessError as exc:
        _teardown()
        pytest.skip(f"cannot create network namespaces: {exc.stderr.decode().strip()}")
    try:
        # The veth pair is created inside namespace a, so it never exists in the host's.
        _ip(
            "-n",
            NS["a"],
            "link",
            "add",
            VETH["a"],
            "type",
            "veth",
            "peer",
            "name",
            VETH["b"],
            "netns",
            NS["b"],
        )
        for h in ("a", "b"):
            _ip("-n", NS[h], "addr", "add", f"{ADDR[h]}/30", "dev", VETH[h])
            _ip("-n", NS[h], "link", "set", VETH[h], "up")
            _ip("-n", NS[h], "link", "set", "lo", "up")
        yield
    finally:
        _teardown()


def host_env(h: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        {
            "ROS_DOMAIN_ID": DOMAIN,
            "ROS_STATIC_PEERS": f"{ADDR['a']};{ADDR['b']}",
            "CYCLONEDDS_URI": (
                f'<CycloneDDS><Domain Id="any"><General><Interfaces>'
                f'<NetworkInterface name="{VETH[h]}"/></Interfaces>'
                "<AllowMulticast>false</AllowMulticast></General></Domain>"
                "</CycloneDDS>"
            ),
            "RNN_ROS_BACKEND": "dds",
        }
    )
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)  # ROS 2's default: SUBNET
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


class Host:
    """Processes started inside one namespace, with that host's environment."""

    def __init__(self, h: str, out: Path) -> None:
        self.h, self.out, self.env = h, out, host_env(h)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, argv: list[str], stdout: Path | None = None) -> None:
        log = open(stdout or self.out / f"{name}.log", "wb")
        self.procs[name] = subprocess.Popen(
            ["ip", "netns", "exec", NS[self.h], *argv],
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def stop(self, *names: str) -> None:
        for n in names or list(self.procs):
            p = self.procs[n]
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for n in names or list(self.procs):
            try:
                self.procs[n].wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.procs[n].kill()
                self.procs[n].wait()

    def log(self, name: str) -> str:
        return (self.out / f"{name}.log").read_text(errors="replace")


def _scenario(tmp: Path, duration: float) -> Path:
    text = (ROOT / "scenarios" / "puma_butterfly.yaml").read_text()
    text, n = re.subn(r"(?m)^(\s+duration:) 20\.0$", rf"\1 {duration}", text)
    assert n == 1
    text, n = re.subn(r"(?m)^(\s+transient:) 5\.0$", r"\1 0.5", text)
    assert n == 1
    f = tmp / "puma_butterfly_short.yaml"
    f.write_text(text)
    return f


def _common(f: Path, *extra: str) -> list[str]:
    return ["--ros-args", "--params-file", str(f), "-p", f"base_dir:={ROOT / 'scenarios'}", *extra]


def test_lockstep_over_two_hosts_gives_rnn_sims_metrics(two_hosts: None, tmp_path: Path) -> None:
    from test_suite_processes import comparable

    from experiments.metrics import compute_metrics
    from experiments.sim import run_scenario

    f = _scenario(tmp_path, 1.5)
    a, b = Host("a", tmp_path), Host("b", tmp_path)
    with Capture(_interfaces()) as cap:
        try:
            a.start(
                "bag_recorder",
                [
                    str(BIN / "rnn-record"),
                    *_common(
                        f, "-p", f"output:={tmp_path / 'bag'}", "-p", f"ready_topics:={TOPICS}"
                    ),
                ],
            )
            for exe in ("rnn_controller", "trajectory_publisher", "disturbance_injector"):
                b.start(exe, [str(BIN / exe), *_common(f)])
            a.start(
                "plant_sim",
                [
                    str(BIN / "plant_sim"),
                    *_common(
                        f,
                        "-p",
                        "expected_nodes:=[trajectory_publisher,disturbance_injector,"
                        "rnn_controller,bag_recorder]",
                    ),
                ],
            )
            rc = a.procs["plant_sim"].wait(timeout=300)
            assert rc == 0, a.log("plant_sim")[-3000:] + b.log("rnn_controller")[-2000:]
        finally:
            b.stop()
            a.stop()
    assert a.procs["bag_recorder"].returncode == 0, a.log("bag_recorder")[-2000:]
    r = subprocess.run(
        [str(BIN / "rnn-analyze"), str(tmp_path / "bag"), "--out", str(tmp_path / "report")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    live = json.loads((tmp_path / "report" / "metrics.json").read_text())
    ref = compute_metrics(run_scenario(f))
    assert live["steps"] == ref["steps"] == 1500
    assert comparable(live) == comparable(ref)
    assert cap.hits == [], cap.hits[:10]


def _samples(path: Path, topic: str) -> list[tuple[float, list[float]]]:
    out = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts and parts[0] == topic:
            out.append((float(parts[1]), [float(v) for v in parts[2:]]))
    return out


_LOG_TIME = re.compile(r"^\[(?:WARN|INFO)\] \[([0-9.]+)\] \[rnn_controller\]: (.*)$", re.M)


def test_partition_safe_hold_and_recovery(two_hosts: None, tmp_path: Path) -> None:
    f = _scenario(tmp_path, 60.0)
    a, b = Host("a", tmp_path), Host("b", tmp_path)
    rt_args = ("-p", "lockstep:=false")
    sim = ("-p", "use_sim_time:=true")
    with Capture(_interfaces()) as cap:
        try:
            a.start("probe_a", [sys.executable, str(ROOT / "tests" / "netns_probe.py")])
            b.start("probe_b", [sys.executable, str(ROOT / "tests" / "netns_probe.py")])
            b.start("rnn_controller", [str(BIN / "rnn_controller"), *_common(f, *rt_args)])
            for exe in ("trajectory_publisher", "disturbance_injector"):
                b.start(exe, [str(BIN / exe), *_common(f, *rt_args, *sim)])
            a.start(
                "plant_sim",
                [str(BIN / "plant_sim"), *_common(f, *rt_args, "-p", "stale_command:=brake")],
            )
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:  # commands flowing across the link for 3 s
                cmds = _samples(tmp_path / "probe_a.log", "/effort_controller/commands")
                if len(cmds) > 10 and cmds[-1][0] - cmds[0][0] > 3.0:
                    break
                assert a.procs["plant_sim"].poll() is None, a.log("plant_sim")[-3000:]
                time.sleep(0.2)
            else:
                pytest.fail("no commands reached the plant:\n" + a.log("plant_sim")[-3000:])
            t_down = time.time()
            _ip("-n", NS["a"], "link", "set", VETH["a"], "down")
            t_cut = time.time()  # the link is down from here at the latest
            time.sleep(1.0)
            _ip("-n", NS["a"], "link", "set", VETH["a"], "up")
            t_up = time.time()
            time.sleep(3.0)
            alive = {n: p.poll() for n, p in [*a.procs.items(), *b.procs.items()]}
        finally:
            b.stop()
            a.stop()
    assert all(v is None for v in alive.values()), alive

    # The cut, as host B saw it: the longest pause of the joint states around it.
    states_b = [
        t
        for t, _ in _samples(tmp_path / "probe_b.log", "/joint_states")
        if t_down - 0.5 < t < t_up + 2.5
    ]
    last_state, first_back = max(zip(states_b, states_b[1:]), key=lambda p: p[1] - p[0])
    print(
        f"joint states at host B: last {(last_state - t_down) * 1e3:+.0f} ms from the cut, "
        f"back {(first_back - t_up) * 1e3:+.0f} ms from the link's return"
    )
    assert t_down - 0.05 < last_state < t_cut + 0.05 and first_back > t_up - 0.1
    ctrl = [(float(t), m) for t, m in _LOG_TIME.findall(b.log("rnn_controller"))]
    safe = [t for t, m in ctrl if "sending the safe command" in m and t > t_down - 0.2]
    assert safe, b.log("rnn_controller")[-2000:]
    state_timeout = 0.1  # the controller's default
    hold_after = safe[0] - last_state
    print(
        f"safe command {hold_after * 1e3:.0f} ms after the last state "
        f"(state_timeout {state_timeout * 1e3:.0f} ms)"
    )
    assert hold_after <= state_timeout + 0.05  # one timeout, plus a few control periods
    cmds_b = _samples(tmp_path / "probe_b.log", "/effort_controller/commands")
    held = [v for t, v in cmds_b if safe[0] <= t < t_up]
    assert held and all(abs(x) < 1e3 for v in held for x in v)  # the safe command went out
    # The controller's writes never block on the cut link: on its own host its commands go on
    # at the control rate through the cut (a blocking transmit socket paused them 0.76-0.81 s
    # before the runtime asked for a send buffer larger than the kernel's queue for a neighbour
    # being resolved: ros2_runtime/dds/config.py). The bound is the plant's stale timeout scale.
    tb = [t for t, _ in cmds_b if t_down < t < t_up + 0.5]
    pause = max(q - p for p, q in zip(tb, tb[1:]))
    print(f"commands at host B: {len(held)} safe commands, longest pause {pause * 1e3:.0f} ms")
    assert pause < 0.1, f"the controller's commands paused {pause * 1e3:.0f} ms on its own host"

    # The cut, as the plant saw it: the longest pause of the commands reaching host A. Once
    # its last command is older than stale_command_timeout (50 ms) the plant brakes.
    cmds_a = _samples(tmp_path / "probe_a.log", "/effort_controller/commands")
    ta = [t for t, _ in cmds_a if t_down - 0.5 < t < t_up + 2.5]
    # The last command that reached host A before the cut: nothing crosses the link while it
    # is down, and commands may be back before `ip link set up` has returned (t_up), so the
    # middle of the cut separates them; not the longest gap, which on a loaded machine can be
    # another one.
    last_cmd = max(t for t in ta if t < t_cut + 0.5)
    states_a = _samples(tmp_path / "probe_a.log", "/joint_states")
    # ... and until the first command back (which may precede t_up, as above; 10 ms for the
    # probe's two topics to be logged out of order) the plant holds the arm braked.
    next_cmd = min((t for t in ta if t > t_cut + 0.5), default=t_up)
    during = [v for t, v in states_a if last_cmd + 0.2 < t < min(t_up, next_cmd - 0.01)]
    assert during, "the plant stopped publishing during the cut"
    # Nor do the plant's: its states go on on host A through the cut.
    sa = [t for t, _ in states_a if t_down < t < t_up + 0.5]
    gap_a = max(q - p for p, q in zip(sa, sa[1:]))
    print(f"joint states at host A: longest pause {gap_a * 1e3:.0f} ms during the cut")
    assert gap_a < 0.1, f"the plant's states paused {gap_a * 1e3:.0f} ms on its own host"
    assert all(x == 0.0 for v in during for x in v), "the plant did not brake on stale commands"
    # Commands computed from the states that crossed the link again (not the queued ones).
    resumed = [t for t, _ in cmds_a if t > first_back]
    assert resumed, "commands never resumed"
    back = resumed[0] - t_up
    print(f"fresh commands at the plant {back * 1e3:.0f} ms after the link returned")
    assert back < 2.0
    # After the safe hold of the cut (not after t_up: like the commands, control may be back
    # a few ms before `ip link set up` has returned).
    assert any("control resumed" in m for t, m in ctrl if t > safe[0])
    assert cap.hits == [], cap.hits[:10]
