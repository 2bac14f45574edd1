"""The shell scripts of scripts/ as a user runs them: subprocesses with a fresh environment
(``env -i``-like: HOME, a minimal PATH, and the loopback DDS configuration of this test run).

Fast tests replace the suite's executables by stand-ins (``RNN_VENV`` pointing at a directory of
small shell scripts), so that they exercise the scripts' own logic without starting DDS; the
``slow`` ones run the real nodes over DDS on loopback for at most a second of sim time.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros2_runtime.dds.config import LOOPBACK_XML

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = ROOT / "scripts"
SCENARIO = ROOT / "scenarios" / "puma_butterfly.yaml"
VENV_BIN = Path(sys.executable).parent
NODES = ("trajectory_publisher", "disturbance_injector", "rnn_controller", "plant_sim")
CONSOLE_SCRIPTS = (*NODES, "rnn-record", "rnn-analyze", "ros2-dds")
HANG_GUARD = 180.0  # [s] a broken script fails the test instead of hanging it


def user_env(**extra: str) -> dict[str, str]:
    """What a user's fresh shell has, plus this test run's loopback DDS settings."""
    env = {
        "HOME": os.environ.get("HOME", "/tmp"),
        "PATH": "/usr/bin:/bin",
        "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
        "CYCLONEDDS_URI": LOOPBACK_XML,
        "RNN_ROS_BACKEND": "dds",
    }
    env.update(extra)
    return env


def run(
    script: str,
    *args: str,
    env: dict[str, str] | None = None,
    cwd: Path | None = None,
    timeout: float = HANG_GUARD,
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["bash", str(SCRIPTS / script), *args],
        env=env or user_env(),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def started_pids(out: Path) -> dict[int, str]:
    """pid → name of every process a run started (its pid file)."""
    rows = (ln.split() for ln in (out / "pids").read_text().splitlines() if ln.strip())
    return {int(pid): name for name, pid in rows}


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for this purpose
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(cond, timeout: float = 120.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


@pytest.fixture
def stand_ins(tmp_path: Path) -> Path:
    """A directory of stand-in executables: nodes that fail at once with one error line, and a
    ``ros2-dds`` that logs each domain it was asked about (``$FAKE_LOG``) and reports the
    suite's nodes on it while the log has fewer than ``$FAKE_BUSY`` lines. No DDS at all."""
    bin_dir = tmp_path / "standins" / "bin"
    bin_dir.mkdir(parents=True)
    for exe in CONSOLE_SCRIPTS:
        if exe == "ros2-dds":
            body = (
                'echo "${ROS_DOMAIN_ID:-unset}" >> "$FAKE_LOG"\n'
                'if [ "$(wc -l < "$FAKE_LOG")" -le "${FAKE_BUSY:-0}" ]; then\n'
                '    printf "/plant_sim\\n/rnn_controller\\n/_ros2cli_1\\n"\nfi\n'
            )
        else:
            body = f'echo "{exe}: error: stand-in, not the real node" >&2\nexit 3\n'
        (bin_dir / exe).write_text("#!/bin/sh\n" + body)
        (bin_dir / exe).chmod(0o755)
    return bin_dir.parent


# -- usage, arguments ---------------------------------------------------------------------------


@pytest.mark.parametrize("script", ["run_node.sh", "run_scenario.sh", "record.sh"])
def test_usage_is_the_comment_block_only(script: str) -> None:
    r = run(script)
    assert r.returncode == 2
    text = r.stdout + r.stderr
    assert "Extra arguments" in text or "Starts bag_recorder" in text
    assert "set -" not in text and "#!/" not in text and "root=" not in text


@pytest.mark.parametrize("value", ["abc", "0", "-1", "nan", "1e", "2s", "1e400"])
def test_bad_duration_is_one_line_and_starts_nothing(tmp_path: Path, value: str) -> None:
    out = tmp_path / "out"
    r = run("run_scenario.sh", str(SCENARIO), "--out", str(out), "--duration", value)
    assert r.returncode == 2
    assert lines(r.stderr) == [
        (f"run_scenario.sh: error: --duration expects a positive number of seconds, got '{value}'")
    ]
    assert not out.exists()


