"""rosgraph_msgs/msg (ROS 2 Jazzy): Clock."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate

from ._base import IdlStruct
from .builtin_interfaces import Time

__all__ = ["Clock"]


@dataclass
@annotate.final
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    """Simulated time, published on /clock."""

    clock: Time = field(default_factory=Time)
