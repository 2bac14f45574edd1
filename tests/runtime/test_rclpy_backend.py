"""The rclpy backend's own code, run against a stand-in for the parts of rclpy's documented
API it calls (rclpy itself cannot be installed here). This checks the adapter logic —
selection, argument passing, QoS conversion, callback guarding, parameter typing, shutdown —
not rclpy."""

import enum
import sys
import types
from dataclasses import dataclass, field
from typing import Any

import pytest

import ros2_runtime as rt
from ros2_runtime.params import ParameterType


class _Type(enum.Enum):  # rclpy.parameter.Parameter.Type: a plain Enum of the msg constants
    NOT_SET = 0
    BOOL = 1
    INTEGER = 2
    DOUBLE = 3
    STRING = 4
    BYTE_ARRAY = 5
    BOOL_ARRAY = 6
    INTEGER_ARRAY = 7
    DOUBLE_ARRAY = 8
    STRING_ARRAY = 9


class _Param:
    Type = _Type

    def __init__(self, name: str, type_: Any = None, value: Any = None) -> None:
        self.name = name
        if isinstance(type_, _Type):
            self.type_, self.value = type_, value
        else:
            self.value = value
            self.type_ = {bool: _Type.BOOL, int: _Type.INTEGER, float: _Type.DOUBLE,
                          str: _Type.STRING}.get(type(value), _Type.NOT_SET)  # fmt: skip


class _Logger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, msg: str, **kw: Any) -> None:
        self.lines.append(("info", msg))

    def error(self, msg: str, **kw: Any) -> None:
        self.lines.append(("error", msg))

    warning = info


@dataclass
class _Endpoint:
    topic_name: str
    callback: Any = None
    sent: list = field(default_factory=list)

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        return 1


class _Node:
    def __init__(self, name: str, **kw: Any) -> None:
        self.name, self.kw = name, kw
        self.params: dict[str, _Param] = {}
        self.logger = _Logger()
        self.subs: list[_Endpoint] = []
        self.timers: list[Any] = []
        self.overrides = {p.name: p.value for p in kw.get("parameter_overrides") or []}

    def get_logger(self) -> _Logger:
        return self.logger

    def get_name(self) -> str:
        return self.name

    def declare_parameter(self, name: str, value: Any = None, descriptor: Any = None) -> _Param:
        if isinstance(value, _Type):
            p = _Param(name, value, self.overrides.get(name))
        else:
            p = _Param(name, value=self.overrides.get(name, value))
        self.params[name] = p
        return p

    def get_parameter(self, name: str) -> _Param:
        return self.params[name]

    def create_publisher(self, msg_type: Any, topic: str, qos: Any) -> _Endpoint:
        self.last_qos = qos
        return _Endpoint(topic)

    def create_subscription(self, msg_type: Any, topic: str, cb: Any, qos: Any) -> _Endpoint:
        sub = _Endpoint(topic, cb)
        self.subs.append(sub)
        return sub

    def create_timer(self, period: float, cb: Any) -> Any:
        self.timers.append(cb)
        return cb

    def count_publishers(self, topic: str) -> int:
        return 2

    def destroy_node(self) -> None:
        self.destroyed = True


