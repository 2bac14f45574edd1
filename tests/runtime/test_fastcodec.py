"""The hand-written XCDR1 codecs of the hot types (ros2_runtime/dds/fastcdr.py).

For seeded random values of each hot type (empty sequences, 1,000-element arrays, non-ASCII
and empty strings, +-inf, NaN, subnormals, -0.0, integer limits): the fast encoder's bytes ==
rosbags' ``serialize_cdr`` (Jazzy typestore) == cyclonedds' own ``serialize()``, and the fast
decoder returns the original (floats compared bit for bit). Truncated and garbage bytes make
the decoder raise ``CdrError`` only.
"""

import math
import random
import struct
from array import array
from dataclasses import fields, is_dataclass

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from ros2_runtime.dds import fastcdr
from ros2_runtime.dds.fastcdr import CdrError
from ros2_runtime.msgs import (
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
    ros_type_of,
)

from .test_msgs_wire import CASES, build

TS = get_typestore(Stores.ROS2_JAZZY)
HOT = [JointState, Float64MultiArray, Clock, AccelStamped, MultiDOFJointTrajectory, String]
HOT_IDS = [c.__name__ for c in HOT]


@pytest.fixture(autouse=True)
def _fast_path_on(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fastcdr, "ENABLED", True)  # whatever RNN_ROS_FASTCDR says


# -- seeded random values ------------------------------------------------------------------

SPECIAL_F = [math.inf, -math.inf, math.nan, -0.0, 0.0, 5e-324, -5e-324, 2.2250738585072009e-308,
             1.7976931348623157e308, -1.7976931348623157e308, 2.2250738585072014e-308]  # fmt: skip
NAN_PAYLOAD = struct.unpack("<d", bytes.fromhex("0100000000f8ff7f"))[0]  # a quiet NaN, payload 1
STRINGS = ["", "a", "joint_1", "Gelenk_ä✓ 日本語 🤖", "x" * 1000, "\t'\"\\", "ab", "abc", "abcd"]


def rf(r: random.Random) -> float:
    k = r.random()
    if k < 0.25:
        return r.choice(SPECIAL_F + [NAN_PAYLOAD])
    if k < 0.5:
        return struct.unpack("<d", r.randbytes(8))[0]  # any bit pattern (NaNs with payloads)
    return r.uniform(-1e3, 1e3)


def ri32(r: random.Random) -> int:
    return r.choice([-(2**31), 2**31 - 1, 0, -1, r.randint(-(2**31), 2**31 - 1)])


def ru32(r: random.Random) -> int:
    return r.choice([0, 2**32 - 1, 999_999_999, r.randint(0, 2**32 - 1)])


def rs(r: random.Random) -> str:
    if r.random() < 0.5:
        return r.choice(STRINGS)
    alphabet = "abcXYZ_019 äöü✓日本🤖"
    return "".join(r.choice(alphabet) for _ in range(r.randint(0, 9)))


def rn(r: random.Random, big: int = 1000) -> int:
    return r.choice([0, 0, 1, 2, 3, 6, 7, r.randint(0, 40), big])


def rf_list(r: random.Random, n: int) -> list[float]:
    return [rf(r) for _ in range(n)]


def _header(r: random.Random) -> Header:
    return Header(Time(ri32(r), ru32(r)), rs(r))


def _vec(r: random.Random) -> Vector3:
    return Vector3(rf(r), rf(r), rf(r))


def _twist(r: random.Random) -> Twist:
    return Twist(_vec(r), _vec(r))


def random_message(cls: type, r: random.Random):
    """A random instance of a hot type (field values drawn to hit the edge cases)."""
    if cls is JointState:
        n = rn(r)
        arrays = [rf_list(r, r.choice([n, n, 0])) for _ in range(3)]
        return JointState(_header(r), [rs(r) for _ in range(n)], *arrays)
    if cls is Float64MultiArray:
        dims = [MultiArrayDimension(rs(r), ru32(r), ru32(r)) for _ in range(r.choice([0, 1, 2, 3]))]
        return Float64MultiArray(MultiArrayLayout(dims, ru32(r)), rf_list(r, rn(r)))
    if cls is Clock:
        return Clock(Time(ri32(r), ru32(r)))
    if cls is AccelStamped:
        return AccelStamped(_header(r), Accel(_vec(r), _vec(r)))
    if cls is MultiDOFJointTrajectory:
        points = []
        for _ in range(r.choice([0, 1, 1, 2, 5])):
            k = r.choice([0, 1, 2, 7])
            points.append(
                MultiDOFJointTrajectoryPoint(
                    [
                        Transform(_vec(r), Quaternion(rf(r), rf(r), rf(r), rf(r))) for _ in range(k)
                    ],  # fmt: skip
                    [_twist(r) for _ in range(r.choice([0, k]))],
                    [_twist(r) for _ in range(r.choice([0, k]))],
                    Duration(ri32(r), ru32(r)),
                )
            )
        return MultiDOFJointTrajectory(_header(r), [rs(r) for _ in range(rn(r, 50))], points)
    if cls is String:
        return String(rs(r))
    raise AssertionError(cls)


