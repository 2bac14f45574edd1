"""``ros2-dds``: ros2cli's topic and node tools for machines without ROS, on the DDS backend.

    ros2-dds topic list [-t]
    ros2-dds topic echo TOPIC [TYPE] [--once] [--qos-reliability best_effort|reliable]
    ros2-dds topic pub TOPIC TYPE 'YAML' [--once | -r HZ | -t TIMES]
    ros2-dds topic hz TOPIC [--window N]
    ros2-dds topic info TOPIC [-v]
    ros2-dds node list
    ros2-dds param list [NODE] [--param-type] [--filter RE] [--param-prefixes P...]
    ros2-dds param get NODE NAME [--hide-type]
    ros2-dds param set NODE NAME VALUE
    ros2-dds param dump NODE
    ros2-dds param describe NODE NAME...
    ros2-dds service list [-t] [-c]
    ros2-dds service type SERVICE
    ros2-dds service call SERVICE TYPE ['YAML'] [-r HZ]

Works against any ROS 2 participant of ``$ROS_DOMAIN_ID``: types come from discovery
(``pkg::msg::dds_::Name_``) and any Jazzy standard type is built from rosbags' typestore.
Exit code 0 on success and on Ctrl-C, 1 on a usage or lookup error.
"""

import argparse
import math
import os
import re
import sys
import time
from collections import OrderedDict
from dataclasses import fields, is_dataclass
from typing import Any

import yaml

__all__ = ["main"]


def _discover(participant: Any, spin_time: float) -> tuple[list[Any], list[Any], dict]:  # type: ignore[type-arg]
    """(publications, subscriptions, graph) of every other participant, after ``spin_time``
    [s] of discovery (what ros2cli's --spin-time does without a daemon). ``graph`` maps an
    endpoint gid to (namespace, node) and ``"nodes"`` to the sorted node list."""
    from cyclonedds.builtin import (
        BuiltinDataReader,
        BuiltinTopicDcpsPublication,
        BuiltinTopicDcpsSubscription,
    )

    from .dds.graph import graph_reader

    pubs = BuiltinDataReader(participant, BuiltinTopicDcpsPublication)
    subs = BuiltinDataReader(participant, BuiltinTopicDcpsSubscription)
    graph = graph_reader(participant)
    time.sleep(spin_time)
    me = participant.guid
    keep = lambda e: hasattr(e, "topic_name") and e.participant_key != me  # noqa: E731
    latest: dict[bytes, Any] = {}
    for sample in graph.read(N=100_000):
        if hasattr(sample, "gid"):
            latest[bytes(sample.gid.data)] = sample
    nodes: dict[Any, Any] = {}
    for info in latest.values():
        for n in info.node_entities_info_seq:
            for g in list(n.reader_gid_seq) + list(n.writer_gid_seq):
                nodes[bytes(g.data)] = (n.node_namespace, n.node_name)
    nodes["nodes"] = sorted(
        {(n.node_namespace, n.node_name) for i in latest.values() for n in i.node_entities_info_seq}
    )
    return (
        [e for e in pubs.read(N=100_000) if keep(e)],
        [e for e in subs.read(N=100_000) if keep(e)],
        nodes,
    )


def _endpoints(participant: Any, spin_time: float) -> tuple[list[Any], list[Any]]:
    pubs, subs, _ = _discover(participant, spin_time)
    return pubs, subs


def _participant() -> Any:
    from .dds.context import Context

    return Context()


def _ros_types(endpoints: list[Any]) -> dict[str, set[str]]:
    from .msgs import ros_type_name
    from .names import ros_topic_name

    out: dict[str, set[str]] = {}
    for e in endpoints:
        topic = ros_topic_name(e.topic_name)
        if topic is None:
            continue
        out.setdefault(topic, set()).add(ros_type_name(e.type_name) or e.type_name)
    return out


