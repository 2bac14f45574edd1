"""Hand-written XCDR1 (CDR_LE) encoders and decoders for the hot message types.

Cyclone DDS's generic Python (de)serializer walks the type tree per field and costs
~20-130 us per small message; these functions produce the same bytes with a handful of
``struct`` calls. Wire rules (ROS 2 / rmw_cyclonedds, XCDR1, little-endian):

- 4-byte encapsulation header ``00 01 00 00``; alignment is counted from the first byte
  after it; every primitive is aligned to its own size (float64 to 8 -- XCDR1, not XCDR2);
- string: uint32 length including the NUL, the UTF-8 bytes, the NUL;
- sequence: uint32 count, then the elements (no padding at all when the count is 0).

Encoders return exactly what ``IdlStruct.serialize()`` returns (no trailing padding; the
publisher pads to 4 as ``DataWriter.write`` does). Decoders accept only what they fully
understand (CDR_LE header, exact lengths, NUL-terminated strings, at most 3 trailing
padding bytes) and raise :class:`CdrError` on anything else, so the caller can fall back to
the generic deserializer. Float64 arrays are packed/unpacked in C (``struct`` for short
ones, numpy for long ones), never element by element in Python.

Hot types: sensor_msgs/JointState, std_msgs/Float64MultiArray, rosgraph_msgs/Clock,
geometry_msgs/AccelStamped, trajectory_msgs/MultiDOFJointTrajectory, std_msgs/String.
"""

import os
import struct
import sys
from array import array
from collections.abc import Callable
from typing import Any

import numpy as np

from ..msgs import (
    Accel,
    AccelStamped,
    Clock,
    Duration,
    Float64MultiArray,
    Header,
    JointState,
    MultiArrayDimension,
    MultiArrayLayout,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
    Quaternion,
    String,
    Time,
    Transform,
    Twist,
    Vector3,
)

__all__ = [
    "CdrError",
    "DECODERS",
    "ENABLED",
    "ENCODERS",
    "decode",
    "decoder_for",
    "encode",
    "encoder_for",
]

#: ``RNN_ROS_FASTCDR=0`` turns the fast path off for endpoints created afterwards.
ENABLED = os.environ.get("RNN_ROS_FASTCDR", "1").strip().lower() not in ("0", "false", "off", "no")


class CdrError(ValueError):
    """Bytes the fast decoder does not accept (truncated, garbage, other encoding)."""


HEADER = b"\x00\x01\x00\x00"  # CDR_LE, options 0
_PAD = tuple(b"\0" * k for k in range(8))
_LITTLE = sys.byteorder == "little"

_u32 = struct.Struct("<I")
_U32 = _u32.pack
_U32_FROM = _u32.unpack_from
_TIME = struct.Struct("<iI")
_TIME_LEN = struct.Struct("<iII")  # stamp + the length of the string that follows at offset 8
_TIME_FROM = _TIME.unpack_from
_TIME_LEN_FROM = _TIME_LEN.unpack_from
_UU = struct.Struct("<II")
_D6 = struct.Struct("<6d")

_NP_CUTOFF = 64  # above this many float64s numpy's frombuffer().tolist() beats struct


def _dstruct(n: int, _cache: dict[int, struct.Struct] = {}) -> struct.Struct:  # noqa: B006
    s = _cache.get(n)
    if s is None:
        s = struct.Struct(f"<{n}d")
        if n <= 4096:
            _cache[n] = s
    return s


# ---------------------------------------------------------------------------------------
# encoding: each writer appends to ``parts`` and returns the new payload offset ``o``
# (bytes after the 4-byte header)


def _f64_bytes(seq: Any, n: int) -> bytes:
    """``n`` float64s of ``seq`` as little-endian bytes (C loops only)."""
    t = type(seq)
    if t is list or t is tuple:
        return _dstruct(n).pack(*seq)
    if isinstance(seq, np.ndarray):
        if seq.ndim != 1 or seq.dtype.kind not in "fiub":
            raise TypeError(f"cannot encode a {seq.dtype} array of shape {seq.shape} as float64[]")
        return np.ascontiguousarray(seq, dtype="<f8").tobytes()
    if isinstance(seq, array) and seq.typecode == "d" and _LITTLE:
        return seq.tobytes()
    return _dstruct(n).pack(*seq)


