"""Exceptions of ``robot_model``: one hierarchy, rooted at :class:`RobotModelError`.

Each message names the offending file, frame, joint or argument and, where there is a closed
set of valid choices, lists them.
"""

from __future__ import annotations


class RobotModelError(Exception):
    """Base class of every error raised by ``robot_model``."""


class RobotFileError(RobotModelError):
    """A robot description (URDF) or its YAML sidecar is missing, unreadable or invalid."""


class UnknownRobotError(RobotModelError):
    """A packaged robot name that does not exist (see ``RobotModel.from_name``)."""


class UnknownFrameError(RobotModelError):
    """A frame name that the model does not contain."""


class UnknownJointError(RobotModelError):
    """A joint name that the model does not contain, or one that cannot be actuated."""


class ModelInputError(RobotModelError):
    """A numeric argument of the wrong shape, non-finite, or otherwise out of its domain."""
