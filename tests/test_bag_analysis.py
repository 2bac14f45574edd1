"""Reading runs from bags (experiments.bag) and the rnn-analyze console tool."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_synth import record_fields, synthetic_run, write_run_bag
from hypothesis import given, settings
from hypothesis import strategies as st

from bag_recorder import recover_bag
from experiments import analyze
from experiments.bag import (
    STATE_FIELDS,
    BagError,
    StateRecordError,
    bag_summary,
    config_json,
    parse_config_json,
    parse_state_record,
    read_bag_run,
    read_run,
    state_record,
)
from experiments.metrics import compute_metrics
from experiments.timeseries import FIELDS, TimeSeries


def _assert_same_run(a: TimeSeries, b: TimeSeries) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.meta == b.meta


# -- the record layout --------------------------------------------------------------------
def test_state_fields_are_the_conventions_table_in_order() -> None:
    table = Path(__file__).resolve().parents[1] / "msgs_conventions.md"
    text = table.read_text(encoding="utf-8")
    section = text.split("### `/rnn_controller/state`")[1].split("###")[0]
    labels: list[str] = []
    for line in section.splitlines():
        if line.startswith("| `"):
            labels += [cell.strip(" `") for cell in line.split("|")[1].split(",")]
    assert tuple(labels) == STATE_FIELDS


@settings(max_examples=50, deadline=None)
@given(
    n=st.integers(1, 8), m=st.integers(1, 3),
    values=st.lists(st.floats(allow_nan=False, width=64), min_size=200, max_size=200),
    stamp=st.integers(-(2**53), 2**53),
)  # fmt: skip
def test_state_record_round_trip(n: int, m: int, values: list[float], stamp: int) -> None:
    it = iter(values)
    sizes = {"1": 1, "n": n, "m": m}
    kinds = {"q": "n", "qd": "n", "qdd": "n", "tau": "n", "r": "m", "r_d": "m", "e": "m",
             "omega": "m", "lam1": "m", "lam2": "n", "lam3": "n", "active_box": "n",
             "active_torque": "n"}  # fmt: skip
    fields = {name: [next(it) for _ in range(sizes[kinds.get(name, "1")])] for name in STATE_FIELDS}
    fields["stamp_ns"] = stamp
    fields["extra"] = [1.0, 2.0]  # appended fields survive
    labels_sizes, data = state_record(fields)
    assert [label for label, _ in labels_sizes] == [*STATE_FIELDS, "extra"]
    assert data.size == sum(s for _, s in labels_sizes)
    back = parse_state_record(labels_sizes, data)
    assert int(back["stamp_ns"][0]) == stamp
    for name, value in fields.items():
        if name != "stamp_ns":
            np.testing.assert_array_equal(
                back[name], np.asarray(value, dtype=np.float64).reshape(-1)
            )


def test_state_record_errors() -> None:
    fields = record_fields(synthetic_run(2), 0)
    with pytest.raises(StateRecordError, match="missing fields \\['tau'\\]"):
        state_record({k: v for k, v in fields.items() if k != "tau"})
    with pytest.raises(StateRecordError, match="lam2 must be n = 3 values, got 2"):
        state_record({**fields, "lam2": [0.0, 0.0]})
    with pytest.raises(StateRecordError, match="not exact"):
        state_record({**fields, "stamp_ns": 2**53 + 2})
    labels_sizes, data = state_record(fields)
    with pytest.raises(StateRecordError, match="add up to"):
        parse_state_record(labels_sizes, data[:-1])
    with pytest.raises(StateRecordError, match="appears twice"):
        parse_state_record([("q", 1), ("q", 1)], [0.0, 1.0])
    # Lookup is by label: a reader does not depend on the order of the dims.
    swapped = parse_state_record([("b", 1), ("a", 2)], [3.0, 1.0, 2.0])
    assert swapped["a"].tolist() == [1.0, 2.0] and swapped["b"].tolist() == [3.0]


def test_config_json_round_trip_and_errors() -> None:
    meta = synthetic_run(2).meta | {"x": float("nan")}
    back = parse_config_json(config_json(meta))
    assert np.isnan(back.pop("x")) and back == {k: v for k, v in meta.items() if k != "x"}
    with pytest.raises(BagError, match="not valid JSON"):
        parse_config_json("{")
    with pytest.raises(BagError, match="JSON object"):
        parse_config_json("[1]")


# -- read_run -----------------------------------------------------------------------------
def test_read_run_gives_back_the_encoded_timeseries(tmp_path: Path) -> None:
    ts = synthetic_run()
    order = list(np.random.default_rng(3).permutation(len(ts)))  # arrival order ≠ stamp order
    bag = write_run_bag(tmp_path / "run", ts, order=order)
    _assert_same_run(read_run(bag), ts)
    summary = bag_summary(bag)
    assert summary["topics"]["/rnn_controller/state"] == {
        "type": "std_msgs/msg/Float64MultiArray", "count": len(ts)}  # fmt: skip
    assert summary["topics"]["/rnn_controller/config"]["count"] == 1
    assert summary["topics"]["/joint_states"]["count"] == 0
    assert summary["message_count"] == len(ts) + 1
    assert summary["duration_s"] == pytest.approx(len(ts) * 1e-6)
    assert summary["storage"] == "mcap" and not summary["partial"]


def test_read_run_errors(tmp_path: Path) -> None:
    ts = synthetic_run(5)
    with pytest.raises(BagError, match="does not exist"):
        read_run(tmp_path / "nope")
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(BagError, match="is not a rosbag2 bag"):
        read_run(tmp_path / "file.txt")
    with pytest.raises(BagError, match="no metadata.yaml"):
        read_run(tmp_path)
    with pytest.raises(BagError, match="no messages on /rnn_controller/state"):
        read_run(write_run_bag(tmp_path / "nostate", ts, state=False))
    with pytest.raises(BagError, match="no messages on /rnn_controller/config"):
        read_run(write_run_bag(tmp_path / "noconfig", ts, config=False))
    with pytest.raises(BagError, match="repeat a stamp .*stamp_ns 2001000000"):
        read_run(write_run_bag(tmp_path / "dup", ts, extra_rows=[1]))


def test_read_run_on_truncated_bags_suggests_recovery(tmp_path: Path) -> None:
    ts = synthetic_run(5)
    bag = write_run_bag(tmp_path / "cut", ts)
    (mcap_file,) = bag.glob("*.mcap")
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: len(data) // 2])  # a file cut as a kill leaves it
    with pytest.raises(BagError, match="recover_bag"):
        read_run(bag)
    # A bag killed before its first file closed: storage files, no metadata.yaml.
    bag2 = write_run_bag(tmp_path / "nometa", ts)
    (bag2 / "metadata.yaml").unlink()
    with pytest.raises(BagError, match="truncated bag; .*recover_bag"):
        read_run(bag2)


def test_recover_bag_rebuilds_a_bag_without_metadata(tmp_path: Path) -> None:
    """The layout a recorder killed during its first split leaves: only .partial/…/x_0.mcap."""
    ts = synthetic_run(5)
    src = write_run_bag(tmp_path / "src", ts)
    bag = tmp_path / "killed"
    (bag / ".partial" / "killed_0").mkdir(parents=True)
    shutil.copy(next(src.glob("*.mcap")), bag / ".partial" / "killed_0" / "killed_0.mcap")
    recovered = recover_bag(bag)
    assert recovered == {"/rnn_controller/config": 1, "/rnn_controller/state": len(ts)}
    _assert_same_run(read_run(bag), ts)


# -- rnn-analyze --------------------------------------------------------------------------
def test_rnn_analyze_writes_the_metrics_of_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ts = synthetic_run()
    bag = write_run_bag(tmp_path / "run", ts)
    out = tmp_path / "report"
    assert analyze.main([str(bag), "--out", str(out), "--no-figures"]) == 0
    expected = json.loads(json.dumps(compute_metrics(ts)))
    assert json.loads((out / "metrics.json").read_text()) == expected
    _assert_same_run(TimeSeries.load(out / "timeseries.npz"), ts)
    assert "tracking error" in capsys.readouterr().out
    out2 = tmp_path / "report2"
    assert analyze.main([str(bag), "--out", str(out2), "--no-figures", "--transient", "0.03"]) == 0
    expected2 = json.loads(json.dumps(compute_metrics(ts, transient=0.03)))
    assert json.loads((out2 / "metrics.json").read_text()) == expected2


def test_rnn_analyze_figures(tmp_path: Path) -> None:
    bag = write_run_bag(tmp_path / "run", synthetic_run())
    assert analyze.main([str(bag), "--out", str(tmp_path / "r")]) == 0
    assert list((tmp_path / "r").glob("*.png"))


@pytest.mark.parametrize("kind", ["missing", "not_a_bag", "no_state"])
def test_rnn_analyze_errors_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    bag = {
        "missing": tmp_path / "missing",
        "not_a_bag": tmp_path,
        "no_state": write_run_bag(tmp_path / "b", synthetic_run(3), state=False)
        if kind == "no_state"
        else None,
    }[kind]
    assert analyze.main([str(bag), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("rnn-analyze: error: ")
    assert not (tmp_path / "out").exists()


def test_rnn_analyze_console_script(tmp_path: Path) -> None:
    """The installed entry point (pyproject's rnn-analyze = experiments.analyze:main)."""
    script = Path(sys.executable).with_name("rnn-analyze")
    if not script.exists():
        pytest.skip("rnn-analyze is not installed next to this interpreter (pip install -e .)")
    bag = write_run_bag(tmp_path / "run", synthetic_run())
    done = subprocess.run(
        [str(script), str(bag), "--out", str(tmp_path / "r"), "--no-figures"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r" / "metrics.json").is_file()
    missing = subprocess.run(
        [str(script), str(tmp_path / "nope"), "--out", str(tmp_path / "x")],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert missing.returncode == 2
    assert missing.stderr.strip().splitlines() == [
        f"rnn-analyze: error: {str(tmp_path / 'nope')!r} does not exist"
    ]


def test_the_controllers_packer_writes_what_state_record_writes() -> None:
    from rnn_controller.state_record import StatePacker

    fields = record_fields(synthetic_run(3), 1)
    n, m = len(fields["q"]), len(fields["r"])
    packer = StatePacker(n, m)
    layout, data = state_record(fields)
    assert packer.layout == layout
    np.testing.assert_array_equal(packer.pack(fields), data)


# -- real-time runs -----------------------------------------------------------------------
def _realtime_bag(path: Path, lockstep: bool | None = False) -> tuple[Path, TimeSeries, dict]:
    """A real-time run as the controller + recorder leave it, with known timing facts.

    40 joint states (1 ms apart) of which ticks act on all but rows 3, 10 and 11; row 2 gets
    three ticks and row 12 two (no fresh state in between); one repeated tick commands a
    torque 0.5 Nm past its bound (the series drops repeated ticks, the analysis must not
    forget them); 43 commands (3 safe ones without a record, one of them logged at 0 before
    the recorder's clock started), one 7 ms interval among the others;
    the controller's last diagnostics say 5 of 40 periods were late."""
    from bag_synth import STRING, TS, state_message_cdr

    from bag_recorder import CONVENTION_TOPICS, BagRecorder

    ts = synthetic_run(40)
    for k in (2, 12):  # the rows with repeated ticks: commands inside the ±1 bounds
        ts.qdd[k] = ts.tau[k] = 0.1
    meta = dict(ts.meta)
    if lockstep is not None:
        meta["lockstep"] = lockstep
    ts.meta = meta
    acted = [k for k in range(40) if k not in (3, 10, 11)]
    ticks: list[tuple[int, float]] = []  # (row, torque override or nan)
    for k in acted:
        ticks.append((k, np.nan))
        if k == 2:
            ticks += [(2, np.nan), (2, 1.5)]  # the second repeat: τ = 1.5 > τ⁺ = 1
        if k == 12:
            ticks.append((12, np.nan))
    topics = {t: CONVENTION_TOPICS[t] for t in (
        "/rnn_controller/state", "/rnn_controller/config", "/joint_states",
        "/effort_controller/commands", "/diagnostics")}  # fmt: skip
    f64 = TS.types["std_msgs/msg/Float64MultiArray"]
    js_type = TS.types["sensor_msgs/msg/JointState"]
    header = TS.types["std_msgs/msg/Header"]
    stamp_t = TS.types["builtin_interfaces/msg/Time"]
    diag = TS.types["diagnostic_msgs/msg/DiagnosticArray"]
    status = TS.types["diagnostic_msgs/msg/DiagnosticStatus"]
    kv = TS.types["diagnostic_msgs/msg/KeyValue"]
    layout = TS.types["std_msgs/msg/MultiArrayLayout"]
    command = bytes(
        TS.serialize_cdr(
            f64(layout=layout(dim=[], data_offset=0), data=np.zeros(3)),
            "std_msgs/msg/Float64MultiArray",
        )
    )
    t_ns = 7_000_000_000
    with BagRecorder(path, topics, split_duration=None) as rec:
        rec.write("/rnn_controller/config",
                  bytes(TS.serialize_cdr(STRING(data=config_json(meta)), "std_msgs/msg/String")),
                  t_ns)  # fmt: skip
        for k in range(40):
            stamp = round(float(ts.t[k]) * 1e9)
            msg = js_type(header=header(stamp=stamp_t(sec=stamp // 10**9, nanosec=stamp % 10**9),
                                        frame_id=""),
                          name=["j0", "j1", "j2"], position=ts.q[k], velocity=ts.qd[k],
                          effort=np.zeros(3))  # fmt: skip
            rec.write("/joint_states", bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")),
                      t_ns + 1000 * k)  # fmt: skip
        # A safe command before the recorder's sim clock started: logged at 0 (ROS's rule).
        rec.write("/effort_controller/commands", command, 0)
        t_cmd = t_ns
        for i, (k, tau) in enumerate(ticks):
            fields = record_fields(ts, k)
            if not np.isnan(tau):
                fields["tau"] = np.array([tau, 0.0, 0.0])
            t_cmd += 7_000_000 if i == 20 else 1_000_000
            rec.write("/effort_controller/commands", command, t_cmd)
            rec.write("/rnn_controller/state", state_message_cdr(*state_record(fields)), t_cmd)
        for _ in range(2):  # safe commands: no record
            t_cmd += 1_000_000
            rec.write("/effort_controller/commands", command, t_cmd)
        values = {"instants": "40", "missed_deadlines": "5", "periods": "40",
                  "timer_rate_hz": "950.5", "period_p99_us": "1700.0"}  # fmt: skip
        d = diag(header=header(stamp=stamp_t(sec=0, nanosec=0), frame_id=""), status=[status(
            level=0, name="/rnn_controller", message="running", hardware_id="planar3",
            values=[kv(key=a, value=b) for a, b in values.items()])])  # fmt: skip
        rec.write("/diagnostics", bytes(TS.serialize_cdr(d, "diagnostic_msgs/msg/DiagnosticArray")),
                  t_cmd)  # fmt: skip
    expected = {
        "control_ticks": 40, "states_acted_on": 37, "ticks_without_fresh_state": 3,
        "repeated_stamps": 2, "max_ticks_per_state": 3, "state_gap_max_s": 0.003,
        "late_state_gaps": 2, "joint_states_recorded": 40, "dropped_samples": 3,
        "commands_recorded": 43, "safe_commands": 3, "command_gaps_max_s": 0.007,
        "late_periods": 5, "periods": 40,
        "controller_timing": {"timer_rate_hz": 950.5, "period_p99_us": 1700.0},
        "repeat_ticks_max_violation": {"acceleration": 0.0, "torque": 0.5},
    }  # fmt: skip
    keep = np.array(acted)
    # Fields derived from neighbouring rows (qdd_actual) are derived again on the subset.
    sub = TimeSeries(t=ts.t[keep], **{f: getattr(ts, f)[keep] for f in FIELDS
                                       if f not in ("t", "qdd_actual")}, meta=meta)  # fmt: skip
    return path, sub, expected


def test_realtime_bag_is_analysed_with_its_timing_facts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag, expected_ts, facts = _realtime_bag(tmp_path / "rt")
    # The repeated ticks' commands are checked against the bounds although their rows are
    # not in the series: one of them is 0.5 Nm past τ⁺.
    run = read_bag_run(bag)
    assert run.mode == "realtime"
    _assert_same_run(run.ts, expected_ts)  # one row per state acted on: its first tick
    got = dict(run.realtime)
    assert got.pop("time_origin_ns") == 0  # sim-time stamps: t is the stamp
    gap_p99 = got.pop("command_gap_p99_s")
    assert 0.001 <= gap_p99 <= 0.007
    assert got["state_gap_max_s"] == pytest.approx(facts.pop("state_gap_max_s"))
    assert got.pop("command_gaps_max_s") == pytest.approx(facts.pop("command_gaps_max_s"))
    got.pop("state_gap_max_s")
    assert got == facts
    out = tmp_path / "report"
    assert analyze.main([str(bag), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    base = json.loads(json.dumps(compute_metrics(expected_ts)))
    assert {k: v for k, v in metrics.items() if k != "realtime"} == base  # keys kept, added
    assert metrics["realtime"]["ticks_without_fresh_state"] == 3
    assert metrics["realtime"]["dropped_samples"] == 3
    assert (out / "timing.png").stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "(realtime)" in text and "3 ticks without a fresh state" in text
    assert "3 joint states never acted on" in text and "5 of 40 periods late" in text


def test_lockstep_bags_keep_refusing_repeated_stamps(tmp_path: Path) -> None:
    """The same records from a lock-step run (or a config without 'lockstep', which is read
    as lock-step) are a defect: one record per control instant."""
    for lockstep in (True, None):
        bag, expected_ts, _ = _realtime_bag(tmp_path / f"ls_{lockstep}", lockstep=lockstep)
        with pytest.raises(BagError, match="3 state records repeat a stamp .*--mode realtime"):
            read_run(bag)
    # Told explicitly, the analysis reads the config-less bag as a real-time run.
    run = read_bag_run(bag, mode="realtime")
    assert run.mode == "realtime" and run.realtime["ticks_without_fresh_state"] == 3
    _assert_same_run(run.ts, expected_ts)
    assert analyze.main([str(bag), "--out", str(tmp_path / "r"), "--no-figures",
                         "--mode", "realtime"]) == 0  # fmt: skip
    assert "realtime" in json.loads((tmp_path / "r" / "metrics.json").read_text())
    with pytest.raises(BagError, match="mode must be one of"):
        read_bag_run(bag, mode="sometimes")


def test_lockstep_bag_with_missing_instants_reports_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A lock-step bag missing records (a recorder killed and restarted) is read, and the
    analysis counts the missing control instants of the stamp grid."""
    ts = synthetic_run(30)
    order = [k for k in range(30) if k not in range(10, 14)]
    bag = write_run_bag(tmp_path / "gap", ts, order=order)
    run = read_bag_run(bag)
    assert run.mode == "lockstep" and run.realtime is None
    assert run.recording["missing_instants"] == 4 and run.recording["restarts"] == 0
    assert analyze.main([str(bag), "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert metrics["recording"]["missing_instants"] == 4 and "realtime" not in metrics
    assert "4 control instants missing from the bag" in capsys.readouterr().out
    # A recorder resumed on the bag (the same command line after a kill): counted.
    from bag_recorder import CONVENTION_TOPICS, BagRecorder

    with BagRecorder(bag, {"/clock": CONVENTION_TOPICS["/clock"]}, resume=True) as rec:
        assert rec.resumed is not None and rec.resumed.restarts == 1
    run = read_bag_run(bag)
    assert run.recording == {"files": 1, "restarts": 1, "recovered_messages": 0,
                             "missing_instants": 4}  # fmt: skip
    _assert_same_run(run.ts, read_run(write_run_bag(tmp_path / "again", ts, order=order)))
    assert analyze.main([str(bag), "--out", str(tmp_path / "r2"), "--no-figures"]) == 0
    assert "1 recorder restart(s)" in capsys.readouterr().out


def test_realtime_facts_match_wall_clock_stamps_as_the_record_carries_them() -> None:
    """On the wall clock a stamp is ns since 1970 (> 2⁵³): the record's float64 stamp_ns is
    rounded to 256 ns, the joint state's header is exact; a state acted on still counts as
    acted on."""
    from experiments.realtime import realtime_facts

    js = 1_797_307_291_047_182_265 + 1_000_000 * np.arange(20, dtype=np.int64)
    acted = js[[0, 1, 1, 2, 5, 6, 6, 6, 7]]
    as_recorded = np.array([round(float(np.float64(s))) for s in acted], dtype=np.int64)
    assert np.any(as_recorded != acted)  # the rounding this test is about happens
    facts = realtime_facts(as_recorded, 1e-3, joint_state_stamps_ns=js)
    assert facts["states_acted_on"] == 6 and facts["ticks_without_fresh_state"] == 3
    assert facts["dropped_samples"] == 2  # rows 3 and 4 (within the records' span)
    assert facts["late_state_gaps"] == 1 and facts["state_gap_max_s"] == pytest.approx(
        3e-3, abs=1e-6
    )


def test_rnn_analyze_reports_the_messages_the_recorder_counted_lost(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The recorder's loss counts (metadata.yaml custom_data) reach metrics.json's
    ``recording`` block and one warning line on stderr; a count of 0 adds nothing."""
    from bag_recorder import CONVENTION_TOPICS, BagRecorder

    ts = synthetic_run(20)
    bag = write_run_bag(tmp_path / "lossy", ts)
    with BagRecorder(bag, {"/clock": CONVENTION_TOPICS["/clock"]}, resume=True) as rec:
        rec.custom_data["bag_recorder.missing_messages"] = '{"/clock": 0, "/joint_states": 47}'
    assert analyze.main([str(bag), "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert metrics["recording"]["missing_messages"] == {"/clock": 0, "/joint_states": 47}
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("rnn-analyze:")]
    assert err == [
        "rnn-analyze: warning: the bag misses 47 messages the recorder counted as lost "
        "(/joint_states: 47); recording.missing_messages in metrics.json"
    ]
    clean = write_run_bag(tmp_path / "clean", ts)
    with BagRecorder(clean, {"/clock": CONVENTION_TOPICS["/clock"]}, resume=True) as rec:
        rec.custom_data["bag_recorder.missing_messages"] = '{"/joint_states": 0}'
    assert analyze.main([str(clean), "--out", str(tmp_path / "c"), "--no-figures"]) == 0
    assert "rnn-analyze: warning" not in capsys.readouterr().err
