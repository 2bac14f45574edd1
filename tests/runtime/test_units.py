"""Backend-free pieces: QoS mapping, discovery-range configuration, timers, clock, numpy
conversion, logging throttling, backend selection."""

import io

import numpy as np
import pytest
from cyclonedds.core import Policy

from ros2_runtime import convert
from ros2_runtime.backend import select_backend
from ros2_runtime.clock import Clock, TimerSchedule
from ros2_runtime.dds.config import (
    TRANSMIT_XML,
    DiscoveryRange,
    cyclone_config,
    discovery_options_from_env,
    domain_id_from_env,
)
from ros2_runtime.dds.qos import profile_from_dds, reader_qos, writer_qos
from ros2_runtime.errors import BackendError
from ros2_runtime.logging import Logger
from ros2_runtime.msgs import Float64MultiArray, JointState, MultiArrayDimension
from ros2_runtime.qos import (
    incompatibilities,
    qos_profile_default,
    qos_profile_sensor_data,
    qos_profile_system_default,
    qos_profile_transient_local,
)


# -- QoS -------------------------------------------------------------------------------
def test_writer_qos_as_rmw_cyclonedds() -> None:
    q = writer_qos(qos_profile_transient_local.with_(depth=7))
    assert Policy.History.KeepLast(7) in q
    assert Policy.Durability.TransientLocal in q
    assert Policy.WriterDataLifecycle(autodispose=False) in q
    assert Policy.DataRepresentation(use_cdrv0_representation=True) in q
    ds = q[Policy.DurabilityService]
    assert ds.history == Policy.History.KeepLast(7)  # late joiners get depth samples
    assert isinstance(q[Policy.Reliability], Policy.Reliability.Reliable)


def test_system_default_and_sensor_data() -> None:
    q = reader_qos(qos_profile_system_default)
    assert Policy.History.KeepLast(1) in q and Policy.Durability.Volatile in q
    assert isinstance(q[Policy.Reliability], Policy.Reliability.Reliable)
    assert reader_qos(qos_profile_sensor_data)[Policy.Reliability] == Policy.Reliability.BestEffort
    back = profile_from_dds(writer_qos(qos_profile_default))
    assert (back.depth, back.reliability, back.durability) == (
        10, qos_profile_default.reliability, qos_profile_default.durability)  # fmt: skip


def test_incompatibilities() -> None:
    assert incompatibilities(qos_profile_sensor_data, qos_profile_default)
    assert not incompatibilities(qos_profile_default, qos_profile_sensor_data)
    assert incompatibilities(qos_profile_default, qos_profile_transient_local)
    assert not incompatibilities(qos_profile_transient_local, qos_profile_default.with_(depth=1))


# -- discovery range -------------------------------------------------------------------
RANGE_TABLE = [
    ({}, DiscoveryRange.SUBNET, ()),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, DiscoveryRange.LOCALHOST, ()),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, DiscoveryRange.OFF, ()),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "bogus"}, DiscoveryRange.LOCALHOST, ()),
    ({"ROS_STATIC_PEERS": "192.0.2.2; host.b"}, DiscoveryRange.SUBNET, ("192.0.2.2", "host.b")),
    ({"ROS_LOCALHOST_ONLY": "1", "ROS_STATIC_PEERS": "x"}, DiscoveryRange.LOCALHOST, ()),
]


@pytest.mark.parametrize(("env", "rng", "peers"), RANGE_TABLE)
def test_discovery_options(env: dict, rng: DiscoveryRange, peers: tuple) -> None:
    opts = discovery_options_from_env(env)
    assert opts.range is rng and opts.static_peers == peers


def test_cyclone_config_as_rmw() -> None:
    local = cyclone_config(discovery_options_from_env(
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "192.0.2.11"}),
        env={})  # fmt: skip
    assert local == TRANSMIT_XML + "," + (
        "<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers>"
        '<Peer address="localhost"/><Peer address="192.0.2.11"/></Peers>'
        "</Discovery></Domain></CycloneDDS>,"
    )
    off = cyclone_config(discovery_options_from_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}),
                         env={"CYCLONEDDS_URI": "file://x.xml"}, pid=42)  # fmt: skip
    assert "<ParticipantIndex>none</ParticipantIndex><Tag>ros_discovery_off_42</Tag>" in off
    assert off.endswith(",file://x.xml")  # the user's configuration applies on top
    # SUBNET (the default) still gets rmw's participant-index settings, SYSTEM_DEFAULT nothing
    assert cyclone_config(discovery_options_from_env({}), env={}) == TRANSMIT_XML + "," + (
        "<CycloneDDS><Domain><Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex></Discovery></Domain></CycloneDDS>,"
    )
    sysdef = discovery_options_from_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"})
    assert cyclone_config(sysdef, env={}) == TRANSMIT_XML + ","
    sub = cyclone_config(discovery_options_from_env({"ROS_STATIC_PEERS": "h"}), env={})
    assert "AllowMulticast" not in sub and '<Peer address="h"/>' in sub


def test_domain_id() -> None:
    assert domain_id_from_env({}) == 0
    assert domain_id_from_env({"ROS_DOMAIN_ID": "42"}) == 42
    with pytest.raises(ValueError, match="ROS_DOMAIN_ID"):
        domain_id_from_env({"ROS_DOMAIN_ID": "x"})