@pytest.mark.parametrize("args", [["--duration"], ["--duration", ""], ["--out"], ["--frobnicate"]])
def test_bad_options_are_one_line(args: list[str]) -> None:
    r = run("run_scenario.sh", str(SCENARIO), *args)
    assert r.returncode == 2 and len(lines(r.stderr)) == 1
    assert lines(r.stderr)[0].startswith("run_scenario.sh: error: ") and "(see --help)" in r.stderr


@pytest.mark.parametrize(
    "value, literal",
    [("2", "2.0"), ("1e3", "1000.0"), (".5", "0.5"), ("2.", "2.0"), ("1.5e-1", "0.15")],
)
def test_durations_become_ros_double_literals(
    stand_ins: Path, tmp_path: Path, value: str, literal: str
) -> None:
    # The stand-in plant records its command line and fails; the other nodes wait for it.
    for exe in ("rnn-record", *NODES):
        (stand_ins / "bin" / exe).write_text("#!/bin/sh\nexec sleep 60\n")
    plant = stand_ins / "bin" / "plant_sim"
    plant.write_text('#!/bin/sh\necho "$@" > "$ARGS_LOG"\necho "plant_sim: error: x" >&2\nexit 3\n')
    log = tmp_path / "args"
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(tmp_path / "out"),
        "--duration",
        value,
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds"), ARGS_LOG=str(log)),
    )
    assert r.returncode != 0
    assert f"-p duration:={literal} " in log.read_text() + " "


# -- output directory -----------------------------------------------------------------------


def test_uncreatable_out_is_refused_and_nothing_is_written(stand_ins: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("user data\n")
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(blocker / "sub"),
        cwd=cwd,
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
    )
    assert r.returncode == 2
    assert len(lines(r.stderr)) == 1 and "cannot create the output directory" in r.stderr
    assert blocker.read_text() == "user data\n"
    assert list(cwd.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == [
        "a_file",
        "cwd",
        "dds",
        "standins",
    ]


def test_foreign_non_empty_out_is_refused_and_left_alone(stand_ins: Path, tmp_path: Path) -> None:
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("precious\n")
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(out),
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
    )
    assert r.returncode == 2
    assert len(lines(r.stderr)) == 1 and "not an output of run_scenario.sh" in r.stderr
    assert [p.name for p in out.iterdir()] == ["chapter1.tex"]
    assert (out / "chapter1.tex").read_text() == "precious\n"


def test_demo_never_deletes_what_it_is_given(tmp_path: Path) -> None:
    target = tmp_path / "notes.txt"
    target.write_text("mine\n")
    r = run("demo.sh", str(target))
    assert r.returncode != 0
    assert target.read_text() == "mine\n"
    assert "exists and is not a directory" in r.stderr
    d = tmp_path / "dir"
    d.mkdir()
    (d / "keep.txt").write_text("mine\n")
    r = run("demo.sh", str(d))
    assert r.returncode != 0 and (d / "keep.txt").read_text() == "mine\n"
    assert [p.name for p in d.iterdir()] == ["keep.txt"]


def test_earlier_own_output_is_replaced_but_nothing_else(stand_ins: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / ".rnn-run").write_text("# earlier run\nold.png\nbag\n")
    (out / "old.png").write_text("x")
    (out / "bag").mkdir()
    (out / "bag" / "bag_0.mcap").write_text("x")
    (out / "notes.txt").write_text("mine\n")  # added by the user after that run: not listed
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(out),
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
    )
    assert r.returncode != 0  # the stand-in nodes fail
    assert not (out / "old.png").exists() and not (out / "bag").exists()
    assert (out / "notes.txt").read_text() == "mine\n"
    listed = (out / ".rnn-run").read_text().splitlines()
    assert "notes.txt" not in listed and "plant_sim.log" in listed


