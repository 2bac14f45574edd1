"""Several nodes of the suite in one process, on one executor, with intra-process delivery:
what a ROS 2 component container does (``ros2 run rclcpp_components component_container``,
then ``ros2 component load ... -e use_intra_process_comms:=true``), in one command.

    python -m node_suite.compose [--ros-args ARGS...] \\
        --node NAME [--ros-args ARGS...] [--node NAME [--ros-args ARGS...] ...]

The ``--ros-args`` before the first ``--node`` apply to every node (rcl's global arguments:
``--params-file``, ``-p``, ``-r __ns:=``, ``--log-level``); those after a ``--node NAME`` to that
node alone (its own ``-p``, ``-r``, ``--params-file``), after the global ones, so that they win
for parameters. NAME is one of the suite's nodes (:data:`NODES`) or ``module:Class`` (a node
class taking the runtime node, as the suite's shells do).

A node in the process gets what another one publishes as the same Python object, without
serialising it and without an executor wake-up (``ros2_runtime.init(intra_process=True)``,
see ``ros2_runtime/dds/intra.py``); subscribers in other processes (a recorder, ``ros2-dds
topic echo``) still get every message over DDS. Services stay on DDS.

The nodes are built in the order given, then started as each has matched what it needs
(their start-up handshakes work across the process as across processes); the process runs
until one node is done (the plant at the end of its run) or SIGINT/SIGTERM, then closes every
node and flushes its reliable publishers. Exit code: 0, the first non-zero exit code of a
node, or 2 for a start-up error (one line naming the node).
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from dataclasses import dataclass, field
from typing import Any, Sequence

import ros2_runtime as rt

from . import (
    StartupInterrupted,
    flush,
    interruptible_startup,
    start_nodes,
    tune_for_realtime,
    warn_undeclared,
)

__all__ = ["NODES", "NodeSpec", "parse_command_line", "main", "run_composed"]

#: The suite's nodes by executable name -> ``module:Class``.
NODES = {
    "plant_sim": "plant_sim.node:PlantSimNode",
    "rnn_controller": "rnn_controller.node:RnnControllerNode",
    "trajectory_publisher": "trajectory_publisher.node:TrajectoryPublisherNode",
    "disturbance_injector": "disturbance_injector.node:DisturbanceInjectorNode",
}

PROG = "rnn-compose"

USAGE = f"""usage: {PROG} [--ros-args ARGS...] --node NAME [--ros-args ARGS...] [--node NAME ...]

