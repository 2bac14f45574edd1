"""ROS 2 node ``rnn_controller``: scheme (10) on a robot's effort interface.

Subscribes ``/joint_states`` (matched by joint name), ``/reference`` and, when ω enters b0,
``/disturbance``; publishes ``/effort_controller/commands`` (std_msgs/Float64MultiArray,
``data[i]`` → ``joints[i]``, as ros2_control's JointGroupEffortController takes it), the
per-instant record ``/rnn_controller/state``, the run's metadata ``/rnn_controller/config``
(latched JSON) and ``/diagnostics``. The behaviour is :class:`~rnn_controller.loop.ControlLoop`;
this shell declares the parameters (:data:`SCHEMA`), converts messages to values and back, and
owns the timers and QoS. Contract: msgs_conventions.md.

    rnn_controller --ros-args --params-file scenarios/puma_butterfly.yaml
    rnn_controller --help
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

import ros2_runtime as rt
from node_suite import (
    QOS_LATCHED,
    QOS_RELIABLE,
    Awaits,
    Ready,
    robot_description_from_graph,
    run_node,
    set_stamp,
    stamp_ns,
)
from robot_model import ROBOT_PARAMETERS, model_from_params, robot_given
from ros2_runtime.convert import byte_value, float64_multi_array_from_numpy
from ros2_runtime.interfaces import Node
from ros2_runtime.schema import Schema, Spec

from .config import PARAMETERS as CONTROL_PARAMETERS
from .config import PER_JOINT, ControllerConfig, run_meta
from .controller import Controller
from .loop import Command, ControlLoop, Envelope
from .tuning import retune, urdf_limits, widest_limits

__all__ = ["RnnControllerNode", "main", "SCHEMA", "ROBOT_SCHEMA", "NODE_PARAMETERS"]

#: The parameters that choose the robot (shared with plant_sim): fixed on a running node.
ROBOT_SCHEMA = Schema.from_table(ROBOT_PARAMETERS, read_only=True, types={"joints": "string[]"})

_NODE_SPECS = [
    Spec(
        "lockstep",
        True,
        "",
        "act once per joint state at its exact stamp (simulation); false: "
        "a timer at control_rate_hz on the wall clock (a real arm)",
        read_only=True,
    ),
    Spec(
        "state_timeout",
        0.1,
        "s",
        "real-time: no joint state newer than this → the safe command",
        low=0.0,
        low_open=True,
    ),
    Spec(
        "reference_timeout",
        0.05,
        "s",
        "real-time: how far a /reference sample may be advanced to the state's stamp",
        low=0.0,
        low_open=True,
    ),
    Spec(
        "disturbance_required",
        False,
        "",
        "wait for /disturbance (at start-up and, in "
        "lock-step, for each instant); default: the value of lockstep",
    ),
    Spec(
        "diagnostics_window",
        1.0,
        "s",
        "a problem keeps the /diagnostics level up this long",
        low=0.0,
        low_open=True,
    ),
    Spec(
        "match_timeout",
        30.0,
        "s",
        "give up (exit 2) if the peers are not matched by then",
        low=0.0,
        low_open=True,
    ),
    Spec(
        "safe_blend_time",
        0.05,
        "s",
        "real-time: entering and leaving the safe command blends "
        "the torque over this time (0: switch at once)",
        low=0.0,
    ),
    Spec(
        "command_trigger",
        "state",
        "",
        "real-time: 'state' computes each command when its joint state arrives, the timer a "
        "deadline; 'timer' computes on a free-running control_rate_hz timer, on the newest "
        "state (steadier periods, a longer wait for the tick)",
        choices=("state", "timer"),
        read_only=True,
    ),
    Spec(
        "safe_resume_periods",
        10,
        "",
        "real-time: control periods in a row before blending "
        "back out of the safe command (hysteresis)",
        low=1,
    ),
    Spec(
        "plausible_position_margin",
        1.0,
        "rad",
        "joint states beyond the angle limits (the "
        "wider of the robot file's and θ±) by more than this are dropped",
        low=0.0,
        read_only=True,
    ),
    Spec(
        "plausible_velocity_factor",
        3.0,
        "",
        "joint states faster than this × the velocity limits are dropped",
        low=1.0,
        read_only=True,
    ),
    Spec(
        "stamp_tolerance",
        0.5,
        "s",
        "real-time: samples stamped further ahead of the node's clock are dropped",
        low=0.0,
        low_open=True,
        read_only=True,
    ),
    Spec(
        "command_topic",
        "effort_controller/commands",
        "",
        "the effort command topic (relative: in the node's namespace)",
        read_only=True,
    ),
    Spec("scenario", "", "", "scenario name, copied into /rnn_controller/config"),
    Spec("transient", 5.0, "s", "analysis: tracking is judged after this time", low=0.0),
    Spec("base_dir", ".", "", "relative robot_description_file paths start here", read_only=True),
]

#: Node-only parameters (not the controller's configuration), by name → default.
NODE_PARAMETERS: dict[str, Any] = {s.name: s.default for s in _NODE_SPECS}


def _control_spec(name: str, default: Any, doc: str) -> Spec:
    if name in PER_JOINT or name == "rest_posture":
        return Spec(name, [] if default is None else default, description=doc, type="double[]")
    return Spec(name, default, description=doc, read_only=name == "control_rate_hz")


#: Every parameter of the node, in declaration order (robot, controller, node).
SCHEMA = (
    ROBOT_SCHEMA
    + Schema(_control_spec(n, d, doc) for n, (d, doc) in CONTROL_PARAMETERS.items())
    + Schema(_NODE_SPECS)
)


class RnnControllerNode(Awaits):
    """The shell around one :class:`ControlLoop` (see the module doc)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.log = node.get_logger()
        rp = ROBOT_SCHEMA.declare(node)
        lockstep = SCHEMA.declare(node, only=("lockstep",))["lockstep"]
        # Everything that does not depend on the robot first (a bad value is reported before
        # any wait for the robot), the per-joint limits once the robot's are known.
        early = SCHEMA.declare(
            node,
            {"disturbance_required": bool(lockstep)},
            only=[s.name for s in SCHEMA if s.name not in PER_JOINT],
        )
        if not robot_given(rp):  # on a ROS 2 arm: the URDF robot_state_publisher latches
            rp = {
                **rp,
                "robot_description": robot_description_from_graph(
                    node, float(early["match_timeout"])
                ),
            }
        self.model = model_from_params(rp, early["base_dir"])
        n = self.model.n
        urdf = urdf_limits(self.model)
        defaults: dict[str, Any] = {}
        for name in PER_JOINT:  # per-joint lists, n long, defaults from the URDF
            d = urdf.get(name, CONTROL_PARAMETERS[name][0])
            defaults[name] = [float(x) for x in np.broadcast_to(np.asarray(d, float), (n,))]
        defaults["disturbance_required"] = bool(early["lockstep"])
        p = SCHEMA.declare(node, defaults)
        self.config = ControllerConfig.from_params(
            self.model, {k: p[k] for k in CONTROL_PARAMETERS}
        )
        controller = Controller(self.model, self.config)
        controller.warm_up()
        self.lockstep = bool(p["lockstep"])
        self.on_arrival = str(p["command_trigger"]) == "state"
        self.match_timeout = float(p["match_timeout"])
        envelope = Envelope.for_controller(
            controller,
            position_margin=float(p["plausible_position_margin"]),
            velocity_factor=float(p["plausible_velocity_factor"]),
            stamp_tolerance_s=float(p["stamp_tolerance"]),
        )
        self.loop = ControlLoop(
            controller,
            lockstep=self.lockstep,
            envelope=envelope,
            blend_s=float(p["safe_blend_time"]),
            resume_ticks=int(p["safe_resume_periods"]),
            state_timeout_ns=int(float(p["state_timeout"]) * 1e9),
            reference_timeout_ns=int(float(p["reference_timeout"]) * 1e9),
            await_omega=bool(p["disturbance_required"]),
            diagnostics_window_ns=int(float(p["diagnostics_window"]) * 1e9),
            log=self.log,
        )
        self.loop.on_level_rise = self._on_level_rise
        self.loop.armed = self.lockstep  # real-time: states are answered once the node runs
        self.timer: Any = None
        self.kick: Any = None
        self.use_omega = self.loop.use_omega
        self.need_omega = self.loop.await_omega
        # Live tuning: a set is vetted with the start-up rules, then applied between two
        # instants (the executor runs parameter services between callbacks).
        self.values = dict(p)
        self._wide = widest_limits(self.model, p)
        self._staged: tuple[ControllerConfig, dict[str, Any]] | None = None
        node.add_on_set_parameters_callback(self._vet)
        node.add_post_set_parameters_callback(self._apply)

        T = rt.get_message_type
        self.Float64MultiArray = T("std_msgs/msg/Float64MultiArray")
        self.String = T("std_msgs/msg/String")
        self.DiagArray = T("diagnostic_msgs/msg/DiagnosticArray")
        self.DiagStatus = T("diagnostic_msgs/msg/DiagnosticStatus")
        self.KeyValue = T("diagnostic_msgs/msg/KeyValue")

        self.command_topic = node.resolve_topic_name(str(p["command_topic"]))
        F = self.Float64MultiArray
        self.cmd_pub = node.create_publisher(F, str(p["command_topic"]), QOS_RELIABLE(10))
        self.state_pub = node.create_publisher(F, "~/state", QOS_RELIABLE(100))
        self.config_pub = node.create_publisher(self.String, "~/config", QOS_LATCHED)
        self.diag_pub = node.create_publisher(self.DiagArray, "/diagnostics", QOS_RELIABLE(10))
        self.subs = {
            "joint_states": node.create_subscription(
                T("sensor_msgs/msg/JointState"), "joint_states", self.on_state, QOS_RELIABLE(10)
            ),
            "reference": node.create_subscription(
                T("trajectory_msgs/msg/MultiDOFJointTrajectory"),
                "reference",
                self.on_reference,
                QOS_RELIABLE(100),
            ),
        }
        if self.use_omega:
            self.subs["disturbance"] = node.create_subscription(
                T("geometry_msgs/msg/AccelStamped"),
                "disturbance",
                self.on_disturbance,
                QOS_RELIABLE(100),
            )
        self.ready = Ready(node)
        self.meta = self._run_meta(p)
        self.cmd_layout = _layout([("joints", n)])
        self.state_layout = _layout(self.loop.packer.layout)
        self.started = False
        self._diagnostics_due = False  # real-time: publish right after the next command
        cfg = self.config
        mode = f" ({cfg.rnn.mode})" if cfg.solver == "rnn" else ""
        self.log.info(
            f"{self.model.urdf_path.stem}: joints {list(self.model.joint_names)}, tip "
            f"{self.model.tip_frame!r}, scheme {cfg.scheme}, solver {cfg.solver}{mode}, "
            f"{'lock-step' if self.lockstep else f'{1 / cfg.dt:g} Hz'}, ω "
            f"{'into b0' if self.use_omega else 'on the robot (not read)'}"
        )

    # -- live tuning -------------------------------------------------------------------------
    def _vet(self, params: list[Any]) -> "_Verdict":
        """Accept a set only under the rules of :mod:`rnn_controller.tuning` (node-only
        parameters such as the timeouts were checked by their schema already)."""
        if not any(p.name in self.values for p in params):
            return _Verdict(True, "")  # not a parameter of this node's schema (declared later)
        changes = {p.name: p.value for p in params if p.name in CONTROL_PARAMETERS}
        try:
            cfg, merged = retune(self.model, self.values, changes, self._wide)
        except Exception as exc:  # the reason goes back to the caller
            return _Verdict(False, str(exc))
        merged.update({p.name: p.value for p in params})
        self._staged = (cfg, merged)
        return _Verdict(True, "")

    def _apply(self, params: list[Any]) -> None:
        if self._staged is None:
            return
        cfg, merged = self._staged
        self._staged = None
        self.values = merged
        self.config = cfg
        self.loop.reconfigure(
            cfg,
            state_timeout_ns=int(float(merged["state_timeout"]) * 1e9),
            reference_timeout_ns=int(float(merged["reference_timeout"]) * 1e9),
        )
        self.loop.health.window_ns = int(float(merged["diagnostics_window"]) * 1e9)
        self.meta = self._run_meta(merged)
        if self.started:
            msg = self.String()
            msg.data = json.dumps(self.meta)
            self.config_pub.publish(msg)
        self.log.info("parameters set: " + ", ".join(f"{p.name}={p.value}" for p in params))

    def _run_meta(self, values: dict[str, Any]) -> dict[str, Any]:
        """/rnn_controller/config: the run's metadata and every controller parameter in force."""
        meta = run_meta(
            self.config,
            self.model,
            scenario=str(values["scenario"]),
            transient_s=float(values["transient"]),
            lockstep=self.lockstep,
        )
        meta["parameters"] = {k: values[k] for k in CONTROL_PARAMETERS}
        return meta

    # -- what tests and tools read -----------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        return self.loop.counts

    @property
    def stale(self) -> Any:
        return self.loop.stale

    @property
    def controller(self) -> Controller:
        return self.loop.controller

    # -- start-up ----------------------------------------------------------------------------
    def needs(self) -> dict[str, bool]:
        need = {f"subscriber on {self.command_topic}": self.cmd_pub.get_subscription_count() >= 1}
        for key, sub in self.subs.items():
            if key != "disturbance" or self.need_omega:
                need[f"publisher on {self.node.resolve_topic_name(key)}"] = (
                    sub.get_publisher_count() >= 1
                )
        return need

    def start(self) -> None:
        msg = self.String()
        msg.data = json.dumps(self.meta)
        self.config_pub.publish(msg)
        if not self.lockstep and not self.on_arrival:  # command_trigger 'timer': the tick
            self.tick_timer = self.node.create_timer(self.loop.period_ns * 1e-9, self.on_fixed_tick)
            self.loop.armed = True
        elif not self.lockstep:  # the deadline (re-armed by every command: loop module doc)
            self.timer = self.node.create_timer(self.loop.deadline_ns * 1e-9, self.on_timer)
            # Due at once whenever a state came in: the executor runs it after it has delivered
            # every waiting message, so the command answers the newest state of the batch.
            self.kick = self.node.create_timer(1e-9, self.on_batch)
            self.kick.cancel()
            self.loop.armed = True
        self.diag_timer = self.node.create_timer(1.0, self.on_diagnostics_timer)
        self.started = True
        self.loop.health.phase("running")
        self.ready.announce()

    def on_running(self) -> None:
        """Start-up is over (matching, tuning): measure the loop's timing from here on."""
        self.loop.restart_timing()

    # -- messages → values → commands ---------------------------------------------------------
    def _now(self) -> int:
        return int(self.node.get_clock().now().nanoseconds)

    def on_state(self, msg: Any) -> None:
        try:
            stamp, names, pos, vel = (
                stamp_ns(msg.header.stamp),
                msg.name,
                msg.position,
                msg.velocity,
            )
        except Exception as exc:  # not a JointState at all
            self.loop.counts["dropped_states"] += 1
            self.log.error(f"dropped joint state: {exc}", throttle_duration_sec=1.0)
            if self.lockstep:
                self._publish(self.loop.safe_command())
            return
        if self.lockstep:
            for cmd in self.loop.on_state(stamp, names, pos, vel, self._now()):
                self._publish(cmd)
            return
        self.loop.on_state(stamp, names, pos, vel, self._now(), answer=False)
        if self.kick is not None:
            self.kick.reset()

    def on_batch(self) -> None:
        """Real-time: the messages waiting at this wake-up are in: answer the newest state."""
        self.kick.cancel()
        for cmd in self.loop.answer_newest(self._now()):
            self._publish(cmd)

    def on_reference(self, msg: Any) -> None:
        try:
            m = self.model.m
            stamp = stamp_ns(msg.header.stamp)
            points = msg.points
            if len(points) > 1:  # a horizon: knots at stamp + time_from_start
                stamps = [stamp + stamp_ns(p.time_from_start) for p in points]
                rows = []  # one (r_d, ṙ_d, r̈_d) row of 9 numbers per knot
                for p in points:
                    t, v, a = (
                        p.transforms[0].translation,
                        p.velocities[0].linear,
                        p.accelerations[0].linear,
                    )
                    rows.append((t.x, t.y, t.z, v.x, v.y, v.z, a.x, a.y, a.z))
                knots = np.array(rows, dtype=np.float64).reshape(len(points), 3, 3)[:, :, :m]
                r, rd, rdd = (np.ascontiguousarray(knots[:, j]) for j in range(3))
            else:
                pt = points[0]
                r = _vec(pt.transforms[0].translation, m)
                rd = _vec(pt.velocities[0].linear, m)
                rdd = _vec(pt.accelerations[0].linear, m)
        except Exception as exc:  # malformed sample: dropped, never raised
            self.loop.dropped_sample("/reference", exc)
            return
        if len(points) > 1:
            cmds = self.loop.on_references(stamps, r, rd, rdd, self._now())
        else:
            cmds = self.loop.on_reference(stamp, r, rd, rdd, self._now())
        for cmd in cmds:
            self._publish(cmd)

    def on_disturbance(self, msg: Any) -> None:
        try:
            w = _vec(msg.accel.linear, self.model.m)
            stamp = stamp_ns(msg.header.stamp)
        except Exception as exc:
            self.loop.dropped_sample("/disturbance", exc)
            return
        for cmd in self.loop.on_disturbance(stamp, w, self._now()):
            self._publish(cmd)

    def on_fixed_tick(self) -> None:
        """command_trigger 'timer': one command per tick, on the newest state."""
        self._publish(self.loop.on_tick(self._now(), every=True))

    def on_timer(self) -> None:
        cmd = self.loop.on_tick(self._now())
        if cmd is not None:
            self._publish(cmd)

    def _publish(self, cmd: Command) -> None:
        msg = float64_multi_array_from_numpy(self.Float64MultiArray, cmd.tau)
        msg.layout = self.cmd_layout
        self.cmd_pub.publish(msg)
        if self.timer is not None:
            self.timer.reset()  # the deadline counts from this command
        if cmd.record is not None:
            rec = float64_multi_array_from_numpy(self.Float64MultiArray, cmd.record)
            rec.layout = self.state_layout
            self.state_pub.publish(rec)
        if self._diagnostics_due:  # in the gap before the next state, not in its way
            self._diagnostics_due = False
            self.publish_diagnostics()

    def on_diagnostics_timer(self) -> None:
        """Once a second. Real-time: the status goes out right after the next command (a
        summary costs ≈ 0.5 ms; inside that gap it delays no state), or at the next tick if no
        command went out within the second."""
        if self.lockstep or self._diagnostics_due:
            self._diagnostics_due = False
            self.publish_diagnostics()
        else:
            self._diagnostics_due = True

    def _on_level_rise(self) -> None:
        if self.started:  # a worse condition is published at once, not at the next 1 Hz tick
            self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        level, message, values = self.loop.diagnostics()
        st = self.DiagStatus()
        st.level = byte_value(st, level)
        st.name = self.node.get_fully_qualified_name()
        st.message = message
        st.hardware_id = self.model.urdf_path.stem
        kvs = []
        for k, v in values.items():
            kv = self.KeyValue()
            kv.key, kv.value = k, v
            kvs.append(kv)
        st.values = kvs
        arr = self.DiagArray()
        set_stamp(arr.header.stamp, self._now())
        arr.status = [st]
        self.diag_pub.publish(arr)


class _Verdict:
    """The answer of an on-set callback (read as rcl_interfaces/SetParametersResult)."""

    def __init__(self, successful: bool, reason: str) -> None:
        self.successful, self.reason = successful, reason


def _vec(v: Any, m: int) -> np.ndarray:
    return np.array([v.x, v.y, v.z][:m], dtype=np.float64)


def _layout(fields: list[tuple[str, int]]) -> Any:
    Layout = rt.get_message_type("std_msgs/msg/MultiArrayLayout")
    Dim = rt.get_message_type("std_msgs/msg/MultiArrayDimension")
    lay = Layout()
    dims = []
    for label, size in fields:
        d = Dim()
        d.label, d.size, d.stride = label, int(size), int(size)
        dims.append(d)
    lay.dim = dims
    lay.data_offset = 0
    return lay


def main(argv: list[str] | None = None) -> int:
    return run_node("rnn_controller", RnnControllerNode, argv, schema=SCHEMA)
