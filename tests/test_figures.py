"""Tests of experiments.timeseries (record, builder, .npz round trip) and experiments.figures."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from experiments.figures import COMPARE_QUANTITIES, FigureError, plot_compare, plot_run
from experiments.timeseries import (
    FIELDS,
    ExperimentError,
    TimeSeries,
    TimeSeriesBuilder,
    TimeSeriesError,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def limits_meta(n: int) -> dict[str, list[float]]:
    # Table 3 of the paper: position ±4 rad, velocity ±4 rad/s, acceleration ±4 rad/s²,
    # torque ±40 N·m
    lim: dict[str, list[float]] = {}
    for name, bound in (
        ("position", 4.0),
        ("velocity", 4.0),
        ("acceleration", 4.0),
        ("torque", 40.0),
    ):
        lim[f"{name}_lower"] = [-bound] * n
        lim[f"{name}_upper"] = [bound] * n
    return lim


def synthetic_run(
    m: int = 3, n: int = 6, rows: int = 400, *, with_lambda: bool = True, decay: float = 1.0
) -> TimeSeries:
    """A plausible-looking run made from closed-form signals (no controller involved)."""
    t = np.linspace(0.0, 20.0, rows)
    phase = np.arange(n)
    if m == 3:
        r_d = np.column_stack(
            [0.45 + 0.1 * np.sin(0.5 * t), -0.3 + 0.1 * np.cos(t), np.full(rows, 0.6318)]
        )
    else:
        r_d = np.column_stack([0.5 + 0.1 * np.cos(0.5 * t), 0.3 + 0.1 * np.sin(0.5 * t)])
    e = 0.1 * np.exp(-decay * t)[:, None] * np.linspace(1.0, -0.5, m)
    tau = 30.0 * np.sin(0.3 * t[:, None] + phase)
    lam2 = np.maximum(tau - 25.0, 0.0) if with_lambda else np.zeros((rows, n))
    rng = np.random.default_rng(0)
    return TimeSeries(
        t=t,
        q=0.5 * np.sin(0.2 * t[:, None] + phase),
        qd=3.0 * np.sin(0.5 * t[:, None] + phase) * np.exp(-0.1 * t)[:, None],
        qdd=np.clip(8.0 * np.cos(0.5 * t[:, None] + phase), -4.0, 4.0),
        tau=tau,
        r=r_d + e,
        r_d=r_d,
        omega=np.ones((rows, m)),
        lam1=rng.standard_normal((rows, m)),
        lam2=lam2,
        lam3=0.5 * lam2,
        status=np.zeros(rows, dtype=np.int8),
        iterations=np.full(rows, 12, dtype=np.int32),
        residual=np.full(rows, 1e-9),
        solve_time_us=np.full(rows, 35.0),
        meta={
            "scenario": "butterfly",
            "scheme": "(10)",
            "robot": "puma560" if m == 3 else "planar4",
            "joint_names": [f"j{i + 1}" for i in range(n)],
            "solver": {"name": "rnn", "mode": "euler"},
            "dt": 0.001,
            "limits": limits_meta(n),
        },
    )


def assert_png(path: Path, min_bytes: int = 5_000) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert len(data) > min_bytes, (path, len(data))
    assert 300 <= width <= 5000 and 300 <= height <= 3000, (path, width, height)
    return width, height


# --- TimeSeries -------------------------------------------------------------------------------


def test_round_trip(tmp_path: Path):
    ts = synthetic_run()
    written = ts.save(tmp_path / "run")
    assert written == tmp_path / "run.npz" and written.exists()
    back = TimeSeries.load(written)
    for name in FIELDS:
        a, b = getattr(ts, name), getattr(back, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert back.meta == ts.meta
    assert back.status.dtype == np.int8 and back.iterations.dtype == np.int32


def test_round_trip_keeps_nan_and_inf(tmp_path: Path):
    ts = synthetic_run(m=2, n=4, rows=10)
    ts.residual[3] = np.nan
    ts.meta["limits"]["torque_upper"] = [float("inf")] * 4
    back = TimeSeries.load(ts.save(tmp_path / "x.npz"))
    assert np.isnan(back.residual[3])
    assert back.meta["limits"]["torque_upper"] == [float("inf")] * 4


def test_error_and_helpers():
    ts = synthetic_run(rows=50)
    np.testing.assert_array_equal(ts.e, ts.r - ts.r_d)
    np.testing.assert_allclose(ts.error_norm, np.linalg.norm(ts.r - ts.r_d, axis=1))
    assert len(ts) == 50 and ts.n_joints == 6 and ts.task_dim == 3
    assert ts.joint_names == ["j1", "j2", "j3", "j4", "j5", "j6"]
    _lower, upper = ts.limits("torque")  # type: ignore[misc]
    np.testing.assert_array_equal(upper, [40.0] * 6)
    assert ts.limits("jerk") is None


def test_shape_mismatch_rejected():
    ts = synthetic_run(rows=20)
    arrays = {name: getattr(ts, name) for name in FIELDS}
    arrays["tau"] = arrays["tau"][:, :5]
    with pytest.raises(TimeSeriesError, match=r"tau must have shape \(20, 6\), got \(20, 5\)"):
        TimeSeries(**arrays, meta={})


def test_load_errors(tmp_path: Path):
    with pytest.raises(TimeSeriesError, match="cannot read"):
        TimeSeries.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "partial.npz", t=np.zeros(3))
    with pytest.raises(TimeSeriesError, match="lacks fields"):
        TimeSeries.load(tmp_path / "partial.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file at all")
    with pytest.raises(TimeSeriesError, match="cannot read"):
        TimeSeries.load(tmp_path / "junk.npz")


def test_meta_must_be_json(tmp_path: Path):
    ts = synthetic_run(rows=5)
    ts.meta["bad"] = object()
    with pytest.raises(TimeSeriesError, match="JSON"):
        ts.save(tmp_path / "bad.npz")
    assert issubclass(TimeSeriesError, ExperimentError)
    assert issubclass(ExperimentError, ValueError)


def test_builder_fills_and_truncates():
    b = TimeSeriesBuilder(100, 4, 2, meta={"scenario": "circle"})
    for k in range(7):
        b.set_row(
            k, t=0.01 * k, q=np.full(4, k), r=[0.5, 0.3], r_d=[0.5, 0.3], status=1, iterations=k
        )
    ts = b.build()
    assert len(ts) == 7
    np.testing.assert_allclose(ts.t, 0.01 * np.arange(7))
    np.testing.assert_array_equal(ts.q[:, 0], np.arange(7))
    assert ts.status.dtype == np.int8 and np.all(ts.status == 1)
    np.testing.assert_array_equal(ts.iterations, np.arange(7))
    assert np.all(np.isnan(ts.tau))  # never set: NaN, not a silent zero
    assert np.all(ts.lam2 == 0.0) and np.all(ts.omega == 0.0)
    assert ts.meta == {"scenario": "circle"}


def test_builder_errors():
    b = TimeSeriesBuilder(3, 2, 2)
    with pytest.raises(TimeSeriesError, match="no row was filled"):
        b.build()
    with pytest.raises(TimeSeriesError, match="outside 0"):
        b.set_row(3, t=0.0)
    with pytest.raises(TimeSeriesError, match="must set t"):
        b.set_row(0, q=[0.0, 0.0])
    with pytest.raises(TimeSeriesError, match=r"unknown fields \['torque'\]"):
        b.set_row(0, t=0.0, torque=[0.0, 0.0])
    with pytest.raises(TimeSeriesError, match=r"q must have shape \(2,\)"):
        b.set_row(0, t=0.0, q=[0.0, 0.0, 0.0])
    b.set_row(0, t=0.0)
    b.set_row(2, t=0.2)
    with pytest.raises(TimeSeriesError, match=r"rows \[1\] are empty"):
        b.build()
    with pytest.raises(TimeSeriesError, match="positive integer"):
        TimeSeriesBuilder(0, 2, 2)


# --- figures ----------------------------------------------------------------------------------

SPATIAL_FILES = [
    "overview.png",
    "path_3d.png",
    "path_xy.png",
    "error.png",
    "joint_velocity.png",
    "joint_acceleration.png",
    "joint_torque.png",
    "error_norm.png",
]


@pytest.fixture(scope="module")
def spatial_plots(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    out = tmp_path_factory.mktemp("spatial")
    return plot_run(synthetic_run(), out, title="synthetic butterfly")


def test_plot_run_writes_every_panel(spatial_plots: list[Path]):
    names = [p.name for p in spatial_plots]
    assert names == [*SPATIAL_FILES, "lambda.png"]
    sizes = {p.name: assert_png(p) for p in spatial_plots}
    ov_w, ov_h = sizes["overview.png"]
    assert ov_w > 4 * ov_h  # one row of six panels


def test_lambda_panel_only_when_nonzero(tmp_path: Path):
    written = plot_run(synthetic_run(m=2, n=4, with_lambda=False), tmp_path)
    names = [p.name for p in written]
    assert "lambda.png" not in names and not (tmp_path / "lambda.png").exists()
    assert "path_3d.png" not in names  # planar run: no 3-D panel
    assert names == [n for n in SPATIAL_FILES if n != "path_3d.png"]
    for p in written:
        assert_png(p)


def test_plot_run_from_loaded_file(tmp_path: Path):
    ts = TimeSeries.load(synthetic_run(m=2, n=4, rows=50).save(tmp_path / "run.npz"))
    written = plot_run(ts, tmp_path / "figs")
    assert (tmp_path / "figs" / "lambda.png") in written


@pytest.mark.parametrize("quantity", COMPARE_QUANTITIES)
def test_plot_compare(tmp_path: Path, quantity: str):
    runs = {
        "scheme (10)": synthetic_run(rows=200),
        "scheme (22)": synthetic_run(rows=150, decay=0.1),
    }
    out = plot_compare(
        runs, tmp_path / "cmp" / f"{quantity}.png", quantity=quantity, title="comparison"
    )
    assert out.exists()
    assert_png(out)


def test_plot_errors(tmp_path: Path):
    with pytest.raises(FigureError, match="unknown quantity 'speed'"):
        plot_compare({"a": synthetic_run(rows=10)}, tmp_path / "x.png", quantity="speed")
    with pytest.raises(FigureError, match="no runs"):
        plot_compare({}, tmp_path / "x.png")
    with pytest.raises(FigureError, match="differ in size"):
        plot_compare(
            {"a": synthetic_run(rows=10), "b": synthetic_run(m=2, n=4, rows=10)},
            tmp_path / "x.png",
            quantity="joint_torque",
        )
    with pytest.raises(FigureError, match="at least 2 samples"):
        plot_run(synthetic_run(rows=1), tmp_path)


# --- the robot's actual acceleration, its metrics and figure; the 3-D path's axes -------------


def test_actual_acceleration_is_derived_from_consecutive_velocities_when_not_given():
    ts = synthetic_run(rows=30)
    expected = (ts.qd[1:] - ts.qd[:-1]) / 0.001  # meta dt, not the rows' own spacing
    ts2 = synthetic_run(rows=30)
    ts2.t = 0.001 * np.arange(30)
    derived = TimeSeries(**{k: getattr(ts2, k) for k in FIELDS if k != "qdd_actual"}, meta=ts2.meta)
    np.testing.assert_array_equal(derived.qdd_actual[:-1], expected)
    assert np.all(np.isnan(derived.qdd_actual[-1]))
    # irregular stamps (not one period apart): their own differences
    assert np.allclose(ts.qdd_actual[:-1], (ts.qd[1:] - ts.qd[:-1]) / np.diff(ts.t)[:, None])


def test_version_1_files_load_with_the_actual_acceleration_derived(tmp_path: Path):
    import json

    ts = synthetic_run(rows=12)
    arrays = {name: getattr(ts, name) for name in FIELDS if name != "qdd_actual"}
    np.savez(
        tmp_path / "v1.npz",
        meta=np.array(json.dumps(ts.meta)),
        format_version=np.array(1),
        **arrays,
    )
    back = TimeSeries.load(tmp_path / "v1.npz")
    np.testing.assert_array_equal(back.qdd_actual, ts.qdd_actual)


def test_actual_acceleration_metrics_skip_the_last_step_a_bag_cannot_hold():
    from experiments.metrics import compute_metrics

    ts = synthetic_run(rows=40)
    ts.qdd_actual = np.zeros_like(ts.qdd)
    ts.qdd_actual[7, 2] = -5.5  # 1.5 past the −4 rad/s² bound
    ts.qdd_actual[-1, 0] = 50.0  # last row: not counted
    m = compute_metrics(ts)
    assert m["peak_actual_acceleration"] == [0.0, 0.0, 5.5, 0.0, 0.0, 0.0]
    assert m["max_violation"]["actual_acceleration"] == pytest.approx(1.5)
    assert m["max_violation"]["acceleration"] == 0.0  # the commanded θ̈ stays in the box
    ts.qdd_actual[:-1] = np.nan  # a bag of one instant, or NaN-only: zero, not NaN
    assert compute_metrics(ts)["peak_actual_acceleration"] == [0.0] * 6


def test_acceleration_panel_draws_the_actual_beside_the_commanded():
    from experiments.figures import _joint_panel, _new_figure

    ts = synthetic_run(rows=50)
    ts.qdd_actual = ts.qdd + 0.5
    ax = _new_figure(5, 4).add_subplot(1, 1, 1)
    _joint_panel("joint_acceleration")(ax, ts)
    lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == len(ts)]
    assert len(lines) == 2 * ts.n_joints
    dotted = [ln for ln in lines if ln.get_linestyle() == ":"]
    np.testing.assert_array_equal(np.column_stack([ln.get_ydata() for ln in dotted]), ts.qdd_actual)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "commanded" in labels and "actual" in labels


@pytest.mark.parametrize("z_wiggle", [0.0, 2e-5])
def test_path_3d_has_equal_axis_spans_so_a_flat_path_looks_flat(z_wiggle: float):
    from experiments.figures import _MIN_PATH_SPAN, _new_figure, _panel_path_3d

    ts = synthetic_run(rows=200)
    ts.r[:, 2] = ts.r_d[:, 2] + z_wiggle * np.sin(np.arange(200))
    ax = _new_figure(5, 4).add_subplot(1, 1, 1, projection="3d")
    _panel_path_3d(ax, ts)
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    data = np.vstack([ts.r, ts.r_d])
    assert spans == pytest.approx([max(np.ptp(data, axis=0).max(), _MIN_PATH_SPAN)] * 3, rel=1e-9)
    assert spans[2] > 1000 * z_wiggle
