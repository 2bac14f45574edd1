"""A peer process for the two-process tests: ``python peer.py ROLE [options]``.

Roles:
  pub   publish --count JointState messages (position[0] = index) on --topic with --profile,
        after waiting for --wait-subs subscribers; then wait for acks and linger until stdin
        closes (so transient-local samples stay available).
  sub   receive until --count messages arrived or --timeout [s]; print the count.
  clock publish rosgraph_msgs/Clock values read from stdin (one integer [ns] per line).

Prints READY when its endpoints exist and DONE n when finished.
"""

import argparse
import sys
import time

import ros2_runtime as rt
from ros2_runtime.msgs import Clock, JointState, Time

PROFILES = {
    "default": rt.qos_profile_default,
    "sensor_data": rt.qos_profile_sensor_data,
    "system_default": rt.qos_profile_system_default,
    "transient_local": rt.qos_profile_transient_local,
    "clock": rt.qos_profile_clock,
}


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("role", choices=["pub", "sub", "clock"])
    ap.add_argument("--topic", default="/test_topic")
    ap.add_argument("--profile", default="default", choices=sorted(PROFILES))
    ap.add_argument("--depth", type=int, default=0)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--wait-subs", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--linger", action="store_true")
    ap.add_argument(
        "--keep-all", action="store_true", help="writer history KEEP_ALL (no overwrite before ack)"
    )
    opts, rest = ap.parse_known_args()
    qos = PROFILES[opts.profile]
    if opts.depth:
        qos = qos.with_(depth=opts.depth)
    if opts.keep_all:
        qos = qos.with_(history=rt.HistoryPolicy.KEEP_ALL)
    rt.init(sys.argv[:1] + rest)
    node = rt.create_node(f"peer_{opts.role}", args=sys.argv[:1] + rest)
    try:
        if opts.role == "pub":
            pub = node.create_publisher(JointState, opts.topic, qos)
            _say("READY")
            if opts.wait_subs and not pub.wait_for_subscribers(opts.wait_subs, opts.timeout):
                _say("NO_SUBSCRIBER")
                return 2
            for i in range(opts.count):
                pub.publish(JointState(name=["j"], position=[float(i)]))
            pub.wait_for_acknowledgments(opts.timeout)
            _say(f"DONE {opts.count}")
            if opts.linger:
                sys.stdin.read()
        elif opts.role == "sub":
            got: list[float] = []
            sub = node.create_subscription(
                JointState, opts.topic, lambda m: got.append(m.position[0]), qos
            )
            _say("READY")
            sub.wait_for_publishers(1, opts.timeout)
            rt.spin_until(lambda: len(got) >= opts.count, node, opts.timeout)
            _say(f"DONE {len(got)}")
        else:
            pub = node.create_publisher(Clock, "/clock", rt.qos_profile_default.with_(depth=1))
            _say("READY")
            for line in sys.stdin:
                ns = int(line)
                pub.publish(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))
                _say(f"SENT {ns}")
            time.sleep(0)
    finally:
        rt.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
