"""Shared pieces of the message modules: the IdlStruct base and the naming rule.

Every type is a ``@dataclass`` + ``@annotate.final`` ``IdlStruct``: final extensibility makes
Cyclone DDS write plain XCDR1 (``00 01`` = CDR_LE), the only representation rmw_cyclonedds
accepts. The DDS type name is ``pkg::msg::dds_::Name_`` as rosidl's type support spells it.
"""

from cyclonedds.idl import IdlStruct

__all__ = ["IdlStruct", "dds_type_name", "ros_type_name"]


def dds_type_name(ros_type: str) -> str:
    """``"sensor_msgs/msg/JointState"`` -> ``"sensor_msgs::msg::dds_::JointState_"``."""
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def ros_type_name(dds_type: str) -> str | None:
    """Inverse of :func:`dds_type_name`; None when the name does not follow the ROS 2 rule."""
    parts = dds_type.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        return None
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
