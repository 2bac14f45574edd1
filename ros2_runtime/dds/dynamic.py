"""IdlStruct classes generated from rosbags' ROS 2 Jazzy typestore, for types outside
ros2_runtime.msgs (so ``ros2-dds topic echo/pub`` work with any standard type)."""

import functools
import types
from dataclasses import dataclass, field
from typing import Any

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import annotations as annotate
from cyclonedds.idl import types as t

from ..msgs import MESSAGE_TYPES
from ..msgs._base import dds_type_name

__all__ = ["message_class"]

_BASE = {
    "bool": bool, "byte": t.uint8, "char": t.uint8, "int8": t.int8, "uint8": t.uint8,
    "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
    "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64,
    "string": str, "wstring": str,
}  # fmt: skip


def _store() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _resolve(desc: Any) -> tuple[Any, Any]:
    """(annotation, default factory) of a rosbags field description."""
    kind, rest = desc
    kind = getattr(kind, "name", kind)
    if kind == "BASE":
        name, bound = rest
        ann = _BASE[name]
        if name in ("string", "wstring") and bound:
            ann = t.bounded_str[bound]
        default = {str: "", bool: False}.get(ann if ann in (str, bool) else None, 0)
        if ann in (t.float32, t.float64):
            default = 0.0
        if name in ("string", "wstring"):
            default = ""
        return ann, (lambda d=default: d)
    if kind == "NAME":
        cls = message_class(rest)
        return cls, cls
    if kind in ("ARRAY", "SEQUENCE"):
        sub, size = rest
        ann, factory = _resolve(sub)
        if kind == "ARRAY":
            return t.array[ann, size], (lambda f=factory, n=size: [f() for _ in range(n)])
        seq = t.sequence[ann, size] if size else t.sequence[ann]
        return seq, list
    raise ValueError(f"unsupported field kind {kind}")


@functools.lru_cache(maxsize=None)
def message_class(ros_type: str) -> type:
    """The IdlStruct class of ``pkg/msg/Name``: ours if defined, else generated."""
    if ros_type in MESSAGE_TYPES:
        return MESSAGE_TYPES[ros_type]
    store = _store()
    try:
        _consts, fields = store.fielddefs[ros_type]
    except KeyError:
        raise KeyError(f"unknown message type {ros_type!r} (not in the Jazzy typestore)") from None
    spec = []
    for name, desc in fields:
        ann, factory = _resolve(desc)
        spec.append((name, ann, field(default_factory=factory)))
    if not spec:
        spec.append(("structure_needs_at_least_one_member", t.uint8, field(default=0)))

    def body(ns: dict[str, Any]) -> None:
        ns["__annotations__"] = {n: a for n, a, _ in spec}
        ns.update({n: f for n, _, f in spec})

    cls = types.new_class(
        ros_type.split("/")[-1], (IdlStruct,), {"typename": dds_type_name(ros_type)}, body
    )
    return annotate.final(dataclass(cls))
