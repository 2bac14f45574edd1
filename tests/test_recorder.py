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

from bag_recorder import (
    CONVENTION_TOPICS,
    PARTIAL_DIR,
    BagRecorder,
    RecorderError,
    parse_topic_specs,
    recover_bag,
)
from experiments.bag import BagError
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
N = 2000  # messages per topic in the DDS test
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
        [sys.executable, "-m", "bag_recorder.node", "--ros-args",
         "-p", f"output:={bag}", "-p", f"topics:={topics}", *params],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=dict(os.environ),
    )  # fmt: skip


class _Publisher:
    def __init__(self, config: str, first: int = 0) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, PEER, "--config", config, "--timeout", str(TIMEOUT),
             "--first", str(first)],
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
        ("storage_preset_profile:=zstd_huge", "must be one of"),
        ("topics:=['/not_in_conventions']", "give its type as"),
        ("topics:=['/joint_states:=std_msgs/msg/String']", "records /joint_states as"),
    ):
        bad = _start_recorder(tmp_path / "timed", "-p", param)
        _, err = bad.communicate(timeout=TIMEOUT)
        assert bad.returncode == 2 and message in err, err
    # Its own finished bag: the same command line goes on recording into it.
    again = _start_recorder(tmp_path / "timed", "-p", "max_duration:=0.3")
    out, err = again.communicate(timeout=TIMEOUT)
    assert again.returncode == 0 and "bag_recorder: resuming" in out, err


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


# -- MCAP files every MCAP tool opens ---------------------------------------------------------
def _same_fields(ours: object, theirs: object, where: str) -> int:
    """rosbags' decoding vs mcap_ros2's, field by field (names from both sides); returns the
    number of leaf values compared."""
    if hasattr(ours, "__dataclass_fields__"):
        names = [k for k in ours.__dataclass_fields__ if k != "__msgtype__" and not k.isupper()]
        assert list(theirs.__slots__) == names, where
        return sum(
            _same_fields(getattr(ours, k), getattr(theirs, k), f"{where}.{k}") for k in names
        )
    if isinstance(ours, np.ndarray):
        ours = ours.tolist()
    if isinstance(theirs, (bytes, bytearray)) and not isinstance(ours, (bytes, bytearray)):
        theirs = list(theirs)
    if isinstance(ours, (list, tuple)):
        assert len(ours) == len(theirs), where
        return sum(
            _same_fields(a, b, f"{where}[{i}]") for i, (a, b) in enumerate(zip(ours, theirs))
        )
    if isinstance(ours, float) and np.isnan(ours):
        assert np.isnan(theirs), where
    else:
        assert ours == theirs and type(ours) is type(theirs), (where, ours, theirs)
    return 1


def decode_every_message_both_ways(mcap_files: list[Path]) -> tuple[int, int]:
    """Decode every message of the files with mcap_ros2's decoder (from the file's own schema
    text) and with rosbags' Jazzy typestore, compare them field by field. Returns (messages,
    leaf values) compared."""
    from mcap_ros2.decoder import DecoderFactory

    messages = leaves = 0
    for f in mcap_files:
        with f.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False
            ):
                assert schema is not None and schema.encoding == "ros2msg"
                ours = TS.deserialize_cdr(message.data, schema.name)
                leaves += _same_fields(ours, decoded, f"{channel.topic}@{message.log_time}")
                messages += 1
    return messages, leaves