def _to_plain(value: Any) -> Any:
    if is_dataclass(value):
        return OrderedDict((f.name, _to_plain(getattr(value, f.name))) for f in fields(value))
    if isinstance(value, (list, tuple)):
        return [_to_plain(v) for v in value]
    return value


def _dict_representer(dumper: yaml.Dumper, data: OrderedDict) -> Any:  # type: ignore[type-arg]
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items())


yaml.add_representer(OrderedDict, _dict_representer)


def message_to_yaml(msg: Any) -> str:
    """A message as ros2cli prints it (block-style YAML, fields in definition order)."""
    return yaml.dump(_to_plain(msg), allow_unicode=True, default_flow_style=False, sort_keys=False)


def fill_message(msg: Any, values: Any, path: str = "") -> Any:
    """Set ``msg`` fields from a YAML mapping (``topic pub``); unknown fields are errors."""
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise ValueError(f"expected a mapping for {path or type(msg).__name__}, got {values!r}")
    names = {f.name: f for f in fields(msg)}
    for key, value in values.items():
        if key not in names:
            raise ValueError(f"{type(msg).__name__} has no field {key!r}")
        current = getattr(msg, key)
        if is_dataclass(current):
            fill_message(current, value, f"{path}{key}.")
        elif isinstance(current, list) and isinstance(value, list):
            floats = _is_float_seq(names[key].type)
            items = [float(v) if floats and isinstance(v, int) else v for v in value]
            if items and isinstance(value[0], dict):
                element = _element_class(names[key].type)
                if element is None:
                    raise ValueError(f"{path}{key}: sequences of messages are not supported here")
                items = [fill_message(element(), v, f"{path}{key}.") for v in value]
            setattr(msg, key, items)
        else:
            setattr(msg, key, _coerce(current, value))
    return msg


def _element_class(hint: Any) -> type | None:
    """The message class of a ``sequence[Msg]`` field annotation, None for other fields."""
    import typing

    args = typing.get_args(hint)
    sub = getattr(args[1], "subtype", None) if len(args) > 1 else None
    return sub if isinstance(sub, type) and is_dataclass(sub) else None


def _is_float_seq(hint: Any) -> bool:
    """True for ``sequence[float64]``/``array[float32, n]`` annotations (ints become floats)."""
    text = repr(hint)
    return "float" in text


def _coerce(example: Any, value: Any) -> Any:
    if isinstance(example, float) and isinstance(value, int):
        return float(value)
    return value


def _resolve_type(name: str) -> type:
    from .dds.dynamic import message_class

    return message_class(name)


