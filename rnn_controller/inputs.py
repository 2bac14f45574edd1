"""What the controller node does with what arrives on its topics, without any middleware.

- :class:`JointMap`: joint states matched by name (any order, extra joints ignored).
- :class:`StampedBuffer`: reference / disturbance samples kept by stamp, looked up at the stamp
  of the joint state the controller acts on (exactly, or from the latest earlier sample).
- :class:`StaleMonitor`: whether the newest joint state is too old to control on.

Stamps are integer nanoseconds on the node's clock.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from .errors import ControllerError

__all__ = ["InputError", "JointMap", "StampedBuffer", "StaleMonitor", "advance_reference"]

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
            missing = [j for j in self.joints if j not in pos]
            if missing:
                raise InputError(f"joint state lacks joint(s) {missing} (has {list(key)})")
            idx = np.array([pos[j] for j in self.joints], dtype=np.intp)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = idx
        return idx

    def extract(self, names: Sequence[str], position: Sequence[float],
                velocity: Sequence[float]) -> tuple[FloatArray, FloatArray]:
        """(θ, θ̇) in the controller's joint order, or :class:`InputError` saying why not."""
        p = np.asarray(position, dtype=np.float64)
        v = np.asarray(velocity, dtype=np.float64)
        if p.shape != (len(names),) or v.shape != (len(names),):
            raise InputError(f"joint state has {len(names)} names, {p.size} positions and "
                             f"{v.size} velocities")
        idx = self.indices(names)
        q, qd = p[idx], v[idx]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            bad = [self.joints[i] for i in np.flatnonzero(~(np.isfinite(q) & np.isfinite(qd)))]
            raise InputError(f"joint state has non-finite values for {bad}")
        return q, qd


class StampedBuffer:
    """The last ``capacity`` samples (tuples of arrays) by stamp [ns]."""

    def __init__(self, capacity: int = 2000) -> None:
        self.capacity = capacity
        self._data: OrderedDict[int, tuple[FloatArray, ...]] = OrderedDict()
        self._latest: int | None = None

    def put(self, stamp_ns: int, *arrays: FloatArray) -> None:
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise InputError(f"sample stamped {stamp_ns} ns has non-finite values")
        self._data[stamp_ns] = arrays
        self._data.move_to_end(stamp_ns)
        if self._latest is None or stamp_ns > self._latest:
            self._latest = stamp_ns
        while len(self._data) > self.capacity:
            self._data.popitem(last=False)

    def exact(self, stamp_ns: int) -> tuple[FloatArray, ...] | None:
        return self._data.get(stamp_ns)

    def latest_at_or_before(self, stamp_ns: int) -> tuple[int, tuple[FloatArray, ...]] | None:
        if self._latest is not None and self._latest <= stamp_ns:
            return self._latest, self._data[self._latest]
        best = None
        for s in self._data:
            if s <= stamp_ns and (best is None or s > best):
                best = s
        return None if best is None else (best, self._data[best])

    def __len__(self) -> int:
        return len(self._data)


def advance_reference(r: FloatArray, rd: FloatArray, rdd: FloatArray, dt: float) -> tuple[FloatArray, ...]:
    """Second-order advance of a reference sample by ``dt`` [s] (constant r̈ over dt)."""
    return r + rd * dt + 0.5 * rdd * dt * dt, rd + rdd * dt, rdd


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
