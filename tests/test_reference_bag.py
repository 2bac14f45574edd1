"""bags/puma_butterfly_reference (scripts/make_reference_bag.sh: the first 5 s of the PUMA
butterfly run of the node suite, MCAP with zstd chunk compression) analysed by rnn-analyze
equals rnn-sim; any MCAP reader opens it, and mcap_ros2's decoder agrees with rosbags'."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAG = ROOT / "bags" / "puma_butterfly_reference"


def test_rnn_analyze_on_the_reference_bag_reproduces_rnn_sim(tmp_path: Path) -> None:
    from test_suite_processes import comparable

    from experiments.metrics import compute_metrics
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, run

    r = subprocess.run(
        [str(Path(sys.executable).parent / "rnn-analyze"), str(BAG), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    from_bag = json.loads((tmp_path / "metrics.json").read_text())
    sc = load_scenario(ROOT / "scenarios" / "puma_butterfly.yaml")
    sc = dataclasses.replace(sc, common={**sc.common, "duration": 5.0})
    ref = compute_metrics(run(build_setup(sc)))
    assert from_bag["steps"] == 5000
    assert comparable(from_bag) == comparable(ref)
    assert (tmp_path / "overview.png").stat().st_size > 10_000


def test_reference_bag_metadata_is_rosbag2_jazzy() -> None:
    import yaml

    info = yaml.safe_load((BAG / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (
        info["version"] == 9
        and info["storage_identifier"] == "mcap"
        and info["ros_distro"] == "jazzy"
    )
    # Chunk compression lives inside the MCAP file: rosbag2's own compression fields stay empty.
    assert (info["compression_mode"], info["compression_format"]) == ("", "")
    assert all(f.endswith(".mcap") for f in info["relative_file_paths"])
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert counts["/rnn_controller/state"] == 5000 and counts["/joint_states"] == 5000
    assert sum((BAG / f).stat().st_size for f in info["relative_file_paths"]) < 4_000_000


def test_reference_bag_opens_in_plain_mcap_with_zstd_chunks() -> None:
    """No rosbag2, no rosbags: PyPI mcap's reader, every chunk zstd, channels as rosbag2
    writes them (offered_qos_profiles, topic_type_hash)."""
    import yaml
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    info = yaml.safe_load((BAG / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    total = 0
    for name in info["relative_file_paths"]:
        with (BAG / name).open("rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            assert summary is not None
            assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
            for channel in summary.channels.values():
                schema = summary.schemas[channel.schema_id]
                assert channel.metadata["topic_type_hash"] == ts.hash_rihs01(schema.name)
                assert "offered_qos_profiles" in channel.metadata
            total += sum(1 for _ in reader.iter_messages())
    assert total == info["message_count"]


def test_every_reference_bag_message_decodes_alike_in_mcap_ros2_and_rosbags() -> None:
    import yaml
    from test_recorder import decode_every_message_both_ways

    info = yaml.safe_load((BAG / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = [BAG / name for name in info["relative_file_paths"]]
    messages, leaves = decode_every_message_both_ways(files)
    assert messages == info["message_count"] and leaves > 20 * messages


def test_reference_bag_is_a_lockstep_run() -> None:
    from experiments.bag import read_bag_run

    run = read_bag_run(BAG)
    assert run.mode == "lockstep" and run.ts.meta["lockstep"] is True and run.realtime is None
    assert run.recording["missing_instants"] == 0 and run.recording["restarts"] == 0