def _profile(reliability: str | None, publishers: list[Any]) -> Any:
    from .dds.qos import profile_from_dds
    from .qos import DurabilityPolicy, ReliabilityPolicy, qos_profile_default

    qos = qos_profile_default
    offered = [profile_from_dds(p.qos) for p in publishers]
    if reliability:
        qos = qos.with_(reliability=ReliabilityPolicy(reliability))
    elif offered and any(o.reliability is ReliabilityPolicy.BEST_EFFORT for o in offered):
        qos = qos.with_(reliability=ReliabilityPolicy.BEST_EFFORT)
    if offered and all(o.durability is DurabilityPolicy.TRANSIENT_LOCAL for o in offered):
        qos = qos.with_(durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return qos


def _cmd_topic_list(opts: argparse.Namespace) -> int:
    ctx = _participant()
    pubs, subs = _endpoints(ctx.participant, opts.spin_time)
    types = _ros_types(pubs + subs)
    for topic in sorted(types):
        suffix = f" [{', '.join(sorted(types[topic]))}]" if opts.show_types else ""
        print(f"{topic}{suffix}")
    ctx.close()
    return 0


def _cmd_topic_info(opts: argparse.Namespace) -> int:
    from .dds.qos import profile_from_dds
    from .msgs import ros_type_name
    from .names import dds_topic_name

    ctx = _participant()
    pubs, subs, nodes = _discover(ctx.participant, opts.spin_time)
    name = dds_topic_name(opts.topic)
    pubs = [p for p in pubs if p.topic_name == name]
    subs = [s for s in subs if s.topic_name == name]
    types = sorted({ros_type_name(e.type_name) or e.type_name for e in pubs + subs})
    if not types:
        print(f"Unknown topic '{opts.topic}'", file=sys.stderr)
        ctx.close()
        return 1
    print(f"Type: {'; '.join(types)}")
    for kind, items in (("Publisher", pubs), ("Subscription", subs)):
        print(f"{kind} count: {len(items)}")
        if opts.verbose:
            print()
            for e in items:
                ns, node = nodes.get(
                    e.key.bytes, ("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_")
                )
                q = profile_from_dds(e.qos)
                gid = ".".join(f"{b:02x}" for b in e.key.bytes)
                print(f"Node name: {node}\nNode namespace: {ns}")
                print(f"Topic type: {ros_type_name(e.type_name) or e.type_name}")
                print(f"Endpoint type: {kind.upper()}\nGID: {gid}\nQoS profile:")
                print(
                    f"  Reliability: {q.reliability.name}\n"
                    f"  History (Depth): {q.history.name} ({q.depth})"
                )
                lifespan = f"{q.lifespan_ns} nanoseconds" if q.lifespan_ns else "Infinite"
                print(f"  Durability: {q.durability.name}\n  Lifespan: {lifespan}")
                deadline = f"{q.deadline_ns} nanoseconds" if q.deadline_ns else "Infinite"
                print(f"  Deadline: {deadline}")
                print(f"  Liveliness: {q.liveliness.name}\n")
    ctx.close()
    return 0


def _cmd_node_list(opts: argparse.Namespace) -> int:
    from .names import node_fqn

    ctx = _participant()
    for ns, name in _discover(ctx.participant, opts.spin_time)[2]["nodes"]:
        if not name.startswith("_"):
            print(node_fqn(name, ns))
    ctx.close()
    return 0


def _runtime_node() -> tuple[Any, Any]:
    import ros2_runtime as rt

    rt.init(["ros2-dds"], backend="dds")
    node = rt.create_node(
        f"_ros2cli_{os.getpid()}", enable_rosout=False, start_parameter_services=False
    )
    return rt, node


def _cmd_topic_echo(opts: argparse.Namespace) -> int:
    from .msgs import ros_type_name
    from .names import dds_topic_name

    rt, node = _runtime_node()
    try:
        pubs, _ = _endpoints(node.context.participant, 0.0 if opts.type else opts.spin_time)
        pubs = [p for p in pubs if p.topic_name == dds_topic_name(opts.topic)]
        type_name = opts.type or (ros_type_name(pubs[0].type_name) if pubs else None)
        if not type_name:
            print(
                f"Could not determine the type for the passed topic '{opts.topic}'", file=sys.stderr
            )
            return 1
        msg_type = _resolve_type(type_name)
        count = [0]

        def show(msg: Any) -> None:
            sys.stdout.write(message_to_yaml(msg) + "---\n")
            sys.stdout.flush()
            count[0] += 1
            if opts.once:
                rt.request_shutdown()

        node.create_subscription(msg_type, opts.topic, show, _profile(opts.qos_reliability, pubs))
        rt.spin(node)
        return 0
    finally:
        rt.shutdown()


def _cmd_topic_pub(opts: argparse.Namespace) -> int:
    rt, node = _runtime_node()
    try:
        msg_type = _resolve_type(opts.type)
        values = yaml.safe_load(opts.values) if opts.values else None
        msg = fill_message(msg_type(), values)
        from .qos import QoSProfile, ReliabilityPolicy

        qos = QoSProfile(depth=opts.qos_depth, reliability=ReliabilityPolicy(opts.qos_reliability))
        pub = node.create_publisher(msg_type, opts.topic, qos)
        print("publisher: beginning loop")
        if not pub.wait_for_subscribers(1, timeout=opts.wait_matching):
            pass  # publish anyway, as ros2cli does after its wait
        times = 1 if opts.once else opts.times
        sent = 0
        period = 1.0 / opts.rate if opts.rate > 0 else 1.0

        def tick() -> None:
            nonlocal sent
            pub.publish(msg)
            sent += 1
            print(f"publishing #{sent}: {msg!r}\n")
            if times and sent >= times:
                pub.wait_for_acknowledgments(2.0)
                rt.request_shutdown()

        tick()
        if not (times and sent >= times):
            node.create_timer(period, tick)
            rt.spin(node)
        return 0
    finally:
        rt.shutdown()


def _cmd_topic_hz(opts: argparse.Namespace) -> int:
    from .msgs import ros_type_name
    from .names import dds_topic_name

    rt, node = _runtime_node()
    try:
        pubs, _ = _endpoints(node.context.participant, opts.spin_time)
        pubs = [p for p in pubs if p.topic_name == dds_topic_name(opts.topic)]
        if not pubs:
            print(f"WARNING: topic [{opts.topic}] does not appear to be published yet")
            type_name = None
        else:
            type_name = ros_type_name(pubs[0].type_name)
        stamps: list[float] = []

        def on_msg(_msg: Any) -> None:
            stamps.append(time.monotonic())
            del stamps[: max(0, len(stamps) - opts.window - 1)]

        if type_name:
            node.create_subscription(
                _resolve_type(type_name), opts.topic, on_msg, _profile(None, pubs)
            )

        def report() -> None:
            if len(stamps) < 2:
                return
            deltas = [b - a for a, b in zip(stamps, stamps[1:])]
            mean = sum(deltas) / len(deltas)
            std = math.sqrt(sum((d - mean) ** 2 for d in deltas) / len(deltas))
            print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(deltas):.3f}s max: "
                  f"{max(deltas):.3f}s std dev: {std:.5f}s window: {len(deltas)}",
                  flush=True)  # fmt: skip

        node.create_timer(1.0, report)
        rt.spin(node)
        return 0
    finally:
        rt.shutdown()


