"""plant_sim as a node: bad commands are ignored (not applied), stale commands time out to zero
torque, a lock-step run without a controller stops with a clear message."""

from __future__ import annotations

import numpy as np
from node_harness import (
    PATIENCE,
    Collector,
    make_suite,
    runtime,
    scenario_args,
    start_nodes,
    wait_until,
)

import ros2_runtime as rt
from node_suite import QOS_RELIABLE, Ready


class FakeController:
    def __init__(self, node, realtime: bool) -> None:
        self.F = rt.get_message_type("std_msgs/msg/Float64MultiArray")
        self.pub = node.create_publisher(self.F, "/effort_controller/commands", QOS_RELIABLE(10))
        self.states = Collector(node, "sensor_msgs/msg/JointState", "/joint_states")
        self.ready = Ready(node)
        self.node = node

    def matched(self) -> bool:
        return self.pub.get_subscription_count() >= 1 and self.states.sub.get_publisher_count() >= 1

    def unmatched(self) -> list[str]:
        return [] if self.matched() else ["fake controller"]

    def start(self) -> None:
        self.ready.announce()

    def send(self, values) -> None:
        msg = self.F()
        msg.data = [float(x) for x in values]
        self.pub.publish(msg)


def _plant(*extra: str):
    nodes, objs = make_suite(
        scenario_args("planar_circle", "-p", "expected_nodes:=[fake_controller]", *extra),
        which=("plant_sim",),
    )
    n = rt.create_node("fake_controller")
    fake = FakeController(n, realtime=True)
    start_nodes([objs["plant_sim"], fake], nodes + [n], timeout=PATIENCE)
    return nodes + [n], objs["plant_sim"], fake


def test_nonfinite_and_wrong_length_commands_are_ignored_in_lockstep() -> None:
    with runtime():
        nodes, plant, fake = _plant("-p", "duration:=0.005")
        assert wait_until(lambda: len(fake.states.msgs) == 1, nodes, PATIENCE)
        q_before = plant.plant.q.copy()
        fake.send([np.nan, 0, 0, 0])
        fake.send([1.0, 2.0])
        assert wait_until(lambda: plant.ignored == 2, nodes, PATIENCE)
        assert plant.k == 0 and np.array_equal(plant.plant.q, q_before)  # nothing applied
        good = [0.5, -0.1, 0.0, 0.0]
        for _ in range(5):
            k = plant.k
            fake.send(good)
            assert wait_until(lambda k=k: plant.k == k + 1 or plant.done, nodes, PATIENCE)
        assert plant.done and plant.exit_code == 0
        np.testing.assert_array_equal(plant.tau, good)


def test_lockstep_without_commands_stops_with_a_message() -> None:
    with runtime():
        nodes, plant, fake = _plant("-p", "command_timeout:=0.3")
        assert wait_until(lambda: plant.done, nodes, PATIENCE)
        assert plant.exit_code == 1 and plant.k == 0


def test_realtime_stale_command_falls_back_to_zero_torque() -> None:
    with runtime():
        nodes, plant, fake = _plant(
            "-p",
            "lockstep:=false",
            "-p",
            "stale_command:=zero",
            "-p",
            "stale_command_timeout:=0.02",
            "-p",
            "duration:=5.0",
        )
        fake.send([2.0, 0.0, 0.0, 0.0])
        assert wait_until(lambda: plant.tau_stamp is not None, nodes, PATIENCE)
        k0 = plant.k
        assert wait_until(lambda: plant.k > k0 + 200, nodes, PATIENCE)

        # Joint 1 was driven while the command was fresh; afterwards zero torque: with no gravity
        # in the plane the arm coasts, so its kinetic energy ½θ̇ᵀMθ̇ stays (up to integration error).
        def energy() -> float:
            M, _h = plant.model.dynamics(plant.plant.q, plant.plant.v)
            return 0.5 * float(plant.plant.v @ M @ plant.plant.v)

        e1 = energy()
        assert wait_until(lambda: plant.k > k0 + 400, nodes, PATIENCE)
        assert e1 > 1e-4
        assert abs(energy() - e1) < 2e-3 * e1


def _order(plant) -> list[str]:
    """What the plant publishes, in order: 'state' and 'clock' (instance-level wrappers)."""
    sent: list[str] = []
    for name, pub in (("state", plant.state_pub), ("clock", plant.clock_pub)):
        inner = pub.publish

        def publish(msg, _inner=inner, _name=name) -> None:
            sent.append(_name)
            _inner(msg)

        pub.publish = publish  # type: ignore[method-assign]
    return sent


