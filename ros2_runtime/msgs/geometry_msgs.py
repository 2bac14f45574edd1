"""geometry_msgs/msg (ROS 2 Jazzy): Vector3, Point, Quaternion, Transform, Twist, Accel,
AccelStamped."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import float64

from ._base import IdlStruct
from .std_msgs import Header

__all__ = ["Vector3", "Point", "Quaternion", "Transform", "Twist", "Accel", "AccelStamped"]


@dataclass
@annotate.final
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    """Unit quaternion (x, y, z, w); the .msg default is the identity (w = 1)."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@annotate.final
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    """Translation [m] and rotation of a child frame in its parent frame."""

    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    """Linear [m/s] and angular [rad/s] velocity."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class Accel(IdlStruct, typename="geometry_msgs::msg::dds_::Accel_"):
    """Linear [m/s^2] and angular [rad/s^2] acceleration."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class AccelStamped(IdlStruct, typename="geometry_msgs::msg::dds_::AccelStamped_"):
    header: Header = field(default_factory=Header)
    accel: Accel = field(default_factory=Accel)