def _install_fake_rclpy(monkeypatch: pytest.MonkeyPatch) -> dict:
    calls: dict = {}
    rclpy = types.ModuleType("rclpy")
    ctx_mod = types.ModuleType("rclpy.context")

    class Context:
        def get_domain_id(self) -> int:
            return 7

    ctx_mod.Context = Context
    rclpy.context = ctx_mod
    rclpy.init = lambda **kw: calls.setdefault("init", kw)
    rclpy.create_node = lambda name, **kw: calls.setdefault("nodes", []).append(
        _Node(name, **kw)) or calls["nodes"][-1]  # fmt: skip
    rclpy.ok = lambda context=None: not calls.get("shutdown")
    rclpy.try_shutdown = lambda context=None: calls.__setitem__("shutdown", True)
    qos = types.ModuleType("rclpy.qos")
    for enum_name, members in {
        "HistoryPolicy": ["KEEP_LAST", "KEEP_ALL", "SYSTEM_DEFAULT"],
        "ReliabilityPolicy": ["RELIABLE", "BEST_EFFORT", "SYSTEM_DEFAULT"],
        "DurabilityPolicy": ["VOLATILE", "TRANSIENT_LOCAL", "SYSTEM_DEFAULT"],
        "LivelinessPolicy": ["AUTOMATIC", "MANUAL_BY_TOPIC", "SYSTEM_DEFAULT"],
    }.items():
        setattr(qos, enum_name, enum.Enum(enum_name, members))
    qos.QoSProfile = lambda **kw: kw
    duration = types.ModuleType("rclpy.duration")
    duration.Duration = lambda nanoseconds: ("ns", nanoseconds)
    parameter = types.ModuleType("rclpy.parameter")
    parameter.Parameter = _Param
    executors = types.ModuleType("rclpy.executors")

    class ExternalShutdownException(Exception):
        pass

    class SingleThreadedExecutor:
        def __init__(self, context: Any = None) -> None:
            self.nodes: list = []

        def add_node(self, node: Any) -> None:
            self.nodes.append(node)

        def spin(self) -> None:
            for node in self.nodes:  # deliver one message to every subscription, fire timers
                for sub in node.subs:
                    sub.callback("msg")
                for cb in node.timers:
                    cb()
            raise ExternalShutdownException()  # what SIGINT/SIGTERM make spin raise

    executors.SingleThreadedExecutor = SingleThreadedExecutor
    executors.ExternalShutdownException = ExternalShutdownException
    rcl_interfaces = types.ModuleType("rcl_interfaces")
    rcl_msg = types.ModuleType("rcl_interfaces.msg")
    rcl_msg.ParameterDescriptor = lambda **kw: types.SimpleNamespace(**kw)
    sensor_msgs = types.ModuleType("sensor_msgs")
    sensor_msg = types.ModuleType("sensor_msgs.msg")
    sensor_msg.JointState = type("JointState", (), {})
    for name, mod in {
        "rclpy": rclpy, "rclpy.context": ctx_mod, "rclpy.qos": qos, "rclpy.duration": duration,
        "rclpy.parameter": parameter, "rclpy.executors": executors,
        "rcl_interfaces": rcl_interfaces, "rcl_interfaces.msg": rcl_msg,
        "sensor_msgs": sensor_msgs, "sensor_msgs.msg": sensor_msg,
    }.items():  # fmt: skip
        monkeypatch.setitem(sys.modules, name, mod)
    return calls


def test_same_node_code_runs_on_the_rclpy_adapter(monkeypatch, capfd) -> None:  # noqa: ANN001
    calls = _install_fake_rclpy(monkeypatch)
    monkeypatch.delenv("RNN_ROS_BACKEND", raising=False)
    argv = ["prog", "--ros-args", "-p", "rate_hz:=500.0"]
    assert rt.init(argv) == "rclpy"  # auto-selected because rclpy imports
    try:
        assert calls["init"]["args"] == argv
        assert "backend rclpy" in capfd.readouterr().err
        node = rt.create_node("ctrl", args=argv, parameter_overrides={"gain": 2.0})
        fake = calls["nodes"][0]
        assert fake.kw["cli_args"] == argv[1:]
        assert node.declare_parameter("gain", 1.0).value == 2.0
        p = node.declare_parameter("joints", type_=ParameterType.STRING_ARRAY)
        assert p.type_ is ParameterType.STRING_ARRAY and p.value is None
        with pytest.raises(rt.ParameterValueError, match="'gain2' must be within"):
            node.declare_parameter("gain2", 5.0, validators=[rt.in_range(0, 1)])
        JointState = rt.get_message_type("sensor_msgs/msg/JointState")
        assert JointState is sys.modules["sensor_msgs.msg"].JointState
        pub = node.create_publisher(JointState, "/cmd", rt.qos_profile_sensor_data)
        from ros2_runtime.interfaces import Node, Publisher

        assert isinstance(node, Node) and isinstance(pub, Publisher)  # the same interface
        assert fake.last_qos["depth"] == 5 and fake.last_qos["reliability"].name == "BEST_EFFORT"
        node.create_publisher(JointState, "/late", rt.qos_profile_rosout)
        assert fake.last_qos["lifespan"] == ("ns", 10_000_000_000)
        pub.publish("m")
        assert pub.wait_for_subscribers(1, timeout=0.1)
        got: list = []

        def explode(msg: Any) -> None:
            got.append(msg)
            raise RuntimeError("boom")

        sub = node.create_subscription(JointState, "/js", explode, 10)
        from ros2_runtime.interfaces import Subscription

        assert isinstance(sub, Subscription)
        assert sub.wait_for_publishers(2, timeout=0.1)
        node.create_timer(0.01, lambda: 1 / 0)
        rt.spin(node)  # ExternalShutdownException is absorbed: spin just returns
        assert got == ["msg"]
        errors = [m for level, m in fake.logger.lines if level == "error"]
        assert any("boom" in m for m in errors) and any("ZeroDivisionError" in m for m in errors)
    finally:
        rt.shutdown()
    assert calls["shutdown"] and fake.destroyed
