"""ros2_runtime: the small ROS 2 node interface of this suite, on two backends.

- ``dds``: Cyclone DDS (PyPI ``cyclonedds``) speaking ROS 2 Jazzy's wire conventions;
- ``rclpy``: a real ROS 2 install, when ``rclpy`` is importable and asked for.

Selection: ``init(backend=...)``, else ``$RNN_ROS_BACKEND`` (``rclpy|dds|auto``), else auto,
which is dds (the path the tests run) even where rclpy imports; the choice and its reason are
one log line at start. Typical node::

    import sys
    import ros2_runtime as rt

    def main() -> int:
        rt.init(sys.argv)
        node = rt.create_node("rnn_controller", args=sys.argv)
        JointState = rt.get_message_type("sensor_msgs/msg/JointState")
        Float64MultiArray = rt.get_message_type("std_msgs/msg/Float64MultiArray")
        rate = node.declare_parameter("rate_hz", 1000.0, validators=[rt.positive]).value
        pub = node.create_publisher(Float64MultiArray, "/effort_controller/commands", 10)
        node.create_subscription(JointState, "/joint_states", on_state, rt.qos_profile_sensor_data)
        node.create_timer(1.0 / rate, on_tick)
        pub.wait_for_subscribers(1, timeout=5.0)
        rt.spin(node)          # returns on SIGINT/SIGTERM
        rt.shutdown()
        return 0
"""

import sys
from collections.abc import Callable, Sequence
from typing import Any

from .backend import ENV_VAR, select_backend_with_reason
from .clock import Clock, ClockType, Duration, Time
from .errors import (
    ArgumentError,
    BackendError,
    ParameterError,
    ParametersFileError,
    ParameterTypeError,
    ParameterValueError,
    Ros2RuntimeError,
)
from .logging import Logger
from .params import Parameter, ParameterType, in_range, not_empty, one_of, positive
from .qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_clock,
    qos_profile_default,
    qos_profile_rosout,
    qos_profile_sensor_data,
    qos_profile_system_default,
    qos_profile_transient_local,
)

__all__ = [
    "ArgumentError",
    "BackendError",
    "Clock",
    "ClockType",
    "Duration",
    "DurabilityPolicy",
    "ENV_VAR",
    "HistoryPolicy",
    "LivelinessPolicy",
    "Logger",
    "Parameter",
    "ParameterError",
    "ParameterType",
    "ParameterTypeError",
    "ParameterValueError",
    "ParametersFileError",
    "QoSProfile",
    "ReliabilityPolicy",
    "Ros2RuntimeError",
    "Time",
    "backend_name",
    "create_executor",
    "create_node",
    "get_message_type",
    "get_service_type",
    "serialized",
    "type_hash",
    "in_range",
    "init",
    "not_empty",
    "ok",
    "one_of",
    "positive",
    "qos_profile_clock",
    "qos_profile_default",
    "qos_profile_rosout",
    "qos_profile_sensor_data",
    "qos_profile_system_default",
    "qos_profile_transient_local",
    "shutdown",
    "spin",
    "spin_once",
    "spin_until",
]

_runtime: Any = None
#: False after ``--disable-rosout-logs`` among init()'s arguments: rcl decides /rosout for the
#: whole context from its global arguments (rcl logging.c rcl_logging_configure_with_output_handler
#: sets g_rcl_logging_rosout_enabled; rclpy node.cpp creates a node's /rosout publisher only if
#: rcl_logging_rosout_enabled() and enable_rosout).
_rosout_enabled = True


def init(
    args: Sequence[str] | None = None,
    *,
    backend: str | None = None,
    domain_id: int | None = None,
    install_signal_handlers: bool = True,
    intra_process: bool = False,
) -> str:
    """Start the runtime; returns the backend's name (``"dds"`` or ``"rclpy"``).

    ``args``: the full ``sys.argv`` (its ``--ros-args`` apply to every node). ``domain_id``
    overrides ``$ROS_DOMAIN_ID``. SIGINT/SIGTERM then make :func:`spin` return.
    ``intra_process``: the nodes created in this process deliver messages to each other
    without DDS (as rclcpp's ``use_intra_process_comms`` in a component container), while
    subscribers in other processes still get them over DDS: see ``ros2_runtime/dds/intra.py``.
    The rclpy backend has no intra-process path (rclpy has none; it is rclcpp's): there the
    flag is accepted and messages between the process's nodes go through the rmw.
    """
    global _runtime, _rosout_enabled
    if _runtime is not None:
        raise Ros2RuntimeError("ros2_runtime.init() called twice without shutdown()")
    name, reason = select_backend_with_reason(backend)
    if name == "rclpy":
        from .rclpy_backend import RclpyRuntime

        _runtime = RclpyRuntime(args, domain_id, intra_process=intra_process)
        if install_signal_handlers:
            _runtime.install_signal_handlers()
    else:
        from .arguments import parse_ros_args
        from .dds.runtime import DdsRuntime

        _rosout_enabled = parse_ros_args(args).rosout_enabled
        _runtime = DdsRuntime(args, domain_id, intra_process=intra_process)
        if install_signal_handlers:
            _runtime.context.install_signal_handlers()
    Logger("ros2_runtime").info(f"{_runtime.describe()}: {reason}")
    return name


