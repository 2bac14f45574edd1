"""Runtime benchmark: JointState round trip between two processes (median, p99), publish
cost per message, and the runtime's overhead over raw Cyclone DDS calls on the same messages,
all measured in one run.

    .venv/bin/python benchmarks/bench_runtime.py [--count 3000] [--rate 1000] [--joints 7]

Every participant is bound to 127.0.0.1 on a random private ROS_DOMAIN_ID (set below,
before cyclonedds is imported), like the tests.
"""

import argparse
import os
import random
import statistics
import subprocess
import sys
import time

from ros2_runtime.dds.config import LOOPBACK_XML  # a constant; importing it starts no DDS

os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 101)))
os.environ["CYCLONEDDS_URI"] = LOOPBACK_XML
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["RNN_ROS_BACKEND"] = "dds"

from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import ros2_runtime as rt
from ros2_runtime.dds.qos import reader_qos, writer_qos
from ros2_runtime.msgs import JointState

QOS = rt.qos_profile_default  # reliable, keep last 10: what a controller's topics use
PING, PONG = "/bench_ping", "/bench_pong"
RAW_PING, RAW_PONG = "/bench_raw_ping", "/bench_raw_pong"


def joint_state(n: int, i: int) -> JointState:
    return JointState(
        name=[f"joint_{k}" for k in range(n)],
        position=[0.1 * k + i for k in range(n)],
        velocity=[0.01 * k for k in range(n)],
        effort=[1.0 * k for k in range(n)],
    )


# -- echo processes --------------------------------------------------------------------
def echo_runtime() -> None:
    rt.init(sys.argv[:1])
    node = rt.create_node("bench_echo")
    pub = node.create_publisher(JointState, PONG, QOS)
    node.create_subscription(JointState, PING, pub.publish, QOS)
    print("READY", flush=True)
    rt.spin(node)
    rt.shutdown()


def _raw_endpoints(dp: DomainParticipant, write: str, read: str):
    qw = writer_qos(QOS)
    qr = reader_qos(QOS)
    writer = DataWriter(dp, Topic(dp, "rt" + write, JointState), qw)
    reader = DataReader(dp, Topic(dp, "rt" + read, JointState), qr)
    ws = WaitSet(dp)
    ws.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
    return writer, reader, ws


def echo_raw() -> None:
    import signal

    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    writer, reader, ws = _raw_endpoints(dp, RAW_PONG, RAW_PING)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    print("READY", flush=True)
    while not stop:
        ws.wait(duration(milliseconds=100))
        for s in reader.take(N=64):
            if hasattr(s, "position"):
                writer.write(s)


# -- measurements ----------------------------------------------------------------------
def _pctl(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def _start_echo(kind: str) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, __file__, "--echo", kind], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "READY"
    return proc


BUSY_WAIT = False


def _pace(t_next: float, period: float) -> float:
    """Wait for the next 1/rate slot: sleep most of it (as a timer-driven node does) and spin
    the last 0.2 ms; with --busy-wait spin the whole slot (keeps the CPU out of idle states)."""
    left = t_next - time.perf_counter()
    if not BUSY_WAIT and left > 0.0003:
        time.sleep(left - 0.0002)
    while time.perf_counter() < t_next:
        pass
    return t_next + period


class RuntimePinger:
    """Ping through the runtime: Publisher.publish, executor.spin_once, subscription callback."""

    def __init__(self, joints: int) -> None:
        self.node = rt.create_node("bench_ping")
        self.pub = self.node.create_publisher(JointState, PING, QOS)
        self.got: list[JointState] = []
        self.sub = self.node.create_subscription(JointState, PONG, self.got.append, QOS)
        self.ex = rt.create_executor([self.node])
        self.msg = joint_state(joints, 0)

    def ready(self) -> bool:
        return self.pub.get_subscription_count() > 0 and self.sub.get_publisher_count() > 0

    def ping(self) -> float:
        n0 = len(self.got)
        t0 = time.perf_counter()
        self.pub.publish(self.msg)
        while len(self.got) == n0:
            self.ex.spin_once(1.0)
        return time.perf_counter() - t0


class RawPinger:
    """The same with raw cyclonedds calls: DataWriter.write, WaitSet.wait, DataReader.take."""

    def __init__(self, joints: int, dp: DomainParticipant) -> None:
        self.writer, self.reader, self.ws = _raw_endpoints(dp, RAW_PING, RAW_PONG)
        self.msg = joint_state(joints, 0)

    def ready(self) -> bool:
        return bool(self.writer.get_publication_matched_status().current_count
                    and self.reader.get_subscription_matched_status().current_count)  # fmt: skip

    def ping(self) -> float:
        t0 = time.perf_counter()
        self.writer.write(self.msg)
        while True:
            self.ws.wait(duration(seconds=1))
            if [s for s in self.reader.take(N=64) if hasattr(s, "position")]:
                return time.perf_counter() - t0


