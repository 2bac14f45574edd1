"""The rclpy backend's own code, run against a stand-in for rclpy 7.1.3 (Jazzy), which cannot
be installed here. The stand-in reproduces the Python-layer behaviour of rclpy that the
adapters depend on, so that what rclpy would refuse is refused here too:

- parameter typing (rclpy/parameter.py:55-89 from_parameter_value: ``[]`` is BYTE_ARRAY since
  every element of an empty list is bytes; :91-117 check; :143-156 Parameter() raises
  TypeError/ValueError);
- declare_parameter (rclpy/node.py:356-389, :440-533): a ``Parameter.Type`` second argument is
  a type-only declaration (NOT_SET refused), any other value fixes the type; the override
  replaces the value and must be of that type, else InvalidParameterTypeException
  (:582-586, the "Wrong parameter type" reason of _apply_descriptor :1227-1241);
  a type-only declaration without override stays NOT_SET and get_parameter raises
  ParameterUninitializedException (:665-690); a second declaration raises
  ParameterAlreadyDeclaredException; set_parameters reports failures only in its
  SetParametersResult list (:746-800), read-only as "Trying to set a read-only parameter";
- exceptions' texts (rclpy/exceptions.py:79-150);
- QoSProfile's keyword check (rclpy/qos.py:64-93: unknown keys fail an assert; history or
  depth required) and qos_check_compatible (:512-532);
- rclpy.init with an own context installs no signal handlers (rclpy/__init__.py:83-93);
- an executor needs a valid context to build its guard condition (executors.py:186-199:
  RCLError once shut down), spin_once raises ExternalShutdownException once the context is
  not ok (:686-689), runs one callback and re-raises its exception (:805-823);
- the logger's throttle is per call site (impl/rcutils_logger.py:54-66 CallerId, :301-310);
- Publisher.publish raises TypeError for another message class (publisher.py:60-74);
  wait_for_all_acked(Duration) (:111).

This checks the adapters (selection, argument passing, QoS conversion, callback guarding,
parameter typing and errors, signals, executor reuse, shutdown), not rclpy.
"""

import enum
import glob
import inspect
import os
import signal
import sys
import types
from dataclasses import dataclass
from typing import Any

import pytest

import ros2_runtime as rt
from ros2_runtime.params import ParameterStore, ParameterType, parse_yaml_value


# -- the stand-in ---------------------------------------------------------------------------
class RCLError(RuntimeError):
    pass


class _Type(enum.Enum):  # rclpy.parameter.Parameter.Type: the rcl_interfaces constants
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

    @classmethod
    def from_parameter_value(cls, value: Any) -> "_Type":
        scalars = ((bool, cls.BOOL), (int, cls.INTEGER), (float, cls.DOUBLE), (str, cls.STRING))
        if value is None:
            return cls.NOT_SET
        for kind, type_ in scalars:
            if isinstance(value, kind):
                return type_
        if isinstance(value, (list, tuple)):
            # the first kind all elements share wins; all() of [] is True, so [] is bytes
            for kind, type_ in ((bytes, cls.BYTE_ARRAY), (bool, cls.BOOL_ARRAY),
                                (int, cls.INTEGER_ARRAY), (float, cls.DOUBLE_ARRAY),
                                (str, cls.STRING_ARRAY)):  # fmt: skip
                if all(isinstance(v, kind) for v in value):
                    return type_
            raise TypeError(f"The given value is not a list of one of the allowed types '{value}'.")
        raise TypeError(f"The given value is not one of the allowed types '{value}'.")

    def check(self, value: Any) -> bool:
        if self is _Type.NOT_SET:
            return value is None
        if value is None:
            return False
        try:
            got = _Type.from_parameter_value(value)
        except TypeError:
            return False
        return got is self or (value == [] and self.name.endswith("_ARRAY"))


class _Param:
    Type = _Type

    def __init__(self, name: str, type_: Any = None, value: Any = None) -> None:
        if type_ is None:
            type_ = _Type.from_parameter_value(value)
        if not isinstance(type_, _Type):
            raise TypeError("type must be an instance of Parameter.Type")
        if not type_.check(value):
            raise ValueError(f"Type '{type_}' and value '{value}' do not agree")
        self._name, self._type_, self._value = name, type_, value

    name = property(lambda self: self._name)
    type_ = property(lambda self: self._type_)
    value = property(lambda self: self._value)


class ParameterException(Exception):
    def __init__(self, error_msg: str, parameters: Any) -> None:
        super().__init__(f"{error_msg}: {parameters}")


