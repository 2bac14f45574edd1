"""robot_model: URDF robots (PUMA 560, 4-DOF planar arm) and their kinematics and dynamics.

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
from robot_model.model import PACKAGED_ROBOTS, TASKS, JointLimits, ModelTerms, RobotModel
from robot_model.params import ROBOT_PARAMETERS, model_from_params
from robot_model.sidecar import Sidecar, load_sidecar, sidecar_path

__all__ = [
    "PACKAGED_ROBOTS",
    "ROBOT_PARAMETERS",
    "model_from_params",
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