def test_realtime_sends_the_state_before_clock_lockstep_clock_first() -> None:
    """Real-time: the joint state (what the controller waits for) leaves before /clock (which
    only paces use_sim_time nodes); lock-step: /clock first, so the publishers answer it while
    the state travels. Both carry the same stamp."""
    with runtime():
        nodes, plant, fake = _plant(
            "-p", "lockstep:=false", "-p", "publish_clock:=true", "-p", "duration:=5.0"
        )
        sent = _order(plant)
        stamps: list[tuple[str, int]] = []
        clock = Collector(nodes[-1], "rosgraph_msgs/msg/Clock", "/clock")
        fake.send([0.0, 0.0, 0.0, 0.0])
        assert wait_until(lambda: len(sent) >= 40 and len(clock.msgs) >= 5, nodes, PATIENCE)
        assert sent[:40] == ["state", "clock"] * 20
        for c in clock.msgs[:5]:
            stamps.append(("clock", c.clock.sec * 10**9 + c.clock.nanosec))
        got = {s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in fake.states.msgs}
        assert all(ns in got for _, ns in stamps)  # /clock carries a state's own stamp
    with runtime():
        nodes, plant, fake = _plant("-p", "duration:=1.0")
        sent = _order(plant)  # from step 1 on; /clock every clock_period = 10 steps
        for k in range(1, 12):
            fake.send([0.0, 0.0, 0.0, 0.0])
            assert wait_until(lambda k=k: len(fake.states.msgs) == k + 1, nodes, PATIENCE)
        expected = []  # (a step waited on for 0.2 s, if this process stalls, gets one after)
        for k in range(1, 12):
            expected += ["clock"] * (k % 10 == 0) + ["state"] + ["clock"] * (k in plant.nudged)
        assert sent == expected


def test_realtime_first_step_waits_for_the_epoch() -> None:
    """``epoch``: the publishers' t = 0 on the wall clock; the plant's first state is stamped at
    it or after it, not when the peers happened to be ready (the arm and the path start
    together without /clock). An epoch already past starts at once."""
    import time

    epoch = time.time() + 0.8
    with runtime():
        nodes, plant, fake = _plant(
            "-p", "lockstep:=false", "-p", f"epoch:={epoch:.6f}", "-p", "duration:=5.0"
        )
        assert wait_until(lambda: len(fake.states.msgs) >= 3, nodes, PATIENCE)
        first = fake.states.msgs[0].header.stamp
        assert first.sec * 10**9 + first.nanosec >= int(epoch * 1e9)
    with runtime():
        nodes, plant, fake = _plant(
            "-p", "lockstep:=false", "-p", f"epoch:={time.time() - 5.0:.6f}", "-p", "duration:=5.0"
        )
        assert wait_until(lambda: len(fake.states.msgs) >= 3, nodes, PATIENCE)


def test_lockstep_clock_every_clock_period_and_at_a_step_it_waited_for() -> None:
    """Lock-step /clock goes out every ``clock_period`` of sim time (the publishers run ahead of
    it); a step the plant has waited 0.2 s for gets its /clock too (a publisher whose
    lookahead is shorter than clock_period would otherwise wait for ever), once."""
    with runtime():
        nodes, plant, fake = _plant("-p", "duration:=0.045", "-p", "clock_period:=0.01")
        stamps: list[int] = []  # [ms]
        inner = plant.clock_pub.publish

        def publish(msg) -> None:
            stamps.append((msg.clock.sec * 10**9 + msg.clock.nanosec) // 1_000_000)
            inner(msg)

        plant.clock_pub.publish = publish  # type: ignore[method-assign]
        for k in range(45):
            assert wait_until(lambda k=k: len(fake.states.msgs) == k + 1, nodes, PATIENCE)
            if k == 25:  # withhold this step's command: the plant sends its /clock
                assert wait_until(lambda: 25 in stamps, nodes, PATIENCE)
                assert plant.k == 25
            fake.send([0.0, 0.0, 0.0, 0.0])
        assert wait_until(lambda: plant.done, nodes, PATIENCE)
        assert plant.exit_code == 0
        # on the grid, and where the plant says it waited (step 25; any other only if this
        # process stalled for 0.2 s)
        assert 25 in plant.nudged
        assert stamps == sorted({10, 20, 30, 40} | set(plant.nudged))