def _w_f64seq(parts: list[bytes], o: int, seq: Any) -> int:
    n = len(seq)
    p = -o & 3
    o += p + 4
    if n == 0:
        parts.append(_PAD[p] + b"\0\0\0\0")
        return o
    q = -o & 7
    parts.append(_PAD[p] + _U32(n) + _PAD[q])
    parts.append(_f64_bytes(seq, n))
    return o + q + 8 * n


def _w_str(parts: list[bytes], o: int, s: str) -> int:
    b = s.encode()
    p = -o & 3
    parts.append(_PAD[p] + _U32(len(b) + 1))
    parts.append(b)
    parts.append(b"\0")
    return o + p + 5 + len(b)


_STRSEQ_CACHE_MAX = 64
_enc_strseq_cache: dict[tuple[str, ...], bytes] = {}


def _strseq_block(seq: Any) -> bytes:
    """count + strings of a string sequence that starts 4-aligned (no leading padding)."""
    out = [_U32(len(seq))]
    append = out.append
    o = 4
    for s in seq:
        b = s.encode()
        p = -o & 3
        append(_PAD[p] + _U32(len(b) + 1))
        append(b)
        append(b"\0")
        o += p + 5 + len(b)
    return b"".join(out)


def _w_strseq(parts: list[bytes], o: int, seq: Any) -> int:
    # Joint names repeat in every message of a topic: the encoded block is cached by value
    # (padding inside the block depends only on its own lengths once its start is 4-aligned).
    key = tuple(seq)
    block = _enc_strseq_cache.get(key)
    if block is None:
        block = _strseq_block(key)
        if len(_enc_strseq_cache) >= _STRSEQ_CACHE_MAX:
            _enc_strseq_cache.clear()
        _enc_strseq_cache[key] = block
    p = -o & 3
    parts.append(_PAD[p])
    parts.append(block)
    return o + p + len(block)


def _w_header(parts: list[bytes], h: Any) -> int:
    """Header at payload offset 0; returns the offset after frame_id."""
    st = h.stamp
    b = h.frame_id.encode()
    parts.append(_TIME_LEN.pack(st.sec, st.nanosec, len(b) + 1))
    parts.append(b)
    parts.append(b"\0")
    return 13 + len(b)


def encode_joint_state(m: Any) -> bytes:
    parts = [HEADER]
    o = _w_header(parts, m.header)
    o = _w_strseq(parts, o, m.name)
    o = _w_f64seq(parts, o, m.position)
    o = _w_f64seq(parts, o, m.velocity)
    _w_f64seq(parts, o, m.effort)
    return b"".join(parts)


_layout_cache: dict[tuple, bytes] = {}


def _layout_block(layout: Any) -> bytes:
    """The encoded MultiArrayLayout (it starts at payload offset 0, so its bytes do not depend
    on the data); cached by value: a node sends the same layout with every message."""
    dims = layout.dim
    key = (layout.data_offset, *((d.label, d.size, d.stride) for d in dims))
    block = _layout_cache.get(key)
    if block is not None:
        return block
    parts = [_U32(len(dims))]
    o = 4
    append = parts.append
    for d in dims:
        b = d.label.encode()
        p = -o & 3
        append(_PAD[p] + _U32(len(b) + 1))
        append(b)
        o += p + 5 + len(b)
        p = -o & 3
        append(b"\0" + _PAD[p] + _UU.pack(d.size, d.stride))
        o += p + 8
    p = -o & 3
    append(_PAD[p] + _U32(layout.data_offset))
    block = b"".join(parts)
    if len(_layout_cache) >= _STRSEQ_CACHE_MAX:
        _layout_cache.clear()
    _layout_cache[key] = block
    return block


