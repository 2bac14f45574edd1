"""Node behaviour on the DDS backend in one process: sim-time timers, callbacks that raise,
several nodes on one executor, parameters from argv, the ros_discovery_info graph, and
SIGINT/SIGTERM shutdown."""

import signal
import subprocess
import sys
import textwrap

import pytest
from rosbags.typesys import Stores, get_typestore

import ros2_runtime as rt
from ros2_runtime.dds.graph import graph_reader
from ros2_runtime.msgs import Clock, String, Time

from .helpers import Peer


@pytest.fixture
def runtime():
    rt.init(["test"], backend="dds", install_signal_handlers=False)
    yield
    rt.shutdown()


def _clock_msg(ns: int) -> Clock:
    return Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9))


def test_sim_time_timer_fires_by_clock_not_wall(runtime) -> None:
    node = rt.create_node("sim", args=["p", "--ros-args", "-p", "use_sim_time:=true"])
    src = rt.create_node("clock_source")
    pub = src.create_publisher(Clock, "/clock", rt.qos_profile_clock)
    fired: list[int] = []
    node.create_timer(0.1, lambda: fired.append(node.get_clock().now_ns()))
    wall_timer: list[int] = []
    src.create_timer(0.01, lambda: wall_timer.append(1))
    assert pub.wait_for_subscribers(1, timeout=10.0)
    # 30 wall-clock periods of the sim timer pass without /clock: it must not fire
    assert rt.spin_until(lambda: len(wall_timer) >= 30, [node, src], timeout_sec=10.0)
    assert fired == [] and node.get_clock().now_ns() == 0

    def advance(ns: int) -> None:
        pub.publish(_clock_msg(ns))
        assert rt.spin_until(lambda: node.get_clock().now_ns() == ns, [node, src], 10.0)
        rt.spin_once([node, src], 0.0)

    advance(50_000_000)
    assert fired == []
    advance(100_000_000)
    assert fired == [100_000_000]
    advance(350_000_000)  # forward jump over two periods: fires once
    assert fired == [100_000_000, 350_000_000]
    advance(360_000_000)
    assert len(fired) == 2


def test_sim_time_node_is_not_woken_by_every_clock_message(runtime) -> None:
    """/clock at 1 kHz (wall-paced, from another thread) and a 20 ms sim-time timer: the timer
    fires at the pace of /clock, while the node's executor passes stay near the timer's rate —
    it reads /clock when it wakes, it is not woken once per /clock (rclpy is: 1000 passes/s)."""
    import threading
    import time

    node = rt.create_node("lazy_sim", args=["p", "--ros-args", "-p", "use_sim_time:=true"])
    src = rt.create_node("clock_source_1khz")
    pub = src.create_publisher(Clock, "/clock", rt.qos_profile_clock)
    assert pub.wait_for_subscribers(1, timeout=10.0)
    fired: list[int] = []
    node.create_timer(0.02, lambda: fired.append(node.get_clock().now_ns()))
    passes = [0]
    inner = node._execute_ready

    def counted(ready=None) -> int:
        passes[0] += 1
        return inner(ready)

    node._execute_ready = counted
    stop = threading.Event()

    def feed() -> None:
        t0 = time.monotonic_ns()
        k = 0
        while not stop.is_set():
            k += 1
            pub.publish(_clock_msg(k * 1_000_000))
            time.sleep(max(0.0, (t0 + k * 1_000_000 - time.monotonic_ns()) * 1e-9))

    th = threading.Thread(target=feed)
    th.start()
    try:
        assert rt.spin_until(lambda: len(fired) >= 25, [node], timeout_sec=30.0)
    finally:
        stop.set()
        th.join()
    sim_s = (fired[-1] - fired[0]) * 1e-9
    assert abs(len(fired) - 1 - sim_s / 0.02) <= 2, (len(fired), sim_s)  # by sim time
    # ≈ 50 timer passes per second of sim time plus polls and /clock catch-ups; eager: ~1000
    print(f"{passes[0]} passes, {len(fired)} firings in {sim_s:.3f} s of sim time")
    assert passes[0] < 300 * max(sim_s, 0.1), (passes[0], sim_s)


def test_raising_callbacks_do_not_take_the_node_down(runtime, capfd) -> None:
    node = rt.create_node("fragile")
    ticks: list[int] = []

    def bad_timer() -> None:
        ticks.append(1)
        raise RuntimeError("timer exploded")

    node.create_timer(0.001, bad_timer)
    pub = node.create_publisher(String, "/fragile", 10)
    got: list[str] = []

    def bad_sub(msg: String) -> None:
        got.append(msg.data)
        raise ValueError("callback exploded")

    node.create_subscription(String, "/fragile", bad_sub, 10)
    assert pub.wait_for_subscribers(1, 10.0)
    for i in range(5):
        pub.publish(String(data=str(i)))
    assert rt.spin_until(lambda: len(ticks) >= 20 and len(got) == 5, node, timeout_sec=10.0)
    err = capfd.readouterr().err
    assert "RuntimeError: timer exploded" in err and "ValueError: callback exploded" in err
    assert err.count("timer exploded") < 5  # rate-limited


