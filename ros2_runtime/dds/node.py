"""Node, Publisher, Subscription and Timer of the Cyclone DDS backend."""

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from typing import Any, Sequence

from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import (
    DDSException,
    InstanceState,
    Listener,
    ReadCondition,
    SampleState,
    ViewState,
)
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader

from ..arguments import RosArguments, parse_ros_args
from ..clock import Clock, ClockType, Duration, Time, TimerSchedule
from ..logging import Logger, set_level
from ..msgs import Time as TimeMsg
from ..msgs import ros_type_of
from ..names import (
    dds_topic_name,
    node_fqn,
    normalize_namespace,
    remap_topic_name,
    validate_node_name,
)
from ..params import (
    Parameter,
    ParameterStore,
    ParameterType,
    Validator,
    own_override_names,
    resolve_overrides,
)
from ..qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    as_profile,
    qos_profile_clock,
    qos_profile_rosout,
    qos_profile_services_default,
)
from . import fastcdr
from .context import Context
from .intra import IntraSampleInfo
from .qos import reader_qos, writer_qos
from .service import REPLY_RETRY_S, Client, Service
from .typehash import user_data_for

__all__ = ["DdsNode", "Publisher", "Subscription", "Timer"]

#: DDS QoS policy ids (DDS spec + Cyclone's DATA_REPRESENTATION) -> the names ROS logs.
_POLICY_NAMES = {
    2: "DURABILITY", 4: "DEADLINE", 8: "LIVELINESS", 11: "RELIABILITY", 13: "HISTORY",
    21: "LIFESPAN", 22: "DURABILITY_SERVICE", 24: "TYPE_CONSISTENCY",
    25: "INVALID_QOS_POLICY (data representation: XCDR2 vs XCDR1)",
}  # fmt: skip

_MATCH_POLL_S = 0.002
#: Extra wait after a writer-side match, for the reader to match the writer [s].
MATCH_SETTLE_S = 0.1
_TAKE_BATCH = 256
_ANY_STATE = int(SampleState.Any | ViewState.Any | InstanceState.Any)


def _policy_name(status: Any) -> str:
    name = getattr(status, "last_policy_name", None)  # an in-process match (dds/intra.py)
    if name is None:
        name = _POLICY_NAMES.get(status.last_policy_id, f"policy {status.last_policy_id}")
    return str(name)


