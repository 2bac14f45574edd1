"""A plain Cyclone DDS writer (no ros2_runtime node) that bursts JointStates at a recorder.

``python burst_writer.py N [DEPTH]``: one reliable, volatile KEEP_LAST ``DEPTH`` (default 10,
the suite's ``/joint_states`` QoS) writer on ``rt/joint_states``; waits until a reader has
matched, prints ``BURST``, writes ``bag_peer.joint_state(i)`` for i < N as fast as it can
(nothing waits for the reader: a KEEP_LAST writer never blocks), prints ``WROTE N S`` (S: the
seconds it took), waits for every reader's acknowledgement and prints ``ACKED``. Uses
``ROS_DOMAIN_ID`` and ``CYCLONEDDS_URI`` as the tests set them (loopback only).
"""

from __future__ import annotations

import os
import sys
import time

import bag_peer
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

from ros2_runtime.dds.qos import writer_qos
from ros2_runtime.msgs import JointState
from ros2_runtime.qos import QoSProfile

TIMEOUT = 30.0


def main() -> int:
    n = int(sys.argv[1])
    depth = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    writer = DataWriter(
        dp, Topic(dp, "rt/joint_states", JointState), writer_qos(QoSProfile(depth=depth))
    )
    deadline = time.monotonic() + TIMEOUT
    while writer.get_publication_matched_status().current_count < 1:
        if time.monotonic() > deadline:
            print("NO_SUBSCRIBER", flush=True)
            return 1
        time.sleep(0.01)  # polling interval of the condition
    msgs = [bag_peer.joint_state(i) for i in range(n)]
    print("BURST", flush=True)
    t0 = time.monotonic()
    for msg in msgs:
        writer.write(msg)
    print(f"WROTE {n} {time.monotonic() - t0:.3f}", flush=True)
    writer.wait_for_acks(round(TIMEOUT * 1e9))
    print("ACKED", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
