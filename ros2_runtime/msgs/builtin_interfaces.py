"""builtin_interfaces/msg (ROS 2 Jazzy)."""

from dataclasses import dataclass

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import int32, uint32

from ._base import IdlStruct

__all__ = ["Time", "Duration"]


@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """Time since the epoch of its clock: ``sec`` [s] + ``nanosec`` [ns], 0 <= nanosec < 1e9."""

    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    """Signed duration: ``sec`` [s] + ``nanosec`` [ns], 0 <= nanosec < 1e9."""

    sec: int32 = 0
    nanosec: uint32 = 0
