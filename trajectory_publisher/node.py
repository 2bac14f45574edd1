"""ROS 2 node ``trajectory_publisher``: publishes r_d, ṙ_d, r̈_d of the configured path on
``/reference`` (trajectory_msgs/MultiDOFJointTrajectory, msgs_conventions.md), stamped, at
``publish_rate_hz`` on the node's clock. With ``horizon_period`` > 0 (the default) one message
every ``horizon_period`` carries the knots of the next two such periods, 1/``publish_rate_hz``
apart (``time_from_start``), which the controller interpolates at its states' stamps, or, in
lock-step, takes exactly at them (fewer messages and wake-ups at 1 kHz). In lock-step mode the
messages of its period grid (t = 0 included) go out at each ``/clock`` value, up to
``lookahead`` ahead of it; otherwise on a timer.

    trajectory_publisher --ros-args --params-file scenarios/puma_butterfly.yaml
    trajectory_publisher --help
"""

from __future__ import annotations

from typing import Any

import numpy as np

import ros2_runtime as rt
from node_suite import (
    QOS_LATCHED,
    QOS_RELIABLE,
    GridPublisher,
    GridSamples,
    lookahead_spec,
    run_node,
    set_stamp,
)
from ros2_runtime.interfaces import Node
from ros2_runtime.schema import Schema, Spec

from .paths import PATHS, Path, path_from_params

__all__ = ["TrajectoryPublisherNode", "main", "PARAMETERS", "SCHEMA", "fill_reference"]

_POS: dict[str, Any] = {"low": 0.0, "low_open": True}

#: Every parameter of the node.
SCHEMA = Schema(
    [
        Spec(
            "path",
            "butterfly",
            "",
            "the path: (20) butterfly, (21) triangle, (23) circle, or sampled (a CSV file)",
            choices=PATHS,
            read_only=True,
        ),
        Spec(
            "path_file",
            "",
            "",
            "sampled: CSV of t, x, y[, z] (relative to base_dir)",
            read_only=True,
        ),
        Spec(
            "path_time_scale",
            1.0,
            "",
            "time scale of the paper's paths (2 = twice as slow)",
            read_only=True,
            **_POS,
        ),
        Spec("publish_rate_hz", 1000.0, "Hz", "samples per second", read_only=True, **_POS),
        Spec(
            "horizon_period",
            0.01,
            "s",
            "one message per this period with the knots (1/publish_rate_hz apart) of the next "
            "two periods; 0: one sample per message at publish_rate_hz",
            low=0.0,
            read_only=True,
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
            "real-time: the path's t = 0 at this time of the node's clock (e.g. "
            "`date +%s.%N` at launch), so that a restart with the same command line goes on "
            "where the path is; 0: the first tick",
            low=0.0,
            read_only=True,
        ),
        Spec("base_dir", ".", "", "relative path_file paths start here", read_only=True),
        Spec(
            "path_preview",
            20.0,
            "s",
            "length of the whole path published once, latched, on "
            "~/path (nav_msgs/Path, for RViz or Foxglove); 0: none",
            low=0.0,
            read_only=True,
        ),
        Spec("frame_id", "world", "", "frame of ~/path (the task's base frame)", read_only=True),
        Spec(
            "match_timeout",
            30.0,
            "s",
            "give up (exit 2) if no subscriber is matched by then",
            **_POS,
        ),
    ]
)

#: By name → default (the scenario loader's key list).
PARAMETERS: dict[str, Any] = {s.name: s.default for s in SCHEMA}


def fill_reference(
    msg: Any, t_ns: int, r, rd, rdd, types: dict[str, type], knot_ns: int = 0
) -> Any:
    """Fill a MultiDOFJointTrajectory with one sample (planar paths: z = 0), or, given (K, dim)
    arrays, with K points ``knot_ns`` apart (``time_from_start`` = k·knot_ns)."""

    def vec(v, x):
        v.x = float(x[0])
        v.y = float(x[1])
        v.z = float(x[2]) if len(x) > 2 else 0.0
        return v

    def point(r, rd, rdd, k):
        pt = types["point"]()
        tf = types["transform"]()
        vec(tf.translation, r)
        vel = types["twist"]()
        vec(vel.linear, rd)
        acc = types["twist"]()
        vec(acc.linear, rdd)
        pt.transforms = [tf]
        pt.velocities = [vel]
        pt.accelerations = [acc]
        if k:
            set_stamp(pt.time_from_start, k * knot_ns)
        return pt

    set_stamp(msg.header.stamp, t_ns)
    msg.joint_names = ["tip"]
    if np.ndim(r) == 2:
        msg.points = [point(r[k], rd[k], rdd[k], k) for k in range(len(r))]
    else:
        msg.points = [point(r, rd, rdd, 0)]
    return msg