def test_several_nodes_one_executor(runtime) -> None:
    nodes = [rt.create_node(f"n{i}", namespace="/team") for i in range(3)]
    pubs = [n.create_publisher(String, "~/out", 10) for n in nodes]
    got: dict[str, list[str]] = {n.get_name(): [] for n in nodes}
    for n in nodes:
        n.create_subscription(String, f"/team/{n.get_name()}/out",
                              lambda m, k=n.get_name(): got[k].append(m.data), 10)  # fmt: skip
    assert pubs[0].topic_name == "/team/n0/out"
    for p in pubs:
        assert p.wait_for_subscribers(1, 10.0, settle=0)
        p.publish(String(data=p.topic_name))
    ex = rt.create_executor(nodes)
    assert ex.spin_until(lambda: all(got.values()), timeout_sec=10.0)
    assert got["n2"] == ["/team/n2/out"]


def test_node_from_ros_args(runtime, tmp_path) -> None:
    f = tmp_path / "p.yaml"
    f.write_text("/arm/ctrl:\n  ros__parameters:\n    rate_hz: 500.0\n    joints: [a, b]\n")
    argv = ["prog", "--ros-args", "-r", "__node:=ctrl", "-r", "__ns:=/arm",
            "--params-file", str(f), "-r", "~/commands:=/effort_controller/commands"]  # fmt: skip
    node = rt.create_node("rnn_controller", args=argv)
    assert node.get_fully_qualified_name() == "/arm/ctrl"
    assert node.declare_parameter("rate_hz", 1000.0).value == 500.0
    assert node.declare_parameter("joints", ["x"]).value == ["a", "b"]
    pub = node.create_publisher(String, "~/commands", 10)
    assert pub.topic_name == "/effort_controller/commands"
    with pytest.raises(rt.ParameterTypeError, match="'joints' expects type STRING_ARRAY"):
        node.set_parameter("joints", [1, 2])


def test_graph_lists_nodes_of_another_process(runtime) -> None:
    node = rt.create_node("observer")
    reader = graph_reader(node.context.participant)
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Peer("pub", "--topic", "/graph_test", "--wait-subs", "0", "--count", "0",
              "--linger", "--ros-args", "-r", "__ns:=/robot") as peer:  # fmt: skip
        peer.expect("DONE")
        seen = {}

        def found() -> bool:
            for s in reader.take(N=100):
                if hasattr(s, "node_entities_info_seq"):
                    raw = s.serialize()
                    decoded = ts.deserialize_cdr(raw, "rmw_dds_common/msg/ParticipantEntitiesInfo")
                    for n in decoded.node_entities_info_seq:
                        seen[(n.node_namespace, n.node_name)] = len(n.writer_gid_seq)
            # its JointState publisher, /rosout, /parameter_events, 6 parameter-service replies
            return seen.get(("/robot", "peer_pub")) == 9

        assert rt.spin_until(found, node, timeout_sec=20.0), seen
        peer.close()


SCRIPT = textwrap.dedent(
    """
    import sys
    import ros2_runtime as rt
    rt.init(sys.argv)
    node = rt.create_node("sleeper")
    node.create_timer(0.01, lambda: None)
    print("READY", flush=True)
    rt.spin(node)
    rt.shutdown()
    print("CLEAN", flush=True)
    """
)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_shutdown_exit_code_zero(sig: int) -> None:
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "READY"
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "CLEAN" in out and "Traceback" not in err


def test_xcdr2_writer_is_reported_not_silently_ignored(runtime, capfd) -> None:
    """An XCDR2 writer (what @appendable types get) cannot match rmw's XCDR1-only readers;
    ours say so, with the policy ROS would name."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.pub import DataWriter

    node = rt.create_node("xcdr")
    sub = node.create_subscription(String, "/xcdr2", lambda m: None, 10)
    ctx = node.context
    writer = DataWriter(ctx.participant, ctx.topic("rt/xcdr2", String),
                        Qos(Policy.DataRepresentation(use_xcdrv2_representation=True)))  # fmt: skip
    assert rt.spin_until(lambda: sub.incompatible_qos_count > 0, node, timeout_sec=10.0)
    assert sub.get_publisher_count() == 0
    assert "Last incompatible policy: INVALID_QOS_POLICY" in capfd.readouterr().err
    writer.__del__()


def test_log_lines_reach_rosout(runtime) -> None:
    from ros2_runtime.msgs import Log

    node = rt.create_node("talkative", namespace="/arm")
    got: list = []
    node.create_subscription(Log, "/rosout", got.append, rt.qos_profile_rosout)
    node.get_logger().warning("joint 3 near its limit")
    # transient local: the line logged before the subscription matched still arrives
    assert rt.spin_until(lambda: any(m.msg == "joint 3 near its limit" for m in got), node, 10.0)
    line = next(m for m in got if m.msg == "joint 3 near its limit")
    assert (line.level, line.name) == (Log.WARN, "arm.talkative")


def test_a_dds_node_satisfies_the_runtime_interface() -> None:
    """Clients type against ros2_runtime.interfaces; the dds backend's objects implement it
    (the rclpy adapter's are checked in test_rclpy_backend.py)."""
    import ros2_runtime as rt
    from ros2_runtime.interfaces import Node, Publisher, Subscription

    rt.init(["test"], install_signal_handlers=False)
    try:
        node = rt.create_node("iface")
        String = rt.get_message_type("std_msgs/msg/String")
        assert isinstance(node, Node)
        assert isinstance(node.create_publisher(String, "/iface", 10), Publisher)
        assert isinstance(
            node.create_subscription(String, "/iface", lambda m: None, 10), Subscription
        )
    finally:
        rt.shutdown()
