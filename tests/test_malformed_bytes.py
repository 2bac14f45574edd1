"""Bytes that are not a valid sample, sent to a running real-time suite over RTPS.

A forged writer (tests/rtps_forge.py) sends, on /joint_states and /reference (to the
controller) and /effort_controller/commands (to the plant): truncated samples, a sequence
length far beyond the sample, an unknown encapsulation id, a big-endian header on
little-endian bytes, PL_CDR's id on plain CDR, and a valid sample of another type under the
topic's type name. Each sample is built from a real sample of that topic.

Asserted: no node exits; the controller goes on sending, every command of its own is
finite, of the robot's length and inside its torque limits; and each kind of bad sample
is reported by the receiving process -- by Cyclone DDS itself where its deserializer refuses
the bytes (they never reach Python: "deserialization … failed" on the node's stderr, or
"malformed packet" for an unknown encapsulation), else by the node (its drop counters on
/diagnostics, or the subscription's throttled "dropped a sample" line).

And Cyclone's own drops, pinned as msgs_conventions.md describes them: one line per sample, no
DDS status counts them (so the node has no count to surface).
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from fault_suite import CommandMonitor, Suite, capture_raw, forgers
from rtps_forge import Forger

import ros2_runtime as rt
from node_suite import QOS_RELIABLE, wait_until

pytestmark = pytest.mark.integration

TARGETS = {  # topic -> the node that subscribes to it
    "/joint_states": "rnn_controller",
    "/reference": "rnn_controller",
    "/effort_controller/commands": "plant_sim",
}
OTHER = {  # topic -> a topic whose valid samples are of another type
    "/joint_states": "/effort_controller/commands",
    "/reference": "/joint_states",
    "/effort_controller/commands": "/joint_states",
}
PER_KIND = 40


def first_count_field(b: bytes) -> int:
    """Offset of the first aligned uint32 after the header that looks like a length (1..64)."""
    for off in range(4, len(b) - 3, 4):
        if 1 <= struct.unpack_from("<I", b, off)[0] <= 64:
            return off
    raise AssertionError("no length field found")


def bad_samples(good: bytes, other: bytes) -> dict[str, bytes]:
    off = first_count_field(good)
    return {
        "truncated": good[: len(good) // 2],
        "length_beyond_sample": good[:off] + struct.pack("<I", 0x7FFFFFF0) + good[off + 4 :],
        "unknown_encapsulation": b"\x12\x34" + good[2:],
        "big_endian_header": b"\x00\x00" + good[2:],
        "pl_cdr_header": b"\x00\x03" + good[2:],
        "other_type": other,
    }


def refused_sns(log: str, topic: str) -> set[int]:
    """Sequence numbers of the samples Cyclone refused on ``topic``: one line each, naming it."""
    return {int(sn) for sn in re.findall(rf"#(\d+): deserialization rt{re.escape(topic)}/", log)}


def reporter(log: str, new_log: str, topic: str, kind: str, sns: range) -> str:
    """Who said that the samples numbered ``sns`` were dropped: "dds" (Cyclone), "node", or
    "silent". ``log`` is the receiving node's whole log, ``new_log`` what it wrote since they
    were sent (Cyclone names the sample it refuses; the node's lines are told by time)."""
    if kind == "unknown_encapsulation":  # the whole RTPS message is refused, topic unnamed
        return "dds" if "malformed packet" in new_log else "silent"
    if not refused_sns(log, topic).isdisjoint(sns):
        return "dds"
    if f"dropped a sample on '{topic}'" in new_log or "dropped joint state" in new_log:
        return "node"
    return "silent"


# Bounds a hang only: every wait below ends as soon as its condition holds, which takes well
# under a second on an idle machine and seconds when the machine is shared and loaded.
PATIENCE = 120.0


def test_bad_bytes_on_every_input_leave_the_suite_running(tmp_path: Path) -> None:
    domain = int(os.environ["ROS_DOMAIN_ID"])
    suite = Suite(tmp_path, duration=600.0)
    rt.init(["test"], install_signal_handlers=False)
    try:
        node = rt.create_node("malformed_injector")
        mon = CommandMonitor(node)
        assert wait_until(lambda: mon.count > 200 and mon.config is not None, [node], PATIENCE), (
            f"suite did not start: {suite.alive()}\n{suite.log('plant_sim')[-2000:]}"
        )
        raw = capture_raw(node, list(TARGETS), PATIENCE)
        assert set(raw) == set(TARGETS), f"no sample captured on {set(TARGETS) - set(raw)}"
        mon.learning = False
        fg = forgers(node, list(TARGETS), domain)
        for topic, f in fg.items():
            assert f.wait_matched(1, PATIENCE), f"forger not matched on {topic}"

        def exited() -> bool:
            return any(v is not None for v in suite.alive().values())

        def sent_since(topic: str, first: int) -> range:
            return range(first, fg[topic].sn + 1)

        # The readers match the forger too, on their side and in their own time; until then
        # Cyclone drops its samples unseen. So truncated samples (refused by Cyclone, with a
        # line naming each) go to each topic until the receiver names one of them.
        for topic, f in fg.items():
            first, cut = f.sn + 1, raw[topic][: len(raw[topic]) // 2]

            def named(topic: str = topic, first: int = first, cut: bytes = cut) -> bool:
                fg[topic].send(cut)
                log = suite.log(TARGETS[topic])
                return exited() or not refused_sns(log, topic).isdisjoint(sent_since(topic, first))

            assert wait_until(named, [node], PATIENCE), f"{topic}: the forger's samples unseen"
            assert not exited(), f"{topic}: a node exited: {suite.alive()}"

        results: dict[tuple[str, str], str] = {}
        for topic, f in fg.items():
            kinds = bad_samples(raw[topic], raw[OTHER[topic]])
            for kind, data in kinds.items():
                count0, log0, first = mon.count, len(suite.log(TARGETS[topic])), f.sn + 1
                for _ in range(PER_KIND):
                    f.send(data)
                    wait_until(lambda: False, [node], 0.002)

                def verdict(topic: str = topic, kind: str = kind, log0: int = log0,
                            first: int = first) -> str:  # fmt: skip
                    log = suite.log(TARGETS[topic])
                    return reporter(log, log[log0:], topic, kind, sent_since(topic, first))

                def settled(count0: int = count0, kind: str = kind, verdict=verdict) -> bool:
                    # 100 more commands of the controller's own, however long a loaded machine
                    # takes for them, and the samples reported (PL_CDR's are accepted: below)
                    reported = kind == "pl_cdr_header" or verdict() != "silent"
                    return exited() or (mon.count > count0 + 100 and reported)

                wait_until(settled, [node], PATIENCE)
                assert not exited(), f"{topic} {kind}: a node exited: {suite.alive()}"
                assert mon.count > count0 + 100, f"{topic} {kind}: commands stopped"
                results[(topic, kind)] = verdict()
        print("\n".join(f"{t:30s} {k:24s} {v}" for (t, k), v in results.items()))
        assert not mon.bad[:5], mon.bad[:5]
        # Good samples still arrive after all that: the plant keeps publishing states.
        count = mon.count
        assert wait_until(lambda: mon.count > count + 200, [node], PATIENCE)
        # PL_CDR's id on plain CDR bytes: Cyclone and the generic decoder take it as CDR and
        # the content is the valid sample it was made from, so it is accepted, not dropped.
        silent = [k for k, v in results.items() if v == "silent" and k[1] != "pl_cdr_header"]
        assert not silent, f"dropped without a word: {silent}"
    finally:
        rt.shutdown()
        codes = suite.stop()
        assert all(c in (0, 130, -2) for c in codes.values()), codes


CANARY_READER = """
import sys
import ros2_runtime as rt
from cyclonedds.core import Listener
from cyclonedds.sub import DataReader
from node_suite import QOS_RELIABLE
from ros2_runtime.dds.qos import reader_qos

rt.init(["canary"], backend="dds", install_signal_handlers=False)
node = rt.create_node("malformed_canary")
T = rt.get_message_type("std_msgs/msg/Float64MultiArray")
status = {"lost": 0, "rejected": 0}
listener = Listener(
    on_sample_lost=lambda r, s: status.__setitem__("lost", s.total_count),
    on_sample_rejected=lambda r, s: status.__setitem__("rejected", s.total_count),
)
ctx = node.context
reader = DataReader(
    ctx.participant, ctx.topic("rt/malformed_canary", T), reader_qos(QOS_RELIABLE(100)), listener
)
good = probes = 0
print("READY", flush=True)
for _ in sys.stdin:
    for s in reader.take(N=1000):  # the forger's probes carry [-1.0]
        if list(s.data) == [-1.0]:
            probes += 1
        else:
            good += 1
    print(f"good {good} lost {status['lost']} rejected {status['rejected']} probes {probes}",
          flush=True)
rt.shutdown()
"""


def test_refused_bytes_move_no_dds_status_and_log_one_line_each() -> None:
    """What msgs_conventions.md says of Cyclone's own drops, pinned: each refused sample is one
    warning line on the reader's stderr, and neither SAMPLE_LOST nor SAMPLE_REJECTED counts
    it. Should a Cyclone release start counting them, this fails: surface that count then."""
    child = subprocess.Popen(
        [sys.executable, "-c", CANARY_READER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert child.stdin is not None and child.stdout is not None
    to_child, from_child = child.stdin, child.stdout
    rt.init(["test"], install_signal_handlers=False)
    try:
        assert child.stdout.readline().strip() == "READY", child.stderr
        node = rt.create_node("canary_forger")
        T = rt.get_message_type("std_msgs/msg/Float64MultiArray")
        forger = Forger(node, T, "/malformed_canary", int(os.environ["ROS_DOMAIN_ID"]),
                        QOS_RELIABLE(100))  # fmt: skip
        assert forger.wait_matched(1, PATIENCE)

        last: list[str] = []

        def ask() -> list[str]:  # the child's counts: good N lost N rejected N probes N
            to_child.write("report\n")
            to_child.flush()
            last[:] = from_child.readline().split()
            return last

        # The reader matches the forger too, in its own time (until then Cyclone drops the
        # forger's samples unseen): valid probe samples, one per poll, until one is taken.
        probe = T()
        probe.data = [-1.0]
        probe_bytes = rt.serialized(probe)

        def probe_taken() -> bool:
            forger.send(probe_bytes)
            return int(ask()[7]) > 0

        assert wait_until(probe_taken, [node], PATIENCE), "the reader never took a probe"
        msg = T()
        msg.data = [1.0, 2.0, 3.0]
        good = rt.serialized(msg)
        bad = 30
        for _ in range(bad):
            forger.send(good[: len(good) // 2])
        for _ in range(10):
            forger.send(good)
        # until the good samples after the bad ones are in (10; more would fail below)
        wait_until(lambda: int(ask()[1]) >= 10, [node], PATIENCE)
        forger.close()
    finally:
        rt.shutdown()
        child.stdin.close()
        err = child.stderr.read() if child.stderr else ""
        child.wait(timeout=PATIENCE)
    report = last
    refused = err.count("deserialization rt/malformed_canary/")
    print(f"good {report[1]}, refused lines {refused}, lost {report[3]}, rejected {report[5]}")
    assert int(report[1]) == 10, (report, err[-2000:])
    assert 0 < refused <= bad, err[-2000:]
    assert report[3] == "0" and report[5] == "0", report
