"""std_srvs/srv (ROS 2 Jazzy): Empty, Trigger, SetBool."""

from ._srv import srv_type

__all__ = ["Empty", "SetBool", "Trigger"]

Empty = srv_type("std_srvs", "Empty", [], [])
Trigger = srv_type("std_srvs", "Trigger", [], [("success", bool, bool), ("message", str, str)])
SetBool = srv_type(
    "std_srvs", "SetBool",
    [("data", bool, bool)],
    [("success", bool, bool), ("message", str, str)],
)  # fmt: skip
