"""ROS 2 node ``rnn_controller``: scheme (10) on a robot's effort interface.

Subscribes ``/joint_states`` (matched by joint name), ``/reference`` and, when ω enters b0,
``/disturbance``; publishes ``/effort_controller/commands`` (std_msgs/Float64MultiArray,
``data[i]`` → ``joints[i]``, as ros2_control's JointGroupEffortController takes it), the
per-instant record ``/rnn_controller/state``, the run's metadata ``/rnn_controller/config``
(latched JSON) and ``/diagnostics``. Every number is computed by :class:`Controller`; this
module only converts messages, owns timers and parameters. Contract: msgs_conventions.md.

Lock-step (``lockstep: true``): acts once per arriving joint state, as soon as the reference
(and ω) for that exact stamp are there. Real-time: a timer at ``control_rate_hz`` acts on the
newest state; if none is newer than ``state_timeout`` it sends the safe command.

    rnn_controller --ros-args --params-file scenarios/puma_butterfly.yaml
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

import ros2_runtime as rt
from robot_model import ROBOT_PARAMETERS, model_from_params
from ros2_runtime.convert import float64_multi_array_from_numpy
from ros2_runtime.suite import (QOS_LATCHED, QOS_RELIABLE, Ready, declare, require_positive, run_node,
                                set_stamp, stamp_ns)

from .config import PARAMETERS as CONTROL_PARAMETERS
from .config import PER_JOINT, ControllerConfig, run_meta
from .controller import Controller, ControlOutput, Reference
from .inputs import InputError, JointMap, StampedBuffer, StaleMonitor, advance_reference
from .qp import Status
from .state_record import StatePacker

__all__ = ["RnnControllerNode", "main", "NODE_PARAMETERS"]

NODE_PARAMETERS: dict[str, Any] = {
    "lockstep": True,
    "state_timeout": 0.1,
    "reference_timeout": 0.05,
    "match_timeout": 30.0,
    "command_topic": "/effort_controller/commands",
    "scenario": "",
    "transient": 5.0,
    "base_dir": ".",
}


class RnnControllerNode:
    def __init__(self, node: Any) -> None:
        self.node = node
        self.log = node.get_logger()
        rp = declare(node, {k: v[0] for k, v in ROBOT_PARAMETERS.items()},
                     {"joints": rt.ParameterType.STRING_ARRAY})
        p = declare(node, NODE_PARAMETERS)
        # ω is an optional input on a real arm (zero until a sample arrives); a lock-step run
        # waits for the sample of each instant so that it is deterministic.
        p.update(declare(node, {"disturbance_required": bool(p["lockstep"]),
                                "diagnostics_window": 1.0}))
        self.model = model_from_params(rp, p["base_dir"])
        n = self.model.n
        lim = self.model.limits
        urdf_default = {"position_lower": lim.position_lower, "position_upper": lim.position_upper,
                        "velocity_lower": -lim.velocity, "velocity_upper": lim.velocity,
                        "torque_lower": -lim.effort, "torque_upper": lim.effort}
        table: dict[str, Any] = {}
        types: dict[str, Any] = {}
        for name, (default, _doc) in CONTROL_PARAMETERS.items():
            if name in PER_JOINT:
                d = urdf_default.get(name, default)
                table[name] = [float(x) for x in np.broadcast_to(np.asarray(d, dtype=float), (n,))]
                types[name] = rt.ParameterType.DOUBLE_ARRAY
            else:
                table[name] = default
        cparams = declare(node, table, types)
        self.config = ControllerConfig.from_params(self.model, cparams)
        self.controller = Controller(self.model, self.config)
        self.controller.warm_up()
        self.joints = JointMap(self.model.joint_names)
        self.lockstep = bool(p["lockstep"])
        require_positive(p, "state_timeout", "reference_timeout", "match_timeout",
                         "diagnostics_window")
        self.diag_window_ns = int(float(p["diagnostics_window"]) * 1e9)
        self.state_timeout_ns = int(float(p["state_timeout"]) * 1e9)
        self.ref_timeout_ns = int(float(p["reference_timeout"]) * 1e9)
        self.match_timeout = float(p["match_timeout"])
        self.use_omega = self.config.omega_placement == "b0"
        self.need_omega = self.use_omega and bool(p["disturbance_required"])

        T = rt.get_message_type
        self.Float64MultiArray = T("std_msgs/msg/Float64MultiArray")
        self.Dim = T("std_msgs/msg/MultiArrayDimension")
        self.String = T("std_msgs/msg/String")
        self.DiagArray = T("diagnostic_msgs/msg/DiagnosticArray")
        self.DiagStatus = T("diagnostic_msgs/msg/DiagnosticStatus")
        self.KeyValue = T("diagnostic_msgs/msg/KeyValue")

        self.refs = StampedBuffer()
        self.omegas = StampedBuffer()
        self.stale = StaleMonitor(self.state_timeout_ns)
        self.latest: tuple[int, np.ndarray, np.ndarray] | None = None
        self.last_good: tuple[np.ndarray, np.ndarray] | None = None
        self.pending: list[tuple[int, np.ndarray, np.ndarray] | None] = []
        self.counts = {"instants": 0, "infeasible": 0, "not_converged": 0, "stale": 0, "dropped_states": 0,
                       "dropped_samples": 0, "safe": 0, "callback_errors": 0}
        self.level = 0
        self.message = "starting"
        #: problem text -> (level, monotonic ns last seen); the published level is the worst
        #: one seen within ``diagnostics_window`` s, so it says what is true now.
        self.problems: dict[str, tuple[int, int]] = {}
        self.last_problem = ""
        self.timing = Timing(self.config.dt)
        self._state_rx_ns = 0

        self.command_topic = node.resolve_topic_name(str(p["command_topic"]))
        self.cmd_pub = node.create_publisher(self.Float64MultiArray, str(p["command_topic"]), QOS_RELIABLE(10))
        self.state_pub = node.create_publisher(self.Float64MultiArray, "/rnn_controller/state", QOS_RELIABLE(100))
        self.config_pub = node.create_publisher(self.String, "/rnn_controller/config", QOS_LATCHED)
        self.diag_pub = node.create_publisher(self.DiagArray, "/diagnostics", QOS_RELIABLE(10))
        self.subs = {
            "/joint_states": node.create_subscription(T("sensor_msgs/msg/JointState"), "/joint_states",
                                                      self.on_state, QOS_RELIABLE(10)),
            "/reference": node.create_subscription(T("trajectory_msgs/msg/MultiDOFJointTrajectory"), "/reference",
                                                   self.on_reference, QOS_RELIABLE(100)),
        }
        if self.use_omega:
            self.subs["/disturbance"] = node.create_subscription(T("geometry_msgs/msg/AccelStamped"), "/disturbance",
                                                                 self.on_disturbance, QOS_RELIABLE(100))
        self.ready = Ready(node)
        self.meta = self._meta(str(p["scenario"]), float(p["transient"]))
        self.cmd_layout = self._layout([("joints", n)])
        self.packer = StatePacker(self.model.n, self.model.m)
        self.state_layout = self._layout(self.packer.layout)
        self.started = False
        self.log.info(f"{self.model.urdf_path.stem}: joints {list(self.model.joint_names)}, tip "
                      f"{self.model.tip_frame!r}, scheme {self.config.scheme}, solver {self.config.solver}"
                      f"{' (' + self.config.rnn.mode + ')' if self.config.solver == 'rnn' else ''}, "
                      f"{'lock-step' if self.lockstep else f'{1 / self.config.dt:g} Hz'}, ω "
                      f"{'into b0' if self.use_omega else 'on the robot (not read)'}")

    # -- start-up ------------------------------------------------------------------------------
    def _needed(self) -> dict[str, bool]:
        need = {f"subscriber on {self.command_topic}": self.cmd_pub.get_subscription_count() >= 1,
                "publisher on /joint_states": self.subs["/joint_states"].get_publisher_count() >= 1,
                "publisher on /reference": self.subs["/reference"].get_publisher_count() >= 1}
        if self.need_omega:
            need["publisher on /disturbance"] = self.subs["/disturbance"].get_publisher_count() >= 1
        return need

    def matched(self) -> bool:
        return all(self._needed().values())

    def unmatched(self) -> list[str]:
        return [f"no {k}" for k, ok in self._needed().items() if not ok]

    def start(self) -> None:
        msg = self.String()
        msg.data = json.dumps(self.meta)
        self.config_pub.publish(msg)
        if not self.lockstep:
            self.timer = self.node.create_timer(self.config.dt, self.on_timer)
        self.diag_timer = self.node.create_timer(1.0, self.publish_diagnostics)
        self.started = True
        self.message = "running"
        self.ready.announce()

    def on_running(self) -> None:
        """Start-up is over (matching, tuning): measure the loop's timing from here on."""
        self.timing = Timing(self.config.dt)

    # -- inputs --------------------------------------------------------------------------------
    def on_state(self, msg: Any) -> None:
        """A joint state (lock-step: acted on at once). Never raises: a failure is logged and,
        in lock-step, answered with the safe command, so the plant gets one command per state."""
        try:
            self._on_state(msg)
        except Exception as exc:  # noqa: BLE001 - nothing from a topic may stop control
            self._callback_failed("joint state", exc, publish_safe=self.lockstep)

    def on_timer(self) -> None:
        """The real-time deadline. Never raises: a failing period still sends the safe command."""
        try:
            self._on_timer()
        except Exception as exc:  # noqa: BLE001
            self._callback_failed("control period", exc, publish_safe=True)

    def _callback_failed(self, what: str, exc: Exception, publish_safe: bool) -> None:
        self.counts["callback_errors"] += 1
        text = f"{what} failed ({type(exc).__name__}: {exc}): safe command"
        self._set_level(2, f"{what} failed: safe command")
        self.log.error(text, throttle_duration_sec=1.0)
        if publish_safe:
            try:
                self._publish_tau(self._safe(), None)
            except Exception as exc2:  # noqa: BLE001 - last resort: gravity compensation failed
                self.log.error(f"safe command failed too: {exc2}", throttle_duration_sec=1.0)

    def _on_state(self, msg: Any) -> None:
        stamp = stamp_ns(msg.header.stamp)
        try:
            q, v = self.joints.extract(list(msg.name), msg.position, msg.velocity)
        except InputError as exc:
            self.counts["dropped_states"] += 1
            self._set_level(2, f"dropped joint state: {exc}")
            self.log.error(f"dropped joint state: {exc}", throttle_duration_sec=1.0)
            if self.lockstep:  # keep one command per state: the safe one
                self._publish_tau(self._safe(), None)
            return
        self.latest = (stamp, q, v)
        self._state_rx_ns = time.monotonic_ns()
        self.last_good = (q, v)
        self.stale.seen(self.node.get_clock().now().nanoseconds)
        if self.lockstep:
            self.pending.append(self.latest)
            self._drain()

    def on_reference(self, msg: Any) -> None:
        try:
            pt = msg.points[0]
            m = self.model.m
            vec = lambda v: np.array([v.x, v.y, v.z][:m], dtype=np.float64)  # noqa: E731
            self.refs.put(stamp_ns(msg.header.stamp), vec(pt.transforms[0].translation),
                          vec(pt.velocities[0].linear), vec(pt.accelerations[0].linear))
        except Exception as exc:  # noqa: BLE001 - malformed sample: dropped, never raised
            self.counts["dropped_samples"] += 1
            self.log.error(f"dropped /reference sample: {exc}", throttle_duration_sec=1.0)
            return
        if self.lockstep:
            self._drain()

    def on_disturbance(self, msg: Any) -> None:
        try:
            a = msg.accel.linear
            self.omegas.put(stamp_ns(msg.header.stamp),
                            np.array([a.x, a.y, a.z][:self.model.m], dtype=np.float64))
        except Exception as exc:  # noqa: BLE001 - malformed sample: dropped, never raised
            self.counts["dropped_samples"] += 1
            self.log.error(f"dropped /disturbance sample: {exc}", throttle_duration_sec=1.0)
            return
        if self.lockstep:
            self._drain()

    # -- acting --------------------------------------------------------------------------------
    def _drain(self) -> None:
        while self.pending:
            stamp, q, v = self.pending[0]
            ref = self.refs.exact(stamp)
            w = self.omegas.exact(stamp) if self.need_omega else None
            if ref is None or (self.need_omega and w is None):
                return
            self.pending.pop(0)
            try:
                self.act(stamp, q, v, Reference(*ref),
                         w[0] if w is not None else self._latest_omega(stamp))
            except Exception as exc:  # noqa: BLE001 - one command per state: the safe one
                self._callback_failed("control instant", exc, publish_safe=True)

    def _latest_omega(self, stamp: int) -> np.ndarray | None:
        if not self.use_omega:
            return None
        hit = self.omegas.latest_at_or_before(stamp)
        return None if hit is None else hit[1][0]

    def _reference_at(self, stamp: int) -> Reference | None:
        exact = self.refs.exact(stamp)
        if exact is not None:
            return Reference(*exact)
        hit = self.refs.latest_at_or_before(stamp)
        if hit is None or stamp - hit[0] > self.ref_timeout_ns:
            return None
        return Reference(*advance_reference(*hit[1], (stamp - hit[0]) * 1e-9))

    def _on_timer(self) -> None:
        self.timing.tick(time.monotonic_ns())
        now = self.node.get_clock().now().nanoseconds
        if self.latest is None or self.stale.stale(now):
            self.counts["stale"] += 1
            self._set_level(1, "no fresh joint state: safe command (gravity compensation + damping)")
            if not self.stale.reported:
                self.stale.reported = True
                self.log.warning("no joint state newer than state_timeout: sending the safe command")
            self._publish_tau(self._safe(), None)
            return
        if self.stale.reported:
            self.stale.reported = False
            self._set_level(0, "joint states back: control resumed")
            self.log.info("joint states back: control resumed")
        stamp, q, v = self.latest
        ref = self._reference_at(stamp)
        if ref is None:
            self._set_level(1, "no reference for the state's stamp: safe command")
            self.log.warning("no /reference sample within reference_timeout of the state", throttle_duration_sec=1.0)
            self._publish_tau(self._safe(), None)
            return
        self.act(stamp, q, v, ref, self._latest_omega(stamp))

    def _safe(self) -> np.ndarray:
        self.counts["safe"] += 1
        q, v = self.last_good if self.last_good is not None else (None, None)
        return self.controller.safe_torque(q, v)

    def act(self, stamp: int, q: np.ndarray, v: np.ndarray, ref: Reference, omega: np.ndarray | None) -> None:
        out = self.controller.step(stamp * 1e-9, q, v, ref, omega)
        self.counts["instants"] += 1
        if out.status == Status.INFEASIBLE:
            self.counts["infeasible"] += 1
        elif out.status == Status.NOT_CONVERGED:
            self.counts["not_converged"] += 1
        self._publish_tau(out.tau, (stamp, q, v, ref, omega, out))
        self.timing.latency(time.monotonic_ns() - self._state_rx_ns)

    def _publish_tau(self, tau: np.ndarray, record: tuple | None) -> None:
        tau = np.clip(np.where(np.isfinite(tau), tau, 0.0), self.config.tau_lower, self.config.tau_upper) \
            if self.config.clip_torque else tau
        msg = float64_multi_array_from_numpy(self.Float64MultiArray, tau)
        msg.layout = self.cmd_layout
        self.cmd_pub.publish(msg)
        if record is not None:
            self._publish_record(*record, tau=tau)

    def _publish_record(self, stamp: int, q, v, ref: Reference, omega, out: ControlOutput, tau) -> None:  # noqa: ANN001
        n, m = self.model.n, self.model.m
        l1, l2, l3 = out.lambdas
        res = out.result
        if out.xi_lower is not None:
            box = np.where(out.qdd <= out.xi_lower + 1e-9, -1.0, np.where(out.qdd >= out.xi_upper - 1e-9, 1.0, 0.0))
        else:
            box = np.zeros(n)
        tq = np.where(tau <= self.config.tau_lower + 1e-9, -1.0, np.where(tau >= self.config.tau_upper - 1e-9, 1.0, 0.0))
        data = self.packer.pack({
            "stamp_ns": float(stamp), "q": q, "qd": v, "qdd": out.qdd, "tau": tau, "r": out.r, "r_d": ref.r,
            "e": out.e, "omega": omega if omega is not None else np.zeros(m), "lam1": l1, "lam2": l2, "lam3": l3,
            "residual": res.residual if res is not None else np.nan,
            "iterations": res.iterations if res is not None else 0, "solve_time_us": out.solve_time_us,
            "status": int(out.status), "box_adjusted": out.box_adjusted, "active_box": box, "active_torque": tq,
        })
        msg = float64_multi_array_from_numpy(self.Float64MultiArray, data)
        msg.layout = self.state_layout
        self.state_pub.publish(msg)

    # -- helpers -------------------------------------------------------------------------------
    def _layout(self, fields: list[tuple[str, int]]) -> Any:
        Layout = rt.get_message_type("std_msgs/msg/MultiArrayLayout")
        lay = Layout()
        dims = []
        for label, size in fields:
            d = self.Dim()
            d.label, d.size, d.stride = label, int(size), int(size)
            dims.append(d)
        lay.dim = dims
        lay.data_offset = 0
        return lay

    def _meta(self, scenario: str, transient: float) -> dict[str, Any]:
        return run_meta(self.config, self.model, scenario=scenario, transient_s=transient,
                        lockstep=self.lockstep)

    def _set_level(self, level: int, message: str) -> None:
        """Report a condition: level 1 (WARN) or 2 (ERROR) marks a problem seen now, level 0
        a change of phase (e.g. "control resumed"). The published level is recomputed from
        the problems seen within ``diagnostics_window``; a rise is published at once."""
        if level > 0:
            self.problems[message] = (level, time.monotonic_ns())
            self.last_problem = message
        else:
            self.message = message
        before = self.level
        self._current()
        if self.level > before and self.started:
            self.publish_diagnostics()

    def _current(self) -> None:
        now = time.monotonic_ns()
        recent = {m: lv for m, (lv, t) in self.problems.items() if now - t <= self.diag_window_ns}
        self.problems = {m: self.problems[m] for m in recent}
        if recent:
            self.level = max(recent.values())
            self.message = "; ".join(m for m, lv in recent.items() if lv == self.level)
        else:
            if self.level > 0:
                self.message = "running"
            self.level = 0

    def publish_diagnostics(self) -> None:
        self._current()
        st = self.DiagStatus()
        st.level = bytes([self.level]) if isinstance(getattr(st, "level", 0), bytes) else self.level
        st.name = self.node.get_fully_qualified_name()
        st.message = self.message
        st.hardware_id = self.model.urdf_path.stem
        vals = []
        for k, v in {**self.counts, **self.timing.summary(), "last_problem": self.last_problem}.items():
            kv = self.KeyValue()
            kv.key, kv.value = k, str(v)
            vals.append(kv)
        st.values = vals
        arr = self.DiagArray()
        set_stamp(arr.header.stamp, self.node.get_clock().now().nanoseconds)
        arr.status = [st]
        self.diag_pub.publish(arr)