def _wait_count(
    count: Callable[[], int], n: int, timeout: float | None, ctx: Context | None = None
) -> bool:
    """Poll ``count()`` until >= n; False on timeout [s] or when shutdown is requested."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while count() < n:
        if deadline is not None and time.monotonic() >= deadline:
            return False
        if ctx is not None and not ctx.ok():
            return False
        time.sleep(_MATCH_POLL_S)
    return True


def _drain(queue: deque[Any], out: list[Any]) -> list[Any]:
    """Move what ``queue`` holds to ``out``, oldest first; a message another thread appends
    meanwhile is either moved too or stays queued, never lost."""
    popleft = queue.popleft
    while queue:
        out.append(popleft())
    return out


class Publisher:
    """Writes messages of one type on one topic. Obtain from :meth:`DdsNode.create_publisher`."""

    def __init__(self, node: "DdsNode", msg_type: type, topic: str, qos: QoSProfile) -> None:
        self.msg_type = msg_type
        self.topic_name = node.resolve_topic_name(topic)
        self.qos = qos
        self.incompatible_qos_count = 0
        self._node = node
        ros_type = ros_type_of(msg_type)
        ctx = node.context
        self._ctx = ctx
        dds_topic = ctx.topic(dds_topic_name(self.topic_name), msg_type)
        # In-process delivery (dds/intra.py): the subscriptions of this topic in the context
        # that this publisher reaches, and (transient local) what it keeps for later ones.
        self.intra_targets: list[Subscription] = []
        self.intra_history: deque[Any] | None = None
        self._remote = 0  # readers matched over DDS (kept by the listener in intra mode)
        self._skip_unmatched = False
        hooks: dict[str, Any] = {"on_offered_incompatible_qos": self._on_incompatible}
        if ctx.intra_process:
            hooks["on_publication_matched"] = self._on_matched
        listener = Listener(**hooks)
        self._writer = DataWriter(
            ctx.participant,
            dds_topic,
            writer_qos(qos, user_data_for(ros_type), ignore_local=ctx.intra_process),
            listener,
        )
        self.gid = self._writer.guid.bytes
        self.handle = int(self._writer._ref)
        # Hand-written XCDR1 encoder (dds/fastcdr.py) when the type has one and the writer
        # is pinned to XCDR1 (it always is: dds/qos.py); None -> DataWriter.write.
        self._encode = (
            fastcdr.encoder_for(msg_type)
            if getattr(self._writer, "_use_version_2", None) is False
            else None
        )

        if ctx.intra_process:
            if qos.durability is DurabilityPolicy.TRANSIENT_LOCAL:
                self.intra_history = deque(maxlen=max(1, qos.depth))
            else:  # volatile: no reader elsewhere, nothing to serialise or send
                self._skip_unmatched = True
            ctx.intra.add_publisher(self)

    def _on_matched(self, writer: object, status: Any) -> None:
        self._remote = status.current_count

    def _on_incompatible(self, writer: object, status: Any) -> None:
        self.incompatible_qos_count = status.total_count
        policy = _policy_name(status)
        self._node.get_logger().warning(
            f"New subscription discovered on topic '{self.topic_name}', requesting incompatible"
            f" QoS. No messages will be sent to it. Last incompatible policy: {policy}",
            to_sink=False,  # a listener runs on a DDS thread: writing a sample could deadlock
        )

    def publish(self, msg: Any) -> None:
        """Serialize (XCDR1) and send ``msg``; never blocks on best-effort or KEEP_LAST.

        Hot types go through their hand-written encoder and the same C call
        ``DataWriter.write`` makes (bytes padded to 4); everything else, and any value the
        fast encoder refuses, through ``DataWriter.write`` (which raises its usual errors).
        """
        targets = self.intra_targets
        if targets or self.intra_history is not None:
            self._publish_intra(msg, targets)
            if self._skip_unmatched and not self._remote:
                return
        elif self._skip_unmatched and not self._remote:
            return
        encode = self._encode
        if encode is not None and type(msg) is self.msg_type:
            try:
                data = encode(msg)
            except Exception:  # let the generic path raise its own error
                data = None
            if data is not None:
                pad = -len(data) & 3
                if pad:
                    data += b"\0" * pad
                ret = ddspy_write(self._writer._ref, data)
                if ret < 0:
                    raise DDSException(ret, f"Occurred while writing sample in {self._writer!r}")
                return
        self._writer.write(msg)

    def _publish_intra(self, msg: Any, targets: list["Subscription"]) -> None:
        if self.intra_history is not None:
            self.intra_history.append(msg)
        if not targets:
            return
        info = IntraSampleInfo(time.time_ns(), self.handle)
        for sub in targets:
            sub.intra_push(msg, self, info)
        ctx = self._ctx
        if ctx.callback_thread != threading.get_ident():
            ctx.guard.set(True)  # the executor may be blocked in the waitset

    def serialize(self, msg: Any) -> bytes:
        """``msg`` as its writer puts it on the wire (XCDR1 with the encapsulation header)."""
        encode = self._encode
        if encode is not None and type(msg) is self.msg_type:
            try:
                data = encode(msg)
            except Exception:
                data = None
            if data is not None:
                return bytes(data)
        return bytes(msg.serialize())

    def get_subscription_count(self) -> int:
        """Subscriptions currently matched (compatible QoS, same type name), in the process
        (intra-process delivery) and over DDS."""
        return self._writer.get_publication_matched_status().current_count + len(self.intra_targets)

    def wait_for_subscribers(
        self, count: int = 1, timeout: float | None = 5.0, settle: float = MATCH_SETTLE_S
    ) -> bool:
        """Block until ``count`` subscriptions are matched; False after ``timeout`` [s].

        Call it before the first publish on volatile topics so start-up samples are not lost.
        Discovery is asymmetric: this writer may match a reader before that reader has
        matched the writer, and a volatile reader drops samples from a writer it does not
        know yet. So after the match this waits ``settle`` [s] more for the reader's side
        (on loopback it needs a few ms; ros2-wire.md measured 1 s against Fast DDS, where
        transient-local or the subscriber-side :meth:`Subscription.wait_for_publishers`
        plus an application handshake is the robust answer).
        """
        if not _wait_count(self.get_subscription_count, count, timeout, self._node.context):
            return False
        if settle > 0:
            time.sleep(settle)
        return True

    def wait_for_acknowledgments(self, timeout: float = 5.0) -> bool:
        """Reliable topics: block until every matched reader acknowledged what was written."""
        try:
            return bool(self._writer.wait_for_acks(round(timeout * 1e9)))
        except AttributeError:  # cyclonedds 11.0.1 raises this on timeout
            return False

    def destroy(self) -> None:
        self._node._remove_publisher(self)
        if self._ctx.intra_process:
            self._ctx.intra.remove_publisher(self)
        self._writer.__del__()


class RawSample:
    """A sample as it came off the wire (``raw=True`` subscriptions): ``data`` is the CDR
    payload with its 4-byte encapsulation header (what a rosbag2 bag stores), ``sample_info``
    the DDS sample info (``source_timestamp``, ``reception_timestamp`` [ns])."""

    __slots__ = ("data", "sample_info")

    def __init__(self, data: bytes, sample_info: Any) -> None:
        self.data = data
        self.sample_info = sample_info


class Subscription:
    """Calls ``callback(msg)`` from the executor for each message received (``callback(RawSample)``
    when created with ``raw=True``: no decoding at all)."""

    def __init__(
        self,
        node: "DdsNode",
        msg_type: type,
        topic: str,
        callback: Callable[[Any], None],
        qos: QoSProfile,
        raw: bool = False,
    ) -> None:
        self.raw = raw
        self.msg_type = msg_type
        self.topic_name = node.resolve_topic_name(topic)
        self.qos = qos
        self.callback = callback
        self._ctx = node.context
        self.incompatible_qos_count = 0
        self._node = node
        ros_type = ros_type_of(msg_type)
        ctx = node.context
        dds_topic = ctx.topic(dds_topic_name(self.topic_name), msg_type)
        # In-process delivery (dds/intra.py): the publishers that reach this subscription in
        # the context, and what they delivered, oldest first (the reader's history depth).
        self.intra_sources: list[Publisher] = []
        self.intra_queue: deque[Any] = deque(
            maxlen=None if qos.history is HistoryPolicy.KEEP_ALL else max(1, qos.depth)
        )
        # Take from DDS only once a writer elsewhere has matched (intra mode): until then no
        # sample can be there, and a take is a C call per subscription and executor pass.
        self._dds_idle = ctx.intra_process
        hooks: dict[str, Any] = {"on_requested_incompatible_qos": self._on_incompatible}
        if ctx.intra_process:
            hooks["on_subscription_matched"] = self._on_matched
        listener = Listener(**hooks)
        self._reader = DataReader(
            ctx.participant,
            dds_topic,
            reader_qos(qos, user_data_for(ros_type), ignore_local=ctx.intra_process),
            listener,
        )
        self.gid = self._reader.guid.bytes
        self.condition = ReadCondition(
            self._reader, SampleState.Any | ViewState.Any | InstanceState.Any
        )
        ctx.attach(self.condition)
        self._decode = fastcdr.decoder_for(msg_type)
        self._deserialize = msg_type.deserialize  # type: ignore[attr-defined]  # an IdlStruct
        self.malformed_count = 0  # samples neither decoder could decode (dropped)
        self.fallback_count = 0  # samples the fast decoder refused, decoded generically
        if ctx.intra_process:
            ctx.intra.add_subscription(self)

    def _on_matched(self, reader: object, status: Any) -> None:
        if status.current_count > 0:
            self._dds_idle = False  # from now on, always take (samples outlive their writer)

    def intra_push(self, msg: Any, pub: Publisher, info: IntraSampleInfo) -> None:
        """A message published in the process (raw subscriptions get its serialised bytes)."""
        if self.raw:
            self.intra_queue.append(RawSample(pub.serialize(msg), info))
        else:
            try:
                msg.sample_info = info
            except AttributeError:  # a type without a __dict__
                pass
            self.intra_queue.append(msg)
        self._ctx.intra_ready.add(self)

    def _on_incompatible(self, reader: object, status: Any) -> None:
        self.incompatible_qos_count = status.total_count
        policy = _policy_name(status)
        self._node.get_logger().warning(
            f"New publisher discovered on topic '{self.topic_name}', offering incompatible"
            f" QoS. No messages will be received from it. Last incompatible policy: {policy}",
            to_sink=False,  # a listener runs on a DDS thread: writing a sample could deadlock
        )

    def take(self) -> list[Any]:
        """Messages waiting (not yet delivered), oldest first; skips writer-gone markers.

        Takes the serialized samples (``ddspy_take``, what ``DataReader.take`` calls) and
        decodes them here: hot types with their hand-written decoder, falling back to the
        generic deserializer on bytes it does not accept; a sample neither can decode is
        dropped, counted (``malformed_count``) and logged (throttled) -- never raised.
        Each message carries ``sample_info`` as ``DataReader.take`` sets it.
        """
        queue = self.intra_queue
        if queue:
            self._ctx.intra_ready.discard(self)
        if self._dds_idle:
            if not queue:
                return []
            return _drain(queue, [])
        ret = ddspy_take(self._reader._ref, _ANY_STATE, _TAKE_BATCH)
        if type(ret) is int:
            raise DDSException(ret, f"Occurred while taking data in {self._reader!r}")
        decode = self._decode
        out = []
        for data, info in ret:
            if not info.valid_data:
                continue
            if self.raw:
                out.append(RawSample(data, info))
                continue
            msg = None
            if decode is not None:
                try:
                    msg = decode(data)
                except Exception:  # CdrError; anything else: generic decides
                    msg = None
                    self.fallback_count += 1
            if msg is None:
                try:
                    msg = self._deserialize(data)
                except Exception as exc:  # a bad sample must not stop spin
                    self._on_malformed(data, exc)
                    continue
            msg.sample_info = info
            out.append(msg)
        if queue:
            _drain(queue, out)
        return out

    def _on_malformed(self, data: bytes, exc: Exception) -> None:
        self.malformed_count += 1
        self._node.get_logger().error(
            f"dropped a sample on '{self.topic_name}' that does not decode as"
            f" {self.msg_type.__name__} ({len(data)} bytes; #{self.malformed_count}):"
            f" {type(exc).__name__}: {exc}",
            throttle_duration_sec=1.0,
            key=hash(("malformed", id(self))),
        )

    def get_publisher_count(self) -> int:
        """Publishers currently matched, in the process and over DDS."""
        return self._reader.get_subscription_matched_status().current_count + len(
            self.intra_sources
        )

    def wait_for_publishers(self, count: int = 1, timeout: float | None = 5.0) -> bool:
        """Block until ``count`` publishers are matched; False after ``timeout`` [s]."""
        return _wait_count(self.get_publisher_count, count, timeout, self._node.context)

    def destroy(self) -> None:
        self._node._remove_subscription(self)
        ctx = self._node.context
        if ctx.intra_process:
            ctx.intra.remove_subscription(self)
            ctx.intra_ready.discard(self)
        try:
            ctx.detach(self.condition)
        except Exception:  # the waitset is already gone at shutdown
            pass
        self.condition.__del__()
        self._reader.__del__()


#: A use_sim_time node with a sim-time timer looks at /clock at least this often [ns].
_SIM_POLL_NS = 10_000_000


class _SimRate:
    """Sim time per wall time, as /clock shows it: over a window of at least 20 ms of wall
    time (a new window every 200 ms); None until known, or when time stood still or jumped
    back. ``wall_ns(sim)``: the wall time until ``sim`` ns of sim time have passed, at most
    :data:`_SIM_POLL_NS`."""

    def __init__(self) -> None:
        self._anchor: tuple[int, int] | None = None
        self.rate: float | None = None

    def observe(self, wall_ns: int, sim_ns: int) -> None:
        a = self._anchor
        if a is None or sim_ns < a[1]:
            self._anchor, self.rate = (wall_ns, sim_ns), None
            return
        dw = wall_ns - a[0]
        if dw >= 20_000_000:
            self.rate = (sim_ns - a[1]) / dw
            if dw >= 200_000_000:
                self._anchor = (wall_ns, sim_ns)

    def wall_ns(self, sim_ns: int) -> int:
        r = self.rate
        if r is None or r <= 1e-6:
            return _SIM_POLL_NS
        return max(0, min(int(sim_ns / r), _SIM_POLL_NS))


class Timer:
    """Calls ``callback()`` every ``period_ns`` of the node's clock (sim time included)."""

    def __init__(self, clock: Clock, period_ns: int, callback: Callable[[], None]) -> None:
        self.clock = clock
        self.callback = callback
        self.schedule = TimerSchedule(period_ns, clock.now_ns())
        self.canceled = False

    @property
    def timer_period_ns(self) -> int:
        return self.schedule.period_ns

    def is_ready(self) -> bool:
        return not self.canceled and self.schedule.is_ready(self.clock.now_ns())

    def cancel(self) -> None:
        self.canceled = True

    def reset(self) -> None:
        self.canceled = False
        self.schedule.reset(self.clock.now_ns())


