"""``bag_recorder``: records the suite's topics into a rosbag2 bag (console script ``rnn-record``).

Bag format: rosbag2 metadata version 9, MCAP storage (``storage:=sqlite3`` also works),
serialization ``cdr``, one ``offered_qos_profiles`` list per topic, ``ros_distro: jazzy``.
MCAP files are written with PyPI ``mcap``'s writer as rosbag2_storage_mcap (Jazzy) writes
them (:class:`_McapFile`): profile ``ros2``, one ``ros2msg`` schema per type (the message
definition with its dependencies, from rosbags' Jazzy typestore), one channel per topic whose
metadata holds ``offered_qos_profiles`` (v9 YAML) and ``topic_type_hash`` (the RIHS01 hash the
runtime also announces in its endpoints' USER_DATA), and at close a ``rosbag2`` metadata record
(``serialized_metadata``). sqlite3 files are written by rosbags' :class:`rosbags.rosbag2.Writer`.
The bag's ``metadata.yaml`` is composed here from the per-file metadata, because the bag is
split into several files (below).

Compression (``storage_preset_profile:=zstd_fast``, rosbag2's preset name): MCAP's own chunk
compression, every chunk zstd-compressed, as rosbag2's ``zstd_fast`` preset does (PyPI mcap
compresses at zstd's default level 3, the preset at level −5: a little smaller, a little
slower). Every MCAP reader opens such a file (``mcap`` CLI, viewers, rosbags, rosbag2) without
unpacking a whole file first; ``metadata.yaml`` says ``compression_format: ""`` and
``compression_mode: ""``, as rosbag2 writes it for storage-level compression (its compression
fields describe only its own file/message compression).

Time stamps: each message is logged with its **receive time** — the recorder node's clock
(``now()``, so ``/clock`` when ``use_sim_time:=true``) read in the subscription callback — as
``ros2 bag record`` does; header stamps are not used (not every type has one, and a bag
should show when data arrived). ``experiments.bag.read_run`` uses the state records' own
``stamp_ns`` field, so analysis does not depend on this choice.

Kill safety (SIGKILL, power loss): the bag is split into files of at most
``split_duration`` seconds of wall time (default 1 s). A split is written by its own writer
in ``BAG/.partial/NAME_k/`` and, once closed (MCAP summary and footer written), moved
to ``BAG/NAME_k.mcap``; then ``BAG/metadata.yaml`` is rewritten atomically (write, fsync,
rename) to list every closed file. So at any instant the bag directory is a complete bag of
all closed splits, readable by rosbags, ``mcap`` and ``ros2 bag``, and a kill loses at most
the open split: **the messages received during the last ``split_duration`` seconds** (plus
the writer's idle poll, ≤ 0.1 s, and whatever is still queued in memory, normally nothing).
With ``flush_interval`` (the node's default 0.2 s) the open file's chunk in progress is ended
and handed to the OS that often, so the open split loses at most that much on a SIGKILL
(recover_bag salvages the flushed chunks). One exception: a kill in the few milliseconds
between moving a closed file into the bag
and rewriting metadata.yaml leaves that file unlisted (then up to ``2 × split_duration``
are missing from the bag as left). :func:`recover_bag` repairs both cases: it adds unlisted
files, and salvages from the cut file of the open split what it holds on disk (its whole
MCAP chunks; the writer keeps the current ≤ 768 KiB chunk in memory) with PyPI ``mcap``'s
stream reader. With ``storage:=sqlite3`` the open split holds nothing (rosbags commits only
on close), so only the closed splits survive.

Restart: a recorder started on an output directory that is a bag it wrote itself (its
``metadata.yaml``, its ``NAME_k`` files, its ``.partial/``), e.g. the same command line again
after a kill, first repairs it with :func:`recover_bag` and then goes on recording **into the
same bag** with new split files ``NAME_k`` numbered after the last one (rosbag2 tools read one
bag of many files; several bags would have to be named one by one). It deletes or overwrites
nothing it did not write; a non-empty directory that is not such a bag is refused. The
restart is counted in ``metadata.yaml``'s ``custom_data`` (``bag_recorder.restarts``,
``bag_recorder.recovered_messages``) and logged with what the cut file gave back.

Types: the topics of msgs_conventions.md have a built-in type and publisher QoS
(:data:`CONVENTION_TOPICS`). Any other topic must be given as ``"topic:=pkg/msg/Type"`` in
``topics``: ros2_runtime exposes no discovery of other participants' types or QoS, so the
recorder cannot learn them; such topics are subscribed reliable/volatile and recorded with
rmw's default profile (KEEP_LAST 10, reliable, volatile) as their offered QoS.

Subscriptions: reliable, KEEP_ALL (nothing dropped on the reader side; but a KEEP_LAST
publisher drops unacknowledged samples from its history, so a recorder far enough behind
loses some: :mod:`bag_recorder.gaps` counts them), volatile — transient local on
``/rnn_controller/config`` so a recorder started late still gets the latched config.
``/clock`` is published reliable (conventions), so a reliable subscription matches. The
callback only timestamps the message and appends it to an unbounded queue (never blocks);
a writer thread serializes (the runtime's IdlStruct ``serialize()``, byte-equal to rosbags'
CDR) and writes.
"""

