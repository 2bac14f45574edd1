"""End to end: real-time runs of the node suite (scripts/run_scenario.sh --realtime) are
recorded and analysed, with the real-time facts in metrics.json and timing.png.

Slow (two 3-s runs at 1 kHz, plus start-up and analysis): ``pytest -m slow``. Every DDS
participant stays on 127.0.0.1 on the test run's private domain (tests/conftest.py; the
script and its nodes inherit the environment).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent

#: Commanded θ̈ and τ stay inside the hard limits (the torque is clipped, θ̈ is the QP's).
BOUND_TOL = 1e-6


#: [s] bound on one run (start-up, 3 s at 1 kHz, shutdown, analysis): a hung run fails.
RUN_TIMEOUT = 300.0


def _logs(out: Path) -> str:
    """The last lines of every node's log, for the failure message."""
    return "\n".join(
        f"{f.name}: " + " | ".join(f.read_text(errors="replace").splitlines()[-3:])
        for f in sorted(out.glob("*.log"))
    )


def _run_scenario(scenario: str, out: Path) -> subprocess.CompletedProcess[str]:
    """``run_scenario.sh SCENARIO --realtime --duration 3`` in its own process group, which is
    stopped (SIGINT, then SIGKILL) if the run outlives :data:`RUN_TIMEOUT`: no node is left
    behind."""
    cmd = ["bash", str(ROOT / "scripts" / "run_scenario.sh"),
           str(ROOT / "scenarios" / f"{scenario}.yaml"), "--realtime", "--duration", "3",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ), start_new_session=True)  # fmt: skip
    try:
        stdout, stderr = proc.communicate(timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            stdout, stderr = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
        pytest.fail(f"run_scenario.sh did not end within {RUN_TIMEOUT:g} s; {_logs(out)}")
    with contextlib.suppress(ProcessLookupError):  # nodes the script left behind, if any
        os.killpg(proc.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["puma_butterfly", "planar_circle"])
def test_realtime_run_is_recorded_and_analysed(tmp_path: Path, scenario: str) -> None:
    out = tmp_path / scenario
    done = _run_scenario(scenario, out)
    assert done.returncode == 0, (done.stdout[-3000:], done.stderr[-3000:], _logs(out))
    metrics = json.loads((out / "metrics.json").read_text())
    rt = metrics["realtime"]
    assert metrics["steps"] == rt["states_acted_on"] > 0
    # Real-time stamps are on the wall clock; the series counts from the first state.
    assert rt["time_origin_ns"] > 10**15 and 0 < metrics["duration_s"] < 10.0
    assert rt["control_ticks"] == rt["states_acted_on"] + rt["ticks_without_fresh_state"]
    assert rt["repeated_stamps"] <= rt["ticks_without_fresh_state"]
    assert rt["joint_states_recorded"] > 0
    assert 0 <= rt["dropped_samples"] <= rt["joint_states_recorded"]
    assert rt["commands_recorded"] >= rt["control_ticks"]
    assert rt["periods"] is not None and 0 <= rt["late_periods"] <= rt["periods"]
    # Every command the controller sent with a record is inside the hard limits, the ticks
    # left out of the series included.
    assert metrics["max_violation"]["acceleration"] <= BOUND_TOL
    assert metrics["max_violation"]["torque"] <= BOUND_TOL
    assert rt["repeat_ticks_max_violation"]["acceleration"] <= BOUND_TOL
    assert rt["repeat_ticks_max_violation"]["torque"] <= BOUND_TOL
    assert (out / "timing.png").stat().st_size > 10_000
    assert "real-time:" in done.stdout
    # The bag says how it was made, and is chunk-readable by any MCAP reader.
    info = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())
    assert info["rosbag2_bagfile_information"]["ros_distro"] == "jazzy"
    print(f"{scenario}: {json.dumps({k: v for k, v in rt.items() if k != 'controller_timing'})}")