# -- param / service (ros2param, ros2service verbs; parameter services of any node) ---------

_PARAM_TYPE_NAMES = {
    0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array",
    6: "boolean array", 7: "integer array", 8: "double array", 9: "string array",
}  # fmt: skip
_GET_LABELS = {
    1: "Boolean value is:", 2: "Integer value is:", 3: "Double value is:",
    4: "String value is:", 5: "Byte values are:", 6: "Boolean values are:",
    7: "Integer values are:", 8: "Double values are:", 9: "String values are:",
}  # fmt: skip
_SERVICE_WAIT_S = 5.0  # ros2param's AsyncParameterClient.wait_for_services(timeout_sec=5.0)


class CliError(Exception):
    """A message for stderr and exit code 1 (what a ros2cli verb returns as a string)."""


def _absolute_node_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def _graph_node_names(participant: Any, timeout: float, wanted: str | None = None) -> list[str]:
    """Node FQNs from ros_discovery_info; with ``wanted``, returns as soon as it appears
    (within ``timeout`` [s]), else after ``timeout``."""
    from .dds.graph import graph_reader
    from .names import node_fqn

    reader = graph_reader(participant)
    latest: dict[bytes, Any] = {}
    deadline = time.monotonic() + timeout
    while True:
        for sample in reader.read(N=100_000):
            if hasattr(sample, "gid"):
                latest[bytes(sample.gid.data)] = sample
        names = sorted(
            {node_fqn(n.node_name, n.node_namespace)
             for info in latest.values() for n in info.node_entities_info_seq}
        )  # fmt: skip
        if (wanted is not None and wanted in names) or time.monotonic() >= deadline:
            return names
        time.sleep(0.05)


