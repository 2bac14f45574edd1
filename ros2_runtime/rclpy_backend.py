"""The rclpy backend: the same node interface on a real ROS 2 Jazzy install (rclpy 7.1.3).

Adapters over rclpy's Python API (rclpy.init/create_node, SingleThreadedExecutor,
Node.create_publisher, create_subscription, create_timer, declare_parameter, get_clock,
get_logger). Messages are the ROS packages' own classes (:func:`message_type`). rclpy parses
``--ros-args`` itself. What the adapters rely on, from rclpy 7.1.3's source:

- ``rclpy.init(context=<own Context>)`` installs no signal handlers (rclpy/__init__.py:83-93:
  SignalHandlerOptions.NO unless the context is the default one), so the runtime installs its
  own: SIGINT/SIGTERM set a shutdown flag that every spin checks, as on the dds backend.
- ``declare_parameter(name, value)`` infers the type from the value (node.py:500-511,
  parameter.py:55-89): ``[]`` is BYTE_ARRAY, so a typed empty default is declared type-only
  (``Parameter.Type.X``, node.py:492-498); a type-only declaration without an
  override is NOT_SET (node.py:531-532) and ``get_parameter`` then raises
  ParameterUninitializedException (node.py:665-690): both come back here with the declared
  type and the value None (or the typed empty default), as the dds store gives them.
- An override of another type raises InvalidParameterTypeException (node.py:582-586); rclpy's
  parameter exceptions (exceptions.py:79-150) are mapped to ParameterTypeError /
  ParameterValueError / ParameterAlreadyDeclaredError / ParameterNotDeclaredError with the
  dds backend's messages; ``set_parameters`` reports failures only in its
  SetParametersResult list (node.py:746-800), which is checked.
- An Executor creates a GuardCondition on its context (executors.py:186-199), which fails
  once the context is shut down; ``wait_for_ready_callbacks`` raises
  ExternalShutdownException when the context is no longer ok (executors.py:686-689). One
  executor is kept per runtime and reused; calls after shutdown return quietly.
- The logger throttles per call site (impl/rcutils_logger.py:54-66 CallerId, :301-310): the
  callback guard throttles per callback itself instead.
- ``Publisher.publish`` raises TypeError for a message of another class (publisher.py:60-74);
  ``Publisher.wait_for_all_acked`` (publisher.py:111) is what ``flush`` waits on.

Not exercised on these machines (no ROS 2 install): tested against a stand-in that reproduces
the behaviour above (tests/runtime/test_rclpy_backend.py).
"""

import importlib
import re
import signal
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from .clock import Time
from .errors import (
    ParameterAlreadyDeclaredError,
    ParameterNotDeclaredError,
    ParameterTypeError,
    ParameterValueError,
)
from .params import Parameter, ParameterType, Validator, type_of
from .qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
    as_profile,
)

__all__ = ["RclpyRuntime", "message_type", "to_rclpy_qos"]

#: Longest a spin waits in rclpy before it looks at the shutdown flag again [s]: a Python
#: signal handler runs only once the wait returns to the interpreter.
SPIN_POLL_S = 0.1
#: Shortest interval between two error lines of one callback [s].
CALLBACK_ERROR_THROTTLE_S = 1.0