class ParameterNotDeclaredException(ParameterException):
    def __init__(self, parameters: Any) -> None:
        super().__init__("Invalid access to undeclared parameter(s)", parameters)


class ParameterAlreadyDeclaredException(ParameterException):
    def __init__(self, parameters: Any) -> None:
        super().__init__("Parameter(s) already declared", parameters)


class InvalidParameterTypeException(ParameterException):
    def __init__(self, desired: _Param, expected_type: str) -> None:
        got = _Type.from_parameter_value(desired.value).name
        super().__init__(f"Trying to set parameter '{desired.name}' to '{desired.value}' of type "
                         f"'{got}', expecting type '{expected_type}'", desired.name)  # fmt: skip


class InvalidParameterValueException(ParameterException):
    def __init__(self, parameter: str, value: Any, reason: str) -> None:
        super().__init__(f"Invalid parameter value ({value}) for parameter. Reason: {reason}",
                         parameter)  # fmt: skip


class ParameterUninitializedException(ParameterException):
    def __init__(self, name: str) -> None:
        super().__init__(f"The parameter '{name}' is not initialized", name)


@dataclass
class ParameterDescriptor:
    name: str = ""
    type: int = 0
    description: str = ""
    read_only: bool = False
    dynamic_typing: bool = False


@dataclass
class SetParametersResult:
    successful: bool = False
    reason: str = ""


