"""Two robots on one domain: run_scenario.sh --namespace puts a whole suite (nodes, start-up
handshake, bag, analysis) under a namespace; two suites at the same time do not cross."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RUNS = {"/left": "puma_butterfly", "/right": "puma_triangle_constant"}
DURATION = 0.5

TIMING = {"solve_time_us_median", "solve_time_us_p99"}


def comparable(m: dict) -> dict:
    out = {k: v for k, v in m.items() if k != "solver"}
    out["solver"] = {k: v for k, v in m["solver"].items() if k not in TIMING}
    return out


def sim_metrics(name: str) -> dict:
    from experiments.metrics import compute_metrics
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, run

    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    sc = dataclasses.replace(sc, common={**sc.common, "duration": DURATION})
    return compute_metrics(run(build_setup(sc)))


@pytest.mark.slow
@pytest.mark.integration
def test_two_namespaced_suites_on_one_domain_each_give_their_own_rnn_sim_metrics(
    tmp_path: Path,
) -> None:
    procs = {}
    env = dict(os.environ)  # one ROS_DOMAIN_ID for both (tests/conftest.py pins it)
    for ns, name in RUNS.items():
        procs[ns] = subprocess.Popen(
            [
                "bash",
                str(ROOT / "scripts" / "run_scenario.sh"),
                str(ROOT / "scenarios" / f"{name}.yaml"),
                "--out",
                str(tmp_path / ns.strip("/")),
                "--duration",
                str(DURATION),
                "--namespace",
                ns,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
    outs = {}
    for ns, p in procs.items():
        try:
            outs[ns] = p.communicate(timeout=600)[0]
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
    for ns, p in procs.items():
        assert p.returncode == 0, outs[ns][-3000:]
    from experiments.bag import bag_summary

    for ns, name in RUNS.items():
        out = tmp_path / ns.strip("/")
        live = json.loads((out / "metrics.json").read_text())
        # Any message of the other suite on this one's topics would change these numbers.
        assert comparable(live) == comparable(sim_metrics(name))
        topics = bag_summary(out / "bag")["topics"]
        other = next(n for n in RUNS if n != ns)
        assert f"{ns}/joint_states" in topics and f"{ns}/rnn_controller/state" in topics
        assert not any(t.startswith(other) for t in topics)
        assert "/joint_states" not in topics