class _Guarded:
    """Runs a callback; an exception is logged (throttled per callback), never raised."""

    def __init__(self, logger: Logger) -> None:
        self.logger = logger
        self.errors = 0

    def __call__(self, what: str, fn: Callable[..., None], *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # a callback must never take the node down
            self.errors += 1
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            self.logger.error(
                f"exception in {what} (#{self.errors}): {tb}",
                throttle_duration_sec=1.0,
                key=id(fn),
            )


class DdsNode:
    """A ROS 2 node on the Cyclone DDS backend. Create with :func:`ros2_runtime.create_node`."""

    def __init__(
        self,
        context: Context,
        node_name: str,
        namespace: str = "",
        args: Sequence[str] | None = None,
        parameter_overrides: dict[str, Any] | None = None,
        enable_rosout: bool = True,
        start_parameter_services: bool = True,
    ) -> None:
        self.context = context
        ros_args: RosArguments = parse_ros_args(list(context.global_args) + list(args or []))
        self.ros_args = ros_args
        self._name = validate_node_name(ros_args.node_name(node_name))
        self._namespace = normalize_namespace(ros_args.namespace(node_name, namespace))
        self._remaps = tuple(ros_args.remaps)
        for logger_name, level in ros_args.log_levels.items():
            set_level(logger_name, level)
        overrides = resolve_overrides(ros_args.params, self.get_fully_qualified_name())
        overrides.update(parameter_overrides or {})
        self._params = ParameterStore(overrides)
        self._own_override_names = own_override_names(
            ros_args.params, self.get_fully_qualified_name()
        )
        ns = self._namespace.strip("/").replace("/", ".")
        self._logger = Logger(f"{ns}.{self._name}" if ns else self._name)
        self._guard = _Guarded(self._logger)
        self._clock = Clock(ClockType.ROS_TIME)
        self.publishers: list[Publisher] = []
        self.subscriptions: list[Subscription] = []
        self.timers: list[Timer] = []
        self.services: list[Service] = []
        self.clients: list[Client] = []
        self._destroyed = False
        context.nodes.append(self)
        self._clock_sub: Subscription | None = None
        self.parameter_services = None
        if start_parameter_services:
            from .param_services import ParameterServices

            # before the first declaration, which /parameter_events announces (as rclpy does)
            self.parameter_services = ParameterServices(self)
        if self.declare_parameter("use_sim_time", False).value:
            self._enable_sim_time()
        if enable_rosout:
            self._enable_rosout()
        context.publish_graph()

    # -- identity -------------------------------------------------------------------
    def get_name(self) -> str:
        return self._name

    def get_namespace(self) -> str:
        return self._namespace

    def get_fully_qualified_name(self) -> str:
        return node_fqn(self._name, self._namespace)

    def get_logger(self) -> Logger:
        return self._logger

    def get_clock(self) -> Clock:
        return self._clock

    def now(self) -> Time:
        return self._clock.now()

    def resolve_topic_name(self, topic: str) -> str:
        """Expanded + remapped name (``~/x`` -> ``/ns/node/x``); ``rt`` + it is the DDS topic."""
        return remap_topic_name(topic, self._name, self._namespace, self._remaps)

    # -- time -------------------------------------------------------------------------
    def _enable_sim_time(self) -> None:
        """Follow /clock, read lazily: its reader is not in the executor's waitset, so a
        /clock message wakes nobody (at 1 kHz that was a wake-up per millisecond in every
        use_sim_time node). The newest /clock is taken at the start of every executor pass and
        before the executor decides how long to sleep; it sleeps until the wall time at which
        the next sim-time timer is due by /clock's observed rate (:class:`_SimRate`), 10 ms at
        the most. So ``now()`` in a callback is the newest /clock at that pass (rclpy's is the
        last one its executor processed) and a sim-time timer fires at the first pass that
        sees /clock past its time."""
        from ..msgs import Clock as ClockMsg

        self._clock.enable_sim_time()
        clock = self._clock
        rate = self._sim_rate = _SimRate()

        def on_clock(msg: Any) -> None:
            ns = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)
            clock.set_sim_time(ns)
            rate.observe(time.monotonic_ns(), ns)

        sub = self.create_subscription(ClockMsg, "/clock", on_clock, qos_profile_clock)
        self._clock_sub = sub
        try:
            self.context.detach(sub.condition)
        except Exception:  # a waitset without it: the reader stays attached (eager)
            pass

    def _refresh_sim_time(self) -> None:
        """Take the /clock messages waiting (sim time: the newest)."""
        sub = self._clock_sub
        if sub is not None:
            for msg in sub.take():
                self._guard("/clock", sub.callback, msg)

    def _enable_rosout(self) -> None:
        """Publish every shown log line on /rosout (rcl_interfaces/Log), as rcl does."""
        from ..msgs import Log

        pub = self.create_publisher(Log, "/rosout", qos_profile_rosout)

        def sink(level: int, name: str, message: str, stamp_ns: int) -> None:
            sec, nsec = divmod(stamp_ns, 1_000_000_000)
            pub.publish(
                Log(stamp=TimeMsg(sec=sec, nanosec=nsec), level=level, name=name, msg=message)
            )

        self._logger.sink = sink

    # -- parameters -------------------------------------------------------------------
    def declare_parameter(
        self,
        name: str,
        value: Any = None,
        *,
        type_: ParameterType | None = None,
        read_only: bool = False,
        validators: Sequence[Validator] = (),
        description: str = "",
    ) -> Parameter:
        """Declare a typed parameter; an override from ``--ros-args`` replaces ``value``.

        Raises:
            ParameterTypeError: the override is of another type (names parameter and type).
            ParameterValueError: a validator rejects the value.
        """
        return self._params.declare(
            name,
            value,
            type_=type_,
            read_only=read_only,
            validators=tuple(validators),
            description=description,
        )

    def add_on_set_parameters_callback(self, callback: Callable[[list[Parameter]], Any]) -> None:
        """Vet every later set (and declaration) before it is applied, as rclpy's hook:
        ``callback(params)`` gets the new values (all parameters of one request at once) and
        returns a SetParametersResult (``get_message_type("rcl_interfaces/msg/
        SetParametersResult")``); ``successful=False`` rejects the set with its ``reason``,
        nothing changes. Runs in the executor thread, between two callbacks of the node."""
        self._params.add_on_set_callback(callback)

    def remove_on_set_parameters_callback(self, callback: Callable[[list[Parameter]], Any]) -> None:
        self._params.remove_on_set_callback(callback)

    def add_post_set_parameters_callback(self, callback: Callable[[list[Parameter]], None]) -> None:
        """``callback(params)`` after a set was applied (the values as now stored): where a
        node applies new gains, in the executor thread, so between two of its timer ticks."""
        self._params.add_post_set_callback(callback)

    def remove_post_set_parameters_callback(
        self, callback: Callable[[list[Parameter]], None]
    ) -> None:
        self._params.remove_post_set_callback(callback)

    @property
    def parameter_store(self) -> ParameterStore:
        return self._params

    def undeclared_overrides(self) -> list[str]:
        """Names given to this node alone (its own params-file section, ``-p node:name:=``)
        that it has not declared: ROS 2 ignores them, so they are most likely typos."""
        return sorted(n for n in self._own_override_names if not self._params.has(n))

    def list_parameter_names(self) -> list[str]:
        return self._params.names()

    def get_parameter(self, name: str) -> Parameter:
        return self._params.get(name)

    def set_parameter(self, name: str, value: Any) -> Parameter:
        return self._params.set(name, value)

    def has_parameter(self, name: str) -> bool:
        return self._params.has(name)

    # -- endpoints --------------------------------------------------------------------
    def create_publisher(self, msg_type: type, topic: str, qos: QoSProfile | int) -> Publisher:
        pub = Publisher(self, msg_type, topic, as_profile(qos))
        self.publishers.append(pub)
        self.context.publish_graph()
        return pub

    def create_subscription(
        self,
        msg_type: type,
        topic: str,
        callback: Callable[[Any], None],
        qos: QoSProfile | int,
        *,
        raw: bool = False,
    ) -> Subscription:
        sub = Subscription(self, msg_type, topic, callback, as_profile(qos), raw=raw)
        self.subscriptions.append(sub)
        self.context.publish_graph()
        self.context.guard.set(True)  # let a blocked spin pick up the new condition
        return sub

    def create_timer(self, timer_period_sec: float, callback: Callable[[], None]) -> Timer:
        """A timer on this node's clock: wall time, or ``/clock`` when use_sim_time is true."""
        timer = Timer(self._clock, Duration.from_seconds(timer_period_sec).nanoseconds, callback)
        self.timers.append(timer)
        self.context.guard.set(True)
        return timer

    def create_service(
        self,
        srv_type: Any,
        srv_name: str,
        callback: Callable[[Any, Any], Any],
        qos: QoSProfile | int = qos_profile_services_default,
    ) -> Service:
        """Serve ``srv_type`` (a :class:`~ros2_runtime.msgs.ServiceType`) on ``srv_name``
        (expanded and remapped like a topic); ``callback(request, response)`` fills and
        returns the response, from the executor."""
        service = Service(self, srv_type, srv_name, callback, as_profile(qos))
        self.services.append(service)
        self.context.publish_graph()
        self.context.guard.set(True)
        return service

    def create_client(
        self, srv_type: Any, srv_name: str, qos: QoSProfile | int = qos_profile_services_default
    ) -> Client:
        """A client of ``srv_name``: ``wait_for_service(timeout_sec)``, ``call(request,
        timeout_sec)`` (blocking) and ``call_async(request)`` (a future the executor
        completes)."""
        client = Client(self, srv_type, srv_name, as_profile(qos))
        self.clients.append(client)
        self.context.publish_graph()
        self.context.guard.set(True)
        return client

    def destroy_service(self, service: Service) -> None:
        service.destroy()

    def destroy_client(self, client: Client) -> None:
        client.destroy()

    def _remove_service(self, service: Service) -> None:
        if service in self.services:
            self.services.remove(service)
            self.context.publish_graph()

    def _remove_client(self, client: Client) -> None:
        if client in self.clients:
            self.clients.remove(client)
            self.context.publish_graph()

    def destroy_timer(self, timer: Timer) -> None:
        timer.cancel()
        if timer in self.timers:
            self.timers.remove(timer)

    def _remove_publisher(self, pub: Publisher) -> None:
        if pub in self.publishers:
            self.publishers.remove(pub)
            self.context.publish_graph()

    def _remove_subscription(self, sub: Subscription) -> None:
        if sub in self.subscriptions:
            self.subscriptions.remove(sub)
            self.context.publish_graph()

    def reader_gids(self) -> list[bytes]:
        """Subscriptions, then service request readers and client reply readers (rmw's
        add_service_graph / add_client_graph list them with the node's readers)."""
        return (
            [s.gid for s in self.subscriptions]
            + [s.reader_gid for s in self.services]
            + [c.reader_gid for c in self.clients]
        )

    def writer_gids(self) -> list[bytes]:
        """Publishers, then service reply writers and client request writers."""
        return (
            [p.gid for p in self.publishers]
            + [s.writer_gid for s in self.services]
            + [c.writer_gid for c in self.clients]
        )

    # -- executor hooks ---------------------------------------------------------------
    def _execute_ready(self, ready: set[int] | None = None) -> int:
        """Deliver every waiting message and fire every due timer; returns how many.
        ``ready``: the handles of the read conditions that triggered (the executor's waitset);
        readers not among them are not asked (None: ask every reader)."""
        done = 0
        guard = self._guard
        self._refresh_sim_time()
        for sub in list(self.subscriptions):
            if ready is not None and not sub.intra_queue and sub.condition._ref not in ready:
                continue
            for msg in sub.take():
                guard(f"subscription callback of '{sub.topic_name}'", sub.callback, msg)
                done += 1
        for service in list(self.services):
            if ready is None or service.pending or service.condition._ref in ready:
                done += service._serve()
        for client in list(self.clients):
            if ready is None or client.condition._ref in ready:
                done += client._receive()
        for timer in list(self.timers):
            if timer.is_ready():
                timer.schedule.call(timer.clock.now_ns())
                guard("timer callback", timer.callback)
                done += 1
        return done

    def _next_wall_deadline_ns(self) -> int | None:
        """Time [ns] until the earliest wall-clock timer is due, 0 if a sim-time timer is due
        now (its time came with a /clock message already taken); None if no timer will be due
        before new data. Replies waiting for their client's reader to match count as due every
        few ms."""
        best = None
        if any(s.pending for s in self.services):
            best = round(REPLY_RETRY_S * 1e9)
        refreshed = False
        for timer in self.timers:
            if timer.canceled:
                continue
            if not timer.clock.uses_wall_time():
                if not refreshed:
                    self._refresh_sim_time()
                    refreshed = True
                if timer.is_ready():
                    return 0
                left_sim = timer.schedule.time_until_ns(timer.clock.now_ns())
                left = self._sim_rate.wall_ns(left_sim) if self._clock_sub else _SIM_POLL_NS
            else:
                left = timer.schedule.time_until_ns(timer.clock.now_ns())
            best = left if best is None else min(best, left)
        return best

    def destroy_node(self) -> None:
        if self._destroyed:
            return
        self._destroyed = True
        self._logger.sink = None
        for sub in list(self.subscriptions):
            sub.destroy()
        for pub in list(self.publishers):
            pub.destroy()
        endpoints: list[Service | Client] = [*self.services, *self.clients]
        for endpoint in endpoints:
            endpoint.destroy()
        self.timers.clear()
        if self in self.context.nodes:
            self.context.nodes.remove(self)
        self.context.publish_graph()