from __future__ import annotations

import os
import re
import shutil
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
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import Stores, get_typestore

from experiments.bag import BagError
from ros2_runtime import type_hash

__all__ = [
    "CONVENTION_TOPICS",
    "DEFAULT_SPLIT_DURATION_S",
    "PARTIAL_DIR",
    "STORAGE_PRESETS",
    "BagRecorder",
    "RecorderError",
    "Resumed",
    "TopicSpec",
    "offered_qos",
    "parse_topic_specs",
    "namespaced",
]

#: rmw's RMW_DURATION_INFINITE as ROS reports it for unset deadline/lifespan/lease.
INFINITE_TIME = QosTime(9223372036, 854775807)

#: Where the split being written lives (inside the bag directory).
PARTIAL_DIR = ".partial"

DEFAULT_SPLIT_DURATION_S = 1.0

_STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}

#: rosbag2_storage_mcap's preset profiles this recorder writes → MCAP chunk compression.
#: ``zstd_fast``: zstd chunks (the preset: ``compression: Zstd``, level Fastest, no chunk CRC).
STORAGE_PRESETS: dict[str, str] = {"none": "", "zstd_fast": "zstd"}

#: [bytes] uncompressed chunk size: libmcap's default ``chunkSize``, which rosbag2 keeps.
MCAP_CHUNK_SIZE = 786_432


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


def namespaced(topic: str, namespace: str) -> str:
    """A conventions topic as a suite under ``namespace`` has it: the nodes' relative names
    move into the namespace, ``/clock`` and ``/diagnostics`` stay absolute."""
    ns = namespace.rstrip("/")
    return topic if not ns or topic in _ABSOLUTE else ns + topic


_ABSOLUTE = frozenset({"/clock", "/diagnostics", "/parameter_events", "/rosout"})


def parse_topic_specs(entries: Sequence[str], namespace: str = "") -> dict[str, TopicSpec]:
    """``topics`` parameter entries → topic specs.

    An entry is a conventions topic (``/joint_states``; under ``namespace`` also
    ``NS/joint_states``) or ``topic:=pkg/msg/Type`` for any other topic (also allowed to
    override a conventions topic's type).

    Raises:
        RecorderError: an unknown topic without a type, a malformed type, a repeated topic.
    """
    conventions = dict(CONVENTION_TOPICS)
    conventions.update({namespaced(t, namespace): spec for t, spec in CONVENTION_TOPICS.items()})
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
            known = conventions.get(topic)
            spec = TopicSpec(msgtype, known.offered if known else offered_qos(10))
        elif topic in conventions:
            spec = conventions[topic]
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


