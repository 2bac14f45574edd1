"""A short fuzz campaign (benchmarks/fuzz.py): malformed samples on every topic the controller
and the plant subscribe to, into a running real-time suite.

Asserted: the controller never exits and never sends a command outside its torque limits,
non-finite or of the wrong length; the publishers never exit; once the fuzz stops the
controller tracks again. The plant is held to the same standard, except for one known
defect (a finite but absurd torque such as 1e308 is accepted by plant_sim and its
integration overflows: "simulation failed … expected finite values"), which turns the test
into an expected failure until it is fixed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

from fuzz import FUZZ_TOPICS, READY, print_report, run_fuzz

pytestmark = [pytest.mark.slow, pytest.mark.integration]


def _campaign(tmp_path: Path, topics: tuple[str, ...]) -> dict:
    res = run_fuzz(3000, tmp_path, seed=7, rate_hz=5000.0, topics=topics)
    print_report(res)
    assert res["sent"] == 3000
    assert res["bad_commands"] == [], res["bad_commands"][:5]
    for name in ("rnn_controller", "trajectory_publisher", "disturbance_injector"):
        assert res["alive"][name] is None, (name, res["alive"])
    assert res["logs"]["rnn_controller"]["exceptions"] == 0
    return res


def test_fuzz_the_controllers_inputs_and_it_tracks_again(tmp_path: Path) -> None:
    res = _campaign(tmp_path, ("/joint_states", "/reference", "/disturbance"))
    assert res["alive"]["plant_sim"] is None, res["alive"]
    assert res["recovery_s"] is not None, "no normal tracking within 20 s after the fuzz"


def test_fuzz_every_input_of_controller_and_plant(tmp_path: Path) -> None:
    res = _campaign(tmp_path, (*FUZZ_TOPICS, READY))
    assert res["alive"]["plant_sim"] is None, res["alive"]
