"""What a user of the nodes sees from outside: ω is optional on a real arm, stamps follow the
node's clock, the plant reports the effort it applies, typo'd parameters are named, a signal
stops a node in every phase, and /diagnostics says what is true now."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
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
from node_suite import QOS_RELIABLE, Ready, set_stamp
from ros2_runtime.convert import joint_state_from_numpy

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
NAMES = [f"joint{i}" for i in range(1, 7)]


class Arm:
    """Joint states, references and (optionally) disturbances in; commands and diagnostics out."""

    def __init__(self, node, with_disturbance: bool) -> None:
        T = rt.get_message_type
        self.node = node
        self.JS = T("sensor_msgs/msg/JointState")
        self.state_pub = node.create_publisher(self.JS, "/joint_states", QOS_RELIABLE(10))
        self.Ref = T("trajectory_msgs/msg/MultiDOFJointTrajectory")
        self.ref_pub = node.create_publisher(self.Ref, "/reference", QOS_RELIABLE(100))
        self.dist_pub = (
            node.create_publisher(
                T("geometry_msgs/msg/AccelStamped"), "/disturbance", QOS_RELIABLE(100)
            )
            if with_disturbance
            else None
        )
        self.cmds = Collector(node, "std_msgs/msg/Float64MultiArray", "/effort_controller/commands")
        self.diag = Collector(node, "diagnostic_msgs/msg/DiagnosticArray", "/diagnostics")
        self.ready = Ready(node)

    def matched(self) -> bool:
        return (
            self.cmds.sub.get_publisher_count() >= 1
            and self.state_pub.get_subscription_count() >= 1
        )

    def unmatched(self) -> list[str]:
        return [] if self.matched() else ["arm"]

    def start(self) -> None:
        self.ready.announce()

    def send_state(self, t_ns: int, q: np.ndarray, names: list[str] | None = None) -> None:
        names = names or NAMES
        self.state_pub.publish(
            joint_state_from_numpy(
                self.JS, names, q, np.zeros(len(q)), np.zeros(len(q)), stamp_ns=t_ns
            )
        )

    def send_reference(self, t_ns: int, r: np.ndarray) -> None:
        T = rt.get_message_type
        msg = self.Ref()
        set_stamp(msg.header.stamp, t_ns)
        pt = T("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint")()
        tf = T("geometry_msgs/msg/Transform")()
        tf.translation.x, tf.translation.y, tf.translation.z = (float(x) for x in r)
        pt.transforms = [tf]
        pt.velocities = [T("geometry_msgs/msg/Twist")()]
        pt.accelerations = [T("geometry_msgs/msg/Twist")()]
        msg.points = [pt]
        self.ref_pub.publish(msg)


def _levels(arm: Arm) -> list[int]:
    out = []
    for a in arm.diag.msgs:
        for s in a.status:
            out.append(s.level[0] if isinstance(s.level, bytes) else int(s.level))
    return out


@pytest.mark.parametrize("scenario", ["puma_butterfly", "puma_butterfly_constant"])
def test_realtime_injector_sends_a_zero_omega_at_the_idle_rate_only(scenario: str) -> None:
    """Real-time, ``kind: none``: ω ≡ 0 goes out at ``idle_rate_hz`` (10 Hz), not at
    ``publish_rate_hz`` (1 kHz) — its consumers hold the newest ω; any other kind keeps its
    rate (here a constant ω: the samples are 1 ms apart)."""
    with runtime():
        nodes, objs = make_suite(
            scenario_args(scenario, "-p", "lockstep:=false"), which=("disturbance_injector",)
        )
        spy_node = rt.create_node("omega_spy")
        spy = Collector(spy_node, "geometry_msgs/msg/AccelStamped", "/disturbance")
        nodes = nodes + [spy_node]
        start_nodes([objs["disturbance_injector"]], nodes, timeout=PATIENCE)
        assert wait_until(lambda: len(spy.msgs) >= 6, nodes, PATIENCE)
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in spy.msgs])
        gap_ms = float(np.median(np.diff(stamps))) / 1e6
        if scenario == "puma_butterfly":  # 100 ms apart (a late tick only widens a gap)
            assert gap_ms >= 50.0, gap_ms
        else:  # 1 ms apart on an idle machine; far below the idle 100 ms on a loaded one
            assert gap_ms <= 20.0, gap_ms


def test_realtime_controller_runs_without_any_disturbance_publisher_and_diagnostics_clear() -> None:
    """The real-arm case: no /disturbance on the graph. The controller starts, controls (ω = 0),
    and /diagnostics goes back to OK once a bad joint state is a second in the past."""
    from robot_model import RobotModel

    with runtime():
        nodes, objs = make_suite(
            scenario_args(
                "puma_butterfly",
                "-p",
                "lockstep:=false",
                "-p",
                "control_rate_hz:=200.0",
                "-p",
                "diagnostics_window:=0.3",
            ),
            which=("rnn_controller",),
        )
        ctrl = objs["rnn_controller"]
        assert not ctrl.need_omega
        arm_node = rt.create_node("arm")
        arm = Arm(arm_node, with_disturbance=False)
        start_nodes([ctrl, arm], nodes + [arm_node], timeout=PATIENCE)
        nodes = nodes + [arm_node]
        model = RobotModel.from_name("puma560")
        q = np.full(6, 0.2)
        clock = ctrl.node.get_clock()
        bad = arm.JS()
        bad.name = NAMES[:5]
        bad.position = [0.0] * 5
        bad.velocity = [0.0] * 5
        set_stamp(bad.header.stamp, clock.now().nanoseconds)
        arm.state_pub.publish(bad)
        assert wait_until(lambda: ctrl.counts["dropped_states"] == 1, nodes, PATIENCE)
        assert wait_until(lambda: 2 in _levels(arm), nodes, PATIENCE)
        n0 = ctrl.counts["instants"]

        def feed() -> bool:
            t = clock.now().nanoseconds
            arm.send_reference(t, model.forward_kinematics(q))
            arm.send_state(t, q)
            return False

        # Normal control: fresh states and references; the level must come back to OK.
        assert wait_until(
            lambda: feed() or (ctrl.counts["instants"] > n0 + 20 and _levels(arm)[-1] == 0),
            nodes,
            PATIENCE,
        )
        st = arm.diag.msgs[-1].status[0]
        values = {kv.key: kv.value for kv in st.values}
        assert values["last_problem"]  # the last problem is kept as a value
        assert st.message == "running"
        for m in arm.cmds.msgs:
            d = np.asarray(m.data)
            assert d.shape == (6,) and np.all(np.isfinite(d)) and np.all(np.abs(d) <= 40.0)


def test_lockstep_controller_still_waits_for_the_disturbance_of_each_instant() -> None:
    with runtime():
        nodes, objs = make_suite(scenario_args("puma_butterfly"), which=("rnn_controller",))
        ctrl = objs["rnn_controller"]
        assert ctrl.need_omega
        assert "no publisher on /disturbance" in ctrl.unmatched()


def test_realtime_plant_stamps_with_its_clock_and_reports_the_effort_it_applies() -> None:
    with runtime():
        nodes, objs = make_suite(
            scenario_args(
                "planar_circle",
                "-p",
                "lockstep:=false",
                "-p",
                "expected_nodes:=[spy]",
                "-p",
                "stale_command_timeout:=0.02",
                "-p",
                "duration:=5.0",
            ),
            which=("plant_sim",),
        )
        plant = objs["plant_sim"]
        spy = rt.create_node("spy")
        F = rt.get_message_type("std_msgs/msg/Float64MultiArray")
        cmd = spy.create_publisher(F, "/effort_controller/commands", QOS_RELIABLE(10))
        states = Collector(spy, "sensor_msgs/msg/JointState", "/joint_states")

        class Spy:
            ready = Ready(spy)

            def matched(self) -> bool:
                return cmd.get_subscription_count() >= 1 and states.sub.get_publisher_count() >= 1

            def unmatched(self) -> list[str]:
                return []

            def start(self) -> None:
                self.ready.announce()

        start_nodes([plant, Spy()], nodes + [spy], timeout=PATIENCE)
        nodes = nodes + [spy]
        msg = F()
        msg.data = [1.5, 0.0, 0.0, 0.0]
        cmd.publish(msg)
        assert wait_until(lambda: plant.tau_stamp is not None, nodes, PATIENCE)
        k0 = plant.k
        assert wait_until(lambda: plant.k > k0 + 200, nodes, PATIENCE)
        wall = time.time_ns()
        js = states.msgs
        stamps = np.array([s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in js])
        # ROS time (wall clock), not seconds since the plant started; increasing.
        assert np.all(np.abs(stamps - wall) < 60 * 10**9)
        assert np.all(np.diff(stamps) > 0)
        efforts = np.array([s.effort for s in js])
        # While the command was fresh the plant applied it, then zero torque (stale): the
        # reported effort is what was applied, not the last command.
        assert np.any(np.all(efforts == [1.5, 0.0, 0.0, 0.0], axis=1))
        np.testing.assert_array_equal(efforts[-1], np.zeros(4))


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def test_a_typo_in_a_node_section_is_named_with_the_closest_known_names(tmp_path: Path) -> None:
    f = tmp_path / "typo.yaml"
    f.write_text("rnn_controller:\n  ros__parameters:\n    alpah: 21.0\n    robot: puma560\n")
    p = subprocess.run(
        [
            str(BIN / "rnn_controller"),
            "--ros-args",
            "--params-file",
            str(f),
            "-p",
            "match_timeout:=0.2",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    lines = [ln for ln in (p.stdout + p.stderr).splitlines() if "alpah" in ln]
    assert len(lines) == 1, p.stdout + p.stderr
    assert "unknown parameter 'alpah'" in lines[0] and "'alpha'" in lines[0]
    assert p.returncode == 2  # nothing to match within 0.2 s: the usual one-line start-up error
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_waiting_for_peers_stops_the_node_at_once(sig: signal.Signals) -> None:
    """One signal during the wait for peers (up to match_timeout = 60 s here): one line, no
    traceback, exit 0, well before the timeout. Started with SIGINT ignored, as a background
    job of a non-interactive shell is."""
    proc = subprocess.Popen(
        [
            str(BIN / "rnn_controller"),
            "--ros-args",
            "--params-file",
            str(ROOT / "scenarios" / "puma_butterfly.yaml"),
            "-p",
            "match_timeout:=60.0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    try:
        # Wait until it is in the matching phase (its start-up info line is printed before).
        assert proc.stderr is not None
        for line in proc.stderr:  # the node logs to stderr
            if "scheme scheme10" in line:
                break
        t0 = time.monotonic()
        proc.send_signal(sig)
        # A node that ignored the signal would exit 2 at its match_timeout: this bounds a hang.
        _out, err = proc.communicate(timeout=PATIENCE)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    print(f"stopped {took:.2f} s after {sig.name}")
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert [ln for ln in err.splitlines() if ln.strip()] == [
        f"rnn_controller: stopped by {sig.name} during start-up"
    ]


def test_a_missing_robot_file_is_reported_as_missing(tmp_path: Path) -> None:
    p = subprocess.run(
        [
            str(BIN / "rnn_controller"),
            "--ros-args",
            "-p",
            f"robot_description_file:={tmp_path / 'nope.urdf'}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    assert p.returncode == 2
    assert p.stderr.strip().splitlines()[-1] == (
        f"rnn_controller: error: robot_description_file '{tmp_path / 'nope.urdf'}': no such file"
    )


def test_the_scenario_loader_accepts_every_key_the_nodes_declare(tmp_path: Path) -> None:
    """A params file that the nodes take (their ROS-side keys included) also runs in-process."""
    from experiments.scenario import ScenarioError, load_scenario

    base = (ROOT / "scenarios" / "puma_butterfly.yaml").read_text()
    extra = {
        "plant_sim": [
            "stale_command_timeout: 0.1",
            "command_topic: /x/commands",
            "match_timeout: 5.0",
            "expected_nodes: [a, b]",
            "publish_clock: false",
        ],
        "rnn_controller": [
            "reference_timeout: 0.1",
            "command_topic: /x/commands",
            "disturbance_required: false",
            "diagnostics_window: 2.0",
        ],
    }
    text = base
    for node, lines in extra.items():
        text = text.replace(
            f"{node}:\n  ros__parameters:\n",
            f"{node}:\n  ros__parameters:\n" + "".join(f"    {ln}\n" for ln in lines),
        )
    f = tmp_path / "s.yaml"
    f.write_text(text)
    load_scenario(f)
    f.write_text(text.replace("stale_command_timeout", "stale_comand_timeout"))
    with pytest.raises(ScenarioError, match="stale_comand_timeout"):
        load_scenario(f)


def test_stamped_buffer_survives_a_far_future_stamp() -> None:
    """One far-future stamp neither pins the buffer nor slows or breaks later lookups."""
    from rnn_controller.inputs import StampedBuffer

    buf = StampedBuffer(capacity=100)
    buf.put(10**18, np.zeros(3))
    for k in range(2000):
        buf.put(k * 1_000_000, np.full(3, float(k)))
    hit = buf.latest_at_or_before(10**18 + 1)
    assert hit is not None and hit[0] == 10**18  # the newest stamp is still there
    hit = buf.latest_at_or_before(1999 * 1_000_000 + 5)
    assert hit is not None and hit[0] == 1999 * 1_000_000 and hit[1][0][0] == 1999.0
    assert len(buf) == 100
    assert buf.latest_at_or_before(1899 * 1_000_000) is None  # evicted: the oldest stamps go
    buf.put(1950 * 1_000_000 + 5, np.ones(3))  # out of order: kept sorted
    assert buf.latest_at_or_before(1950 * 1_000_000 + 6)[0] == 1950 * 1_000_000 + 5


def test_stamped_buffer_put_many_keeps_what_put_one_at_a_time_keeps() -> None:
    """Horizons overlapping, out of order, with a far-future stamp, past the capacity: the
    buffer filled a horizon at a time holds exactly what one ``put`` per row holds."""
    from rnn_controller.inputs import InputError, StampedBuffer

    rng = np.random.default_rng(2)
    one, many = StampedBuffer(capacity=60), StampedBuffer(capacity=60)
    for h in [*range(0, 200, 10), 95, 3, 10**9]:
        stamps = [(h + k) * 1_000_000 for k in range(21)]
        arrs = rng.normal(size=(3, 21, 3))
        for i, st in enumerate(stamps):
            one.put(st, *(a[i] for a in arrs))
        many.put_many(stamps, *arrs)
        assert one._stamps == many._stamps
    for st in one._stamps:
        for a, b in zip(one.exact(st), many.exact(st)):
            np.testing.assert_array_equal(a, b)
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with pytest.raises(InputError):
        many.put_many([1, 2], bad)
    assert many.exact(1) is None  # nothing of a rejected horizon is kept


def test_a_failing_control_instant_still_sends_the_safe_command() -> None:
    with runtime():
        nodes, objs = make_suite(
            scenario_args(
                "puma_butterfly", "-p", "lockstep:=false", "-p", "control_rate_hz:=200.0"
            ),
            which=("rnn_controller",),
        )
        ctrl = objs["rnn_controller"]
        arm_node = rt.create_node("arm")
        arm = Arm(arm_node, with_disturbance=False)
        start_nodes([ctrl, arm], nodes + [arm_node], timeout=PATIENCE)
        nodes = nodes + [arm_node]

        def boom(*_a, **_k):
            raise RuntimeError("injected")

        ctrl.controller.step = boom
        from robot_model import RobotModel

        model = RobotModel.from_name("puma560")
        q = np.full(6, 0.2)
        clock = ctrl.node.get_clock()

        def feed() -> bool:
            t = clock.now().nanoseconds
            arm.send_reference(t, model.forward_kinematics(q))
            arm.send_state(t, q)
            return False

        assert wait_until(lambda: feed() or ctrl.counts["callback_errors"] >= 5, nodes, PATIENCE)
        n = len(arm.cmds.msgs)
        assert wait_until(lambda: feed() or len(arm.cmds.msgs) > n + 5, nodes, PATIENCE)
        _M, g = model.dynamics(q, np.zeros(6))
        got = np.asarray(arm.cmds.msgs[-1].data)
        np.testing.assert_allclose(got, np.clip(g, -40, 40), atol=1e-9)  # safe: g(θ) at rest
        assert wait_until(lambda: 2 in _levels(arm), nodes, PATIENCE)


@pytest.mark.parametrize(
    "node,param",
    [
        ("rnn_controller", "state_timeout:=-1.0"),
        ("rnn_controller", "reference_timeout:=-1.0"),
        ("plant_sim", "duration:=-5.0"),
        ("plant_sim", "command_timeout:=-1.0"),
        ("plant_sim", "stale_command_timeout:=-1.0"),
    ],
)
def test_a_timeout_or_duration_that_would_disable_a_safety_behaviour_is_refused(
    node: str, param: str
) -> None:
    p = subprocess.run(
        [
            str(BIN / node),
            "--ros-args",
            "--params-file",
            str(ROOT / "scenarios" / "puma_butterfly.yaml"),
            "-p",
            param,
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    assert p.returncode == 2
    name = param.split(":=")[0]
    assert p.stderr.strip().splitlines()[-1] == (
        f"{node}: error: parameter {name!r} must be > 0, got -{param.split(':=-')[1]}"
    )


@pytest.mark.parametrize(
    "exe", ["rnn_controller", "plant_sim", "trajectory_publisher", "disturbance_injector"]
)
def test_help_prints_every_parameter_and_starts_nothing(exe: str) -> None:
    import importlib

    schema = importlib.import_module(f"{exe}.node").SCHEMA
    env = _env()
    env["ROS_DOMAIN_ID"] = "not-a-domain"  # would fail if it started DDS
    p = subprocess.run(
        [str(BIN / exe), "--help"], capture_output=True, text=True, timeout=PATIENCE, env=env
    )
    assert p.returncode == 0 and p.stderr == ""
    assert p.stdout.startswith(f"usage: {exe} ")
    listed = {ln.split()[0] for ln in p.stdout.splitlines() if ln.startswith("  ")}
    assert listed == set(schema.names())


def test_parameter_tables_in_msgs_conventions_are_current() -> None:
    p = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_param_docs.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=PATIENCE,
    )
    assert p.returncode == 0, p.stderr


def _set(client_node, target: str, *params) -> list:
    """``set_parameters`` on ``target`` over its service: the results, one per parameter."""
    from ros2_runtime.msgs import rcl_interfaces as rcl

    srv = rt.get_service_type("rcl_interfaces/srv/SetParameters")
    client = client_node.create_client(srv, f"{target}/set_parameters")
    assert client.wait_for_service(10.0)
    msgs = []
    for name, type_, field, value in params:
        msgs.append(rcl.Parameter(name, rcl.ParameterValue(type=type_, **{field: value})))
    future = client.call_async(srv.Request(parameters=msgs))
    assert rt.spin_until(future.done, timeout_sec=PATIENCE)
    return list(future.result().results)


def test_gains_and_limits_can_be_tuned_on_a_running_controller_and_bad_sets_change_nothing() -> (
    None
):
    """Live tuning over ~/set_parameters: invalid sets (a negative gain, lower > upper, a
    limit wider than the robot file's, a wrong type, a read-only name) are refused with a
    reason and change nothing; a valid one is applied between two instants and republished
    on /rnn_controller/config; control goes on throughout."""
    import json

    from robot_model import RobotModel

    DOUBLE, DOUBLE_ARRAY, STRING = 3, 8, 4
    with runtime():
        nodes, objs = make_suite(
            scenario_args(
                "puma_butterfly", "-p", "lockstep:=false", "-p", "control_rate_hz:=200.0"
            ),
            which=("rnn_controller",),
        )
        ctrl = objs["rnn_controller"]
        arm_node = rt.create_node("arm")
        arm = Arm(arm_node, with_disturbance=False)
        configs = Collector(
            arm_node,
            "std_msgs/msg/String",
            "/rnn_controller/config",
            rt.qos_profile_transient_local,
        )
        start_nodes([ctrl, arm], nodes + [arm_node], timeout=PATIENCE)
        nodes = nodes + [arm_node]
        model = RobotModel.from_name("puma560")
        q = np.full(6, 0.2)
        clock = ctrl.node.get_clock()

        def feed() -> bool:
            t = clock.now().nanoseconds
            arm.send_reference(t, model.forward_kinematics(q) + 0.01)
            arm.send_state(t, q)
            return False

        assert wait_until(lambda: feed() or ctrl.counts["instants"] > 10, nodes, PATIENCE)
        before = ctrl.loop.config
        refused = [
            ("alpha", DOUBLE, "double_value", -1.0),
            ("position_lower", DOUBLE_ARRAY, "double_array_value", [5.0] * 6),  # > upper
            ("torque_upper", DOUBLE_ARRAY, "double_array_value", [400.0] * 6),  # > the URDF's
            ("alpha", STRING, "string_value", "fast"),
            ("control_rate_hz", DOUBLE, "double_value", 500.0),  # read-only
        ]
        for p in refused:
            (res,) = _set(arm_node, "/rnn_controller", p)
            assert not res.successful and res.reason, p
            assert ctrl.loop.config is before
        n0 = ctrl.counts["instants"]
        assert wait_until(lambda: feed() or ctrl.counts["instants"] > n0 + 10, nodes, PATIENCE)
        (res,) = _set(arm_node, "/rnn_controller", ("alpha", DOUBLE, "double_value", 40.0))
        assert res.successful, res.reason
        assert ctrl.loop.config.gains.alpha == 40.0 and ctrl.controller.config.gains.alpha == 40.0
        assert ctrl.node.get_parameter("alpha").value == 40.0
        assert json.loads(configs.msgs[0].data)["parameters"]["alpha"] == 21.0
        assert wait_until(
            lambda: json.loads(configs.msgs[-1].data)["parameters"]["alpha"] == 40.0,
            nodes,
            PATIENCE,
        )
        n1 = ctrl.counts["instants"]
        assert wait_until(lambda: feed() or ctrl.counts["instants"] > n1 + 10, nodes, PATIENCE)
        for m in arm.cmds.msgs:
            d = np.asarray(m.data)
            assert d.shape == (6,) and np.all(np.isfinite(d)) and np.all(np.abs(d) <= 40.0)


def test_the_whole_path_is_published_once_latched_for_viewers() -> None:
    """~/path (nav_msgs/Path, transient local): a viewer that subscribes late still gets it,
    and its poses are the path's positions every 10 ms."""
    from trajectory_publisher.paths import make_path

    with runtime():
        nodes, objs = make_suite(
            scenario_args("puma_butterfly", "-p", "lockstep:=false", "-p", "path_preview:=2.0"),
            which=("trajectory_publisher",),
        )
        tp = objs["trajectory_publisher"]
        spy = rt.create_node("spy")
        Collector(spy, "trajectory_msgs/msg/MultiDOFJointTrajectory", "/reference")  # a peer
        start_nodes([tp], nodes + [spy], timeout=PATIENCE)
        late = rt.create_node("viewer")  # subscribes after it was published
        paths = Collector(
            late, "nav_msgs/msg/Path", "/trajectory_publisher/path", rt.qos_profile_transient_local
        )
        assert wait_until(lambda: len(paths.msgs) == 1, nodes + [spy, late], PATIENCE)
    msg = paths.msgs[0]
    assert msg.header.frame_id == "world" and len(msg.poses) == 201
    want = make_path("butterfly").sample(np.arange(0.0, 2.0 + 1e-12, 0.01))[0]
    got = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses])
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_a_controller_without_a_robot_file_takes_the_urdf_the_plant_latches() -> None:
    """As on a ROS 2 arm (robot_state_publisher latches robot_description): the plant latches
    the URDF it loaded; a controller given no robot waits for it and loads the same robot."""
    with runtime():
        nodes, objs = make_suite(
            scenario_args(
                "planar_circle", "-p", "lockstep:=false", "-p", "expected_nodes:=[rnn_controller]"
            ),
            which=("plant_sim",),
        )
        plant = objs["plant_sim"]
        viewer = rt.create_node("viewer")
        got = Collector(
            viewer, "std_msgs/msg/String", "/robot_description", rt.qos_profile_transient_local
        )
        assert wait_until(lambda: len(got.msgs) == 1, nodes + [viewer], PATIENCE)
        assert got.msgs[0].data == plant.model.urdf_path.read_text()
        from rnn_controller.node import RnnControllerNode

        # A URDF carries no sidecar: tip frame and task are given, as for any URDF.
        ctrl_node = rt.create_node(
            "rnn_controller",
            args=[
                "x",
                "--ros-args",
                "-p",
                "tip_frame:=tip",
                "-p",
                "task:=xy",
                "-p",
                "lockstep:=false",
            ],
        )
        ctrl = RnnControllerNode(ctrl_node)  # spins itself until the URDF is there
        assert ctrl.model.n == 4 and ctrl.model.joint_names == plant.model.joint_names
        assert ctrl.model.task == plant.model.task


