"""Crash recovery of a bag the recorder wrote: the split a killed recorder left in
``BAG/.partial/`` is read up to the cut and written as one more complete file of the bag
(see :mod:`bag_recorder.writer` for the bag layout)."""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

from rosbags.rosbag2.metadata import parse_qos

from experiments.bag import BagError
from ros2_runtime import type_hash

from .writer import PARTIAL_DIR, ChannelSpec, _BagIndex, _McapFile

__all__ = ["recover_bag"]


def recover_bag(path: str | Path) -> dict[str, int]:
    """Make a killed recorder's bag whole again; returns messages recovered per topic.

    Each cut file in ``BAG/.partial/`` is read with PyPI ``mcap``'s stream reader up to the
    cut (the records of every chunk written before the kill), written as one more complete
    file of the bag (same schemas, channel metadata and chunk compression), and
    ``metadata.yaml`` is rewritten to list every file. A bag without cut files is left as it
    is (and returns ``{}``).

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
        channels, messages, compression = _salvage_mcap(cut)
        if messages:
            split_dir = index.split_dir(next_index)
            counts = _write_split(split_dir, channels, messages, compression)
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


def _salvage_mcap(path: Path) -> tuple[dict[int, ChannelSpec], list[tuple[int, int, bytes]], str]:
    """Channels (id → spec, schema and type hash as the file has them), messages (channel id,
    log time [ns], CDR) and chunk compression (``""`` or ``"zstd"``) of an MCAP file, read in
    file order up to where it is cut."""
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import StreamReader

    compression = ""
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, skip_magic=False, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    compression = record.compression
                    break
        except Exception:  # the file is cut: keep what was read
            pass
    schemas: dict[int, tuple[str, str]] = {}
    channels: dict[int, ChannelSpec] = {}
    messages: list[tuple[int, int, bytes]] = []
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = (record.name, record.data.decode())
                elif isinstance(record, Channel):
                    msgtype, msgdef = schemas[record.schema_id]
                    qos = parse_qos(record.metadata.get("offered_qos_profiles", ""))
                    digest = record.metadata.get("topic_type_hash") or type_hash(msgtype) or ""
                    channels[record.id] = ChannelSpec(record.topic, msgtype, qos, msgdef, digest)
                elif isinstance(record, Message):
                    messages.append((record.channel_id, record.log_time, record.data))
        except Exception:  # the file ends inside a record: keep what was read
            pass
    return channels, messages, compression if compression in ("", "zstd") else "zstd"


def _write_split(
    split_dir: Path,
    channels: Mapping[int, ChannelSpec],
    messages: Sequence[tuple[int, int, bytes]],
    compression: str,
) -> dict[str, int]:
    """Write salvaged messages ``(channel id, log time [ns], CDR)`` as one MCAP split."""
    counts: dict[str, int] = {}
    out = _McapFile(split_dir, list(channels.values()), compression)
    for cid, t_ns, data in messages:
        if cid in channels:
            out.write(channels[cid].topic, t_ns, data)
            counts[channels[cid].topic] = counts.get(channels[cid].topic, 0) + 1
    out.close()
    return counts
