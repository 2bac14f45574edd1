"""ROS 2 services on the Cyclone DDS backend, as rmw_cyclonedds_cpp (Jazzy) makes them.

A service ``/s`` is a request topic ``rq/sRequest`` (client writes, service reads) and a reply
topic ``rr/sReply`` (service writes, every client of ``/s`` reads). Each sample carries
rmw_cyclonedds's ``cdds_request_header_t {uint64 guid; int64 seq;}`` before the fields
(:mod:`ros2_runtime.msgs._srv`): ``guid`` is the instance handle of the client's request writer,
``seq`` a per-process request counter; the service copies the header into its reply and a
client keeps only replies whose ``guid`` is its own. Endpoint USER_DATA carries
``serviceid=…;`` / ``clientid=…;`` (the participant's GUID prefix + a counter); a reply is
sent once the client's reply reader is matched (``rmw_send_response`` blocks up to 100 ms
for that; here the reply is queued for up to 1 s without blocking the executor).
See ros2_runtime/README.md, "Services".
"""

import itertools
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from cyclonedds._clayer import ddspy_take
from cyclonedds.core import (
    DDSException,
    InstanceState,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader

from ..msgs._srv import RequestHeader, ServiceType
from ..qos import QoSProfile
from .qos import reader_qos, writer_qos

if TYPE_CHECKING:
    from .node import DdsNode

__all__ = ["Client", "Future", "Service", "request_topic", "reply_topic"]

_ANY_STATE = int(SampleState.Any | ViewState.Any | InstanceState.Any)
_TAKE_BATCH = 64
#: How long a reply waits for the client's reply reader [s]. rmw_send_response blocks for
#: at most 100 ms; a queued reply blocks nothing, so it may wait longer (loaded machines).
_CLIENT_MATCH_WAIT_S = 1.0
#: How often a node with undelivered replies wakes its executor to retry them [s].
REPLY_RETRY_S = 0.002
_POLL_S = 0.002
_SEQ = itertools.count(1)  # rmw_send_request's process-wide request counter
_SEQ_LOCK = threading.Lock()


def request_topic(service_name: str) -> str:
    """DDS topic of the requests of ``/name``: ``rq/nameRequest``."""
    return f"rq{service_name}Request"


def reply_topic(service_name: str) -> str:
    """DDS topic of the replies of ``/name``: ``rr/nameReply``."""
    return f"rr{service_name}Reply"


def csid_to_string(csid: bytes) -> str:
    """rmw_cyclonedds's csid_to_string: first byte 2 hex digits, the others unpadded."""
    return f"{csid[0]:02x}" + "".join(f".{b:x}" for b in csid[1:])


def _user_data_key(qos: Any, key: str) -> str | None:
    """``key=value;`` from an endpoint's USER_DATA, None if absent."""
    for policy in qos or ():
        if getattr(policy, "__scope__", "") == "Userdata":
            text = bytes(policy.data).decode("utf-8", "replace")
            for item in text.split(";"):
                k, sep, v = item.partition("=")
                if sep and k == key:
                    return v
    return None


class Future:
    """The pending result of :meth:`Client.call_async` (rclpy's ``Future`` API)."""

    def __init__(self) -> None:
        self._done = threading.Event()
        self._result: Any = None
        self._exception: BaseException | None = None
        self._cancelled = False
        self._callbacks: list[Callable[["Future"], None]] = []
        self._lock = threading.Lock()

    def done(self) -> bool:
        return self._done.is_set()

    def cancelled(self) -> bool:
        return self._cancelled

    def result(self) -> Any:
        """The response, or None while pending / when cancelled; raises a stored exception."""
        if self._exception is not None:
            raise self._exception
        return self._result

    def exception(self) -> BaseException | None:
        return self._exception

    def cancel(self) -> None:
        self._cancelled = True
        self._finish()

    def set_result(self, result: Any) -> None:
        self._result = result
        self._finish()

    def set_exception(self, exc: BaseException) -> None:
        self._exception = exc
        self._finish()

    def add_done_callback(self, callback: Callable[["Future"], None]) -> None:
        """Call ``callback(future)`` when done (at once if it already is)."""
        with self._lock:
            if not self._done.is_set():
                self._callbacks.append(callback)
                return
        callback(self)

    def wait(self, timeout_sec: float | None = None) -> bool:
        return self._done.wait(timeout_sec)

    def _finish(self) -> None:
        with self._lock:
            if self._done.is_set():
                return
            self._done.set()
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(self)


class _Endpoints:
    """The reader/writer pair of a service or client."""

    def __init__(self, node: "DdsNode", srv_type: ServiceType, name: str, qos: QoSProfile,
                 is_service: bool) -> None:  # fmt: skip
        if not isinstance(srv_type, ServiceType):
            raise TypeError(f"{srv_type!r} is not a service type (ros2_runtime.msgs.SERVICE_TYPES)")
        self.srv_type = srv_type
        self.srv_name = node.resolve_topic_name(name)
        self.qos = qos
        self._node = node
        ctx = node.context
        req = ctx.topic(request_topic(self.srv_name), srv_type.RequestWire)
        rep = ctx.topic(reply_topic(self.srv_name), srv_type.ResponseWire)
        self.csid = ctx.next_client_service_id()
        key = "serviceid" if is_service else "clientid"
        user_data = f"{key}={csid_to_string(self.csid)};".encode()
        sub_topic, pub_topic = (req, rep) if is_service else (rep, req)
        self._reader = DataReader(ctx.participant, sub_topic, reader_qos(qos, user_data))
        self._writer = DataWriter(ctx.participant, pub_topic, writer_qos(qos, user_data))
        self.reader_gid = self._reader.guid.bytes
        self.writer_gid = self._writer.guid.bytes
        self.condition = ReadCondition(self._reader, _ANY_STATE)
        ctx.attach(self.condition)
        wire = srv_type.RequestWire if is_service else srv_type.ResponseWire
        self._deserialize = wire.deserialize  # type: ignore[attr-defined]  # an IdlStruct
        self.malformed_count = 0

    def _take(self) -> list[tuple[Any, Any]]:
        ret = ddspy_take(self._reader._ref, _ANY_STATE, _TAKE_BATCH)
        if type(ret) is int:
            raise DDSException(ret, f"Occurred while taking data in {self._reader!r}")
        out = []
        for data, info in ret:
            if not info.valid_data:
                continue
            try:
                out.append((self._deserialize(data), info))
            except Exception as exc:  # a bad sample must not stop spin
                self.malformed_count += 1
                self._node.get_logger().error(
                    f"dropped a sample on service '{self.srv_name}' that does not decode"
                    f" ({len(data)} bytes): {type(exc).__name__}: {exc}",
                    throttle_duration_sec=1.0,
                    key=hash(("malformed", id(self))),
                )
        return out

    def _close(self) -> None:
        try:
            self._node.context.detach(self.condition)
        except Exception:  # the waitset is already gone at shutdown
            pass
        self.condition.__del__()
        self._reader.__del__()
        self._writer.__del__()


class Service(_Endpoints):
    """Answers requests with ``callback(request, response) -> response`` (rclpy's signature),
    from the node's executor. Obtain from :meth:`DdsNode.create_service`.

    A reply goes out once the requesting client's reply reader is matched (rmw's
    check_for_response_reader). rmw_send_response blocks up to 100 ms for that; here the
    reply waits in ``pending`` instead and is retried on the next executor rounds (the node
    wakes its executor every few ms meanwhile), so a node's timers never stall behind a
    client that is still being discovered. After ``reply_wait_s`` (1 s) the reply is
    dropped and logged (``dropped_replies``), as rmw drops it after its 100 ms.
    """

    def __init__(self, node: "DdsNode", srv_type: ServiceType, name: str,
                 callback: Callable[[Any, Any], Any], qos: QoSProfile) -> None:  # fmt: skip
        super().__init__(node, srv_type, name, qos, is_service=True)
        self.callback = callback
        self.reply_wait_s = _CLIENT_MATCH_WAIT_S
        self.dropped_replies = 0  # replies not sent: the client's reader never matched
        self.pending: list[tuple[float, int, Any]] = []  # (deadline, request writer, reply)

    def _serve(self) -> int:
        """Send the replies now deliverable, then take every waiting request, run the
        callback and send (or queue) its reply; returns how many requests were served."""
        if self.pending:
            self._flush()
        done = 0
        for wire, info in self._take():
            done += 1
            request = self.srv_type.request_from_wire(wire)
            try:
                response = self.callback(request, self.srv_type.Response())
            except Exception as exc:  # never take the node down
                self._node.get_logger().error(
                    f"exception in service callback of '{self.srv_name}': "
                    f"{type(exc).__name__}: {exc}",
                    throttle_duration_sec=1.0,
                    key=hash(("service", id(self))),
                )
                continue
            if not isinstance(response, self.srv_type.Response):
                self._node.get_logger().error(
                    f"service callback of '{self.srv_name}' returned {type(response).__name__},"
                    f" not {self.srv_type.Response.__qualname__}: no reply sent",
                    throttle_duration_sec=1.0,
                    key=hash(("service-type", id(self))),
                )
                continue
            reply = self.srv_type.response_to_wire(response, wire.cdds_request_header)
            self.pending.append(
                (time.monotonic() + self.reply_wait_s, info.publication_handle, reply)
            )
        if done:
            self._flush()
        return done

    def _flush(self) -> None:
        now = time.monotonic()
        keep = []
        for deadline, writer, reply in self.pending:
            state = self._client_state(writer)
            if state == "yes":
                self._writer.write(reply)
            elif state == "maybe" and now < deadline:
                keep.append((deadline, writer, reply))
            elif state == "maybe":
                self.dropped_replies += 1
                self._node.get_logger().warning(
                    f"service '{self.srv_name}': the client's reply reader did not match"
                    f" within {self.reply_wait_s} s; reply dropped (#{self.dropped_replies})",
                    throttle_duration_sec=1.0,
                    key=hash(("dropped", id(self))),
                )
            # "gone": the client went away, nobody to answer (rmw: RMW_RET_OK, no reply)
        self.pending = keep

    def _client_state(self, request_writer: int) -> str:
        """rmw's check_for_response_reader: "yes" once the reply reader of the client that
        wrote the request is matched (or that writer has no ``clientid``), "gone" if the
        writer is no longer matched, "maybe" while its reader is not (yet)."""
        try:
            endpoint = self._reader.get_matched_publication_data(request_writer)
        except Exception:  # no longer matched
            endpoint = None
        if endpoint is None:
            return "gone"
        clientid = _user_data_key(endpoint.qos, "clientid")
        if clientid is None:
            return "yes"  # rmw: "a client without a client id, assume all is well"
        for handle in self._writer.get_matched_subscriptions():
            try:
                reader = self._writer.get_matched_subscription_data(handle)
            except Exception:  # went away meanwhile
                continue
            if reader is not None and _user_data_key(reader.qos, "clientid") == clientid:
                return "yes"
        return "maybe"

    def destroy(self) -> None:
        self._node._remove_service(self)
        self._close()


class Client(_Endpoints):
    """Calls a service. Obtain from :meth:`DdsNode.create_client`.

    ``call_async`` returns a :class:`Future` completed by the node's executor (spin it, e.g.
    ``rt.spin_until(fut.done)``); ``call`` blocks on this client's own reader instead, so it
    works from another thread and from inside a callback; called from inside a callback, it
    also serves this process's own server of the service meanwhile (in that same thread), so
    calling a service of a node on the same executor does not deadlock.
    """

    def __init__(self, node: "DdsNode", srv_type: ServiceType, name: str,
                 qos: QoSProfile) -> None:  # fmt: skip
        super().__init__(node, srv_type, name, qos, is_service=False)
        # what rmw puts in header.guid: the request writer's instance handle (as uint64)
        self.guid = self._writer.get_instance_handle() & 0xFFFF_FFFF_FFFF_FFFF
        self._pending: dict[int, Future] = {}
        self._lock = threading.RLock()
        self._waitset: WaitSet | None = None

    def service_is_ready(self) -> bool:
        """A service's request reader and reply writer are both matched."""
        return (
            self._writer.get_publication_matched_status().current_count > 0
            and self._reader.get_subscription_matched_status().current_count > 0
        )

    def wait_for_service(self, timeout_sec: float | None = None) -> bool:
        """Block until :meth:`service_is_ready`; False after ``timeout_sec`` [s] (None:
        forever) or on shutdown."""
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        ctx = self._node.context
        while not self.service_is_ready():
            if not ctx.ok() or (deadline is not None and time.monotonic() >= deadline):
                return False
            time.sleep(_POLL_S)
        return True

    def call_async(self, request: Any) -> Future:
        """Send ``request``; the returned future gets the response."""
        if not isinstance(request, self.srv_type.Request):
            want, got = self.srv_type.Request.__qualname__, type(request).__name__
            raise TypeError(f"request must be {want}, not {got}")
        future = Future()
        with _SEQ_LOCK:
            seq = next(_SEQ)
        with self._lock:
            self._pending[seq] = future

        def forget_if_cancelled(f: Future, s: int = seq) -> None:
            if f.cancelled():
                self._forget(s)

        future.add_done_callback(forget_if_cancelled)
        self._writer.write(self.srv_type.request_to_wire(request, self.guid, seq))
        return future

    def call(self, request: Any, timeout_sec: float | None = None) -> Any:
        """Send ``request`` and wait for the response; None after ``timeout_sec`` [s] (as
        rclpy's ``Client.call``) or on shutdown. Waits on this client's reader, not on the
        executor."""
        future = self.call_async(request)
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        ctx = self._node.context
        while not future.done():
            if not ctx.ok():
                break
            left = 0.2 if deadline is None else min(0.2, deadline - time.monotonic())
            if left <= 0:
                break
            local = self._local_services() if ctx.callback_thread == threading.get_ident() else []
            if local:  # inside a callback: serve this process's own server of it meanwhile
                left = min(left, 0.002)
            self._own_waitset().wait(max(1, round(left * 1e9)))
            for service in local:
                service._serve()
            self._receive()
        if not future.done():
            future.cancel()
            return None
        return future.result()

    def _local_services(self) -> list[Service]:
        """Services of this name on this context's nodes (served by the blocked executor)."""
        return [
            s for n in list(self._node.context.nodes) for s in n.services
            if s.srv_name == self.srv_name
        ]  # fmt: skip

    def _own_waitset(self) -> WaitSet:
        if self._waitset is None:
            participant = self._node.context.participant
            self._waitset = WaitSet(participant)
            self._own_condition = ReadCondition(self._reader, _ANY_STATE)
            self._waitset.attach(self._own_condition)
        return self._waitset

    def _forget(self, seq: int) -> None:
        with self._lock:
            self._pending.pop(seq, None)

    def _receive(self) -> int:
        """Take the replies waiting; complete the futures of ours (others' are ignored)."""
        ready = []
        with self._lock:
            for wire, _info in self._take():
                header: RequestHeader = wire.cdds_request_header
                if header.guid != self.guid:
                    continue
                future = self._pending.pop(header.seq, None)
                if future is not None:
                    ready.append((future, self.srv_type.response_from_wire(wire)))
        for future, response in ready:
            try:
                future.set_result(response)
            except Exception as exc:  # a done callback must not stop spin
                self._node.get_logger().error(
                    f"exception in a done callback of '{self.srv_name}':"
                    f" {type(exc).__name__}: {exc}",
                    throttle_duration_sec=1.0,
                    key=hash(("done", id(self))),
                )
        return len(ready)

    def destroy(self) -> None:
        self._node._remove_client(self)
        if self._waitset is not None:
            try:
                self._waitset.detach(self._own_condition)
            except Exception:
                pass
            self._own_condition.__del__()
            self._waitset.__del__()
        self._close()