def _rt() -> Any:
    if _runtime is None:
        init()
    return _runtime


def backend_name() -> str | None:
    """``"dds"``, ``"rclpy"``, or None before :func:`init`."""
    return None if _runtime is None else _runtime.name


def create_node(
    name: str,
    namespace: str = "",
    args: Sequence[str] | None = None,
    *,
    parameter_overrides: dict[str, Any] | None = None,
    enable_rosout: bool = True,
    start_parameter_services: bool = True,
) -> Any:
    """A node named ``name`` in ``namespace``; ``args`` (a full argv) may carry ``--ros-args``
    (``-p``, ``--params-file``, ``-r`` incl. ``__node``/``__ns``). Calls :func:`init` if
    needed. ``parameter_overrides`` win over the command line. Log lines also go to /rosout
    unless ``enable_rosout`` is false or init() got ``--disable-rosout-logs``, and the node
    offers the six parameter services (and publishes /parameter_events) unless
    ``start_parameter_services`` is false (as in rclpy)."""
    rt = _rt()
    enable_rosout = enable_rosout and (rt.name != "dds" or _rosout_enabled)
    return rt.create_node(
        name, namespace, args, parameter_overrides, enable_rosout, start_parameter_services
    )


def _nodes(nodes: Any) -> list[Any]:
    if nodes is None:
        rt = _rt()
        return list(rt.context.nodes) if rt.name == "dds" else list(rt.nodes)
    return list(nodes) if isinstance(nodes, (list, tuple)) else [nodes]


def spin(nodes: Any = None) -> None:
    """Run the callbacks of one node or a list of nodes (default: every node) until shutdown
    (SIGINT/SIGTERM or :func:`shutdown`)."""
    _rt().spin(_nodes(nodes))


def spin_once(nodes: Any = None, timeout_sec: float | None = None) -> None:
    _rt().spin_once(_nodes(nodes), timeout_sec)


def spin_until(
    condition: Callable[[], bool], nodes: Any = None, timeout_sec: float | None = None
) -> bool:
    """Spin until ``condition()`` holds; False on timeout [s] or shutdown."""
    rt = _rt()
    return bool(rt.spin_until(_nodes(nodes), condition, timeout_sec))


def create_executor(nodes: Sequence[Any] = ()) -> Any:
    """A single-threaded executor over ``nodes`` (``add_node``, ``spin``, ``spin_once``)."""
    return _rt().executor(list(nodes))


def get_message_type(ros_type: str) -> type:
    """The backend's class for ``"pkg/msg/Name"``: ros2_runtime.msgs on dds (any other Jazzy
    type is generated from rosbags' typestore), the ROS package's own class on rclpy."""
    return _rt().message_type(ros_type)


def get_service_type(ros_type: str) -> Any:
    """The backend's service type for ``"pkg/srv/Name"`` (``.Request``, ``.Response``):
    ros2_runtime.msgs.SERVICE_TYPES on dds, the ROS package's own class on rclpy."""
    return _rt().service_type(ros_type)


def type_hash(ros_type: str) -> str | None:
    """The RIHS01 type hash of ``"pkg/msg/Name"`` (REP 2011, as Jazzy announces it for each
    endpoint and rosbag2 records it per topic); None for a type rosbags does not know."""
    from .dds.typehash import type_hash as _hash  # pure computation, no DDS

    return _hash(ros_type)


def serialized(msg: Any) -> bytes:
    """The CDR bytes (4-byte encapsulation header first) of a message as a subscription
    callback got it: a message object, or what a ``raw=True`` subscription delivers (on either
    backend). What a bag stores."""
    return bytes(_rt().serialized(msg))


def ok() -> bool:
    return _runtime is not None and bool(_runtime.ok())


def request_shutdown() -> None:
    """Make :func:`spin` return soon (thread- and signal-safe); :func:`shutdown` still needed."""
    if _runtime is not None:
        _runtime.request_shutdown()


def shutdown() -> None:
    """Destroy every node and the participant; safe to call twice."""
    global _runtime, _rosout_enabled
    _rosout_enabled = True
    if _runtime is not None:
        runtime, _runtime = _runtime, None
        runtime.close()
    sys.stderr.flush()