def _hidden(name: str) -> bool:
    return any(token.startswith("_") for token in name.split("/") if token)


class _ParameterClient:
    """Calls a node's parameter services (ros2param's AsyncParameterClient, blocking)."""

    def __init__(self, node: Any, node_fqn: str) -> None:
        self._node = node
        self._fqn = node_fqn
        self._clients: dict[str, Any] = {}

    def call(self, service: str, **fields_: Any) -> Any:
        from .msgs import rcl_interfaces as rcl

        srv = {
            "list_parameters": rcl.ListParameters, "get_parameters": rcl.GetParameters,
            "set_parameters": rcl.SetParameters, "describe_parameters": rcl.DescribeParameters,
        }[service]  # fmt: skip
        client = self._clients.get(service)
        if client is None:
            client = self._node.create_client(srv, f"{self._fqn}/{service}")
            self._clients[service] = client
        if not client.wait_for_service(_SERVICE_WAIT_S):
            raise CliError(
                f"Wait for service timed out waiting for parameter services for node {self._fqn}"
            )
        response = client.call(srv.Request(**fields_), timeout_sec=10.0)
        if response is None:
            raise CliError(f"Exception while calling service of node '{self._fqn}': timed out")
        return response


def _python_value(value_msg: Any) -> Any:
    """rclpy's parameter_value_to_python (bytes elements for a byte array, as rclpy has)."""
    from .dds.param_services import from_value_msg

    value = from_value_msg(value_msg)
    if isinstance(value, bytes):
        return [bytes([b]) for b in value]
    return value


def _parameter_value(text: str) -> Any:
    """rclpy.parameter.get_parameter_value: the type guessed from the YAML of ``text``."""
    from .convert import parameter_value
    from .msgs import ParameterValue

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    return parameter_value(ParameterValue(), value, text)


def _param_target(opts: argparse.Namespace) -> tuple[Any, Any, str]:
    """(runtime, cli node, node FQN); CliError("Node not found") if the node is not in the
    graph within ``--timeout`` [s]."""
    rt, node = _runtime_node()
    fqn = _absolute_node_name(opts.node_name)
    names = _graph_node_names(node.context.participant, opts.timeout, fqn)
    if fqn not in names:
        raise CliError("Node not found")
    return rt, node, fqn


def _run_param(fn: Any, opts: argparse.Namespace) -> int:
    import ros2_runtime as rt

    try:
        return int(fn(opts) or 0)
    except CliError as exc:
        print(exc, file=sys.stderr)
        return 1
    finally:
        rt.shutdown()


def _cmd_param_list(opts: argparse.Namespace) -> int:
    def run(opts: argparse.Namespace) -> int:
        rt, node = _runtime_node()
        names = _graph_node_names(node.context.participant, opts.spin_time)
        if opts.node_name:
            wanted = _absolute_node_name(opts.node_name)
            names = _graph_node_names(node.context.participant, opts.timeout, wanted)
            if wanted not in names:
                raise CliError("Node not found")
            names = [wanted]
        elif not opts.include_hidden_nodes:
            names = [n for n in names if not _hidden(n)]
        try:
            regex = re.compile(opts.filter[0]) if opts.filter else None
        except re.error as exc:
            raise CliError(f"invalid --filter regex {opts.filter[0]!r}: {exc}") from None
        for fqn in sorted(names):
            client = _ParameterClient(node, fqn)
            try:
                response = client.call("list_parameters", prefixes=opts.param_prefixes)
            except CliError:
                print(f"Wait for service timed out waiting for parameter services for node {fqn}")
                continue
            sorted_names = sorted(response.result.names)
            if regex is not None:
                sorted_names = [n for n in sorted_names if regex.match(n)]
            if not opts.node_name and sorted_names:
                print(f"{fqn}:")
            types: dict[str, str] = {}
            if opts.param_type:
                described = client.call("describe_parameters", names=sorted_names)
                types = {d.name: _PARAM_TYPE_NAMES.get(d.type, "?") for d in described.descriptors}
            for name in sorted_names:
                if opts.param_type:
                    print(f"  {name} (type: {types.get(name, '?')})")
                else:
                    print(f"  {name}")
        return 0

    return _run_param(run, opts)


