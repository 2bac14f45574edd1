"""Intra-process delivery of the DDS backend (``init(intra_process=True)``): nodes of one
process get each other's message objects, once each, with DDS's QoS matching, while other
processes still get every message over DDS."""

from __future__ import annotations

import contextlib
from typing import Iterator

import ros2_runtime as rt
from ros2_runtime.msgs import JointState, String

from .helpers import Peer


@contextlib.contextmanager
def intra_runtime() -> Iterator[None]:
    rt.init(["test"], install_signal_handlers=False, intra_process=True)
    try:
        yield
    finally:
        rt.shutdown()


def spin_until(cond, nodes, timeout: float = 10.0) -> bool:  # type: ignore[no-untyped-def]
    return rt.spin_until(cond, nodes, timeout)


def test_a_subscriber_in_the_process_gets_the_published_object_once() -> None:
    with intra_runtime():
        a, b = rt.create_node("talker"), rt.create_node("listener")
        pub = a.create_publisher(JointState, "/intra/js", 10)
        got: list[JointState] = []
        sub = b.create_subscription(JointState, "/intra/js", got.append, 10)
        assert pub.get_subscription_count() == 1 and sub.get_publisher_count() == 1
        msgs = [JointState(name=["j"], position=[float(i)]) for i in range(5)]
        for m in msgs:
            pub.publish(m)
        rt.spin_once([a, b], timeout_sec=0.0)  # no waiting: already queued
        assert [id(m) for m in got] == [id(m) for m in msgs]
        assert all(m.sample_info.publication_handle == pub.handle for m in got)
        # nothing arrives a second time over DDS (readers ignore their own participant)
        assert not spin_until(lambda: len(got) > 5, [a, b], timeout=0.3)


def test_depth_reliability_and_durability_as_dds_matches_them() -> None:
    with intra_runtime():
        n = rt.create_node("qos")
        pub = n.create_publisher(JointState, "/intra/depth", 10)
        got: list[float] = []
        n.create_subscription(JointState, "/intra/depth", lambda m: got.append(m.position[0]), 2)
        for i in range(5):
            pub.publish(JointState(name=["j"], position=[float(i)]))
        rt.spin_once([n], timeout_sec=0.0)
        assert got == [3.0, 4.0]  # KEEP_LAST 2: the newest two

        best_effort = n.create_publisher(String, "/intra/be", rt.qos_profile_sensor_data)
        reliable_sub = n.create_subscription(String, "/intra/be", lambda m: None, 10)
        assert best_effort.get_subscription_count() == 0
        assert reliable_sub.get_publisher_count() == 0
        assert reliable_sub.incompatible_qos_count == 1

        latched = n.create_publisher(String, "/intra/latched", rt.qos_profile_transient_local)
        for text in ("old", "last"):
            latched.publish(String(data=text))
        late: list[str] = []
        volatile: list[str] = []
        n.create_subscription(
            String, "/intra/latched", lambda m: late.append(m.data), rt.qos_profile_transient_local
        )
        n.create_subscription(String, "/intra/latched", lambda m: volatile.append(m.data), 10)
        rt.spin_once([n], timeout_sec=0.0)
        assert late == ["last"] and volatile == []  # depth 1; a volatile joiner gets no history


def test_a_raw_subscription_in_the_process_gets_the_wire_bytes() -> None:
    with intra_runtime():
        n = rt.create_node("raw")
        pub = n.create_publisher(JointState, "/intra/raw", 10)
        got = []
        n.create_subscription(JointState, "/intra/raw", got.append, 10, raw=True)
        msg = JointState(name=["a", "b"], position=[1.5, -2.0], velocity=[0.0, 3.0])
        pub.publish(msg)
        rt.spin_once([n], timeout_sec=0.0)
        assert len(got) == 1
        assert JointState.deserialize(got[0].data) == msg
        assert bytes(got[0].data) == rt.serialized(msg)


def test_other_processes_still_get_every_message_over_dds() -> None:
    n_msgs = 20
    with (
        intra_runtime(),
        Peer("sub", "--topic", "/intra/out", "--depth", "50", "--count", str(n_msgs)) as peer,
    ):
        peer.expect("READY")
        node = rt.create_node("talker")
        pub = node.create_publisher(JointState, "/intra/out", 10)
        got: list[float] = []
        node.create_subscription(JointState, "/intra/out", lambda m: got.append(m.position[0]), 50)
        assert pub.wait_for_subscribers(2, timeout=20.0)  # the one here and the peer
        for i in range(n_msgs):
            pub.publish(JointState(name=["j"], position=[float(i)]))
        assert spin_until(lambda: len(got) >= n_msgs, [node])
        assert pub.wait_for_acknowledgments(10.0)
        assert peer.expect("DONE") == f"DONE {n_msgs}"
        assert got == [float(i) for i in range(n_msgs)]


def test_a_subscriber_in_an_intra_process_context_gets_other_processes_messages() -> None:
    n_msgs = 10
    with intra_runtime():
        node = rt.create_node("listener")
        got: list[float] = []
        node.create_subscription(JointState, "/intra/in", lambda m: got.append(m.position[0]), 50)
        with Peer("pub", "--topic", "/intra/in", "--count", str(n_msgs)) as peer:
            peer.expect("READY")
            assert spin_until(lambda: len(got) >= n_msgs, [node], timeout=20.0)
            peer.expect("DONE")
        assert got == [float(i) for i in range(n_msgs)]
