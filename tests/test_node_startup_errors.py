"""A node that cannot start says why in one line on stderr and exits 2 (no traceback)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


@pytest.mark.parametrize(
    ("exe", "args", "match"),
    [
        ("rnn_controller", ["-p", "robot:=ur3"], "unknown robot 'ur3'"),
        ("rnn_controller", ["-p", "robot:=puma560", "-p", "tip_frame:=gripper"], "gripper"),
        (
            "plant_sim",
            ["-p", "robot_description_file:=no/such/arm.urdf", "-p", "tip_frame:=tool"],
            "arm.urdf",
        ),
        ("rnn_controller", ["-p", "robot:=puma560", "-p", "joints:=[joint1,joint9]"], "joint9"),
        (
            "plant_sim",
            ["-p", "robot:=puma560", "-p", "initial_position:=[0.0,0.0]"],
            "initial_position: expected 6 values",
        ),
        (
            "plant_sim",
            ["-p", "robot:=puma560", "-p", "integrator:=midpoint"],
            "parameter 'integrator' must be one of ['rk4', 'euler'], got 'midpoint'",
        ),
        ("rnn_controller", ["-p", "robot:=puma560", "-p", "alpha:=-1.0"], "parameter 'alpha'"),
        ("rnn_controller", ["-p", "alpha:=fast"], "alpha"),
        (
            "trajectory_publisher",
            ["-p", "path:=spiral"],
            "parameter 'path' must be one of ['butterfly', 'triangle', 'circle', 'sampled'], "
            "got 'spiral'",
        ),
        (
            "disturbance_injector",
            ["-p", "kind:=storm"],
            "parameter 'kind' must be one of ['none', ",
        ),
        ("rnn_controller", ["--params-file", "no/such/scenario.yaml"], "scenario.yaml"),
    ],
)
def test_start_up_errors_are_one_clear_line(exe: str, args: list[str], match: str) -> None:
    r = subprocess.run(
        [str(BIN / exe), "--ros-args", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        check=False,
    )
    assert r.returncode == 2, r.stderr
    err = [ln for ln in r.stderr.splitlines() if ln.strip() and "[INFO]" not in ln]
    assert len(err) == 1, r.stderr
    assert err[0].startswith(f"{exe}: error: ") and match in err[0], err[0]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("argv", "stray"),
    [
        (["-p", "kind:=sine", "--ros-args", "-p", "match_timeout:=0.5"], "-p kind:=sine"),
        (["--ros-args", "-p", "match_timeout:=0.5", "--", "fast"], "fast"),
    ],
)
def test_arguments_outside_ros_args_are_named_not_ignored_silently(
    argv: list[str], stray: str
) -> None:
    """ROS 2 ignores what is not a ROS argument; a ``-p`` without ``--ros-args`` in front then
    sets nothing. The node says so in one warning line (and still runs: here it stops at its
    match time-out, nobody listening)."""
    r = subprocess.run(
        [str(BIN / "disturbance_injector"), *argv],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        check=False,
    )
    warn = [ln for ln in r.stderr.splitlines() if "[WARN]" in ln and "not ROS arguments" in ln]
    assert len(warn) == 1, r.stderr
    assert repr(stray) in warn[0]
    assert ("--ros-args before it" in warn[0]) == stray.startswith("-p"), warn[0]
    assert r.returncode == 2 and "not matched within 0.5 s" in r.stderr
