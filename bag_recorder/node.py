"""The ``bag_recorder`` node (console script ``rnn-record``): subscribes the suite's topics as
raw CDR, hands the bytes to a :class:`~bag_recorder.writer.BagRecorder` on a writer thread, and
takes part in a run's start-up handshake. Bag format, splits and restarts:
:mod:`bag_recorder.writer`."""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import queue
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from rosbags.rosbag2.errors import WriterError

from experiments.bag import BagError

from .gaps import STAMPED_TYPES, WINDOW, Gap, StampGaps, cdr_stamp_ns
from .writer import (
    CONVENTION_TOPICS,
    DEFAULT_SPLIT_DURATION_S,
    STORAGE_PRESETS,
    BagRecorder,
    RecorderError,
    namespaced,
    parse_topic_specs,
)

__all__ = ["DELIVERY_QUEUE_SAMPLES", "RECEIVE_BUFFER", "main"]

#: Socket receive buffer the recorder asks Cyclone DDS for (rmw's default request is 1 MiB;
#: Linux caps it at net.core.rmem_max and doubles it). The data of every recorded topic
#: arrives on one socket; while the recorder is descheduled they queue there, and what
#: overflows is lost for good on a KEEP_LAST publisher (bag_recorder.gaps). 4 MiB holds about
#: 1.5 s of the suite's traffic.
RECEIVE_BUFFER = "4MiB"

#: Samples Cyclone's delivery queue may hold between its receive thread and the reader
#: histories (Cyclone's default 256, a quarter of a second at 1 kHz on four topics). "Once a
#: delivery queue is full, incoming samples destined for that queue are dropped" (Cyclone's
#: configuration reference), to be retransmitted: from a KEEP_LAST 10 writer that is too late.
DELIVERY_QUEUE_SAMPLES = 16384

#: metadata.yaml custom_data key: messages missing from the stamped topics (JSON object).
MISSING_KEY = "bag_recorder.missing_messages"

#: [s] default ``flush_interval``.
DEFAULT_FLUSH_INTERVAL_S = 0.2


def _ask_for_receive_buffers() -> None:
    """Put the recorder's Cyclone settings before the user's $CYCLONEDDS_URI (a setting given
    there wins; one the user names is not added)."""
    uri = os.environ.get("CYCLONEDDS_URI", "")
    internal = ""
    if "SocketReceiveBufferSize" not in uri:
        internal += f'<SocketReceiveBufferSize min="default" max="{RECEIVE_BUFFER}"/>'
    if "DeliveryQueueMaxSamples" not in uri:
        internal += f"<DeliveryQueueMaxSamples>{DELIVERY_QUEUE_SAMPLES}</DeliveryQueueMaxSamples>"
    if not internal:
        return
    ours = f'<CycloneDDS><Domain Id="any"><Internal>{internal}</Internal></Domain></CycloneDDS>'
    os.environ["CYCLONEDDS_URI"] = ours + ("," + uri if uri.strip() else "")


def _serialize(msg: Any) -> bytes:
    """CDR bytes (with the 4-byte encapsulation header) of a received message: on either
    backend, a raw subscription's bytes as they came off the wire."""
    import ros2_runtime as rt

    return rt.serialized(msg)


