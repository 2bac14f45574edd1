"""rcl_interfaces/msg (ROS 2 Jazzy): Log, what nodes publish on /rosout, and the parameter
messages of the parameter services and /parameter_events."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import float64, int64, sequence, uint8, uint32, uint64

from ._base import IdlStruct
from ._srv import srv_type
from .builtin_interfaces import Time

__all__ = [
    "DescribeParameters",
    "FloatingPointRange",
    "GetParameterTypes",
    "GetParameters",
    "IntegerRange",
    "ListParameters",
    "ListParametersResult",
    "Log",
    "Parameter",
    "ParameterDescriptor",
    "ParameterEvent",
    "ParameterType",
    "ParameterValue",
    "SetParameters",
    "SetParametersAtomically",
    "SetParametersResult",
]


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


# -- parameters (rcl_interfaces/msg, Jazzy) ------------------------------------------------


@dataclass
@annotate.final
class ParameterType(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterType_"):
    """The constants of ``ParameterValue.type``; the message itself is empty on the wire."""

    PARAMETER_NOT_SET = 0
    PARAMETER_BOOL = 1
    PARAMETER_INTEGER = 2
    PARAMETER_DOUBLE = 3
    PARAMETER_STRING = 4
    PARAMETER_BYTE_ARRAY = 5
    PARAMETER_BOOL_ARRAY = 6
    PARAMETER_INTEGER_ARRAY = 7
    PARAMETER_DOUBLE_ARRAY = 8
    PARAMETER_STRING_ARRAY = 9

    structure_needs_at_least_one_member: uint8 = 0


@dataclass
@annotate.final
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    """A value of one of the ParameterType kinds; only the field of ``type`` is meaningful."""

    type: uint8 = 0
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ""
    byte_array_value: sequence[uint8] = field(default_factory=list)
    bool_array_value: sequence[bool] = field(default_factory=list)
    integer_array_value: sequence[int64] = field(default_factory=list)
    double_array_value: sequence[float64] = field(default_factory=list)
    string_array_value: sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
@annotate.final
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    """Inclusive range [from_value, to_value]; ``step`` 0 means continuous."""

    from_value: float64 = 0.0
    to_value: float64 = 0.0
    step: float64 = 0.0


@dataclass
@annotate.final
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    """Inclusive range [from_value, to_value]; ``step`` 0 means any integer."""

    from_value: int64 = 0
    to_value: int64 = 0
    step: uint64 = 0


@dataclass
@annotate.final
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str = ""
    type: uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: sequence[FloatingPointRange, 1] = field(default_factory=list)
    integer_range: sequence[IntegerRange, 1] = field(default_factory=list)


@dataclass
@annotate.final
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
@annotate.final
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    """What a node publishes on /parameter_events when parameters appear, change or go."""

    stamp: Time = field(default_factory=Time)
    node: str = ""
    new_parameters: sequence[Parameter] = field(default_factory=list)
    changed_parameters: sequence[Parameter] = field(default_factory=list)
    deleted_parameters: sequence[Parameter] = field(default_factory=list)


@dataclass
@annotate.final
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str] = field(default_factory=list)
    prefixes: sequence[str] = field(default_factory=list)


# -- parameter services (rcl_interfaces/srv, Jazzy) -----------------------------------------

_strings = sequence[str]

ListParameters = srv_type(
    "rcl_interfaces", "ListParameters",
    [("prefixes", _strings, list), ("depth", uint64, int)],
    [("result", ListParametersResult, ListParametersResult)],
    request_constants={"DEPTH_RECURSIVE": 0},
)  # fmt: skip
GetParameters = srv_type(
    "rcl_interfaces", "GetParameters",
    [("names", _strings, list)],
    [("values", sequence[ParameterValue], list)],
)  # fmt: skip
SetParameters = srv_type(
    "rcl_interfaces", "SetParameters",
    [("parameters", sequence[Parameter], list)],
    [("results", sequence[SetParametersResult], list)],
)  # fmt: skip
SetParametersAtomically = srv_type(
    "rcl_interfaces", "SetParametersAtomically",
    [("parameters", sequence[Parameter], list)],
    [("result", SetParametersResult, SetParametersResult)],
)  # fmt: skip
DescribeParameters = srv_type(
    "rcl_interfaces", "DescribeParameters",
    [("names", _strings, list)],
    [("descriptors", sequence[ParameterDescriptor], list)],
)  # fmt: skip
GetParameterTypes = srv_type(
    "rcl_interfaces", "GetParameterTypes",
    [("names", _strings, list)],
    [("types", sequence[uint8], list)],
)  # fmt: skip
