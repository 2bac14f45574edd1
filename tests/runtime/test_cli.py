"""``ros2-dds`` against a peer process on the test domain."""

import signal
import subprocess
import sys
import threading

import pytest

import ros2_runtime as rt
from ros2_runtime.cli import fill_message, message_to_yaml
from ros2_runtime.msgs import JointState, String

from .helpers import Peer


def cli(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ros2_runtime.cli", *args],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


@pytest.fixture(scope="module")
def peer():
    with Peer("pub", "--topic", "/cli_states", "--profile", "transient_local", "--count", "1",
              "--wait-subs", "0", "--linger", "--ros-args", "-r", "__ns:=/arm") as p:  # fmt: skip
        p.expect("DONE")
        yield p
        p.close()


def test_topic_list(peer) -> None:
    out = cli("topic", "list", "-t").stdout
    assert "/cli_states [sensor_msgs/msg/JointState]" in out.splitlines()


def test_topic_info_verbose(peer) -> None:
    out = cli("topic", "info", "/cli_states", "-v").stdout
    assert "Type: sensor_msgs/msg/JointState" in out and "Publisher count: 1" in out
    assert "Node name: peer_pub" in out and "Node namespace: /arm" in out
    assert "Durability: TRANSIENT_LOCAL" in out
    assert cli("topic", "info", "/nothing_here").returncode == 1


def test_node_list(peer) -> None:
    assert "/arm/peer_pub" in cli("node", "list").stdout.splitlines()


def test_topic_echo_once(peer) -> None:
    res = cli("topic", "echo", "/cli_states", "--once")
    assert res.returncode == 0, res.stderr
    assert res.stdout.endswith("---\n")
    assert "name:\n- j\nposition:\n- 0.0\n" in res.stdout


def test_topic_pub_once() -> None:
    rt.init(["t"], backend="dds", install_signal_handlers=False)
    try:
        node = rt.create_node("cli_listener")
        got: list[str] = []
        node.create_subscription(String, "/cli_chatter", lambda m: got.append(m.data), 10)
        proc = subprocess.Popen([sys.executable, "-m", "ros2_runtime.cli", "topic", "pub",
                                 "/cli_chatter", "std_msgs/msg/String", "{data: 'hello ✓'}",
                                 "--once", "-w", "10"],
                                stdout=subprocess.PIPE, text=True)  # fmt: skip
        assert rt.spin_until(lambda: got == ["hello ✓"], node, timeout_sec=30.0)
        assert proc.wait(30) == 0
    finally:
        rt.shutdown()


def test_yaml_helpers() -> None:
    msg = fill_message(JointState(), {"name": ["a"], "position": [1], "header": {"frame_id": "b"}})
    assert msg.position == [1.0] and msg.header.frame_id == "b"
    assert message_to_yaml(msg).startswith("header:\n  stamp:\n    sec: 0\n")
    with pytest.raises(ValueError, match="no field 'bogus'"):
        fill_message(JointState(), {"bogus": 1})


def test_topic_hz() -> None:
    rt.init(["t"], backend="dds", install_signal_handlers=False)
    try:
        node = rt.create_node("hz_source")
        pub = node.create_publisher(String, "/cli_hz", 10)
        node.create_timer(0.02, lambda: pub.publish(String(data="x")))  # 50 Hz
        proc = subprocess.Popen([sys.executable, "-m", "ros2_runtime.cli", "topic", "hz",
                                 "/cli_hz", "--spin-time", "1.0"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)  # fmt: skip
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")))
        reader.start()
        assert rt.spin_until(lambda: sum("average rate" in x for x in lines) >= 2, node, 30.0)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20) == 0
        reader.join()
        rate = float([x for x in lines if "average rate" in x][-1].split(":")[1])
        assert 35.0 < rate < 65.0, lines
    finally:
        rt.shutdown()
