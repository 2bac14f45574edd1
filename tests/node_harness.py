"""Running the suite's nodes inside the test process (several nodes, one executor, real DDS
on loopback), and collecting what they publish."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any, Iterator

import numpy as np

import ros2_runtime as rt
from node_suite import QOS_RELIABLE, start_nodes, wait_until

ROOT = Path(__file__).resolve().parent.parent

#: Deadline of the tests' waits [s]. It bounds a hang only: each wait ends as soon as its
#: condition holds, well within it even on a shared, loaded machine.
PATIENCE = 120.0


@contextlib.contextmanager
def runtime() -> Iterator[None]:
    rt.init(["test"], install_signal_handlers=False)
    try:
        yield
    finally:
        rt.shutdown()


def scenario_args(name_or_file: str | Path, *extra: str) -> list[str]:
    f = Path(name_or_file)
    if not f.suffix:
        f = ROOT / "scenarios" / f"{name_or_file}.yaml"
    return ["test", "--ros-args", "--params-file", str(f), "-p", f"base_dir:={f.parent}", *extra]


def make_suite(
    args: list[str],
    which=("trajectory_publisher", "disturbance_injector", "rnn_controller", "plant_sim"),
):
    from disturbance_injector.node import DisturbanceInjectorNode
    from plant_sim.node import PlantSimNode
    from rnn_controller.node import RnnControllerNode
    from trajectory_publisher.node import TrajectoryPublisherNode

    classes = {
        "trajectory_publisher": TrajectoryPublisherNode,
        "disturbance_injector": DisturbanceInjectorNode,
        "rnn_controller": RnnControllerNode,
        "plant_sim": PlantSimNode,
    }
    nodes, objs = [], {}
    for name in which:
        n = rt.create_node(name, args=args)
        nodes.append(n)
        objs[name] = classes[name](n)
    return nodes, objs


class Collector:
    """Subscribes to a topic and keeps every message (reliable, deep queue)."""

    def __init__(self, node: Any, type_name: str, topic: str, qos=None) -> None:
        self.msgs: list[Any] = []
        self.sub = node.create_subscription(
            rt.get_message_type(type_name), topic, self.msgs.append, qos or QOS_RELIABLE(1000)
        )


def records(msgs: list[Any]) -> list[dict[str, np.ndarray]]:
    from rnn_controller.state_record import parse_state_record

    return [
        parse_state_record([(d.label, d.size) for d in m.layout.dim], np.asarray(m.data))
        for m in msgs
    ]


__all__ = [
    "PATIENCE",
    "runtime",
    "scenario_args",
    "make_suite",
    "Collector",
    "records",
    "start_nodes",
    "wait_until",
]
