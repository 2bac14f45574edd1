"""The runtime's interface, as the clients see it, on either backend.

:func:`ros2_runtime.create_node` returns a :class:`Node`; its endpoints are
:class:`Publisher`, :class:`Subscription`, :class:`Timer`, :class:`Service` and :class:`Client`.
Both backends (``dds`` and ``rclpy``) implement these; a client that types against them never
needs to know which one runs. Only what the suite uses is listed; each backend offers more.
"""

from __future__ import annotations

from typing import Any, Callable, Protocol, Sequence, runtime_checkable

from .params import Parameter, ParameterType, Validator
from .qos import QoSProfile

__all__ = ["Node", "Publisher", "Subscription", "Timer", "Service", "Client", "Logger", "Clock"]


class Logger(Protocol):
    """rclpy's logger methods; ``throttle_duration_sec`` limits a repeated line."""

    def debug(self, msg: str, **kw: Any) -> Any: ...
    def info(self, msg: str, **kw: Any) -> Any: ...
    def warning(self, msg: str, **kw: Any) -> Any: ...
    def error(self, msg: str, **kw: Any) -> Any: ...


class Time(Protocol):
    @property
    def nanoseconds(self) -> int: ...


class Clock(Protocol):
    """The node's clock: ROS time (the wall clock, or /clock with ``use_sim_time``)."""

    def now(self) -> Time: ...


@runtime_checkable
class Publisher(Protocol):
    def publish(self, msg: Any) -> None: ...
    def get_subscription_count(self) -> int: ...
    def wait_for_subscribers(self, count: int = 1, timeout: float | None = 5.0) -> bool: ...


@runtime_checkable
class Subscription(Protocol):
    def get_publisher_count(self) -> int: ...
    def wait_for_publishers(self, count: int = 1, timeout: float | None = 5.0) -> bool: ...


class Timer(Protocol):
    def cancel(self) -> None: ...


class Service(Protocol):
    """A service server; its callback gets ``(request, response)`` and returns the response."""


class Client(Protocol):
    def wait_for_service(self, timeout_sec: float | None = None) -> bool: ...
    def call(self, request: Any, timeout_sec: float | None = None) -> Any: ...
    def call_async(self, request: Any) -> Any: ...


@runtime_checkable
class Node(Protocol):
    """A ROS 2 node: names, clock, logger, parameters, endpoints."""

    def get_name(self) -> str: ...
    def get_namespace(self) -> str: ...
    def get_fully_qualified_name(self) -> str: ...
    def get_logger(self) -> Any: ...
    def get_clock(self) -> Any: ...
    def resolve_topic_name(self, topic: str) -> str: ...

    def declare_parameter(
        self,
        name: str,
        value: Any = None,
        *,
        type_: ParameterType | None = None,
        read_only: bool = False,
        validators: Sequence[Validator] = (),
        description: str = "",
    ) -> Parameter: ...
    def get_parameter(self, name: str) -> Parameter: ...
    def has_parameter(self, name: str) -> bool: ...
    def add_on_set_parameters_callback(
        self, callback: Callable[[list[Parameter]], Any]
    ) -> None: ...
    def add_post_set_parameters_callback(
        self, callback: Callable[[list[Parameter]], None]
    ) -> None: ...

    def create_publisher(self, msg_type: type, topic: str, qos: QoSProfile | int) -> Any: ...
    def create_subscription(
        self,
        msg_type: type,
        topic: str,
        callback: Callable[[Any], None],
        qos: QoSProfile | int,
        **kw: Any,
    ) -> Any: ...
    def create_timer(self, timer_period_sec: float, callback: Callable[[], None]) -> Any: ...
    def create_service(
        self, srv_type: Any, srv_name: str, callback: Callable[[Any, Any], Any], **kw: Any
    ) -> Any: ...
    def create_client(self, srv_type: Any, srv_name: str, **kw: Any) -> Any: ...
    def destroy_node(self) -> None: ...
