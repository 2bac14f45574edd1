"""bag_recorder: the recording core without DDS, then the node over DDS (clean stop, SIGKILL).

Every DDS participant stays on 127.0.0.1 on the run's private domain (tests/conftest.py);
subprocesses inherit that environment.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import bag_peer
import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from experiments.bag import BagError
from experiments.recorder import (
    CONVENTION_TOPICS,
    PARTIAL_DIR,
    BagRecorder,
    RecorderError,
    parse_topic_specs,
    recover_bag,
)
from ros2_runtime.msgs import (
    Accel,
    AccelStamped,
    Clock,
    DiagnosticArray,
    DiagnosticStatus,
    Header,
    KeyValue,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
    String,
    Time,
    Transform,
    Twist,
    Vector3,
)

TS = get_typestore(Stores.ROS2_JAZZY)
REPO = Path(__file__).resolve().parents[1]
PEER = str(Path(__file__).with_name("bag_peer.py"))
N = 2000  # messages per topic in the DDS test (the brief's figure)
TIMEOUT = 30.0  # [s] upper bound on any wait for a condition; never a fixed sleep


def _convention_messages() -> dict[str, list[object]]:
    """Two messages of every conventions type, with non-trivial values."""
    stamp = Header(stamp=Time(sec=3, nanosec=5), frame_id="world")
    point = MultiDOFJointTrajectoryPoint(
        transforms=[Transform(translation=Vector3(x=0.1, y=-0.2, z=0.0))],
        velocities=[Twist(linear=Vector3(x=1.0))],
        accelerations=[Twist(linear=Vector3(y=-2.5))],
    )
    status = DiagnosticStatus(
        level=1, name="rnn_controller", message="stale", hardware_id="puma560",
        values=[KeyValue(key="instants", value="12")],
    )  # fmt: skip
    return {
        "/joint_states": [bag_peer.joint_state(0), bag_peer.joint_state(7)],
        "/effort_controller/commands": [bag_peer.state_array(1), bag_peer.state_array(2)],
        "/reference": [
            MultiDOFJointTrajectory(header=stamp, joint_names=["tip"], points=[point]),
            MultiDOFJointTrajectory(joint_names=["tip"], points=[point, point]),
        ],
        "/disturbance": [
            AccelStamped(header=stamp, accel=Accel(linear=Vector3(x=0.3, y=0.4))),
            AccelStamped(accel=Accel(linear=Vector3(x=float("inf")))),
        ],
        "/clock": [Clock(clock=Time(sec=1, nanosec=2)), Clock(clock=Time(sec=1, nanosec=3))],
        "/rnn_controller/state": [bag_peer.state_array(5), bag_peer.state_array(6)],
        "/rnn_controller/config": [String(data='{"scheme": "rnn", "ü": 1}'), String(data="{}")],
        "/diagnostics": [
            DiagnosticArray(header=stamp, status=[status]),
            DiagnosticArray(status=[status, status]),
        ],
    }


def _plain(value: object) -> object:
    """rosbags / ros2_runtime message → nested plain values (for comparing the two)."""
    if hasattr(value, "__dataclass_fields__"):
        return {
            k: _plain(getattr(value, k))
            for k in value.__dataclass_fields__
            if not k.isupper() and k != "__msgtype__"
        }
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, bytes) and len(value) == 1:
        return value[0]
    if isinstance(value, float) and np.isnan(value):
        return "nan"
    return value


def _read_all(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(bag) as reader:
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t_ns, bytes(raw)))
    return out


# -- the core -----------------------------------------------------------------------------
def test_core_round_trip_every_conventions_type(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    messages = _convention_messages()
    with BagRecorder(bag, CONVENTION_TOPICS, split_duration=None) as rec:
        t = 1_000_000_000
        for k in range(2):
            for topic, msgs in messages.items():
                rec.write(topic, msgs[k].serialize(), t)
                t += 1000
        rec.split()  # a split in the middle: the bag then has two complete files
        rec.write("/clock", messages["/clock"][0].serialize(), t)

    # rosbags: every message deserializes to what was written, in write order.
    got = _read_all(bag)
    assert set(got) == set(CONVENTION_TOPICS)
    for topic, msgs in messages.items():
        expected = msgs + ([msgs[0]] if topic == "/clock" else [])
        assert [raw for _, raw in got[topic]] == [m.serialize() for m in expected]
        decoded = [
            TS.deserialize_cdr(raw, CONVENTION_TOPICS[topic].msgtype) for _, raw in got[topic]
        ]
        assert [_plain(d) for d in decoded] == [_plain(m) for m in expected]

    # PyPI mcap: counts, channel topics, schema encoding ros2msg, message encoding cdr.
    files = sorted(bag.glob("*.mcap"))
    assert [f.name for f in files] == ["run_0.mcap", "run_1.mcap"]
    total = 0
    for f in files:
        with f.open("rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            assert summary is not None
            for channel in summary.channels.values():
                schema = summary.schemas[channel.schema_id]
                assert channel.message_encoding == "cdr"
                assert schema.encoding == "ros2msg"
                assert schema.name == CONVENTION_TOPICS[channel.topic].msgtype
                assert "offered_qos_profiles" in channel.metadata
            total += sum(1 for _ in reader.iter_messages())
    assert total == 2 * len(messages) + 1

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["custom_data"] == {} and meta["compression_mode"] == ""
    assert meta["message_count"] == total
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000
    assert meta["duration"]["nanoseconds"] == t - 1_000_000_000
    assert meta["relative_file_paths"] == ["run_0.mcap", "run_1.mcap"]
    assert sum(f["message_count"] for f in meta["files"]) == total
    for f in meta["files"]:  # every key rosbag2's yaml decoder reads (yaml.hpp, v9)
        assert set(f) == {"path", "starting_time", "duration", "message_count"}
    assert set(meta) == {
        "version", "storage_identifier", "duration", "starting_time", "message_count",
        "topics_with_message_count", "compression_format", "compression_mode",
        "relative_file_paths", "files", "custom_data", "ros_distro",
    }  # fmt: skip
    by_topic = {x["topic_metadata"]["name"]: x for x in meta["topics_with_message_count"]}
    assert set(by_topic) == set(CONVENTION_TOPICS)
    for topic, spec in CONVENTION_TOPICS.items():
        item = by_topic[topic]
        assert item["message_count"] == (3 if topic == "/clock" else 2)
        tm = item["topic_metadata"]
        assert tm["type"] == spec.msgtype
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == TS.hash_rihs01(spec.msgtype)
        (qos,) = tm["offered_qos_profiles"]
        assert set(qos) == {
            "history", "depth", "reliability", "durability", "deadline", "lifespan",
            "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
        }  # fmt: skip
        assert qos["history"] == "keep_last" and qos["reliability"] == "reliable"
        assert qos["depth"] == spec.offered.depth
    config_qos = by_topic["/rnn_controller/config"]["topic_metadata"]["offered_qos_profiles"][0]
    assert (config_qos["durability"], config_qos["depth"]) == ("transient_local", 1)
    assert by_topic["/reference"]["topic_metadata"]["offered_qos_profiles"][0]["depth"] == 100
    assert not (bag / PARTIAL_DIR).exists()


def test_core_refuses_existing_path_unknown_topic_and_type(tmp_path: Path) -> None:
    (tmp_path / "exists").mkdir()
    with pytest.raises(RecorderError, match="exists already"):
        BagRecorder(tmp_path / "exists", CONVENTION_TOPICS)
    with pytest.raises(RecorderError, match="not a Jazzy type"):
        BagRecorder(tmp_path / "a", {"/x": "nope_msgs/msg/Nope"})
    with (
        BagRecorder(tmp_path / "b", {"/x": "std_msgs/msg/String"}) as rec,
        pytest.raises(RecorderError, match="was not declared"),
    ):
        rec.write("/y", b"", 0)
    with pytest.raises(RecorderError, match="give its type"):
        parse_topic_specs(["/joint_states", "/unknown"])
    specs = parse_topic_specs(["/joint_states", "/chatter:=std_msgs/msg/String"])
    assert specs["/chatter"].msgtype == "std_msgs/msg/String"
    assert specs["/joint_states"] == CONVENTION_TOPICS["/joint_states"]


def test_core_split_by_duration_keeps_closed_files_readable(tmp_path: Path) -> None:
    """After each split the directory is a complete bag, even with a file still open."""
    bag = tmp_path / "b"
    rec = BagRecorder(bag, {"/clock": CONVENTION_TOPICS["/clock"]}, split_duration=0.05)
    written = 0
    deadline = time.monotonic() + TIMEOUT
    while not (bag / "metadata.yaml").exists():  # a condition, not a fixed time
        assert time.monotonic() < deadline
        rec.write("/clock", Clock(clock=Time(sec=written)).serialize(), written)
        written += 1
    rec.write("/clock", Clock(clock=Time(sec=written)).serialize(), written)  # in the open file
    got = _read_all(bag)["/clock"]
    assert len(got) == written  # every message before the split, none after
    assert [t for t, _ in got] == list(range(written))
    rec.close()
    assert len(_read_all(bag)["/clock"]) == written + 1


# -- the node over DDS --------------------------------------------------------------------
def _start_recorder(bag: Path, *params: str) -> subprocess.Popen[str]:
    topics = "['/joint_states', '/rnn_controller/state', '/rnn_controller/config']"
    return subprocess.Popen(
        [sys.executable, "-m", "experiments.recorder", "--ros-args",
         "-p", f"output:={bag}", "-p", f"topics:={topics}", *params],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=dict(os.environ),
    )  # fmt: skip


class _Publisher:
    def __init__(self, config: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, PEER, "--config", config, "--timeout", str(TIMEOUT)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=dict(os.environ),
        )  # fmt: skip

    def expect(self, prefix: str) -> str:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith(prefix):
                return line.strip()
            if line.startswith("NO_SUBSCRIBER"):
                break
        self.proc.kill()
        stderr = self.proc.stderr.read() if self.proc.stderr else ""
        raise AssertionError(f"publisher: no {prefix!r}; stderr: {stderr}")

    def publish(self, n: int) -> int:
        assert self.proc.stdin is not None
        self.proc.stdin.write(f"PUB {n}\n")
        self.proc.stdin.flush()
        return int(self.expect("ACKED").split()[1])

    def close(self) -> None:
        if self.proc.stdin:
            self.proc.stdin.close()
        try:
            self.proc.wait(TIMEOUT)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _assert_prefix(got: dict[str, list[tuple[int, bytes]]], n_min: int, n_max: int) -> int:
    """Both streams hold the first k messages, in order, byte-equal; n_min ≤ k ≤ n_max."""
    js = [raw for _, raw in got.get("/joint_states", [])]
    st = [raw for _, raw in got.get("/rnn_controller/state", [])]
    assert n_min <= len(js) <= n_max and n_min <= len(st) <= n_max, (len(js), len(st))
    assert js == [bag_peer.joint_state(i).serialize() for i in range(len(js))]
    assert st == [bag_peer.state_array(i).serialize() for i in range(len(st))]
    return min(len(js), len(st))


def test_node_records_every_message_and_stops_cleanly_on_sigint(tmp_path: Path) -> None:
    bag = tmp_path / "dds_run"
    pub = _Publisher('{"scheme": "rnn"}')
    pub.expect("READY")  # config already published: the recorder joins late
    rec = _start_recorder(bag)
    try:
        pub.expect("MATCHED")  # the publisher waited for the recorder's subscriptions
        assert pub.publish(N) == N  # every sample acknowledged by the recorder's readers
        rec.send_signal(signal.SIGINT)
        out, err = rec.communicate(timeout=TIMEOUT)
    finally:
        pub.close()
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, err
    summary = [line for line in out.splitlines() if line.startswith("bag_recorder: wrote")]
    assert len(summary) == 1 and f"/joint_states: {N}" in summary[0], out
    got = _read_all(bag)
    assert _assert_prefix(got, N, N) == N
    (config,) = got["/rnn_controller/config"]
    assert TS.deserialize_cdr(config[1], "std_msgs/msg/String").data == '{"scheme": "rnn"}'
    times = [t for t, _ in got["/joint_states"]]
    assert times == sorted(times)  # receive times, in arrival order
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {
        x["topic_metadata"]["name"]: x["message_count"] for x in meta["topics_with_message_count"]
    }
    assert counts == {"/joint_states": N, "/rnn_controller/state": N, "/rnn_controller/config": 1}
    assert not (bag / PARTIAL_DIR).exists()


def test_node_sigkill_loses_at_most_the_open_split(tmp_path: Path) -> None:
    """Messages acknowledged more than split_duration before the kill are in the bag as it
    is left (no recovery needed); recover_bag then adds what the cut file holds."""
    split = 0.5  # [s] split_duration: the documented maximum loss window
    bag = tmp_path / "killed"
    rec = _start_recorder(bag, "-p", f"split_duration:={split}")
    pub = _Publisher("{}")
    try:
        pub.expect("MATCHED")
        first = pub.publish(1000)
        acked_at = time.monotonic()
        meta_path = bag / "metadata.yaml"

        def committed() -> int:
            if not meta_path.exists():
                return 0
            info = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
            counts = {
                x["topic_metadata"]["name"]: x["message_count"]
                for x in info["topics_with_message_count"]
            }
            return min(counts.get("/joint_states", 0), counts.get("/rnn_controller/state", 0))

        deadline = acked_at + TIMEOUT
        while committed() < first:
            assert time.monotonic() < deadline, "acknowledged messages never reached a closed file"
            time.sleep(0.01)  # polling interval of the condition, not a wait for an outcome
        committed_after = time.monotonic() - acked_at
        total = pub.publish(1500)  # these land in the open split
        rec.send_signal(signal.SIGKILL)
        rec.wait(TIMEOUT)
    finally:
        pub.close()
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == -signal.SIGKILL
    # Loose bound on a loaded 2-core machine; the design bound is split_duration plus one
    # writer poll (0.1 s).
    assert committed_after < split + 5.0
    as_left = _assert_prefix(_read_all(bag), first, total)
    assert (bag / PARTIAL_DIR).is_dir()
    recovered = recover_bag(bag)
    after = _assert_prefix(_read_all(bag), as_left, total)
    print(
        f"sigkill: acked {total}, committed {first} in {committed_after:.3f} s, "
        f"bag as left {as_left}, after recover_bag {after} per topic"
    )
    assert after - as_left <= max(recovered.values(), default=0)
    assert not (bag / PARTIAL_DIR).exists()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == sum(len(v) for v in _read_all(bag).values())
    assert recover_bag(bag) == {}  # idempotent


def test_recover_bag_refuses_a_non_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="not a bag directory"):
        recover_bag(tmp_path)


def test_recover_bag_salvages_the_chunks_of_a_cut_file(tmp_path: Path) -> None:
    """What a SIGKILL leaves of the open file (its closed chunks, maybe a cut record) is read
    back by recover_bag as an in-order prefix of what was written."""
    rec = BagRecorder(tmp_path / "live", {"/joint_states": CONVENTION_TOPICS["/joint_states"]},
                      split_duration=None)  # fmt: skip
    sent = [bag_peer.joint_state(i).serialize() for i in range(12_000)]  # > 2 MiB: ≥ 2 chunks
    for i, raw in enumerate(sent):
        rec.write("/joint_states", raw, 1_000 + i)
    (open_file,) = (tmp_path / "live" / PARTIAL_DIR).glob("*/*.mcap")
    killed = tmp_path / "killed"
    (killed / PARTIAL_DIR / "killed_0").mkdir(parents=True)
    data = open_file.read_bytes()  # the file as it is on disk while the recorder runs
    (killed / PARTIAL_DIR / "killed_0" / "killed_0.mcap").write_bytes(data[: len(data) - 7])
    rec.close()
    recovered = recover_bag(killed)
    got = [raw for _, raw in _read_all(killed)["/joint_states"]]
    assert recovered == {"/joint_states": len(got)}
    assert 4_000 < len(got) < len(sent)  # whole chunks only: the in-memory one is lost
    assert got == sent[: len(got)]


def test_node_duration_parameter_and_bad_parameters(tmp_path: Path) -> None:
    rec = _start_recorder(tmp_path / "timed", "-p", "max_duration:=0.3")
    out, err = rec.communicate(timeout=TIMEOUT)
    assert rec.returncode == 0, err
    assert "bag_recorder: wrote" in out and (tmp_path / "timed" / "metadata.yaml").is_file()
    for param, message in (
        ("storage:=rosbag", "must be one of"),
        ("topics:=['/not_in_conventions']", "give its type as"),
        (f"output:={tmp_path / 'timed'}", "exists already"),
    ):
        bad = _start_recorder(tmp_path / "bad", "-p", param)
        _, err = bad.communicate(timeout=TIMEOUT)
        assert bad.returncode == 2 and message in err, err


def test_recover_bag_adds_a_closed_file_missing_from_metadata(tmp_path: Path) -> None:
    """A kill between moving a closed split into the bag and rewriting metadata.yaml."""
    topics = {"/clock": CONVENTION_TOPICS["/clock"]}
    with BagRecorder(tmp_path / "b", topics, split_duration=None) as rec:
        for i in range(10):
            rec.write("/clock", Clock(clock=Time(sec=i)).serialize(), i)
    with BagRecorder(tmp_path / "other", topics, split_duration=None) as rec:
        for i in range(10, 15):
            rec.write("/clock", Clock(clock=Time(sec=i)).serialize(), i)
    shutil.copy(tmp_path / "other" / "other_0.mcap", tmp_path / "b" / "b_1.mcap")
    assert len(_read_all(tmp_path / "b")["/clock"]) == 10  # the unlisted file is not read
    assert recover_bag(tmp_path / "b") == {"/clock": 5}
    got = _read_all(tmp_path / "b")["/clock"]
    assert [t for t, _ in got] == list(range(15))
    assert sorted(f.name for f in (tmp_path / "b").glob("*.mcap")) == ["b_0.mcap", "b_2.mcap"]
