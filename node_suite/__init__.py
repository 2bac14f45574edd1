"""The node suite's own protocol, on top of the runtime interface (not part of the generic
runtime): what the node shells of this product share.

- :func:`run_node`: the ``main()`` of a node: init, build, spin until done or SIGINT/SIGTERM,
  clean shutdown; a start-up error is one line on stderr and exit code 2.
- :func:`wants_help`: ``NODE --help`` asked for (nodes print their schema and start nothing).
- :class:`Ready` / :class:`ReadyWatch`: the start-up handshake (``/sim/ready``, latched
  std_msgs/String with the node's name) by which the plant starts a run only once every node
  has matched its own publishers and subscriptions.
- :class:`ClockTicks`: one callback per new ``/clock`` value on a node's period grid (t = 0
  included): how the publishers of a lock-step run publish exactly one sample per instant.
- stamp helpers (integer nanoseconds ↔ builtin_interfaces/Time).
"""

from __future__ import annotations

import contextlib
import difflib
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterator, Sequence

import ros2_runtime as rt
from ros2_runtime.convert import stamp_from_ns, stamp_to_ns

__all__ = [
    "Awaits",
    "run_node",
    "set_timer_slack",
    "warn_stray_arguments",
    "start_nodes",
    "robot_description_from_graph",
    "wait_until",
    "flush",
    "GridPublisher",
    "wants_help",
    "Ready",
    "ReadyWatch",
    "ClockTicks",
    "lookahead_spec",
    "GridSamples",
    "READY_TOPIC",
    "stamp_ns",
    "set_stamp",
    "QOS_RELIABLE",
    "QOS_LATCHED",
    "QOS_CLOCK_PUB",
]

READY_TOPIC = "sim/ready"  # relative: a namespace holds its own run


#: Reliable, volatile, keep last ``depth`` (the suite's data topics).
def QOS_RELIABLE(depth: int = 10) -> rt.QoSProfile:
    return rt.qos_profile_default.with_(depth=depth)


QOS_LATCHED = rt.qos_profile_transient_local
#: /clock is published reliable so that both reliable and best-effort (ROS ClockQoS) readers match.
QOS_CLOCK_PUB = rt.qos_profile_default.with_(depth=10)


def stamp_ns(header_stamp: Any) -> int:
    return int(stamp_to_ns(header_stamp))


def set_stamp(header_stamp: Any, ns: int) -> None:
    stamp_from_ns(header_stamp, int(ns))


class Awaits:
    """The start-up side of :func:`start_nodes`: a node object lists what it needs before it
    may start (``needs() -> {"subscriber on /x": True, ...}``) and gets ``matched()`` (all of
    it there) and ``unmatched()`` (what is missing, as "no ..." lines for the time-out error)."""

    def needs(self) -> dict[str, bool]:
        raise NotImplementedError

    def matched(self) -> bool:
        return all(self.needs().values())

    def unmatched(self) -> list[str]:
        return [f"no {what}" for what, ok in self.needs().items() if not ok]


class Ready:
    """Announce on ``/sim/ready`` (latched) that this node has matched all it needs."""

    def __init__(self, node: Any) -> None:
        self._String = rt.get_message_type("std_msgs/msg/String")
        self._pub = node.create_publisher(self._String, READY_TOPIC, QOS_LATCHED)
        self._node = node
        self.sent = False

    def announce(self) -> None:
        if not self.sent:
            msg = self._String()
            msg.data = self._node.get_fully_qualified_name()
            self._pub.publish(msg)
            self.sent = True


class ReadyWatch:
    """Collects the names announced on ``/sim/ready``."""

    def __init__(self, node: Any) -> None:
        String = rt.get_message_type("std_msgs/msg/String")
        self.names: set[str] = set()
        node.create_subscription(
            String, READY_TOPIC, lambda m: self.names.add(str(m.data)), QOS_LATCHED.with_(depth=32)
        )

    def missing(self, expected: Sequence[str]) -> list[str]:
        have = {n.rsplit("/", 1)[-1] for n in self.names} | self.names
        return [e for e in expected if e not in have]


