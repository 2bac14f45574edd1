"""Messages missing from a recording, counted from the gaps in each stream's stamps.

A reliable KEEP_LAST publisher (the suite's ``/joint_states``, ``/effort_controller/commands``
and ``/clock`` keep the last 10) does not wait for a slow reader: Cyclone DDS removes a sample
from the writer's history when a newer one pushes it out, acknowledged or not, and answers a
later retransmit request for it with a GAP. A recorder whose receive buffer overflowed while it
was descheduled therefore loses those samples for good, and DDS tells the reader nothing
(Cyclone raises SAMPLE_LOST only for samples the reader's own history rejects). What a reader
can see is the stamps: the suite's stamped streams are periodic, so a missing sample is a hole
in the sequence of ``header.stamp`` values of one publisher.

:class:`StampGaps` counts those holes per topic and publisher on streams whose stamps are on a
grid: the period is the median of the last :data:`WINDOW` stamp differences (a fixed-size
ring: memory does not grow with the run), the stream is on a grid while most of them are
exactly the period (lock-step stamps k·Δt, integer ns), and a difference of m periods exactly
counts m − 1 missing messages: exact. Wall-clock stamps (real-time runs) are never on a grid
and their gaps are not counted (:attr:`StampGaps.off_grid`): a timer tick that came late skips
a period (ROS timers skip missed periods) without losing anything, which stamps alone cannot
tell from a loss; there the publisher's own count is the reference (benchmarks/soak.py
compares the plant's steps with the joint states recorded).
"""

from __future__ import annotations

import struct
from collections import deque
from typing import NamedTuple

__all__ = ["GAP_FACTOR", "STAMPED_TYPES", "WINDOW", "Gap", "StampGaps", "cdr_stamp_ns"]

#: Types whose CDR starts with a ``builtin_interfaces/Time`` (a Header's, or Clock's own):
#: the stamp is the 8 bytes after the 4-byte encapsulation header.
STAMPED_TYPES = frozenset({
    "sensor_msgs/msg/JointState",
    "rosgraph_msgs/msg/Clock",
    "geometry_msgs/msg/AccelStamped",
    "trajectory_msgs/msg/MultiDOFJointTrajectory",
})  # fmt: skip

#: Stamp differences remembered per stream for the period estimate.
WINDOW = 64
#: A difference longer than this many periods is a gap.
GAP_FACTOR = 1.5
#: Differences needed before gaps are judged (the period must be known first).
_MIN_DELTAS = 8
#: A stream is on a stamp grid when this share of its remembered differences are exactly
#: the period (integer ns): lock-step stamps k·Δt are; wall-clock stamps never are.
_GRID_SHARE = 0.75

_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def cdr_stamp_ns(raw: bytes | memoryview) -> int | None:
    """The leading ``builtin_interfaces/Time`` of a serialized message [ns] (None if too short
    or not plain CDR)."""
    if len(raw) < 12 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    sec, nanosec = (_LE if raw[1] == 1 else _BE).unpack_from(raw, 4)
    return sec * 1_000_000_000 + nanosec


class Gap(NamedTuple):
    """A hole in one stream: ``missing`` messages between stamps ``after_ns`` and ``before_ns``."""

    topic: str
    missing: int
    after_ns: int
    before_ns: int
    period_ns: int


class _Stream:
    __slots__ = ("deltas", "last")

    def __init__(self) -> None:
        self.last: int | None = None
        self.deltas: deque[int] = deque(maxlen=WINDOW)


class StampGaps:
    """Counts messages missing from periodic stamped streams (one per topic and publisher)."""

    def __init__(self) -> None:
        self.missing: dict[str, int] = {}
        #: Topics whose stamps are not on a grid (wall-clock stamps of a real-time run): their
        #: gaps are not counted (a late timer tick skips a period without losing anything).
        self.off_grid: set[str] = set()
        self._streams: dict[tuple[str, object], _Stream] = {}

    def seed(self, topic: str, stamps_ns: list[int], writer: object = None) -> None:
        """Start a stream from stamps already in the bag (a resumed recording)."""
        for s in stamps_ns:
            self._add(topic, s, writer, count=False)

    def add(self, topic: str, stamp_ns: int, writer: object = None) -> Gap | None:
        """One message of ``topic`` stamped ``stamp_ns`` from publisher ``writer``; the gap
        it closes, if any (its count is added to :attr:`missing`)."""
        return self._add(topic, stamp_ns, writer, count=True)

    def _add(self, topic: str, stamp: int, writer: object, *, count: bool) -> Gap | None:
        st = self._streams.get((topic, writer))
        if st is None:
            # A stream seeded from the bag (publisher unknown) is taken up by the first
            # publisher heard after a restart of the recorder: the gap across it counts.
            seeded = self._streams.pop((topic, None), None) if count else None
            st = self._streams[(topic, writer)] = seeded or _Stream()
        self.missing.setdefault(topic, 0)
        last, st.last = st.last, stamp
        if last is None:
            return None
        delta = stamp - last
        if delta <= 0:  # a repeat, or time went back (a new run of the publisher): restart
            if delta < 0:
                st.deltas.clear()
            return None
        gap = None
        if len(st.deltas) >= _MIN_DELTAS:
            period = sorted(st.deltas)[len(st.deltas) // 2]
            if delta > GAP_FACTOR * period:
                on_grid = sum(d == period for d in st.deltas) >= _GRID_SHARE * len(st.deltas)
                if on_grid and delta % period == 0:
                    missing = delta // period - 1
                    if count:
                        self.missing[topic] += missing
                        gap = Gap(topic, missing, last, stamp, period)
                elif not on_grid:
                    self.off_grid.add(topic)
                return gap  # a gap's difference is not a period
        st.deltas.append(delta)
        return gap

    def total(self) -> int:
        return sum(self.missing.values())
