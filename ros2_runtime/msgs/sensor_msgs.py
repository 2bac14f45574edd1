"""sensor_msgs/msg (ROS 2 Jazzy): JointState."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import float64, sequence

from ._base import IdlStruct
from .std_msgs import Header

__all__ = ["JointState"]


@dataclass
@annotate.final
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """Per joint: position [rad or m], velocity [rad/s or m/s], effort [N m or N].

    Any of the three arrays may be empty; the others are as long as ``name``.
    """

    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)