# -- a failing node, with stand-ins ---------------------------------------------------------


def test_first_failing_node_is_reported_with_its_own_line(stand_ins: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(out),
        "--no-bag",
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
    )
    assert r.returncode == 3
    assert "stand-in, not the real node" in r.stderr and "exited (code 3)" in r.stderr
    assert not any(alive(p) for p in started_pids(out))


# -- DDS domain choice (stand-in ros2-dds: no DDS) -------------------------------------------


def test_a_chosen_busy_domain_is_refused(stand_ins: Path, tmp_path: Path) -> None:
    log = tmp_path / "dds"
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(tmp_path / "out"),
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(log), FAKE_BUSY="99"),
    )
    assert r.returncode == 1
    msg = lines(r.stderr)
    assert len(msg) == 1 and f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}" in msg[0]
    assert "rnn_controller plant_sim" in msg[0] and "_ros2cli" not in msg[0]
    assert log.read_text().split() == [os.environ["ROS_DOMAIN_ID"]]
    assert not (tmp_path / "out").exists()


def test_a_drawn_domain_with_nodes_on_it_is_skipped(stand_ins: Path, tmp_path: Path) -> None:
    log = tmp_path / "dds"
    env = user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(log), FAKE_BUSY="1")
    del env["ROS_DOMAIN_ID"]
    r = run("run_scenario.sh", str(SCENARIO), "--out", str(tmp_path / "out"), env=env)
    tried = log.read_text().split()
    assert len(tried) == 2 and all(1 <= int(d) <= 101 for d in tried)
    assert f"ROS_DOMAIN_ID={tried[1]}," in r.stdout  # runs on the second, free one
    assert f"export ROS_DOMAIN_ID={tried[1]}; source " in r.stdout

    log.unlink()
    env["FAKE_BUSY"] = "99"
    r = run("run_scenario.sh", str(SCENARIO), "--out", str(tmp_path / "out2"), env=env)
    assert r.returncode == 1 and len(log.read_text().split()) == 5
    assert len(lines(r.stderr)) == 1 and "set a free ROS_DOMAIN_ID yourself" in r.stderr


def test_executables_come_from_path_without_a_venv(stand_ins: Path, tmp_path: Path) -> None:
    env = user_env(
        RNN_VENV=str(tmp_path / "missing"),
        FAKE_LOG=str(tmp_path / "dds"),
        PATH=f"{stand_ins / 'bin'}:/usr/bin:/bin",
    )
    r = run("run_scenario.sh", str(SCENARIO), "--out", str(tmp_path / "out"), env=env)
    assert f"[run_scenario] executables: PATH ({stand_ins / 'bin'})" in r.stdout
    assert "stand-in, not the real node" in r.stderr
    env["PATH"] = "/usr/bin:/bin"
    r = run("run_scenario.sh", str(SCENARIO), "--out", str(tmp_path / "out2"), env=env)
    assert r.returncode == 2 and len(lines(r.stderr)) == 1 and "not found" in r.stderr


# -- packaging --------------------------------------------------------------------------------


def test_every_package_data_directory_is_a_listed_package() -> None:
    # setuptools >= 77 warns at install (40 lines) about data directories that Python could
    # import but that are "absent from the packages configuration".
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = set(cfg["packages"])
    for pkg, patterns in cfg["package-data"].items():
        assert pkg in packages, pkg
        for pattern in patterns:
            for f in (ROOT / pkg.replace(".", "/")).glob(pattern):
                rel = f.parent.relative_to(ROOT)
                assert ".".join(rel.parts) in packages, f


# -- the real suite over DDS (loopback, this test run's domain) -----------------------------


def linked_console_scripts(tmp_path: Path) -> Path:
    """The project's console scripts in a directory of their own, as pip puts them on PATH."""
    d = tmp_path / "installed" / "bin"
    d.mkdir(parents=True)
    for exe in CONSOLE_SCRIPTS:
        (d / exe).symlink_to(VENV_BIN / exe)
    return d


