"""Two processes over loopback DDS: 10,000 messages per QoS profile (none lost on reliable
topics), transient-local late joiners, incompatible QoS reported, start-up matching."""

import itertools

import pytest

import ros2_runtime as rt
from ros2_runtime.msgs import JointState
from ros2_runtime.qos import HistoryPolicy, ReliabilityPolicy

from .helpers import Peer

N = 10_000
_topics = itertools.count()


@pytest.fixture(scope="module")
def node():
    rt.init(["test"], backend="dds", install_signal_handlers=False)
    n = rt.create_node("test_subscriber")
    yield n
    rt.shutdown()


def _topic() -> str:
    return f"/two_process_{next(_topics)}"


RELIABLE = ["default", "system_default", "transient_local"]


@pytest.mark.parametrize(
    "profile", ["default", "system_default", "transient_local", "sensor_data", "clock"]
)
def test_ten_thousand_messages(node, profile: str) -> None:
    from .peer import PROFILES

    qos = PROFILES[profile]
    reliable = qos.reliability is not ReliabilityPolicy.BEST_EFFORT
    # History depth is the reader's local cache, not a delivery guarantee (rmw alike): a
    # reliable reader that must see everything keeps all; matching ignores depth.
    sub_qos = qos.with_(history=HistoryPolicy.KEEP_ALL) if reliable else qos
    topic = _topic()
    got: list[float] = []
    sub = node.create_subscription(JointState, topic, lambda m: got.append(m.position[0]), sub_qos)
    try:
        # Likewise on the writer: a KEEP_LAST writer (depth 1 for transient local) may replace a
        # sample before it is acknowledged, which DDS allows; "none lost" is asked of KEEP_ALL.
        extra = ["--keep-all"] if reliable else []
        with Peer("pub", "--topic", topic, "--profile", profile, "--count", str(N), *extra) as pub:
            pub.expect("READY")
            assert sub.wait_for_publishers(1, timeout=20.0)
            rt.spin_until(
                lambda: len(got) >= N or pub.proc.poll() is not None, node, timeout_sec=60.0
            )
            assert pub.expect("DONE") == f"DONE {N}"
            rt.spin_until(lambda: len(got) >= N, node, timeout_sec=10.0 if reliable else 0.5)
            pub.close()
        if reliable:
            assert got == [float(i) for i in range(N)]
        else:
            assert got, "best effort over loopback delivered nothing"
            assert got == sorted(set(got))  # no duplicates, in order
    finally:
        sub.destroy()


def test_transient_local_late_joiner(node) -> None:
    topic = _topic()
    with Peer("pub", "--topic", topic, "--profile", "transient_local", "--depth", "5",
              "--count", "5", "--wait-subs", "0", "--linger") as pub:  # fmt: skip
        pub.expect("DONE")
        got: list[float] = []
        qos = rt.qos_profile_transient_local.with_(depth=5)
        sub = node.create_subscription(JointState, topic, lambda m: got.append(m.position[0]), qos)
        assert rt.spin_until(lambda: len(got) >= 5, node, timeout_sec=20.0)
        assert got == [0.0, 1.0, 2.0, 3.0, 4.0]
        sub.destroy()
        pub.close()


def test_incompatible_qos_is_reported(node, capfd) -> None:
    topic = _topic()
    sub = node.create_subscription(JointState, topic, lambda m: None, rt.qos_profile_default)
    with Peer("pub", "--topic", topic, "--profile", "sensor_data", "--count", "1",
              "--wait-subs", "1", "--timeout", "20") as pub:  # fmt: skip
        pub.expect("READY")
        assert rt.spin_until(lambda: sub.incompatible_qos_count > 0, node, timeout_sec=20.0)
        assert sub.get_publisher_count() == 0
    sub.destroy()
    err = capfd.readouterr().err
    assert f"New publisher discovered on topic '{topic}', offering incompatible QoS" in err
    assert "Last incompatible policy: RELIABILITY" in err


def test_message_right_after_match_is_not_lost(node) -> None:
    """The peer publishes one volatile sample the moment wait_for_subscribers returns."""
    for _ in range(3):
        topic = _topic()
        got: list[float] = []
        sub = node.create_subscription(
            JointState, topic, lambda m, got=got: got.append(m.position[0]), rt.qos_profile_default
        )
        with Peer("pub", "--topic", topic, "--count", "1", "--wait-subs", "1") as pub:
            assert sub.wait_for_publishers(1, timeout=20.0)
            assert rt.spin_until(lambda got=got: len(got) == 1, node, timeout_sec=20.0)
            assert pub.expect("DONE") == "DONE 1"
        assert got == [0.0]
        sub.destroy()