class TrajectoryPublisherNode:
    def __init__(self, node: Node) -> None:
        self.node = node
        p = SCHEMA.declare(node)
        self.path: Path = path_from_params(p, p["base_dir"])
        rate = float(p["publish_rate_hz"])
        self.period_ns = int(round(1e9 / rate))
        self.knots, grid_ns = 1, self.period_ns
        horizon = float(p["horizon_period"])
        if horizon > 0:
            per = horizon * rate
            if abs(per - round(per)) > 1e-6 or round(per) < 1:
                raise ValueError(
                    f"parameter 'horizon_period' ({horizon:g} s) must be a whole number of "
                    f"knots 1/publish_rate_hz = {1 / rate:g} s apart"
                )
            grid_ns = int(round(per)) * self.period_ns
            self.knots = 2 * int(round(per)) + 1  # covers two publication periods
        self.knot_offsets = np.arange(self.knots) * self.period_ns
        self.types = {
            "msg": rt.get_message_type("trajectory_msgs/msg/MultiDOFJointTrajectory"),
            "point": rt.get_message_type("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"),
            "transform": rt.get_message_type("geometry_msgs/msg/Transform"),
            "twist": rt.get_message_type("geometry_msgs/msg/Twist"),
        }
        self.pub = node.create_publisher(self.types["msg"], "reference", QOS_RELIABLE(100))
        self.published = 0
        self.samples = (
            GridSamples(self.path.sample, self.period_ns)
            if p["lockstep"] and self.knots == 1
            else None
        )
        self.match_timeout = float(p["match_timeout"])
        self.grid = GridPublisher(
            node,
            self.pub,
            node.resolve_topic_name("reference"),
            grid_ns,
            self.publish_at,
            bool(p["lockstep"]),
            epoch_ns=int(round(float(p["epoch"]) * 1e9)),
            ahead_ns=int(round(float(p["lookahead"]) * 1e9)),
        )
        self.matched, self.unmatched = self.grid.matched, self.grid.unmatched
        self.preview_s = float(p["path_preview"])
        self.frame_id = str(p["frame_id"])
        self.path_pub = (
            node.create_publisher(rt.get_message_type("nav_msgs/msg/Path"), "~/path", QOS_LATCHED)
            if self.preview_s > 0
            else None
        )

    def start(self) -> None:
        if self.path_pub is not None:
            self.path_pub.publish(self.path_message())
        self.grid.start()

    def path_message(self, spacing_s: float = 0.01) -> Any:
        """The whole path over ``path_preview`` s as nav_msgs/Path (one pose per 10 ms, z = 0
        for planar paths, identity orientation), stamped with the node's clock."""
        Path_ = rt.get_message_type("nav_msgs/msg/Path")
        Pose = rt.get_message_type("geometry_msgs/msg/PoseStamped")
        ts = np.arange(0.0, self.preview_s + 1e-12, spacing_s)
        r = self.path.sample(ts)[0]
        msg = Path_()
        msg.header.frame_id = self.frame_id
        set_stamp(msg.header.stamp, self.node.get_clock().now().nanoseconds)
        poses = []
        for row in r:
            ps = Pose()
            ps.header.frame_id = self.frame_id
            ps.pose.position.x = float(row[0])
            ps.pose.position.y = float(row[1])
            ps.pose.position.z = float(row[2]) if row.size > 2 else 0.0
            poses.append(ps)
        msg.poses = poses
        return msg

    def publish_at(self, t_ns: int, t: float) -> None:
        if self.samples is not None:  # lock-step: the grid's samples, a chunk at a time
            (r, rd, rdd), j = self.samples.at(t_ns)
            msg = fill_reference(self.types["msg"](), t_ns, r[j], rd[j], rdd[j], self.types)
        elif self.knots == 1:
            s = self.path(t)
            msg = fill_reference(self.types["msg"](), t_ns, s.r, s.rd, s.rdd, self.types)
        else:
            since = t_ns - self.grid.origin_ns  # t of knot 0 [ns]; before t = 0: the start
            r, rd, rdd = self.path.sample(np.maximum(since + self.knot_offsets, 0) * 1e-9)
            msg = fill_reference(self.types["msg"](), t_ns, r, rd, rdd, self.types, self.period_ns)
        self.pub.publish(msg)
        self.published += 1


def main(argv: list[str] | None = None) -> int:
    return run_node("trajectory_publisher", TrajectoryPublisherNode, argv, schema=SCHEMA)
