"""What the controller node does with what arrives on its topics, without any middleware.

- :class:`JointMap`: joint states matched by name (any order, extra joints ignored).
- :class:`StampedBuffer`: reference / disturbance samples kept by stamp, looked up at the stamp
  of the joint state the controller acts on (exactly, or from the samples around it).
- :func:`hermite_reference`: r_d, ṙ_d, r̈_d between two knots (quintic Hermite), for
  references published as a horizon of knots (real-time mode).
- :class:`StaleMonitor`: whether the newest joint state is too old to control on.

Stamps are integer nanoseconds on the node's clock.
"""

from __future__ import annotations

import bisect
from typing import Sequence

import numpy as np
from numba import guvectorize
from numpy.typing import NDArray

from .errors import ControllerError

__all__ = [
    "InputError",
    "JointMap",
    "StampedBuffer",
    "StaleMonitor",
    "advance_reference",
    "hermite_reference",
]

FloatArray = NDArray[np.float64]


class InputError(ControllerError, ValueError):
    """A message the controller cannot use (names what is wrong); it is dropped, never acted on."""


class JointMap:
    """Picks the controller's joints, in its order, out of a JointState's arrays."""

    def __init__(self, joints: Sequence[str]) -> None:
        if len(set(joints)) != len(joints) or not joints:
            raise ControllerError(f"joints must be distinct and non-empty, got {list(joints)}")
        self.joints = tuple(joints)
        self._cache: dict[tuple[str, ...], NDArray[np.intp]] = {}

    def indices(self, names: Sequence[str]) -> NDArray[np.intp]:
        key = tuple(names)
        idx = self._cache.get(key)
        if idx is None:
            pos = {n: i for i, n in enumerate(key)}
            if len(pos) != len(key):
                dup = sorted({n for n in key if key.count(n) > 1})
                raise InputError(f"joint state lists joint(s) {dup} more than once")
            missing = [j for j in self.joints if j not in pos]
            if missing:
                raise InputError(f"joint state lacks joint(s) {missing} (has {list(key)})")
            idx = np.array([pos[j] for j in self.joints], dtype=np.intp)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = idx
        return idx

    def extract(
        self, names: Sequence[str], position: Sequence[float], velocity: Sequence[float]
    ) -> tuple[FloatArray, FloatArray]:
        """(θ, θ̇) in the controller's joint order, or :class:`InputError` saying why not."""
        p = np.asarray(position, dtype=np.float64)
        v = np.asarray(velocity, dtype=np.float64)
        if p.shape != (len(names),) or v.shape != (len(names),):
            raise InputError(
                f"joint state has {len(names)} names, {p.size} positions and {v.size} velocities"
            )
        idx = self.indices(names)
        q, qd = p[idx], v[idx]
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            bad = [self.joints[i] for i in np.flatnonzero(~(np.isfinite(q) & np.isfinite(qd)))]
            raise InputError(f"joint state has non-finite values for {bad}")
        return q, qd


class StampedBuffer:
    """The last ``capacity`` samples (tuples of arrays) by stamp [ns], kept sorted by stamp.

    Any stamp order is accepted; the oldest stamps are the ones evicted, so one far-future
    stamp cannot pin the buffer, and a lookup is a binary search (O(log n)) whatever arrived.
    """

    def __init__(self, capacity: int = 2000) -> None:
        self.capacity = capacity
        self._data: dict[int, tuple[FloatArray, ...]] = {}
        self._stamps: list[int] = []  # sorted

    def put(self, stamp_ns: int, *arrays: FloatArray) -> None:
        for a in arrays:
            if not np.isfinite(a).all():
                raise InputError(f"sample stamped {stamp_ns} ns has non-finite values")
        stamp_ns = int(stamp_ns)
        if stamp_ns not in self._data:
            if not self._stamps or stamp_ns > self._stamps[-1]:
                self._stamps.append(stamp_ns)
            else:
                bisect.insort(self._stamps, stamp_ns)
        self._data[stamp_ns] = arrays
        if len(self._stamps) > self.capacity:
            drop = len(self._stamps) - self.capacity
            for s in self._stamps[:drop]:
                del self._data[s]
            del self._stamps[:drop]

    def put_many(self, stamps_ns: Sequence[int], *arrays: FloatArray) -> None:
        """``put`` for each row: ``arrays`` (K, …) with one row per stamp of ``stamps_ns``,
        checked for finiteness as a whole (a horizon of knots: one call, not K)."""
        for a in arrays:
            if not np.isfinite(a).all():
                raise InputError("samples with non-finite values")
        data, stamps = self._data, self._stamps
        new = []
        for i, st in enumerate(stamps_ns):
            st = int(st)
            if st not in data:
                new.append(st)
            data[st] = tuple(a[i] for a in arrays)
        if new:
            new.sort()
            if not stamps or new[0] > stamps[-1]:
                stamps.extend(new)
            else:
                stamps[:] = sorted(stamps + new)
        if len(stamps) > self.capacity:
            drop = len(stamps) - self.capacity
            for st in stamps[:drop]:
                del data[st]
            del stamps[:drop]

    def exact(self, stamp_ns: int) -> tuple[FloatArray, ...] | None:
        return self._data.get(stamp_ns)

    def latest_at_or_before(self, stamp_ns: int) -> tuple[int, tuple[FloatArray, ...]] | None:
        i = bisect.bisect_right(self._stamps, stamp_ns)
        if i == 0:
            return None
        s = self._stamps[i - 1]
        return s, self._data[s]

    def earliest_after(self, stamp_ns: int) -> tuple[int, tuple[FloatArray, ...]] | None:
        i = bisect.bisect_right(self._stamps, stamp_ns)
        if i == len(self._stamps):
            return None
        s = self._stamps[i]
        return s, self._data[s]

    def __len__(self) -> int:
        return len(self._stamps)