@pytest.mark.slow
@pytest.mark.integration
def test_installed_on_path_with_an_integer_duration(tmp_path: Path) -> None:
    bin_dir = linked_console_scripts(tmp_path)
    out = tmp_path / "out"
    r = run(
        "run_scenario.sh",
        str(SCENARIO),
        "--out",
        str(out),
        "--duration",
        "1",
        env=user_env(RNN_VENV=str(tmp_path / "no_venv"), PATH=f"{bin_dir}:/usr/bin:/bin"),
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"executables: PATH ({bin_dir})" in r.stdout
    assert f"export ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}; source " in r.stdout
    assert json.loads((out / "metrics.json").read_text())["steps"] == 1000
    assert not any(alive(p) for p in started_pids(out))
    assert "metrics.json" in (out / ".rnn-run").read_text().splitlines()


@pytest.mark.slow
@pytest.mark.integration
def test_a_node_failing_at_start_up_ends_the_run_with_its_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(SCENARIO.read_text().replace("path: butterfly", "path: buterfly"))
    out = tmp_path / "out"
    r = run("run_scenario.sh", str(bad), "--out", str(out), "--duration", "1")
    assert r.returncode == 2
    # The node's own line, as its log has it (its wording belongs to the node).
    own = [
        ln
        for ln in lines((out / "trajectory_publisher.log").read_text())
        if ln.startswith("trajectory_publisher: error: ")
    ]
    assert len(own) == 1 and "buterfly" in own[0]
    assert own[0] in r.stderr
    assert "not matched within" not in r.stdout + r.stderr
    assert not any(alive(p) for p in started_pids(out))


@pytest.fixture
def squatter(tmp_path: Path):
    """A node named plant_sim on this test run's domain, until the test ends."""
    code = (
        "import ros2_runtime as rt\nrt.init(['squatter'], backend='dds')\n"
        "n = rt.create_node('plant_sim')\nrt.spin(n)\nrt.shutdown()\n"
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code],
        env=dict(os.environ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:

        def seen() -> bool:
            r = subprocess.run(
                [str(VENV_BIN / "ros2-dds"), "node", "list", "--spin-time", "0.3"],
                capture_output=True,
                text=True,
                timeout=60,
                env=dict(os.environ),
                check=False,
            )
            return "/plant_sim" in r.stdout.split()

        wait_for(seen, what="the squatter node in the graph")
        yield p
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.mark.slow
@pytest.mark.integration
def test_nodes_of_the_same_name_on_the_domain_are_refused(squatter, tmp_path: Path) -> None:
    r = run("run_scenario.sh", str(SCENARIO), "--out", str(tmp_path / "out"))
    assert r.returncode == 1
    assert len(lines(r.stderr)) == 1 and "plant_sim" in r.stderr and "already" in r.stderr
    assert not (tmp_path / "out").exists()
    r = run("run_node.sh", "plant_sim", str(SCENARIO))
    assert r.returncode == 1 and "a node 'plant_sim' already runs" in r.stderr
    assert squatter.poll() is None


def start_run(out: Path, *args: str) -> subprocess.Popen[str]:
    """run_scenario.sh in its own process group, as a terminal runs a foreground job."""
    return subprocess.Popen(
        ["bash", str(SCRIPTS / "run_scenario.sh"), str(SCENARIO), "--out", str(out), *args],
        env=user_env(),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow
@pytest.mark.integration
@pytest.mark.parametrize(
    "phase, sig, to_group",
    [
        ("start-up", signal.SIGINT, True),  # Ctrl-C while the nodes wait for their peers
        ("running", signal.SIGINT, True),  # Ctrl-C: the terminal signals the whole group
        ("running", signal.SIGTERM, False),  # kill PID: only the script gets it
    ],
)
def test_one_signal_stops_every_process(
    tmp_path: Path, phase: str, sig: int, to_group: bool
) -> None:
    out = tmp_path / "out"
    p = start_run(out, "--duration", "30")
    try:
        assert p.stdout is not None
        paste = ""
        while not paste:  # the line for a second shell comes before the nodes start
            line = p.stdout.readline()
            assert line, "run_scenario.sh ended before printing the second-shell line"
            if "from another shell: " in line:
                paste = line.split("from another shell: ", 1)[1].strip()

        def ready() -> bool:
            pids = out / "pids"
            if not pids.exists() or len(lines(pids.read_text())) < 6:
                return False
            log = (out / "plant_sim.log").read_text()
            return "puma560:" in log if phase == "start-up" else "matched and started" in log

        wait_for(ready, what=f"the run's {phase} phase")
        if phase == "running" and sig == signal.SIGINT:
            # A second shell with nothing but that line sees the run's nodes.
            second = subprocess.run(
                ["bash", "-c", f"{paste}; exec ros2-dds node list"],
                env={"HOME": os.environ.get("HOME", "/tmp"), "PATH": f"{VENV_BIN}:/usr/bin:/bin"},
                capture_output=True,
                text=True,
                timeout=60,
                check=False,
            )
            assert {f"/{n}" for n in (*NODES, "bag_recorder")} <= set(second.stdout.split())
        (os.killpg if to_group else os.kill)(p.pid, sig)
        _, stderr = p.communicate(timeout=HANG_GUARD)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 128 + sig
    name = signal.Signals(sig).name
    assert [ln for ln in lines(stderr) if "run_scenario.sh" in ln] == [
        f"run_scenario.sh: interrupted by {name}: stopping every process; logs and bag in {out}"
    ]
    pids = started_pids(out)
    assert set(pids.values()) >= {*NODES, "bag_recorder"}
    assert not [n for pid, n in pids.items() if alive(pid)]
    if phase == "running":
        from experiments.bag import bag_summary

        topics = bag_summary(out / "bag")["topics"]  # finalised: metadata.yaml lists the files
        assert topics["/rnn_controller/config"]["count"] == 1
        for log in out.glob("*.log"):
            assert "Traceback" not in log.read_text(), log.name


@pytest.mark.slow
@pytest.mark.integration
def test_one_ctrl_c_stops_the_composed_run(tmp_path: Path) -> None:
    """--composed: Ctrl-C while the four nodes run in one process stops it and the recorder,
    and leaves a finalised bag."""
    out = tmp_path / "out"
    p = start_run(out, "--duration", "30", "--composed")
    try:

        def running() -> bool:
            log = out / "composed.log"
            return log.exists() and "4 nodes in one process" in log.read_text()

        wait_for(running, what="the composed run")
        os.killpg(p.pid, signal.SIGINT)
        _, stderr = p.communicate(timeout=HANG_GUARD)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130
    assert [ln for ln in lines(stderr) if "run_scenario.sh" in ln] == [
        f"run_scenario.sh: interrupted by SIGINT: stopping every process; logs and bag in {out}"
    ]
    pids = started_pids(out)
    assert set(pids.values()) >= {"composed", "bag_recorder"}
    assert not [n for pid, n in pids.items() if alive(pid)]
    from experiments.bag import bag_summary

    topics = bag_summary(out / "bag")["topics"]
    assert topics["/rnn_controller/config"]["count"] == 1
    for log in out.glob("*.log"):
        assert "Traceback" not in log.read_text(), log.name


@pytest.mark.slow
@pytest.mark.integration
def test_record_sh_finalises_the_bag_on_ctrl_c(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    err = tmp_path / "stderr"
    with err.open("w") as fh:
        p = subprocess.Popen(
            ["bash", str(SCRIPTS / "record.sh"), str(bag)],
            env=user_env(),
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=fh,
            text=True,
        )
    try:
        wait_for(lambda: "recording" in err.read_text(), what="the recorder's first line")
        os.killpg(p.pid, signal.SIGINT)
        p.wait(timeout=HANG_GUARD)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130
    assert (bag / "metadata.yaml").is_file()
    assert "Traceback" not in err.read_text()
    assert not [pid for pid, cmd in processes() if str(bag) in cmd]


def processes() -> list[tuple[int, str]]:
    """(pid, command line) of every live process."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and alive(int(d.name)):
            try:
                out.append((int(d.name), (d / "cmdline").read_bytes().decode(errors="replace")))
            except OSError:
                pass
    return out


# -- stopping, with stand-ins (no DDS) ------------------------------------------------------

# A stand-in node that runs until SIGINT or SIGTERM and then exits 0, as the real ones do.
WAITER = "sleep 60 & s=$!\ntrap 'kill $s; exit 0' INT TERM\nwait\n"


def stand_in(bin_dir: Path, exe: str, body: str) -> None:
    (bin_dir / exe).write_text("#!/bin/sh\n" + body)
    (bin_dir / exe).chmod(0o755)


def start_with_stand_ins(
    stand_ins: Path, tmp_path: Path, script: str = "run_scenario.sh", *args: str
) -> tuple[subprocess.Popen[str], Path]:
    out = tmp_path / "out"
    argv = [str(SCENARIO), "--out", str(out)] if script == "run_scenario.sh" else [str(out)]
    p = subprocess.Popen(
        ["bash", str(SCRIPTS / script), *argv, *args],
        start_new_session=True,
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return p, out


def test_nodes_that_ignore_sigint_are_terminated_then_killed(
    stand_ins: Path, tmp_path: Path
) -> None:
    # As a node may still do while it imports: SIGINT ignored (and, worse, SIGTERM too).
    b = stand_ins / "bin"
    stand_in(b, "rnn-record", WAITER)
    stand_in(b, "rnn_controller", "trap '' INT\nsleep 60 & wait\n")
    stand_in(b, "trajectory_publisher", "trap '' INT TERM\nsleep 60 & wait\n")
    stand_in(b, "disturbance_injector", "trap '' INT TERM\nsleep 60 & wait\n")
    stand_in(b, "plant_sim", "trap '' INT\nsleep 60 & wait\n")
    p, out = start_with_stand_ins(stand_ins, tmp_path)
    wait_for(
        lambda: (out / "pids").exists() and len(lines((out / "pids").read_text())) >= 6,
        what="every process started",
    )
    os.killpg(p.pid, signal.SIGINT)
    _, stderr = p.communicate(timeout=HANG_GUARD)
    assert p.returncode == 130
    assert lines(stderr) == [
        (f"run_scenario.sh: interrupted by SIGINT: stopping every process; logs and bag in {out}")
    ]
    assert not [n for pid, n in started_pids(out).items() if alive(pid)]
    assert not [
        pid
        for pid, cmd in processes()
        if "sleep\x0060" in cmd
        and Path(f"/proc/{pid}/environ").exists()
        and str(stand_ins) in Path(f"/proc/{pid}/environ").read_bytes().decode("latin1")
    ]


def test_an_error_after_the_run_still_stops_everything(stand_ins: Path, tmp_path: Path) -> None:
    # Normal end (the plant exits 0), then the analysis fails: exit with its code, all stopped.
    b = stand_ins / "bin"
    for exe in ("rnn-record", "rnn_controller", "trajectory_publisher", "disturbance_injector"):
        stand_in(b, exe, WAITER)
    stand_in(b, "plant_sim", "echo 'plant_sim: done'\nexit 0\n")
    p, out = start_with_stand_ins(stand_ins, tmp_path)
    _, stderr = p.communicate(timeout=HANG_GUARD)
    assert p.returncode == 3
    assert "run_scenario.sh: error: rnn-analyze failed (exit 3)" in stderr
    assert "rnn-analyze: error: stand-in" in stderr
    names = started_pids(out)
    assert sorted(names.values()) == sorted([*NODES, "bag_recorder", "tail", "rnn-analyze"])
    assert not [n for pid, n in names.items() if alive(pid)]


@pytest.mark.parametrize("sig, to_group", [(signal.SIGINT, True), (signal.SIGTERM, False)])
def test_demo_stops_at_once_with_one_line(
    stand_ins: Path, tmp_path: Path, sig: int, to_group: bool
) -> None:
    b = stand_ins / "bin"
    for exe in ("rnn-record", *NODES):
        stand_in(b, exe, WAITER)
    p, out = start_with_stand_ins(stand_ins, tmp_path, "demo.sh")
    wait_for(
        lambda: (out / "pids").exists() and len(lines((out / "pids").read_text())) >= 6,
        what="every process started",
    )
    (os.killpg if to_group else os.kill)(p.pid, sig)
    _, stderr = p.communicate(timeout=HANG_GUARD)
    assert p.returncode == 128 + sig
    name = signal.Signals(sig).name
    assert lines(stderr) == [
        (f"run_scenario.sh: interrupted by {name}: stopping every process; logs and bag in {out}")
    ]
    assert not [n for pid, n in started_pids(out).items() if alive(pid)]


@pytest.mark.parametrize("sig, to_group", [(signal.SIGINT, True), (signal.SIGTERM, False)])
def test_run_node_stops_its_node_on_one_signal(
    stand_ins: Path, tmp_path: Path, sig: int, to_group: bool
) -> None:
    stand_in(stand_ins / "bin", "rnn_controller", WAITER)
    p = subprocess.Popen(
        ["bash", str(SCRIPTS / "run_node.sh"), "rnn_controller", str(SCENARIO)],
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stderr is not None
        while "from another shell" not in (line := p.stderr.readline()):
            assert line, "run_node.sh ended before starting its node"
        node = str(stand_ins / "bin" / "rnn_controller")
        wait_for(lambda: any(node in cmd for _, cmd in processes()), what="the node")
        (os.killpg if to_group else os.kill)(p.pid, sig)
        _, stderr = p.communicate(timeout=HANG_GUARD)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 128 + sig
    name = signal.Signals(sig).name
    assert lines(stderr) == [f"run_node.sh: interrupted by {name}: stopping rnn_controller"]
    assert not [pid for pid, cmd in processes() if node in cmd]


def test_ctrl_c_on_a_terminal_gives_each_node_exactly_one_sigint(
    stand_ins: Path, tmp_path: Path
) -> None:
    # A real terminal: Ctrl-C (^C on a pty) signals its foreground process group.
    import pty

    count = tmp_path / "sigints"
    counter = (
        "sleep 60 & s=$!\n"
        f"trap 'echo \"$0\" >> {count}; sleep 0.5; kill $s; exit 0' INT\n"
        "trap 'kill $s; exit 0' TERM\nwait\n"
    )
    for exe in ("rnn-record", *NODES):
        stand_in(stand_ins / "bin", exe, counter)
    out = tmp_path / "out"
    master, slave = pty.openpty()
    # setsid -c: a new session whose controlling terminal is the pty (the script's stdin).
    p = subprocess.Popen(
        [
            "setsid",
            "-c",
            "bash",
            str(SCRIPTS / "run_scenario.sh"),
            str(SCENARIO),
            "--out",
            str(out),
        ],
        stdin=slave,
        stdout=slave,
        stderr=slave,
        env=user_env(RNN_VENV=str(stand_ins), FAKE_LOG=str(tmp_path / "dds")),
    )
    os.close(slave)
    try:
        wait_for(
            lambda: (out / "pids").exists() and len(lines((out / "pids").read_text())) >= 6,
            what="every process started",
        )
        os.write(master, b"\x03")
        p.wait(timeout=HANG_GUARD)
        text = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            text += chunk
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        os.close(master)
    assert p.returncode == 130
    assert text.decode(errors="replace").count("interrupted by SIGINT") == 1
    got = sorted(Path(ln).name for ln in lines(count.read_text()))
    assert got == sorted(["rnn-record", *NODES])  # each exactly once
    assert not [n for pid, n in started_pids(out).items() if alive(pid)]
