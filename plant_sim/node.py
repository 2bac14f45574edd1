"""ROS 2 node ``plant_sim``: the simulated robot (Pinocchio forward dynamics).

Subscribes the effort command (std_msgs/Float64MultiArray, ``data[i]`` → joint i of the URDF's
order, as a JointGroupEffortController would apply it) and, when ω acts on the robot,
``/disturbance``; publishes ``/joint_states`` and ``/clock`` (it owns sim time) and
``/diagnostics``. Contract: msgs_conventions.md.

Lock-step (``lockstep: true``): per step publish ``/clock`` = t_k and the state stamped t_k,
wait for one command (``command_timeout`` s of wall time at most, then exit 1 naming what did not
arrive), integrate to t_{k+1}. Real-time: a wall-clock timer at the step integrates under the
newest valid command; a command older than ``stale_command_timeout`` is replaced by zero torque
(``stale_command: zero``) or kept (``hold``). Either way the run starts only once every node of
``expected_nodes`` has announced on ``/sim/ready`` that it is matched, and ends (exit 0) after
``duration`` s of sim time.

    plant_sim --ros-args --params-file scenarios/puma_butterfly.yaml
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import ros2_runtime as rt
from robot_model import ROBOT_PARAMETERS, model_from_params
from ros2_runtime.convert import float64_multi_array_to_numpy, joint_state_from_numpy
from ros2_runtime.suite import (QOS_CLOCK_PUB, QOS_RELIABLE, ReadyWatch, declare, require_positive,
                                run_node, set_stamp, stamp_ns)

from .plant import Plant, PlantError

__all__ = ["PlantSimNode", "main", "PARAMETERS"]

PARAMETERS: dict[str, Any] = {
    "initial_position": [],
    "initial_velocity": [],
    "substeps": 1,
    "integrator": "rk4",
    "control_rate_hz": 1000.0,
    "publish_rate_hz": 1000.0,
    "lockstep": True,
    "duration": 20.0,
    "command_timeout": 10.0,
    "stale_command_timeout": 0.05,
    "stale_command": "zero",
    "omega_placement": "b0",
    "expected_nodes": ["trajectory_publisher", "disturbance_injector", "rnn_controller"],
    "command_topic": "/effort_controller/commands",
    "match_timeout": 30.0,
    "publish_clock": True,
    "base_dir": ".",
}
_TYPES = {"initial_position": rt.ParameterType.DOUBLE_ARRAY, "initial_velocity": rt.ParameterType.DOUBLE_ARRAY,
          "expected_nodes": rt.ParameterType.STRING_ARRAY}


class PlantSimNode:
    def __init__(self, node: Any) -> None:
        self.node = node
        self.log = node.get_logger()
        rp = declare(node, {k: v[0] for k, v in ROBOT_PARAMETERS.items()}, {"joints": rt.ParameterType.STRING_ARRAY})
        p = declare(node, PARAMETERS, _TYPES)
        self.model = model_from_params(rp, p["base_dir"])
        n = self.model.n
        q0 = p["initial_position"] or [0.0] * n
        v0 = p["initial_velocity"] or [0.0] * n
        self.plant = Plant(self.model, q0, v0, substeps=int(p["substeps"]),
                           integrator=str(p["integrator"]))
        rate = float(p["control_rate_hz"])
        if not rate > 0:
            raise PlantError(f"parameter 'control_rate_hz' must be > 0, got {rate}")
        self.step_ns = int(round(1e9 / rate))
        self.dt = self.step_ns / 1e9
        require_positive(p, "duration", "command_timeout", "stale_command_timeout", "match_timeout")
        self.steps = int(round(float(p["duration"]) / self.dt))
        pub_rate = float(p["publish_rate_hz"])
        if not 0 < pub_rate <= rate:
            raise PlantError(f"parameter 'publish_rate_hz' must be in (0, control_rate_hz = {rate:g}], got {pub_rate:g}")
        self.publish_every = max(1, int(round(rate / pub_rate)))
        self.lockstep = bool(p["lockstep"])
        self.command_timeout = float(p["command_timeout"])
        self.stale_ns = int(float(p["stale_command_timeout"]) * 1e9)
        if p["stale_command"] not in ("zero", "hold"):
            raise PlantError(f"parameter 'stale_command': expected zero or hold, got {p['stale_command']!r}")
        self.hold = p["stale_command"] == "hold"
        self.omega_on_plant = p["omega_placement"] == "plant"
        self.expected = list(p["expected_nodes"])
        self.match_timeout = float(p["match_timeout"])
        self.publish_clock = bool(p["publish_clock"])

        T = rt.get_message_type
        self.JointState = T("sensor_msgs/msg/JointState")
        self.Clock = T("rosgraph_msgs/msg/Clock")
        self.state_pub = node.create_publisher(self.JointState, "/joint_states", QOS_RELIABLE(10))
        self.clock_pub = node.create_publisher(self.Clock, "/clock", QOS_CLOCK_PUB)
        self.command_topic = node.resolve_topic_name(str(p["command_topic"]))
        self.cmd_sub = node.create_subscription(T("std_msgs/msg/Float64MultiArray"), str(p["command_topic"]),
                                                self.on_command, QOS_RELIABLE(10))
        self.omegas: dict[int, np.ndarray] = {}
        self.omega_latest: np.ndarray | None = None
        self.dist_sub = (node.create_subscription(T("geometry_msgs/msg/AccelStamped"), "/disturbance",
                                                  self.on_disturbance, QOS_RELIABLE(100))
                         if self.omega_on_plant else None)
        self.ready = ReadyWatch(node)

        self.k = 0
        self.tau = np.zeros(n)
        self.applied = np.zeros(n)
        self.tau_stamp: int | None = None
        self.waiting = False
        self._blocked_on_omega = False
        self.wait_since = 0.0
        self.done = False
        self.exit_code = 0
        self.ignored = 0
        self.t_start = 0.0
        self.latency_us: list[float] = []
        self._state_tx_ns = 0
        self.log.info(f"{self.model.urdf_path.stem}: {n} joints, step {self.dt * 1e3:g} ms, "
                      f"{self.steps} steps, {'lock-step' if self.lockstep else 'real-time'}, "
                      f"ω {'on the robot' if self.omega_on_plant else 'not applied here'}")

    # -- start-up ------------------------------------------------------------------------------
    def _needed(self) -> dict[str, bool]:
        need = {"subscriber on /joint_states": self.state_pub.get_subscription_count() >= 1,
                "publisher of effort commands": self.cmd_sub.get_publisher_count() >= 1}
        if self.dist_sub is not None:
            need["publisher on /disturbance"] = self.dist_sub.get_publisher_count() >= 1
        for name in self.ready.missing(self.expected):
            need[f"ready from node {name!r} on /sim/ready"] = False
        return need

    def matched(self) -> bool:
        return all(self._needed().values())

    def unmatched(self) -> list[str]:
        return [f"no {k}" for k, ok in self._needed().items() if not ok]

    def start(self) -> None:
        self.t_start = time.monotonic()
        self._next_report = self.t_start + 2.0
        self.watchdog = self.node.create_timer(0.05, self.on_watchdog)
        if self.lockstep:
            self._publish_step()
        else:
            self.timer = self.node.create_timer(self.dt, self.on_tick)
            self._publish_step()

    # -- inputs --------------------------------------------------------------------------------
    def on_command(self, msg: Any) -> None:
        try:
            tau = self.plant.check_command(float64_multi_array_to_numpy(msg))
        except PlantError as exc:
            self.ignored += 1
            self.log.warning(f"ignored command: {exc}", throttle_duration_sec=1.0)
            return
        self.tau = tau
        self.tau_stamp = self.k
        if self._state_tx_ns and len(self.latency_us) < 1_000_000:
            self.latency_us.append((time.monotonic_ns() - self._state_tx_ns) / 1e3)
        if self.lockstep and self.waiting:
            self.waiting = False
            self._advance_when_ready()

    def on_disturbance(self, msg: Any) -> None:
        a = msg.accel.linear
        w = np.array([a.x, a.y, a.z][:self.model.m], dtype=np.float64)
        if np.all(np.isfinite(w)):
            self.omegas[stamp_ns(msg.header.stamp)] = w
            self.omega_latest = w
            if len(self.omegas) > 4000:
                for key in sorted(self.omegas)[:2000]:
                    del self.omegas[key]
        if self.lockstep and not self.waiting and self._blocked_on_omega:
            self._advance_when_ready()

    # -- stepping ------------------------------------------------------------------------------
    def _t_ns(self) -> int:
        return self.k * self.step_ns

    def _publish_step(self) -> None:
        """Publish /clock and the state at the current step. Lock-step: stamped t_k = k·Δt (the
        plant owns time). Real-time: stamped with the node's clock (ROS time: the wall clock,
        or /clock with use_sim_time), as a real arm's joint_state_broadcaster stamps them; /clock
        then carries that same time, so that use_sim_time nodes stay on the plant's time."""
        t = self._t_ns() if self.lockstep else self.node.get_clock().now().nanoseconds
        if self.k % 500 == 0:
            now = time.monotonic()
            if now >= self._next_report:
                wall = now - self.t_start
                sim = self.k * self.dt
                self.log.info(f"t = {sim:6.2f} / {self.steps * self.dt:.2f} s "
                              f"({sim / max(wall, 1e-9):.2f}x real time)")
                self._next_report = now + 2.0
        if self.lockstep or self.publish_clock:
            c = self.Clock()
            set_stamp(c.clock, t)
            self.clock_pub.publish(c)
        if self.k % self.publish_every == 0 or self.lockstep:
            msg = joint_state_from_numpy(self.JointState, self.model.joint_names, self.plant.q,
                                         self.plant.v, self.applied, stamp_ns=t)
            self.state_pub.publish(msg)
            self._state_tx_ns = time.monotonic_ns()
        if self.lockstep:
            self.waiting = True
            self.wait_since = time.monotonic()

    def _omega_now(self) -> np.ndarray | None:
        if not self.omega_on_plant:
            return None
        if self.lockstep:
            return self.omegas.get(self._t_ns())
        return self.omega_latest

    def _advance_when_ready(self) -> None:
        w = self._omega_now()
        if self.omega_on_plant and self.lockstep and w is None:
            self._blocked_on_omega = True
            self.wait_since = time.monotonic()
            return
        self._blocked_on_omega = False
        self._integrate(self.tau, w)
        if self.k >= self.steps:
            self._finish()
            return
        self._publish_step()

    def _integrate(self, tau: np.ndarray, w: np.ndarray | None) -> None:
        """One plant step under ``tau``; ``self.applied`` is what the next state reports as
        JointState.effort: the torque actually applied over the step, not the last command."""
        try:
            self.plant.step(tau, self.dt, w)
            self.applied = np.array(tau, dtype=np.float64)
        except Exception as exc:  # noqa: BLE001 - a diverged simulation ends the run with a message
            self.log.error(f"simulation failed at t = {self._t_ns() * 1e-9:.3f} s: {exc}")
            self.exit_code = 1
            self.done = True
            return
        self.k += 1

    def on_tick(self) -> None:
        if self.done:
            return
        tau = self.tau
        if self.tau_stamp is None or (self.k - self.tau_stamp) * self.step_ns > self.stale_ns:
            if not self.hold:
                tau = np.zeros(self.model.n)
        self._integrate(tau, self._omega_now())
        if self.k >= self.steps:
            self._finish()
            return
        self._publish_step()

    def on_watchdog(self) -> None:
        if self.done or not self.lockstep:
            return
        if (self.waiting or self._blocked_on_omega) and \
                time.monotonic() - self.wait_since > self.command_timeout:
            what = "ω on /disturbance" if self._blocked_on_omega else f"an effort command on {self.command_topic}"
            self.log.error(f"no {what} for the state at t = {self._t_ns() * 1e-9:.3f} s (step {self.k}) "
                           f"within command_timeout = {self.command_timeout:g} s; stopping")
            self.exit_code = 1
            self.done = True

    def _finish(self) -> None:
        wall = time.monotonic() - self.t_start
        sim = self.k * self.dt
        lat = np.asarray(self.latency_us)
        lat_txt = (f"; state→command {np.percentile(lat, 50):.0f} µs median, {np.percentile(lat, 99):.0f} µs p99"
                   if lat.size else "")
        self.log.info(f"done: {self.k} steps, {sim:.3f} s of sim time in {wall:.2f} s of wall time "
                      f"({sim / max(wall, 1e-9):.2f}x real time); {self.ignored} commands ignored{lat_txt}")
        self.done = True


def main(argv: list[str] | None = None) -> int:
    return run_node("plant_sim", PlantSimNode, argv)
