"""Codec benchmark: generic cyclonedds (``IdlStruct.serialize`` / ``deserialize``) vs the
hand-written XCDR1 codecs (ros2_runtime/dds/fastcdr.py), encode and decode microseconds per
message for each hot type, side by side in one run; then publish -> callback cost per message
in one process (one node publishing to its own subscription over loopback DDS) with the fast
path off and on.

    .venv/bin/python benchmarks/bench_codecs.py [--repeat 7] [--count 2000]

Timings are the best of ``--repeat`` rounds (timeit), so they show the codec's own cost, not
the noise of a shared machine. Every participant is bound to 127.0.0.1 on a random private
ROS_DOMAIN_ID (set below, before cyclonedds is imported), like the tests.
"""

import argparse
import os
import platform
import random
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ros2_runtime.dds.config import LOOPBACK_XML  # a constant; importing it starts no DDS

os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 101)))
os.environ["CYCLONEDDS_URI"] = LOOPBACK_XML
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["RNN_ROS_BACKEND"] = "dds"

import ros2_runtime as rt
from ros2_runtime.dds import fastcdr
from ros2_runtime.msgs import (
    Accel,
    AccelStamped,
    Clock,
    Duration,
    Float64MultiArray,
    Header,
    JointState,
    MultiArrayDimension,
    MultiArrayLayout,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
    Quaternion,
    String,
    Time,
    Transform,
    Twist,
    Vector3,
)

JOINTS = [f"panda_joint{k}" for k in range(1, 8)]


def _stamp(i: int = 0) -> Header:
    return Header(Time(1_700_000_000 + i, 123_456_789), "world")


def cases() -> list[tuple[str, object]]:
    """(label, message): the step's small messages, plus two large ones for scale."""
    r = random.Random(1)
    q = [r.uniform(-2, 2) for _ in JOINTS]

    def tf() -> Transform:
        return Transform(Vector3(0.3, 0.1, 0.5), Quaternion(0.0, 0.7071, 0.0, 0.7071))

    def tw() -> Twist:
        return Twist(Vector3(0.01, 0.02, 0.03), Vector3(0.1, 0.2, 0.3))

    return [
        ("JointState (7 joints, q/v/tau)", JointState(_stamp(), JOINTS, q, q, q)),
        ("Float64MultiArray (7)", Float64MultiArray(MultiArrayLayout(), q)),
        (
            "Float64MultiArray (7, 1 dim)",
            Float64MultiArray(MultiArrayLayout([MultiArrayDimension("joints", 7, 7)], 0), q),
        ),  # fmt: skip
        ("Clock", Clock(Time(12, 345_000_000))),
        ("AccelStamped", AccelStamped(_stamp(), Accel(Vector3(1, 2, 3), Vector3(4, 5, 6)))),
        (
            "MultiDOFJointTrajectory (1 pt, 1 tf)",
            MultiDOFJointTrajectory(
                _stamp(),
                ["ee"],
                [MultiDOFJointTrajectoryPoint([tf()], [tw()], [tw()], Duration(0, 1_000_000))],
            ),
        ),  # fmt: skip
        (
            "MultiDOFJointTrajectory (10 pts, 2 tf)",
            MultiDOFJointTrajectory(
                _stamp(),
                ["ee", "base"],
                [
                    MultiDOFJointTrajectoryPoint(
                        [tf(), tf()], [tw(), tw()], [tw(), tw()], Duration(0, k * 1_000_000)
                    )
                    for k in range(10)
                ],
            ),
        ),  # fmt: skip
        ("String (short)", String("step 1234 ok")),
        (
            "JointState (1000 joints)",
            JointState(_stamp(), [f"j{k}" for k in range(1000)], [0.5] * 1000, [0.25] * 1000, []),
        ),  # fmt: skip
        ("Float64MultiArray (1000)", Float64MultiArray(MultiArrayLayout(), [0.5] * 1000)),
    ]


def per_call_us(fn, repeat: int, target_s: float = 0.05) -> float:
    t = timeit.Timer(fn)
    n, _ = t.autorange()
    n = max(1, int(n * target_s / 0.2))
    return min(t.repeat(repeat=repeat, number=n)) / n * 1e6


def bench_codecs(repeat: int) -> None:
    print(f"{'message':40s} {'bytes':>6s} | {'encode us: generic':>18s} {'fast':>7s} {'x':>6s}"
          f" | {'decode us: generic':>18s} {'fast':>7s} {'x':>6s}")  # fmt: skip
    print("-" * 118)
    for label, msg in cases():
        cls = type(msg)
        data = msg.serialize()
        assert fastcdr.encode(msg) == data
        assert fastcdr.decode(cls, data) == msg
        ge = per_call_us(msg.serialize, repeat)
        fe = per_call_us(lambda m=msg: fastcdr.encode(m), repeat)
        gd = per_call_us(lambda d=data, c=cls: c.deserialize(d), repeat)
        fd = per_call_us(lambda d=data, c=cls: fastcdr.decode(c, d), repeat)
        print(f"{label:40s} {len(data):6d} | {ge:18.2f} {fe:7.2f} {ge / fe:5.1f}x"
              f" | {gd:18.2f} {fd:7.2f} {gd / fd:5.1f}x")  # fmt: skip


