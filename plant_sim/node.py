"""ROS 2 node ``plant_sim``: the simulated robot (Pinocchio forward dynamics).

Subscribes the effort command (std_msgs/Float64MultiArray, ``data[i]`` → joint i of the URDF's
order, as a JointGroupEffortController would apply it) and, when ω acts on the robot,
``/disturbance``; publishes ``/joint_states`` and ``/clock`` (it owns sim time) and
``/diagnostics``. Contract: msgs_conventions.md.

Lock-step (``lockstep: true``): per step publish ``/clock`` = t_k (every ``clock_period`` of sim
time, and at a step it has waited 0.2 s for) and the state stamped t_k, wait for one command
(``command_timeout`` s of wall time at most, then exit 1 with one line naming what did not
arrive: the topic, the node that published it when the run started and
whether it is gone from the graph, and, when that node is still there, which of its own inputs
lost their publisher), integrate to t_{k+1}. Real-time: a wall-clock timer at the step
integrates under the newest valid command; a command older than ``stale_command_timeout`` is
replaced by zero torque (``stale_command: zero``) or kept (``hold``). Either way the run starts
only once every node of ``expected_nodes`` has announced on ``/sim/ready`` that it is matched
(real-time with ``epoch``: and that instant of the node's clock has come, the publishers' t = 0),
and ends (exit 0) after ``duration`` s of sim time. Real-time, the final line also counts the
plant's own late periods (joint states more than 1.5 periods apart: the arm stand-in's share of
a late control period).

The stepping is :class:`~plant_sim.stepper.PlantStepper`; this shell declares the parameters
(:data:`SCHEMA`), converts messages and owns the timers.

    plant_sim --ros-args --params-file scenarios/puma_butterfly.yaml
    plant_sim --help
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import ros2_runtime as rt
from node_suite import (
    QOS_CLOCK_PUB,
    QOS_LATCHED,
    QOS_RELIABLE,
    READY_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    Awaits,
    ReadyWatch,
    robot_description_from_graph,
    run_node,
    set_stamp,
    stamp_ns,
)
from robot_model import ROBOT_PARAMETERS, model_from_params, robot_given
from ros2_runtime.convert import (
    float64_multi_array_to_numpy,
    joint_state_from_numpy,
    parameter_value,
)
from ros2_runtime.graph import GraphQueries, graph_view
from ros2_runtime.interfaces import Node
from ros2_runtime.schema import Schema, Spec

from .plant import INTEGRATORS, Plant, PlantError
from .schedule import ParameterChange, parse_parameter_changes
from .stepper import STALE_COMMANDS, PlantStepper, Step

__all__ = ["PlantSimNode", "main", "PARAMETERS", "SCHEMA"]

_POS: dict[str, Any] = {"low": 0.0, "low_open": True}

#: Every parameter of the node (the robot's first), in declaration order.
SCHEMA = Schema.from_table(ROBOT_PARAMETERS, read_only=True, types={"joints": "string[]"}) + Schema(
    [
        Spec(
            "initial_position",
            [],
            "rad",
            "θ(0) in the robot's joint order (default: zeros)",
            type="double[]",
            read_only=True,
        ),
        Spec(
            "initial_velocity",
            [],
            "rad/s",
            "θ̇(0) (default: zeros)",
            type="double[]",
            read_only=True,
        ),
        Spec("substeps", 1, "", "integrator sub-steps per plant step", low=1, read_only=True),
        Spec(
            "integrator",
            "rk4",
            "",
            "rk4: classical RK4, torque held over the step; euler: semi-implicit Euler",
            choices=tuple(INTEGRATORS),
            read_only=True,
        ),
        Spec(
            "control_rate_hz",
            1000.0,
            "Hz",
            "plant steps per second (one per control period)",
            read_only=True,
            **_POS,
        ),
        Spec(
            "publish_rate_hz",
            1000.0,
            "Hz",
            "real-time: /joint_states rate (≤ control_rate_hz)",
            read_only=True,
            **_POS,
        ),
        Spec(
            "lockstep",
            True,
            "",
            "step only when the command for the current state has arrived "
            "(deterministic); false: a wall-clock timer",
            read_only=True,
        ),
        Spec("duration", 20.0, "s", "sim time to run, then exit 0", read_only=True, **_POS),
        Spec(
            "command_timeout",
            10.0,
            "s",
            "lock-step: wall time to wait for a command, then exit 1 naming what did not arrive",
            **_POS,
        ),
        Spec(
            "stale_command_timeout",
            0.05,
            "s",
            "real-time: a command older than this is stale",
            **_POS,
        ),
        Spec(
            "stale_command",
            "brake",
            "",
            "real-time, once the command is stale: brake (hold the "
            "posture, as a real arm's brakes do), zero (zero torque: the arm falls or coasts), or "
            "hold (keep applying the last command)",
            choices=STALE_COMMANDS,
        ),
        Spec(
            "omega_placement",
            "b0",
            "",
            "plant: ω acts on the robot (θ̈ += J⁺ω); b0: the "
            "controller adds it, the plant ignores /disturbance",
            choices=("b0", "plant"),
            read_only=True,
        ),
        Spec(
            "expected_nodes",
            ["trajectory_publisher", "disturbance_injector", "rnn_controller"],
            "",
            "nodes that must announce on /sim/ready before step 0",
            type="string[]",
            read_only=True,
        ),
        Spec(
            "command_topic",
            "effort_controller/commands",
            "",
            "the effort command topic (relative: in the node's namespace)",
            read_only=True,
        ),
        Spec(
            "match_timeout",
            30.0,
            "s",
            "give up (exit 2) if the peers are not matched by then",
            **_POS,
        ),
        Spec(
            "epoch",
            0.0,
            "s",
            "real-time: take the first step at this time of the node's clock (the publishers' "
            "`epoch`, e.g. `date +%s.%N` plus a few seconds), so that the arm and the path start "
            "together without /clock; 0: as soon as the peers are ready",
            low=0.0,
            read_only=True,
        ),
        Spec(
            "clock_period",
            0.01,
            "s",
            "lock-step: /clock every this much sim time (whole steps; 0: every step) — the "
            "publishers send their samples `lookahead` ahead of it — and at any step the plant "
            "has waited 0.2 s for",
            low=0.0,
            read_only=True,
        ),
        Spec(
            "publish_clock",
            True,
            "",
            "real-time: also publish /clock with the time it stamps (lock-step: each clock_period)",
            read_only=True,
        ),
        Spec(
            "parameter_changes",
            [],
            "",
            "lock-step: changes 'T NODE NAME VALUE' the plant sets "
            "over NODE's ~/set_parameters before it publishes the state of the first instant ≥ T s "
            "(plant_sim/schedule.py)",
            type="string[]",
            read_only=True,
        ),
        Spec(
            "base_dir", ".", "", "relative robot_description_file paths start here", read_only=True
        ),
    ]
)

#: Node parameters (not the robot's) by name → default (the scenario loader's key list).
PARAMETERS: dict[str, Any] = {s.name: s.default for s in SCHEMA if s.name not in ROBOT_PARAMETERS}


class PlantSimNode(Awaits):
    """The shell around one :class:`PlantStepper` (see the module doc)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.log = node.get_logger()
        p = SCHEMA.declare(node)
        xml = str(p["robot_description"])
        from_graph = not robot_given(p)
        if from_graph:
            xml = robot_description_from_graph(node, float(p["match_timeout"]))
            p = {**p, "robot_description": xml}
        self.model = model_from_params(p, p["base_dir"])
        # Viewers and controllers take the robot from the graph: latch the URDF it loaded
        # (not one it took from the graph itself, which someone else already publishes).
        self.description_pub = None
        if not from_graph:
            String = rt.get_message_type("std_msgs/msg/String")
            self.description_pub = node.create_publisher(
                String, ROBOT_DESCRIPTION_TOPIC, QOS_LATCHED
            )
            msg = String()
            msg.data = xml or self.model.urdf_path.read_text(encoding="utf-8")
            self.description_pub.publish(msg)
        n = self.model.n
        q0 = p["initial_position"] or [0.0] * n
        v0 = p["initial_velocity"] or [0.0] * n
        self.plant = Plant(
            self.model, q0, v0, substeps=int(p["substeps"]), integrator=str(p["integrator"])
        )
        rate = float(p["control_rate_hz"])
        step_ns = int(round(1e9 / rate))
        self.dt = step_ns / 1e9
        pub_rate = float(p["publish_rate_hz"])
        if not pub_rate <= rate:
            raise PlantError(
                f"parameter 'publish_rate_hz' must be in (0, control_rate_hz = "
                f"{rate:g}], got {pub_rate:g}"
            )
        self.publish_every = max(1, int(round(rate / pub_rate)))
        self.lockstep = bool(p["lockstep"])
        self.command_timeout = float(p["command_timeout"])
        self.omega_on_plant = p["omega_placement"] == "plant"
        self.stepper = PlantStepper(
            self.plant,
            step_ns=step_ns,
            steps=int(round(float(p["duration"]) / self.dt)),
            lockstep=self.lockstep,
            stale_ns=int(float(p["stale_command_timeout"]) * 1e9),
            stale_command=str(p["stale_command"]),
            omega_on_plant=self.omega_on_plant,
        )
        self.expected = list(p["expected_nodes"])
        self.changes = parse_parameter_changes(list(p["parameter_changes"]), step_ns)
        if self.changes and not self.lockstep:
            raise PlantError(
                "parameter 'parameter_changes': scheduled changes need lock-step "
                "(the plant sets them at exact instants)"
            )
        self._set_srv = (
            rt.get_service_type("rcl_interfaces/srv/SetParameters") if self.changes else None
        )
        self._clients = {
            c.node: node.create_client(self._set_srv, f"{c.node}/set_parameters")
            for c in self.changes
        }
        self._changing: ParameterChange | None = None
        self.match_timeout = float(p["match_timeout"])
        self.publish_clock = bool(p["publish_clock"])
        self.clock_every = max(1, int(round(float(p["clock_period"]) / self.dt)))
        self._clock_k = -1  # lock-step: the last step whose /clock went out
        self.nudged: list[int] = []  # lock-step: steps whose /clock went out after a wait
        self.epoch_ns = int(round(float(p["epoch"]) * 1e9))

        T = rt.get_message_type
        self.JointState = T("sensor_msgs/msg/JointState")
        self.Clock = T("rosgraph_msgs/msg/Clock")
        self.state_pub = node.create_publisher(self.JointState, "joint_states", QOS_RELIABLE(10))
        self.clock_pub = node.create_publisher(self.Clock, "/clock", QOS_CLOCK_PUB)
        self.command_topic = node.resolve_topic_name(str(p["command_topic"]))
        self.cmd_sub = node.create_subscription(
            T("std_msgs/msg/Float64MultiArray"),
            str(p["command_topic"]),
            self.on_command,
            QOS_RELIABLE(10),
        )
        self.dist_sub = (
            node.create_subscription(
                T("geometry_msgs/msg/AccelStamped"),
                "disturbance",
                self.on_disturbance,
                QOS_RELIABLE(100),
            )
            if self.omega_on_plant
            else None
        )
        self.ready = ReadyWatch(node)
        # Lock-step only (what a time-out line names); created now: the other nodes' graph
        # information arrives while the peers match.
        self.graph: GraphQueries | None = _graph_or_none(node) if self.lockstep else None
        self._feeds: dict[str, list[str]] = {}  # topic waited on -> its publishers at start
        self._inputs: dict[str, dict[str, list[str]]] = {}  # such a publisher -> its inputs
        self.done = False
        self.exit_code = 0
        self.t_start = 0.0
        self.wait_since = 0.0
        self.latency_us = np.zeros(100_000)  # ring of state publish → command receive [µs]
        self.n_latency = 0
        self._state_tx_ns = 0
        # real-time: intervals between published states, and those > 1.5 publish periods
        self.n_state_periods = self.late_state_periods = 0
        self.late_ns = int(1.5e9 * self.publish_every * self.dt)
        self.log.info(
            f"{self.model.urdf_path.stem}: {n} joints, step {self.dt * 1e3:g} ms, "
            f"{self.steps} steps, {'lock-step' if self.lockstep else 'real-time'}, "
            f"ω {'on the robot' if self.omega_on_plant else 'not applied here'}"
        )

    # -- what tests and tools read -----------------------------------------------------------
    @property
    def k(self) -> int:
        return self.stepper.k

    @property
    def steps(self) -> int:
        return self.stepper.steps

    @property
    def tau(self) -> np.ndarray:
        return self.stepper.tau

    @property
    def tau_stamp(self) -> int | None:
        return self.stepper.tau_k

    @property
    def ignored(self) -> int:
        return self.stepper.ignored

    # -- start-up ----------------------------------------------------------------------------
    def needs(self) -> dict[str, bool]:
        res = self.node.resolve_topic_name
        need = {
            f"subscriber on {res('joint_states')}": self.state_pub.get_subscription_count() >= 1,
            f"publisher on {self.command_topic}": self.cmd_sub.get_publisher_count() >= 1,
        }
        if self.dist_sub is not None:
            need[f"publisher on {res('disturbance')}"] = self.dist_sub.get_publisher_count() >= 1
        for target, client in self._clients.items():
            need[f"service {res(target)}/set_parameters"] = client.service_is_ready()
        for name in self.ready.missing(self.expected):
            need[f"ready from node {name!r} on {res(READY_TOPIC)}"] = False
        return need

    def start(self) -> None:
        if self.lockstep:
            self._note_feeders()
        elif self.epoch_ns > 0:
            wait_ns = self.epoch_ns - self.node.get_clock().now().nanoseconds
            if wait_ns > 0:
                self.log.info(
                    f"peers ready; the first step at the epoch, in {wait_ns * 1e-9:.2f} s"
                )

                def at_epoch() -> None:
                    self._epoch_timer.cancel()
                    self._begin()

                self._epoch_timer = self.node.create_timer(wait_ns * 1e-9, at_epoch)
                return
            self.log.warning(
                f"peers ready {-wait_ns * 1e-9:.2f} s after the epoch: the publishers' path "
                "started that much before the arm's first step"
            )
        self._begin()

    def _begin(self) -> None:
        self.t_start = time.monotonic()
        self._next_report = self.t_start + 2.0
        self.watchdog = self.node.create_timer(0.05, self.on_watchdog)
        if not self.lockstep:
            self.timer = self.node.create_timer(self.dt, self.on_tick)
        self._publish_step()

    # -- messages → stepper → states -----------------------------------------------------------
    def on_command(self, msg: Any) -> None:
        try:
            result = self.stepper.on_command(float64_multi_array_to_numpy(msg))
        except (PlantError, TypeError, ValueError, AttributeError) as exc:
            self.log.warning(f"ignored command: {exc}", throttle_duration_sec=1.0)
            return
        if self._state_tx_ns:
            self.latency_us[self.n_latency % self.latency_us.size] = (
                time.monotonic_ns() - self._state_tx_ns
            ) / 1e3
            self.n_latency += 1
        self._after(result)

    def on_disturbance(self, msg: Any) -> None:
        try:
            a = msg.accel.linear
            w = np.array([a.x, a.y, a.z], dtype=np.float64)
            stamp = stamp_ns(msg.header.stamp)
        except Exception as exc:  # malformed sample: dropped
            self.log.warning(f"ignored /disturbance sample: {exc}", throttle_duration_sec=1.0)
            return
        self._after(self.stepper.on_disturbance(stamp, w))

    def on_tick(self) -> None:
        if not self.done:
            self._after(self.stepper.on_tick())

    def _after(self, result: Step) -> None:
        if result is Step.STEPPED:
            self._publish_step()
        elif result is Step.BLOCKED:
            self.wait_since = time.monotonic()
        elif result is Step.FINISHED:
            self._finish()
        elif result is Step.FAILED:
            self.log.error(self.stepper.error)
            self.exit_code = 1
            self.done = True

    def _publish_step(self) -> None:
        """Publish /clock and the state at the current step. Lock-step: stamped t_k = k·Δt (the
        plant owns time). Real-time: stamped with the node's clock (ROS time: the wall clock,
        or /clock with use_sim_time), as a real arm's joint_state_broadcaster stamps them; /clock
        then carries that same time, so that use_sim_time nodes stay on the plant's time."""
        st = self.stepper
        if self.changes and self.changes[0].k <= st.k:  # set it first, publish on the reply
            self._send_change(self.changes.pop(0))
            return
        t = st.t_ns if self.lockstep else self.node.get_clock().now().nanoseconds
        if st.k % 500 == 0:
            now = time.monotonic()
            if now >= self._next_report:
                sim = st.k * self.dt
                self.log.info(
                    f"t = {sim:6.2f} / {st.steps * self.dt:.2f} s "
                    f"({sim / max(now - self.t_start, 1e-9):.2f}x real time)"
                )
                self._next_report = now + 2.0
        # Lock-step: /clock first (the publishers answer it with the instant's samples while
        # the state travels). Real-time: the state first — it is what the controller waits
        # for, and /clock only paces use_sim_time nodes.
        if self.lockstep and st.k % self.clock_every == 0:
            self._publish_clock(t)
            self._clock_k = st.k
        if st.k % self.publish_every == 0 or self.lockstep:
            msg = joint_state_from_numpy(
                self.JointState,
                self.model.joint_names,
                self.plant.q,
                self.plant.v,
                st.applied,
                stamp_ns=t,
            )
            self.state_pub.publish(msg)
            tx = time.monotonic_ns()
            if self._state_tx_ns and not self.lockstep:  # the arm's own period
                self.n_state_periods += 1
                self.late_state_periods += tx - self._state_tx_ns > self.late_ns
            self._state_tx_ns = tx
        if self.publish_clock and not self.lockstep:
            self._publish_clock(t)
        st.published()
        self.wait_since = time.monotonic()

    def _publish_clock(self, t_ns: int) -> None:
        c = self.Clock()
        set_stamp(c.clock, t_ns)
        self.clock_pub.publish(c)

    def _send_change(self, change: ParameterChange) -> None:
        assert self._set_srv is not None
        T = rt.get_message_type
        param = T("rcl_interfaces/msg/Parameter")()
        param.name = change.name
        param.value = parameter_value(T("rcl_interfaces/msg/ParameterValue")(), change.value)
        req = self._set_srv.Request()
        req.parameters = [param]
        self._changing = change
        self.wait_since = time.monotonic()
        future = self._clients[change.node].call_async(req)
        future.add_done_callback(lambda f: self._change_done(change, f))

    def _change_done(self, change: ParameterChange, future: Any) -> None:
        self._changing = None
        try:
            result = future.result().results[0]
        except Exception as exc:  # no reply at all
            result, reason = None, str(exc)
        if result is None or not result.successful:
            reason = reason if result is None else result.reason
            self.log.error(
                f"scheduled change {change.describe()} at t = "
                f"{self.stepper.t_ns * 1e-9:.3f} s refused: {reason}; stopping"
            )
            self.exit_code, self.done = 1, True
            return
        self.log.info(f"t = {self.stepper.t_ns * 1e-9:.3f} s: set {change.describe()}")
        self._publish_step()

    # -- lock-step: who feeds the plant, and what to say when a feed stops ----------------------
    def _waited_topics(self) -> list[str]:
        topics = [self.command_topic]
        if self.dist_sub is not None:
            topics.append(self.node.resolve_topic_name("disturbance"))
        return topics

    def _note_feeders(self) -> None:
        """Remember, as the run starts, which nodes publish what the plant waits for and what
        those nodes subscribe to (with its publishers): a node killed later is gone from the
        graph, and only this record still knows its name."""
        if self.graph is None:
            return
        me = self.node.get_fully_qualified_name()
        try:
            for topic in self._waited_topics():
                self._feeds[topic] = self.graph.publishers(topic)
                for pub in self._feeds[topic]:
                    if pub in self._inputs:
                        continue
                    self._inputs[pub] = {
                        t: [q for q in self.graph.publishers(t) if q != pub]
                        for t in self.graph.subscribed_topics(pub)
                        if not t.endswith(_NOT_INPUTS) and me not in self.graph.publishers(t)
                    }
        except Exception as exc:  # the graph only adds to the time-out line
            self.log.debug(f"graph not read: {exc}")

    def _who(self, topic: str) -> str:
        """Why ``topic`` stays silent, as far as the graph tells ('' if it tells nothing)."""
        feeders = self._feeds.get(topic)
        if self.graph is None or feeders is None:
            return ""
        if not feeders:
            return "no node published it when the run started"
        try:
            alive = set(self.graph.node_names())
        except Exception as exc:
            return f"published by {', '.join(feeders)} when the run started (graph: {exc})"
        parts = []
        for pub in feeders:
            if pub not in alive:
                parts.append(f"its publisher {pub} is gone from the graph")
                continue
            lost = {
                t: [q for q in pubs if q not in alive]
                for t, pubs in self._inputs.get(pub, {}).items()
            }
            lost = {t: gone for t, gone in lost.items() if gone}
            if lost:
                inputs = "; ".join(f"{t} from {', '.join(g)}" for t, g in sorted(lost.items()))
                parts.append(
                    f"its publisher {pub} is in the graph but waits for its input {inputs} "
                    f"(gone from the graph)"
                )
            else:
                parts.append(
                    f"its publisher {pub} and the publishers of its inputs are still in the "
                    "graph (a node hangs, or was killed less than a participant lease ago)"
                )
        return "; ".join(parts)

    def on_watchdog(self) -> None:
        if self.done or not self.lockstep:
            return
        what = self.stepper.waiting_for()
        if what and self._clock_k != self.stepper.k and time.monotonic() - self.wait_since > 0.2:
            # a publisher may be waiting for /clock (lookahead < clock_period): send this step's
            self._publish_clock(self.stepper.t_ns)
            self._clock_k = self.stepper.k
            self.nudged.append(self.stepper.k)
            if len(self.nudged) == 1:
                self.log.warning(
                    f"waited 0.2 s for {what} at t = {self.stepper.t_ns * 1e-9:.3f} s: /clock "
                    "sent for this step (is a publisher's lookahead shorter than clock_period?)"
                )
        if self._changing is not None:
            what = f"a reply of {self._changing.node}/set_parameters"
        if what and time.monotonic() - self.wait_since > self.command_timeout:
            topic = ""
            if what == "an effort command":
                topic = self.command_topic
                what = f"effort command on {topic}"
            elif what.startswith("ω on "):
                topic = self.node.resolve_topic_name("disturbance")
                what = f"ω on {topic}"
            elif what.startswith("a "):
                what = what[2:]
            why = self._who(topic) if topic else ""
            self.log.error(
                f"no {what} for the state at t = {self.stepper.t_ns * 1e-9:.3f} s "
                f"(step {self.k}) within command_timeout = "
                f"{self.command_timeout:g} s{': ' + why if why else ''}; stopping"
            )
            self.exit_code = 1
            self.done = True

    def _finish(self) -> None:
        wall = time.monotonic() - self.t_start
        sim = self.k * self.dt
        lat = self.latency_us[: min(self.n_latency, self.latency_us.size)]
        lat_txt = (
            f"; state→command {np.percentile(lat, 50):.0f} µs median, "
            f"{np.percentile(lat, 99):.0f} µs p99"
            if lat.size
            else ""
        )
        if self.n_state_periods:
            lat_txt += (
                f"; {self.late_state_periods} of {self.n_state_periods} state periods "
                f"> {self.late_ns / 1e6:g} ms"
            )
        if self.nudged:
            lat_txt += f"; /clock also sent at {len(self.nudged)} steps waited on for 0.2 s"
        self.log.info(
            f"done: {self.k} steps, {sim:.3f} s of sim time in {wall:.2f} s of wall "
            f"time ({sim / max(wall, 1e-9):.2f}x real time); {self.ignored} commands "
            f"ignored{lat_txt}"
        )
        self.done = True


#: Subscriptions of a node that are not inputs it waits for in lock-step.
_NOT_INPUTS = ("/parameter_events", "/rosout", "/sim/ready", "/robot_description", "/clock")


def _graph_or_none(node: Node) -> GraphQueries | None:
    try:
        return graph_view(node)
    except Exception:  # a backend without graph queries: the time-out line names the topic
        return None


def main(argv: list[str] | None = None) -> int:
    return run_node("plant_sim", PlantSimNode, argv, schema=SCHEMA)