def message_type(ros_type: str) -> type:
    """``"sensor_msgs/msg/JointState"`` -> ``sensor_msgs.msg.JointState``."""
    pkg, kind, name = ros_type.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def to_rclpy_qos(profile: QoSProfile) -> Any:
    from rclpy import qos as q
    from rclpy.duration import Duration as RclDuration

    kwargs: dict[str, Any] = {
        "history": {
            HistoryPolicy.KEEP_LAST: q.HistoryPolicy.KEEP_LAST,
            HistoryPolicy.KEEP_ALL: q.HistoryPolicy.KEEP_ALL,
            HistoryPolicy.SYSTEM_DEFAULT: q.HistoryPolicy.SYSTEM_DEFAULT,
        }[profile.history],
        "depth": profile.depth,
        "reliability": {
            ReliabilityPolicy.RELIABLE: q.ReliabilityPolicy.RELIABLE,
            ReliabilityPolicy.BEST_EFFORT: q.ReliabilityPolicy.BEST_EFFORT,
            ReliabilityPolicy.SYSTEM_DEFAULT: q.ReliabilityPolicy.SYSTEM_DEFAULT,
        }[profile.reliability],
        "durability": {
            DurabilityPolicy.VOLATILE: q.DurabilityPolicy.VOLATILE,
            DurabilityPolicy.TRANSIENT_LOCAL: q.DurabilityPolicy.TRANSIENT_LOCAL,
            DurabilityPolicy.SYSTEM_DEFAULT: q.DurabilityPolicy.SYSTEM_DEFAULT,
        }[profile.durability],
        "liveliness": {
            LivelinessPolicy.AUTOMATIC: q.LivelinessPolicy.AUTOMATIC,
            LivelinessPolicy.MANUAL_BY_TOPIC: q.LivelinessPolicy.MANUAL_BY_TOPIC,
            LivelinessPolicy.SYSTEM_DEFAULT: q.LivelinessPolicy.SYSTEM_DEFAULT,
        }[profile.liveliness],
    }
    if profile.deadline_ns:
        kwargs["deadline"] = RclDuration(nanoseconds=profile.deadline_ns)
    if profile.lifespan_ns:
        kwargs["lifespan"] = RclDuration(nanoseconds=profile.lifespan_ns)
    if profile.liveliness_lease_duration_ns:
        kwargs["liveliness_lease_duration"] = RclDuration(
            nanoseconds=profile.liveliness_lease_duration_ns
        )
    return q.QoSProfile(**kwargs)


def _wait(count: Callable[[], int], n: int, timeout: float | None) -> bool:
    deadline = None if timeout is None else time.monotonic() + timeout
    while count() < n:
        if deadline is not None and time.monotonic() >= deadline:
            return False
        time.sleep(0.002)
    return True