def round_trips(count: int, period: float, joints: int, block: int = 250) -> tuple[list, list]:
    """Round trips [s] of both paths, alternating blocks of ``block`` pings so that both see
    the same machine noise; 100 warm-up pings each are dropped."""
    echoes = [_start_echo("runtime"), _start_echo("raw")]
    try:
        runtime_pinger = RuntimePinger(joints)
        # the raw path uses the same participant, with cyclonedds calls only
        pingers = [runtime_pinger, RawPinger(joints, runtime_pinger.node.context.participant)]
        deadline = time.monotonic() + 20
        while not all(p.ready() for p in pingers):
            assert time.monotonic() < deadline, "echo processes did not match"
            time.sleep(0.01)
        time.sleep(0.2)
        results: tuple[list, list] = ([], [])
        for p in pingers:
            for _ in range(100):
                p.ping()
        t_next = time.perf_counter()
        while len(results[1]) < count:
            for k, p in enumerate(pingers):
                for _ in range(block):
                    t_next = _pace(t_next, period)
                    results[k].append(p.ping())
        pingers[0].node.destroy_node()
        return results
    finally:
        for e in echoes:
            e.terminate()
            e.wait()


def publish_cost(n: int, joints: int) -> tuple[float, float]:
    """Seconds per publish: runtime Publisher.publish vs raw DataWriter.write, no reader."""
    node = rt.create_node("bench_cost")
    qos = rt.qos_profile_sensor_data
    pub = node.create_publisher(JointState, "/bench_cost_rt", qos)
    dp = node.context.participant
    raw = DataWriter(dp, Topic(dp, "rt/bench_cost_raw", JointState), writer_qos(qos))
    msg = joint_state(joints, 0)
    best_rt = best_raw = float("inf")
    for _ in range(5):  # interleaved repeats; the best of each is the least disturbed
        t0 = time.perf_counter()
        for _ in range(n):
            pub.publish(msg)
        best_rt = min(best_rt, (time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        for _ in range(n):
            raw.write(msg)
        best_raw = min(best_raw, (time.perf_counter() - t0) / n)
    node.destroy_node()
    return best_rt, best_raw


def timer_jitter(seconds: float, rate: float) -> list[float]:
    """Periods [s] between calls of a runtime timer at ``rate`` [Hz] on the wall clock."""
    node = rt.create_node("bench_timer")
    stamps: list[float] = []
    node.create_timer(1.0 / rate, lambda: stamps.append(time.perf_counter()))
    n = int(seconds * rate)
    rt.spin_until(lambda: len(stamps) > n, node, timeout_sec=seconds * 5)
    node.destroy_node()
    return [b - a for a, b in zip(stamps, stamps[1:])]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--echo", choices=["runtime", "raw"])
    ap.add_argument("--count", type=int, default=3000)
    ap.add_argument("--rate", type=float, default=1000.0, help="ping rate [Hz]")
    ap.add_argument("--joints", type=int, default=7)
    ap.add_argument("--busy-wait", action="store_true", help="spin between pings")
    opts = ap.parse_args()
    global BUSY_WAIT
    BUSY_WAIT = opts.busy_wait
    if opts.echo == "runtime":
        echo_runtime()
        return 0
    if opts.echo == "raw":
        echo_raw()
        return 0
    rt.init(sys.argv[:1], install_signal_handlers=False)
    period = 1.0 / opts.rate
    us = 1e6
    print(f"# JointState with {opts.joints} joints, {opts.count} round trips at {opts.rate:g} Hz, "
          f"QoS default (reliable, keep last 10), loopback, {os.cpu_count()} CPUs, "
          f"{'busy-wait' if BUSY_WAIT else 'sleep'} between pings")  # fmt: skip
    r_rt, r_raw = round_trips(opts.count, period, opts.joints)
    c_rt, c_raw = publish_cost(20000, opts.joints)
    periods = timer_jitter(3.0, opts.rate)
    rows = [
        ("round trip median [us]", statistics.median(r_rt) * us, statistics.median(r_raw) * us),
        ("round trip p99 [us]", _pctl(r_rt, 0.99) * us, _pctl(r_raw, 0.99) * us),
        ("round trip max [us]", max(r_rt) * us, max(r_raw) * us),
        ("publish cost [us/msg]", c_rt * us, c_raw * us),
    ]
    print(f"{'metric':28s} {'runtime':>10s} {'raw cyclonedds':>15s} {'ratio':>7s}")
    for name, a, b in rows:
        print(f"{name:28s} {a:10.1f} {b:15.1f} {a / b:7.2f}")
    print(f"timer at {opts.rate:g} Hz, {len(periods)} periods [us]: median "
          f"{statistics.median(periods) * us:.1f}, p1 {_pctl(periods, 0.01) * us:.1f}, "
          f"p99 {_pctl(periods, 0.99) * us:.1f}, max {max(periods) * us:.1f}")  # fmt: skip
    rt.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
