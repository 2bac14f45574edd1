"""The node suite as separate processes (scripts/run_scenario.sh: one process per node over DDS
on loopback, lock-step, bag recorded, then rnn-analyze) against the in-process simulator."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml

# Full-length scenarios as separate processes (about a minute each).
pytestmark = [pytest.mark.slow, pytest.mark.integration]

ROOT = Path(__file__).resolve().parent.parent

# Keys whose values are wall-clock measurements of the machine, not results of the run.
TIMING = {"solve_time_us_median", "solve_time_us_p99"}


def comparable(m: dict) -> dict:
    out = {k: v for k, v in m.items() if k != "solver"}
    out["solver"] = {k: v for k, v in m["solver"].items() if k not in TIMING}
    return out


def sim_metrics(name: str) -> dict:
    from experiments.metrics import compute_metrics
    from experiments.sim import run_scenario

    return compute_metrics(run_scenario(ROOT / "scenarios" / f"{name}.yaml"))


@pytest.mark.parametrize("name", ["puma_butterfly", "puma_triangle_constant", "planar_circle"])
def test_four_process_lockstep_run_gives_rnn_sims_metrics(tmp_path: Path, name: str) -> None:
    out = tmp_path / name
    r = subprocess.run(
        [
            "bash",
            str(ROOT / "scripts" / "run_scenario.sh"),
            str(ROOT / "scenarios" / f"{name}.yaml"),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ),
        check=False,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    live = json.loads((out / "metrics.json").read_text())
    ref = sim_metrics(name)
    # Same code on the same integer-ns instants and doubles carried intact: equal, not close.
    assert comparable(live) == comparable(ref)

    # The bag: every message published on the reliable topics is in it, readable by rosbags
    # and by the mcap library, with the Jazzy metadata.
    from mcap.reader import make_reader

    from experiments.bag import bag_summary

    steps = ref["steps"]
    topics = bag_summary(out / "bag")["topics"]
    # A recorder descheduled long enough on a loaded machine can lose samples of the KEEP_LAST
    # 10 topics (msgs_conventions.md, "Loss: counted, never silent"): then every loss on a
    # stamped topic must be counted, exactly (a lock-step stamp grid).
    info = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())
    custom = info["rosbag2_bagfile_information"]["custom_data"]
    lost = json.loads(custom["bag_recorder.missing_messages"])
    assert topics["/joint_states"]["count"] + lost["/joint_states"] == steps, lost
    assert topics["/rnn_controller/state"]["count"] == steps
    if any(lost.values()):  # no stamp to count by: at most what was sent
        print(f"the recorder counted lost messages: {lost}")
        assert topics["/effort_controller/commands"]["count"] <= steps
    else:
        assert topics["/effort_controller/commands"]["count"] == steps
    assert topics["/rnn_controller/config"]["count"] == 1
    # Lock-step feeds (msgs_conventions.md): /clock every 10 ms of sim time (and at a step the
    # plant waited 0.2 s for), /reference one horizon per 10 ms whose knots hold every
    # instant's sample, ω one sample per instant, each sent up to 20 ms ahead of /clock.
    got = decoded(out / "bag", ["/clock", "/reference", "/disturbance", "/joint_states"])
    if not lost["/joint_states"]:
        assert sorted(stamp_of(m) for m in got["/joint_states"]) == [k * DT for k in range(steps)]
    clock = {m.clock.sec * 10**9 + m.clock.nanosec for m in got["/clock"]}
    grid = set(range(0, steps * DT, 10 * DT))
    assert len(clock - grid) <= 5 and grid - clock == set(), sorted(clock - grid)[:5]
    assert len(clock) + lost["/clock"] >= len(grid)
    knots = set()
    for m in got["/reference"]:
        assert len(m.points) == 21
        knots.update(stamp_of(m) + ns(p.time_from_start) for p in m.points)
    assert set(range(0, steps * DT, DT)) <= knots
    w = sorted(stamp_of(m) for m in got["/disturbance"])  # (split files: any order)
    if not lost["/disturbance"]:
        assert w[:steps] == [k * DT for k in range(steps)] and len(w) <= steps + 40
    n = 0
    for f in sorted((out / "bag").glob("*.mcap")):
        with f.open("rb") as fh:
            reader = make_reader(fh)
            assert reader.get_header().profile == "ros2"
            n += sum(1 for _ in reader.iter_messages(topics=["/rnn_controller/state"]))
    assert n == steps


DT = 1_000_000  # the scenarios' step [ns]


def ns(t) -> int:  # builtin_interfaces/Time or Duration
    return t.sec * 10**9 + t.nanosec


def stamp_of(msg) -> int:
    return ns(msg.header.stamp)


def bag_files(bag: Path) -> list[Path]:
    """The bag's files in the order they were written (bag_0, bag_1, …, bag_10, …)."""
    return sorted(bag.glob("*.mcap"), key=lambda f: int(f.stem.rsplit("_", 1)[1]))