def test_zstd_bag_is_chunk_compressed_and_opens_in_plain_mcap_and_mcap_ros2(tmp_path: Path) -> None:
    """storage_preset_profile zstd_fast: every chunk zstd; channel metadata as rosbag2
    (offered_qos_profiles, topic_type_hash = the runtime's RIHS01 = rosbags' hash); the plain
    mcap reader (no rosbag2, no rosbags) reads every message; mcap_ros2's independent decoder
    gives what rosbags gives, field by field, for every message."""
    from ros2_runtime.dds.typehash import type_hash

    bag = tmp_path / "z"
    messages = _convention_messages()
    n_rounds = 400  # several chunks per file
    with BagRecorder(bag, CONVENTION_TOPICS, split_duration=None,
                     storage_preset_profile="zstd_fast") as rec:  # fmt: skip
        t = 1_000_000_000
        for k in range(n_rounds):
            for topic, msgs in messages.items():
                rec.write(topic, msgs[k % 2].serialize(), t)
                t += 1000
            if k == n_rounds // 2:
                rec.split()
    files = sorted(bag.glob("*.mcap"))
    assert [f.name for f in files] == ["z_0.mcap", "z_1.mcap"]
    total = 0
    for f in files:
        assert f.read_bytes()[:8] == b"\x89MCAP0\r\n"
        with f.open("rb") as fh:
            reader = make_reader(fh)
            header = reader.get_header()
            assert header.profile == "ros2"
            summary = reader.get_summary()
            assert summary is not None and summary.chunk_indexes
            assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
            assert all(c.compressed_size < c.uncompressed_size for c in summary.chunk_indexes)
            for channel in summary.channels.values():
                msgtype = CONVENTION_TOPICS[channel.topic].msgtype
                assert channel.metadata["topic_type_hash"] == type_hash(msgtype)
                assert channel.metadata["topic_type_hash"] == TS.hash_rihs01(msgtype)
                assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["depth"] == (
                    CONVENTION_TOPICS[channel.topic].offered.depth
                )
            (rosbag2_meta,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
            inner = yaml.safe_load(rosbag2_meta.metadata["serialized_metadata"])
            assert inner["rosbag2_bagfile_information"]["relative_file_paths"] == [f.name]
            total += sum(1 for _ in reader.iter_messages())
    assert total == n_rounds * len(messages)
    assert decode_every_message_both_ways(files)[0] == total
    # metadata.yaml: storage-level compression is invisible to rosbag2's compression fields.
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (meta["compression_format"], meta["compression_mode"]) == ("", "")
    assert meta["message_count"] == total
    got = _read_all(bag)  # rosbags reads the bag through its metadata.yaml
    assert sum(len(v) for v in got.values()) == total
    assert [raw for _, raw in got["/clock"]] == [
        messages["/clock"][k % 2].serialize() for k in range(n_rounds)
    ]
    with pytest.raises(RecorderError, match="storage_preset_profile"):
        BagRecorder(tmp_path / "bad", CONVENTION_TOPICS, storage_preset_profile="zstd_huge")
    with pytest.raises(RecorderError, match="needs mcap"):
        BagRecorder(tmp_path / "bad", CONVENTION_TOPICS, storage="sqlite3",
                    storage_preset_profile="zstd_fast")  # fmt: skip


def test_recover_bag_keeps_zstd_chunks_and_type_hashes(tmp_path: Path) -> None:
    """A cut zstd file is salvaged into a zstd file with the same channel metadata."""
    rec = BagRecorder(tmp_path / "live", {"/joint_states": CONVENTION_TOPICS["/joint_states"]},
                      split_duration=None, storage_preset_profile="zstd_fast")  # fmt: skip
    sent = [bag_peer.joint_state(i).serialize() for i in range(12_000)]
    for i, raw in enumerate(sent):
        rec.write("/joint_states", raw, 1_000 + i)
    (open_file,) = (tmp_path / "live" / PARTIAL_DIR).glob("*/*.mcap")
    killed = tmp_path / "killed"
    (killed / PARTIAL_DIR / "killed_0").mkdir(parents=True)
    data = open_file.read_bytes()
    (killed / PARTIAL_DIR / "killed_0" / "killed_0.mcap").write_bytes(data[: len(data) - 3])
    rec.close()
    recovered = recover_bag(killed)
    got = [raw for _, raw in _read_all(killed)["/joint_states"]]
    assert recovered == {"/joint_states": len(got)} and 0 < len(got) < len(sent)
    assert got == sent[: len(got)]
    (f,) = killed.glob("*.mcap")
    with f.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    (channel,) = summary.channels.values()
    assert channel.metadata["topic_type_hash"] == TS.hash_rihs01("sensor_msgs/msg/JointState")


# -- rnn-record: bad input is one line, exit 2 -------------------------------------------------
RNN_RECORD = Path(sys.executable).with_name("rnn-record")


@pytest.mark.parametrize(
    "case", ["under_a_file", "unwritable", "missing_params_file", "invalid_yaml", "foreign_dir"]
)
def test_rnn_record_bad_input_is_one_error_line_and_exit_2(tmp_path: Path, case: str) -> None:
    if not RNN_RECORD.exists():
        pytest.skip("rnn-record is not installed next to this interpreter (pip install -e .)")
    (tmp_path / "a_file").write_text("x")
    foreign = tmp_path / "data"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("not a bag")
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("/**:\n  ros__parameters:\n    output: [1,\n")
    if case == "unwritable":
        if os.geteuid() == 0:  # root ignores file modes; sysfs refuses new entries to anyone
            target = Path("/sys/rnn_record_test_bag")
            if not Path("/sys").is_dir():
                pytest.skip("no sysfs to provoke a permission error as root")
        else:
            (tmp_path / "ro").mkdir(mode=0o555)
            target = tmp_path / "ro" / "bag"
        args, expect = ["-p", f"output:={target}"], "cannot write the bag"
    else:
        args, expect = {
            "under_a_file": (["-p", f"output:={tmp_path / 'a_file' / 'bag'}"], "not a directory"),
            "missing_params_file": (["--params-file", str(tmp_path / "nope.yaml")],
                                    "cannot read parameters file"),
            "invalid_yaml": (["--params-file", str(bad_yaml)], "is not valid YAML"),
            "foreign_dir": (["-p", f"output:={foreign}"], "not a bag written by bag_recorder"),
        }[case]  # fmt: skip
    done = subprocess.run(
        [str(RNN_RECORD), "--ros-args", *args, "-p", "max_duration:=0.2"],
        capture_output=True, text=True, timeout=120, check=False, env=dict(os.environ),
    )  # fmt: skip
    # The runtime's one start-up [INFO] line (backend, domain) may precede the error.
    err = [ln for ln in done.stderr.splitlines() if ln.strip() and "[INFO]" not in ln]
    assert done.returncode == 2, done.stderr
    assert len(err) == 1 and err[0].startswith("rnn-record: error: ") and expect in err[0], err
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]  # nothing touched


