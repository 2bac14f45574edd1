"""The fast codecs on the DDS path: two processes over loopback exchange the hot types intact
(this process publishes, a peer echoes each message back, both with the fast path on), bytes
the fast decoder refuses are decoded generically, and an undecodable sample is dropped and
logged without reaching the executor as an exception.

Run as ``python -m tests.runtime.test_fastcodec_dds echo`` it is the echo peer.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import ros2_runtime as rt
from ros2_runtime.dds import fastcdr
from ros2_runtime.msgs import Clock, JointState, String, Time
from ros2_runtime.qos import HistoryPolicy

ROOT = Path(__file__).resolve().parents[2]
QOS = rt.qos_profile_default.with_(history=HistoryPolicy.KEEP_ALL)


def _hot():
    from .test_fastcodec import HOT

    return HOT


def _echo_main() -> int:
    """Peer: subscribe /fc_in/<Type>, republish each message unchanged on /fc_out/<Type>."""
    from tests.runtime.test_fastcodec import HOT

    rt.init(["peer"])
    node = rt.create_node("fastcodec_echo", enable_rosout=False)
    subs = []
    for cls in HOT:
        pub = node.create_publisher(cls, f"/fc_out/{cls.__name__}", QOS)
        assert pub._encode is not None, cls
        subs.append(node.create_subscription(cls, f"/fc_in/{cls.__name__}", pub.publish, QOS))
        assert subs[-1]._decode is not None, cls
    for p in node.publishers:
        if p.topic_name.startswith("/fc_out/"):
            p.wait_for_subscribers(1, 20.0)
    print("READY", flush=True)
    import threading

    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    rt.spin_until(done.is_set, node, timeout_sec=120.0)
    stats = sum(s.fallback_count for s in subs), sum(s.malformed_count for s in subs)
    print(f"STATS fallback={stats[0]} malformed={stats[1]}", flush=True)
    rt.shutdown()
    return 0


@pytest.fixture(autouse=True)
def _fast_path_on(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fastcdr, "ENABLED", True)  # whatever RNN_ROS_FASTCDR says


@pytest.fixture(scope="module")
def node():
    rt.init(["test"], backend="dds", install_signal_handlers=False)
    n = rt.create_node("test_fastcodec", enable_rosout=False)
    yield n
    rt.shutdown()


def test_two_processes_exchange_hot_types_intact(node) -> None:
    from .test_fastcodec import _messages, same

    hot = _hot()
    sent = {cls: _messages(cls, seed=5000 + i, count=60) for i, cls in enumerate(hot)}
    got: dict[type, list] = {cls: [] for cls in hot}
    pubs, subs = {}, {}
    for cls in hot:
        subs[cls] = node.create_subscription(cls, f"/fc_out/{cls.__name__}", got[cls].append, QOS)
        pubs[cls] = node.create_publisher(cls, f"/fc_in/{cls.__name__}", QOS)
        assert pubs[cls]._encode is not None and subs[cls]._decode is not None
    peer = subprocess.Popen(
        [sys.executable, "-m", "tests.runtime.test_fastcodec_dds", "echo"],
        cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env={**os.environ, "RNN_ROS_FASTCDR": "1"},
    )  # fmt: skip
    try:
        assert peer.stdout is not None and peer.stdin is not None
        for cls in hot:
            assert pubs[cls].wait_for_subscribers(1, timeout=20.0)
            assert subs[cls].wait_for_publishers(1, timeout=20.0)
        line = peer.stdout.readline()
        assert line.startswith("READY"), (line, peer.stderr.read() if peer.poll() else "")
        for k in range(60):
            for cls in hot:
                pubs[cls].publish(sent[cls][k])
        total = sum(len(v) for v in sent.values())
        assert rt.spin_until(lambda: sum(len(v) for v in got.values()) >= total, node, 60.0)
        peer.stdin.close()
        stats = peer.stdout.readline().strip()
        assert peer.wait(20) == 0
    finally:
        if peer.poll() is None:
            peer.kill()
            peer.wait()
    for cls in hot:
        assert len(got[cls]) == len(sent[cls])
        for a, b in zip(got[cls], sent[cls]):
            assert same(a, b), (cls, a, b)
            assert fastcdr.encode(a) == b.serialize()
        assert subs[cls].fallback_count == 0 and subs[cls].malformed_count == 0
        assert hasattr(got[cls][0], "sample_info")  # as DataReader.take sets it
    assert stats == "STATS fallback=0 malformed=0"
    for cls in hot:
        subs[cls].destroy()
        pubs[cls].destroy()


def _raw_writer_pair(node, cls: type, topic: str):
    got: list = []
    sub = node.create_subscription(cls, topic, got.append, QOS)
    pub = node.create_publisher(cls, topic, QOS)
    assert pub.wait_for_subscribers(1, timeout=10.0)
    return pub, sub, got


def test_bytes_the_fast_decoder_refuses_are_decoded_generically(node) -> None:
    from cyclonedds._clayer import ddspy_write

    pub, sub, got = _raw_writer_pair(node, Clock, "/fc_fallback")
    # 8 trailing zero bytes: Cyclone accepts them, the generic deserializer ignores them,
    # the fast decoder refuses (> 3 bytes left) -> generic path
    assert ddspy_write(pub._writer._ref, fastcdr.encode(Clock(Time(1, 2))) + b"\0" * 8) == 0
    pub.publish(Clock(Time(3, 4)))
    assert rt.spin_until(lambda: len(got) >= 2, node, 10.0)
    assert got == [Clock(Time(1, 2)), Clock(Time(3, 4))]
    assert sub.fallback_count == 1 and sub.malformed_count == 0
    sub.destroy()
    pub.destroy()


def test_undecodable_sample_is_dropped_and_logged_not_raised(node, capfd) -> None:
    from cyclonedds._clayer import ddspy_write

    pub, sub, got = _raw_writer_pair(node, String, "/fc_malformed")
    # Cyclone checks lengths and the NUL but not UTF-8: this reaches the reader
    assert ddspy_write(pub._writer._ref, b"\x00\x01\x00\x00\x04\x00\x00\x00ab\xff\x00") == 0
    pub.publish(String("after"))
    assert rt.spin_until(lambda: len(got) >= 1, node, 10.0)  # spin itself did not raise
    rt.spin_once(node, timeout_sec=0.1)
    assert got == [String("after")]
    assert sub.malformed_count == 1 and sub.fallback_count == 1
    err = capfd.readouterr().err
    assert "dropped a sample on '/fc_malformed' that does not decode as String" in err
    sub.destroy()
    pub.destroy()


def test_same_process_publish_callback_with_fast_path(node) -> None:
    from .test_fastcodec import _messages, same

    pub, sub, got = _raw_writer_pair(node, JointState, "/fc_local")
    msgs = _messages(JointState, seed=9, count=200)
    for m in msgs:
        pub.publish(m)
    assert rt.spin_until(lambda: len(got) >= len(msgs), node, 20.0)
    assert all(same(a, b) for a, b in zip(got, msgs))
    assert sub.fallback_count == 0
    sub.destroy()
    pub.destroy()


def test_disabled_fast_path_uses_the_generic_path(node, monkeypatch) -> None:
    monkeypatch.setattr(fastcdr, "ENABLED", False)
    pub, sub, got = _raw_writer_pair(node, JointState, "/fc_generic")
    assert pub._encode is None and sub._decode is None
    m = JointState(name=["a"], position=[1.0])
    pub.publish(m)
    assert rt.spin_until(lambda: len(got) >= 1, node, 10.0)
    assert got == [m]
    sub.destroy()
    pub.destroy()


def test_wrong_class_still_raises_type_error(node) -> None:
    pub = node.create_publisher(JointState, "/fc_wrong", QOS)
    with pytest.raises(TypeError):
        pub.publish(String("not a joint state"))
    pub.destroy()


if __name__ == "__main__":
    if sys.argv[1:] == ["echo"]:
        sys.exit(_echo_main())
    sys.exit(f"usage: python -m tests.runtime.test_fastcodec_dds echo (got {sys.argv[1:]})")
