"""numpy <-> message conversion for the long arrays (JointState, Float64MultiArray).

No per-element Python loop: ``ndarray.tolist()`` and ``np.asarray(seq)`` run in C. Works on
both backends' classes: the DDS classes hold ``list``; rclpy's hold ``array.array('d')``.
"""

from array import array
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

__all__ = [
    "float64_multi_array_from_numpy",
    "float64_multi_array_to_numpy",
    "byte_value",
    "parameter_value",
    "joint_state_from_numpy",
    "joint_state_to_numpy",
    "stamp_from_ns",
    "stamp_to_ns",
]

FloatArray = npt.NDArray[np.float64]


def _is_dds_class(obj: Any) -> bool:
    return hasattr(type(obj), "__idl_typename__")


def _seq(msg: Any, values: npt.ArrayLike) -> Any:
    """A float64 sequence in the representation ``msg``'s class expects."""
    arr = np.ascontiguousarray(values, dtype=np.float64).ravel()
    if _is_dds_class(msg):
        return arr.tolist()
    out = array("d")
    out.frombytes(arr.tobytes())
    return out


def byte_value(msg: Any, value: int) -> Any:
    """A ROS ``byte`` field's value (e.g. DiagnosticStatus.level) as ``msg``'s class takes it:
    an int on the dds backend's types, one-byte ``bytes`` on rclpy's."""
    return int(value) if _is_dds_class(msg) else bytes([int(value)])


def parameter_value(msg: Any, value: Any, text: str | None = None) -> Any:
    """Fill an rcl_interfaces/ParameterValue ``msg`` from a Python value with the type rclpy's
    ``get_parameter_value`` gives it (bool, integer, double, the homogeneous arrays; anything
    else a string: ``text`` if given, as ``ros2 param set`` sends what it could not type)."""
    if isinstance(value, bool):
        msg.type, msg.bool_value = 1, value
    elif isinstance(value, int):
        msg.type, msg.integer_value = 2, value
    elif isinstance(value, float):
        msg.type, msg.double_value = 3, value
    elif isinstance(value, list) and all(isinstance(v, bool) for v in value):
        msg.type, msg.bool_array_value = 6, value
    elif isinstance(value, list) and all(isinstance(v, int) for v in value):
        msg.type, msg.integer_array_value = 7, value
    elif isinstance(value, list) and all(isinstance(v, float) for v in value):
        msg.type, msg.double_array_value = 8, value
    elif isinstance(value, list) and all(isinstance(v, str) for v in value):
        msg.type, msg.string_array_value = 9, value
    else:
        msg.type = 4
        msg.string_value = value if isinstance(value, str) else (text or str(value))
    return msg


def stamp_to_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_from_ns(stamp: Any, ns: int) -> Any:
    """Fill ``stamp`` (a builtin_interfaces/Time of either backend) from nanoseconds; returns it.

    Negative times floor towards -inf, so nanosec stays in [0, 1e9) as ROS requires.
    """
    sec, nsec = divmod(int(ns), 1_000_000_000)
    stamp.sec = sec
    stamp.nanosec = nsec
    return stamp


def joint_state_to_numpy(msg: Any) -> tuple[list[str], FloatArray, FloatArray, FloatArray]:
    """(names, position, velocity, effort) of a JointState; missing arrays come back empty."""
    return (
        list(msg.name),
        np.asarray(msg.position, dtype=np.float64),
        np.asarray(msg.velocity, dtype=np.float64),
        np.asarray(msg.effort, dtype=np.float64),
    )


def joint_state_from_numpy(
    cls: type,
    names: Sequence[str],
    position: npt.ArrayLike | None = None,
    velocity: npt.ArrayLike | None = None,
    effort: npt.ArrayLike | None = None,
    stamp_ns: int | None = None,
    frame_id: str = "",
) -> Any:
    """A ``cls`` (JointState of either backend) from arrays; position [rad or m], velocity
    [rad/s or m/s], effort [N m or N]. ``stamp_ns``: header stamp in [ns] of the node's clock.

    Raises:
        ValueError: an array given is not as long as ``names``.
    """
    msg = cls()
    msg.name = list(names)
    for field_name, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        if values is None:
            continue
        seq = _seq(msg, values)
        if len(seq) != len(msg.name):
            message = (
                f"JointState.{field_name} has {len(seq)} values for {len(msg.name)} joint names"
            )
            raise ValueError(message)
        setattr(msg, field_name, seq)
    if stamp_ns is not None:
        stamp_from_ns(msg.header.stamp, stamp_ns)
    msg.header.frame_id = frame_id
    return msg


def float64_multi_array_from_numpy(cls: type, data: npt.ArrayLike) -> Any:
    """A ``cls`` (Float64MultiArray of either backend) holding ``data`` flattened, empty layout
    (what ros2_control's forward command controllers expect: they ignore the layout)."""
    msg = cls()
    msg.data = _seq(msg, data)
    return msg


def float64_multi_array_to_numpy(msg: Any) -> FloatArray:
    """``msg.data`` as a float64 array; reshaped to ``layout.dim`` sizes when the layout is a
    dense row-major one starting at ``data_offset``, flat otherwise."""
    flat = np.asarray(msg.data, dtype=np.float64)
    dims = list(msg.layout.dim)
    if not dims:
        return flat
    shape = tuple(int(d.size) for d in dims)
    offset = int(msg.layout.data_offset)
    count = int(np.prod(shape))
    if offset + count <= flat.size:
        return flat[offset : offset + count].reshape(shape)
    return flat
