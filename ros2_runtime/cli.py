"""``ros2-dds``: ros2cli's topic and node tools for machines without ROS, on the DDS backend.

    ros2-dds topic list [-t]
    ros2-dds topic echo TOPIC [TYPE] [--once] [--qos-reliability best_effort|reliable]
    ros2-dds topic pub TOPIC TYPE 'YAML' [--once | -r HZ | -t TIMES]
    ros2-dds topic hz TOPIC [--window N]
    ros2-dds topic info TOPIC [-v]
    ros2-dds node list

Works against any ROS 2 participant of ``$ROS_DOMAIN_ID``: types come from discovery
(``pkg::msg::dds_::Name_``) and any Jazzy standard type is built from rosbags' typestore.
Exit code 0 on success and on Ctrl-C, 1 on a usage or lookup error.
"""

import argparse
import math
import os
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
                raise ValueError(f"{path}{key}: sequences of messages are not supported here")
            setattr(msg, key, items)
        else:
            setattr(msg, key, _coerce(current, value))
    return msg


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
                ns, node = nodes.get(e.key.bytes, ("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_"))
                q = profile_from_dds(e.qos)
                gid = ".".join(f"{b:02x}" for b in e.key.bytes)
                print(f"Node name: {node}\nNode namespace: {ns}")
                print(f"Topic type: {ros_type_name(e.type_name) or e.type_name}")
                print(f"Endpoint type: {kind.upper()}\nGID: {gid}\nQoS profile:")
                print(f"  Reliability: {q.reliability.name}\n  History (Depth): {q.history.name} ({q.depth})")
                print(f"  Durability: {q.durability.name}\n  Lifespan: {'Infinite' if not q.lifespan_ns else f'{q.lifespan_ns} nanoseconds'}")
                print(f"  Deadline: {'Infinite' if not q.deadline_ns else f'{q.deadline_ns} nanoseconds'}")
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
    return rt, rt.create_node(f"_ros2cli_{os.getpid()}", enable_rosout=False)


def _cmd_topic_echo(opts: argparse.Namespace) -> int:
    from .msgs import ros_type_name
    from .names import dds_topic_name

    rt, node = _runtime_node()
    try:
        pubs, _ = _endpoints(node.context.participant, 0.0 if opts.type else opts.spin_time)
        pubs = [p for p in pubs if p.topic_name == dds_topic_name(opts.topic)]
        type_name = opts.type or (ros_type_name(pubs[0].type_name) if pubs else None)
        if not type_name:
            print(f"Could not determine the type for the passed topic '{opts.topic}'", file=sys.stderr)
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
            node.create_subscription(_resolve_type(type_name), opts.topic, on_msg, _profile(None, pubs))

        def report() -> None:
            if len(stamps) < 2:
                return
            deltas = [b - a for a, b in zip(stamps, stamps[1:])]
            mean = sum(deltas) / len(deltas)
            std = math.sqrt(sum((d - mean) ** 2 for d in deltas) / len(deltas))
            print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(deltas):.3f}s max: "
                  f"{max(deltas):.3f}s std dev: {std:.5f}s window: {len(deltas)}", flush=True)  # fmt: skip

        node.create_timer(1.0, report)
        rt.spin(node)
        return 0
    finally:
        rt.shutdown()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ros2-dds", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="group", required=True)
    topic = sub.add_parser("topic").add_subparsers(dest="verb", required=True)
    spin = {"default": 1.5, "type": float, "help": "discovery time [s] before answering"}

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
                   help="wait up to this long [s] for a subscriber before the first message")  # fmt: skip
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


if __name__ == "__main__":
    sys.exit(main())
