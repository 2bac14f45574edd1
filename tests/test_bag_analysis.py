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

from experiments import analyze
from experiments.bag import (
    STATE_FIELDS,
    BagError,
    StateRecordError,
    bag_summary,
    config_json,
    parse_config_json,
    parse_state_record,
    read_run,
    state_record,
)
from experiments.metrics import compute_metrics
from experiments.recorder import recover_bag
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
