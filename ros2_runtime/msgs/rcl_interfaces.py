"""rcl_interfaces/msg (ROS 2 Jazzy): Log, what nodes publish on /rosout."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import uint8, uint32

from ._base import IdlStruct
from .builtin_interfaces import Time

__all__ = ["Log"]


@dataclass
@annotate.final
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    """One log line; ``level`` is DEBUG 10, INFO 20, WARN 30, ERROR 40 or FATAL 50."""

    DEBUG = 10
    INFO = 20
    WARN = 30
    ERROR = 40
    FATAL = 50

    stamp: Time = field(default_factory=Time)
    level: uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: uint32 = 0