def _cmd_param_get(opts: argparse.Namespace) -> int:
    def run(opts: argparse.Namespace) -> int:
        rt, node, fqn = _param_target(opts)
        response = _ParameterClient(node, fqn).call("get_parameters", names=[opts.parameter_name])
        if not response.values:
            raise CliError("Parameter not set")
        pvalue = response.values[0]
        if pvalue.type == 0:
            print("Parameter not set.")
            return 0
        if pvalue.type not in _GET_LABELS:
            raise CliError(f"Unknown parameter type '{pvalue.type}'")
        value = _python_value(pvalue)
        print(value if opts.hide_type else f"{_GET_LABELS[pvalue.type]} {value}")
        return 0

    return _run_param(run, opts)


def _cmd_param_set(opts: argparse.Namespace) -> int:
    from .msgs import rcl_interfaces as rcl

    def run(opts: argparse.Namespace) -> int:
        rt, node, fqn = _param_target(opts)
        param = rcl.Parameter(name=opts.parameter_name, value=_parameter_value(opts.value))
        response = _ParameterClient(node, fqn).call("set_parameters", parameters=[param])
        result = response.results[0]
        if result.successful:
            print("Set parameter successful" + (f": {result.reason}" if result.reason else ""))
            return 0
        msg = "Setting parameter failed" + (f": {result.reason}" if result.reason else "")
        print(msg, file=sys.stderr)
        return 0  # as ros2 param set: the failure is on stderr, the exit code stays 0

    return _run_param(run, opts)


def _cmd_param_dump(opts: argparse.Namespace) -> int:
    def run(opts: argparse.Namespace) -> int:
        rt, node, fqn = _param_target(opts)
        client = _ParameterClient(node, fqn)
        names = sorted(client.call("list_parameters").result.names)
        values = [_python_value(v) for v in client.call("get_parameters", names=names).values]
        params: dict[str, Any] = {}
        for name, value in zip(names, values):
            where = params
            *heads, last = name.split(".")
            for head in heads:
                where = where.setdefault(head, {})
            where[last] = value
        print(yaml.dump({fqn: {"ros__parameters": params}}, default_flow_style=False))
        return 0

    return _run_param(run, opts)


def _cmd_param_describe(opts: argparse.Namespace) -> int:
    def run(opts: argparse.Namespace) -> int:
        rt, node, fqn = _param_target(opts)
        response = _ParameterClient(node, fqn).call(
            "describe_parameters", names=opts.parameter_names
        )
        for d in response.descriptors:
            print("Parameter name:", d.name)
            print("  Type:", _PARAM_TYPE_NAMES.get(d.type, "?"))
            if d.description:
                print("  Description:", d.description)
            print("  Constraints:")
            if d.read_only:
                print("    Read only: true")
            ranges = list(d.floating_point_range) + list(d.integer_range)
            if ranges:
                print("    Min value:", ranges[0].from_value)
                print("    Max value:", ranges[0].to_value)
                if ranges[0].step:
                    print("    Step:", ranges[0].step)
            if d.additional_constraints:
                print("    Additional constraints:", d.additional_constraints)
        return 0

    return _run_param(run, opts)


