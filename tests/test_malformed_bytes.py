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
import struct
import subprocess
import sys
import time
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


def reporter(log: str, topic: str, kind: str) -> str:
    """Who said that the samples were dropped: "dds" (Cyclone), "node", or "silent"."""
    if kind == "unknown_encapsulation":  # the whole RTPS message is refused, topic unnamed
        return "dds" if "malformed packet" in log else "silent"
    if f"deserialization rt{topic}/" in log:
        return "dds"
    if f"dropped a sample on '{topic}'" in log or "dropped joint state" in log:
        return "node"
    return "silent"


def test_bad_bytes_on_every_input_leave_the_suite_running(tmp_path: Path) -> None:
    domain = int(os.environ["ROS_DOMAIN_ID"])
    suite = Suite(tmp_path, duration=120.0)
    rt.init(["test"], install_signal_handlers=False)
    try:
        node = rt.create_node("malformed_injector")
        mon = CommandMonitor(node)
        assert wait_until(lambda: mon.count > 200 and mon.config is not None, [node], 60.0), (
            f"suite did not start: {suite.alive()}\n{suite.log('plant_sim')[-2000:]}"
        )
        raw = capture_raw(node, list(TARGETS))
        mon.learning = False
        fg = forgers(node, list(TARGETS), domain)
        for topic, f in fg.items():
            assert f.wait_matched(1, 10.0), f"forger not matched on {topic}"
        wait_until(lambda: False, [node], 0.5)  # the readers match the forger too

        results: dict[tuple[str, str], str] = {}
        for topic, f in fg.items():
            kinds = bad_samples(raw[topic], raw[OTHER[topic]])
            for kind, data in kinds.items():
                before = (mon.count, len(suite.log(TARGETS[topic])))
                for _ in range(PER_KIND):
                    f.send(data)
                    wait_until(lambda: False, [node], 0.002)
                wait_until(lambda: False, [node], 0.3)
                assert all(v is None for v in suite.alive().values()), (
                    f"{topic} {kind}: a node exited: {suite.alive()}"
                )
                assert mon.count > before[0] + 100, f"{topic} {kind}: commands stopped"
                new_log = suite.log(TARGETS[topic])[before[1] :]
                results[(topic, kind)] = reporter(new_log, topic, kind)
        print("\n".join(f"{t:30s} {k:24s} {v}" for (t, k), v in results.items()))
        assert not mon.bad[:5], mon.bad[:5]
        # Good samples still arrive after all that: the plant keeps publishing states.
        count = mon.count
        assert wait_until(lambda: mon.count > count + 200, [node], 5.0)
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
good = 0
print("READY", flush=True)
for _ in sys.stdin:
    good += len(reader.take(N=1000))
    print(f"good {good} lost {status['lost']} rejected {status['rejected']}", flush=True)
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
    rt.init(["test"], install_signal_handlers=False)
    try:
        assert child.stdout.readline().strip() == "READY", child.stderr
        node = rt.create_node("canary_forger")
        T = rt.get_message_type("std_msgs/msg/Float64MultiArray")
        forger = Forger(node, T, "/malformed_canary", int(os.environ["ROS_DOMAIN_ID"]),
                        QOS_RELIABLE(100))  # fmt: skip
        assert forger.wait_matched(1, 30.0)
        msg = T()
        msg.data = [1.0, 2.0, 3.0]
        good = rt.serialized(msg)
        wait_until(lambda: False, [node], 0.5)  # the reader matches the forger too
        bad = 30
        for _ in range(bad):
            forger.send(good[: len(good) // 2])
        for _ in range(10):
            forger.send(good)
        deadline = time.monotonic() + 30.0
        while True:  # until the good samples after the bad ones are in
            child.stdin.write("report\n")
            child.stdin.flush()
            report = child.stdout.readline().split()
            if int(report[1]) >= 10 or time.monotonic() > deadline:
                break
            wait_until(lambda: False, [node], 0.1)
        forger.close()
    finally:
        rt.shutdown()
        child.stdin.close()
        err = child.stderr.read() if child.stderr else ""
        child.wait(timeout=30)
    refused = err.count("deserialization rt/malformed_canary/")
    print(f"good {report[1]}, refused lines {refused}, lost {report[3]}, rejected {report[5]}")
    assert int(report[1]) == 10, (report, err[-2000:])
    assert 0 < refused <= bad, err[-2000:]
    assert report[3] == "0" and report[5] == "0", report