# -- restart after SIGKILL ---------------------------------------------------------------------
def test_restart_after_sigkill_goes_on_recording_into_the_same_bag(tmp_path: Path) -> None:
    """kill -9 mid-recording, the same command line again: the bag holds the first run's
    messages (all but at most those of the open split: the loss is bounded by it) and every
    message of the second run; the restart says what it kept and recovered, rnn-analyze-level
    readers (rosbags) read one bag, and metadata.yaml counts the restart."""
    split = 0.5  # [s]
    bag = tmp_path / "bag"
    meta_path = bag / "metadata.yaml"

    def committed() -> int:
        if not meta_path.exists():
            return 0
        info = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
        counts = {x["topic_metadata"]["name"]: x["message_count"]
                  for x in info["topics_with_message_count"]}  # fmt: skip
        return min(counts.get("/joint_states", 0), counts.get("/rnn_controller/state", 0))

    params = ("-p", f"split_duration:={split}", "-p", "storage_preset_profile:=zstd_fast")
    rec = _start_recorder(bag, *params)
    pub = _Publisher("{}")
    try:
        pub.expect("MATCHED")
        first = pub.publish(1000)
        deadline = time.monotonic() + TIMEOUT
        while committed() < first:  # the first 1000 are in closed files
            assert time.monotonic() < deadline, "acknowledged messages never reached a closed file"
            time.sleep(0.01)  # polling interval of the condition
        sent1 = pub.publish(1500)  # these land in the open split
        rec.send_signal(signal.SIGKILL)
        rec.wait(TIMEOUT)
    finally:
        pub.close()
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == -signal.SIGKILL
    kept_before = committed()

    rec2 = _start_recorder(bag, *params)  # the same command line
    pub2 = _Publisher("{}", first=sent1)  # indices go on where the first run stopped
    try:
        pub2.expect("MATCHED")
        sent2 = pub2.publish(700) - sent1
        rec2.send_signal(signal.SIGINT)
        out, err = rec2.communicate(timeout=TIMEOUT)
    finally:
        pub2.close()
        if rec2.poll() is None:
            rec2.kill()
    assert rec2.returncode == 0, err
    (resume_line,) = [ln for ln in out.splitlines() if ln.startswith("bag_recorder: resuming")]
    assert "restart 1" in resume_line and "recovered" in resume_line

    got = _read_all(bag)
    js = [raw for _, raw in got["/joint_states"]]
    st = [raw for _, raw in got["/rnn_controller/state"]]
    for stream, make in ((js, bag_peer.joint_state), (st, bag_peer.state_array)):
        run1 = stream[: len(stream) - sent2]
        assert stream[len(run1) :] == [make(sent1 + i).serialize() for i in range(sent2)]
        assert run1 == [make(i).serialize() for i in range(len(run1))]  # an in-order prefix
        lost = sent1 - len(run1)
        # What the kill cost: at most the open split's messages, never a closed file's.
        assert len(run1) >= kept_before >= first and 0 <= lost <= sent1 - first
        print(f"restart: run 1 sent {sent1}, kept {len(run1)} (lost {lost}), run 2 {sent2}")
    info = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"]["bag_recorder.restarts"] == "1"
    assert info["message_count"] == sum(len(v) for v in got.values())
    names = [f.name for f in sorted(bag.glob("*.mcap"))]
    assert names == sorted(info["relative_file_paths"]) and len(set(names)) == len(names)
    assert not (bag / PARTIAL_DIR).exists()
    for f in bag.glob("*.mcap"):  # every file complete, zstd chunks, openable without rosbag2
        with f.open("rb") as fh:
            assert {c.compression for c in make_reader(fh).get_summary().chunk_indexes} <= {"zstd"}


