"""Fuzz campaign: malformed samples on every topic the controller and the plant subscribe to,
sent over RTPS on 127.0.0.1 (tests/rtps_forge.py) into a running real-time suite (plant_sim
as the plant stand-in, rnn_controller, trajectory_publisher, disturbance_injector), while
their own good samples keep flowing.

    .venv/bin/python benchmarks/fuzz.py [--samples 100000] [--seed 1] [--out DIR]

Mutations of real samples of each topic (captured from the running suite): bit flips,
truncations, corrupted length fields (byte level, mostly refused by Cyclone's deserializer);
NaN, ±inf and 1e308 values, wrong joint counts, duplicate names, far-future and past stamps
(decoded, changed, re-serialized: valid CDR, absurd content). Prints a table per topic and
kind, the crashes, every controller command outside its limits / non-finite / of the wrong
length, the nodes' drop counters and log lines, and the time from the end of the fuzz to
normal tracking (|e| back under twice its pre-fuzz p99, at least 2 mm, and staying there for
0.5 s).
Needs the loopback DDS environment (``source scripts/dds_env.sh`` with a private domain).
"""

from __future__ import annotations

import argparse
import math
import os
import random
import re
import struct
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fault_suite import TOPICS, CommandMonitor, Suite, capture_raw, forgers  # noqa: E402
from rtps_forge import Forger  # noqa: E402

import ros2_runtime as rt  # noqa: E402
from node_suite import QOS_LATCHED, QOS_RELIABLE, wait_until  # noqa: E402

FUZZ_TOPICS = ("/joint_states", "/reference", "/disturbance", "/effort_controller/commands")
READY = "/sim/ready"
ABSURD = (math.nan, math.inf, -math.inf, 1e308, -1e308)
Mutator = Callable[[random.Random, bytes, Any], bytes]


# -- byte-level mutations of the serialized sample ---------------------------------------------
def bit_flips(r: random.Random, raw: bytes, _msg: Any) -> bytes:
    b = bytearray(raw)
    for _ in range(r.randint(1, 8)):
        i = r.randrange(4, len(b))
        b[i] ^= 1 << r.randrange(8)
    return bytes(b)


def truncation(r: random.Random, raw: bytes, _msg: Any) -> bytes:
    return raw[: r.randrange(0, len(raw))]