class _WriterThread:
    """Owns the :class:`BagRecorder`; the subscription callbacks only enqueue."""

    def __init__(self, recorder: BagRecorder) -> None:
        self.recorder = recorder
        self.stamped = {t for t, spec in recorder.topics.items() if spec.msgtype in STAMPED_TYPES}
        self.gaps = StampGaps()
        self._missing_before = _missing_counts(recorder.custom_data)
        if recorder.resumed is not None:  # the gap across the restart counts too
            for topic, raws in recorder.last_messages(sorted(self.stamped), WINDOW + 1).items():
                stamps = [s for s in map(cdr_stamp_ns, raws) if s is not None]
                self.gaps.seed(topic, stamps)
        self._said: dict[str, tuple[float, int]] = {}  # topic → (last line, missing then)
        self.queue: queue.SimpleQueue[tuple[str, int, Any] | None] = queue.SimpleQueue()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="bag_writer", daemon=True)
        self._thread.start()

    def put(self, topic: str, t_ns: int, msg: Any) -> None:
        self.queue.put((topic, t_ns, msg))

    def _run(self) -> None:
        rec = self.recorder
        poll = min(0.1, rec.split_duration / 4) if rec.split_duration else 0.1
        if rec.flush_interval:
            poll = min(poll, rec.flush_interval / 2)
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
                raw = _serialize(msg)
                rec.write(topic, raw, t_ns)
                if topic in self.stamped and (stamp := cdr_stamp_ns(raw)) is not None:
                    info = getattr(msg, "sample_info", None)
                    gap = self.gaps.add(topic, stamp, getattr(info, "publication_handle", None))
                    if gap is not None:
                        self._on_gap(gap)
        except BaseException as exc:  # reported by stop()
            self.error = exc

    def missing(self) -> dict[str, int]:
        """Messages missing per stamped topic over the whole bag (earlier runs included)."""
        out = dict(self._missing_before)
        for topic, n in self.gaps.missing.items():
            out[topic] = out.get(topic, 0) + n
        return out

    def _on_gap(self, gap: Gap) -> None:
        """Count it into metadata.yaml; say so (at most one line a second per topic)."""
        self.recorder.custom_data[MISSING_KEY] = json.dumps(self.missing(), sort_keys=True)
        now = time.monotonic()
        last, before = self._said.get(gap.topic, (-1e9, 0))
        if now - last < 1.0:
            return
        total = self.gaps.missing[gap.topic]
        self._said[gap.topic] = (now, total)
        sys.stdout.write(
            f"bag_recorder: LOST {total - before} messages on {gap.topic} (the last gap: "
            f"{gap.missing} between stamps {gap.after_ns * 1e-9:.3f} s and "
            f"{gap.before_ns * 1e-9:.3f} s); {total} on it so far\n"
        )
        sys.stdout.flush()

    def stop(self) -> dict[str, int]:
        """Write everything queued, then finalise the bag."""
        self.queue.put(None)
        self._thread.join()
        if self.stamped:
            self.recorder.custom_data[MISSING_KEY] = json.dumps(self.missing(), sort_keys=True)
        if self.error is None:
            return self.recorder.close()
        with contextlib.suppress(Exception):  # keep the closed splits; report the first error
            self.recorder.close()
        msg = f"bag recorder: writing failed: {self.error}"
        raise RecorderError(msg) from self.error


def _missing_counts(custom: dict[str, str]) -> dict[str, int]:
    try:
        counts = json.loads(custom.get(MISSING_KEY, "{}"))
        return {str(t): int(n) for t, n in counts.items()}
    except (ValueError, TypeError, AttributeError):
        return {}


