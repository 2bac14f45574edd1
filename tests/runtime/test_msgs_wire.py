"""Byte-exact wire encoding: every message type serializes exactly as rosbags' CDR serializer
(an independent implementation of ROS 2's rules, Jazzy typestore) and each side decodes the
other's bytes. Cases: empty sequences, 1,000-element arrays, non-ASCII and empty strings,
extreme floats, integer limits."""

import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from ros2_runtime.msgs import MESSAGE_TYPES, ros_type_of

TS = get_typestore(Stores.ROS2_JAZZY)

INT_LIMITS = {
    "int8": (-(2**7), 2**7 - 1), "uint8": (0, 2**8 - 1), "byte": (0, 255), "char": (0, 255),
    "int16": (-(2**15), 2**15 - 1), "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1), "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1), "uint64": (0, 2**64 - 1),
}  # fmt: skip
NP_DTYPE = {
    "float64": np.float64, "float32": np.float32, "int8": np.int8, "uint8": np.uint8,
    "byte": np.uint8, "char": np.uint8, "int16": np.int16, "uint16": np.uint16,
    "int32": np.int32, "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64,
    "bool": np.bool_,
}  # fmt: skip
FLOAT_EXTREMES = [math.inf, -math.inf, math.nan, 5e-324, -2.2250738585072014e-308, -0.0,
                  1.7976931348623157e308, -1.7976931348623157e308]  # fmt: skip
STRINGS = {"empty": "", "non_ascii": "Gelenk_ä✓ 日本語 🤖", "big": "x" * 1000, "extreme": "\t'\"\\"}
CASES = ["default", "empty", "big", "non_ascii", "extreme"]


def _base_value(name: str, case: str, i: int):
    if name in ("string", "wstring"):
        return STRINGS.get(case, f"s{i}")
    if name in ("float64", "float32"):
        if case == "extreme":
            v = FLOAT_EXTREMES[i % len(FLOAT_EXTREMES)]
            if name == "float32" and math.isfinite(v) and abs(v) > 3e38:
                v = math.copysign(3.4028234663852886e38, v)
            return v
        return 0.5 * i - 3.25
    if name == "bool":
        return bool(i % 2)
    lo, hi = INT_LIMITS[name]
    if case == "extreme":
        return (lo, hi)[i % 2]
    return (i * 37) % (hi - lo + 1) + lo if lo < 0 else (i * 37) % (hi + 1)


def _seq_len(case: str) -> int:
    return {"empty": 0, "big": 1000, "extreme": 8}.get(case, 3)


def build(ros_type: str, case: str, depth: int = 0):
    """(our object, rosbags object) with the same field values."""
    ours_cls = MESSAGE_TYPES[ros_type]
    theirs_cls = TS.types[ros_type]
    _, fields = TS.fielddefs[ros_type]
    ours_kw, theirs_kw = {}, {}
    for k, (fname, desc) in enumerate(fields):
        o, t = _field(desc, case, k, depth)
        ours_kw[fname], theirs_kw[fname] = o, t
    return ours_cls(**ours_kw), theirs_cls(**theirs_kw)


