"""robot_model: URDF robots (PUMA 560, 4-DOF planar arm, Franka Panda): kinematics, dynamics.

Plain numpy + Pinocchio; no ROS. The main entry point is :class:`RobotModel`::

    from robot_model import RobotModel
    puma = RobotModel.from_name("puma560")
    terms = puma.terms(q, v)   # r, J, Jdot_v, M, h of one control instant
"""

from robot_model.errors import (
    ModelInputError,
    RobotFileError,
    RobotModelError,
    UnknownFrameError,
    UnknownJointError,
    UnknownRobotError,
)
from robot_model.model import (
    EXTERNAL_ROBOTS,
    PACKAGED_ROBOTS,
    ROBOT_NAMES,
    TASKS,
    ExternalRobot,
    JointLimits,
    ModelTerms,
    RobotModel,
)
from robot_model.params import ROBOT_PARAMETERS, model_from_params, model_from_xml, robot_given
from robot_model.sidecar import Sidecar, load_sidecar, sidecar_path

__all__ = [
    "EXTERNAL_ROBOTS",
    "ExternalRobot",
    "PACKAGED_ROBOTS",
    "ROBOT_NAMES",
    "ROBOT_PARAMETERS",
    "model_from_params",
    "model_from_xml",
    "robot_given",
    "TASKS",
    "JointLimits",
    "ModelInputError",
    "ModelTerms",
    "RobotFileError",
    "RobotModel",
    "RobotModelError",
    "Sidecar",
    "UnknownFrameError",
    "UnknownJointError",
    "UnknownRobotError",
    "load_sidecar",
    "sidecar_path",
]
