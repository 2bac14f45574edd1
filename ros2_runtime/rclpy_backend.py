"""The rclpy backend: the same node interface on a real ROS 2 Jazzy install.

Thin adapters over rclpy's documented API (rclpy.init/create_node/spin, Node.create_publisher,
create_subscription, create_timer, declare_parameter, get_clock, get_logger). Messages are the
ROS packages' own classes (:func:`message_type`). rclpy parses ``--ros-args`` itself.

Not exercised on these machines (no ROS 2 install); only import-free parts are tested.
"""

import importlib
import time
from collections.abc import Callable, Sequence
from typing import Any

from .clock import Time
from .params import Parameter, ParameterType, Validator
from .errors import ParameterValueError
from .qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
    as_profile,
)

__all__ = ["RclpyRuntime", "message_type", "to_rclpy_qos"]


def message_type(ros_type: str) -> type:
    """``"sensor_msgs/msg/JointState"`` -> ``sensor_msgs.msg.JointState``."""
    pkg, kind, name = ros_type.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def to_rclpy_qos(profile: QoSProfile) -> Any:
    from rclpy.duration import Duration as RclDuration
    from rclpy import qos as q

    kwargs: dict[str, Any] = {
        "history": {
            HistoryPolicy.KEEP_LAST: q.HistoryPolicy.KEEP_LAST,
            HistoryPolicy.KEEP_ALL: q.HistoryPolicy.KEEP_ALL,
            HistoryPolicy.SYSTEM_DEFAULT: q.HistoryPolicy.SYSTEM_DEFAULT,
        }[profile.history],
        "depth": profile.depth,
        "reliability": {
            ReliabilityPolicy.RELIABLE: q.ReliabilityPolicy.RELIABLE,
            ReliabilityPolicy.BEST_EFFORT: q.ReliabilityPolicy.BEST_EFFORT,
            ReliabilityPolicy.SYSTEM_DEFAULT: q.ReliabilityPolicy.SYSTEM_DEFAULT,
        }[profile.reliability],
        "durability": {
            DurabilityPolicy.VOLATILE: q.DurabilityPolicy.VOLATILE,
            DurabilityPolicy.TRANSIENT_LOCAL: q.DurabilityPolicy.TRANSIENT_LOCAL,
            DurabilityPolicy.SYSTEM_DEFAULT: q.DurabilityPolicy.SYSTEM_DEFAULT,
        }[profile.durability],
        "liveliness": {
            LivelinessPolicy.AUTOMATIC: q.LivelinessPolicy.AUTOMATIC,
            LivelinessPolicy.MANUAL_BY_TOPIC: q.LivelinessPolicy.MANUAL_BY_TOPIC,
            LivelinessPolicy.SYSTEM_DEFAULT: q.LivelinessPolicy.SYSTEM_DEFAULT,
        }[profile.liveliness],
    }
    if profile.deadline_ns:
        kwargs["deadline"] = RclDuration(nanoseconds=profile.deadline_ns)
    if profile.lifespan_ns:
        kwargs["lifespan"] = RclDuration(nanoseconds=profile.lifespan_ns)
    if profile.liveliness_lease_duration_ns:
        kwargs["liveliness_lease_duration"] = RclDuration(
            nanoseconds=profile.liveliness_lease_duration_ns
        )
    return q.QoSProfile(**kwargs)


def _wait(count: Callable[[], int], n: int, timeout: float | None) -> bool:
    deadline = None if timeout is None else time.monotonic() + timeout
    while count() < n:
        if deadline is not None and time.monotonic() >= deadline:
            return False
        time.sleep(0.002)
    return True


