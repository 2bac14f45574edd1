"""``rnn-sim``: the report it writes, and its errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from experiments.cli import main
from experiments.timeseries import TimeSeries

ROOT = Path(__file__).resolve().parent.parent

KEYS = {
    "scenario",
    "scheme",
    "duration_s",
    "steps",
    "transient_s",
    "tracking_error_max",
    "tracking_error_rms",
    "tracking_error_final",
    "peak_abs_velocity",
    "peak_abs_acceleration",
    "peak_abs_torque",
    "max_violation",
    "infeasible_steps",
    "solver",
    "peak_actual_acceleration",
}


def short(tmp_path: Path, name: str = "puma_triangle_constant", duration: float = 0.6) -> Path:
    text = (ROOT / "scenarios" / f"{name}.yaml").read_text()
    text = text.replace("    duration: 20.0", f"    duration: {duration}").replace(
        "    transient: 5.0", "    transient: 0.2"
    )
    f = tmp_path / f"{name}.yaml"
    f.write_text(text)
    return f


def test_report_has_exactly_the_contract_keys_and_the_figures(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert main([str(short(tmp_path)), "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == KEYS
    assert set(m["max_violation"]) == {
        "position",
        "velocity",
        "acceleration",
        "actual_acceleration",
        "torque",
    }
    assert set(m["solver"]) == {
        "name",
        "mode",
        "iterations_median",
        "iterations_max",
        "residual_max",
        "solve_time_us_median",
        "solve_time_us_p99",
    }
    assert m["steps"] == 600 and m["duration_s"] == pytest.approx(0.6)
    assert len(m["peak_abs_torque"]) == 6 and m["scheme"] == "scheme10"
    ts = TimeSeries.load(out / "timeseries.npz")
    assert len(ts) == 600
    np.testing.assert_allclose(max(m["peak_abs_torque"]), np.abs(ts.tau).max())
    np.testing.assert_allclose(
        m["peak_actual_acceleration"], np.abs(ts.qdd_actual[:-1]).max(axis=0)
    )
    for png in ("overview.png", "path_3d.png", "joint_torque.png", "error_norm.png"):
        assert (out / png).stat().st_size > 10_000
    assert "tracking error max" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (None, "does not exist"),
        (": [unclosed", "not valid YAML"),
        (
            "rnn_controller:\n  ros__parameters:\n    alpah: 1.0\n",
            r"unknown key\(s\) \['alpah'\] in section 'rnn_controller'",
        ),
        ("/**:\n  ros__parameters:\n    robot: ur3\n", "unknown robot 'ur3'"),
    ],
)
def test_bad_scenarios_give_one_clear_error_and_exit_2(
    tmp_path: Path, capsys, content, match
) -> None:
    f = tmp_path / "s.yaml"
    if content is not None:
        f.write_text(content)
    assert main([str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rnn-sim: error: ")
    assert re.search(match, err), err
    assert len(err.strip().splitlines()) == 1


def test_timing_prints_the_split_before_the_closing_line(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    args = [str(short(tmp_path)), "--out", str(out), "--quiet", "--no-figures", "--timing"]
    assert main(args) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    split = re.fullmatch(
        r"  time per step \[µs\]: controller ([\d.]+), plant ([\d.]+), path \+ ω ([\d.]+), "
        r"recording ([\d.]+), loop (-?[\d.]+); total ([\d.]+) wall, ([\d.]+) CPU "
        r"\(CPU-bound speed ([\d.]+)×\)",
        lines[-2],
    )
    assert split, lines[-2]
    parts = [float(x) for x in split.groups()]
    assert all(x > 0 for x in parts[:4]) and parts[5] >= sum(parts[:4])
    assert re.match(r"  run time [\d.]+ s \([\d.]+x real time\); ", lines[-1])


def test_the_record_holds_each_instants_own_samples_whatever_the_chunk(monkeypatch) -> None:
    """The loop samples the path and ω a chunk of instants at a time; every row is what one
    evaluation at that instant gives (as the nodes evaluate them), and the run does not depend
    on where the chunks start."""
    from experiments import sim
    from experiments.scenario import load_scenario
    from experiments.timeseries import FIELDS

    sc = load_scenario(ROOT / "scenarios" / "puma_triangle_sine_plantside.yaml")
    sc.common["duration"] = 0.05
    whole = sim.run(sim.build_setup(sc))
    monkeypatch.setattr(sim, "CHUNK", 7)
    setup = sim.build_setup(sc)
    timing: dict[str, float] = {}
    chunked = sim.run(setup, timing=timing)
    assert len(chunked) == 50 and set(timing) == {*sim.TIMING_PARTS, "total"}
    for name in FIELDS:
        if name != "solve_time_us":
            np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name), name)
    for k in range(len(chunked)):
        t = (k * 1_000_000) * 1e-9
        assert chunked.t[k] == t
        np.testing.assert_array_equal(chunked.r_d[k], setup.path(t).r)
        np.testing.assert_array_equal(chunked.omega[k], setup.disturbance(t))
    assert np.all(np.abs(np.diff(chunked.omega, axis=0)) > 0)  # ω changes every instant


def test_rows_written_through_columns_count_once_marked() -> None:
    from experiments.timeseries import TimeSeriesBuilder, TimeSeriesError

    b = TimeSeriesBuilder(4, 2, 2)
    col = b.columns()
    col["t"][:3] = [0.0, 0.1, 0.2]
    col["q"][:3] = 1.0
    with pytest.raises(TimeSeriesError, match="no row was filled"):
        b.build()
    b.mark_filled(3)
    ts = b.build()
    assert len(ts) == 3 and np.all(ts.q == 1.0) and np.all(np.isnan(ts.qd))
    for bad in (5, -1, True):
        with pytest.raises(TimeSeriesError, match="mark_filled"):
            b.mark_filled(bad)


def test_duration_replaces_the_scenarios_and_a_bad_one_is_refused(tmp_path: Path, capsys) -> None:
    import numpy as np

    out = tmp_path / "out"
    args = [str(short(tmp_path)), "--out", str(out), "--quiet", "--no-figures"]
    assert main([*args, "--duration", "0.05"]) == 0
    ts = np.load(out / "timeseries.npz")
    assert ts["t"].size == 50  # 50 instants of 1 ms, whatever the file says
    capsys.readouterr()
    assert main([*args[:2], str(tmp_path / "o2"), "--quiet", "--duration", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rnn-sim: error: --duration must be a positive") and "-1" in err