def to_rosbags(obj, ros_type: str):
    """The rosbags (Jazzy typestore) object with the same field values as ours."""
    _, fdefs = TS.fielddefs[ros_type]
    kw = {}
    for fname, (kind, rest) in fdefs:
        v = getattr(obj, fname)
        kind = kind.name
        if kind == "NAME":
            kw[fname] = to_rosbags(v, rest)
        elif kind in ("SEQUENCE", "ARRAY"):
            (skind, srest), _size = rest
            if skind.name == "NAME":
                kw[fname] = [to_rosbags(x, srest) for x in v]
            elif srest[0] in ("string", "wstring"):
                kw[fname] = list(v)
            else:
                assert srest[0] == "float64"
                kw[fname] = np.array(v, dtype=np.float64)
        else:
            kw[fname] = v
    return TS.types[ros_type](**kw)


def same(a, b) -> bool:
    """Structural equality; floats bit for bit (NaN payloads and -0.0 included)."""
    if type(a) is not type(b):
        return False
    if is_dataclass(a):
        return all(same(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


def _messages(cls: type, seed: int, count: int) -> list:
    r = random.Random(seed)
    return [random_message(cls, r) for _ in range(count)]


# -- byte-exactness --------------------------------------------------------------------------


@pytest.mark.parametrize("cls", HOT, ids=HOT_IDS)
def test_every_hot_type_has_both_codecs(cls: type) -> None:
    assert fastcdr.encoder_for(cls) is not None
    assert fastcdr.decoder_for(cls) is not None


@pytest.mark.parametrize("cls", HOT, ids=HOT_IDS)
def test_fast_bytes_equal_rosbags_and_cyclonedds_random(cls: type) -> None:
    ros_type = ros_type_of(cls)
    for i, msg in enumerate(_messages(cls, seed=1000 + HOT.index(cls), count=150)):
        fast = fastcdr.encode(msg)
        assert fast == msg.serialize(), (i, msg)
        assert fast == bytes(TS.serialize_cdr(to_rosbags(msg, ros_type), ros_type)), (i, msg)
        back = fastcdr.decode(cls, fast)
        assert same(back, msg), (i, back, msg)
        assert same(back, cls.deserialize(fast))  # the generic decoder agrees


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("cls", HOT, ids=HOT_IDS)
def test_fast_bytes_equal_rosbags_on_wire_test_cases(cls: type, case: str) -> None:
    # the case grid of test_msgs_wire.py (defaults, empty, 1,000 elements, non-ASCII, extremes)
    ros_type = ros_type_of(cls)
    ours, theirs = build(ros_type, case)
    fast = fastcdr.encode(ours)
    assert fast == bytes(TS.serialize_cdr(theirs, ros_type)) == ours.serialize()
    assert same(fastcdr.decode(cls, fast), ours)


def test_explicit_edge_values() -> None:
    ints = [(-(2**31), 0), (2**31 - 1, 2**32 - 1)]
    for sec, nsec in ints:
        for m in (
            Clock(Time(sec, nsec)),
            JointState(Header(Time(sec, nsec), ""), [], [], [], []),
            JointState(
                Header(Time(sec, nsec), "日本"),
                ["", "ä"] + ["j"] * 998,
                SPECIAL_F * 90 + [0.0] * 10,
                [-0.0] * 1000,
                [],
            ),  # fmt: skip
            Float64MultiArray(
                MultiArrayLayout([MultiArrayDimension("", 2**32 - 1, 0)], 2**32 - 1),
                [math.nan, NAN_PAYLOAD, -math.inf, 5e-324],
            ),  # fmt: skip
            String(""),
            String("\x00inside"),
        ):
            fast = fastcdr.encode(m)
            ros_type = ros_type_of(type(m))
            assert (
                fast == m.serialize() == bytes(TS.serialize_cdr(to_rosbags(m, ros_type), ros_type))
            )
            assert same(fastcdr.decode(type(m), fast), m)


def test_numpy_and_array_inputs_encode_like_lists() -> None:
    vals = [1.5, -0.0, math.nan, math.inf, 5e-324] * 20
    ref = fastcdr.encode(Float64MultiArray(data=vals))
    assert ref == Float64MultiArray(data=vals).serialize()
    assert fastcdr.encode(Float64MultiArray(data=np.array(vals))) == ref
    assert fastcdr.encode(Float64MultiArray(data=np.array(vals, dtype=">f8"))) == ref
    assert fastcdr.encode(Float64MultiArray(data=array("d", vals))) == ref
    assert fastcdr.encode(Float64MultiArray(data=tuple(vals))) == ref
    with pytest.raises(TypeError):
        fastcdr.encode(Float64MultiArray(data=np.zeros((2, 2))))


def test_decoded_sequences_are_plain_lists_of_python_floats() -> None:
    m = JointState(Header(), ["a"] * 100, [1.0] * 100, [2.0] * 3, [])
    d = fastcdr.decode(JointState, fastcdr.encode(m))
    assert type(d.position) is list and type(d.position[0]) is float
    assert type(d.velocity) is list and type(d.effort) is list
    d.name.append("mutated")  # the names cache hands out fresh lists
    assert fastcdr.decode(JointState, fastcdr.encode(m)).name == ["a"] * 100


def test_bad_values_raise_in_the_encoder_like_the_generic_one() -> None:
    for bad in (Clock(Time(2**31, 0)), Clock(Time(0, -1)), String(b"bytes"),  # type: ignore[arg-type]
                JointState(name=[1]), Float64MultiArray(data=["1.5"])):  # type: ignore[list-item]  # fmt: skip
        with pytest.raises(Exception):  # noqa: B017
            fastcdr.encode(bad)
        with pytest.raises(Exception):  # noqa: B017
            bad.serialize()


# -- robustness of the decoders -------------------------------------------------------------


@pytest.mark.parametrize("cls", HOT, ids=HOT_IDS)
def test_truncated_bytes_raise_cdr_error(cls: type) -> None:
    r = random.Random(7)
    dec = fastcdr.decoder_for(cls)
    for msg in _messages(cls, seed=2000 + HOT.index(cls), count=40):
        data = fastcdr.encode(msg)
        cuts = set(range(min(len(data), 64))) | {r.randrange(len(data)) for _ in range(30)}
        for cut in sorted(cuts):
            with pytest.raises(CdrError):
                dec(data[:cut])


@pytest.mark.parametrize("cls", HOT, ids=HOT_IDS)
def test_garbage_bytes_raise_cdr_error_or_decode(cls: type) -> None:
    r = random.Random(11)
    dec = fastcdr.decoder_for(cls)
    samples = _messages(cls, seed=3000 + HOT.index(cls), count=20)
    for i in range(3000):
        if i % 3 == 0:  # pure junk, valid header
            data = b"\x00\x01\x00\x00" + r.randbytes(r.randint(0, 80))
        elif i % 3 == 1:  # junk, any header
            data = r.randbytes(r.randint(0, 80))
        else:  # a real message with a few bytes flipped
            buf = bytearray(fastcdr.encode(r.choice(samples)))
            for _ in range(r.randint(1, 4)):
                buf[r.randrange(len(buf))] = r.randrange(256)
            data = bytes(buf)
        try:
            out = dec(data)
        except CdrError:
            continue
        assert type(out) is cls
        # what it accepted is a well-formed message of the same size (padding bytes are not
        # checked, as in every CDR decoder), and the generic decoder reads the same values
        enc = fastcdr.encode(out)
        assert len(enc) <= len(data) <= len(enc) + 3
        assert same(dec(enc), out)
        assert same(cls.deserialize(data), out)


def test_decoder_refuses_what_it_does_not_handle() -> None:
    good = fastcdr.encode(Clock(Time(1, 2)))
    for data in (
        b"\x00\x00" + good[2:],  # CDR_BE header
        b"\x00\x03" + good[2:],  # PL_CDR_LE
        b"\x00\x07" + good[2:],  # XCDR2 little-endian
        good + b"\0" * 4,  # more than 3 bytes of padding left over
        b"",
        memoryview(good)[:3],
    ):
        with pytest.raises(CdrError):
            fastcdr.decode(Clock, data)
    assert same(fastcdr.decode(Clock, good + b"\0\0\0"), Clock(Time(1, 2)))  # padding is fine
    assert same(fastcdr.decode(Clock, memoryview(good)), Clock(Time(1, 2)))
    # a string without its NUL, with length 0, or not UTF-8
    for data in (b"\x00\x01\x00\x00\x02\x00\x00\x00ab", b"\x00\x01\x00\x00\x00\x00\x00\x00",
                 b"\x00\x01\x00\x00\x03\x00\x00\x00\xff\xfe\x00"):  # fmt: skip
        with pytest.raises(CdrError):
            fastcdr.decode(String, data)


def test_huge_counts_are_refused_without_allocating() -> None:
    header = b"\x00\x01\x00\x00" + b"\0" * 8 + b"\x01\x00\x00\x00\x00"  # stamp, frame_id ""
    for tail in (b"\x00\x00\xff\xff\xff\xff", b"\x00\x00\x00\x00\x00\x00\xff\xff\xff\x7f"):
        with pytest.raises(CdrError):
            fastcdr.decode(JointState, header + tail)
    with pytest.raises(CdrError):
        fastcdr.decode(Float64MultiArray, b"\x00\x01\x00\x00\xff\xff\xff\xff")


def test_disabled_switch_gives_no_codecs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fastcdr, "ENABLED", False)
    assert fastcdr.encoder_for(JointState) is None and fastcdr.decoder_for(JointState) is None
    from ros2_runtime.msgs import Log

    monkeypatch.setattr(fastcdr, "ENABLED", True)
    assert fastcdr.encoder_for(Log) is None and fastcdr.decoder_for(Log) is None