def advance_reference(
    r: FloatArray, rd: FloatArray, rdd: FloatArray, dt: float
) -> tuple[FloatArray, ...]:
    """Second-order advance of a reference sample by ``dt`` [s] (constant r̈ over dt)."""
    return r + rd * dt + 0.5 * rdd * dt * dt, rd + rdd * dt, rdd


@guvectorize(
    ["void(f8, f8, f8, f8, f8, f8, f8, f8, f8[:], f8[:], f8[:])"],
    "(),(),(),(),(),(),(),()->(),(),()",
    nopython=True,
    cache=True,
)
def _hermite(h, p0, v0, a0, p1, v1, a1, dt, r, rd, rdd):  # pragma: no cover - compiled
    hv0, hv1 = h * v0, h * v1
    h2a0, h2a1 = h * h * a0, h * h * a1
    dp = p1 - p0
    c3 = 10.0 * dp - 6.0 * hv0 - 4.0 * hv1 - 1.5 * h2a0 + 0.5 * h2a1
    c4 = -15.0 * dp + 8.0 * hv0 + 7.0 * hv1 + 1.5 * h2a0 - h2a1
    c5 = 6.0 * dp - 3.0 * (hv0 + hv1) - 0.5 * (h2a0 - h2a1)
    s = dt / h
    s2 = s * s
    s3 = s2 * s
    r[0] = p0 + s * hv0 + s2 * (0.5 * h2a0) + s3 * (c3 + s * c4 + s2 * c5)
    rd[0] = (hv0 + s * h2a0 + s2 * (3.0 * c3 + s * 4.0 * c4 + s2 * 5.0 * c5)) / h
    rdd[0] = (h2a0 + s * (6.0 * c3 + s * 12.0 * c4 + s2 * 20.0 * c5)) / (h * h)


def hermite_reference(
    h: float,
    before: tuple[FloatArray, ...],
    after: tuple[FloatArray, ...],
    dt: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """r_d, ṙ_d, r̈_d at ``dt`` [s] after a knot, from the knots (r, ṙ, r̈) ``before`` and
    ``after`` ``h`` [s] apart: the quintic that matches position, velocity and acceleration at
    both (C² across knots). Its error is at most h⁶/46080 · max|r⁽⁶⁾| in r_d (the Hermite
    remainder at mid-interval), ≈ 1e-18 m for the paper's paths at 1 ms knots; at dt = 0 it
    returns the first knot's values exactly. Element by element (numpy broadcasting), compiled:
    with s = dt/h, c3..c5 the quintic's coefficients from the knots' differences, r_d =
    p0 + s·h·v0 + s²·h²a0/2 + s³(c3 + s·c4 + s²·c5) and its two derivatives."""
    p0, v0, a0 = before
    p1, v1, a1 = after
    r, rd, rdd = _hermite(h, p0, v0, a0, p1, v1, a1, dt)
    return r, rd, rdd


class StaleMonitor:
    """Tracks the wall/clock time of the newest joint state; ``stale(now)`` after ``timeout_ns``."""

    def __init__(self, timeout_ns: int) -> None:
        self.timeout_ns = timeout_ns
        self.last_ns: int | None = None
        self.reported = False

    def seen(self, now_ns: int) -> None:
        self.last_ns = now_ns

    def stale(self, now_ns: int) -> bool:
        return self.last_ns is None or now_ns - self.last_ns > self.timeout_ns