#: libyaml's emitter where PyYAML has it (the same text, several times faster).
_DUMPER: Any = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _dump_yaml(data: Any) -> str:
    return yaml.dump(
        data, Dumper=_DUMPER, default_flow_style=False, sort_keys=False, allow_unicode=True
    )


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class ChannelSpec(NamedTuple):
    """One topic of a storage file, as rosbag2 describes it."""

    topic: str
    msgtype: str
    """ROS type name, ``pkg/msg/Name``."""
    offered: list[Qos]
    """The publishers' offered QoS profiles."""
    msgdef: str
    """The ``ros2msg`` message definition (with its dependencies), the MCAP schema's data."""
    type_hash: str
    """RIHS01 type description hash (``RIHS01_<64 hex>``)."""


def channel_spec(topic: str, spec: TopicSpec, typestore: Any) -> ChannelSpec:
    """The :class:`ChannelSpec` of a recorded topic: definition from rosbags' typestore, type
    hash as ros2_runtime announces it in USER_DATA (same source: rosbags' Jazzy typestore)."""
    msgdef, _ = typestore.generate_msgdef(spec.msgtype, ros_version=2)
    digest = type_hash(spec.msgtype) or typestore.hash_rihs01(spec.msgtype)
    return ChannelSpec(topic, spec.msgtype, [spec.offered], msgdef, digest)


def _topic_metadata(ch: ChannelSpec) -> dict[str, Any]:
    """``topic_metadata`` of a v9 metadata.yaml (rosbag2_storage's yaml.hpp keys)."""
    return {
        "name": ch.topic,
        "type": ch.msgtype,
        "serialization_format": "cdr",
        "offered_qos_profiles": dump_qos_v9(ch.offered),
        "type_description_hash": ch.type_hash,
    }


class _McapFile:
    """One MCAP storage file written as rosbag2_storage_mcap (Jazzy) writes it.

    ``DIR/DIR.mcap`` with profile ``ros2``; one schema per type (encoding ``ros2msg``), one
    channel per topic (message encoding ``cdr``, metadata ``offered_qos_profiles`` and
    ``topic_type_hash``), messages with log and publish time = the receive time [ns]; chunks
    of :data:`MCAP_CHUNK_SIZE` bytes, zstd-compressed if ``compression == "zstd"``. At close:
    the ``rosbag2`` metadata record (``serialized_metadata``, this file's rosbag2 metadata),
    summary and footer, fsync, and ``DIR/metadata.yaml`` (the same metadata), which
    :meth:`_BagIndex.add_closed_split` reads as it reads a rosbags split.
    """

    def __init__(self, split_dir: Path, channels: Sequence[ChannelSpec], compression: str) -> None:
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        split_dir.mkdir(parents=True)
        self.split_dir = split_dir
        self.file = split_dir / f"{split_dir.name}.mcap"
        self._fh = self.file.open("xb")
        kind = {"": CompressionType.NONE, "zstd": CompressionType.ZSTD}[compression]
        self._writer = McapWriter(self._fh, chunk_size=MCAP_CHUNK_SIZE, compression=kind)
        self._writer.start(profile="ros2", library="rnn-manipulator-control bag_recorder")
        self.channels = list(channels)
        schema_ids: dict[str, int] = {}
        self._ids: dict[str, int] = {}
        for ch in self.channels:
            if ch.msgtype not in schema_ids:
                schema_ids[ch.msgtype] = self._writer.register_schema(
                    ch.msgtype, "ros2msg", ch.msgdef.encode()
                )
            qos_text = yaml.safe_dump(dump_qos_v9(ch.offered), sort_keys=False).strip()
            self._ids[ch.topic] = self._writer.register_channel(
                ch.topic,
                "cdr",
                schema_ids[ch.msgtype],
                {"offered_qos_profiles": qos_text, "topic_type_hash": ch.type_hash},
            )
        self.counts: dict[str, int] = dict.fromkeys(self._ids, 0)
        self._start = 2**63 - 1
        self._end = 0

    def write(self, topic: str, t_ns: int, raw: bytes | memoryview) -> None:
        self._writer.add_message(self._ids[topic], t_ns, bytes(raw), t_ns)
        self.counts[topic] += 1
        self._start = min(self._start, t_ns)
        self._end = max(self._end, t_ns)

    def metadata(self) -> dict[str, Any]:
        """rosbag2 v9 metadata of this one file."""
        total = sum(self.counts.values())
        start = self._start if total else 0
        duration = self._end - self._start if total else 0
        return {
            "rosbag2_bagfile_information": {
                "version": 9,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": total,
                "topics_with_message_count": [
                    {"topic_metadata": _topic_metadata(ch), "message_count": self.counts[ch.topic]}
                    for ch in self.channels
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.file.name],
                "files": [
                    {
                        "path": self.file.name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": total,
                    }
                ],
                "custom_data": {},
                "ros_distro": "jazzy",
            }
        }

    def flush(self) -> None:
        """End the chunk in progress and hand the file's bytes to the OS: a SIGKILL from now
        on loses none of them (:func:`recover_bag` salvages whole chunks)."""
        self._writer.flush()

    def close(self) -> None:
        text = _dump_yaml(self.metadata())
        self._writer.add_metadata("rosbag2", {"serialized_metadata": text})
        self._writer.finish()
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        (self.split_dir / "metadata.yaml").write_text(text, encoding="utf-8")


