"""Backend selection: ``rclpy`` when it is importable, else Cyclone DDS (``dds``);
``RNN_ROS_BACKEND=rclpy|dds|auto`` or ``init(backend=...)`` forces one."""

import importlib
import os
from collections.abc import Callable, Mapping

from .errors import BackendError

__all__ = ["BACKENDS", "ENV_VAR", "rclpy_importable", "select_backend"]

ENV_VAR = "RNN_ROS_BACKEND"
BACKENDS = ("auto", "dds", "rclpy")


def rclpy_importable() -> bool:
    try:
        importlib.import_module("rclpy")
    except Exception:  # noqa: BLE001 - ImportError, or a broken ROS install (missing .so)
        return False
    return True


def select_backend(
    requested: str | None = None,
    env: Mapping[str, str] | None = None,
    probe: Callable[[], bool] = rclpy_importable,
) -> str:
    """``"dds"`` or ``"rclpy"``: ``requested`` first, then ``$RNN_ROS_BACKEND``, then auto.

    Raises:
        BackendError: an unknown name, or rclpy requested but not importable.
    """
    env = os.environ if env is None else env
    choice = (requested or env.get(ENV_VAR, "") or "auto").strip().lower()
    if choice not in BACKENDS:
        message = f"unknown ROS backend {choice!r} (from {ENV_VAR} or init()); one of {BACKENDS}"
        raise BackendError(message)
    if choice == "auto":
        return "rclpy" if probe() else "dds"
    if choice == "rclpy" and not probe():
        raise BackendError(f"{ENV_VAR}=rclpy but rclpy cannot be imported (source a ROS 2 setup)")
    return choice
