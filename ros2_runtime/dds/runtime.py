"""The Cyclone DDS backend behind the module-level API of :mod:`ros2_runtime`."""

import importlib.metadata
from collections.abc import Callable, Sequence
from typing import Any

from ..arguments import parse_ros_args
from ..msgs import MESSAGE_TYPES
from .context import Context
from .executor import Executor
from .node import DdsNode

__all__ = ["DdsRuntime"]


class DdsRuntime:
    name = "dds"

    def __init__(
        self,
        args: Sequence[str] | None = None,
        domain_id: int | None = None,
        intra_process: bool = False,
    ) -> None:
        ros_args = parse_ros_args(args)
        self.context = Context(
            domain_id=domain_id,
            enclave=ros_args.enclave or "/",
            global_args=[a for a in (args or [])[1:]] if args else [],
            intra_process=intra_process,
        )

    def describe(self) -> str:
        try:
            version = importlib.metadata.version("cyclonedds")
        except importlib.metadata.PackageNotFoundError:
            version = "?"
        ctx = self.context
        intra = ", intra-process delivery" if ctx.intra_process else ""
        return (
            f"backend dds (cyclonedds {version}, ROS_DOMAIN_ID {ctx.domain_id}, "
            f"discovery range {ctx.discovery.range.value}{intra})"
        )

    def create_node(
        self,
        name: str,
        namespace: str = "",
        args: Sequence[str] | None = None,
        parameter_overrides: dict[str, Any] | None = None,
        enable_rosout: bool = True,
        start_parameter_services: bool = True,
    ) -> DdsNode:
        # Global args (from init) come first; per-node args (argv[0] dropped) after them.
        local = list(args[1:]) if args else []
        if args and list(args[1:]) == self.context.global_args:
            local = []
        return DdsNode(
            self.context, name, namespace, local, parameter_overrides, enable_rosout,
            start_parameter_services,
        )  # fmt: skip

    def executor(self, nodes: Sequence[DdsNode]) -> Executor:
        return Executor(self.context, nodes)

    def spin(self, nodes: Sequence[DdsNode]) -> None:
        Executor(self.context, nodes).spin()

    def spin_once(self, nodes: Sequence[DdsNode], timeout_sec: float | None) -> None:
        Executor(self.context, nodes).spin_once(timeout_sec)

    def spin_until(
        self, nodes: Sequence[DdsNode], condition: Callable[[], bool], timeout_sec: float | None
    ) -> bool:
        return Executor(self.context, nodes).spin_until(condition, timeout_sec)

    def message_type(self, ros_type: str) -> type:
        try:
            return MESSAGE_TYPES[ros_type]
        except KeyError:
            from .dynamic import message_class

            return message_class(ros_type)

    def serialized(self, msg: Any) -> bytes:
        """A raw sample's bytes off the wire, or a cyclonedds IdlStruct as XCDR1 (rosbags' CDR)."""
        from .node import RawSample

        if isinstance(msg, RawSample):
            return bytes(msg.data)
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return bytes(msg)
        return bytes(msg.serialize())

    def service_type(self, ros_type: str) -> Any:
        from ..msgs import SERVICE_TYPES

        try:
            return SERVICE_TYPES[ros_type]
        except KeyError:
            known = ", ".join(sorted(SERVICE_TYPES))
            raise KeyError(f"unknown service type {ros_type!r} (known: {known})") from None

    def ok(self) -> bool:
        return self.context.ok()

    def request_shutdown(self) -> None:
        self.context.request_shutdown()

    def close(self) -> None:
        self.context.close()
