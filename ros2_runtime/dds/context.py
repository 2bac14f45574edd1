"""One DDS participant per process context, as rmw_cyclonedds does since Foxy: every node of
the context shares it, and its ros_discovery_info sample lists them all."""

import ctypes
import os
import signal
import threading
from typing import TYPE_CHECKING, Any

from cyclonedds.core import GuardCondition, Policy, Qos, WaitSet
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.topic import Topic

from ..logging import Logger
from .config import (
    DiscoveryOptions,
    cyclone_config,
    discovery_options_from_env,
    domain_id_from_env,
)
from .graph import GraphPublisher, NodeEntities
from .intra import IntraProcess

if TYPE_CHECKING:
    from .node import DdsNode

__all__ = ["Context"]


def _raw_waitset_wait() -> Any:
    """``dds_waitset_wait`` as the cyclonedds binding declares it (its argument types set),
    called bare: the binding's wrapper costs more than the call itself, and an executor makes
    it once per pass."""
    fn = getattr(WaitSet._dll_handle, "dds_waitset_wait", None)
    if fn is None or not fn.argtypes:  # another binding layout: go through the wrapper
        return lambda ref, ptr, n, timeout: WaitSet._waitset_wait(None, ref, ptr, n, timeout)
    return fn


class Context:
    """The process-wide DDS state: domain, participant, waitset, graph publication, and the
    shutdown flag that SIGINT/SIGTERM set."""

    def __init__(
        self,
        domain_id: int | None = None,
        discovery: DiscoveryOptions | None = None,
        enclave: str = "/",
        global_args: list[str] | None = None,
        intra_process: bool = False,
    ) -> None:
        self.domain_id = domain_id_from_env() if domain_id is None else domain_id
        self.discovery = discovery_options_from_env() if discovery is None else discovery
        self.global_args = list(global_args or [])
        self.logger = Logger("ros2_runtime")
        for warning in self.discovery.warnings:
            self.logger.warning(warning)
        self.config = cyclone_config(self.discovery)
        # Explicit domain so that the generated XML applies before $CYCLONEDDS_URI.
        self._domain = Domain(self.domain_id, self.config or None)
        self.participant = DomainParticipant(
            self.domain_id, qos=Qos(Policy.Userdata(data=f"enclave={enclave};".encode()))
        )
        self.waitset = WaitSet(self.participant)
        self.guard = GuardCondition(self.participant)
        # attach argument (address cyclonedds' WaitSet.attach gives it) -> entity handle, and
        # the buffer dds_waitset_wait fills with the arguments of what triggered
        self._ready_args: dict[int, int] = {}
        self._ready_buf: Any = None
        self._ready_ptr: Any = None
        self._wait = _raw_waitset_wait()
        #: Subscriptions with in-process messages queued (dds/intra.py): the executor does not
        #: block while there are any.
        self.intra_ready: set[Any] = set()
        self._graph = GraphPublisher(self.participant)
        #: Deliver between the nodes of this context without DDS (dds/intra.py).
        self.intra_process = bool(intra_process)
        self.intra = IntraProcess()
        self._topics: dict[str, Topic] = {}
        self.nodes: list["DdsNode"] = []
        self._lock = threading.RLock()
        self.attach(self.guard)
        self._shutdown = threading.Event()
        self._closed = False
        self._old_handlers: dict[int, Any] = {}
        self._csid = 0
        #: Thread id of the executor running callbacks right now (None: none is).
        self.callback_thread: int | None = None

    # -- the waitset ------------------------------------------------------------------
    def attach(self, condition: Any) -> None:
        """Attach a read or guard condition to the executor's waitset."""
        with self._lock:
            self.waitset.attach(condition)
            self._index_attached()

    def detach(self, condition: Any) -> None:
        with self._lock:
            self.waitset.detach(condition)
            self._index_attached()

    def _index_attached(self) -> None:
        attached = self.waitset.attached
        self._ready_args = {ctypes.addressof(arg): int(ent._ref) for ent, arg in attached}
        self._ready_buf = (ctypes.c_void_p * max(16, len(attached)))()
        self._ready_ptr = ctypes.cast(self._ready_buf, ctypes.POINTER(ctypes.c_void_p))

    def wait_ready(self, timeout_ns: int) -> set[int]:
        """Block up to ``timeout_ns`` (0: just look) for an attached condition to trigger;
        the handles of every triggered one (``entity._ref``), so that an executor pass takes
        only from readers that hold samples instead of asking each of them."""
        ws = self.waitset
        buf = self._ready_buf
        n = len(buf)
        ret = self._wait(ws._ref, self._ready_ptr, n, timeout_ns)
        if ret < 0:
            from cyclonedds.core import DDSException

            raise DDSException(ret, f"Occurred while waiting in {ws!r}")
        if ret == 0:
            return set()
        if ret > n:  # more triggered than the buffer holds: report all (take from each)
            return set(self._ready_args.values())
        args = self._ready_args
        return {args.get(buf[i] or 0, 0) for i in range(ret)}

    # -- topics and graph -------------------------------------------------------------
    def topic(self, dds_name: str, msg_type: type) -> Topic:
        """One Topic entity per name (Cyclone allows one type per topic name)."""
        with self._lock:
            topic = self._topics.get(dds_name)
            if topic is None:
                topic = Topic(self.participant, dds_name, msg_type)
                self._topics[dds_name] = topic
            elif topic.data_type is not msg_type:
                message = (
                    f"topic {dds_name!r} already used with type {topic.data_type.__name__} "
                    f"in this process, not {msg_type.__name__}"
                )
                raise TypeError(message)
            return topic

    def next_client_service_id(self) -> bytes:
        """A 16-byte id for a service/client's USER_DATA, as rmw_cyclonedds's get_unique_csid:
        the participant's GUID prefix (12 bytes) + a big-endian counter."""
        with self._lock:
            self._csid += 1
            return self.participant.guid.bytes[:12] + self._csid.to_bytes(4, "big")

    def publish_graph(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._graph.publish(
                [
                    NodeEntities(n.get_namespace(), n.get_name(), n.reader_gids(), n.writer_gids())
                    for n in self.nodes
                ]
            )

    # -- shutdown ---------------------------------------------------------------------
    def ok(self) -> bool:
        return not self._shutdown.is_set()

    def request_shutdown(self) -> None:
        """Make every spin return (safe from a signal handler or another thread)."""
        self._shutdown.set()
        try:
            self.guard.set(True)
        except Exception:  # already deleted during shutdown
            pass

    def install_signal_handlers(self) -> None:
        """SIGINT/SIGTERM end the spin quietly (no KeyboardInterrupt traceback)."""
        if threading.current_thread() is not threading.main_thread():
            return

        def handler(signum: int, frame: object) -> None:
            if not self.ok():  # a second signal: something hangs, let the user out
                raise KeyboardInterrupt
            self.request_shutdown()

        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old_handlers[sig] = signal.signal(sig, handler)

    def restore_signal_handlers(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig, old in self._old_handlers.items():
            signal.signal(sig, old)
        self._old_handlers.clear()

    def close(self) -> None:
        """Destroy every node and the participant (with all its DDS entities)."""
        self.request_shutdown()
        with self._lock:
            if self._closed:
                return
            for node in list(self.nodes):
                node.destroy_node()
            self._closed = True
            self.restore_signal_handlers()
            for entity in (self.guard, self.waitset, *self._topics.values(), self.participant):
                entity.__del__()  # deletes the DDS entity now rather than at GC time
            self._topics.clear()
            self._domain.__del__()

    def __repr__(self) -> str:
        return (
            f"Context(domain_id={self.domain_id}, range={self.discovery.range.value}, "
            f"pid={os.getpid()})"
        )
