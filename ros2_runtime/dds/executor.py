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

        One look at the waitset (``Context.wait_ready``) says which readers hold samples; only
        those are taken from (a take per reader and pass cost more than the rest of an idle
        pass), plus subscriptions with in-process messages queued (dds/intra.py), which need
        no wake-up at all."""
        ctx = self.context
        done = self._execute(ctx.wait_ready(0))
        if done or not ctx.ok():
            return done
        wait_ns = _MAX_WAIT_NS if timeout_sec is None else max(0, round(timeout_sec * 1e9))
        for node in self._nodes:
            left = node._next_wall_deadline_ns()
            if left is not None:
                wait_ns = min(wait_ns, max(0, left))
        ready = ctx.wait_ready(wait_ns) if wait_ns > 0 else ctx.wait_ready(0)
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
