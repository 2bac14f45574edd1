"""Time, Duration, the node clock (ROS time with a ``/clock`` override) and the timer
schedule rcl uses, as plain values that a test can drive without middleware.

All times are integer nanoseconds.
"""

import enum
import threading
import time as _time
from dataclasses import dataclass
from typing import Any

__all__ = ["Clock", "ClockType", "Duration", "Time", "TimerSchedule"]


class ClockType(enum.Enum):
    ROS_TIME = 1
    SYSTEM_TIME = 2
    STEADY_TIME = 3


@dataclass(frozen=True, order=True)
class Duration:
    nanoseconds: int = 0

    @classmethod
    def from_seconds(cls, seconds: float) -> "Duration":
        return cls(round(seconds * 1e9))

    def seconds(self) -> float:
        return self.nanoseconds * 1e-9


@dataclass(frozen=True, order=True)
class Time:
    """A point in time of a clock: ``nanoseconds`` since that clock's epoch."""

    nanoseconds: int = 0
    clock_type: ClockType = ClockType.ROS_TIME

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return divmod(self.nanoseconds, 1_000_000_000)

    def seconds(self) -> float:
        return self.nanoseconds * 1e-9

    def to_msg(self, cls: type | None = None) -> Any:
        """builtin_interfaces/Time (the DDS class unless ``cls`` is given)."""
        if cls is None:
            from .msgs import Time as TimeMsg

            cls = TimeMsg
        sec, nsec = self.seconds_nanoseconds()
        return cls(sec=sec, nanosec=nsec)

    @classmethod
    def from_msg(cls, msg: Any, clock_type: ClockType = ClockType.ROS_TIME) -> "Time":
        return cls(int(msg.sec) * 1_000_000_000 + int(msg.nanosec), clock_type)

    def __sub__(self, other: "Time") -> Duration:
        return Duration(self.nanoseconds - other.nanoseconds)


class Clock:
    """A node's clock. ROS_TIME is the system time until :meth:`enable_sim_time`; then it is
    the latest ``/clock`` value (0 until the first one arrives), as in rclpy's TimeSource."""

    def __init__(self, clock_type: ClockType = ClockType.ROS_TIME) -> None:
        self.clock_type = clock_type
        self._sim_active = False
        self._sim_ns = 0
        self._lock = threading.Lock()

    @property
    def ros_time_is_active(self) -> bool:
        return self._sim_active

    def enable_sim_time(self) -> None:
        if self.clock_type is not ClockType.ROS_TIME:
            raise ValueError("only a ROS_TIME clock follows /clock")
        self._sim_active = True

    def set_sim_time(self, nanoseconds: int) -> None:
        with self._lock:
            self._sim_ns = int(nanoseconds)

    def now_ns(self) -> int:
        if self._sim_active:
            return self._sim_ns
        if self.clock_type is ClockType.STEADY_TIME:
            return _time.monotonic_ns()
        return _time.time_ns()

    def now(self) -> Time:
        return Time(self.now_ns(), self.clock_type)

    def uses_wall_time(self) -> bool:
        """True when time advances by itself (so a timer can sleep until its deadline)."""
        return not self._sim_active


class TimerSchedule:
    """When a periodic timer is due, as rcl_timer_call and its time-jump handler decide.

    - after a call the next call is one period after the previous due time; when that is
      already past (a forward jump or a slow callback), the missed periods are skipped and
      the timer fires once;
    - when the clock goes back before the last call, the timer restarts one period from now.
    """

    def __init__(self, period_ns: int, now_ns: int) -> None:
        if period_ns <= 0:
            raise ValueError(f"timer period must be > 0 ns, got {period_ns}")
        self.period_ns = int(period_ns)
        self.next_call_ns = now_ns + self.period_ns
        self.last_call_ns = now_ns

    def check_jump(self, now_ns: int) -> None:
        if now_ns < self.last_call_ns:
            self.next_call_ns = now_ns + self.period_ns
            self.last_call_ns = now_ns

    def is_ready(self, now_ns: int) -> bool:
        self.check_jump(now_ns)
        return now_ns >= self.next_call_ns

    def time_until_ns(self, now_ns: int) -> int:
        return self.next_call_ns - now_ns

    def call(self, now_ns: int) -> None:
        """Record a call at ``now_ns`` (the timer was ready)."""
        self.last_call_ns = now_ns
        nxt = self.next_call_ns + self.period_ns
        if nxt < now_ns:
            behind = now_ns - nxt
            nxt += (1 + (behind - 1) // self.period_ns) * self.period_ns
        self.next_call_ns = nxt

    def reset(self, now_ns: int) -> None:
        self.next_call_ns = now_ns + self.period_ns
        self.last_call_ns = now_ns
