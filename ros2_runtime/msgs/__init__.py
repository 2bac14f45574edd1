"""ROS 2 Jazzy message types for the Cyclone DDS backend, one definition each, field for field.

Import them from here or from the per-package modules::

    from ros2_runtime.msgs import JointState, Float64MultiArray

``MESSAGE_TYPES`` maps the ROS name (``"sensor_msgs/msg/JointState"``) to the class;
:func:`ros_type_of` goes back. ``SERVICE_TYPES`` maps ``"pkg/srv/Name"`` to its
:class:`~ros2_runtime.msgs._srv.ServiceType` (``.Request``, ``.Response``). On the rclpy backend use
:func:`ros2_runtime.get_message_type` instead, which returns the ROS package's own class.
"""

from . import rcl_interfaces as _rcl
from . import std_srvs as _std_srvs
from ._base import dds_type_name, ros_type_name
from ._srv import ServiceType, srv_type
from .builtin_interfaces import Duration, Time
from .diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from .geometry_msgs import Accel, AccelStamped, Point, Quaternion, Transform, Twist, Vector3
from .rcl_interfaces import (
    FloatingPointRange,
    IntegerRange,
    ListParametersResult,
    Log,
    ParameterDescriptor,
    ParameterEvent,
    ParameterValue,
    SetParametersResult,
)
from .rmw_dds_common import Gid, NodeEntitiesInfo, ParticipantEntitiesInfo
from .rosgraph_msgs import Clock
from .sensor_msgs import JointState
from .std_msgs import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout, String
from .trajectory_msgs import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

__all__ = [
    "MESSAGE_TYPES",
    "SERVICE_TYPES",
    "ServiceType",
    "FloatingPointRange",
    "IntegerRange",
    "ListParametersResult",
    "ParameterDescriptor",
    "ParameterEvent",
    "ParameterValue",
    "SetParametersResult",
    "srv_type",
    "Accel",
    "AccelStamped",
    "Clock",
    "DiagnosticArray",
    "DiagnosticStatus",
    "Duration",
    "Float64MultiArray",
    "Gid",
    "Header",
    "JointState",
    "KeyValue",
    "Log",
    "MultiArrayDimension",
    "MultiArrayLayout",
    "MultiDOFJointTrajectory",
    "MultiDOFJointTrajectoryPoint",
    "NodeEntitiesInfo",
    "ParticipantEntitiesInfo",
    "Point",
    "Quaternion",
    "String",
    "Time",
    "Transform",
    "Twist",
    "Vector3",
    "dds_type_name",
    "ros_type_name",
    "ros_type_of",
]

_CLASSES = (
    Time, Duration,
    Header, String, MultiArrayDimension, MultiArrayLayout, Float64MultiArray,
    JointState,
    Vector3, Point, Quaternion, Transform, Twist, Accel, AccelStamped,
    MultiDOFJointTrajectoryPoint, MultiDOFJointTrajectory,
    Clock,
    KeyValue, DiagnosticStatus, DiagnosticArray,
    Gid, NodeEntitiesInfo, ParticipantEntitiesInfo,
    Log,
    _rcl.ParameterType, ParameterValue, _rcl.Parameter, FloatingPointRange, IntegerRange,
    ParameterDescriptor, SetParametersResult, ParameterEvent, ListParametersResult,
)  # fmt: skip


def ros_type_of(cls: type) -> str:
    """ROS name of a message class (``"sensor_msgs/msg/JointState"``), from its DDS type name."""
    name = ros_type_name(cls.__idl_typename__.replace(".", "::"))
    if name is None:
        raise ValueError(f"{cls.__name__} has no ROS 2 DDS type name: {cls.__idl_typename__!r}")
    return name


MESSAGE_TYPES: dict[str, type] = {ros_type_of(c): c for c in _CLASSES}


SERVICE_TYPES: dict[str, ServiceType] = {
    s.ros_type: s
    for s in (
        _rcl.ListParameters, _rcl.GetParameters, _rcl.SetParameters,
        _rcl.SetParametersAtomically, _rcl.DescribeParameters, _rcl.GetParameterTypes,
        _std_srvs.Empty, _std_srvs.Trigger, _std_srvs.SetBool,
    )
}  # fmt: skip
