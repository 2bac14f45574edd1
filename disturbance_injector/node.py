"""ROS 2 node ``disturbance_injector``: publishes ω(t) on ``/disturbance``
(geometry_msgs/AccelStamped, accel.linear [m/s²]), stamped, at ``publish_rate_hz`` on the
node's clock; lock-step: one sample per ``/clock`` value on its period grid (t = 0 included).

    disturbance_injector --ros-args --params-file scenarios/puma_butterfly_linear.yaml
"""

from __future__ import annotations

from typing import Any

import ros2_runtime as rt
from ros2_runtime.suite import QOS_RELIABLE, GridPublisher, declare, run_node, set_stamp

from .disturbances import Disturbance, disturbance_from_params

__all__ = ["DisturbanceInjectorNode", "main", "PARAMETERS"]

PARAMETERS: dict[str, Any] = {
    "kind": "none",
    "task_dim": 3,
    "amplitude": [],
    "frequency": [],
    "rate": [],
    "phase": [],
    "low": [],
    "high": [],
    "seed": 0,
    "period": 0.001,
    "start_time": 0.0,
    "publish_rate_hz": 1000.0,
    "lockstep": True,
    "match_timeout": 30.0,
}
_TYPES = {k: rt.ParameterType.DOUBLE_ARRAY for k in ("amplitude", "frequency", "rate", "phase", "low", "high")}


class DisturbanceInjectorNode:
    def __init__(self, node: Any) -> None:
        self.node = node
        p = declare(node, PARAMETERS, _TYPES)
        self.disturbance: Disturbance = disturbance_from_params(p, int(p["task_dim"]))
        rate = float(p["publish_rate_hz"])
        if not rate > 0:
            raise ValueError(f"parameter 'publish_rate_hz' must be > 0, got {rate}")
        self.period_ns = int(round(1e9 / rate))
        self.Accel = rt.get_message_type("geometry_msgs/msg/AccelStamped")
        self.pub = node.create_publisher(self.Accel, "/disturbance", QOS_RELIABLE(100))
        self.published = 0
        node.get_logger().info(f"disturbance {self.disturbance.kind!r} ({self.disturbance.dim}-D) at "
                               f"{rate:g} Hz on /disturbance")
        self.match_timeout = float(p["match_timeout"])
        self.grid = GridPublisher(node, self.pub, "/disturbance", self.period_ns, self.publish_at, bool(p["lockstep"]))
        self.matched, self.unmatched, self.start = self.grid.matched, self.grid.unmatched, self.grid.start

    def publish_at(self, t_ns: int, t: float) -> None:
        w = self.disturbance(t)
        msg = self.Accel()
        set_stamp(msg.header.stamp, t_ns)
        msg.accel.linear.x = float(w[0])
        msg.accel.linear.y = float(w[1]) if w.size > 1 else 0.0
        msg.accel.linear.z = float(w[2]) if w.size > 2 else 0.0
        self.pub.publish(msg)
        self.published += 1


def main(argv: list[str] | None = None) -> int:
    return run_node("disturbance_injector", DisturbanceInjectorNode, argv)