def service_names_and_types(endpoints: list[Any]) -> dict[str, set[str]]:
    """Services from discovered endpoints: ``rq/<name>Request`` / ``rr/<name>Reply`` topics
    with ``pkg::srv::dds_::X_Request_`` / ``_Response_`` types -> {name: {"pkg/srv/X"}}."""
    out: dict[str, set[str]] = {}
    for e in endpoints:
        topic, type_name = e.topic_name, e.type_name
        for prefix, suffix, tsuffix in (("rq/", "Request", "_Request_"),
                                        ("rr/", "Reply", "_Response_")):  # fmt: skip
            if topic.startswith(prefix) and topic.endswith(suffix):
                parts = type_name.split("::")
                if len(parts) == 4 and parts[2] == "dds_" and parts[3].endswith(tsuffix):
                    ros_type = f"{parts[0]}/{parts[1]}/{parts[3][: -len(tsuffix)]}"
                    out.setdefault(topic[2 : -len(suffix)], set()).add(ros_type)
    return out


def _cmd_service_list(opts: argparse.Namespace) -> int:
    ctx = _participant()
    pubs, subs = _endpoints(ctx.participant, opts.spin_time)
    services = service_names_and_types(pubs + subs)
    ctx.close()
    names = sorted(n for n in services if opts.include_hidden_services or not _hidden(n))
    if opts.count_services:
        print(len(names))
        return 0
    for name in names:
        suffix = f" [{', '.join(sorted(services[name]))}]" if opts.show_types else ""
        print(f"{name}{suffix}")
    return 0


def _cmd_service_type(opts: argparse.Namespace) -> int:
    ctx = _participant()
    pubs, subs = _endpoints(ctx.participant, opts.spin_time)
    ctx.close()
    types = service_names_and_types(pubs + subs).get(opts.service_name)
    if not types:
        return 1
    for t in sorted(types):
        print(t)
    return 0


