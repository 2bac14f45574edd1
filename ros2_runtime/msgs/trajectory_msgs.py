"""trajectory_msgs/msg (ROS 2 Jazzy): MultiDOFJointTrajectoryPoint, MultiDOFJointTrajectory."""

from dataclasses import dataclass, field

from cyclonedds.idl import annotations as annotate
from cyclonedds.idl.types import sequence

from ._base import IdlStruct
from .builtin_interfaces import Duration
from .geometry_msgs import Transform, Twist
from .std_msgs import Header

__all__ = ["MultiDOFJointTrajectoryPoint", "MultiDOFJointTrajectory"]


@dataclass
@annotate.final
class MultiDOFJointTrajectoryPoint(
    IdlStruct, typename="trajectory_msgs::msg::dds_::MultiDOFJointTrajectoryPoint_"
):
    transforms: sequence[Transform] = field(default_factory=list)
    velocities: sequence[Twist] = field(default_factory=list)
    accelerations: sequence[Twist] = field(default_factory=list)
    time_from_start: Duration = field(default_factory=Duration)


@dataclass
@annotate.final
class MultiDOFJointTrajectory(
    IdlStruct, typename="trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_"
):
    header: Header = field(default_factory=Header)
    joint_names: sequence[str] = field(default_factory=list)
    points: sequence[MultiDOFJointTrajectoryPoint] = field(default_factory=list)