class _Logger:
    """Records lines; ``throttle_duration_sec`` is per call site (function, file, line, lasti),
    as rclpy's CallerId, and no line of a throttled site passes twice in these short tests."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []
        self._sites: set = set()

    def _log(self, level: str, msg: str, throttle_duration_sec: float | None = None) -> None:
        frame = inspect.currentframe().f_back.f_back  # type: ignore[union-attr]
        site = (frame.f_code.co_name, frame.f_code.co_filename, frame.f_lineno, frame.f_lasti)
        if throttle_duration_sec is not None:
            if site in self._sites:
                return
            self._sites.add(site)
        self.lines.append((level, msg))

    def info(self, msg: str, **kw: Any) -> None:
        self._log("info", msg, **kw)

    def warning(self, msg: str, **kw: Any) -> None:
        self._log("warning", msg, **kw)

    def error(self, msg: str, **kw: Any) -> None:
        self._log("error", msg, **kw)


class _Duration:
    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0) -> None:
        self.nanoseconds = int(seconds * 1e9) + nanoseconds


class _QoS:
    _KEYS = ("history", "depth", "reliability", "durability", "lifespan", "deadline", "liveliness",
             "liveliness_lease_duration", "avoid_ros_namespace_conventions")  # fmt: skip

    def __init__(self, **kw: Any) -> None:
        assert all(k in self._KEYS for k in kw), f"Invalid arguments passed to constructor: {kw}"
        if "history" not in kw and "depth" not in kw:
            raise ValueError("History and/or depth settings are required.")
        self.__dict__.update(kw)

    def __getitem__(self, key: str) -> Any:  # for tests that read one policy by name
        return getattr(self, key)


class _Publisher:
    def __init__(self, msg_type: type, topic: str, qos: _QoS) -> None:
        self.msg_type, self.topic_name, self.qos_profile = msg_type, topic, qos
        self.sent: list = []
        self.acked_waits: list[int] = []

    def publish(self, msg: Any) -> None:
        if not isinstance(msg, (self.msg_type, bytes)):
            raise TypeError(f"Expected {self.msg_type}, got {type(msg)}")
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        return 1

    def wait_for_all_acked(self, timeout: _Duration | None = None) -> bool:
        assert isinstance(timeout, _Duration)  # the adapter always gives one
        self.acked_waits.append(timeout.nanoseconds)
        return True


class _Subscription:
    def __init__(self, topic: str, callback: Any, qos: _QoS) -> None:
        self.topic_name, self.callback, self.qos_profile = topic, callback, qos
        self.pending: list = []


class _Node:
    def __init__(self, name: str, *, context: Any, cli_args: Any = None, namespace: Any = None,
                 parameter_overrides: Any = None, enable_rosout: bool = True,
                 start_parameter_services: bool = True) -> None:  # fmt: skip
        if not context.ok():
            raise RCLError("context is not valid")
        self.name, self.context, self.cli_args = name, context, cli_args
        self.kw = {"cli_args": cli_args, "namespace": namespace, "enable_rosout": enable_rosout,
                   "start_parameter_services": start_parameter_services}  # fmt: skip
        self.enable_rosout = enable_rosout
        self._parameters: dict[str, _Param] = {}
        self._descriptors: dict[str, ParameterDescriptor] = {}
        self._parameter_overrides: dict[str, _Param] = {}
        for args in (context.args, cli_args):  # what rcl hands rclpy: typed -p values
            argv = list(args or [])
            for i, a in enumerate(argv[:-1]):
                if a in ("-p", "--param") and ":=" in argv[i + 1]:
                    key, text = argv[i + 1].split(":=", 1)
                    self._parameter_overrides[key] = _Param(key, value=parse_yaml_value(text))
        for p in parameter_overrides or []:
            self._parameter_overrides[p.name] = p
        self._on_set: list = []
        self.logger = _Logger()
        self.publishers: list[_Publisher] = []
        self.subs: list[_Subscription] = []
        self.timers: list[Any] = []
        self.publishers_info: dict[str, list] = {}
        self.executor: Any = None
        self.destroyed = False

    def get_logger(self) -> _Logger:
        return self.logger

    def get_name(self) -> str:
        return self.name

    # parameters
    def declare_parameter(self, name: str, value: Any = None, descriptor: Any = None,
                          ignore_override: bool = False) -> _Param:  # fmt: skip
        descriptor = ParameterDescriptor() if descriptor is None else descriptor
        if not isinstance(descriptor, ParameterDescriptor):
            raise TypeError(f"Third element {descriptor} is not a ParameterDescriptor.")
        if isinstance(value, _Type):
            if value is _Type.NOT_SET:
                raise ValueError(f"Cannot declare parameter {{{name}}} as statically typed of "
                                 "type NOT_SET")  # fmt: skip
            descriptor.type, value = value.value, None
        else:
            descriptor.type = _Type.from_parameter_value(value).value
            if descriptor.type == 0:
                raise ValueError("Cannot declare a statically typed parameter with default "
                                 "value of type PARAMETER_NOT_SET")  # fmt: skip
        if not ignore_override and name in self._parameter_overrides:
            value = self._parameter_overrides[name].value
        param = _Param(name, value=value)
        if name in self._parameters:
            raise ParameterAlreadyDeclaredException([name])
        result = self._apply(param, descriptor, declaring=True)
        if not result.successful:
            if result.reason.startswith("Wrong parameter type"):
                raise InvalidParameterTypeException(param, _Type(descriptor.type).name)
            raise InvalidParameterValueException(name, value, result.reason)
        self._descriptors[name] = descriptor
        self._parameters[name] = param
        return param

    def _apply(self, param: _Param, descriptor: ParameterDescriptor,
               declaring: bool = False) -> SetParametersResult:  # fmt: skip
        if not declaring and descriptor.read_only:
            return SetParametersResult(False, f"Trying to set a read-only parameter: {param.name}.")
        if param.type_ is not _Type.NOT_SET and param.type_.value != descriptor.type:
            expected = _Type(descriptor.type)
            return SetParametersResult(
                False, f"Wrong parameter type, expected '{expected}' got '{param.type_}'"
            )
        for callback in self._on_set:
            result = callback([param])
            if not result.successful:
                return result
        return SetParametersResult(True)

    def has_parameter(self, name: str) -> bool:
        return name in self._parameters

    def get_parameter(self, name: str) -> _Param:
        if name not in self._parameters:
            raise ParameterNotDeclaredException(name)
        param = self._parameters[name]
        if param.type_ is _Type.NOT_SET and not self._descriptors[name].dynamic_typing:
            raise ParameterUninitializedException(name)
        return param

    def set_parameters(self, params: list) -> list[SetParametersResult]:
        results = []
        for param in params:
            if param.name not in self._parameters:
                raise ParameterNotDeclaredException(param.name)
            result = self._apply(param, self._descriptors[param.name])
            if result.successful:
                self._parameters[param.name] = param
            results.append(result)
        return results

    def add_on_set_parameters_callback(self, callback: Any) -> None:
        self._on_set.append(callback)

    # endpoints
    def create_publisher(self, msg_type: Any, topic: str, qos: Any) -> _Publisher:
        assert isinstance(qos, _QoS)
        pub = _Publisher(msg_type, topic, qos)
        self.publishers.append(pub)
        return pub

    def create_subscription(self, msg_type: Any, topic: str, cb: Any, qos: Any) -> _Subscription:
        assert isinstance(qos, _QoS)
        sub = _Subscription(topic, cb, qos)
        self.subs.append(sub)
        return sub

    def create_timer(self, period: float, cb: Any) -> Any:
        self.timers.append(cb)
        return cb

    def get_publishers_info_by_topic(self, topic: str) -> list:
        return self.publishers_info.get(topic, [])

    def destroy_node(self) -> None:
        self.destroyed = True


def _install_fake_rclpy(monkeypatch: pytest.MonkeyPatch) -> dict:
    calls: dict = {"executors": 0}
    rclpy = types.ModuleType("rclpy")
    ctx_mod = types.ModuleType("rclpy.context")

    class Context:
        def __init__(self) -> None:
            self.args: list | None = None
            self._ok = False

        def init(self, args: Any = None, *, domain_id: Any = None) -> None:
            self.args, self._ok = args, True

        def ok(self) -> bool:
            return self._ok

        def try_shutdown(self) -> None:
            self._ok = False

        def get_domain_id(self) -> int:
            return 7

    default_context = Context()
    ctx_mod.Context = Context

    def init(*, args: Any = None, context: Any = None, domain_id: Any = None,
             signal_handler_options: Any = None) -> None:  # fmt: skip
        context = default_context if context is None else context
        if signal_handler_options is None:
            signal_handler_options = "ALL" if context is default_context else "NO"
        context.init(args, domain_id=domain_id)
        calls["init"] = {"args": args, "signal_handler_options": signal_handler_options}

    def create_node(name: str, **kw: Any) -> _Node:
        node = _Node(name, **kw)
        calls.setdefault("nodes", []).append(node)
        return node

    rclpy.context = ctx_mod
    rclpy.init = init
    rclpy.create_node = create_node
    rclpy.ok = lambda *, context=None: (context or default_context).ok()
    rclpy.try_shutdown = lambda *, context=None: (context or default_context).try_shutdown()

    qos = types.ModuleType("rclpy.qos")
    for enum_name, members in {
        "HistoryPolicy": ["KEEP_LAST", "KEEP_ALL", "SYSTEM_DEFAULT"],
        "ReliabilityPolicy": ["RELIABLE", "BEST_EFFORT", "SYSTEM_DEFAULT"],
        "DurabilityPolicy": ["VOLATILE", "TRANSIENT_LOCAL", "SYSTEM_DEFAULT"],
        "LivelinessPolicy": ["AUTOMATIC", "MANUAL_BY_TOPIC", "SYSTEM_DEFAULT"],
        "QoSCompatibility": ["OK", "WARNING", "ERROR"],
    }.items():
        setattr(qos, enum_name, enum.Enum(enum_name, members))
    qos.QoSProfile = _QoS

    def qos_check_compatible(pub: _QoS, sub: _QoS) -> tuple:
        if pub.reliability.name == "BEST_EFFORT" and sub.reliability.name == "RELIABLE":
            return qos.QoSCompatibility.ERROR, "ERROR: Best effort publisher and reliable sub"
        if pub.durability.name == "VOLATILE" and sub.durability.name == "TRANSIENT_LOCAL":
            return qos.QoSCompatibility.ERROR, "ERROR: Volatile publisher, transient local sub"
        return qos.QoSCompatibility.OK, ""

    qos.qos_check_compatible = qos_check_compatible
    duration = types.ModuleType("rclpy.duration")
    duration.Duration = _Duration
    parameter = types.ModuleType("rclpy.parameter")
    parameter.Parameter = _Param
    exceptions = types.ModuleType("rclpy.exceptions")
    for cls in (ParameterException, ParameterNotDeclaredException, InvalidParameterTypeException,
                ParameterAlreadyDeclaredException, InvalidParameterValueException,
                ParameterUninitializedException):  # fmt: skip
        setattr(exceptions, cls.__name__, cls)
    executors = types.ModuleType("rclpy.executors")

    class ExternalShutdownException(Exception):
        pass

    class SingleThreadedExecutor:
        def __init__(self, *, context: Any = None) -> None:
            self._context = default_context if context is None else context
            if not self._context.ok():  # its GuardCondition needs a valid context
                raise RCLError("the given context is not valid, either rcl_init() was not "
                               "called or rcl_shutdown() was called.")  # fmt: skip
            calls["executors"] += 1
            self.nodes: list = []
            self.woken = 0
            self._is_shutdown = False
            self._next_timer = 0

        def add_node(self, node: Any) -> None:
            if node.executor is not None and node.executor is not self:
                node.executor.remove_node(node)
            if node not in self.nodes:
                self.nodes.append(node)
            node.executor = self

        def remove_node(self, node: Any) -> None:
            self.nodes.remove(node)
            node.executor = None

        def wake(self) -> None:
            self.woken += 1

        def spin_once(self, timeout_sec: float | None = None) -> None:
            if self._is_shutdown:
                return
            if not self._context.ok():
                raise ExternalShutdownException()
            for node in self.nodes:  # one ready callback: a message first, else a timer
                for sub in node.subs:
                    if sub.pending:
                        sub.callback(sub.pending.pop(0))
                        return
            timers = [cb for node in self.nodes for cb in node.timers]
            if timers:
                timers[self._next_timer % len(timers)]()
                self._next_timer += 1

        def spin(self) -> None:
            while self._context.ok() and not self._is_shutdown:
                self.spin_once()

        def shutdown(self, timeout_sec: float | None = None) -> bool:
            self._is_shutdown = True
            return True

    executors.SingleThreadedExecutor = SingleThreadedExecutor
    executors.ExternalShutdownException = ExternalShutdownException
    rcl_interfaces = types.ModuleType("rcl_interfaces")
    rcl_msg = types.ModuleType("rcl_interfaces.msg")
    rcl_msg.ParameterDescriptor = ParameterDescriptor
    rcl_msg.SetParametersResult = SetParametersResult
    sensor_msgs = types.ModuleType("sensor_msgs")
    sensor_msg = types.ModuleType("sensor_msgs.msg")
    sensor_msg.JointState = type("JointState", (), {})
    for name, mod in {
        "rclpy": rclpy, "rclpy.context": ctx_mod, "rclpy.qos": qos, "rclpy.duration": duration,
        "rclpy.parameter": parameter, "rclpy.executors": executors,
        "rclpy.exceptions": exceptions,
        "rcl_interfaces": rcl_interfaces, "rcl_interfaces.msg": rcl_msg,
        "sensor_msgs": sensor_msgs, "sensor_msgs.msg": sensor_msg,
    }.items():  # fmt: skip
        monkeypatch.setitem(sys.modules, name, mod)
    return calls


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> Any:
    """The stand-in installed and the rclpy backend requested; shut down afterwards."""
    calls = _install_fake_rclpy(monkeypatch)
    monkeypatch.setenv("RNN_ROS_BACKEND", "rclpy")
    yield calls
    rt.shutdown()


def _node(argv: list | None = None, **kw: Any) -> tuple[Any, _Node]:
    argv = argv or ["prog"]
    if rt.backend_name() is None:
        rt.init(argv, install_signal_handlers=False)
    node = rt.create_node("n", args=argv, **kw)
    return node, node.rclpy_node


# -- the stand-in is as strict as rclpy ----------------------------------------------------
def test_stand_in_refuses_what_rclpy_refuses(fake: dict) -> None:
    rt.init(["prog"], install_signal_handlers=False)
    ctx = sys.modules["rclpy.context"].Context()
    sys.modules["rclpy"].init(args=["prog", "--ros-args", "-p", "q:=[0.1, 0.2]"], context=ctx)
    raw = sys.modules["rclpy"].create_node("raw", context=ctx)
    assert _Type.from_parameter_value([]) is _Type.BYTE_ARRAY
    with pytest.raises(InvalidParameterTypeException, match="expecting type 'BYTE_ARRAY'"):
        raw.declare_parameter("q", [], ParameterDescriptor())  # the old adapter's call
    raw.declare_parameter("t", _Type.STRING_ARRAY, ParameterDescriptor())
    assert raw._parameters["t"].type_ is _Type.NOT_SET
    with pytest.raises(ParameterUninitializedException):
        raw.get_parameter("t")
    with pytest.raises(TypeError):
        raw.declare_parameter("d", 1.0, types.SimpleNamespace())
    (result,) = raw.set_parameters([_Param("t", value=[1, 2])])
    assert not result.successful and result.reason.startswith("Wrong parameter type")
    with pytest.raises(AssertionError):
        _QoS(depth=1, bogus=2)
    pub = raw.create_publisher(sys.modules["sensor_msgs.msg"].JointState, "/x", _QoS(depth=1))
    with pytest.raises(TypeError):
        pub.publish("not a JointState")
    log = _Logger()
    for _ in range(3):
        log.error("same site", throttle_duration_sec=1.0)
    assert len(log.lines) == 1


# -- start-up, selection, signals -----------------------------------------------------------
def test_auto_stays_on_dds_where_rclpy_imports(monkeypatch, capfd) -> None:
    _install_fake_rclpy(monkeypatch)
    monkeypatch.delenv("RNN_ROS_BACKEND", raising=False)
    assert rt.init(["prog"], install_signal_handlers=False) == "dds"
    try:
        (line,) = [x for x in capfd.readouterr().err.splitlines() if "backend dds" in x]
        assert "rclpy imports here, RNN_ROS_BACKEND=rclpy selects it" in line
    finally:
        rt.shutdown()


def test_same_node_code_runs_on_the_rclpy_adapter(fake: dict, capfd) -> None:
    argv = ["prog", "--ros-args", "-p", "rate_hz:=500.0"]
    assert rt.init(argv, install_signal_handlers=False) == "rclpy"
    assert fake["init"]["args"] == argv
    assert "backend rclpy" in capfd.readouterr().err
    node = rt.create_node("ctrl", args=argv, parameter_overrides={"gain": 2.0})
    raw = fake["nodes"][0]
    assert raw.cli_args is None  # the same argv is already the context's global arguments
    assert node.declare_parameter("rate_hz", 1000.0).value == 500.0
    assert node.declare_parameter("gain", 1.0).value == 2.0
    with pytest.raises(rt.ParameterValueError, match="'gain2' must be within"):
        node.declare_parameter("gain2", 5.0, validators=[rt.in_range(0, 1)])
    JointState = rt.get_message_type("sensor_msgs/msg/JointState")
    assert JointState is sys.modules["sensor_msgs.msg"].JointState
    from ros2_runtime.interfaces import Node, Publisher, Subscription

    for profile in (rt.qos_profile_default, rt.qos_profile_sensor_data, rt.qos_profile_clock,
                    rt.qos_profile_system_default, rt.qos_profile_transient_local,
                    rt.qos_profile_rosout, rt.QoSProfile(deadline_ns=5, depth=3)):  # fmt: skip
        pub = node.create_publisher(JointState, "/cmd", profile)  # every key known to rclpy
    assert raw.publishers[-1].qos_profile.deadline.nanoseconds == 5
    assert raw.publishers[-2].qos_profile.lifespan.nanoseconds == 10_000_000_000
    assert isinstance(node, Node) and isinstance(pub, Publisher)
    pub.publish(JointState())
    with pytest.raises(TypeError):
        pub.publish("m")  # rclpy checks the class
    sub = node.create_subscription(JointState, "/js", lambda m: None, 10)
    assert isinstance(sub, Subscription)


def test_signal_handlers_installed_and_stop_the_spin(fake: dict) -> None:
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    rt.init(["prog"])  # install_signal_handlers=True
    assert fake["init"]["signal_handler_options"] == "NO"  # rclpy installed none of its own
    node, _raw = _node()
    ticks: list = []
    node.create_timer(0.001, lambda: ticks.append(1))
    rt.spin_once(node, 0.0)
    assert ticks == [1]
    signal.raise_signal(signal.SIGTERM)  # the handler runs before the next bytecode
    assert not rt.ok()
    rt.spin(node)  # returns at once
    assert not rt.spin_until(lambda: False, node, timeout_sec=None)
    with pytest.raises(KeyboardInterrupt):  # a second signal: let the user out
        signal.raise_signal(signal.SIGINT)
    assert ticks == [1]
    rt.shutdown()
    assert {s: signal.getsignal(s) for s in before} == before


def test_sigint_stops_spin_without_keyboard_interrupt(fake: dict) -> None:
    rt.init(["prog"])
    node, _raw = _node()
    seen: list = []

    def tick() -> None:
        seen.append(1)
        if len(seen) == 3:
            signal.raise_signal(signal.SIGINT)

    node.create_timer(0.001, tick)
    rt.spin(node)  # no KeyboardInterrupt; the third tick's signal ends the spin
    assert seen == [1, 1, 1]


# -- executor ------------------------------------------------------------------------------
def test_one_executor_reused_and_quiet_after_shutdown(fake: dict) -> None:
    node, raw = _node()
    other = rt.create_node("m", args=["prog"])
    got: list = []
    node.create_subscription(sys.modules["sensor_msgs.msg"].JointState, "/js", got.append, 10)
    raw.subs[0].pending.extend(["a", "b", "c"])
    for _ in range(3):
        rt.spin_once(node, 0.0)
    rt.spin_once([node, other], 0.0)
    rt.spin_once(node, 0.0)
    assert got == ["a", "b", "c"] and fake["executors"] == 1
    assert raw.executor is not None and other.rclpy_node.executor is None  # set follows call
    sys.modules["rclpy"].try_shutdown(context=rt._runtime.context)  # an external shutdown
    rt.spin_once(node, 0.0)  # ExternalShutdownException absorbed
    rt.spin(node)
    assert not rt.spin_until(lambda: False, node, timeout_sec=1.0)
    assert not rt.ok() and fake["executors"] == 1  # no executor built on a dead context


# -- parameters ----------------------------------------------------------------------------
def test_list_parameters_every_scenario_plant_sim(fake: dict) -> None:
    """plant_sim's schema (initial_position: double[] with a [] default) on every scenario:
    declared as rclpy accepts it, giving the values the dds store gives."""
    from plant_sim.node import SCHEMA
    from ros2_runtime.arguments import parse_ros_args
    from ros2_runtime.params import resolve_overrides

    files = sorted(glob.glob(os.path.join(os.path.dirname(__file__), "../../scenarios/*.yaml")))
    assert len(files) >= 55
    rt.init(["prog"], install_signal_handlers=False)
    for i, path in enumerate(files):
        rules = parse_ros_args(["prog", "--ros-args", "--params-file", path]).params
        overrides = resolve_overrides(rules, "/plant_sim")
        node = rt.create_node(f"plant_sim{i}", parameter_overrides=overrides)
        got = SCHEMA.declare(node)
        store = ParameterStore(overrides)
        want = {s.name: store.declare(s.name, s.default, type_=s.parameter_type).value
                for s in SCHEMA.specs}  # fmt: skip
        assert got == want, path
        p = node.get_parameter("initial_position")
        assert p.type_ is ParameterType.DOUBLE_ARRAY and p.value == overrides["initial_position"]


def test_typed_empty_and_type_only_declarations(fake: dict) -> None:
    node, _raw = _node(["prog", "--ros-args", "-p", "ready_topics:=[/a, /b]"])
    ready = node.declare_parameter("ready_topics", [], type_=ParameterType.STRING_ARRAY)
    assert (ready.value, ready.type_) == (["/a", "/b"], ParameterType.STRING_ARRAY)
    empty = node.declare_parameter("extra", [], type_=ParameterType.DOUBLE_ARRAY, read_only=True)
    assert (empty.value, empty.type_) == ([], ParameterType.DOUBLE_ARRAY)
    assert node.get_parameter("extra") == empty
    only = node.declare_parameter("joints", type_=ParameterType.STRING_ARRAY)
    assert (only.value, only.type_) == (None, ParameterType.STRING_ARRAY)
    assert node.get_parameter("joints") == only  # rclpy itself raises here
    assert node.set_parameter("joints", ["j1"]).value == ["j1"]
    with pytest.raises(rt.ParameterValueError, match="give a default value or type_="):
        node.declare_parameter("nothing")
    with pytest.raises(rt.ParameterValueError, match="empty sequence has no parameter type"):
        node.declare_parameter("untyped", [])


def _dds_error(overrides: dict, action: Any) -> str:
    store = ParameterStore(overrides)
    with pytest.raises(rt.ParameterError) as info:
        action(store)
    return str(info.value)


def test_parameter_errors_as_the_dds_backend(fake: dict) -> None:
    node, _raw = _node(["prog", "--ros-args", "-p", "rate:=fast", "-p", "q0:=[1, 2]"])
    with pytest.raises(rt.ParameterTypeError) as info:
        node.declare_parameter("rate", 1000.0)
    assert str(info.value) == _dds_error({"rate": "fast"}, lambda s: s.declare("rate", 1000.0))
    with pytest.raises(rt.ParameterTypeError) as info:
        node.declare_parameter("q0", [], type_=ParameterType.DOUBLE_ARRAY)
    assert str(info.value) == _dds_error(
        {"q0": [1, 2]}, lambda s: s.declare("q0", [], type_=ParameterType.DOUBLE_ARRAY)
    )
    with pytest.raises(rt.ParameterTypeError) as info:
        node.declare_parameter("scalar", [], type_=ParameterType.DOUBLE)
    assert str(info.value) == _dds_error(
        {}, lambda s: s.declare("scalar", [], type_=ParameterType.DOUBLE)
    )
    node.declare_parameter("gain", 1.0)
    with pytest.raises(rt.ParameterError, match="already declared"):
        node.declare_parameter("gain", 1.0)
    with pytest.raises(rt.ParameterError, match="'nope' is not declared"):
        node.get_parameter("nope")
    with pytest.raises(rt.ParameterTypeError) as info:
        node.set_parameter("gain", "high")
    assert str(info.value) == _dds_error(
        {}, lambda s: (s.declare("gain", 1.0), s.set("gain", "high"))
    )
    node.declare_parameter("fixed", 2, read_only=True)
    with pytest.raises(rt.ParameterValueError) as info:
        node.set_parameter("fixed", 3)
    assert str(info.value) == _dds_error(
        {}, lambda s: (s.declare("fixed", 2, read_only=True), s.set("fixed", 3))
    )


def test_set_parameters_result_is_checked(fake: dict) -> None:
    node, _raw = _node()
    node.declare_parameter("gain", 1.0)
    node.add_on_set_parameters_callback(
        lambda params: SetParametersResult(False, "gain is locked while running")
    )
    with pytest.raises(rt.ParameterValueError, match="parameter 'gain': gain is locked"):
        node.set_parameter("gain", 2.0)
    assert node.get_parameter("gain").value == 1.0
    with pytest.raises(rt.ParameterValueError, match="parameter 'other': gain is locked"):
        node.declare_parameter("other", 1.0)  # InvalidParameterValueException, mapped


# -- callbacks, matching, flush ------------------------------------------------------------
def test_callback_errors_throttled_per_callback(fake: dict) -> None:
    node, raw = _node()
    JointState = sys.modules["sensor_msgs.msg"].JointState

    def boom(msg: Any) -> None:
        raise RuntimeError(f"boom {msg}")

    node.create_subscription(JointState, "/a", boom, 10)
    node.create_subscription(JointState, "/b", boom, 10)
    node.create_timer(0.01, lambda: 1 / 0)
    raw.subs[0].pending.extend(["a1", "a2"])
    raw.subs[1].pending.append("b1")
    for _ in range(4):
        rt.spin_once(node, 0.0)
    errors = [m for level, m in raw.logger.lines if level == "error"]
    assert len(errors) == 3, errors  # a1, b1, the timer; a2 throttled (same callback, < 1 s)
    assert any("a1" in m for m in errors) and any("b1" in m for m in errors)
    assert any("ZeroDivisionError" in m for m in errors)


def test_publisher_count_leaves_out_incompatible_publishers(fake: dict) -> None:
    node, raw = _node()
    q = sys.modules["rclpy.qos"]
    JointState = sys.modules["sensor_msgs.msg"].JointState
    sub = node.create_subscription(JointState, "/js", lambda m: None, 10)  # reliable
    raw.publishers_info["/js"] = [
        types.SimpleNamespace(qos_profile=_QoS(depth=5, reliability=q.ReliabilityPolicy.RELIABLE,
                                               durability=q.DurabilityPolicy.VOLATILE)),
        types.SimpleNamespace(qos_profile=_QoS(depth=5,
                                               reliability=q.ReliabilityPolicy.BEST_EFFORT,
                                               durability=q.DurabilityPolicy.VOLATILE)),
    ]  # fmt: skip
    assert sub.get_publisher_count() == 1
    assert sub.wait_for_publishers(1, timeout=0.0)
    assert not sub.wait_for_publishers(2, timeout=0.0)


def test_flush_waits_for_acks_of_reliable_publishers(fake: dict) -> None:
    from node_suite import flush

    node, raw = _node()
    JointState = sys.modules["sensor_msgs.msg"].JointState
    node.create_publisher(JointState, "/reliable", 10)
    node.create_publisher(JointState, "/sensor", rt.qos_profile_sensor_data)
    assert flush(node, timeout=2.0)
    reliable, sensor = raw.publishers
    assert len(reliable.acked_waits) == 1 and 0 < reliable.acked_waits[0] <= 2_000_000_000
    assert sensor.acked_waits == []


def test_run_node_on_rclpy_stops_cleanly_on_sigterm(fake: dict) -> None:
    """suite.run_node end to end on the adapter: start-up (its StartupInterrupted handlers
    installed over the runtime's and restored), the run, a SIGTERM from a callback, close(),
    flush, exit 0, and the signal handlers of before."""
    from node_suite import run_node

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    JointState = sys.modules["sensor_msgs.msg"].JointState
    closed: list = []

    class Obj:
        match_timeout = 5.0

        def __init__(self, node: Any) -> None:
            self.node, self.ticks = node, 0
            self.pub = node.create_publisher(JointState, "/out", 10)

        def matched(self) -> bool:
            return True

        def unmatched(self) -> list:
            return []

        def start(self) -> None:
            self.node.create_timer(0.001, self.tick)

        def tick(self) -> None:
            self.ticks += 1
            self.pub.publish(JointState())
            if self.ticks == 5:
                signal.raise_signal(signal.SIGTERM)

        def close(self) -> None:
            closed.append(self.ticks)

    assert run_node("n", Obj, ["prog"]) == 0
    assert closed == [5]  # nothing ran after the signal
    (raw,) = fake["nodes"]
    assert len(raw.publishers[0].sent) == 5 and len(raw.publishers[0].acked_waits) == 1
    assert raw.destroyed and not rt.ok()
    assert {s: signal.getsignal(s) for s in before} == before
