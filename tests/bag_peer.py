"""Publisher peer for the recorder tests, and the messages it sends (so tests can rebuild them).

``python bag_peer.py [--config JSON] [--timeout S] [ROS args]``: creates publishers on
``/joint_states`` (JointState, conventions QoS), ``/rnn_controller/state``
(Float64MultiArray) and, with ``--config``, the latched ``/rnn_controller/config``; prints
``READY``, waits until every publisher has matched one subscription and prints ``MATCHED``.
Then reads commands from stdin: ``PUB n`` publishes the next n messages on each of the two
streams (message indices start at ``--first``, default 0), waits for every reader's
acknowledgement and prints ``ACKED total``. Ends when stdin closes.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import ros2_runtime as rt
from ros2_runtime.msgs import (
    Float64MultiArray,
    Header,
    JointState,
    MultiArrayDimension,
    MultiArrayLayout,
    String,
    Time,
)

JOINT_QOS = rt.QoSProfile(depth=10)
STATE_QOS = rt.QoSProfile(depth=100)


def joint_state(i: int) -> JointState:
    """The i-th JointState of the stream (values depend on i only)."""
    return JointState(
        header=Header(stamp=Time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000), frame_id=""),
        name=["j1", "j2", "j3"],
        position=[float(i), 0.5 * i, -1.0],
        velocity=[0.25 * i, 0.0, 1e-3 * i],
        effort=[1.0, 2.0, float(i % 7)],
    )


def state_array(i: int) -> Float64MultiArray:
    """The i-th state record of the stream (a small labelled Float64MultiArray)."""
    data = np.array([i * 1e6, np.sin(i), np.cos(i)], dtype=np.float64)
    return Float64MultiArray(
        layout=MultiArrayLayout(
            dim=[
                MultiArrayDimension(label="stamp_ns", size=1, stride=1),
                MultiArrayDimension(label="q", size=2, stride=2),
            ],
            data_offset=0,
        ),
        data=data.tolist(),
    )


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=None)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--first", type=int, default=0, help="index of the first message sent")
    opts, rest = ap.parse_known_args()
    argv = sys.argv[:1] + rest
    rt.init(argv)
    node = rt.create_node("bag_test_publisher", args=argv, enable_rosout=False)
    try:
        pubs = [
            node.create_publisher(JointState, "/joint_states", JOINT_QOS),
            node.create_publisher(Float64MultiArray, "/rnn_controller/state", STATE_QOS),
        ]
        config_pub = None
        if opts.config is not None:
            config_pub = node.create_publisher(
                String, "/rnn_controller/config", rt.qos_profile_transient_local
            )
            config_pub.publish(String(data=opts.config))
        _say("READY")
        for pub in pubs + ([config_pub] if config_pub else []):
            if not pub.wait_for_subscribers(1, timeout=opts.timeout):
                _say("NO_SUBSCRIBER")
                return 2
        _say("MATCHED")
        sent = opts.first
        for line in sys.stdin:
            cmd, _, arg = line.strip().partition(" ")
            if cmd != "PUB":
                continue
            for i in range(sent, sent + int(arg)):
                pubs[0].publish(joint_state(i))
                pubs[1].publish(state_array(i))
            sent += int(arg)
            for pub in pubs:
                pub.wait_for_acknowledgments(opts.timeout)
            _say(f"ACKED {sent}")
        return 0
    finally:
        rt.shutdown()


if __name__ == "__main__":
    sys.exit(main())
