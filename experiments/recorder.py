"""``bag_recorder``: records the suite's topics into a rosbag2 bag (console script ``rnn-record``).

Bag format: rosbag2 metadata version 9, MCAP storage (``storage:=sqlite3`` also works),
serialization ``cdr``, one ``offered_qos_profiles`` list per topic, ``ros_distro: jazzy``.
Every storage file is written by rosbags' :class:`rosbags.rosbag2.Writer`; the bag's
``metadata.yaml`` is composed here from the per-file metadata rosbags writes, because the
bag is split into several files (below).

Time stamps: each message is logged with its **receive time** — the recorder node's clock
(``now()``, so ``/clock`` when ``use_sim_time:=true``) read in the subscription callback — as
``ros2 bag record`` does; header stamps are not used (not every type has one, and a bag
should show when data arrived). ``experiments.bag.read_run`` uses the state records' own
``stamp_ns`` field, so analysis does not depend on this choice.

Kill safety (SIGKILL, power loss): the bag is split into files of at most
``split_duration`` seconds of wall time (default 1 s). A split is written by its own rosbags
Writer in ``BAG/.partial/NAME_k/`` and, once closed (MCAP summary and footer written), moved
to ``BAG/NAME_k.mcap``; then ``BAG/metadata.yaml`` is rewritten atomically (write, fsync,
rename) to list every closed file. So at any instant the bag directory is a complete bag of
all closed splits, readable by rosbags, ``mcap`` and ``ros2 bag``, and a kill loses at most
the open split: **the messages received during the last ``split_duration`` seconds** (plus
the writer's idle poll, ≤ 0.1 s, and whatever is still queued in memory, normally nothing).
One exception: a kill in the few milliseconds between moving a closed file into the bag
and rewriting metadata.yaml leaves that file unlisted (then up to ``2 × split_duration``
are missing from the bag as left). :func:`recover_bag` repairs both cases: it adds unlisted
files, and salvages from the cut file of the open split what it holds on disk (its whole
MCAP chunks; rosbags keeps the current ≤ 1 MiB chunk in memory) with PyPI ``mcap``'s
stream reader. With ``storage:=sqlite3`` the open split holds nothing (rosbags commits only
on close), so only the closed splits survive.

Types: the topics of msgs_conventions.md have a built-in type and publisher QoS
(:data:`CONVENTION_TOPICS`). Any other topic must be given as ``"topic:=pkg/msg/Type"`` in
``topics``: ros2_runtime exposes no discovery of other participants' types or QoS, so the
recorder cannot learn them; such topics are subscribed reliable/volatile and recorded with
rmw's default profile (KEEP_LAST 10, reliable, volatile) as their offered QoS.

Subscriptions: reliable, KEEP_ALL (nothing dropped on the reader side: every message a
reliable publisher sends is recorded), volatile — transient local on
``/rnn_controller/config`` so a recorder started late still gets the latched config.
``/clock`` is published reliable (conventions), so a reliable subscription matches. The
callback only timestamps the message and appends it to an unbounded queue (never blocks);
a writer thread serializes (the runtime's IdlStruct ``serialize()``, byte-equal to rosbags'
CDR) and writes.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import queue
import shutil
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Self

import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore

from experiments.bag import BagError

__all__ = [
    "CONVENTION_TOPICS",
    "DEFAULT_SPLIT_DURATION_S",
    "PARTIAL_DIR",
    "BagRecorder",
    "RecorderError",
    "TopicSpec",
    "main",
    "offered_qos",
    "parse_topic_specs",
    "recover_bag",
]

#: rmw's RMW_DURATION_INFINITE as ROS reports it for unset deadline/lifespan/lease.
INFINITE_TIME = QosTime(9223372036, 854775807)

#: Where the split being written lives (inside the bag directory).
PARTIAL_DIR = ".partial"

DEFAULT_SPLIT_DURATION_S = 1.0

_STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


def offered_qos(depth: int, *, transient_local: bool = False) -> Qos:
    """A reliable KEEP_LAST ``depth`` publisher profile as rosbag2 records it (v9 metadata)."""
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        INFINITE_TIME,
        INFINITE_TIME,
        QosLiveliness.AUTOMATIC,
        INFINITE_TIME,
        False,
    )


class TopicSpec(NamedTuple):
    """What the recorder needs to know about a topic."""

    msgtype: str
    """ROS type name, ``pkg/msg/Name``."""
    offered: Qos
    """The publisher's offered QoS, recorded in the bag."""

    @property
    def transient_local(self) -> bool:
        return self.offered.durability == QosDurability.TRANSIENT_LOCAL