class ClockTicks:
    """Calls ``callback(t_ns)`` once for every point t of the ``period_ns`` grid up to
    ``/clock`` + ``ahead`` periods, in order, t = 0 included: with ``ahead = 1`` a publisher of
    a lock-step run sends the sample for the next instant as soon as the current one begins, so
    it is already at its subscribers when their state for that instant arrives (the path and
    the disturbance are known in advance; only the stamps matter)."""

    def __init__(
        self, node: Any, period_ns: int, callback: Callable[[int], None], ahead: int = 1
    ) -> None:
        Clock = rt.get_message_type("rosgraph_msgs/msg/Clock")
        self.period_ns = int(period_ns)
        self.ahead = int(ahead)
        self.last: int | None = None
        self.active = False
        self._cb = callback
        self.sub = node.create_subscription(Clock, "/clock", self._on_clock, QOS_RELIABLE(100))

    def _on_clock(self, msg: Any) -> None:
        if not self.active:
            return
        t = stamp_ns(msg.clock)
        upto = (t // self.period_ns + self.ahead) * self.period_ns
        k = 0 if self.last is None else self.last + self.period_ns
        if self.last is None:
            k = (
                (t // self.period_ns) * self.period_ns
                if t % self.period_ns == 0
                else (t // self.period_ns + 1) * self.period_ns
            )
        while k <= upto:
            self._cb(k)
            self.last = k
            k += self.period_ns


def lookahead_spec() -> Any:
    """The ``lookahead`` parameter of the lock-step publishers (one definition for both)."""
    from ros2_runtime.schema import Spec

    return Spec(
        "lookahead",
        0.02,
        "s",
        "lock-step: samples go out this far ahead of /clock, so that they are at their "
        "subscribers before the states they belong to (at least plant_sim's clock_period)",
        low=0.0,
        read_only=True,
    )


class GridPublisher(Awaits):
    """Publishing one sample per instant of a ``period_ns`` grid: in lock-step mode per ``/clock``
    value (:class:`ClockTicks`, up to ``ahead_ns`` ahead, at least one period; its /clock
    subscription exists from the start so that it is matched before the plant's first tick),
    otherwise on a timer of the node's clock.
    Provides the ``matched``/``unmatched``/``start`` protocol of :func:`start_nodes` for the node
    that owns it, and announces the node on ``/sim/ready`` when started.

    ``publish_at(stamp_ns, t)`` gets the sample's stamp and the time ``t`` [s] at which to evaluate
    it: in lock-step the stamp itself; otherwise the time since the first tick of the node's
    clock (wall clock, or /clock with ``use_sim_time``), so that a path started on a real arm
    begins at t = 0 whatever the clock's epoch — or, with ``epoch_ns`` > 0, the time since that
    instant of the node's clock (t ≥ 0: before it, the start of the path), so that a publisher
    restarted with the same command line goes on where its path is instead of starting it
    again."""

    def __init__(
        self,
        node: Any,
        publisher: Any,
        topic: str,
        period_ns: int,
        publish_at: Callable[[int, float], None],
        lockstep: bool,
        epoch_ns: int = 0,
        ahead_ns: int = 0,
    ) -> None:
        self.node = node
        self.pub = publisher
        self.topic = topic
        self.period_ns = int(period_ns)
        self.publish_at = publish_at
        self.origin_ns = 0
        self.epoch_ns = int(epoch_ns)
        ahead = max(1, -(-int(ahead_ns) // self.period_ns))  # whole periods, at least one
        self.ticks = ClockTicks(node, self.period_ns, self._at, ahead) if lockstep else None
        self.ready = Ready(node)

    def _at(self, stamp_ns: int) -> None:
        self.publish_at(stamp_ns, max(0, stamp_ns - self.origin_ns) * 1e-9)

    def needs(self) -> dict[str, bool]:
        need = {f"subscriber on {self.topic}": self.pub.get_subscription_count() >= 1}
        if self.ticks is not None:
            need["publisher on /clock"] = self.ticks.sub.get_publisher_count() >= 1
        return need

    def start(self) -> None:
        if self.ticks is not None:
            self.ticks.active = True
        else:
            clock = self.node.get_clock()
            self._origin_set = self.epoch_ns > 0
            self.origin_ns = self.epoch_ns

            def tick() -> None:
                now = clock.now().nanoseconds
                if not self._origin_set:  # t = 0 at the first tick on the node's clock
                    self.origin_ns, self._origin_set = now, True
                self._at(now)

            self.timer = self.node.create_timer(self.period_ns * 1e-9, tick)
        self.ready.announce()


class GridSamples:
    """``sample(ts)`` (a vectorised function of times [s] returning arrays with one row per
    time, e.g. ``Path.sample``) on a lock-step grid, computed ``chunk`` instants at a time: the
    publishers ask for one instant after the other, and one call for a thousand instants costs
    about what one call for one instant does. The times are ``max(0, t_ns − origin_ns)·1e-9``
    exactly as for a single instant (integer ns, then one multiplication), so the rows are the
    values ``rnn-sim`` computes the same way.

    ``at(t_ns)`` → (arrays, row): the chunk holding ``t_ns`` (a new one starting at ``t_ns``
    when it is not on the current chunk's grid)."""

    def __init__(
        self,
        sample: Callable[[Any], Any],
        period_ns: int,
        origin_ns: int = 0,
        chunk: int = 1000,
    ) -> None:
        self.sample = sample
        self.period_ns = int(period_ns)
        self.origin_ns = int(origin_ns)
        self.chunk = int(chunk)
        self.start_ns: int | None = None
        self.rows: Any = None

    def at(self, t_ns: int) -> tuple[Any, int]:
        if self.start_ns is not None:
            j, off = divmod(t_ns - self.start_ns, self.period_ns)
            if off == 0 and 0 <= j < self.chunk:
                return self.rows, j
        import numpy as np

        ks = int(t_ns) + np.arange(self.chunk, dtype=np.int64) * self.period_ns
        try:
            self.rows = self.sample(np.maximum(ks - self.origin_ns, 0) * 1e-9)
            self.start_ns = int(t_ns)
        except Exception:  # e.g. a path that fails later on: this instant alone, as before
            self.start_ns = None
            return self.sample(np.array([max(0, int(t_ns) - self.origin_ns) * 1e-9])), 0
        return self.rows, 0


ROBOT_DESCRIPTION_TOPIC = "robot_description"  # relative, as robot_state_publisher has it


def robot_description_from_graph(node: Any, timeout: float) -> str:
    """The URDF a robot_state_publisher (or plant_sim) latches on ``robot_description``
    (std_msgs/String, transient local: Jazzy's convention): waits up to ``timeout`` s, saying
    once what it waits for; RuntimeError naming the ways to give a robot if none comes."""
    String = rt.get_message_type("std_msgs/msg/String")
    got: list[str] = []
    topic = node.resolve_topic_name(ROBOT_DESCRIPTION_TOPIC)
    sub = node.create_subscription(
        String, ROBOT_DESCRIPTION_TOPIC, lambda m: got.append(m.data), QOS_LATCHED
    )
    node.get_logger().info(
        f"no robot, robot_description or robot_description_file given: "
        f"waiting up to {timeout:g} s for the URDF on {topic}"
    )
    wait_until(lambda: bool(got), [node], timeout)
    destroy = getattr(node, "destroy_subscription", None)
    if destroy is not None:
        destroy(sub)
    if not got:
        raise RuntimeError(
            f"no robot: set robot, robot_description_file or robot_description, "
            f"or publish the URDF on {topic} (nothing came within {timeout:g} s)"
        )
    return got[-1]


def start_nodes(
    objs: Sequence[Any], nodes: Sequence[Any], timeout: float, settle: float = 0.15
) -> float:
    """Spin ``nodes`` and ``start()`` each object once its ``matched()`` has held for ``settle``
    s (a volatile reader drops samples of a writer it has not matched yet; the settle covers the
    other side's match). Objects start independently, so several nodes of one process can wait
    on each other's ``/sim/ready``. Returns the seconds until all started; raises
    ``TimeoutError`` naming what is still unmatched."""
    t0 = time.monotonic()
    since: dict[int, float] = {}
    started: set[int] = set()

    def cond() -> bool:
        now = time.monotonic()
        for i, o in enumerate(objs):
            if i in started:
                continue
            if o.matched():
                since.setdefault(i, now)
                if now - since[i] >= settle:
                    o.start()
                    started.add(i)
            else:
                since.pop(i, None)
        return len(started) == len(objs)

    if not wait_until(cond, nodes, timeout):
        waiting = "; ".join(
            w
            for i, o in enumerate(objs)
            if i not in started
            for w in getattr(o, "unmatched", lambda: [])()
        )
        raise TimeoutError(f"not matched within {timeout:g} s: {waiting or 'unknown'}")
    return time.monotonic() - t0


class StartupInterrupted(BaseException):
    """SIGINT/SIGTERM arrived while a node was still starting (loading, compiling, matching).
    A BaseException, like KeyboardInterrupt, so that no ``except Exception`` on the way (a
    parameter validator, a callback guard) turns the stop into an error."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def interruptible_startup() -> Iterator[None]:
    """While a node starts, SIGINT/SIGTERM raise :class:`StartupInterrupted` at once (a long
    construction such as compiling the solver, or a 30 s wait for peers, ends within a fraction
    of a second), instead of only setting the shutdown flag the running loop checks. The
    handlers in place before (the runtime's) are restored on exit. Main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_(signum: int, _frame: object) -> None:
        raise StartupInterrupted(signum)

    old = {sig: signal.signal(sig, raise_) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def warn_undeclared(node: Any, name: str) -> None:
    """One warning line per override given to this node alone that it never declared (ROS 2
    ignores those silently), with the closest declared names."""
    unknown: list[str] = getattr(node, "undeclared_overrides", lambda: [])()
    if not unknown:
        return
    known: list[str] = getattr(node, "list_parameter_names", lambda: [])()
    for key in unknown:
        close = difflib.get_close_matches(key, known, n=3, cutoff=0.6)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        node.get_logger().warning(
            f"{name}: unknown parameter {key!r} ignored (not declared by this node){hint}"
        )


def warn_stray_arguments(node: Any, name: str, args: Sequence[str]) -> None:
    """One warning line when the command line has arguments outside ``--ros-args … [--]``:
    the node takes none of its own, and ROS 2 would ignore them silently — typically
    ``-p name:=value`` written without ``--ros-args`` in front, which then sets nothing."""
    from ros2_runtime.arguments import parse_ros_args

    try:
        stray = parse_ros_args(list(args)).user_args[1:]
    except Exception:  # the runtime has refused these arguments already
        return
    if stray:
        hint = " (a parameter needs --ros-args before it)" if "-p" in stray else ""
        node.get_logger().warning(
            f"{name}: ignored {' '.join(stray)!r}: not ROS arguments, and the node takes none "
            f"of its own{hint}; e.g. `{name} --ros-args -p name:=value`"
        )


def wants_help(args: Sequence[str]) -> bool:
    """``-h``/``--help`` among the user arguments (before ``--ros-args``)."""
    for a in args[1:]:
        if a == "--ros-args":
            return False
        if a in ("-h", "--help"):
            return True
    return False


def run_node(
    name: str,
    factory: Callable[[Any], Any],
    argv: Sequence[str] | None = None,
    schema: Any = None,
    usage: str = "",
) -> int:
    """Run one node: ``factory(node)`` builds the node's object, which provides ``matched()``,
    ``unmatched()``, ``start()``, ``match_timeout``, and may set ``done``/``exit_code`` and
    provide ``close()``. Spins until ``done``, SIGINT or SIGTERM; exit code 0 on a clean end
    and on a stop by SIGINT/SIGTERM in any phase (one line, no traceback; a second signal while
    the node is stopping exits at once with 130). A start-up error is one line and exit 2.
    ``NODE --help`` prints ``usage`` and the ``schema``'s parameters (a
    :class:`ros2_runtime.schema.Schema`) and exits 0 without starting anything."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        if schema is None:
            print(f"usage: {name} [--ros-args ...]")
        else:
            print(schema.help(name, usage), end="")
        return 0
    obj = None
    try:
        rt.init(args)
    except Exception as exc:  # one clear line, not a traceback
        print(f"{name}: error: {exc}", file=sys.stderr, flush=True)
        return 2
    try:
        with interruptible_startup():
            try:
                node = rt.create_node(name, args=args)
                warn_stray_arguments(node, name, args)  # before loading: that may wait or fail
                obj = factory(node)
                prio = node.declare_parameter(
                    "sched_fifo_priority", 0, validators=[rt.in_range(0, 99)]
                ).value
                warn_undeclared(node, name)
                took = start_nodes([obj], [node], float(getattr(obj, "match_timeout", 30.0)))
            except StartupInterrupted:
                raise
            except Exception as exc:
                if not rt.ok():  # the runtime's own handler saw the signal first
                    raise StartupInterrupted(signal.SIGINT) from None
                print(f"{name}: error: {exc}", file=sys.stderr, flush=True)
                rt.shutdown()
                return 2
    except StartupInterrupted as exc:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the cleanup below is short; let it run
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print(f"{name}: stopped by {exc} during start-up", file=sys.stderr, flush=True)
        rt.shutdown()
        return 0
    if not rt.ok():  # a signal between the end of start-up and here
        print(f"{name}: stopped during start-up", file=sys.stderr, flush=True)
        rt.shutdown()
        return 0
    node.get_logger().info(f"matched and started after {took:.2f} s")
    tune_for_realtime(node, int(prio))
    running = getattr(obj, "on_running", None)
    if running is not None:
        running()
    try:
        try:
            rt.spin_until(lambda: bool(getattr(obj, "done", False)), [node])
        except KeyboardInterrupt:  # the runtime's handler raises it on a second signal
            pass
        close = getattr(obj, "close", None)
        if close is not None:
            close()
        flush(node)
    except KeyboardInterrupt:
        print(
            f"{name}: second signal while stopping: exiting without flushing",
            file=sys.stderr,
            flush=True,
        )
        os._exit(130)
    finally:
        rt.shutdown()
    return int(getattr(obj, "exit_code", 0))


def tune_for_realtime(node: Any, priority: int = 0) -> None:
    """Once a node runs: move everything allocated so far out of the garbage collector's way
    (``gc.freeze``: collections then only scan what the loop allocates), and, if ``priority`` >
    0, ask for SCHED_FIFO at that priority (as ros2_control does for its loop; needs root or
    CAP_SYS_NICE, logged and skipped otherwise). On Linux the thread's timer slack goes from
    the default 50 µs to 1 µs (``PR_SET_TIMERSLACK``): the kernel may otherwise wake a timed
    wait up to 50 µs late, which is a twentieth of a 1 kHz period on every deadline."""
    import gc
    import os

    gc.collect()
    gc.freeze()
    set_timer_slack(1_000)
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            node.get_logger().info(f"SCHED_FIFO priority {priority}")
        except (OSError, AttributeError) as exc:
            node.get_logger().warning(f"could not set SCHED_FIFO priority {priority}: {exc}")


def set_timer_slack(ns: int) -> bool:
    """The calling thread's timer slack [ns] (Linux ``prctl(PR_SET_TIMERSLACK)``); False where
    there is none (another OS, no libc)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl(29, int(ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def flush(node: Any, timeout: float = 5.0) -> bool:
    """Before a node goes away: wait until every matched reader has acknowledged what its
    reliable publishers wrote (so a recorder gets the last samples too). False on timeout."""
    deadline = time.monotonic() + timeout
    ok = True
    for pub in list(getattr(node, "publishers", [])):
        wait = getattr(pub, "wait_for_acknowledgments", None)
        if wait is not None and pub.qos.reliability is rt.ReliabilityPolicy.RELIABLE:
            ok &= bool(wait(max(0.0, deadline - time.monotonic())))
    return ok


def wait_until(cond: Callable[[], bool], nodes: Sequence[Any], timeout: float) -> bool:
    """Spin ``nodes`` until ``cond()`` or ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and (rt.backend_name() is None or rt.ok()):
        if cond():
            return True
        rt.spin_once(list(nodes), timeout_sec=0.02)
    return cond()
