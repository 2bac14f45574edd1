"""ROS 2 node ``disturbance_injector``: publishes ω(t) on ``/disturbance``
(geometry_msgs/AccelStamped, accel.linear [m/s²]), stamped, at ``publish_rate_hz`` on the
node's clock; lock-step: at each ``/clock`` value the samples of its period grid up to
``lookahead`` ahead of it (t = 0 included), a burst per ``/clock``.
Real-time with ``kind: none`` the zero goes out at ``idle_rate_hz`` (10 Hz) only: its consumers
hold the newest ω, and a 1 kHz stream of zeros costs a wake-up per period in three processes.

    disturbance_injector --ros-args --params-file scenarios/puma_butterfly_linear.yaml
    disturbance_injector --help
"""

from __future__ import annotations

from typing import Any

import ros2_runtime as rt
from node_suite import QOS_RELIABLE, GridPublisher, GridSamples, lookahead_spec, run_node, set_stamp
from robot_model import ROBOT_PARAMETERS, model_from_params
from ros2_runtime.interfaces import Node
from ros2_runtime.schema import Schema, Spec

from .disturbances import DISTURBANCES, Disturbance, disturbance_from_params

__all__ = ["DisturbanceInjectorNode", "main", "PARAMETERS", "SCHEMA"]

_POS: dict[str, Any] = {"low": 0.0, "low_open": True}
_LIST = "per task coordinate (empty: the paper's default)"

#: Every parameter of the node (the robot's ones decide the default task dimension).
SCHEMA = Schema.from_table(ROBOT_PARAMETERS, read_only=True, types={"joints": "string[]"}) + Schema(
    [
        Spec(
            "kind",
            "none",
            "",
            "ω(t): the paper's disturbances",
            choices=DISTURBANCES,
            read_only=True,
        ),
        Spec(
            "task_dim",
            0,
            "",
            "task dimension of ω (2: planar xy, 3: position); 0: the robot's",
            low=0,
            high=3,
            read_only=True,
        ),
        Spec(
            "amplitude",
            [],
            "m/s²",
            f"constant/sine/exponential/linear amplitude, {_LIST}",
            type="double[]",
            read_only=True,
        ),
        Spec("frequency", [], "rad/s", f"sine frequency, {_LIST}", type="double[]", read_only=True),
        Spec(
            "rate",
            [],
            "1/s",
            f"exponential rate / linear slope, {_LIST}",
            type="double[]",
            read_only=True,
        ),
        Spec("phase", [], "rad", f"sine phase, {_LIST}", type="double[]", read_only=True),
        Spec("low", [], "m/s²", f"random: lower bound, {_LIST}", type="double[]", read_only=True),
        Spec("high", [], "m/s²", f"random: upper bound, {_LIST}", type="double[]", read_only=True),
        Spec("seed", 0, "", "random: seed (runs are reproducible)", read_only=True),
        Spec("period", 0.001, "s", "random: a new value every period", read_only=True, **_POS),
        Spec("start_time", 0.0, "s", "ω = 0 before this time", read_only=True, low=0.0),
        Spec("publish_rate_hz", 1000.0, "Hz", "samples per second", read_only=True, **_POS),
        Spec(
            "idle_rate_hz",
            10.0,
            "Hz",
            "real-time, kind none (ω ≡ 0): samples per second instead of publish_rate_hz (the "
            "controller and the plant hold the newest ω, so a zero needs no 1 kHz stream)",
            read_only=True,
            **_POS,
        ),
        lookahead_spec(),
        Spec(
            "lockstep",
            True,
            "",
            "samples per /clock value, up to `lookahead` ahead of it; false: a timer on the "
            "node's clock",
            read_only=True,
        ),
        Spec(
            "epoch",
            0.0,
            "s",
            "real-time: ω's t = 0 at this time of the node's clock (e.g. `date +%s.%N` at "
            "launch), so that a restart with the same command line goes on where ω is; 0: "
            "the first tick",
            low=0.0,
            read_only=True,
        ),
        Spec(
            "base_dir", ".", "", "relative robot_description_file paths start here", read_only=True
        ),
        Spec(
            "match_timeout",
            30.0,
            "s",
            "give up (exit 2) if no subscriber is matched by then",
            **_POS,
        ),
    ]
)

#: Node parameters (not the robot's) by name → default (the scenario loader's key list).
PARAMETERS: dict[str, Any] = {s.name: s.default for s in SCHEMA if s.name not in ROBOT_PARAMETERS}


class DisturbanceInjectorNode:
    def __init__(self, node: Node) -> None:
        self.node = node
        p = SCHEMA.declare(node)
        dim = int(p["task_dim"])
        if dim == 0:  # the robot's task dimension (loads the robot file: its task decides)
            dim = model_from_params(p, p["base_dir"]).m
        elif dim == 1:
            raise ValueError(
                "parameter 'task_dim' must be 2 (planar xy), 3 (position) or 0 (the robot's), got 1"
            )
        self.disturbance: Disturbance = disturbance_from_params(p, dim)
        rate = float(p["publish_rate_hz"])
        if not p["lockstep"] and self.disturbance.kind == "none":
            rate = min(rate, float(p["idle_rate_hz"]))
        self.period_ns = int(round(1e9 / rate))
        self.Accel = rt.get_message_type("geometry_msgs/msg/AccelStamped")
        self.pub = node.create_publisher(self.Accel, "disturbance", QOS_RELIABLE(100))
        self.published = 0
        self.samples = (
            GridSamples(self.disturbance.sample, self.period_ns) if p["lockstep"] else None
        )
        node.get_logger().info(
            f"disturbance {self.disturbance.kind!r} ({self.disturbance.dim}-D) at "
            f"{rate:g} Hz on /disturbance"
        )
        self.match_timeout = float(p["match_timeout"])
        self.grid = GridPublisher(
            node,
            self.pub,
            node.resolve_topic_name("disturbance"),
            self.period_ns,
            self.publish_at,
            bool(p["lockstep"]),
            epoch_ns=int(round(float(p["epoch"]) * 1e9)),
            ahead_ns=int(round(float(p["lookahead"]) * 1e9)),
        )
        self.matched, self.unmatched, self.start = (
            self.grid.matched,
            self.grid.unmatched,
            self.grid.start,
        )

    def publish_at(self, t_ns: int, t: float) -> None:
        if self.samples is not None:  # lock-step: the grid's samples, a chunk at a time
            ws, j = self.samples.at(t_ns)
            w = ws[j]
        else:
            w = self.disturbance(t)
        msg = self.Accel()
        set_stamp(msg.header.stamp, t_ns)
        msg.accel.linear.x = float(w[0])
        msg.accel.linear.y = float(w[1]) if w.size > 1 else 0.0
        msg.accel.linear.z = float(w[2]) if w.size > 2 else 0.0
        self.pub.publish(msg)
        self.published += 1


def main(argv: list[str] | None = None) -> int:
    return run_node("disturbance_injector", DisturbanceInjectorNode, argv, schema=SCHEMA)
