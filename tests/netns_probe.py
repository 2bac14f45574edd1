"""Prints one line per sample received on /joint_states and /effort_controller/commands, for
tests that watch a suite from inside a network namespace: ``TOPIC WALL_S V...`` where WALL_S
is the receive time (time.time(), s) and V the velocities (joint states) or torques
(commands). Stops on SIGINT or SIGTERM (the runtime's handlers).

    python tests/netns_probe.py [--ros-args ...]
"""

from __future__ import annotations

import sys
import time
from typing import Any

import ros2_runtime as rt
from node_suite import QOS_RELIABLE


def main() -> int:
    rt.init(sys.argv)
    node = rt.create_node("netns_probe")
    out = sys.stdout

    def line(topic: str, values: Any) -> None:
        out.write(f"{topic} {time.time():.6f} " + " ".join(f"{v:.17g}" for v in values) + "\n")

    node.create_subscription(
        rt.get_message_type("sensor_msgs/msg/JointState"),
        "/joint_states",
        lambda m: line("/joint_states", m.velocity),
        QOS_RELIABLE(100),
    )
    node.create_subscription(
        rt.get_message_type("std_msgs/msg/Float64MultiArray"),
        "/effort_controller/commands",
        lambda m: line("/effort_controller/commands", m.data),
        QOS_RELIABLE(100),
    )
    print("READY", flush=True)
    try:
        while rt.ok():
            rt.spin_once([node], timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    out.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