Several nodes in one process, on one executor, with intra-process delivery (a ROS 2
component container). --ros-args before the first --node apply to every node; after
--node NAME, to that node alone. NAME: {", ".join(NODES)}, or module:Class.
Runs until one node is done (plant_sim at the end of its run) or SIGINT/SIGTERM.
"""


@dataclass
class NodeSpec:
    """One ``--node NAME [--ros-args ...]`` of the command line."""

    name: str
    target: str
    args: list[str] = field(default_factory=list)

    def load(self) -> Any:
        module, _, cls = self.target.partition(":")
        try:
            return getattr(importlib.import_module(module), cls)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"--node {self.name}: cannot load {self.target}: {exc}") from None


def parse_command_line(argv: Sequence[str]) -> tuple[list[str], list[NodeSpec]]:
    """(global arguments, nodes) of ``argv`` (without the program name); ValueError on a
    command line that names no node, a ``--node`` without a name or an unknown name."""
    args = list(argv)
    common: list[str] = []
    specs: list[NodeSpec] = []
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--node":
            if i + 1 >= len(args) or args[i + 1].startswith("-"):
                raise ValueError("--node needs a node name")
            name = args[i + 1]
            target = NODES.get(name, name if ":" in name else "")
            if not target:
                raise ValueError(
                    f"unknown node {name!r} (one of {', '.join(NODES)}, or module:Class)"
                )
            short = name.rsplit(":", 1)[-1] if ":" in name else name
            specs.append(NodeSpec(short, target))
            i += 2
            continue
        (specs[-1].args if specs else common).append(a)
        i += 1
    if not specs:
        raise ValueError("no --node given")
    for spec in specs:
        if spec.args and spec.args[0] != "--ros-args":
            raise ValueError(
                f"--node {spec.name}: unexpected {spec.args[0]!r} (node arguments go after "
                f"--ros-args)"
            )
    if common and common[0] != "--ros-args":
        raise ValueError(f"unexpected {common[0]!r} (arguments go after --ros-args)")
    return common, specs


def _fail(msg: str, code: int = 2) -> int:
    print(f"{PROG}: error: {msg}", file=sys.stderr, flush=True)
    return code


def run_composed(specs: Sequence[NodeSpec], common: Sequence[str]) -> int:
    """Build, start and spin ``specs`` in this process (see the module doc)."""
    try:
        classes = [spec.load() for spec in specs]
    except ValueError as exc:
        return _fail(str(exc))
    try:
        rt.init([PROG, *common], intra_process=True)
    except Exception as exc:  # one clear line, not a traceback
        return _fail(str(exc))
    nodes: list[Any] = []
    objs: list[Any] = []
    current = PROG
    try:
        with interruptible_startup():
            try:
                prio = 0
                for spec, cls in zip(specs, classes):
                    current = spec.name
                    node = rt.create_node(spec.name, args=[PROG, *spec.args])
                    nodes.append(node)
                    objs.append(cls(node))
                    prio = max(
                        prio,
                        int(
                            node.declare_parameter(
                                "sched_fifo_priority", 0, validators=[rt.in_range(0, 99)]
                            ).value
                        ),
                    )
                    warn_undeclared(node, spec.name)
                current = PROG
                timeout = max(float(getattr(o, "match_timeout", 30.0)) for o in objs)
                took = start_nodes(objs, nodes, timeout)
            except StartupInterrupted:
                raise
            except Exception as exc:
                if not rt.ok():
                    raise StartupInterrupted(signal.SIGINT) from None
                print(f"{current}: error: {exc}", file=sys.stderr, flush=True)
                rt.shutdown()
                return 2
    except StartupInterrupted as exc:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print(f"{PROG}: stopped by {exc} during start-up", file=sys.stderr, flush=True)
        rt.shutdown()
        return 0
    if not rt.ok():
        print(f"{PROG}: stopped during start-up", file=sys.stderr, flush=True)
        rt.shutdown()
        return 0
    nodes[0].get_logger().info(
        f"{PROG}: {len(nodes)} nodes in one process ({', '.join(s.name for s in specs)}), "
        f"matched and started after {took:.2f} s"
    )
    tune_for_realtime(nodes[0], prio)
    for obj in objs:
        running = getattr(obj, "on_running", None)
        if running is not None:
            running()
    try:
        try:
            rt.spin_until(lambda: any(getattr(o, "done", False) for o in objs), nodes)
        except KeyboardInterrupt:  # the runtime's handler raises it on a second signal
            pass
        for obj in reversed(objs):
            close = getattr(obj, "close", None)
            if close is not None:
                close()
        for node in nodes:
            flush(node)
    except KeyboardInterrupt:
        print(f"{PROG}: second signal while stopping: exiting without flushing", file=sys.stderr)
        os._exit(130)
    finally:
        rt.shutdown()
    codes = [int(getattr(o, "exit_code", 0)) for o in objs]
    return next((c for c in codes if c), 0)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv if argv is None else argv)[1:]
    if not args or args[0] in ("-h", "--help"):
        print(USAGE, end="")
        return 0 if args else 2
    try:
        common, specs = parse_command_line(args)
    except ValueError as exc:
        return _fail(f"{exc} (see --help)")
    return run_composed(specs, common)


if __name__ == "__main__":
    sys.exit(main())