def test_no_robot_and_nothing_on_the_graph_is_one_clear_line() -> None:
    p = subprocess.run(
        [str(BIN / "rnn_controller"), "--ros-args", "-p", "match_timeout:=0.5"],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    assert p.returncode == 2
    assert p.stderr.strip().splitlines()[-1] == (
        "rnn_controller: error: no robot: set robot, robot_description_file or robot_description, "
        "or publish the URDF on /robot_description (nothing came within 0.5 s)"
    )


def test_rnn_record_help_prints_usage_and_starts_nothing() -> None:
    env = _env()
    env["ROS_DOMAIN_ID"] = "not-a-domain"  # would fail if it started DDS
    p = subprocess.run(
        [str(BIN / "rnn-record"), "--help"],
        capture_output=True,
        text=True,
        timeout=PATIENCE,
        env=env,
    )
    assert p.returncode == 0 and p.stderr == ""
    assert p.stdout.startswith("usage: rnn-record [--ros-args")


def test_realtime_references_come_as_a_horizon_of_1ms_knots_every_10ms() -> None:
    """Real-time: one /reference message per horizon_period (10 ms) with the path at 21 knots
    1 ms apart (time_from_start), covering two periods; lock-step keeps one point."""
    from ros2_runtime.convert import stamp_to_ns

    with runtime():
        nodes, objs = make_suite(
            scenario_args("puma_butterfly", "-p", "lockstep:=false", "-p", "path_preview:=0.0"),
            which=("trajectory_publisher",),
        )
        tp = objs["trajectory_publisher"]
        spy = rt.create_node("spy")
        refs = Collector(spy, "trajectory_msgs/msg/MultiDOFJointTrajectory", "/reference")
        start_nodes([tp], nodes + [spy], timeout=PATIENCE)
        assert wait_until(lambda: len(refs.msgs) >= 5, nodes + [spy], PATIENCE)
    stamps = []
    for msg in refs.msgs[:5]:
        t0 = stamp_to_ns(msg.header.stamp)
        stamps.append(t0)
        offsets = [stamp_to_ns(p.time_from_start) for p in msg.points]
        assert offsets == [k * 1_000_000 for k in range(21)]
        r, rd, rdd = tp.path.sample((t0 - tp.grid.origin_ns + np.array(offsets)) * 1e-9)
        got = np.array(
            [[getattr(p.transforms[0].translation, c) for c in "xyz"] for p in msg.points]
        )
        acc = np.array([[getattr(p.accelerations[0].linear, c) for c in "xyz"] for p in msg.points])
        np.testing.assert_array_equal(got, r)
        np.testing.assert_array_equal(acc, rdd)
    # Each message covers the next publication period even when the timer is late by one: its
    # knots span two periods (above). How late a wall-clock timer is depends on the machine's
    # load, so the gaps between messages are not asserted; their order is.
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    with runtime(), pytest.raises(ValueError, match="whole number of knots"):
        make_suite(
            scenario_args(
                "puma_butterfly", "-p", "lockstep:=false", "-p", "horizon_period:=0.0105"
            ),
            which=("trajectory_publisher",),
        )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_TIMERSLACK is Linux's")
def test_a_running_node_waits_with_a_1_us_timer_slack() -> None:
    """tune_for_realtime (every node, once it runs) sets the thread's timer slack to 1 µs: the
    kernel's default 50 µs would let every timed wait — the controller's deadline, the
    plant's step — wake up to 50 µs late. Read back with PR_GET_TIMERSLACK in a fresh thread."""
    import ctypes
    import threading

    from node_suite import tune_for_realtime

    libc = ctypes.CDLL(None)
    got: list[int] = []

    def body() -> None:
        libc.prctl(29, 50_000, 0, 0, 0)  # the kernel's default (threads inherit theirs)
        got.append(libc.prctl(30, 0, 0, 0, 0))
        with runtime():
            tune_for_realtime(rt.create_node("slack_probe"))
        got.append(libc.prctl(30, 0, 0, 0, 0))

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert got == [50_000, 1000], got
