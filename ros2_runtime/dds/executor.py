"""Single-threaded executor: one waitset for every node of the context, woken by data, the
next wall-clock timer, or the shutdown guard."""

import threading
from typing import Iterable

from .context import Context
from .node import DdsNode

__all__ = ["Executor"]

_MAX_WAIT_NS = 200_000_000  # re-evaluate sim-time timers at least this often


class Executor:
    def __init__(self, context: Context, nodes: Iterable[DdsNode] = ()) -> None:
        self.context = context
        self._nodes: list[DdsNode] = []
        for node in nodes:
            self.add_node(node)

    def add_node(self, node: DdsNode) -> None:
        if node.context is not self.context:
            raise ValueError(f"node {node.get_name()!r} belongs to another context")
        if node not in self._nodes:
            self._nodes.append(node)

    def remove_node(self, node: DdsNode) -> None:
        if node in self._nodes:
            self._nodes.remove(node)

    def get_nodes(self) -> list[DdsNode]:
        return list(self._nodes)

    def _execute(self, ready: set[int] | None) -> int:
        done = 0
        ctx = self.context
        outer = ctx.callback_thread
        ctx.callback_thread = threading.get_ident()  # callbacks run in this thread now
        try:
            for node in list(self._nodes):
                if not node._destroyed:
                    done += node._execute_ready(ready)
        finally:
            ctx.callback_thread = outer
        return done

    def spin_once(self, timeout_sec: float | None = None) -> int:
        """Wait for work (at most ``timeout_sec`` [s]) and do all that is ready; returns how
        many callbacks ran.

        One call into the waitset per pass: it returns at once when a reader holds samples,
        a timer is due or in-process messages are queued (dds/intra.py: those need no
        wake-up), and says which readers hold samples; only those are taken from (a take per
        reader and pass cost more than the rest of an idle pass)."""
        ctx = self.context
        if not ctx.ok():
            return 0
        if ctx.intra_ready:
            wait_ns = 0
        else:
            wait_ns = _MAX_WAIT_NS if timeout_sec is None else max(0, round(timeout_sec * 1e9))
            for node in self._nodes:
                left = node._next_wall_deadline_ns()
                if left is not None and left < wait_ns:
                    wait_ns = max(0, left)
        ready = ctx.wait_ready(wait_ns)
        if ctx.guard._ref in ready:
            ctx.guard.take()
        return self._execute(ready)

    def spin(self) -> None:
        """Run until shutdown (SIGINT/SIGTERM, :func:`ros2_runtime.shutdown`) or no nodes."""
        while self.context.ok() and any(not n._destroyed for n in self._nodes):
            self.spin_once()

    def spin_until(self, condition, timeout_sec: float | None = None) -> bool:  # type: ignore[no-untyped-def]
        """Spin until ``condition()`` is true; False after ``timeout_sec`` [s] or shutdown."""
        import time

        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not condition():
            if not self.context.ok():
                return False
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return False
            self.spin_once(0.05 if left is None else min(left, 0.05))
        return True