def test_core_resume_continues_its_own_bag_and_refuses_any_other_folder(tmp_path: Path) -> None:
    topics = {"/clock": CONVENTION_TOPICS["/clock"]}
    bag = tmp_path / "b"
    with BagRecorder(bag, topics, split_duration=None) as rec:
        for i in range(5):
            rec.write("/clock", Clock(clock=Time(sec=i)).serialize(), i)
    before = {f.name: f.read_bytes() for f in bag.glob("*.mcap")}
    with BagRecorder(bag, topics, split_duration=None, resume=True) as rec:
        assert rec.resumed is not None and rec.resumed.messages == 5 and rec.resumed.files == 1
        assert rec.resumed.last_ns == 4 and rec.resumed.restarts == 1
        for i in range(5, 8):
            rec.write("/clock", Clock(clock=Time(sec=i)).serialize(), i)
    assert [t for t, _ in _read_all(bag)["/clock"]] == list(range(8))
    assert {f.name: f.read_bytes() for f in bag.glob("b_0.mcap")} == before  # untouched
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == ["b_0.mcap", "b_1.mcap"]
    assert info["custom_data"] == {"bag_recorder.restarts": "1",
                                   "bag_recorder.recovered_messages": "0"}  # fmt: skip
    empty = tmp_path / "empty"
    empty.mkdir()
    with BagRecorder(empty, topics, split_duration=None, resume=True) as rec:
        assert rec.resumed is None
        rec.write("/clock", Clock().serialize(), 1)
    assert len(_read_all(empty)["/clock"]) == 1

    def refused(setup: object, match: str) -> None:
        d = tmp_path / f"foreign_{len(list(tmp_path.iterdir()))}"
        shutil.copytree(bag, d, ignore=shutil.ignore_patterns("*.mcap"))
        for f in bag.glob("*.mcap"):
            shutil.copy(f, d / f.name.replace("b_", f"{d.name}_"))
        meta = (d / "metadata.yaml").read_text().replace("b_", f"{d.name}_")
        (d / "metadata.yaml").write_text(meta)
        setup(d)  # type: ignore[operator]
        listing = sorted(p.name for p in d.rglob("*"))
        with pytest.raises(RecorderError, match=match):
            BagRecorder(d, topics, split_duration=None, resume=True)
        assert sorted(p.name for p in d.rglob("*")) == listing  # nothing written or removed

    refused(
        lambda d: (d / "notes.txt").write_text("x"), "not a bag written by bag_recorder .*notes"
    )
    refused(lambda d: (d / f"{d.name}_7.db3").write_text("x"), "another storage than mcap")
    refused(lambda d: (d / PARTIAL_DIR / "other_0").mkdir(parents=True), "other_0")
    refused(lambda d: (d / "metadata.yaml").write_text(
        (d / "metadata.yaml").read_text().replace("compression_mode: ''",
                                                  "compression_mode: file")),
        "compression_mode file")  # fmt: skip
    refused(lambda d: (d / "metadata.yaml").write_text(
        (d / "metadata.yaml").read_text().replace(f"- {d.name}_1.mcap", "- elsewhere.mcap")),
        "lists 'elsewhere.mcap'")  # fmt: skip
    with pytest.raises(RecorderError, match="records /clock as rosgraph_msgs/msg/Clock"):
        BagRecorder(bag, {"/clock": "std_msgs/msg/String"}, split_duration=None, resume=True)
    with pytest.raises(RecorderError, match="exists already"):
        BagRecorder(bag, topics, split_duration=None)  # resume is the node's choice