# -- timers and clock ------------------------------------------------------------------
def test_timer_schedule_as_rcl() -> None:
    s = TimerSchedule(100, now_ns=0)
    assert not s.is_ready(99) and s.is_ready(100)
    s.call(100)
    assert s.next_call_ns == 200
    assert s.is_ready(1050)  # forward jump: fires once ...
    s.call(1050)
    assert s.next_call_ns == 1100  # ... and the missed periods are skipped
    assert not s.is_ready(1060)
    assert not s.is_ready(500)  # backward jump past the last call: restart from now
    assert s.next_call_ns == 600


def test_sim_clock() -> None:
    c = Clock()
    assert c.now_ns() > 1e18  # system time
    c.enable_sim_time()
    assert c.now_ns() == 0  # until the first /clock
    c.set_sim_time(5_000_000_000)
    assert c.now().seconds_nanoseconds() == (5, 0) and not c.uses_wall_time()


# -- numpy conversion ------------------------------------------------------------------
def test_joint_state_numpy_round_trip() -> None:
    q = np.linspace(-1, 1, 1000)
    msg = convert.joint_state_from_numpy(
        JointState, [f"j{i}" for i in range(1000)], q, -q, None, stamp_ns=-1, frame_id="base"
    )
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (-1, 999_999_999)
    names, pos, vel, eff = convert.joint_state_to_numpy(JointState.deserialize(msg.serialize()))
    assert names[999] == "j999" and eff.size == 0
    np.testing.assert_array_equal(pos, q)
    np.testing.assert_array_equal(vel, -q)
    with pytest.raises(ValueError, match="position has 2 values for 3 joint names"):
        convert.joint_state_from_numpy(JointState, ["a", "b", "c"], [1.0, 2.0])


def test_float64_multi_array() -> None:
    msg = convert.float64_multi_array_from_numpy(Float64MultiArray, np.arange(6.0))
    assert msg.layout.dim == [] and msg.data == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    msg.layout.dim = [MultiArrayDimension("rows", 2, 6), MultiArrayDimension("cols", 3, 3)]
    assert convert.float64_multi_array_to_numpy(msg).shape == (2, 3)


# -- logging ---------------------------------------------------------------------------
def test_throttled_logging() -> None:
    out = io.StringIO()
    log = Logger("n", stream=out)
    shown = [log.error("boom", throttle_duration_sec=60.0, key=1) for _ in range(5)]
    assert shown == [True, False, False, False, False]
    assert out.getvalue().startswith("[ERROR] [") and out.getvalue().endswith("] [n]: boom\n")


# -- backend selection -----------------------------------------------------------------
SELECT_TABLE = [
    (None, {}, True, "dds"),  # auto is the tested dds path even where rclpy imports
    (None, {}, False, "dds"),
    (None, {"RNN_ROS_BACKEND": "auto"}, True, "dds"),
    (None, {"RNN_ROS_BACKEND": "rclpy"}, True, "rclpy"),
    (None, {"RNN_ROS_BACKEND": "dds"}, True, "dds"),
    (None, {"RNN_ROS_BACKEND": "RCLPY"}, True, "rclpy"),
    (None, {"RNN_ROS_BACKEND": "auto"}, False, "dds"),
    ("dds", {"RNN_ROS_BACKEND": "rclpy"}, True, "dds"),  # the explicit argument wins
]


@pytest.mark.parametrize(("requested", "env", "importable", "expected"), SELECT_TABLE)
def test_select_backend(requested, env, importable, expected) -> None:
    assert select_backend(requested, env, probe=lambda: importable) == expected


def test_select_backend_reason_is_one_line() -> None:
    from ros2_runtime.backend import select_backend_with_reason

    name, why = select_backend_with_reason(None, {}, probe=lambda: True)
    assert name == "dds" and "RNN_ROS_BACKEND=rclpy selects it" in why and "\n" not in why
    assert select_backend_with_reason(None, {"RNN_ROS_BACKEND": "rclpy"}, probe=lambda: True) == (
        "rclpy",
        "requested by RNN_ROS_BACKEND",
    )
    assert select_backend_with_reason("dds", {}, probe=lambda: True)[1] == (
        "requested by init(backend=...)"
    )


def test_select_backend_errors() -> None:
    with pytest.raises(BackendError, match="rclpy cannot be imported"):
        select_backend(None, {"RNN_ROS_BACKEND": "rclpy"}, probe=lambda: False)
    with pytest.raises(BackendError, match="unknown ROS backend 'zenoh'"):
        select_backend("zenoh", {}, probe=lambda: True)


def test_rclpy_not_importable_here() -> None:
    from ros2_runtime.backend import rclpy_importable

    # These machines have no ROS 2: auto-selection must land on dds.
    if rclpy_importable():
        pytest.skip("rclpy is installed here")
    assert select_backend(None, {}) == "dds"


def test_init_reports_backend_and_refuses_missing_rclpy(capfd) -> None:
    import ros2_runtime as rt
    from ros2_runtime.backend import rclpy_importable

    if rclpy_importable():
        pytest.skip("rclpy is installed here")
    with pytest.raises(BackendError, match="rclpy cannot be imported"):
        rt.init(["t"], backend="rclpy")
    assert rt.backend_name() is None
    assert rt.init(["t"], backend="dds", install_signal_handlers=False) == "dds"
    try:
        assert rt.backend_name() == "dds"
        assert rt.get_message_type("sensor_msgs/msg/JointState") is JointState
        pose = rt.get_message_type("geometry_msgs/msg/PoseStamped")  # from the typestore
        assert pose.__idl_typename__ == "geometry_msgs::msg::dds_::PoseStamped_"
    finally:
        rt.shutdown()
    assert "backend dds (cyclonedds" in capfd.readouterr().err
