"""A robot model from node/scenario parameters (shared by the controller and the plant)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from .errors import RobotFileError
from .model import RobotModel

__all__ = ["ROBOT_PARAMETERS", "model_from_params", "model_from_xml", "robot_given"]


def robot_given(params: Mapping[str, Any]) -> bool:
    """Whether the parameters name a robot at all (else a node takes it from the graph)."""
    return any(params.get(k) for k in ("robot", "robot_description", "robot_description_file"))


def model_from_xml(xml: str, **kw: Any) -> RobotModel:
    """A :class:`RobotModel` from URDF text (robot_state_publisher's ``robot_description``):
    written to a private temporary file for the loader, removed again once loaded. No sidecar
    travels with it (rotor inertia, default tip frame: give them as parameters)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="rnn-robot-") as tmp:
        path = Path(tmp) / "robot_description.urdf"
        path.write_text(xml, encoding="utf-8")
        return RobotModel(path, **kw)


#: name → (default, description) of the parameters that choose the robot.
ROBOT_PARAMETERS: dict[str, tuple[Any, str]] = {
    "robot": (
        "",
        "packaged robot: puma560 | planar4 | panda (nodes: empty and no robot_description"
        "[_file] = the URDF from the robot_description topic; in-process: puma560)",
    ),
    "robot_description": (
        "",
        "the robot as URDF XML, as robot_state_publisher takes it (wins over "
        "robot_description_file and robot; needs tip_frame)",
    ),
    "robot_description_file": ("", "path of a URDF file (relative to base_dir)"),
    "tip_frame": ("", "frame whose origin tracks the path (default: the robot's)"),
    "task": ("", "position (x, y, z) | xy (planar); default: the robot's"),
    "joints": ([], "actuated joints in command order (default: every joint of the URDF)"),
}


def model_from_params(params: Mapping[str, Any], base_dir: str | Path | None = None) -> RobotModel:
    """``RobotModel`` from ``robot`` or ``robot_description_file`` (+ ``tip_frame``, ``task``,
    ``joints``)."""
    kw: dict[str, Any] = {}
    if params.get("tip_frame"):
        kw["tip_frame"] = str(params["tip_frame"])
    if params.get("task"):
        kw["task"] = str(params["task"])
    if params.get("joints"):
        kw["joint_names"] = [str(j) for j in params["joints"]]
    xml = params.get("robot_description")
    if xml:
        if "tip_frame" not in kw:
            raise RobotFileError("robot_description (URDF XML) needs the tip_frame parameter")
        return model_from_xml(str(xml), **kw)
    urdf = params.get("robot_description_file")
    if urdf:
        path = Path(urdf)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        if not path.is_file():
            raise RobotFileError(
                f"robot_description_file {str(path)!r}: no such file"
                + (
                    f" (relative paths are resolved against base_dir = {str(base_dir)!r})"
                    if not Path(urdf).is_absolute() and base_dir is not None
                    else ""
                )
            )
        if "tip_frame" not in kw:
            raise RobotFileError(
                f"robot_description_file {str(path)!r} needs the tip_frame parameter"
            )
        return RobotModel(path, **kw)
    return RobotModel.from_name(str(params.get("robot") or "puma560"), **kw)