def _cmd_service_call(opts: argparse.Namespace) -> int:
    from .msgs import SERVICE_TYPES

    parts = opts.service_type.split("/")
    if len(parts) == 2:
        parts = [parts[0], "srv", parts[1]]
    srv = SERVICE_TYPES.get("/".join(parts))
    if srv is None:
        known = ", ".join(sorted(SERVICE_TYPES))
        print(f"The passed service type is invalid (known here: {known})", file=sys.stderr)
        return 1
    if opts.rate is not None and opts.rate <= 0:
        print("rate must be greater than zero", file=sys.stderr)
        return 1
    values = yaml.safe_load(opts.values) if opts.values else None
    request = srv.Request()
    try:
        fill_message(request, values)
    except (ValueError, TypeError) as exc:
        print(f"Failed to populate field: {exc}", file=sys.stderr)
        return 1
    rt, node = _runtime_node()
    try:
        client = node.create_client(srv, opts.service_name)
        if not client.service_is_ready():
            print("waiting for service to become available...", flush=True)
            if not client.wait_for_service(None):
                return 0  # interrupted
        period = 1.0 / opts.rate if opts.rate else None
        while True:
            print(f"requester: making request: {request!r}\n", flush=True)
            last = time.monotonic()
            response = client.call(request)
            if response is None:
                return 0  # shutdown while waiting
            print(f"response:\n{response!r}\n", flush=True)
            if period is None or not rt.ok():
                return 0
            left = last + period - time.monotonic()
            if left > 0:
                time.sleep(left)
    finally:
        rt.shutdown()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ros2-dds", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="group", required=True)
    topic = sub.add_parser("topic").add_subparsers(dest="verb", required=True)
    spin: dict[str, Any] = {
        "default": 1.5,
        "type": float,
        "help": "discovery time [s] before answering",
    }

    p = topic.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_topic_list)

    p = topic.add_parser("info")
    p.add_argument("topic")
    p.add_argument("-v", "--verbose", action="store_true")
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_topic_info)

    p = topic.add_parser("echo")
    p.add_argument("topic")
    p.add_argument("type", nargs="?")
    p.add_argument("--once", action="store_true")
    p.add_argument("--qos-reliability", choices=["best_effort", "reliable"])
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_topic_echo)

    p = topic.add_parser("pub")
    p.add_argument("topic")
    p.add_argument("type")
    p.add_argument("values", nargs="?", default="")
    g = p.add_mutually_exclusive_group()
    g.add_argument("-1", "--once", action="store_true")
    g.add_argument("-t", "--times", type=int, default=0)
    p.add_argument("-r", "--rate", type=float, default=1.0)
    p.add_argument("--qos-depth", type=int, default=1)
    p.add_argument("--qos-reliability", default="reliable", choices=["best_effort", "reliable"])
    p.add_argument("-w", "--wait-matching", type=float, default=1.0,
                   help="wait up to this long [s] for a subscriber before the first "
                   "message")  # fmt: skip
    p.set_defaults(fn=_cmd_topic_pub)

    p = topic.add_parser("hz")
    p.add_argument("topic")
    p.add_argument("--window", "-w", type=int, default=10000)
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_topic_hz)

    node = sub.add_parser("node").add_subparsers(dest="verb", required=True)
    p = node.add_parser("list")
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_node_list)

    param = sub.add_parser("param").add_subparsers(dest="verb", required=True)
    wait: dict[str, Any] = {"type": float, "default": 1.0, "metavar": "N",
            "help": "wait up to N seconds for the node to be discovered"}  # fmt: skip
    hidden: dict[str, Any] = {"action": "store_true", "help": "consider hidden nodes as well"}
    p = param.add_parser("list")
    p.add_argument("node_name", nargs="?")
    p.add_argument("--filter", nargs=1)
    p.add_argument("--include-hidden-nodes", **hidden)
    p.add_argument("--param-prefixes", nargs="+", default=[])
    p.add_argument("--param-type", action="store_true")
    p.add_argument("--spin-time", **spin)
    p.add_argument("--timeout", **wait)
    p.set_defaults(fn=_cmd_param_list)
    for verb, fn in (("get", _cmd_param_get), ("set", _cmd_param_set)):
        p = param.add_parser(verb)
        p.add_argument("node_name")
        p.add_argument("--include-hidden-nodes", **hidden)
        p.add_argument("parameter_name")
        if verb == "get":
            p.add_argument("--hide-type", action="store_true")
        else:
            p.add_argument("value")
        p.add_argument("--timeout", **wait)
        p.set_defaults(fn=fn)
    p = param.add_parser("dump")
    p.add_argument("node_name")
    p.add_argument("--include-hidden-nodes", **hidden)
    p.add_argument("--timeout", **wait)
    p.set_defaults(fn=_cmd_param_dump)
    p = param.add_parser("describe")
    p.add_argument("node_name")
    p.add_argument("--include-hidden-nodes", **hidden)
    p.add_argument("parameter_names", nargs="+")
    p.add_argument("--timeout", **wait)
    p.set_defaults(fn=_cmd_param_describe)

    service = sub.add_parser("service").add_subparsers(dest="verb", required=True)
    p = service.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("-c", "--count-services", action="store_true")
    p.add_argument("--include-hidden-services", action="store_true")
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_service_list)
    p = service.add_parser("type")
    p.add_argument("service_name")
    p.add_argument("--spin-time", **spin)
    p.set_defaults(fn=_cmd_service_type)
    p = service.add_parser("call")
    p.add_argument("service_name")
    p.add_argument("service_type")
    p.add_argument("values", nargs="?", default="{}")
    p.add_argument("-r", "--rate", metavar="N", type=float)
    p.set_defaults(fn=_cmd_service_call)
    return ap


def main(argv: list[str] | None = None) -> int:
    opts = build_parser().parse_args(argv)
    try:
        return int(opts.fn(opts))
    except KeyboardInterrupt:
        return 0
    except (KeyError, ValueError) as exc:
        print(f"ros2-dds: {exc}", file=sys.stderr)
        return 1
    except yaml.YAMLError as exc:
        print(f"ros2-dds: invalid YAML: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
