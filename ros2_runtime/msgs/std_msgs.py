"""std_msgs/msg (ROS 2 Jazzy): Header, String, Float64MultiArray and its layout types."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import float64, sequence, uint32

from ._base import IdlStruct
from .builtin_interfaces import Time

__all__ = ["Header", "String", "MultiArrayDimension", "MultiArrayLayout", "Float64MultiArray"]


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """Stamp of the data (the clock that produced it) and the frame it is expressed in."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@annotate.final
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
@annotate.final
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@dataclass
@annotate.final
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@dataclass
@annotate.final
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    """What a ros2_control forward command controller takes: ``data[i]`` for ``joints[i]``."""

    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)
