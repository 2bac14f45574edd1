"""diagnostic_msgs/msg (ROS 2 Jazzy): KeyValue, DiagnosticStatus, DiagnosticArray."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import sequence, uint8

from ._base import IdlStruct
from .std_msgs import Header

__all__ = ["KeyValue", "DiagnosticStatus", "DiagnosticArray"]


@dataclass
@annotate.final
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
@annotate.final
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    """``level`` is a .msg ``byte`` (one octet on the wire): OK, WARN, ERROR or STALE."""

    # .msg constants; unannotated, so they are class attributes, not fields.
    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3

    level: uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
@annotate.final
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)