# -- a burst from a KEEP_LAST writer at a stalled recorder -------------------------------------
BURST = 20_000


@pytest.mark.slow
@pytest.mark.integration
def test_burst_at_a_stalled_recorder_every_message_is_recorded_or_counted_lost(
    tmp_path: Path,
) -> None:
    """A plain Cyclone writer with the suite's /joint_states QoS (reliable, KEEP_LAST 10)
    writes 20 000 samples as fast as it can while the recorder is stopped (SIGSTOP) for part
    of the burst: the writer's history cannot cover that, so samples may be lost; whatever
    the load, the bag holds an in-order subsequence of what was sent, and the recorder's
    count of missing messages is exactly what the bag lacks (printed, and in metadata.yaml)."""
    bag = tmp_path / "burst"
    rec = subprocess.Popen(
        [sys.executable, "-m", "bag_recorder.node", "--ros-args",
         "-p", f"output:={bag}", "-p", "topics:=['/joint_states']"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    writer = subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name("burst_writer.py")), str(BURST)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    lines: list[str] = []
    try:
        assert writer.stdout is not None
        for line in writer.stdout:
            lines.append(line.strip())
            if line.startswith("BURST"):
                rec.send_signal(signal.SIGSTOP)  # the slowed recorder: nothing drains its socket
                time.sleep(0.3)  # the stall injected, not a wait for an outcome
                rec.send_signal(signal.SIGCONT)
            if line.startswith(("ACKED", "NO_SUBSCRIBER")):
                break
        assert writer.wait(TIMEOUT) == 0, (lines, writer.stderr.read() if writer.stderr else "")
        rec.send_signal(signal.SIGINT)
        out, err = rec.communicate(timeout=TIMEOUT)
    finally:
        for p in (writer, rec):
            if p.poll() is None:
                p.send_signal(signal.SIGCONT)
                p.kill()
                p.wait()
    assert rec.returncode == 0, err
    got = [raw for _, raw in _read_all(bag).get("/joint_states", [])]
    sent = {bag_peer.joint_state(i).serialize(): i for i in range(BURST)}
    index = [sent[raw] for raw in got]  # every recorded message is one that was sent ...
    assert index == sorted(set(index))  # ... once, in order
    lost_line = [ln for ln in out.splitlines() if "messages (gaps in the stamps" in ln]
    assert len(lost_line) == 1, out
    counted = int(lost_line[0].split()[2])
    assert len(got) + counted == BURST, (len(got), counted, lost_line)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"]["bag_recorder.missing_messages"] == f'{{"/joint_states": {counted}}}'
    print(f"burst: {lines[-2]}; recorded {len(got)} of {BURST}, counted lost {counted}")


@pytest.mark.slow
@pytest.mark.integration
def test_sigkill_loses_nothing_flushed_and_the_restart_counts_the_gap(tmp_path: Path) -> None:
    """One split for the whole first run (split_duration 60 s): only the flush interval makes
    its messages durable. Once the open file holds everything acknowledged, kill -9 loses
    none of it (recover_bag on the restart salvages the flushed chunks). The second run starts
    100 messages later (published while no recorder ran): the restarted recorder counts
    exactly those 100 as lost on /joint_states, prints it and writes it into metadata.yaml."""
    from bag_recorder.recovery import _salvage_mcap

    bag = tmp_path / "bag"
    params = ("-p", "split_duration:=60.0", "-p", "flush_interval:=0.1")

    def on_disk() -> int:
        """/joint_states messages the open file holds in whole chunks (what a kill keeps)."""
        n = 0
        for cut in (bag / PARTIAL_DIR).glob("*/*.mcap"):
            channels, messages, _ = _salvage_mcap(cut)
            n += sum(1 for cid, _, _ in messages
                     if cid in channels and channels[cid].topic == "/joint_states")  # fmt: skip
        return n

    rec = _start_recorder(bag, *params)
    pub = _Publisher("{}")
    try:
        pub.expect("MATCHED")
        sent1 = pub.publish(1500)  # < one 768 KiB chunk: without a flush all of it in memory
        deadline = time.monotonic() + TIMEOUT
        while on_disk() < sent1:
            assert time.monotonic() < deadline, "acknowledged messages never reached the disk"
            time.sleep(0.02)  # polling interval of the condition
        rec.send_signal(signal.SIGKILL)
        rec.wait(TIMEOUT)
    finally:
        pub.close()
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == -signal.SIGKILL
    skipped = 100
    rec2 = _start_recorder(bag, *params)  # the same command line
    pub2 = _Publisher("{}", first=sent1 + skipped)
    try:
        pub2.expect("MATCHED")
        sent2 = pub2.publish(500) - sent1 - skipped
        rec2.send_signal(signal.SIGINT)
        out, err = rec2.communicate(timeout=TIMEOUT)
    finally:
        pub2.close()
        if rec2.poll() is None:
            rec2.kill()
    assert rec2.returncode == 0, err
    js = [raw for _, raw in _read_all(bag)["/joint_states"]]
    want = [bag_peer.joint_state(i).serialize() for i in range(sent1)]
    want += [bag_peer.joint_state(sent1 + skipped + i).serialize() for i in range(sent2)]
    assert js == want  # nothing acknowledged and flushed before the kill was lost
    (lost_line,) = [ln for ln in out.splitlines() if "messages (gaps in the stamps" in ln]
    assert lost_line.startswith(f"bag_recorder: LOST {skipped} messages"), out
    assert f"LOST {skipped} messages on /joint_states" in out
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"]["bag_recorder.missing_messages"] == f'{{"/joint_states": {skipped}}}'
    print(f"kill -9 after a flush: run 1 {sent1} kept {sent1}; gap of {skipped} counted")


def test_metadata_yaml_assembled_per_file_equals_a_full_dump(tmp_path: Path) -> None:
    """metadata.yaml is rewritten after every split from per-file text dumped once (a full
    dump grew with the run); it is the text a full safe_dump of the same metadata gives, also
    after a resume adds files to a loaded index."""
    topics = {"/clock": CONVENTION_TOPICS["/clock"]}
    bag = tmp_path / "b"

    def full_dump(rec: BagRecorder) -> str:
        data = rec._index.metadata()
        return yaml.safe_dump(data, default_flow_style=False, sort_keys=False, allow_unicode=True)

    with BagRecorder(bag, topics, split_duration=None) as rec:
        for i in range(7):
            rec.write("/clock", Clock(clock=Time(sec=i)).serialize(), i)
            rec.split()
            assert (bag / "metadata.yaml").read_text() == full_dump(rec)
    with BagRecorder(bag, topics, split_duration=None, resume=True) as rec:
        rec.custom_data["x"] = "a: 'b'\n  files: []"  # text that looks like the lists
        for i in range(3):
            rec.write("/clock", Clock(clock=Time(sec=10 + i)).serialize(), 10 + i)
            rec.split()
            assert (bag / "metadata.yaml").read_text() == full_dump(rec)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(info["files"]) == len(info["relative_file_paths"]) == 10
    assert info["message_count"] == 10 and info["custom_data"]["x"] == "a: 'b'\n  files: []"


def test_recorder_asks_cyclone_for_deep_receive_queues_unless_the_user_set_them(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The recorder's own Cyclone settings go before the user's $CYCLONEDDS_URI (later
    fragments win), and a setting the user names is not added at all."""
    from bag_recorder import node

    user = "<CycloneDDS><Domain Id='any'><General/></Domain></CycloneDDS>"
    monkeypatch.setenv("CYCLONEDDS_URI", user)
    node._ask_for_receive_buffers()
    uri = os.environ["CYCLONEDDS_URI"]
    assert uri.endswith("," + user)
    assert f'max="{node.RECEIVE_BUFFER}"' in uri
    assert f"<DeliveryQueueMaxSamples>{node.DELIVERY_QUEUE_SAMPLES}<" in uri
    mine = "<CycloneDDS><Domain><Internal><SocketReceiveBufferSize min='2MB'/></Internal>"
    monkeypatch.setenv("CYCLONEDDS_URI", mine + "</Domain></CycloneDDS>")
    node._ask_for_receive_buffers()
    uri = os.environ["CYCLONEDDS_URI"]
    assert uri.count("SocketReceiveBufferSize") == 1 and "DeliveryQueueMaxSamples" in uri