def _field(desc, case: str, k: int, depth: int):
    kind, rest = desc
    kind = kind.name
    if kind == "BASE":
        v = _base_value(rest[0], case, k)
        if isinstance(v, str) and rest[1]:
            v = v[: rest[1] // 4]  # bounded string (bound in bytes; UTF-8 <= 4 bytes/char)
        return v, v
    if kind == "NAME":
        return build(rest, case, depth + 1)
    sub, size = rest
    n = size if kind == "ARRAY" else (_seq_len(case) if depth < 2 else min(_seq_len(case), 4))
    if kind == "SEQUENCE" and size:
        n = min(n, size)  # a bounded sequence (ParameterDescriptor's ranges: at most 1)
    if sub[0].name == "BASE" and sub[1][0] not in ("string", "wstring"):
        name = sub[1][0]
        vals = [_base_value(name, case, k + j) for j in range(n)]
        return vals, np.array(vals, dtype=NP_DTYPE[name])
    pairs = [_field(sub, case, k + j, depth + 1) for j in range(n)]
    return [p[0] for p in pairs], [p[1] for p in pairs]


WIRE_TYPES = sorted(MESSAGE_TYPES)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("ros_type", WIRE_TYPES)
def test_serialization_matches_rosbags(ros_type: str, case: str) -> None:
    ours, theirs = build(ros_type, case)
    ours_bytes = ours.serialize()
    theirs_bytes = bytes(TS.serialize_cdr(theirs, ros_type))
    assert ours_bytes[:4] == b"\x00\x01\x00\x00"  # CDR_LE, XCDR1: what rmw_cyclonedds accepts
    assert ours_bytes == theirs_bytes
    # each decodes the other's bytes to the same values (compared through re-encoding,
    # which is NaN-safe and bit-exact)
    assert type(ours).deserialize(theirs_bytes).serialize() == theirs_bytes
    decoded = TS.deserialize_cdr(ours_bytes, ros_type)
    assert bytes(TS.serialize_cdr(decoded, ros_type)) == ours_bytes


def test_every_issue_type_is_defined() -> None:
    required = {
        "builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration",
        "std_msgs/msg/Header", "std_msgs/msg/String", "std_msgs/msg/Float64MultiArray",
        "std_msgs/msg/MultiArrayLayout", "std_msgs/msg/MultiArrayDimension",
        "sensor_msgs/msg/JointState", "geometry_msgs/msg/Vector3", "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Transform", "geometry_msgs/msg/Twist",
        "geometry_msgs/msg/Accel", "geometry_msgs/msg/AccelStamped",
        "trajectory_msgs/msg/MultiDOFJointTrajectory",
        "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint", "rosgraph_msgs/msg/Clock",
        "diagnostic_msgs/msg/DiagnosticArray", "diagnostic_msgs/msg/DiagnosticStatus",
        "diagnostic_msgs/msg/KeyValue",
    }  # fmt: skip
    assert required <= set(MESSAGE_TYPES)


@pytest.mark.parametrize("ros_type", WIRE_TYPES)
def test_field_names_and_dds_type_names_match_jazzy(ros_type: str) -> None:
    cls = MESSAGE_TYPES[ros_type]
    _, fields = TS.fielddefs[ros_type]
    assert list(cls.__dataclass_fields__) == [f for f, _ in fields]
    pkg, kind, name = ros_type.split("/")
    assert cls.__idl_typename__ == f"{pkg}::{kind}::dds_::{name}_"
    assert ros_type_of(cls) == ros_type


def test_defaults_match_msg_files() -> None:
    # geometry_msgs/Quaternion: "float64 w 1"; rosbags decodes the default bytes the same way
    from ros2_runtime.msgs import DiagnosticStatus, Quaternion

    assert Quaternion().w == 1.0
    assert (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
            DiagnosticStatus.STALE) == (0, 1, 2, 3)  # fmt: skip


def test_joint_state_type_hash_matches_jazzy() -> None:
    from ros2_runtime.dds.typehash import type_hash

    # ros2-wire.md section 1, from rosbags' hash_rihs01 (the hash rmw puts in USER_DATA)
    assert type_hash("sensor_msgs/msg/JointState") == (
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    )


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_names = st.text(max_size=12)
_f64 = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=200, deadline=None)
@given(
    sec=st.integers(-(2**31), 2**31 - 1),
    nanosec=st.integers(0, 2**32 - 1),
    frame=_names,
    names=st.lists(_names, max_size=20),
    data=st.data(),
)
def test_joint_state_bytes_equal_rosbags_for_all_values(sec, nanosec, frame, names, data) -> None:
    from ros2_runtime.msgs import Header, JointState, Time

    n = len(names)
    arrays = [data.draw(st.lists(_f64, min_size=n, max_size=n)) for _ in range(3)]
    ours = JointState(Header(Time(sec, nanosec), frame), names, *arrays)
    R = TS.types
    theirs = R["sensor_msgs/msg/JointState"](
        header=R["std_msgs/msg/Header"](
            stamp=R["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame),
        name=names, position=np.array(arrays[0]), velocity=np.array(arrays[1]),
        effort=np.array(arrays[2]),
    )  # fmt: skip
    assert ours.serialize() == bytes(TS.serialize_cdr(theirs, "sensor_msgs/msg/JointState"))


@settings(max_examples=200, deadline=None)
@given(values=st.lists(_f64, max_size=300), label=_names, size=st.integers(0, 2**32 - 1))
def test_float64_multi_array_bytes_equal_rosbags(values, label, size) -> None:
    from ros2_runtime.msgs import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

    ours = Float64MultiArray(MultiArrayLayout([MultiArrayDimension(label, size, size)], 3), values)
    R = TS.types
    theirs = R["std_msgs/msg/Float64MultiArray"](
        layout=R["std_msgs/msg/MultiArrayLayout"](
            dim=[R["std_msgs/msg/MultiArrayDimension"](label=label, size=size, stride=size)],
            data_offset=3),
        data=np.array(values, dtype=np.float64),
    )  # fmt: skip
    assert ours.serialize() == bytes(TS.serialize_cdr(theirs, "std_msgs/msg/Float64MultiArray"))