def encode_float64_multi_array(m: Any) -> bytes:
    block = _layout_block(m.layout)
    parts = [HEADER, block]
    _w_f64seq(parts, len(block), m.data)
    return b"".join(parts)


def encode_clock(m: Any) -> bytes:
    c = m.clock
    return HEADER + _TIME.pack(c.sec, c.nanosec)


def encode_string(m: Any) -> bytes:
    b = m.data.encode()
    return HEADER + _U32(len(b) + 1) + b + b"\0"


def encode_accel_stamped(m: Any) -> bytes:
    parts = [HEADER]
    o = _w_header(parts, m.header)
    a = m.accel
    lin = a.linear
    ang = a.angular
    parts.append(_PAD[-o & 7] + _D6.pack(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
    return b"".join(parts)


def _w_structseq(parts: list[bytes], o: int, n: int, vals: list[float]) -> int:
    """A sequence of ``n`` all-float64 structs whose fields are ``vals`` (flat)."""
    p = -o & 3
    o += p + 4
    if n == 0:
        parts.append(_PAD[p] + b"\0\0\0\0")
        return o
    q = -o & 7
    parts.append(_PAD[p] + _U32(n) + _PAD[q])
    parts.append(_dstruct(len(vals)).pack(*vals))
    return o + q + 8 * len(vals)


def _twist_vals(twists: Any) -> list[float]:
    vals: list[float] = []
    extend = vals.extend
    for t in twists:
        lin = t.linear
        ang = t.angular
        extend((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
    return vals


def encode_multi_dof_joint_trajectory(m: Any) -> bytes:
    parts = [HEADER]
    o = _w_header(parts, m.header)
    o = _w_strseq(parts, o, m.joint_names)
    points = m.points
    p = -o & 3
    parts.append(_PAD[p] + _U32(len(points)))
    o += p + 4
    for pt in points:
        tfs = pt.transforms
        vals: list[float] = []
        extend = vals.extend
        for t in tfs:
            tr = t.translation
            r = t.rotation
            extend((tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w))
        o = _w_structseq(parts, o, len(tfs), vals)
        vel = pt.velocities
        o = _w_structseq(parts, o, len(vel), _twist_vals(vel))
        acc = pt.accelerations
        o = _w_structseq(parts, o, len(acc), _twist_vals(acc))
        d = pt.time_from_start
        p = -o & 3
        parts.append(_PAD[p] + _TIME.pack(d.sec, d.nanosec))
        o += p + 8
    return b"".join(parts)


# ---------------------------------------------------------------------------------------
# decoding: readers take (buffer, absolute index) and return (value, new index).
# Payload offset = index - 4, so 4-alignment is ``-i & 3`` and 8-alignment ``(4 - i) & 7``.


def _r_str(b: bytes, i: int) -> tuple[str, int]:
    i += -i & 3
    (n,) = _U32_FROM(b, i)
    i += 4
    e = i + n
    if n == 0 or e > len(b) or b[e - 1] != 0:
        raise CdrError(f"bad string (length {n}) at offset {i - 8}")
    return b[i : e - 1].decode(), e


_dec_strseq_last: list[tuple[bytes, tuple[str, ...]]] = []


def _r_strseq(b: bytes, i: int) -> tuple[list[str], int]:
    i += -i & 3
    # The same names arrive in every message: reuse the last few parses when the bytes match
    # (a parse is a function of the bytes alone; callers get a fresh list each time).
    for block, names in _dec_strseq_last:
        if b.startswith(block, i):
            return list(names), i + len(block)
    start = i
    (n,) = _U32_FROM(b, i)
    i += 4
    if n * 5 > len(b) - i:
        raise CdrError(f"string sequence of {n} does not fit")
    out: list[str] = []
    append = out.append
    for _ in range(n):
        i += -i & 3
        (k,) = _U32_FROM(b, i)
        i += 4
        e = i + k
        if k == 0 or e > len(b) or b[e - 1] != 0:
            raise CdrError(f"bad string (length {k}) at offset {i - 8}")
        append(b[i : e - 1].decode())
        i = e
    if n:
        if len(_dec_strseq_last) >= 4:
            del _dec_strseq_last[0]
        _dec_strseq_last.append((b[start:i], tuple(out)))
    return out, i


def _r_f64s(b: bytes, i: int, n: int) -> list[float]:
    if n > _NP_CUTOFF:
        return np.frombuffer(b, dtype="<f8", count=n, offset=i).tolist()
    return list(_dstruct(n).unpack_from(b, i))


def _r_f64seq(b: bytes, i: int) -> tuple[list[float], int]:
    i += -i & 3
    (n,) = _U32_FROM(b, i)
    i += 4
    if n == 0:
        return [], i
    i += (4 - i) & 7
    if 8 * n > len(b) - i:
        raise CdrError(f"float64 sequence of {n} does not fit")
    return _r_f64s(b, i, n), i + 8 * n


def _r_structseq(b: bytes, i: int, width: int) -> tuple[int, tuple[float, ...], int]:
    """(count, flat float64 values, index) of a sequence of all-float64 structs."""
    i += -i & 3
    (n,) = _U32_FROM(b, i)
    i += 4
    if n == 0:
        return 0, (), i
    i += (4 - i) & 7
    k = n * width
    if 8 * k > len(b) - i:
        raise CdrError(f"sequence of {n} structs does not fit")
    if k > _NP_CUTOFF:
        vals = tuple(np.frombuffer(b, dtype="<f8", count=k, offset=i).tolist())
    else:
        vals = _dstruct(k).unpack_from(b, i)
    return n, vals, i + 8 * k


def _check(b: Any) -> bytes:
    if type(b) is not bytes:
        b = bytes(b)
    if len(b) < 4 or b[0] != 0 or b[1] != 1:
        raise CdrError("not CDR_LE (XCDR1 little-endian) data")
    return b


def _end(b: bytes, i: int) -> None:
    if not 0 <= len(b) - i <= 3:
        raise CdrError(f"{len(b) - i} bytes left after the message")


def _r_header(b: bytes) -> tuple[Any, int]:
    sec, nsec, n = _TIME_LEN_FROM(b, 4)
    e = 16 + n
    if n == 0 or e > len(b) or b[e - 1] != 0:
        raise CdrError(f"bad frame_id (length {n})")
    return Header(Time(sec, nsec), b[16 : e - 1].decode()), e


def decode_joint_state(b: bytes) -> Any:
    b = _check(b)
    header, i = _r_header(b)
    name, i = _r_strseq(b, i)
    position, i = _r_f64seq(b, i)
    velocity, i = _r_f64seq(b, i)
    effort, i = _r_f64seq(b, i)
    _end(b, i)
    return JointState(header, name, position, velocity, effort)


def decode_float64_multi_array(b: bytes) -> Any:
    b = _check(b)
    (n,) = _U32_FROM(b, 4)
    i = 8
    if n * 12 > len(b) - i:
        raise CdrError(f"{n} dimensions do not fit")
    dims = []
    for _ in range(n):
        label, i = _r_str(b, i)
        i += -i & 3
        size, stride = _UU.unpack_from(b, i)
        dims.append(MultiArrayDimension(label, size, stride))
        i += 8
    i += -i & 3
    (data_offset,) = _U32_FROM(b, i)
    data, i = _r_f64seq(b, i + 4)
    _end(b, i)
    return Float64MultiArray(MultiArrayLayout(dims, data_offset), data)


def decode_clock(b: bytes) -> Any:
    b = _check(b)
    sec, nsec = _TIME_FROM(b, 4)
    _end(b, 12)
    return Clock(Time(sec, nsec))


def decode_string(b: bytes) -> Any:
    b = _check(b)
    s, i = _r_str(b, 4)
    _end(b, i)
    return String(s)


def decode_accel_stamped(b: bytes) -> Any:
    b = _check(b)
    header, i = _r_header(b)
    i += (4 - i) & 7
    v = _D6.unpack_from(b, i)
    _end(b, i + 48)
    return AccelStamped(header, Accel(Vector3(v[0], v[1], v[2]), Vector3(v[3], v[4], v[5])))


def _twists(n: int, v: tuple[float, ...]) -> list[Any]:
    return [
        Twist(Vector3(v[k], v[k + 1], v[k + 2]), Vector3(v[k + 3], v[k + 4], v[k + 5]))
        for k in range(0, 6 * n, 6)
    ]


def decode_multi_dof_joint_trajectory(b: bytes) -> Any:
    b = _check(b)
    header, i = _r_header(b)
    names, i = _r_strseq(b, i)
    i += -i & 3
    (n,) = _U32_FROM(b, i)
    i += 4
    if n * 20 > len(b) - i:
        raise CdrError(f"{n} trajectory points do not fit")
    points = []
    for _ in range(n):
        nt, v, i = _r_structseq(b, i, 7)
        tfs = [
            Transform(
                Vector3(v[k], v[k + 1], v[k + 2]),
                Quaternion(v[k + 3], v[k + 4], v[k + 5], v[k + 6]),
            )
            for k in range(0, 7 * nt, 7)
        ]
        nv, v, i = _r_structseq(b, i, 6)
        vel = _twists(nv, v)
        na, v, i = _r_structseq(b, i, 6)
        acc = _twists(na, v)
        i += -i & 3
        sec, nsec = _TIME_FROM(b, i)
        i += 8
        points.append(MultiDOFJointTrajectoryPoint(tfs, vel, acc, Duration(sec, nsec)))
    _end(b, i)
    return MultiDOFJointTrajectory(header, names, points)


ENCODERS: dict[type, Callable[[Any], bytes]] = {
    JointState: encode_joint_state,
    Float64MultiArray: encode_float64_multi_array,
    Clock: encode_clock,
    AccelStamped: encode_accel_stamped,
    MultiDOFJointTrajectory: encode_multi_dof_joint_trajectory,
    String: encode_string,
}

_RAW_DECODERS: dict[type, Callable[[bytes], Any]] = {
    JointState: decode_joint_state,
    Float64MultiArray: decode_float64_multi_array,
    Clock: decode_clock,
    AccelStamped: decode_accel_stamped,
    MultiDOFJointTrajectory: decode_multi_dof_joint_trajectory,
    String: decode_string,
}

_ERRORS = (struct.error, UnicodeDecodeError, IndexError, ValueError, OverflowError, TypeError)


def _safe(fn: Callable[[bytes], Any]) -> Callable[[bytes], Any]:
    def decoder(data: bytes) -> Any:
        try:
            return fn(data)
        except CdrError:
            raise
        except _ERRORS as exc:
            raise CdrError(f"{type(exc).__name__}: {exc}") from None

    decoder.__name__ = fn.__name__
    decoder.__doc__ = f"{fn.__name__}, raising only CdrError on bad bytes."
    return decoder


DECODERS: dict[type, Callable[[bytes], Any]] = {c: _safe(f) for c, f in _RAW_DECODERS.items()}


def encoder_for(cls: type) -> Callable[[Any], bytes] | None:
    """The fast encoder of ``cls`` (exact class), or None (generic path / disabled)."""
    return ENCODERS.get(cls) if ENABLED else None


def decoder_for(cls: type) -> Callable[[bytes], Any] | None:
    """The fast decoder of ``cls`` (raises only :class:`CdrError`), or None."""
    return DECODERS.get(cls) if ENABLED else None


def encode(msg: Any) -> bytes:
    """XCDR1 bytes of ``msg`` (header included, unpadded) -- ``msg.serialize()``, faster.

    Raises:
        KeyError: no fast encoder for ``type(msg)``.
        struct.error, AttributeError, TypeError, UnicodeEncodeError: a field value that does
            not fit its type (the generic serializer raises on those too).
    """
    return ENCODERS[type(msg)](msg)


def decode(cls: type, data: bytes) -> Any:
    """``cls.deserialize(data)``, faster; raises :class:`CdrError` on bytes it cannot parse."""
    return DECODERS[cls](data)
