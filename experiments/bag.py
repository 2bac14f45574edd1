"""The labelled ``/rnn_controller/state`` record, the config JSON, and reading runs from bags.

The record layout (msgs_conventions.md, "/rnn_controller/state") has exactly one
implementation, in :mod:`rnn_controller.state_record`: the controller packs each record with
its ``StatePacker`` (``state_record`` is the checked twin) and this module decodes them with
``parse_state_record``. A record is a
``std_msgs/msg/Float64MultiArray`` whose ``layout.dim`` lists the fields in order, each as
``{label, size, stride=size}`` with ``data_offset = 0``, and whose ``data`` is their
concatenation. Readers look fields up by label, so fields appended later do not break them.
The ``/rnn_controller/config`` payload is the run's ``meta`` as JSON (:func:`config_json`,
:func:`parse_config_json`).

Reading: :func:`read_run` turns a recorded bag (``rnn-record``, or ``ros2 bag record`` of
the same topics) into a :class:`~experiments.timeseries.TimeSeries` — ``meta`` from the
config, one row per state record, ``t = stamp_ns · 1e-9`` [s] from the record itself (not
the bag's receive time), sorted by stamp; :func:`bag_summary` lists topics, types, counts
and the time span. Messages are decoded with rosbags' Jazzy typestore.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from experiments.timeseries import ExperimentError, TimeSeries
from rnn_controller.state_record import (
    STATE_FIELDS,
    StateRecordError,
    parse_state_record,
    state_record,
)

__all__ = [
    "CONFIG_TOPIC",
    "STATE_FIELDS",
    "STATE_TOPIC",
    "MODES",
    "BagError",
    "RunFromBag",
    "StateRecordError",
    "bag_summary",
    "compress_bag",
    "config_json",
    "parse_config_json",
    "parse_state_record",
    "read_bag_run",
    "read_run",
    "state_record",
]

FloatArray = npt.NDArray[np.float64]


class BagError(ExperimentError):
    """A bag that cannot be written, read or interpreted as a run."""


def config_json(meta: Mapping[str, Any]) -> str:
    """The ``/rnn_controller/config`` payload: the run's ``meta`` as JSON (keys sorted).

    Non-finite floats are written as JSON's NaN/Infinity extensions, as ``TimeSeries.save``
    does, so :func:`parse_config_json` gives the same dict back.

    Raises:
        BagError: ``meta`` is not JSON-serialisable.
    """
    try:
        return json.dumps(dict(meta), allow_nan=True, sort_keys=True)
    except (TypeError, ValueError) as exc:
        msg = f"config_json: meta is not JSON-serialisable: {exc}"
        raise BagError(msg) from exc


def parse_config_json(text: str) -> dict[str, Any]:
    """Decode a ``/rnn_controller/config`` payload.

    Raises:
        BagError: Not valid JSON, or not a JSON object.
    """
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        msg = f"parse_config_json: /rnn_controller/config is not valid JSON: {exc}"
        raise BagError(msg) from exc
    if not isinstance(meta, dict):
        msg = f"parse_config_json: expected a JSON object, got {type(meta).__name__}"
        raise BagError(msg)
    return meta


# -- reading runs from bags ----------------------------------------------------------------
STATE_TOPIC = "/rnn_controller/state"
CONFIG_TOPIC = "/rnn_controller/config"
_STATE_TYPE = "std_msgs/msg/Float64MultiArray"
_CONFIG_TYPE = "std_msgs/msg/String"
_RECOVER_HINT = (
    "if the recorder was killed, run bag_recorder.recover_bag(path) "
    "(or restart rnn-record on it, or `ros2 bag reindex`) first"
)

# TimeSeries field → state-record label (same names) and dtype conversion done by TimeSeries.
_TS_FROM_RECORD: tuple[str, ...] = (
    "q", "qd", "qdd", "tau", "r", "r_d", "omega", "lam1", "lam2", "lam3",
    "status", "iterations", "residual", "solve_time_us",
)  # fmt: skip
_SCALARS = frozenset({"status", "iterations", "residual", "solve_time_us"})


def _open_reader(bag_path: str | Path) -> Any:
    """A rosbags Reader on ``bag_path``, with the errors turned into :class:`BagError`."""
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError

    path = Path(bag_path)
    if not path.exists():
        msg = f"{str(path)!r} does not exist"
        raise BagError(msg)
    if not path.is_dir():
        msg = f"{str(path)!r} is not a rosbag2 bag (a bag is a directory with metadata.yaml)"
        raise BagError(msg)
    if not (path / "metadata.yaml").is_file():
        storage = [*path.glob("*.mcap"), *path.glob("*.db3"), *path.glob(".partial/*/*.mcap")]
        if storage:
            msg = (
                f"{str(path)!r} has storage files but no metadata.yaml: a truncated bag; "
                f"{_RECOVER_HINT}"
            )
        else:
            msg = f"{str(path)!r} is not a rosbag2 bag (no metadata.yaml)"
        raise BagError(msg)
    reader = Reader(path)
    try:
        reader.open()
    except ReaderError as exc:
        msg = f"{str(path)!r} cannot be read as a rosbag2 bag ({exc}); {_RECOVER_HINT}"
        raise BagError(msg) from exc
    return reader


def bag_summary(bag_path: str | Path) -> dict[str, Any]:
    """Topics, types, message counts and time span of a bag.

    Returns:
        ``{"path", "storage", "files", "message_count", "start_ns", "end_ns",
        "duration_s", "topics": {topic: {"type", "count"}}, "partial"}`` — ``partial`` is
        true when a recorder's unfinished file is still in the bag (see ``recover_bag``).

    Raises:
        BagError: not a bag, or unreadable.
    """
    import yaml

    reader = _open_reader(bag_path)
    try:
        topics: dict[str, dict[str, Any]] = {}
        for conn in reader.connections:
            entry = topics.setdefault(conn.topic, {"type": conn.msgtype, "count": 0})
            entry["count"] += conn.msgcount
        count = reader.message_count
    finally:
        reader.close()
    path = Path(bag_path)
    info = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
    info = info["rosbag2_bagfile_information"]
    start = int(info["starting_time"]["nanoseconds_since_epoch"]) if count else 0
    duration = int(info["duration"]["nanoseconds"]) if count else 0
    return {
        "path": str(path),
        "storage": info.get("storage_identifier", ""),
        "files": list(info.get("relative_file_paths", [])),
        "message_count": count,
        "start_ns": start,
        "end_ns": start + duration,
        "duration_s": duration * 1e-9,
        "topics": topics,
        "partial": (path / ".partial").is_dir(),
    }


MODES = ("auto", "lockstep", "realtime")

#: [ns] state stamps beyond this (≈ 11.6 days) are on a wall clock (ns since 1970).
WALL_CLOCK_NS = 10**15
_JOINT_STATES = "/joint_states"
_COMMANDS = "/effort_controller/commands"
_DIAGNOSTICS = "/diagnostics"


class RunFromBag(NamedTuple):
    """What :func:`read_bag_run` reads from a bag."""

    ts: TimeSeries
    """The run, one row per state acted on (see :func:`read_run`)."""
    mode: str
    """``"lockstep"`` or ``"realtime"``."""
    realtime: dict[str, Any] | None
    """Real-time runs: :func:`experiments.realtime.realtime_facts` (else None)."""
    recording: dict[str, Any]
    """``files``, ``restarts``, ``recovered_messages`` (the recorder's ``custom_data``) and
    ``missing_instants`` (lock-step: control instants of the stamp grid with no record)."""
    state_stamps_ns: npt.NDArray[np.int64]
    """``stamp_ns`` of every state record, in bag order (repeats included)."""
    command_times_ns: npt.NDArray[np.int64] | None
    """Receive times of the recorded commands [ns] (None: not recorded)."""


def read_run(
    bag_path: str | Path,
    *,
    state_topic: str = STATE_TOPIC,
    config_topic: str = CONFIG_TOPIC,
    mode: str = "auto",
) -> TimeSeries:
    """The run recorded in a bag, as a :class:`~experiments.timeseries.TimeSeries`.

    ``meta`` is the JSON of the last ``config_topic`` message; one row per
    ``state_topic`` record, fields looked up by label, ``t = stamp_ns · 1e-9`` [s] (stamps
    as they are, not shifted), rows sorted by stamp. ``mode``: ``"auto"`` takes the config's
    ``lockstep`` (absent: lock-step). Lock-step: two records with the same stamp are an
    error (one record per control instant). Real-time: ticks that acted on a state an
    earlier tick already acted on are left out of the series (the first record of each stamp
    is kept; :func:`read_bag_run` reports them), and on a wall clock (stamps past
    :data:`WALL_CLOCK_NS`) t counts from the first state (its stamp: the ``realtime`` block's
    ``time_origin_ns``).

    Raises:
        BagError: not a bag, truncated or unreadable (the message suggests ``recover_bag``),
            no config or no state records, invalid config JSON, unknown mode, two records
            with the same stamp in a lock-step run.
        StateRecordError: a record lacks a needed label or its sizes change between records.
    """
    return read_bag_run(bag_path, state_topic=state_topic, config_topic=config_topic,
                        mode=mode).ts  # fmt: skip


def read_bag_run(
    bag_path: str | Path,
    *,
    state_topic: str = STATE_TOPIC,
    config_topic: str = CONFIG_TOPIC,
    mode: str = "auto",
    namespace: str = "",
) -> RunFromBag:
    """:func:`read_run`'s series plus the run's mode, the real-time facts and what the
    recorder says of the recording (:class:`RunFromBag`). Same errors as :func:`read_run`.
    ``namespace``: the suite ran under it (``run_scenario.sh --namespace``): every topic is
    read with it in front."""
    import yaml
    from rosbags.rosbag2.errors import ReaderError
    from rosbags.typesys import Stores, get_typestore

    if mode not in MODES:
        msg = f"mode must be one of {list(MODES)}, got {mode!r}"
        raise BagError(msg)
    ns = namespace.rstrip("/")
    if ns and not ns.startswith("/"):
        ns = "/" + ns
    state_topic, config_topic = ns + state_topic, ns + config_topic
    js_topic, cmd_topic = ns + _JOINT_STATES, ns + _COMMANDS
    typestore = get_typestore(Stores.ROS2_JAZZY)
    reader = _open_reader(bag_path)
    try:
        state_conns = [c for c in reader.connections if c.topic == state_topic]
        config_conns = [c for c in reader.connections if c.topic == config_topic]
        for conns, topic, want in (
            (state_conns, state_topic, _STATE_TYPE),
            (config_conns, config_topic, _CONFIG_TYPE),
        ):
            if not conns or sum(c.msgcount for c in conns) == 0:
                msg = (
                    f"{str(bag_path)!r} has no messages on {topic} (topics: "
                    + ", ".join(sorted({c.topic for c in reader.connections}))
                    + ")"
                )
                raise BagError(msg)
            bad = [c.msgtype for c in conns if c.msgtype != want]
            if bad:
                msg = f"{str(bag_path)!r}: {topic} has type {bad[0]}, expected {want}"
                raise BagError(msg)
        timing_types = {js_topic: "sensor_msgs/msg/JointState",
                        cmd_topic: "std_msgs/msg/Float64MultiArray",
                        _DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray"}  # fmt: skip
        timing_conns = [c for c in reader.connections if timing_types.get(c.topic) == c.msgtype]
        recorded = {c.topic for c in timing_conns}
        config_text: str | None = None
        stamps: list[int] = []
        rows: list[dict[str, FloatArray]] = []
        joint_raw: list[bytes] = []
        command_times: list[int] = []
        diag_raw: list[bytes] = []
        try:
            for conn, t_ns, raw in reader.messages(
                connections=[*state_conns, *config_conns, *timing_conns]
            ):
                if conn.topic == js_topic and conn in timing_conns:
                    joint_raw.append(bytes(raw))
                    continue
                if conn.topic == cmd_topic and conn in timing_conns:
                    command_times.append(int(t_ns))
                    continue
                if conn.topic == _DIAGNOSTICS and conn in timing_conns:
                    diag_raw.append(bytes(raw))
                    continue
                msg_obj: Any = typestore.deserialize_cdr(raw, conn.msgtype)
                if conn.topic == config_topic:
                    config_text = msg_obj.data
                    continue
                fields = parse_state_record(
                    [(d.label, int(d.size)) for d in msg_obj.layout.dim],
                    msg_obj.data[int(msg_obj.layout.data_offset) :],
                )
                if "stamp_ns" not in fields or fields["stamp_ns"].size != 1:
                    msg = f"state record {len(rows)} has no one-element 'stamp_ns' field"
                    raise StateRecordError(msg)
                stamps.append(round(float(fields["stamp_ns"][0])))
                rows.append(fields)
        except ReaderError as exc:
            msg = f"{str(bag_path)!r} is truncated or corrupt ({exc}); {_RECOVER_HINT}"
            raise BagError(msg) from exc
    finally:
        reader.close()
    if config_text is None or not rows:
        msg = (
            f"{str(bag_path)!r}: metadata.yaml counts messages on {config_topic} and "
            f"{state_topic} that its files do not hold; {_RECOVER_HINT}"
        )
        raise BagError(msg)
    meta = parse_config_json(config_text)
    if mode == "auto":
        mode = "realtime" if meta.get("lockstep") is False else "lockstep"
    # A real-time run on a wall clock (stamps in ns since 1970): t counts from its first
    # state, as the publishers' paths do ("Time origin"), so that transient_s and the figures'
    # time axes mean the same as in a sim-time run.
    origin = min(stamps) if mode == "realtime" and min(stamps) > WALL_CLOCK_NS else 0
    ts, repeats = _rows_to_timeseries(stamps, rows, meta, str(bag_path), mode=mode,
                                      origin_ns=origin)  # fmt: skip
    dt = float(meta.get("dt") or 0.0)
    stamp_arr = np.asarray(stamps, dtype=np.int64)
    commands = np.asarray(command_times, dtype=np.int64) if cmd_topic in recorded else None
    realtime = None
    if mode == "realtime":
        from .realtime import realtime_facts, repeat_violation

        joint_stamps = None
        if js_topic in recorded:
            joint_stamps = [
                _stamp_of(typestore.deserialize_cdr(raw, timing_types[js_topic]))
                for raw in joint_raw
            ]
        realtime = {"time_origin_ns": origin} | realtime_facts(
            stamp_arr, dt, joint_state_stamps_ns=joint_stamps, command_times_ns=commands,
            diagnostics=_controller_diagnostics(diag_raw, typestore, timing_types[_DIAGNOSTICS])
            if _DIAGNOSTICS in recorded else None,
        )  # fmt: skip
        lim = meta.get("limits", {}) or {}
        realtime["repeat_ticks_max_violation"] = {
            "acceleration": repeat_violation([r["qdd"] for r in repeats],
                                             lim.get("acceleration_lower"),
                                             lim.get("acceleration_upper")),
            "torque": repeat_violation([r["tau"] for r in repeats], lim.get("torque_lower"),
                                       lim.get("torque_upper")),
        }  # fmt: skip
    info = yaml.safe_load((Path(bag_path) / "metadata.yaml").read_text(encoding="utf-8"))
    info = info.get("rosbag2_bagfile_information", {}) if isinstance(info, dict) else {}
    custom = info.get("custom_data") or {}
    recording = {
        "files": len(info.get("relative_file_paths", []) or []),
        "restarts": int(custom.get("bag_recorder.restarts", 0)),
        "recovered_messages": int(custom.get("bag_recorder.recovered_messages", 0)),
        "missing_instants": _missing_instants(stamp_arr, dt) if mode == "lockstep" else None,
    }
    return RunFromBag(ts, mode, realtime, recording, stamp_arr, commands)


def _stamp_of(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _controller_diagnostics(
    raws: list[bytes], typestore: Any, msgtype: str
) -> dict[str, str] | None:
    """The ``values`` of the last recorded controller status (the one with ``timer_rate_hz``
    or ``instants``), as strings; None if there is none."""
    for raw in reversed(raws):
        msg = typestore.deserialize_cdr(raw, msgtype)
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "instants" in values or "timer_rate_hz" in values:
                return values
    return None


def _missing_instants(stamps: npt.NDArray[np.int64], dt: float) -> int:
    """Control instants of a lock-step run's stamp grid (one per ``dt``) between its first
    and last record that have no record (a recorder killed and restarted loses some)."""
    period = round(dt * 1e9)
    if period <= 0 or stamps.size < 2:
        return 0
    distinct = np.unique(stamps)
    steps = np.rint(np.diff(distinct) / period).astype(np.int64)
    return int(np.sum(np.maximum(steps - 1, 0)))


def _rows_to_timeseries(
    stamps: list[int],
    rows: list[dict[str, FloatArray]],
    meta: dict[str, Any],
    where: str,
    *,
    mode: str = "lockstep",
    origin_ns: int = 0,
) -> tuple[TimeSeries, list[dict[str, FloatArray]]]:
    """The series (one row per stamp, sorted) and, in real-time mode, the records of the
    ticks left out (a stamp's later records)."""
    stamp_arr = np.asarray(stamps, dtype=np.int64)
    order = np.argsort(stamp_arr, kind="stable")
    sorted_stamps = stamp_arr[order]
    dup = np.flatnonzero(np.diff(sorted_stamps) == 0)
    repeats: list[dict[str, FloatArray]] = []
    if dup.size and mode == "lockstep":
        first = int(sorted_stamps[dup[0]])
        msg = (
            f"{where}: {dup.size} state records repeat a stamp (first: stamp_ns {first}); "
            "a lock-step run has one record per control instant (a real-time run's config "
            "says lockstep: false; rnn-analyze --mode realtime reads it as one)"
        )
        raise BagError(msg)
    if dup.size:  # real-time: keep each stamp's first record (the tick on the fresh state)
        repeats = [rows[int(k)] for k in order[dup + 1]]
        keep = np.ones(order.size, dtype=bool)
        keep[dup + 1] = False
        order = order[keep]
        sorted_stamps = sorted_stamps[keep]
    needed = [*_TS_FROM_RECORD]
    first_row = rows[int(order[0])]
    missing = [label for label in needed if label not in first_row]
    if missing:
        msg = f"{where}: state records lack the labels {missing}"
        raise StateRecordError(msg)
    sizes = {label: first_row[label].size for label in needed}
    columns: dict[str, list[FloatArray]] = {label: [] for label in needed}
    for k in order:
        row = rows[int(k)]
        for label in needed:
            value = row.get(label)
            if value is None or value.size != sizes[label]:
                got = "missing" if value is None else f"size {value.size}"
                msg = (
                    f"{where}: record with stamp_ns {stamps[int(k)]}: field {label!r} is "
                    f"{got}, the first record has size {sizes[label]}"
                )
                raise StateRecordError(msg)
            columns[label].append(value)
    arrays: dict[str, Any] = {}
    for label in needed:
        stacked = np.vstack(columns[label])
        arrays[label] = stacked[:, 0] if label in _SCALARS else stacked
    arrays["status"] = np.rint(arrays["status"]).astype(np.int8)
    arrays["iterations"] = np.rint(arrays["iterations"]).astype(np.int32)
    t = (sorted_stamps - origin_ns).astype(np.float64) * 1e-9
    return TimeSeries(t=t, **arrays, meta=meta), repeats


def compress_bag(src: str | Path, dst: str | Path) -> Path:
    """Copy the bag ``src`` to a new bag ``dst`` of one MCAP file with zstd **chunk**
    compression (rosbag2_storage_mcap's ``zstd_fast`` preset): every MCAP reader opens it
    (``mcap`` CLI, viewers, rosbags, ``ros2 bag``), and metadata.yaml's compression fields
    stay empty, as rosbag2 writes them for storage-level compression. Messages (bytes,
    receive times, order), topics, types and offered QoS are kept.

    Raises:
        BagError: ``dst`` exists, or ``src`` is not a readable bag.
    """
    from bag_recorder import BagRecorder, TopicSpec, offered_qos

    dst = Path(dst)
    if dst.exists():
        raise BagError(f"compress_bag: {str(dst)!r} exists already")
    reader = _open_reader(src)
    try:
        topics: dict[str, TopicSpec] = {}
        for c in reader.connections:
            offered = list(c.ext.offered_qos_profiles)
            topics[c.topic] = TopicSpec(c.msgtype, offered[0] if offered else offered_qos(10))
        with BagRecorder(
            dst, topics, split_duration=None, storage_preset_profile="zstd_fast"
        ) as recorder:
            for c, t_ns, raw in reader.messages():
                recorder.write(c.topic, raw, t_ns)
    finally:
        reader.close()
    return dst
