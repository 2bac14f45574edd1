"""The nodes in one process over real DDS (loopback): lock-step equivalence with the in-process
simulator, joint matching by name, and what the controller does with bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from node_harness import (
    PATIENCE,
    ROOT,
    Collector,
    make_suite,
    records,
    runtime,
    scenario_args,
    start_nodes,
    wait_until,
)

import ros2_runtime as rt
from node_suite import QOS_RELIABLE, Ready, set_stamp
from ros2_runtime.convert import joint_state_from_numpy


def sim_run(name: str, duration: float):
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, run

    sc = load_scenario(f"scenarios/{name}.yaml" if "/" not in name else name)
    sc = dataclasses.replace(sc, common={**sc.common, "duration": duration})
    return run(build_setup(sc))


@pytest.mark.parametrize(
    "name", ["planar_circle", "puma_triangle_constant", "puma_butterfly_linear_plantside"]
)
def test_lockstep_nodes_in_one_process_give_the_simulators_numbers(name: str) -> None:
    duration = 0.4
    with runtime():
        nodes, objs = make_suite(scenario_args(name, "-p", f"duration:={duration}"))
        spy = rt.create_node("spy")
        col = Collector(spy, "std_msgs/msg/Float64MultiArray", "/rnn_controller/state")
        start_nodes(list(objs.values()), nodes, timeout=PATIENCE)
        plant = objs["plant_sim"]
        assert wait_until(
            lambda: plant.done and len(col.msgs) >= plant.steps, nodes + [spy], timeout=3 * PATIENCE
        )
        assert plant.exit_code == 0
        recs = records(col.msgs)
    ts = sim_run(name, duration)
    assert len(recs) == len(ts) == int(round(duration * 1000))
    stamps = np.array([r["stamp_ns"][0] for r in recs])
    np.testing.assert_array_equal(stamps, np.round(ts.t * 1e9))
    tau = np.array([r["tau"] for r in recs])
    e = np.array([r["e"] for r in recs])
    # Same code on bit-identical inputs: the only freedom left is DDS delivering doubles intact.
    np.testing.assert_array_equal(tau, ts.tau)
    np.testing.assert_array_equal(np.linalg.norm(e, axis=1), ts.error_norm)


class FakeArm:
    """Publishes joint states (names shuffled, an extra joint) and references, like a real arm's
    joint_state_broadcaster next to the trajectory publisher; collects the commands."""

    def __init__(self, node, n_extra: int = 1) -> None:
        T = rt.get_message_type
        self.node = node
        self.JS = T("sensor_msgs/msg/JointState")
        self.state_pub = node.create_publisher(self.JS, "/joint_states", QOS_RELIABLE(10))
        self.ref_pub = node.create_publisher(
            T("trajectory_msgs/msg/MultiDOFJointTrajectory"), "/reference", QOS_RELIABLE(100)
        )
        self.dist_pub = node.create_publisher(
            T("geometry_msgs/msg/AccelStamped"), "/disturbance", QOS_RELIABLE(100)
        )
        self.cmds = Collector(node, "std_msgs/msg/Float64MultiArray", "/effort_controller/commands")
        self.diag = Collector(node, "diagnostic_msgs/msg/DiagnosticArray", "/diagnostics")
        self.ready = Ready(node)

    def matched(self) -> bool:
        return (
            all(
                p.get_subscription_count() >= 1
                for p in (self.state_pub, self.ref_pub, self.dist_pub)
            )
            and self.cmds.sub.get_publisher_count() >= 1
        )

    def unmatched(self) -> list[str]:
        return [] if self.matched() else ["fake arm endpoints"]

    def start(self) -> None:
        self.ready.announce()

    def send_reference(self, t_ns: int, r, rd, rdd) -> None:
        from trajectory_publisher.node import fill_reference

        T = rt.get_message_type
        types = {
            "point": T("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"),
            "transform": T("geometry_msgs/msg/Transform"),
            "twist": T("geometry_msgs/msg/Twist"),
        }
        self.ref_pub.publish(
            fill_reference(
                T("trajectory_msgs/msg/MultiDOFJointTrajectory")(), t_ns, r, rd, rdd, types
            )
        )

    def send_disturbance(self, t_ns: int, w) -> None:
        msg = rt.get_message_type("geometry_msgs/msg/AccelStamped")()
        set_stamp(msg.header.stamp, t_ns)
        msg.accel.linear.x, msg.accel.linear.y, msg.accel.linear.z = (float(x) for x in w)
        self.dist_pub.publish(msg)

    def send_state(self, t_ns: int, names, q, v) -> None:
        self.state_pub.publish(
            joint_state_from_numpy(self.JS, names, q, v, np.zeros(len(names)), stamp_ns=t_ns)
        )


def _controller_and_arm(extra: tuple[str, ...] = ()):
    nodes, objs = make_suite(
        scenario_args("puma_butterfly_sine", *extra), which=("rnn_controller",)
    )
    arm_node = rt.create_node("fake_arm")
    arm = FakeArm(arm_node)
    start_nodes([objs["rnn_controller"], arm], nodes + [arm_node], timeout=PATIENCE)
    return nodes + [arm_node], objs["rnn_controller"], arm


def test_joint_states_with_shuffled_names_and_an_extra_joint_give_the_right_effort_per_joint() -> (
    None
):
    from rnn_controller.controller import Controller, Reference
    from robot_model import RobotModel

    rng = np.random.default_rng(3)
    with runtime():
        nodes, ctrl, arm = _controller_and_arm()
        model = RobotModel.from_name("puma560")
        ref_ctrl = Controller(model, ctrl.config)  # same config, driven directly
        names = [f"joint{i}" for i in range(1, 7)]
        expected = []
        for k in range(20):
            t_ns = k * 1_000_000
            q = rng.uniform(-1, 1, 6)
            v = rng.uniform(-0.5, 0.5, 6)
            r_d = model.forward_kinematics(q) + rng.uniform(-0.01, 0.01, 3)
            rd, rdd, w = (
                rng.uniform(-0.1, 0.1, 3),
                rng.uniform(-0.1, 0.1, 3),
                rng.uniform(0, 0.01, 3),
            )
            order = rng.permutation(7)
            all_names = np.array(names + ["gripper_finger"])[order]
            all_q = np.append(q, 0.33)[order]
            all_v = np.append(v, -1.0)[order]
            arm.send_reference(t_ns, r_d, rd, rdd)
            arm.send_disturbance(t_ns, w)
            arm.send_state(t_ns, list(all_names), all_q, all_v)
            expected.append(ref_ctrl.step(t_ns * 1e-9, q, v, Reference(r_d, rd, rdd), w).tau)
            assert wait_until(lambda k=k: len(arm.cmds.msgs) > k, nodes, timeout=PATIENCE)
        got = np.array([np.asarray(m.data) for m in arm.cmds.msgs])
        np.testing.assert_array_equal(got, np.array(expected))
        assert [d.label for d in arm.cmds.msgs[0].layout.dim] == ["joints"]


def test_missing_joint_and_malformed_states_are_dropped_with_a_safe_command_not_a_crash() -> None:
    with runtime():
        nodes, ctrl, arm = _controller_and_arm()
        names = [f"joint{i}" for i in range(1, 7)]
        bad = [
            (names[:5], np.zeros(5), np.zeros(5)),  # joint6 missing
            (names, np.full(6, np.nan), np.zeros(6)),  # NaN
            (names + ["x"], np.zeros(6), np.zeros(6)),  # unequal lengths (6 positions, 7 names)
        ]
        for k, (n, q, v) in enumerate(bad):
            msg = arm.JS()
            msg.name = list(n)
            msg.position = [float(x) for x in q]
            msg.velocity = [float(x) for x in v]
            set_stamp(msg.header.stamp, k)
            arm.state_pub.publish(msg)
            assert wait_until(lambda k=k: len(arm.cmds.msgs) > k, nodes, timeout=PATIENCE)
        lim = 40.0
        for m in arm.cmds.msgs:
            d = np.asarray(m.data)
            assert d.shape == (6,) and np.all(np.isfinite(d)) and np.all(np.abs(d) <= lim)
        assert ctrl.counts["dropped_states"] == 3
        ctrl.publish_diagnostics()
        assert wait_until(
            lambda: any(s.level in (2, b"\x02") for a in arm.diag.msgs for s in a.status),
            nodes,
            PATIENCE,
        )


def test_stale_joint_states_switch_to_the_safe_command_and_recover() -> None:
    # Real-time mode on the wall clock: a timer at 200 Hz, a state timeout of 0.5 s. No wait
    # below has a deadline but to bound a hang: a loaded machine delivers and ticks late.
    timeout_s = 0.5
    with runtime():
        nodes, ctrl, arm = _controller_and_arm(
            (
                "-p",
                "lockstep:=false",
                "-p",
                "control_rate_hz:=200.0",
                "-p",
                f"state_timeout:={timeout_s}",
                "-p",
                "reference_timeout:=10.0",
            )
        )
        from robot_model import RobotModel

        model = RobotModel.from_name("puma560")
        names = [f"joint{i}" for i in range(1, 7)]
        q = np.full(6, 0.2)
        clock = ctrl.node.get_clock()
        published = 0  # the controller's commands, counted as it publishes them
        publish = ctrl.cmd_pub.publish

        def counted(msg) -> None:
            nonlocal published
            published += 1
            publish(msg)

        ctrl.cmd_pub.publish = counted
        # no state yet: safe commands
        assert wait_until(lambda: len(arm.cmds.msgs) >= 3, nodes, PATIENCE)
        assert ctrl.stale.reported
        t = clock.now().nanoseconds
        arm.send_reference(t, model.forward_kinematics(q), np.zeros(3), np.zeros(3))
        arm.send_disturbance(t, np.zeros(3))
        n0 = ctrl.counts["instants"]
        sent = 0
        for k in range(20):  # fresh states, each awaited until acted on: the controller controls
            # A state the controller has not acted on within half the state timeout (the
            # machine was busy) is replaced by a fresher one: that old, it would be refused on
            # arrival or stale at the next tick, and no state is newer than it to act on.
            while True:
                arm.send_state(clock.now().nanoseconds, names, q, np.zeros(6))
                sent += 1
                if wait_until(lambda k=k: ctrl.counts["instants"] > n0 + k, nodes, timeout_s / 2):
                    break
                assert sent < 1000, f"no state acted on within {timeout_s / 2} s of being sent"
        assert ctrl.counts["instants"] - n0 <= sent  # at most one instant per state
        assert not ctrl.stale.reported
        stale0 = ctrl.counts["stale"]
        # States stop: once state_timeout has passed the controller switches to the safe command.
        assert wait_until(
            lambda: ctrl.counts["stale"] > stale0 and ctrl.stale.reported, nodes, PATIENCE
        )
        n = published  # the command of the tick that found the states stale is the n-th
        assert wait_until(lambda: len(arm.cmds.msgs) >= n, nodes, PATIENCE)
        _M, g = model.dynamics(q, np.zeros(6))
        np.testing.assert_allclose(
            np.asarray(arm.cmds.msgs[n - 1].data), np.clip(g, -40, 40), atol=1e-9
        )


def test_realtime_publisher_on_the_wall_clock_starts_the_path_at_its_start() -> None:
    from trajectory_publisher.paths import make_path

    with runtime():
        nodes, objs = make_suite(
            scenario_args("puma_butterfly", "-p", "lockstep:=false"),
            which=("trajectory_publisher",),
        )
        spy = rt.create_node("spy")
        col = Collector(spy, "trajectory_msgs/msg/MultiDOFJointTrajectory", "/reference")
        start_nodes(list(objs.values()), nodes + [spy], timeout=PATIENCE)
        assert wait_until(lambda: len(col.msgs) >= 20, nodes + [spy], timeout=PATIENCE)
    first = col.msgs[0]
    stamp = first.header.stamp.sec + first.header.stamp.nanosec * 1e-9
    assert stamp > 1e9  # wall-clock (ROS) time
    p = first.points[0].transforms[0].translation
    path = make_path("butterfly")
    # Evaluated at the seconds since the node started (within its first 50 ms), not at 1.7e9 s.
    ts = np.linspace(0.0, 0.05, 501)
    r = path.sample(ts)[0]
    assert np.min(np.linalg.norm(r - np.array([p.x, p.y, p.z]), axis=1)) < 1e-6


def test_two_suites_in_namespaces_share_a_domain_without_crossing() -> None:
    """/left runs the PUMA butterfly, /right the PUMA triangle under constant ω, at the same
    time on one domain in lock-step: each gives its own scenario's rnn-sim numbers exactly
    (any message crossing over would change them), and nothing reaches the bare names."""
    duration = 0.3
    runs = {"/left": "puma_butterfly", "/right": "puma_triangle_constant"}
    with runtime():
        nodes, objs, cols = [], [], {}
        spy = rt.create_node("spy")
        for ns, name in runs.items():
            n, o = make_suite(
                scenario_args(name, "-p", f"duration:={duration}", "-r", f"__ns:={ns}")
            )
            nodes += n
            objs.append(o)
            cols[ns] = Collector(
                spy, "std_msgs/msg/Float64MultiArray", f"{ns}/rnn_controller/state"
            )
        bare = Collector(spy, "sensor_msgs/msg/JointState", "/joint_states")
        start_nodes([x for o in objs for x in o.values()], nodes, timeout=PATIENCE)
        plants = [o["plant_sim"] for o in objs]
        assert wait_until(
            lambda: (
                all(p.done for p in plants)
                and all(len(c.msgs) >= plants[0].steps for c in cols.values())
            ),
            nodes + [spy],
            timeout=3 * PATIENCE,
        )
        assert [p.exit_code for p in plants] == [0, 0]
        assert objs[0]["plant_sim"].node.get_fully_qualified_name() == "/left/plant_sim"
        recs = {ns: records(c.msgs) for ns, c in cols.items()}
    assert bare.msgs == []
    for ns, name in runs.items():
        ts = sim_run(name, duration)
        tau = np.array([r["tau"] for r in recs[ns]])
        assert len(tau) == len(ts)
        np.testing.assert_array_equal(tau, ts.tau)


def test_scheduled_parameter_changes_apply_at_the_same_instant_in_process_and_over_services(
    tmp_path,
) -> None:
    """parameter_changes: rnn-sim applies them to its controller, the lock-step plant sets them
    over the controller's ~/set_parameters before the state of that instant: same numbers."""
    text = (ROOT / "scenarios" / "puma_butterfly.yaml").read_text()
    text = text.replace(
        "/**/plant_sim:\n  ros__parameters:\n",
        "/**/plant_sim:\n  ros__parameters:\n    parameter_changes: "
        "['0.15 rnn_controller alpha 40.0', '0.25 rnn_controller gamma 5.0']\n",
    )
    f = tmp_path / "tuned.yaml"
    f.write_text(text)
    duration = 0.4
    with runtime():
        nodes, objs = make_suite(scenario_args(f, "-p", f"duration:={duration}"))
        spy = rt.create_node("spy")
        col = Collector(spy, "std_msgs/msg/Float64MultiArray", "/rnn_controller/state")
        start_nodes(list(objs.values()), nodes, timeout=PATIENCE)
        plant = objs["plant_sim"]
        assert wait_until(
            lambda: plant.done and len(col.msgs) >= plant.steps, nodes + [spy], timeout=3 * PATIENCE
        )
        assert plant.exit_code == 0
        assert objs["rnn_controller"].node.get_parameter("gamma").value == 5.0
        recs = records(col.msgs)
    ts = sim_run(str(f), duration)
    plain = sim_run("puma_butterfly", duration)
    tau = np.array([r["tau"] for r in recs])
    np.testing.assert_array_equal(tau, ts.tau)
    k = 150  # the first instant with t ≥ 0.15 s: before it the runs agree, after it they do not
    np.testing.assert_array_equal(ts.tau[:k], plain.tau[:k])
    assert not np.array_equal(ts.tau[k : k + 5], plain.tau[k : k + 5])