#: msgs_conventions.md's topics: type and the publisher's QoS.
CONVENTION_TOPICS: dict[str, TopicSpec] = {
    "/joint_states": TopicSpec("sensor_msgs/msg/JointState", offered_qos(10)),
    "/effort_controller/commands": TopicSpec("std_msgs/msg/Float64MultiArray", offered_qos(10)),
    "/reference": TopicSpec("trajectory_msgs/msg/MultiDOFJointTrajectory", offered_qos(100)),
    "/disturbance": TopicSpec("geometry_msgs/msg/AccelStamped", offered_qos(100)),
    "/clock": TopicSpec("rosgraph_msgs/msg/Clock", offered_qos(10)),
    "/rnn_controller/state": TopicSpec("std_msgs/msg/Float64MultiArray", offered_qos(100)),
    "/rnn_controller/config": TopicSpec(
        "std_msgs/msg/String", offered_qos(1, transient_local=True)
    ),
    "/diagnostics": TopicSpec("diagnostic_msgs/msg/DiagnosticArray", offered_qos(10)),
}


class RecorderError(BagError):
    """Bad recorder configuration or a failure while writing."""


def parse_topic_specs(entries: Sequence[str]) -> dict[str, TopicSpec]:
    """``topics`` parameter entries → topic specs.

    An entry is a conventions topic (``/joint_states``) or ``topic:=pkg/msg/Type`` for any
    other topic (also allowed to override a conventions topic's type).

    Raises:
        RecorderError: an unknown topic without a type, a malformed type, a repeated topic.
    """
    out: dict[str, TopicSpec] = {}
    for entry in entries:
        topic, sep, msgtype = (s.strip() for s in entry.partition(":="))
        if not topic:
            msg = f"topics: empty topic name in {entry!r}"
            raise RecorderError(msg)
        if sep:
            if msgtype.count("/") != 2 or "/msg/" not in msgtype:
                msg = f"topics: type of {topic!r} must look like pkg/msg/Name, got {msgtype!r}"
                raise RecorderError(msg)
            known = CONVENTION_TOPICS.get(topic)
            spec = TopicSpec(msgtype, known.offered if known else offered_qos(10))
        elif topic in CONVENTION_TOPICS:
            spec = CONVENTION_TOPICS[topic]
        else:
            msg = (
                f"topics: {topic!r} is not a topic of msgs_conventions.md; give its type as "
                f"'{topic}:=pkg/msg/Type'"
            )
            raise RecorderError(msg)
        if topic in out:
            msg = f"topics: {topic!r} listed twice"
            raise RecorderError(msg)
        out[topic] = spec
    return out


