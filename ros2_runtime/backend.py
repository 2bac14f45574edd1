"""Backend selection: ``init(backend=...)``, else ``$RNN_ROS_BACKEND=rclpy|dds|auto``, else
``auto``, which is Cyclone DDS (``dds``) even where rclpy imports: the dds backend is the one
this suite's tests run end to end; the rclpy backend is chosen on request only
(``RNN_ROS_BACKEND=rclpy``). The start-up log line names the choice and why."""

import importlib
import os
from collections.abc import Callable, Mapping

from .errors import BackendError

__all__ = [
    "BACKENDS",
    "ENV_VAR",
    "rclpy_importable",
    "select_backend",
    "select_backend_with_reason",
]

ENV_VAR = "RNN_ROS_BACKEND"
BACKENDS = ("auto", "dds", "rclpy")


def rclpy_importable() -> bool:
    try:
        importlib.import_module("rclpy")
    except Exception:  # ImportError, or a broken ROS install (missing .so)
        return False
    return True


def select_backend_with_reason(
    requested: str | None = None,
    env: Mapping[str, str] | None = None,
    probe: Callable[[], bool] = rclpy_importable,
) -> tuple[str, str]:
    """(``"dds"`` or ``"rclpy"``, why): ``requested`` first, then ``$RNN_ROS_BACKEND``, then
    auto (dds; rclpy is probed only to say that it could be asked for).

    Raises:
        BackendError: an unknown name, or rclpy requested but not importable.
    """
    env = os.environ if env is None else env
    source = "init(backend=...)" if requested else ENV_VAR if env.get(ENV_VAR, "") else ""
    choice = (requested or env.get(ENV_VAR, "") or "auto").strip().lower()
    if choice not in BACKENDS:
        message = f"unknown ROS backend {choice!r} (from {ENV_VAR} or init()); one of {BACKENDS}"
        raise BackendError(message)
    if choice == "auto":
        where = f"{ENV_VAR}=auto" if source else f"{ENV_VAR} unset"
        if probe():
            return "dds", (f"{where}: auto is the tested dds path; rclpy imports here, "
                           f"{ENV_VAR}=rclpy selects it")  # fmt: skip
        return "dds", f"{where}: auto is dds (rclpy does not import here)"
    if choice == "rclpy" and not probe():
        raise BackendError(f"{ENV_VAR}=rclpy but rclpy cannot be imported (source a ROS 2 setup)")
    return choice, f"requested by {source}"


def select_backend(
    requested: str | None = None,
    env: Mapping[str, str] | None = None,
    probe: Callable[[], bool] = rclpy_importable,
) -> str:
    """``"dds"`` or ``"rclpy"`` (see :func:`select_backend_with_reason`)."""
    return select_backend_with_reason(requested, env, probe)[0]
