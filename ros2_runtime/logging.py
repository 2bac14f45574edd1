"""Node loggers printing as rcutils does: ``[LEVEL] [sec.nsec] [logger]: message`` on stderr.

``throttle_duration_sec`` and ``once`` as in rclpy; :func:`set_level` for ``--log-level``.
"""

import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Logger", "get_logger", "set_level", "LEVELS"]

LEVELS = {"DEBUG": 10, "INFO": 20, "WARN": 30, "WARNING": 30, "ERROR": 40, "FATAL": 50}
_default_level = LEVELS["INFO"]
_levels: dict[str, int] = {}
_lock = threading.Lock()


def set_level(logger: str, level: str) -> None:
    """``logger`` "" sets the default level."""
    global _default_level
    try:
        value = LEVELS[level.upper()]
    except KeyError:
        raise ValueError(f"unknown log level {level!r}; one of {sorted(LEVELS)}") from None
    if logger:
        _levels[logger] = value
    else:
        _default_level = value


Sink = Callable[[int, str, str, int], None]
"""Extra destination of every shown line: (level, logger name, message, stamp [ns])."""


class Logger:
    def __init__(self, name: str, stream: TextIO | None = None, sink: Sink | None = None) -> None:
        self.name = name
        self._stream = stream
        self.sink = sink
        self._last: dict[tuple[str, int], float] = {}
        self._suppressed: dict[tuple[str, int], int] = {}
        self._once: set[tuple[str, int]] = set()

    def get_child(self, suffix: str) -> "Logger":
        return Logger(f"{self.name}.{suffix}" if self.name else suffix, self._stream, self.sink)

    def is_enabled_for(self, level: int) -> bool:
        return level >= _levels.get(self.name, _default_level)

    def log(
        self,
        level: str,
        message: str,
        *,
        throttle_duration_sec: float | None = None,
        once: bool = False,
        key: int | None = None,
        to_sink: bool = True,
    ) -> bool:
        """Print ``message``; returns False when it was filtered, throttled or already shown.

        Throttling and ``once`` apply per call site (``key``, by default the message's
        caller frame), so distinct messages are throttled separately. ``to_sink=False`` keeps
        the line off /rosout (for DDS listener threads, which must not write samples).
        """
        value = LEVELS[level]
        if not self.is_enabled_for(value):
            return False
        if throttle_duration_sec is not None or once:
            if key is None:
                frame = sys._getframe(2)
                key = hash((frame.f_code.co_filename, frame.f_lineno))
            site = (level, key)
            if once:
                if site in self._once:
                    return False
                self._once.add(site)
            if throttle_duration_sec is not None:
                now = time.monotonic()
                last = self._last.get(site)
                if last is not None and now - last < throttle_duration_sec:
                    self._suppressed[site] = self._suppressed.get(site, 0) + 1
                    return False
                self._last[site] = now
                skipped = self._suppressed.pop(site, 0)
                if skipped:
                    message = f"{message} ({skipped} similar messages suppressed)"
        stamp = time.time_ns()
        shown = "WARN" if level == "WARNING" else level
        secs = f"{stamp // 1_000_000_000}.{stamp % 1_000_000_000:09d}"
        line = f"[{shown}] [{secs}] [{self.name}]: {message}\n"
        stream = self._stream or sys.stderr
        with _lock:
            stream.write(line)
            stream.flush()
        if to_sink and self.sink is not None:
            try:
                self.sink(value, self.name, message, stamp)
            except Exception:  # logging must never raise (e.g. at shutdown)
                pass
        return True

    def debug(self, message: str, **kw: object) -> bool:
        return self.log("DEBUG", message, **kw)  # type: ignore[arg-type]

    def info(self, message: str, **kw: object) -> bool:
        return self.log("INFO", message, **kw)  # type: ignore[arg-type]

    def warning(self, message: str, **kw: object) -> bool:
        return self.log("WARN", message, **kw)  # type: ignore[arg-type]

    warn = warning

    def error(self, message: str, **kw: object) -> bool:
        return self.log("ERROR", message, **kw)  # type: ignore[arg-type]

    def fatal(self, message: str, **kw: object) -> bool:
        return self.log("FATAL", message, **kw)  # type: ignore[arg-type]


def get_logger(name: str) -> Logger:
    return Logger(name)