class _SqliteFile:
    """One sqlite3 storage file, written by rosbags' Writer (same interface as _McapFile)."""

    def __init__(self, split_dir: Path, channels: Sequence[ChannelSpec]) -> None:
        self._writer = Writer(split_dir, version=9, storage_plugin=StoragePlugin.SQLITE3)
        self._writer.open()
        self._conns = {
            ch.topic: self._writer.add_connection(
                ch.topic, ch.msgtype, msgdef=ch.msgdef, rihs01=ch.type_hash,
                serialization_format="cdr", offered_qos_profiles=ch.offered,
            )
            for ch in channels
        }  # fmt: skip

    def write(self, topic: str, t_ns: int, raw: bytes | memoryview) -> None:
        self._writer.write(self._conns[topic], t_ns, raw)

    def flush(self) -> None:
        """Nothing: rosbags commits a sqlite3 file only when it is closed."""

    def close(self) -> None:
        self._writer.close()


class _BagIndex:
    """The closed files of a split bag and its metadata.yaml (rewritten on every change)."""

    def __init__(self, path: Path, storage: str) -> None:
        self.path = path
        self.storage = storage
        self.files: list[dict[str, Any]] = []
        self.topic_meta: dict[str, dict[str, Any]] = {}
        self.counts: dict[str, int] = {}
        self.custom_data: dict[str, str] = {}
        # YAML text of each listed file and of its path, as they stand in metadata.yaml:
        # dumped once, so rewriting metadata.yaml after a split does not dump every earlier
        # file again (that grew with the run: 0.3 s a split after 10 minutes of 1 s splits).
        self._file_text: list[str] = []
        self._path_text: list[str] = []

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
        index.custom_data = {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}
        return index

    def write_metadata(self) -> None:
        _write_atomic(self.path / "metadata.yaml", self.metadata_text())

    def metadata_text(self) -> str:
        """metadata.yaml's text: :meth:`metadata` as :func:`_dump_yaml` writes it, with the
        file lists assembled from per-file text dumped once."""
        data = self.metadata()
        info = data["rosbag2_bagfile_information"]
        if not self.files:
            return _dump_yaml(data)
        for k in range(len(self._file_text), len(self.files)):
            indent = "".join(
                "  " + line + "\n" for line in _dump_yaml([self.files[k]]).splitlines()
            )
            self._file_text.append(indent)
            self._path_text.append(f"  - {_dump_yaml([self.files[k]['path']])[2:]}")
        del self._file_text[len(self.files) :], self._path_text[len(self.files) :]
        info["relative_file_paths"], info["files"] = [], []
        text = _dump_yaml(data)
        text = text.replace(
            "  relative_file_paths: []\n",
            "  relative_file_paths:\n" + "".join(self._path_text),
            1,
        )
        return text.replace("  files: []\n", "  files:\n" + "".join(self._file_text), 1)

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
        self.write_metadata()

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
                # A map (empty unless restarted), as rosbag2 writes it: its yaml-cpp decoder
                # rejects null here.
                "custom_data": dict(self.custom_data),
                "ros_distro": "jazzy",
            }
        }


