"""Lock-step runs whose controller or trajectory publisher dies or hangs, seen from outside.

- The nodes as processes: ``kill -9`` the controller (or the trajectory publisher) mid-run; the
  plant stops after its ``command_timeout`` with exit code 1 and one error line naming the
  silent topic, the node that published it and that it is gone from the graph (or, for the
  trajectory publisher, which input of the controller lost its publisher). The killed node
  runs with a 3 s participant lease (Cyclone's default is 10 s), so that the graph shows it
  gone within the plant's 8 s timeout.
- ``scripts/run_scenario.sh``: the controller killed (the script names it and the signal) or
  stopped with SIGSTOP (the plant's time-out line names it): exit code non-zero, every process
  it started gone, the bag closed and readable message by message.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
SCENARIO = ROOT / "scenarios" / "puma_butterfly.yaml"
STARTUP_S = 240.0  # loading and compiling on a loaded two-core machine

pytestmark = [pytest.mark.slow, pytest.mark.integration]

SHORT_LEASE = (
    "<CycloneDDS><Domain><Discovery><LeaseDuration>3 s</LeaseDuration></Discovery>"
    "</Domain></CycloneDDS>"
)


def _await(cond: Any, timeout: float, what: str, poll: float = 0.1) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(poll)


def _running(log: Path) -> bool:
    """The plant has started the run and stepped (a progress line, or its first steps)."""
    text = log.read_text(errors="replace") if log.exists() else ""
    return re.search(r"\bt = +[0-9.]+ / ", text) is not None


def _errors(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("[ERROR]")]


@pytest.mark.parametrize(
    ("killed", "expected"),
    [
        ("rnn_controller", "its publisher /rnn_controller is gone from the graph"),
        (
            "trajectory_publisher",
            "its publisher /rnn_controller is in the graph but waits for its input /reference "
            "from /trajectory_publisher (gone from the graph)",
        ),
    ],
)
def test_plant_names_the_node_whose_output_stopped(
    tmp_path: Path, killed: str, expected: str
) -> None:
    common = [
        "--ros-args",
        "--params-file",
        str(SCENARIO),
        "-p",
        f"base_dir:={SCENARIO.parent}",
        "-p",
        "duration:=600.0",
        "-p",
        "lockstep:=true",
        "-p",
        "match_timeout:=120.0",  # start-up on a loaded machine, as run_scenario.sh allows
    ]
    procs: dict[str, subprocess.Popen[bytes]] = {}
    logs = {n: tmp_path / f"{n}.log" for n in ("rnn_controller", "trajectory_publisher")}
    logs |= {n: tmp_path / f"{n}.log" for n in ("disturbance_injector", "plant_sim")}
    try:
        for name in ("rnn_controller", "trajectory_publisher", "disturbance_injector"):
            env = dict(os.environ)
            if name == killed:
                env["CYCLONEDDS_URI"] = env["CYCLONEDDS_URI"] + "," + SHORT_LEASE
            with open(logs[name], "wb") as log:
                procs[name] = subprocess.Popen(
                    [str(BIN / name), *common], env=env, stdout=log, stderr=subprocess.STDOUT
                )
        with open(logs["plant_sim"], "wb") as log:
            procs["plant_sim"] = subprocess.Popen(
                [str(BIN / "plant_sim"), *common, "-p", "command_timeout:=8.0"],
                stdout=log,
                stderr=subprocess.STDOUT,
            )
        _await(
            lambda: _running(logs["plant_sim"]) or procs["plant_sim"].poll() is not None,
            STARTUP_S,
            "the plant to step",
        )
        assert procs["plant_sim"].poll() is None, logs["plant_sim"].read_text()[-3000:]
        procs[killed].send_signal(signal.SIGKILL)
        procs[killed].wait()
        rc = procs["plant_sim"].wait(timeout=120)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    text = logs["plant_sim"].read_text(errors="replace")
    errors = _errors(text)
    print(errors)
    assert rc == 1, text[-3000:]
    assert len(errors) == 1, errors
    line = errors[0]
    assert "no effort command on /effort_controller/commands for the state at t = " in line
    assert "within command_timeout = 8 s" in line
    assert expected in line, line


def _scenario_with(tmp: Path, **plant: float) -> Path:
    text = SCENARIO.read_text()
    extra = "".join(f"    {k}: {v}\n" for k, v in plant.items())
    text, n = re.subn(r"(?m)^(/\*\*/plant_sim:\n  ros__parameters:\n)", rf"\g<1>{extra}", text)
    assert n == 1
    f = tmp / "puma_butterfly.yaml"
    f.write_text(text)
    return f


def _run_scenario(tmp: Path, scenario: Path) -> tuple[subprocess.Popen[str], Path]:
    out = tmp / "run"
    proc = subprocess.Popen(
        ["bash", str(ROOT / "scripts" / "run_scenario.sh"), str(scenario), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    return proc, out


def _pids(out: Path) -> dict[str, int]:
    lines = (out / "pids").read_text().split("\n") if (out / "pids").exists() else []
    return {n: int(p) for n, p in (ln.split() for ln in lines if ln.strip())}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is gone for our purpose (its parent, the script, has exited and init reaps it).
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


def _read_every_message(bag: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def _check_after(proc: subprocess.Popen[str], out: Path, pids: dict[str, int]) -> str:
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("run_scenario.sh did not exit")
    assert proc.returncode != 0, err
    left = {n: p for n, p in pids.items() if _alive(p)}
    assert not left, f"left running: {left}"
    from experiments.bag import bag_summary

    summary = bag_summary(out / "bag")
    counts = _read_every_message(out / "bag")
    assert not summary["partial"]
    assert counts.get("/joint_states", 0) > 0, counts
    assert counts == {t: v["count"] for t, v in summary["topics"].items() if v["count"]}
    return err


def test_run_scenario_stops_everything_when_the_controller_is_killed(tmp_path: Path) -> None:
    proc, out = _run_scenario(tmp_path, SCENARIO)
    try:
        _await(
            lambda: _running(out / "plant_sim.log") or proc.poll() is not None,
            STARTUP_S,
            "the plant to step",
        )
        pids = _pids(out)
        os.kill(pids["rnn_controller"], signal.SIGKILL)
        err = _check_after(proc, out, pids)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    print(err)
    assert "rnn_controller was killed by SIGKILL (code 137) before the run ended" in err
    assert f"the bag (up to the failure) in {out}/bag" in err


def test_run_scenario_with_a_hung_controller_ends_on_the_plants_time_out(
    tmp_path: Path,
) -> None:
    proc, out = _run_scenario(tmp_path, _scenario_with(tmp_path, command_timeout=3.0))
    stopped = None
    try:
        _await(
            lambda: _running(out / "plant_sim.log") or proc.poll() is not None,
            STARTUP_S,
            "the plant to step",
        )
        pids = _pids(out)
        stopped = pids["rnn_controller"]
        os.kill(stopped, signal.SIGSTOP)
        err = _check_after(proc, out, pids)
    finally:
        if stopped is not None and _alive(stopped):
            os.kill(stopped, signal.SIGKILL)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    print(err)
    plant = _errors((out / "plant_sim.log").read_text(errors="replace"))
    assert len(plant) == 1, plant
    assert "no effort command on /effort_controller/commands" in plant[0]
    assert (
        "within command_timeout = 3 s: its publisher /rnn_controller and the publishers"
        in (plant[0])
    )
    assert "plant_sim exited (code 1) before the run ended" in err
    assert "no effort command on /effort_controller/commands" in err