def _guarded(logger: Any, what: str, fn: Callable[..., None]) -> Callable[..., None]:
    def call(*args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # noqa: BLE001 - never take the node down
            logger.error(f"exception in {what}: {exc!r}", throttle_duration_sec=1.0)

    return call


class _Publisher:
    def __init__(self, pub: Any, topic: str) -> None:
        self._pub = pub
        self.topic_name = pub.topic_name
        self.publish = pub.publish

    def get_subscription_count(self) -> int:
        return int(self._pub.get_subscription_count())

    def wait_for_subscribers(self, count: int = 1, timeout: float | None = 5.0) -> bool:
        return _wait(self.get_subscription_count, count, timeout)


class _Subscription:
    """rclpy has no matched-publisher count on a subscription; ``Node.count_publishers``
    (publishers discovered on the topic, whatever their QoS) stands in for it."""

    def __init__(self, sub: Any, node: Any) -> None:
        self._sub = sub
        self._node = node
        self.topic_name = sub.topic_name

    def get_publisher_count(self) -> int:
        return int(self._node.count_publishers(self.topic_name))

    def wait_for_publishers(self, count: int = 1, timeout: float | None = 5.0) -> bool:
        return _wait(self.get_publisher_count, count, timeout)


class _Clock:
    def __init__(self, clock: Any) -> None:
        self._clock = clock

    def now_ns(self) -> int:
        return int(self._clock.now().nanoseconds)

    def now(self) -> Time:
        return Time(self.now_ns())


class RclpyNode:
    """Our node interface over an ``rclpy.node.Node`` (``.rclpy_node``)."""

    def __init__(self, node: Any) -> None:
        self.rclpy_node = node
        self._logger = node.get_logger()

    def get_name(self) -> str:
        return str(self.rclpy_node.get_name())

    def get_namespace(self) -> str:
        return str(self.rclpy_node.get_namespace())

    def get_fully_qualified_name(self) -> str:
        return str(self.rclpy_node.get_fully_qualified_name())

    def get_logger(self) -> Any:
        return self._logger

    def get_clock(self) -> _Clock:
        return _Clock(self.rclpy_node.get_clock())

    def now(self) -> Time:
        return self.get_clock().now()

    def resolve_topic_name(self, topic: str) -> str:
        return str(self.rclpy_node.resolve_topic_name(topic))

    def declare_parameter(
        self,
        name: str,
        value: Any = None,
        *,
        type_: ParameterType | None = None,
        read_only: bool = False,
        validators: Sequence[Validator] = (),
        description: str = "",
    ) -> Parameter:
        from rcl_interfaces.msg import ParameterDescriptor

        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        default = value if value is not None else _rclpy_type(type_)
        param = self.rclpy_node.declare_parameter(name, default, descriptor)
        for validator in validators:
            reason = validator(param.value)
            if reason is not None:
                raise ParameterValueError(name, f"parameter '{name}' {reason}")
        return Parameter(name, param.value, ParameterType(param.type_.value))

    def get_parameter(self, name: str) -> Parameter:
        param = self.rclpy_node.get_parameter(name)
        return Parameter(name, param.value, ParameterType(param.type_.value))

    def has_parameter(self, name: str) -> bool:
        return bool(self.rclpy_node.has_parameter(name))

    def set_parameter(self, name: str, value: Any) -> Parameter:
        from rclpy.parameter import Parameter as RclParameter

        self.rclpy_node.set_parameters([RclParameter(name, value=value)])
        return self.get_parameter(name)

    def create_publisher(self, msg_type: type, topic: str, qos: QoSProfile | int) -> _Publisher:
        pub = self.rclpy_node.create_publisher(msg_type, topic, to_rclpy_qos(as_profile(qos)))
        return _Publisher(pub, topic)

    def create_subscription(
        self, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile | int
    ) -> _Subscription:
        wrapped = _guarded(self._logger, f"subscription callback of '{topic}'", callback)
        sub = self.rclpy_node.create_subscription(
            msg_type, topic, wrapped, to_rclpy_qos(as_profile(qos))
        )
        return _Subscription(sub, self.rclpy_node)

    def create_timer(self, timer_period_sec: float, callback: Callable[[], None]) -> Any:
        return self.rclpy_node.create_timer(
            timer_period_sec, _guarded(self._logger, "timer callback", callback)
        )

    def destroy_timer(self, timer: Any) -> None:
        self.rclpy_node.destroy_timer(timer)

    # Services: rclpy's own (its parameter services too); these only delegate.
    def create_service(
        self, srv_type: Any, srv_name: str, callback: Callable[[Any, Any], Any], qos: Any = None
    ) -> Any:
        kwargs = {} if qos is None else {"qos_profile": to_rclpy_qos(as_profile(qos))}
        return self.rclpy_node.create_service(srv_type, srv_name, callback, **kwargs)

    def create_client(self, srv_type: Any, srv_name: str, qos: Any = None) -> Any:
        kwargs = {} if qos is None else {"qos_profile": to_rclpy_qos(as_profile(qos))}
        return self.rclpy_node.create_client(srv_type, srv_name, **kwargs)

    def add_on_set_parameters_callback(self, callback: Callable[[list[Any]], Any]) -> None:
        self.rclpy_node.add_on_set_parameters_callback(callback)

    def add_post_set_parameters_callback(self, callback: Callable[[list[Any]], None]) -> None:
        self.rclpy_node.add_post_set_parameters_callback(callback)

    def destroy_node(self) -> None:
        self.rclpy_node.destroy_node()


def _rclpy_type(type_: ParameterType | None) -> Any:
    if type_ is None:
        return None
    from rclpy.parameter import Parameter as RclParameter

    return RclParameter.Type(type_.value)


class RclpyRuntime:
    name = "rclpy"

    def __init__(self, args: Sequence[str] | None = None, domain_id: int | None = None) -> None:
        import rclpy

        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        kwargs: dict[str, Any] = {"args": list(args) if args else None, "context": self.context}
        if domain_id is not None:
            kwargs["domain_id"] = domain_id
        rclpy.init(**kwargs)
        self.nodes: list[RclpyNode] = []

    def describe(self) -> str:
        import os

        rmw = os.environ.get("RMW_IMPLEMENTATION", "default rmw")
        return f"backend rclpy ({rmw}, domain {self.context.get_domain_id()})"

    def create_node(
        self,
        name: str,
        namespace: str = "",
        args: Sequence[str] | None = None,
        parameter_overrides: dict[str, Any] | None = None,
        enable_rosout: bool = True,
        start_parameter_services: bool = True,
    ) -> RclpyNode:
        from rclpy.parameter import Parameter as RclParameter

        overrides = [RclParameter(k, value=v) for k, v in (parameter_overrides or {}).items()]
        node = self._rclpy.create_node(
            name,
            namespace=namespace or None,
            context=self.context,
            cli_args=list(args[1:]) if args else None,
            parameter_overrides=overrides,
            enable_rosout=enable_rosout,
            start_parameter_services=start_parameter_services,
        )
        wrapped = RclpyNode(node)
        self.nodes.append(wrapped)
        return wrapped

    def executor(self, nodes: Sequence[RclpyNode]) -> Any:
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor(context=self.context)
        for node in nodes:
            ex.add_node(node.rclpy_node)
        return ex

    def spin(self, nodes: Sequence[RclpyNode]) -> None:
        from rclpy.executors import ExternalShutdownException

        ex = self.executor(nodes)
        try:
            ex.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass

    def spin_once(self, nodes: Sequence[RclpyNode], timeout_sec: float | None) -> None:
        ex = self.executor(nodes)
        ex.spin_once(timeout_sec=timeout_sec)

    def message_type(self, ros_type: str) -> type:
        return message_type(ros_type)

    def service_type(self, ros_type: str) -> type:
        return message_type(ros_type)  # "pkg/srv/Name" -> pkg.srv.Name

    def ok(self) -> bool:
        return bool(self._rclpy.ok(context=self.context))

    def request_shutdown(self) -> None:
        self._rclpy.try_shutdown(context=self.context)

    def close(self) -> None:
        for node in self.nodes:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - already destroyed
                pass
        self._rclpy.try_shutdown(context=self.context)