def length_field(r: random.Random, raw: bytes, _msg: Any) -> bytes:
    b = bytearray(raw)
    off = 4 + 4 * r.randrange((len(b) - 4) // 4)
    value = r.choice((0, 1, 0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, len(b), len(b) + 1, 1 << 20))
    struct.pack_into("<I", b, off, value)
    return bytes(b)


# -- value-level mutations: valid CDR, absurd content ------------------------------------------
def _stamp(msg: Any) -> Any:
    return msg.header.stamp if hasattr(msg, "header") else None


def absurd_values(r: random.Random, _raw: bytes, msg: Any) -> bytes:
    v = r.choice(ABSURD)
    if hasattr(msg, "position"):  # JointState
        field = r.choice(("position", "velocity", "effort"))
        vals = list(getattr(msg, field)) or [0.0] * 6
        vals[r.randrange(len(vals))] = v
        setattr(msg, field, vals)
    elif hasattr(msg, "points"):  # MultiDOFJointTrajectory
        pt = msg.points[0]
        target = r.choice(
            (pt.transforms[0].translation, pt.velocities[0].linear, pt.accelerations[0].linear)
        )
        setattr(target, r.choice("xyz"), v)
    elif hasattr(msg, "accel"):  # AccelStamped
        setattr(msg.accel.linear, r.choice("xyz"), v)
    elif hasattr(msg, "data") and not isinstance(msg.data, str):  # Float64MultiArray
        vals = list(msg.data)
        vals[r.randrange(len(vals))] = v
        msg.data = vals
    return msg.serialize()


def wrong_counts(r: random.Random, _raw: bytes, msg: Any) -> bytes:
    if hasattr(msg, "position"):
        n = r.choice((0, 1, 5, 7, 12))
        field = r.choice(("name", "position", "velocity"))
        vals = list(getattr(msg, field))
        setattr(msg, field, (vals * 3)[:n] if vals else [0.0] * n)
    elif hasattr(msg, "points"):
        if r.random() < 0.5:
            msg.points = []
        else:
            msg.points[0].transforms = []
    elif hasattr(msg, "data") and not isinstance(msg.data, str):
        msg.data = list(msg.data)[: r.choice((0, 1, 5))] + [0.0] * r.choice((0, 1, 6))
    else:
        return absurd_values(r, _raw, msg)
    return msg.serialize()


def duplicate_names(r: random.Random, _raw: bytes, msg: Any) -> bytes:
    if hasattr(msg, "name") and msg.name:
        names = list(msg.name)
        i, j = r.sample(range(len(names)), 2)
        names[i] = names[j]
        msg.name = names
    elif hasattr(msg, "joint_names"):
        msg.joint_names = ["tool", "tool"]
    else:
        return absurd_values(r, _raw, msg)
    return msg.serialize()


def stamps(r: random.Random, _raw: bytes, msg: Any) -> bytes:
    st = _stamp(msg)
    if st is None:
        return absurd_values(r, _raw, msg)
    now = time.time()
    st.sec = r.choice((int(now) + 10**6, 2**31 - 1, 0, -(2**31), int(now) - 3600))
    st.nanosec = r.choice((0, 999_999_999))
    return msg.serialize()


MUTATORS: dict[str, Mutator] = {
    "bit_flips": bit_flips,
    "truncation": truncation,
    "length_field": length_field,
    "nan_inf_1e308": absurd_values,
    "wrong_counts": wrong_counts,
    "duplicate_names": duplicate_names,
    "stamps": stamps,
}


def _state_error(node: Any, sink: list[tuple[float, float]]) -> Any:
    from rnn_controller.state_record import parse_state_record

    def on_state(m: Any) -> None:
        rec = parse_state_record([(d.label, d.size) for d in m.layout.dim], m.data)
        e = rec.get("e")
        if e is not None:
            sink.append((time.monotonic(), float(math.sqrt(sum(x * x for x in e)))))

    F = rt.get_message_type("std_msgs/msg/Float64MultiArray")
    return node.create_subscription(F, "/rnn_controller/state", on_state, QOS_RELIABLE(100))


def _last_diag(node: Any, store: dict[str, str]) -> Any:
    def on_diag(m: Any) -> None:
        for st in m.status:
            if "rnn_controller" in st.name:
                store.update({kv.key: kv.value for kv in st.values})

    return node.create_subscription(
        rt.get_message_type("diagnostic_msgs/msg/DiagnosticArray"),
        "/diagnostics",
        on_diag,
        QOS_RELIABLE(10),
    )


def run_fuzz(
    samples: int,
    out: Path,
    seed: int = 1,
    warmup: float = 40.0,
    recovery_timeout: float = 20.0,
    rate_hz: float = 20000.0,
    topics: tuple[str, ...] = (*FUZZ_TOPICS, READY),
) -> dict[str, Any]:
    """Run the campaign on ``topics``; a summary (counts per topic and kind, crashes, bad
    commands, recovery time [s], drop counters and log-line counts). ``rate_hz``: malformed
    samples per second at most; ``warmup`` / ``recovery_timeout`` [s]."""
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    suite = Suite(out, duration=600.0)
    result: dict[str, Any] = {}
    rt.init(["fuzz"], install_signal_handlers=False)
    try:
        node = rt.create_node("fuzz_injector")
        mon = CommandMonitor(node)
        errors: list[tuple[float, float]] = []
        diag: dict[str, str] = {}
        _state_error(node, errors)
        _last_diag(node, diag)
        if not wait_until(lambda: mon.count > 200 and mon.config is not None, [node], 90.0):
            raise SystemExit(f"suite did not start: {suite.alive()}")
        raw = capture_raw(node, FUZZ_TOPICS)
        mon.learning = False
        # The domain holds the four nodes and this process: the first 12 participant indices.
        fg = forgers(node, FUZZ_TOPICS, domain, participants=12)
        S: Any = rt.get_message_type("std_msgs/msg/String")
        fg[READY] = Forger(node, S, READY, domain, QOS_LATCHED.with_(depth=32), 12)
        ready_raw = S(data="/rnn_controller").serialize()
        for topic, f in fg.items():
            if not f.wait_matched(1, 10.0):
                raise SystemExit(f"forger not matched on {topic}")

        # Past the start transient: |e| under 2 mm for 1 s (or the warm-up timeout).
        def settled() -> bool:
            now = time.monotonic()
            last = [e for t, e in errors if t > now - 1.0]
            return bool(last) and errors[0][0] < now - 1.0 and max(last) < 2e-3

        wait_until(settled, [node], warmup)
        t_pre = time.monotonic()
        base = sorted(e for t, e in errors if t > t_pre - 1.0)
        baseline = base[int(0.99 * (len(base) - 1))] if base else math.nan

        r = random.Random(seed)
        types: dict[str, Any] = {t: rt.get_message_type(TOPICS[t][0]) for t in FUZZ_TOPICS}
        counts: dict[tuple[str, str], int] = {}
        t0 = time.monotonic()
        for i in range(samples):
            topic = topics[i % len(topics)]
            kind = r.choice(list(MUTATORS))
            src = ready_raw if topic == READY else raw[topic]
            msg = S.deserialize(src) if topic == READY else types[topic].deserialize(src)
            try:
                data = MUTATORS[kind](r, src, msg)
            except Exception:  # a value the serializer refuses: send bytes
                data = bit_flips(r, src, msg)
            fg[topic].send(data)
            counts[(topic, kind)] = counts.get((topic, kind), 0) + 1
            if i % 64 == 63:
                rt.spin_once([node], timeout_sec=0)
                lag = (i + 1) / rate_hz - (time.monotonic() - t0)
                if lag > 0:
                    time.sleep(lag)
        t_end = time.monotonic()
        # Time to normal tracking: |e| under max(2 × baseline, 2 mm) for 0.5 s without a break.
        # 2 mm is the bar the run had to meet before the fuzz (settled); the factor 2 because the
        # p99 of a one-second window of real-time tracking varies about that much from window to
        # window when other jobs load the machine (a loaded run stayed above the bare p99 of the
        # second before the fuzz, 1.9 mm, for 20 s; losing the path is cm to m).
        level = max(2.0 * baseline, 2e-3) if math.isfinite(baseline) else 2e-3

        def recovered() -> float | None:
            post = [(t, e) for t, e in errors if t >= t_end]
            start = None
            for t, e in post:
                if e > level or not math.isfinite(e):
                    start = None
                elif start is None:
                    start = t
                if start is not None and t - start >= 0.5:
                    return start - t_end
            return None

        wait_until(lambda: recovered() is not None, [node], recovery_timeout)
        wait_until(lambda: False, [node], 1.2)  # one more /diagnostics
        result = {
            "sent": sum(counts.values()),
            "counts": counts,
            "fuzz_s": t_end - t0,
            "alive": suite.alive(),
            "bad_commands": list(mon.bad),
            "commands": mon.count,
            "baseline_e": baseline,
            "level_e": level,
            "recovery_s": recovered(),
            "max_e_during": max((e for t, e in errors if t0 <= t <= t_end), default=math.nan),
            "diag": dict(diag),
        }
    finally:
        rt.shutdown()
        result["exit_codes"] = suite.stop()
        result["logs"] = {n: _log_counts(suite.log(n)) for n in suite.logs}
    return result


def _log_counts(text: str) -> dict[str, int]:
    return {
        "dds_deserialization_failed": len(re.findall(r"deserialization \S+ failed", text)),
        "dds_malformed_packet": text.count("malformed packet"),
        "node_dropped": len(re.findall(r"dropped|ignored", text)),
        "exceptions": text.count("Traceback") + text.count("exception in"),
    }


def print_report(res: dict[str, Any]) -> None:
    topics = sorted({t for t, _ in res["counts"]})
    kinds = list(MUTATORS)
    w = max(len(t) for t in topics)
    print(f"{'topic':{w}s} " + " ".join(f"{k:>15s}" for k in kinds) + f" {'total':>8s}")
    for t in topics:
        row = [res["counts"].get((t, k), 0) for k in kinds]
        print(f"{t:{w}s} " + " ".join(f"{c:15d}" for c in row) + f" {sum(row):8d}")
    crashes = sum(1 for v in res["alive"].values() if v is not None)
    print(
        f"\nsent {res['sent']} malformed samples in {res['fuzz_s']:.1f} s "
        f"({res['sent'] / max(res['fuzz_s'], 1e-9):.0f}/s)"
    )
    print(f"crashes (nodes that exited during the fuzz): {crashes} {res['alive']}")
    print(
        f"controller commands checked: {res['commands']}; outside limits / non-finite / wrong "
        f"length: {len(res['bad_commands'])} {res['bad_commands'][:3]}"
    )
    print(f"|e| p99 before: {res['baseline_e']:.3g} m; max during: {res['max_e_during']:.3g} m")
    rec = res["recovery_s"]
    print(
        "time to normal tracking after the fuzz: "
        + (f"{rec:.3f} s" if rec is not None else "not within the timeout")
        + f" (|e| <= {res['level_e']:.3g} m for 0.5 s)"
    )
    keys = [
        k
        for k in res["diag"]
        if k.startswith(("dropped", "implausible", "stale", "safe", "rejected", "malformed"))
    ]
    print("controller /diagnostics: " + ", ".join(f"{k}={res['diag'][k]}" for k in keys))
    print("log lines per node:")
    for n, c in res["logs"].items():
        print(f"  {n:22s} " + ", ".join(f"{k} {v}" for k, v in c.items()))
    print(f"exit codes after the stop: {res['exit_codes']}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rate", type=float, default=20000.0, help="malformed samples per second")
    ap.add_argument("--out", type=Path, default=None, help="node logs (default: a temp folder)")
    ap.add_argument(
        "--topics",
        default=",".join((*FUZZ_TOPICS, READY)),
        help="comma-separated topics to fuzz (default: all of them)",
    )
    args = ap.parse_args()
    topics = tuple(t for t in args.topics.split(",") if t)
    unknown = [t for t in topics if t not in (*FUZZ_TOPICS, READY)]
    if args.samples < 1 or unknown or not topics:
        why = f"unknown topics {unknown}" if unknown else "--samples must be ≥ 1"
        print(f"fuzz.py: error: {why}; topics: {', '.join((*FUZZ_TOPICS, READY))}", file=sys.stderr)
        return 2
    out = args.out or Path(tempfile.mkdtemp(prefix="fuzz_"))
    out.mkdir(parents=True, exist_ok=True)
    res = run_fuzz(args.samples, out, args.seed, rate_hz=args.rate, topics=topics)
    print_report(res)
    print(f"node logs: {out}")
    bad = res["bad_commands"] or any(v is not None for v in res["alive"].values())
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