def _default_output() -> str:
    return _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def _fail(exc: object, code: int = 2) -> int:
    """One error line on stderr (``rnn-record: error: ...``), no traceback; returns ``code``."""
    text = " ".join(str(exc).removeprefix("bag recorder: ").split())  # one line
    sys.stderr.write(f"rnn-record: error: {text}\n")
    sys.stderr.flush()
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """``rnn-record [--ros-args -p topics:="[...]" -p output:=DIR -p storage:=mcap
    -p storage_preset_profile:=zstd_fast -p max_duration:=S -p split_duration:=S
    -p flush_interval:=S]``; exit 0
    after a clean stop (SIGINT/SIGTERM or ``max_duration``), 2 on bad arguments, parameters,
    parameter file or output directory (one line ``rnn-record: error: ...`` on stderr), 1 when
    writing failed while recording."""
    import ros2_runtime as rt

    args = list(sys.argv if argv is None else [sys.argv[0], *argv])
    from node_suite import wants_help

    if wants_help(args):
        print("usage: " + " ".join((main.__doc__ or "").split("``")[1].split()))  # starts no DDS
        print(__doc__.strip().split("\n\n")[0])
        return 0
    _ask_for_receive_buffers()
    try:
        rt.init(args)
    except Exception as exc:  # one clear line, not a traceback
        return _fail(exc)
    try:
        try:
            node = rt.create_node("bag_recorder", args=args)
            from node_suite import warn_stray_arguments

            warn_stray_arguments(node, "rnn-record", args)
            ns = node.get_namespace()
            topics_param = node.declare_parameter(
                "topics",
                [namespaced(t, ns) for t in CONVENTION_TOPICS],
                type_=rt.ParameterType.STRING_ARRAY,
                validators=[rt.not_empty],
                description="topics to record; other than the conventions' as topic:=pkg/msg/Type",
            ).value
            output = node.declare_parameter(
                "output",
                "",
                description="bag directory (new, empty, or this recorder's bag: resumed); "
                "default rosbag2_<time>",
            ).value
            storage = node.declare_parameter(
                "storage", "mcap", validators=[rt.one_of("mcap", "sqlite3")]
            ).value
            preset = node.declare_parameter(
                "storage_preset_profile",
                "none",
                validators=[rt.one_of(*STORAGE_PRESETS)],
                description="rosbag2_storage_mcap preset: none, zstd_fast (zstd chunks)",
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
                description="seconds per bag file [s]: a SIGKILL leaves every closed file whole",
            ).value
            flush_interval = node.declare_parameter(
                "flush_interval",
                DEFAULT_FLUSH_INTERVAL_S,
                validators=[rt.positive],
                description="hand the open file's data to the OS this often [s]: what a "
                "SIGKILL loses at most (recover_bag salvages the rest of the open file)",
            ).value
            ready_topics = node.declare_parameter(
                "ready_topics",
                [],
                type_=rt.ParameterType.STRING_ARRAY,
                description="announce on /sim/ready once each of these topics has a publisher",
            ).value
            specs = parse_topic_specs(topics_param, ns)
            not_recorded = [t for t in ready_topics if t not in specs]
            if not_recorded:
                msg = f"parameter 'ready_topics': {not_recorded} are not among the recorded topics"
                raise RecorderError(msg)
            recorder = BagRecorder(
                output or _default_output(),
                specs,
                storage=storage,
                split_duration=split_duration,
                storage_preset_profile=preset,
                resume=True,
                flush_interval=flush_interval,
            )
        except (rt.Ros2RuntimeError, BagError, WriterError, OSError) as exc:
            return _fail(exc)
        log = node.get_logger()
        if recorder.resumed is not None:
            r = recorder.resumed
            last = "no message" if r.last_ns is None else f"the last at {r.last_ns * 1e-9:.3f} s"
            sys.stdout.write(
                f"bag_recorder: resuming {str(recorder.path)!r} (restart {r.restarts}): kept "
                f"{r.messages} messages in {r.files} files ({last}); recovered "
                f"{sum(r.recovered.values())} from the cut file; lost: what the killed recorder "
                f"received in its last ≤ {flush_interval:g} s (its flush interval) and what "
                "was published while none ran: counted as LOST from the stamps once the first "
                "new message of a stamped topic arrives\n"
            )
            sys.stdout.flush()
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

            # Samples are taken as the CDR bytes that came off the wire (raw subscriptions, on
            # either backend): nothing is decoded or re-encoded, so recording keeps up at 1 kHz.
            subs.append(node.create_subscription(cls, topic, on_msg, qos, raw=True))
        log.info(f"recording {len(specs)} topics into '{recorder.path}' ({storage})")
        from node_suite import Ready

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
        idle = (
            ""
            if stats["last"] is None
            else f", the last {stopped - stats['last']:.2f} s before the stop"
        )
        log.info(f"stopping: {stats['received']} messages received{idle}")
        # Deliver what DDS already holds before finalising (dds backend: Subscription.take).
        for sub, topic in zip(subs, specs):
            while hasattr(sub, "take") and (batch := sub.take()):
                for msg in batch:
                    writer.put(topic, clock.now_ns(), msg)
        try:
            counts = writer.stop()
        except RecorderError as exc:
            return _fail(exc, 1)
        summary = ", ".join(f"{t}: {n}" for t, n in counts.items())
        sys.stdout.write(f"bag_recorder: wrote {recorder.path} ({summary})\n")
        if writer.stamped:
            missing = writer.missing()
            lost = sum(missing.values())
            counted = {t: n for t, n in missing.items() if t not in writer.gaps.off_grid}
            detail = ", ".join(f"{t}: {n}" for t, n in sorted(counted.items()))
            off = ", ".join(sorted(writer.gaps.off_grid))
            sys.stdout.write(
                f"bag_recorder: {'LOST' if lost else 'lost'} {lost} messages "
                f"(gaps in the stamps: {detail or 'no stamp grid received'}"
                + (f"; not on a stamp grid, not counted: {off}" if off else "")
                + ")\n"
            )
        sys.stdout.flush()
        return 0
    finally:
        rt.shutdown()


if __name__ == "__main__":
    sys.exit(main())
