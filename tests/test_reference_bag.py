"""bags/puma_butterfly_reference (scripts/make_reference_bag.sh: the first 5 s of the PUMA
butterfly run of the node suite, zstd-compressed) analysed by rnn-analyze equals rnn-sim."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAG = ROOT / "bags" / "puma_butterfly_reference"


def test_rnn_analyze_on_the_reference_bag_reproduces_rnn_sim(tmp_path: Path) -> None:
    from experiments.metrics import compute_metrics
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, run
    from test_suite_processes import comparable

    r = subprocess.run([str(Path(sys.executable).parent / "rnn-analyze"), str(BAG), "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300, check=False)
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
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["compression_mode"].lower() == "file" and info["compression_format"] == "zstd"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts["/rnn_controller/state"] == 5000 and counts["/joint_states"] == 5000
    assert sum((BAG / f).stat().st_size for f in info["relative_file_paths"]) < 4_000_000
