"""``rnn-sim``: the report it writes, and its errors."""

from __future__ import annotations

import json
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
    assert __import__("re").search(match, err), err
    assert len(err.strip().splitlines()) == 1
