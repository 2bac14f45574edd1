"""The YAML sidecar of a URDF: what URDF cannot carry (rotor inertia, tip frame, task, gravity).

The sidecar of ``robots/arm.urdf`` is ``robots/arm.yaml``. Every key is optional::

    description: free text
    tip_frame: tool            # default tip frame of the loader
    task: position             # "position" (x, y, z) or "xy"
    gravity: [0, 0, -9.81]     # world frame [m/s^2]
    armature:                  # rotor inertia reflected to the joint, G^2 Jm [kg m^2]
      joint1: 0.784
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from robot_model.errors import RobotFileError

SIDECAR_KEYS = ("description", "tip_frame", "task", "gravity", "armature")


@dataclass(frozen=True)
class Sidecar:
    """Parsed sidecar of one URDF.

    Attributes:
        path: The YAML file it was read from.
        description: Free-text description ("" if absent).
        tip_frame: Default tip frame name, or None.
        task: Default task type, or None.
        gravity: Gravity acceleration in the world frame [m/s^2], or None.
        armature: Joint-side rotor inertia per joint name [kg m^2]; joints not listed have 0.
    """

    path: Path
    description: str = ""
    tip_frame: str | None = None
    task: str | None = None
    gravity: tuple[float, float, float] | None = None
    armature: Mapping[str, float] = field(default_factory=dict)


def sidecar_path(urdf_path: Path) -> Path:
    """Return where the sidecar of ``urdf_path`` lives (same stem, ``.yaml``)."""
    return urdf_path.with_suffix(".yaml")


def _finite(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        msg = f"{path}: {key} must be a finite number, got {value!r}"
        raise RobotFileError(msg)
    return float(value)


def _optional_str(path: Path, data: Mapping[str, Any], key: str) -> str | None:
    value = data.get(key)
    if value is not None and not isinstance(value, str):
        msg = f"{path}: {key} must be a string, got {value!r}"
        raise RobotFileError(msg)
    return value


def load_sidecar(urdf_path: Path) -> Sidecar | None:
    """Read the sidecar of ``urdf_path``.

    Args:
        urdf_path: Path of the URDF whose sidecar to read.

    Returns:
        The parsed sidecar, or None when there is no sidecar file.

    Raises:
        RobotFileError: The file is not valid YAML, not a mapping, has unknown keys or values
            of the wrong type.
    """
    path = sidecar_path(urdf_path)
    if not path.is_file():
        return None
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        msg = f"{path}: cannot read the URDF sidecar: {exc}"
        raise RobotFileError(msg) from exc
    if data is None:
        return Sidecar(path=path)
    if not isinstance(data, dict):
        msg = f"{path}: the URDF sidecar must be a YAML mapping, got {type(data).__name__}"
        raise RobotFileError(msg)
    unknown = sorted(set(data) - set(SIDECAR_KEYS))
    if unknown:
        msg = f"{path}: unknown keys {unknown}; valid keys are {list(SIDECAR_KEYS)}"
        raise RobotFileError(msg)

    gravity = data.get("gravity")
    if gravity is not None:
        if not isinstance(gravity, list) or len(gravity) != 3:
            msg = f"{path}: gravity must be a list of 3 numbers [m/s^2], got {gravity!r}"
            raise RobotFileError(msg)
        gx, gy, gz = (_finite(path, "gravity", g) for g in gravity)
        gravity = (gx, gy, gz)

    armature_raw = data.get("armature") or {}
    if not isinstance(armature_raw, dict):
        msg = f"{path}: armature must map joint names to numbers [kg m^2], got {armature_raw!r}"
        raise RobotFileError(msg)
    armature = {}
    for joint, value in armature_raw.items():
        a = _finite(path, f"armature[{joint}]", value)
        if a < 0.0:
            msg = f"{path}: armature[{joint}] must be >= 0 [kg m^2], got {a}"
            raise RobotFileError(msg)
        armature[str(joint)] = a

    return Sidecar(
        path=path,
        description=_optional_str(path, data, "description") or "",
        tip_frame=_optional_str(path, data, "tip_frame"),
        task=_optional_str(path, data, "task"),
        gravity=gravity,
        armature=armature,
    )