class Resumed(NamedTuple):
    """What a recorder found when it resumed a bag (:attr:`BagRecorder.resumed`)."""

    files: int
    """Closed files the bag held (after repair)."""
    messages: int
    """Messages those files hold."""
    recovered: dict[str, int]
    """Messages salvaged from cut files by :func:`recover_bag`, per topic."""
    last_ns: int | None
    """Receive time of the last message kept [ns] (None: no message)."""
    restarts: int
    """How often this bag has been resumed, this time included."""


def _os_reason(exc: OSError) -> str:
    """``[Errno 20] Not a directory: '/x'`` → ``not a directory: '/x'`` (one short phrase)."""
    reason = (exc.strerror or str(exc)).lower()
    where = exc.filename
    return f"{reason}: {str(where)!r}" if where else reason


def _foreign_entry(path: Path, storage: str) -> str | None:
    """The first entry of ``path`` this recorder (storage ``storage``) did not write, as a
    short description; None if every entry is its own: ``metadata.yaml`` (+ ``.tmp``) listing
    only its own files, ``NAME_k.<ext>`` files, ``.partial/NAME_k/`` split directories."""
    ext = {"mcap": "mcap", "sqlite3": "db3"}[storage]
    own = re.compile(rf"{re.escape(path.name)}_\d+")
    for entry in sorted(path.iterdir()):
        name = entry.name
        if name in ("metadata.yaml", "metadata.yaml.tmp") and entry.is_file():
            continue
        if name == PARTIAL_DIR and entry.is_dir():
            for split in sorted(entry.iterdir()):
                if not (split.is_dir() and own.fullmatch(split.name)):
                    return f"{PARTIAL_DIR}/{split.name}"
                for f in split.iterdir():
                    if f.name != "metadata.yaml" and not f.name.startswith(split.name + "."):
                        return f"{PARTIAL_DIR}/{split.name}/{f.name}"
            continue
        stem, dot, suffix = name.partition(".")
        if entry.is_file() and own.fullmatch(stem) and dot:
            if suffix != ext:
                return f"{name!r}: another storage than {storage}"
            continue
        return repr(name)
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            listed = [str(f) for f in info.get("relative_file_paths", [])]
            storage_id = info.get("storage_identifier", storage)
            compressed = info.get("compression_mode", "")
        except (yaml.YAMLError, KeyError, TypeError, AttributeError, UnicodeDecodeError):
            return "metadata.yaml is not rosbag2 metadata"
        if storage_id != storage:
            return f"metadata.yaml: storage {storage_id}"
        if compressed:
            return f"metadata.yaml: compression_mode {compressed}"
        for listed_name in listed:
            if not own.fullmatch(listed_name.partition(".")[0]):
                return f"metadata.yaml lists {listed_name!r}"
    return None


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
        storage_preset_profile: str = "none",
        resume: bool = False,
        flush_interval: float | None = None,
    ) -> None:
        """Create the bag directory (or resume the bag in it) and open the first split.

        Args:
            path: Bag directory; must not exist (its parent is created if needed), unless
                ``resume``.
            topics: topic → :class:`TopicSpec`, or → ``pkg/msg/Type`` (offered QoS then the
                conventions' profile for that topic, else KEEP_LAST 10 reliable volatile).
            storage: ``"mcap"`` or ``"sqlite3"``.
            split_duration: Close the open file and start a new one after this many
                seconds of wall time [s] (checked on :meth:`write` and :meth:`maybe_split`);
                ``None``: one file, closed by :meth:`close` (no kill safety).
            storage_preset_profile: ``"none"`` or ``"zstd_fast"`` (zstd chunk compression;
                MCAP only), rosbag2_storage_mcap's preset names.
            resume: ``path`` may be an empty directory or a bag this recorder wrote (kept,
                repaired with :func:`recover_bag`, continued with new split files); the
                outcome is in :attr:`resumed`.
            flush_interval: End the open MCAP file's chunk and hand it to the OS after this
                many seconds [s] (checked like ``split_duration``), so that a SIGKILL loses
                at most that much of the open file (:func:`recover_bag` salvages the rest);
                ``None``: chunks end at :data:`MCAP_CHUNK_SIZE` bytes only.

        Raises:
            RecorderError: ``path`` exists (without ``resume``) or is not a bag of this
                recorder, cannot be created or written, unknown storage, preset or type, bad
                split duration.
        """
        self.path = Path(path)
        if storage not in _STORAGE:
            msg = f"bag recorder: storage must be one of {sorted(_STORAGE)}, got {storage!r}"
            raise RecorderError(msg)
        if storage_preset_profile not in STORAGE_PRESETS:
            msg = (
                f"bag recorder: storage_preset_profile must be one of {list(STORAGE_PRESETS)}, "
                f"got {storage_preset_profile!r}"
            )
            raise RecorderError(msg)
        if storage != "mcap" and storage_preset_profile != "none":
            msg = f"bag recorder: storage_preset_profile {storage_preset_profile!r} needs mcap"
            raise RecorderError(msg)
        if split_duration is not None and not split_duration > 0:
            msg = f"bag recorder: split_duration must be > 0 s, got {split_duration!r}"
            raise RecorderError(msg)
        self.storage = storage
        self.compression = STORAGE_PRESETS[storage_preset_profile]
        if flush_interval is not None and not flush_interval > 0:
            msg = f"bag recorder: flush_interval must be > 0 s, got {flush_interval!r}"
            raise RecorderError(msg)
        self.split_duration = split_duration
        self.flush_interval = flush_interval
        self._flushed_count = 0  # messages of the open split handed to the OS
        self._flushed_at = time.monotonic()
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
        self._channels = [channel_spec(t, spec, self.typestore) for t, spec in self.topics.items()]
        self.counts: dict[str, int] = dict.fromkeys(self.topics, 0)
        self.resumed: Resumed | None = None
        self._index = _BagIndex(self.path, storage)
        self._writer: _McapFile | _SqliteFile | None = None
        self._split_index = 0
        self._split_count = 0
        self._split_opened = 0.0
        self._closed = False
        try:
            if resume and self.path.is_dir() and any(self.path.iterdir()):
                self._resume()
            elif self.path.exists() and not (resume and self.path.is_dir()):
                msg = (
                    f"bag recorder: output {str(self.path)!r} exists already; choose a new "
                    "directory"
                )
                raise RecorderError(msg)
            else:
                self.path.mkdir(parents=True, exist_ok=resume)
            self._open_split()
        except OSError as exc:
            msg = f"bag recorder: cannot write the bag {str(self.path)!r}: {_os_reason(exc)}"
            raise RecorderError(msg) from exc

    def _resume(self) -> None:
        """Continue the bag of an earlier run of this recorder in :attr:`path`."""
        foreign = _foreign_entry(self.path, self.storage)
        if foreign is not None:
            msg = (
                f"bag recorder: output {str(self.path)!r} is not empty and not a bag written by "
                f"bag_recorder with storage {self.storage} ({foreign}); choose a new directory"
            )
            raise RecorderError(msg)
        from .recovery import recover_bag  # recovery builds on this module

        recovered = recover_bag(self.path)
        self._index = _BagIndex.load(self.path)
        clash = {
            t: meta["type"]
            for t, meta in self._index.topic_meta.items()
            if t in self.topics and meta.get("type") != self.topics[t].msgtype
        }
        if clash:
            topic, old = next(iter(clash.items()))
            msg = (
                f"bag recorder: output {str(self.path)!r} records {topic} as {old}, not "
                f"{self.topics[topic].msgtype}; choose a new directory"
            )
            raise RecorderError(msg)
        self._split_index = self._index.next_split_index()
        custom = self._index.custom_data
        restarts = int(custom.get("bag_recorder.restarts", "0")) + 1
        total = int(custom.get("bag_recorder.recovered_messages", "0")) + sum(recovered.values())
        custom["bag_recorder.restarts"] = str(restarts)
        custom["bag_recorder.recovered_messages"] = str(total)
        self._index.write_metadata()
        kept = sum(self._index.counts.values())
        last = max(
            (f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
             for f in self._index.files if f["message_count"] > 0),
            default=None,
        )  # fmt: skip
        self.resumed = Resumed(len(self._index.files), kept, recovered, last, restarts)

    # -- splits -----------------------------------------------------------------------
    def _open_split(self) -> None:
        split_dir = self._index.split_dir(self._split_index)
        if self.storage == "mcap":
            self._writer = _McapFile(split_dir, self._channels, self.compression)
        else:
            self._writer = _SqliteFile(split_dir, self._channels)
        self._split_count = 0
        self._flushed_count = 0
        self._split_opened = self._flushed_at = time.monotonic()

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
        now = time.monotonic()
        if (
            self.split_duration is not None
            and self._split_count > 0
            and now - self._split_opened >= self.split_duration
        ):
            self.split()
            return True
        if (
            self.flush_interval is not None
            and self._writer is not None
            and self._split_count > self._flushed_count
            and now - self._flushed_at >= self.flush_interval
        ):
            self._writer.flush()
            self._flushed_count = self._split_count
            self._flushed_at = now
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
        conn = self.topics.get(topic)
        if conn is None:
            msg = f"bag recorder: topic {topic!r} was not declared; declared: {list(self.topics)}"
            raise RecorderError(msg)
        self._writer.write(topic, int(t_ns), raw)
        self.counts[topic] += 1
        self._split_count += 1
        self.maybe_split()

    @property
    def custom_data(self) -> dict[str, str]:
        """``metadata.yaml``'s ``custom_data`` (written with every closed file and at close)."""
        return self._index.custom_data

    def last_messages(self, topics: Sequence[str], n: int) -> dict[str, list[bytes]]:
        """The last ``n`` messages (CDR) per topic of the newest closed MCAP file that holds
        each topic (a resumed bag; sqlite3 bags and empty bags give nothing)."""
        from mcap.reader import make_reader

        out: dict[str, list[bytes]] = {}
        if self.storage != "mcap":
            return out
        for f in reversed(self._index.files):
            want = [t for t in topics if t not in out]
            if not want:
                break
            path = self.path / str(f["path"])
            if not path.is_file():
                continue
            found: dict[str, list[bytes]] = {}
            with path.open("rb") as fh:
                for _, channel, message in make_reader(fh).iter_messages(topics=want):
                    found.setdefault(channel.topic, []).append(message.data)
            out.update({t: v[-n:] for t, v in found.items()})
        return out

    def close(self) -> dict[str, int]:
        """Finalise: close the open file (kept only if it holds messages or is the only one),
        write metadata.yaml, remove the partial directory. Returns messages per topic."""
        if self._closed:
            return dict(self.counts)
        self._closed = True
        if self._split_count > 0 or not self._index.files:
            self._close_split()
        else:
            if self._writer is not None:
                self._writer.close()
                self._writer = None
            self._index.write_metadata()  # custom_data may have changed since the last file
        shutil.rmtree(self.path / PARTIAL_DIR, ignore_errors=True)
        return dict(self.counts)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