class Timing:
    """Wall-clock timing of the control loop: timer periods and state→command latency [µs]."""

    def __init__(self, period_s: float, keep: int = 200_000) -> None:
        self.period_ns = period_s * 1e9
        self.ticks = np.zeros(keep, dtype=np.int64)
        self.lat = np.zeros(keep, dtype=np.int64)
        self.nt = 0
        self.nl = 0

    def tick(self, t_ns: int) -> None:
        self.ticks[self.nt % self.ticks.size] = t_ns
        self.nt += 1

    def latency(self, dt_ns: int) -> None:
        self.lat[self.nl % self.lat.size] = dt_ns
        self.nl += 1

    def summary(self) -> dict[str, str]:
        out: dict[str, str] = {}
        n = min(self.nt, self.ticks.size)
        if n > 2:
            t = np.sort(self.ticks[:n]) if self.nt > self.ticks.size else self.ticks[:n]
            per = np.diff(t) / 1e3
            span = (t[-1] - t[0]) / 1e9
            out.update({"timer_rate_hz": f"{(n - 1) / span:.2f}",
                        "period_p50_us": f"{np.percentile(per, 50):.1f}",
                        "period_p99_us": f"{np.percentile(per, 99):.1f}",
                        "period_max_us": f"{per.max():.1f}",
                        "period_jitter_p99_us": f"{np.percentile(np.abs(per - self.period_ns / 1e3), 99):.1f}",
                        "missed_deadlines": str(int(np.count_nonzero(per > 1.5 * self.period_ns / 1e3))),
                        "periods": str(n - 1)})
        m = min(self.nl, self.lat.size)
        if m:
            lat = self.lat[:m] / 1e3
            out.update({"latency_p50_us": f"{np.percentile(lat, 50):.1f}",
                        "latency_p99_us": f"{np.percentile(lat, 99):.1f}",
                        "latency_max_us": f"{lat.max():.1f}"})
        return out


def main(argv: list[str] | None = None) -> int:
    return run_node("rnn_controller", RnnControllerNode, argv)