def decoded(bag: Path, topics: list[str]) -> dict[str, list]:
    """The messages of ``topics`` as mcap_ros2's decoder (no code of the project) reads them."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    got: dict[str, list] = {t: [] for t in topics}
    for f in bag_files(bag):
        with f.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _s, channel, _m, msg in reader.iter_decoded_messages(topics=topics):
                got[channel.topic].append(msg)
    return got


def run_scenario(out: Path, name: str, *extra: str) -> None:
    r = subprocess.run(
        ["bash", str(ROOT / "scripts" / "run_scenario.sh"),
         str(ROOT / "scenarios" / f"{name}.yaml"), "--out", str(out), *extra],
        capture_output=True, text=True, timeout=600, env=dict(os.environ), check=False,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]


def bag_payloads(bag: Path, topics: list[str]) -> dict[str, list[bytes]]:
    """The serialised messages of ``topics``, in the order the recorder wrote them."""
    from mcap.reader import make_reader

    got: dict[str, list[bytes]] = {t: [] for t in topics}
    for f in bag_files(bag):
        with f.open("rb") as fh:
            for _schema, channel, message in make_reader(fh).iter_messages(topics=topics):
                got[channel.topic].append(bytes(message.data))
    return got


def test_composed_run_equals_the_separate_process_run(tmp_path: Path) -> None:
    """--composed (the four nodes in one process, intra-process delivery, the recorder in its
    own process): the same metrics and, message for message, the same bag."""
    name, duration = "puma_butterfly", "1.5"
    run_scenario(tmp_path / "apart", name, "--duration", duration)
    run_scenario(tmp_path / "composed", name, "--duration", duration, "--composed")
    apart, composed = (
        json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("apart", "composed")
    )
    assert apart["steps"] == 1500
    assert comparable(composed) == comparable(apart)
    assert (tmp_path / "composed" / "composed.log").is_file()
    assert not (tmp_path / "composed" / "plant_sim.log").exists()
    # Topics whose contents are results of the run (the controller's state records also carry
    # its compute times, and the diagnostics wall-clock stamps: those are counted only).
    exact = ["/joint_states", "/effort_controller/commands"]
    feeds = ["/reference", "/disturbance", "/clock"]
    a, c = (bag_payloads(tmp_path / d / "bag", exact + feeds) for d in ("apart", "composed"))
    for topic in exact:
        assert len(c[topic]) == len(a[topic]) > 0, topic
        assert c[topic] == a[topic], topic

    # The feeds run ahead of /clock, which a plant that waited 0.2 s for a step also sends at
    # that step: the runs agree on every message both sent (the 10 ms /clock grid, the samples
    # up to the shorter run's last), and each sent at least the whole run's.
    def on_grid(raws: list[bytes]) -> list[bytes]:  # /clock: CDR header, then sec, nanosec
        return [r for r in raws if int.from_bytes(r[8:12], "little") % (10 * DT) == 0]

    a["/clock"], c["/clock"] = on_grid(a["/clock"]), on_grid(c["/clock"])
    for topic in feeds:
        n = min(len(c[topic]), len(a[topic]))
        assert n >= {"/reference": 150, "/disturbance": 1500, "/clock": 150}[topic], topic
        assert c[topic][:n] == a[topic][:n], topic
    counted = ["/rnn_controller/state", "/rnn_controller/config"]
    a, c = (bag_payloads(tmp_path / d / "bag", counted) for d in ("apart", "composed"))
    assert [len(c[t]) for t in counted] == [len(a[t]) for t in counted] == [1500, 1]