def bench_publish_callback(count: int, repeat: int) -> None:
    """One node, publisher -> own subscription (same process, loopback DDS)."""
    rt.init(sys.argv[:1], install_signal_handlers=False)
    node = rt.create_node("bench_codecs", enable_rosout=False)
    qos = rt.qos_profile_default
    small = cases()[:8]  # the small ones
    # a step like the simulation's: 8 small messages of the hot types (2 JointStates)
    step = [m for label, m in small if "10 pts" not in label] + [small[0][1]]
    print()
    print(
        f"publish -> callback, one process, {count} messages per round, best of {repeat};"
        " us per message"
    )
    print(f"{'message':40s} | {'lock-step: generic':>18s} {'fast':>7s} {'x':>6s}"
          f" | {'8-msg step: generic':>19s} {'fast':>7s} {'x':>6s}")  # fmt: skip
    print("-" * 112)
    topic_id = 0
    rows: dict[str, dict[bool, tuple[float, float]]] = {}
    for fast in (False, True):
        fastcdr.ENABLED = fast
        for label, msg in small:
            topic_id += 1
            got: list[object] = []
            sub = node.create_subscription(type(msg), f"/bench_fc_{topic_id}", got.append, qos)
            pub = node.create_publisher(type(msg), f"/bench_fc_{topic_id}", qos)
            assert (pub._encode is not None) == fast and (sub._decode is not None) == fast
            pub.wait_for_subscribers(1, 10.0)
            lock, burst = [], []
            for _ in range(repeat):
                # lock-step: publish one, spin until its callback ran
                got.clear()
                t0 = time.perf_counter()
                for k in range(count):
                    pub.publish(msg)
                    while len(got) <= k:
                        rt.spin_once(node, timeout_sec=1.0)
                lock.append((time.perf_counter() - t0) / count * 1e6)
                # a step of 8 messages: publish 8, spin until all 8 callbacks ran
                got.clear()
                steps = max(1, count // 8)
                t0 = time.perf_counter()
                for k in range(steps):
                    for _ in range(8):
                        pub.publish(msg)
                    while len(got) < 8 * (k + 1):
                        rt.spin_once(node, timeout_sec=1.0)
                burst.append((time.perf_counter() - t0) / (8 * steps) * 1e6)
            rows.setdefault(label, {})[fast] = (min(lock), min(burst))
            sub.destroy()
            pub.destroy()
    fastcdr.ENABLED = True
    for label, r in rows.items():
        (gl, gb), (fl, fb) = r[False], r[True]
        print(f"{label:40s} | {gl:18.1f} {fl:7.1f} {gl / fl:5.1f}x"
              f" | {gb:19.1f} {fb:7.1f} {gb / fb:5.1f}x")  # fmt: skip
    # the mixed step the simulation runs: 8 different small messages per step
    print()
    for fast in (False, True):
        fastcdr.ENABLED = fast
        got = []
        pairs = []
        for m in step:
            topic_id += 1
            sub = node.create_subscription(type(m), f"/bench_fc_{topic_id}", got.append, qos)
            pub = node.create_publisher(type(m), f"/bench_fc_{topic_id}", qos)
            pairs.append((pub, sub, m))
        for pub, _, _ in pairs:
            pub.wait_for_subscribers(1, 10.0)
        best = []
        steps = max(1, count // 8)
        for _ in range(repeat):
            got.clear()
            t0 = time.perf_counter()
            for k in range(steps):
                for pub, _, m in pairs:
                    pub.publish(m)
                while len(got) < 8 * (k + 1):
                    rt.spin_once(node, timeout_sec=1.0)
            best.append((time.perf_counter() - t0) / steps * 1e6)
        print(
            f"mixed step (8 small messages: 2 JointState, 2 Float64MultiArray, Clock,"
            f" AccelStamped, MultiDOF 1 pt, String; publish all, spin until 8 callbacks):"
            f" {'fast' if fast else 'generic':7s} {min(best):7.1f} us per step"
        )
        for pub, sub, _ in pairs:
            sub.destroy()
            pub.destroy()
    fastcdr.ENABLED = True
    rt.shutdown()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--count", type=int, default=2000)
    opts = ap.parse_args()
    from importlib.metadata import version

    print(f"python {platform.python_version()}, cyclonedds {version('cyclonedds')},"
          f" {os.cpu_count()} cpus, {platform.machine()}")  # fmt: skip
    print()
    bench_codecs(opts.repeat)
    bench_publish_callback(opts.count, opts.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