def _dump_yaml(data: Any) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False, allow_unicode=True)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class _BagIndex:
    """The closed files of a split bag and its metadata.yaml (rewritten on every change)."""

    def __init__(self, path: Path, storage: str) -> None:
        self.path = path
        self.storage = storage
        self.files: list[dict[str, Any]] = []
        self.topic_meta: dict[str, dict[str, Any]] = {}
        self.counts: dict[str, int] = {}

    @classmethod
    def load(cls, path: Path) -> _BagIndex:
        """The index of an existing bag (empty if it has no metadata.yaml yet)."""
        meta_path = path / "metadata.yaml"
        info: dict[str, Any] = {}
        if meta_path.is_file():
            info = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
            info = info["rosbag2_bagfile_information"]
        index = cls(path, info.get("storage_identifier", "mcap"))
        index.files = list(info.get("files", []))
        for item in info.get("topics_with_message_count", []):
            name = item["topic_metadata"]["name"]
            index.topic_meta[name] = item["topic_metadata"]
            index.counts[name] = item["message_count"]
        return index

    def split_dir(self, k: int) -> Path:
        return self.path / PARTIAL_DIR / f"{self.path.name}_{k}"

    def next_split_index(self) -> int:
        """One more than any split index used in the bag (closed or partial)."""
        indices = [-1]
        for entry in [*self.path.iterdir(), *(self.path / PARTIAL_DIR).glob("*")]:
            prefix, _, k = entry.name.split(".")[0].rpartition("_")
            if prefix == self.path.name and k.isdigit():
                indices.append(int(k))
        return max(indices) + 1

    def add_closed_split(self, split_dir: Path) -> None:
        """Move the file of a closed rosbags bag ``split_dir`` into the bag, update
        metadata.yaml (atomically), remove ``split_dir``."""
        meta = yaml.safe_load((split_dir / "metadata.yaml").read_text(encoding="utf-8"))
        info = meta["rosbag2_bagfile_information"]
        (file_name,) = info["relative_file_paths"]
        os.replace(split_dir / file_name, self.path / file_name)
        shutil.rmtree(split_dir)
        self.files.extend(info["files"])
        for item in info["topics_with_message_count"]:
            name = item["topic_metadata"]["name"]
            self.topic_meta.setdefault(name, item["topic_metadata"])
            self.counts[name] = self.counts.get(name, 0) + item["message_count"]
        _write_atomic(self.path / "metadata.yaml", _dump_yaml(self.metadata()))

    def metadata(self) -> dict[str, Any]:
        """rosbag2 v9 metadata of the closed files."""
        files = [f for f in self.files if f["message_count"] > 0]
        total = sum(f["message_count"] for f in files)
        start = min((f["starting_time"]["nanoseconds_since_epoch"] for f in files), default=0)
        end = max(
            (f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
             for f in files),
            default=0,
        )  # fmt: skip
        return {
            "rosbag2_bagfile_information": {
                "version": 9,
                "storage_identifier": self.storage,
                "duration": {"nanoseconds": end - start},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": total,
                "topics_with_message_count": [
                    {"topic_metadata": meta, "message_count": self.counts[name]}
                    for name, meta in self.topic_meta.items()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [f["path"] for f in self.files],
                "files": self.files,
                # An empty map, as rosbag2 writes it: its yaml-cpp decoder rejects null here.
                "custom_data": {},
                "ros_distro": "jazzy",
            }
        }


class BagRecorder:
    """The recording core, without DDS: ``write(topic, raw_cdr, t_ns)`` into a split bag.

    Not thread-safe: one thread calls :meth:`write`, :meth:`maybe_split`, :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        topics: Mapping[str, TopicSpec | str],
        *,
        storage: str = "mcap",
        split_duration: float | None = DEFAULT_SPLIT_DURATION_S,
    ) -> None:
        """Create the bag directory and open the first split.

        Args:
            path: Bag directory; must not exist (its parent is created if needed).
            topics: topic → :class:`TopicSpec`, or → ``pkg/msg/Type`` (offered QoS then the
                conventions' profile for that topic, else KEEP_LAST 10 reliable volatile).
            storage: ``"mcap"`` or ``"sqlite3"``.
            split_duration: Close the open file and start a new one after this many
                seconds of wall time [s] (checked on :meth:`write` and :meth:`maybe_split`);
                ``None``: one file, closed by :meth:`close` (no kill safety).

        Raises:
            RecorderError: ``path`` exists, unknown storage or type, bad split duration.
        """
        self.path = Path(path)
        if self.path.exists():
            msg = f"bag recorder: output {str(self.path)!r} exists already; choose a new directory"
            raise RecorderError(msg)
        if storage not in _STORAGE:
            msg = f"bag recorder: storage must be one of {sorted(_STORAGE)}, got {storage!r}"
            raise RecorderError(msg)
        if split_duration is not None and not split_duration > 0:
            msg = f"bag recorder: split_duration must be > 0 s, got {split_duration!r}"
            raise RecorderError(msg)
        self.storage = storage
        self.split_duration = split_duration
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.topics: dict[str, TopicSpec] = {}
        for topic, spec in topics.items():
            if isinstance(spec, str):
                known = CONVENTION_TOPICS.get(topic)
                offered = known.offered if known and known.msgtype == spec else offered_qos(10)
                spec = TopicSpec(spec, offered)
            if spec.msgtype not in self.typestore.fielddefs:
                msg = f"bag recorder: type {spec.msgtype!r} of {topic!r} is not a Jazzy type"
                raise RecorderError(msg)
            self.topics[topic] = spec
        self.counts: dict[str, int] = dict.fromkeys(self.topics, 0)
        self._index = _BagIndex(self.path, storage)
        self._writer: Writer | None = None
        self._conns: dict[str, Any] = {}
        self._split_index = 0
        self._split_count = 0
        self._split_opened = 0.0
        self._closed = False
        self.path.mkdir(parents=True)
        self._open_split()

    # -- splits -----------------------------------------------------------------------
    def _open_split(self) -> None:
        writer = Writer(
            self._index.split_dir(self._split_index),
            version=9,
            storage_plugin=_STORAGE[self.storage],
        )
        writer.open()
        self._conns = {
            topic: writer.add_connection(
                topic,
                spec.msgtype,
                typestore=self.typestore,
                serialization_format="cdr",
                offered_qos_profiles=[spec.offered],
            )
            for topic, spec in self.topics.items()
        }
        self._writer = writer
        self._split_count = 0
        self._split_opened = time.monotonic()

    def _close_split(self) -> None:
        """Close the open split, move its file into the bag, rewrite metadata.yaml."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        writer.close()
        self._index.add_closed_split(self._index.split_dir(self._split_index))
        self._split_index += 1

    def split(self) -> None:
        """Close the open file now (if it holds messages) and start the next one."""
        if self._closed:
            msg = "bag recorder: split() after close()"
            raise RecorderError(msg)
        if self._split_count == 0:
            self._split_opened = time.monotonic()
            return
        self._close_split()
        self._open_split()

    def maybe_split(self) -> bool:
        """Split if the open file is older than ``split_duration`` and not empty."""
        if (
            self.split_duration is not None
            and self._split_count > 0
            and time.monotonic() - self._split_opened >= self.split_duration
        ):
            self.split()
            return True
        return False

    # -- writing ----------------------------------------------------------------------
    def write(self, topic: str, raw: bytes | memoryview, t_ns: int) -> None:
        """Log one serialized message (CDR incl. its 4-byte header) at ``t_ns`` [ns].

        Raises:
            RecorderError: unknown topic, or the recorder is closed.
        """
        if self._closed or self._writer is None:
            msg = "bag recorder: write() after close()"
            raise RecorderError(msg)
        conn = self._conns.get(topic)
        if conn is None:
            msg = f"bag recorder: topic {topic!r} was not declared; declared: {list(self.topics)}"
            raise RecorderError(msg)
        self._writer.write(conn, int(t_ns), raw)
        self.counts[topic] += 1
        self._split_count += 1
        self.maybe_split()

    def close(self) -> dict[str, int]:
        """Finalise: close the open file (kept only if it holds messages or is the only one),
        write metadata.yaml, remove the partial directory. Returns messages per topic."""
        if self._closed:
            return dict(self.counts)
        self._closed = True
        if self._split_count > 0 or not self._index.files:
            self._close_split()
        elif self._writer is not None:
            self._writer.close()
            self._writer = None
        shutil.rmtree(self.path / PARTIAL_DIR, ignore_errors=True)
        return dict(self.counts)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- recovery ----------------------------------------------------------------------------
def recover_bag(path: str | Path) -> dict[str, int]:
    """Make a killed recorder's bag whole again; returns messages recovered per topic.

    Each cut file in ``BAG/.partial/`` is read with PyPI ``mcap``'s stream reader up to the
    cut (the records of every chunk written before the kill), written as one more complete
    file of the bag by rosbags' Writer, and ``metadata.yaml`` is rewritten to list every
    file. A bag without cut files is left as it is (and returns ``{}``).

    Raises:
        BagError: ``path`` is not a bag directory of this recorder.
    """
    bag = Path(path)
    partial = bag / PARTIAL_DIR
    meta_path = bag / "metadata.yaml"
    if not bag.is_dir() or not (partial.is_dir() or meta_path.is_file()):
        msg = f"recover_bag: {str(bag)!r} is not a bag directory written by bag_recorder"
        raise BagError(msg)
    index = _BagIndex.load(bag)
    listed = {f["path"] for f in index.files}
    # Cut files of open splits, and closed files a kill left unlisted (killed between moving
    # a closed file into the bag and rewriting metadata.yaml).
    cut_files = sorted(partial.glob("*/*.mcap")) if partial.is_dir() else []
    cut_files += sorted(f for f in bag.glob("*.mcap") if f.name not in listed)
    next_index = index.next_split_index()
    recovered: dict[str, int] = {}
    for cut in cut_files:
        channels, messages = _salvage_mcap(cut)
        if messages:
            split_dir = index.split_dir(next_index)
            counts = _write_split(split_dir, channels, messages)
            index.add_closed_split(split_dir)
            next_index += 1
            for topic, count in counts.items():
                recovered[topic] = recovered.get(topic, 0) + count
        if cut.parent == bag:
            cut.unlink()
        else:
            shutil.rmtree(cut.parent)
    # sqlite3 splits are committed only when closed (rosbags): an open one holds nothing.
    if partial.is_dir() and not any(partial.glob("*/*.db3")):
        shutil.rmtree(partial)
    return recovered


def _salvage_mcap(
    path: Path,
) -> tuple[dict[int, tuple[str, str, list[Qos]]], list[tuple[int, int, bytes]]]:
    """Channels (id → topic, type, offered QoS) and messages (channel id, log time [ns],
    CDR) of an MCAP file, read in file order up to where it is cut."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str, list[Qos]]] = {}
    messages: list[tuple[int, int, bytes]] = []
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    qos = parse_qos(record.metadata.get("offered_qos_profiles", ""))
                    channels[record.id] = (record.topic, schemas[record.schema_id], qos)
                elif isinstance(record, Message):
                    messages.append((record.channel_id, record.log_time, record.data))
        except Exception:  # noqa: BLE001, S110 - the file ends inside a record: keep what was read
            pass
    return channels, messages


def _write_split(
    split_dir: Path,
    channels: Mapping[int, tuple[str, str, list[Qos]]],
    messages: Sequence[tuple[int, int, bytes]],
) -> dict[str, int]:
    """Write salvaged messages ``(channel id, log time [ns], CDR)`` as one rosbags MCAP bag."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    with Writer(split_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {
            cid: writer.add_connection(
                topic, msgtype, typestore=typestore, offered_qos_profiles=qos
            )
            for cid, (topic, msgtype, qos) in channels.items()
        }
        for cid, t_ns, data in messages:
            if cid in conns:
                writer.write(conns[cid], t_ns, data)
                counts[channels[cid][0]] = counts.get(channels[cid][0], 0) + 1
    return counts


# -- the node ------------------------------------------------------------------------------
def _serialize(msg: Any) -> bytes:
    from ros2_runtime.dds.node import RawSample  # noqa: PLC0415

    if isinstance(msg, RawSample):  # dds backend, raw subscription: the bytes off the wire
        return bytes(msg.data)
    """CDR bytes (with the 4-byte encapsulation header) of a received message."""
    serialize = getattr(msg, "serialize", None)
    if serialize is not None:  # dds backend: cyclonedds IdlStruct, XCDR1 = rosbags' CDR
        return bytes(serialize())
    from rclpy.serialization import serialize_message  # rclpy backend (never run here)

    return bytes(serialize_message(msg))


class _WriterThread:
    """Owns the :class:`BagRecorder`; the subscription callbacks only enqueue."""

    def __init__(self, recorder: BagRecorder) -> None:
        self.recorder = recorder
        self.queue: queue.SimpleQueue[tuple[str, int, Any] | None] = queue.SimpleQueue()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="bag_writer", daemon=True)
        self._thread.start()

    def put(self, topic: str, t_ns: int, msg: Any) -> None:
        self.queue.put((topic, t_ns, msg))

    def _run(self) -> None:
        rec = self.recorder
        poll = min(0.1, rec.split_duration / 4) if rec.split_duration else 0.1
        try:
            while True:
                try:
                    item = self.queue.get(timeout=poll)
                except queue.Empty:
                    rec.maybe_split()
                    continue
                if item is None:
                    return
                topic, t_ns, msg = item
                rec.write(topic, _serialize(msg), t_ns)
        except BaseException as exc:  # noqa: BLE001 - reported by stop()
            self.error = exc

    def stop(self) -> dict[str, int]:
        """Write everything queued, then finalise the bag."""
        self.queue.put(None)
        self._thread.join()
        if self.error is None:
            return self.recorder.close()
        with contextlib.suppress(Exception):  # keep the closed splits; report the first error
            self.recorder.close()
        msg = f"bag recorder: writing failed: {self.error}"
        raise RecorderError(msg) from self.error