def _guarded(logger: Any, what: str, fn: Callable[..., None]) -> Callable[..., None]:
    """``fn`` that logs an exception instead of raising it, at most one line per
    CALLBACK_ERROR_THROTTLE_S for this callback (rclpy's own throttle is per call site, which
    would be this one line for every callback)."""
    last = [-float("inf")]

    def call(*args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # never take the node down
            now = time.monotonic()
            if now - last[0] >= CALLBACK_ERROR_THROTTLE_S:
                last[0] = now
                logger.error(f"exception in {what}: {exc!r}")

    return call


def _plain(value: Any) -> Any:
    """numpy arrays, tuples and array.array (rclpy's array values) as lists."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, tuple):
        value = list(value)
    return value


class _Publisher:
    def __init__(self, pub: Any, profile: QoSProfile) -> None:
        self._pub = pub
        self.qos = profile
        self.topic_name = pub.topic_name
        self.publish = pub.publish  # rclpy type-checks the message (TypeError)

    def get_subscription_count(self) -> int:
        return int(self._pub.get_subscription_count())

    def wait_for_subscribers(self, count: int = 1, timeout: float | None = 5.0) -> bool:
        return _wait(self.get_subscription_count, count, timeout)

    def wait_for_acknowledgments(self, timeout: float = 5.0) -> bool:
        """Reliable topics: block until every matched reader acknowledged what was written
        (rclpy ``Publisher.wait_for_all_acked``; immediately True when best effort)."""
        from rclpy.duration import Duration as RclDuration

        return bool(self._pub.wait_for_all_acked(RclDuration(nanoseconds=round(timeout * 1e9))))


class _Subscription:
    """rclpy has no matched-publisher count on a subscription; the publishers discovered on
    the topic (``Node.get_publishers_info_by_topic``) whose QoS rclpy's
    ``qos_check_compatible`` does not call an ERROR against this subscription's stand in."""

    def __init__(self, sub: Any, node: Any, rclpy_qos: Any) -> None:
        self._sub = sub
        self._node = node
        self._qos = rclpy_qos
        self.topic_name = sub.topic_name

    def get_publisher_count(self) -> int:
        from rclpy.qos import qos_check_compatible

        count = 0
        for info in self._node.get_publishers_info_by_topic(self.topic_name):
            compatibility, _reason = qos_check_compatible(info.qos_profile, self._qos)
            count += getattr(compatibility, "name", str(compatibility)) != "ERROR"
        return count

    def wait_for_publishers(self, count: int = 1, timeout: float | None = 5.0) -> bool:
        return _wait(self.get_publisher_count, count, timeout)


class _Clock:
    def __init__(self, clock: Any) -> None:
        self._clock = clock

    def now_ns(self) -> int:
        return int(self._clock.now().nanoseconds)

    def now(self) -> Time:
        return Time(self.now_ns())


def _invalid_reason(exc: Exception, name: str) -> str:
    """The reason in rclpy's InvalidParameterValueException text ("Invalid parameter value
    (V) for parameter. Reason: R: NAME")."""
    match = re.search(r"Reason: (.*): " + re.escape(name) + r"\Z", str(exc), re.DOTALL)
    return match.group(1) if match else str(exc)


class RclpyNode:
    """Our node interface over an ``rclpy.node.Node`` (``.rclpy_node``)."""

    def __init__(self, node: Any) -> None:
        self.rclpy_node = node
        self._logger = node.get_logger()
        self.publishers: list[_Publisher] = []
        self._types: dict[str, ParameterType] = {}
        self._validators: dict[str, tuple[Validator, ...]] = {}
        self._defaults: dict[str, Any] = {}  # typed empty defaults rclpy holds as NOT_SET

    def get_name(self) -> str:
        return str(self.rclpy_node.get_name())

    def get_namespace(self) -> str:
        return str(self.rclpy_node.get_namespace())

    def get_fully_qualified_name(self) -> str:
        return str(self.rclpy_node.get_fully_qualified_name())

    def get_logger(self) -> Any:
        return self._logger

    def get_clock(self) -> _Clock:
        return _Clock(self.rclpy_node.get_clock())

    def now(self) -> Time:
        return self.get_clock().now()

    def resolve_topic_name(self, topic: str) -> str:
        return str(self.rclpy_node.resolve_topic_name(topic))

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
        """Declare a typed parameter, as the dds backend does: the type is ``type_`` or the
        default's; an override of another type is a ParameterTypeError.

        Raises:
            ParameterAlreadyDeclaredError, ParameterTypeError, ParameterValueError.
        """
        from rcl_interfaces.msg import ParameterDescriptor
        from rclpy.exceptions import (
            InvalidParameterTypeException,
            InvalidParameterValueException,
            ParameterAlreadyDeclaredException,
        )
        from rclpy.parameter import Parameter as RclParameter

        value = _plain(value)
        if type_ is None:
            if value is None:
                message = f"parameter '{name}': give a default value or type_= to declare it"
                raise ParameterValueError(name, message)
            try:
                type_ = type_of(value)
            except TypeError as exc:
                raise ParameterValueError(name, f"parameter '{name}': {exc}") from exc
        elif value == [] and not type_.name.endswith("_ARRAY"):
            raise ParameterTypeError(name, type_.name, "empty array", value)
        elif value is not None and value != []:
            try:
                got = type_of(value)
            except TypeError:
                raise ParameterTypeError(name, type_.name, type(value).__name__, value) from None
            if got is not type_:
                raise ParameterTypeError(name, type_.name, got.name, value)
        if type_ is ParameterType.NOT_SET:
            raise ParameterValueError(name, f"parameter '{name}': NOT_SET is no parameter type")
        rcl_type = RclParameter.Type(type_.value)
        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        # A list default ([] in particular, which rclpy would type BYTE_ARRAY) and no default
        # at all are declared by type; a scalar or non-empty list default by value.
        by_type = value is None or value == []
        try:
            param = self.rclpy_node.declare_parameter(
                name, rcl_type if by_type else value, descriptor
            )
        except ParameterAlreadyDeclaredException:
            raise ParameterAlreadyDeclaredError(
                name, f"parameter '{name}' is already declared"
            ) from None
        except InvalidParameterTypeException:
            got_value = _plain(self._override(name))
            try:
                got_name = type_of(got_value).name
            except TypeError:
                got_name = "empty array" if got_value == [] else type(got_value).__name__
            raise ParameterTypeError(name, type_.name, got_name, got_value) from None
        except InvalidParameterValueException as exc:
            why = _invalid_reason(exc, name)
            raise ParameterValueError(name, f"parameter '{name}': {why}") from None
        self._types[name] = type_
        self._validators[name] = tuple(validators)
        current = _plain(param.value)
        if current is None and value is not None:
            # The typed empty default and no override: rclpy keeps the parameter NOT_SET (a
            # set would be refused for a read-only one); this node reports the default.
            self._defaults[name] = value
            current = value
        for validator in validators:
            reason = validator(current) if current is not None else None
            if reason is not None:
                raise ParameterValueError(name, f"parameter '{name}' {reason}")
        return Parameter(name, current, type_)

    def _override(self, name: str) -> Any:
        """The override rclpy holds for ``name`` (Node._parameter_overrides, node.py:519)."""
        overrides = getattr(self.rclpy_node, "_parameter_overrides", {}) or {}
        param = overrides.get(name)
        return None if param is None else param.value

    def get_parameter(self, name: str) -> Parameter:
        """The parameter with its declared type; value None when declared by type only and
        not set (where rclpy raises ParameterUninitializedException).

        Raises:
            ParameterNotDeclaredError.
        """
        from rclpy.exceptions import ParameterNotDeclaredException, ParameterUninitializedException

        try:
            param = self.rclpy_node.get_parameter(name)
        except ParameterUninitializedException:
            return Parameter(name, self._defaults.get(name), self._types[name])
        except ParameterNotDeclaredException:
            raise ParameterNotDeclaredError(name, f"parameter '{name}' is not declared") from None
        type_ = self._types.get(name) or ParameterType(param.type_.value)
        return Parameter(name, _plain(param.value), type_)

    def has_parameter(self, name: str) -> bool:
        return bool(self.rclpy_node.has_parameter(name))

    def set_parameter(self, name: str, value: Any) -> Parameter:
        """Set one parameter (declared type and validators checked first, as the dds store).

        Raises:
            ParameterNotDeclaredError, ParameterTypeError, ParameterValueError (read-only, a
            validator, or an on-set callback rejected it).
        """
        if not self.has_parameter(name):
            raise ParameterNotDeclaredError(name, f"parameter '{name}' is not declared")
        value = _plain(value)
        expected = self._types.get(name)
        if expected is not None and not (value == [] and expected.name.endswith("_ARRAY")):
            try:
                got = type_of(value)
            except TypeError:
                raise ParameterTypeError(name, expected.name, type(value).__name__, value) from None
            if got is not expected:
                raise ParameterTypeError(name, expected.name, got.name, value)
        for validator in self._validators.get(name, ()):
            reason = validator(value)
            if reason is not None:
                raise ParameterValueError(name, f"parameter '{name}' {reason}")
        self._set(name, value)
        return self.get_parameter(name)

    def _set(self, name: str, value: Any) -> None:
        """``Node.set_parameters`` with the declared type, its SetParametersResult checked."""
        from rclpy.exceptions import ParameterNotDeclaredException
        from rclpy.parameter import Parameter as RclParameter

        type_ = self._types[name]
        try:
            param = RclParameter(name, RclParameter.Type(type_.value), value)
            (result,) = self.rclpy_node.set_parameters([param])
        except ParameterNotDeclaredException:
            raise ParameterNotDeclaredError(name, f"parameter '{name}' is not declared") from None
        except (TypeError, ValueError) as exc:  # Parameter(): type and value do not agree
            raise ParameterTypeError(name, type_.name, type(value).__name__, value) from exc
        if not result.successful:
            reason = str(result.reason)
            if reason.startswith("Trying to set a read-only parameter"):
                raise ParameterValueError(name, f"parameter '{name}' is read-only")
            raise ParameterValueError(name, f"parameter '{name}': {reason}")

    def list_parameter_names(self) -> list[str]:
        return sorted(self._types)

    def add_on_set_parameters_callback(self, callback: Callable[[list[Any]], Any]) -> None:
        self.rclpy_node.add_on_set_parameters_callback(callback)

    def add_post_set_parameters_callback(self, callback: Callable[[list[Any]], None]) -> None:
        self.rclpy_node.add_post_set_parameters_callback(callback)

    # -- endpoints --------------------------------------------------------------------
    def create_publisher(self, msg_type: type, topic: str, qos: QoSProfile | int) -> _Publisher:
        profile = as_profile(qos)
        pub = _Publisher(
            self.rclpy_node.create_publisher(msg_type, topic, to_rclpy_qos(profile)), profile
        )
        self.publishers.append(pub)
        return pub

    def create_subscription(
        self,
        msg_type: type,
        topic: str,
        callback: Callable[[Any], None],
        qos: QoSProfile | int,
        *,
        raw: bool = False,
    ) -> _Subscription:
        """``raw``: rclpy hands the callback the serialized message (bytes, CDR with its
        encapsulation header) instead of a message object."""
        wrapped = _guarded(self._logger, f"subscription callback of '{topic}'", callback)
        rclpy_qos = to_rclpy_qos(as_profile(qos))
        kwargs = {"raw": True} if raw else {}
        sub = self.rclpy_node.create_subscription(msg_type, topic, wrapped, rclpy_qos, **kwargs)
        return _Subscription(sub, self.rclpy_node, rclpy_qos)

    def create_timer(self, timer_period_sec: float, callback: Callable[[], None]) -> Any:
        return self.rclpy_node.create_timer(
            timer_period_sec, _guarded(self._logger, "timer callback", callback)
        )

    def destroy_timer(self, timer: Any) -> None:
        self.rclpy_node.destroy_timer(timer)

    # Services: rclpy's own (its parameter services too); these only delegate.
    def create_service(
        self, srv_type: Any, srv_name: str, callback: Callable[[Any, Any], Any], qos: Any = None
    ) -> Any:
        kwargs = {} if qos is None else {"qos_profile": to_rclpy_qos(as_profile(qos))}
        return self.rclpy_node.create_service(srv_type, srv_name, callback, **kwargs)

    def create_client(self, srv_type: Any, srv_name: str, qos: Any = None) -> Any:
        kwargs = {} if qos is None else {"qos_profile": to_rclpy_qos(as_profile(qos))}
        return self.rclpy_node.create_client(srv_type, srv_name, **kwargs)

    def destroy_node(self) -> None:
        self.rclpy_node.destroy_node()


class RclpyRuntime:
    name = "rclpy"

    def __init__(
        self,
        args: Sequence[str] | None = None,
        domain_id: int | None = None,
        intra_process: bool = False,
    ) -> None:
        import rclpy
        import rclpy.context

        self._rclpy = rclpy
        # rclpy has no intra-process manager (rclcpp's): nodes composed in one process share
        # one context and executor, and their messages go through the rmw (rmw_cyclonedds
        # delivers to readers of the same participant without the network, but serialised and
        # through the executor's wait set).
        self.intra_process_requested = bool(intra_process)
        self.context = rclpy.context.Context()
        self._global_args = list(args[1:]) if args else []
        kwargs: dict[str, Any] = {"args": list(args) if args else None, "context": self.context}
        if domain_id is not None:
            kwargs["domain_id"] = domain_id
        rclpy.init(**kwargs)  # an own context: rclpy installs no signal handlers
        self.nodes: list[RclpyNode] = []
        self._shutdown = threading.Event()
        self._old_handlers: dict[int, Any] = {}
        self._executor: Any = None
        self._executor_nodes: list[Any] = []

    def describe(self) -> str:
        import os

        rmw = os.environ.get("RMW_IMPLEMENTATION", "default rmw")
        intra = (
            "; intra-process delivery asked for: rclpy has none, messages go through the rmw"
            if self.intra_process_requested
            else ""
        )
        return f"backend rclpy ({rmw}, domain {self.context.get_domain_id()}){intra}"

    # -- shutdown and signals -----------------------------------------------------------
    def ok(self) -> bool:
        return not self._shutdown.is_set() and bool(self._rclpy.ok(context=self.context))

    def request_shutdown(self) -> None:
        """Make every spin return soon (safe from a signal handler or another thread); the
        context stays up until :meth:`close`, so nodes can still flush and publish."""
        self._shutdown.set()
        executor = self._executor
        if executor is not None:
            try:
                executor.wake()
            except Exception:  # its context may be gone already
                pass

    def install_signal_handlers(self) -> None:
        """SIGINT/SIGTERM end the spin quietly (no KeyboardInterrupt traceback); a second
        signal raises KeyboardInterrupt (something hangs: let the user out). As the dds
        backend's Context.install_signal_handlers."""
        if threading.current_thread() is not threading.main_thread():
            return

        def handler(signum: int, frame: object) -> None:
            if self._shutdown.is_set():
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

    # -- nodes and executors ------------------------------------------------------------
    def create_node(
        self,
        name: str,
        namespace: str = "",
        args: Sequence[str] | None = None,
        parameter_overrides: dict[str, Any] | None = None,
        enable_rosout: bool = True,
        start_parameter_services: bool = True,
    ) -> RclpyNode:
        from rclpy.parameter import Parameter as RclParameter

        overrides = [
            RclParameter(k, value=_plain(v)) for k, v in (parameter_overrides or {}).items()
        ]
        local = list(args[1:]) if args else []
        if local == self._global_args:  # already the context's global arguments
            local = []
        node = self._rclpy.create_node(
            name,
            namespace=namespace or None,
            context=self.context,
            cli_args=local or None,
            parameter_overrides=overrides,
            enable_rosout=enable_rosout,
            start_parameter_services=start_parameter_services,
        )
        wrapped = RclpyNode(node)
        self.nodes.append(wrapped)
        return wrapped

    def executor(self, nodes: Sequence[RclpyNode]) -> Any:
        """A new SingleThreadedExecutor over ``nodes`` (for create_executor)."""
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor(context=self.context)
        for node in nodes:
            ex.add_node(node.rclpy_node)
        return ex

    def _executor_for(self, nodes: Sequence[RclpyNode]) -> Any:
        """The runtime's one executor, holding exactly ``nodes`` (built once; nodes added or
        removed when the set changes)."""
        from rclpy.executors import SingleThreadedExecutor

        if self._executor is None:
            self._executor = SingleThreadedExecutor(context=self.context)
        wanted = [n.rclpy_node for n in nodes]
        if wanted != self._executor_nodes:
            for node in self._executor_nodes:
                if node not in wanted:
                    self._executor.remove_node(node)
            for node in wanted:
                if node not in self._executor_nodes:
                    self._executor.add_node(node)
            self._executor_nodes = wanted
        return self._executor

    def spin_once(self, nodes: Sequence[RclpyNode], timeout_sec: float | None) -> None:
        """One callback, or none within ``timeout_sec`` [s]; returns at once after shutdown."""
        from rclpy.executors import ExternalShutdownException

        if not self.ok():
            return
        try:
            self._executor_for(nodes).spin_once(timeout_sec=timeout_sec)
        except ExternalShutdownException:
            self._shutdown.set()
        except Exception:
            if self.ok():
                raise
            # the context went down while waiting (RCLError from its wait set): a shutdown

    def spin(self, nodes: Sequence[RclpyNode]) -> None:
        """Callbacks until SIGINT/SIGTERM, :meth:`request_shutdown` or an rclpy shutdown."""
        while self.ok():
            self.spin_once(nodes, SPIN_POLL_S)

    def spin_until(
        self, nodes: Sequence[RclpyNode], condition: Callable[[], bool], timeout_sec: float | None
    ) -> bool:
        """Spin until ``condition()`` is true; False after ``timeout_sec`` [s] or shutdown."""
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while not condition():
            if not self.ok():
                return False
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return False
            self.spin_once(nodes, SPIN_POLL_S if left is None else min(left, SPIN_POLL_S))
        return True

    def message_type(self, ros_type: str) -> type:
        return message_type(ros_type)

    def service_type(self, ros_type: str) -> type:
        return message_type(ros_type)  # "pkg/srv/Name" -> pkg.srv.Name

    def serialized(self, msg: Any) -> bytes:
        """A raw subscription's bytes as rclpy hands them, or rclpy's serialization."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return bytes(msg)
        from rclpy.serialization import serialize_message

        return bytes(serialize_message(msg))

    def close(self) -> None:
        self.request_shutdown()
        if self._executor is not None:
            try:
                self._executor.shutdown(timeout_sec=1.0)
            except Exception:  # context already gone
                pass
            self._executor = None
            self._executor_nodes = []
        for node in self.nodes:
            try:
                node.destroy_node()
            except Exception:  # already destroyed
                pass
        self._rclpy.try_shutdown(context=self.context)
        self.restore_signal_handlers()