def _default_output() -> str:
    return _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def main(argv: Sequence[str] | None = None) -> int:
    """``rnn-record [--ros-args -p topics:="[...]" -p output:=DIR -p storage:=mcap
    -p max_duration:=S -p split_duration:=S]``; exit 0 after a clean stop (SIGINT/SIGTERM or
    ``duration``), 2 on a bad parameter, 1 when writing failed."""
    import ros2_runtime as rt

    args = list(sys.argv if argv is None else [sys.argv[0], *argv])
    rt.init(args)
    try:
        node = rt.create_node("bag_recorder", args=args)
        try:
            topics_param = node.declare_parameter(
                "topics",
                list(CONVENTION_TOPICS),
                type_=rt.ParameterType.STRING_ARRAY,
                validators=[rt.not_empty],
                description="topics to record; other than the conventions' as topic:=pkg/msg/Type",
            ).value
            output = node.declare_parameter(
                "output", "", description="bag directory (must not exist); default rosbag2_<time>"
            ).value
            storage = node.declare_parameter(
                "storage", "mcap", validators=[rt.one_of("mcap", "sqlite3")]
            ).value
            duration = node.declare_parameter(
                # Not "duration": a scenario's /** section sets that for the run (sim time); the
                # recorder must not stop on it.
                "max_duration",
                0.0,
                validators=[rt.in_range(0.0, 1e9)],
                description="stop after this many seconds [s]; 0: until SIGINT/SIGTERM",
            ).value
            split_duration = node.declare_parameter(
                "split_duration",
                DEFAULT_SPLIT_DURATION_S,
                validators=[rt.positive],
                description="seconds per bag file [s]: the most a SIGKILL can lose",
            ).value
            ready_topics = node.declare_parameter(
                "ready_topics",
                [],
                type_=rt.ParameterType.STRING_ARRAY,
                description="announce on /sim/ready once each of these topics has a publisher",
            ).value
            specs = parse_topic_specs(topics_param)
            not_recorded = [t for t in ready_topics if t not in specs]
            if not_recorded:
                msg = f"parameter 'ready_topics': {not_recorded} are not among the recorded topics"
                raise RecorderError(msg)
            recorder = BagRecorder(
                output or _default_output(), specs, storage=storage, split_duration=split_duration
            )
        except (rt.Ros2RuntimeError, RecorderError, WriterError) as exc:
            sys.stderr.write(f"bag_recorder: error: {exc}\n")
            return 2
        log = node.get_logger()
        writer = _WriterThread(recorder)
        clock = node.get_clock()
        stats: dict[str, Any] = {"received": 0, "last": None}
        subs = []
        for topic, spec in specs.items():
            cls = rt.get_message_type(spec.msgtype)
            qos = rt.QoSProfile(
                history=rt.HistoryPolicy.KEEP_ALL,
                depth=0,
                reliability=rt.ReliabilityPolicy.RELIABLE,
                durability=(
                    rt.DurabilityPolicy.TRANSIENT_LOCAL
                    if spec.transient_local
                    else rt.DurabilityPolicy.VOLATILE
                ),
            )

            def on_msg(msg: Any, _topic: str = topic) -> None:
                stats["received"] += 1
                stats["last"] = time.monotonic()
                writer.put(_topic, clock.now_ns(), msg)
                if writer.error is not None:  # the disk side failed: stop rather than hoard
                    rt.request_shutdown()

            # On the dds backend the samples are taken as the CDR bytes that came off the wire:
            # nothing is decoded or re-encoded, so recording keeps up with a 1 kHz run.
            kw = {"raw": True} if rt.backend_name() == "dds" else {}
            subs.append(node.create_subscription(cls, topic, on_msg, qos, **kw))
        log.info(f"recording {len(specs)} topics into '{recorder.path}' ({storage})")
        from ros2_runtime.suite import Ready  # noqa: PLC0415

        by_topic = dict(zip(specs, subs))
        ready = Ready(node) if ready_topics else None
        since: float | None = None
        deadline = time.monotonic() + duration if duration > 0 else None
        while rt.ok():
            rt.spin_once(node, timeout_sec=0.05)
            now = time.monotonic()
            if ready is not None and not ready.sent:
                # Part of a run's start-up handshake: the plant waits for this before step 0.
                if all(by_topic[t].get_publisher_count() >= 1 for t in ready_topics):
                    since = since or now
                    if now - since >= 0.15:
                        ready.announce()
                        log.info(f"matched publishers on {len(ready_topics)} topics: ready")
                else:
                    since = None
            if deadline is not None and now >= deadline:
                break
        stopped = time.monotonic()
        idle = "" if stats["last"] is None else f", the last {stopped - stats['last']:.2f} s before the stop"
        log.info(f"stopping: {stats['received']} messages received{idle}")
        # Deliver what DDS already holds before finalising (dds backend: Subscription.take).
        for sub, topic in zip(subs, specs):
            while hasattr(sub, "take") and (batch := sub.take()):
                for msg in batch:
                    writer.put(topic, clock.now_ns(), msg)
        try:
            counts = writer.stop()
        except RecorderError as exc:
            sys.stderr.write(f"bag_recorder: error: {exc}\n")
            return 1
        summary = ", ".join(f"{t}: {n}" for t, n in counts.items())
        sys.stdout.write(f"bag_recorder: wrote {recorder.path} ({summary})\n")
        sys.stdout.flush()
        return 0
    finally:
        rt.shutdown()


if __name__ == "__main__":
    sys.exit(main())
