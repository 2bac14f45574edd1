"""Tests of trajectory_publisher.paths: paper formulas (20), (21), (23), derivatives, user paths."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajectory_publisher import (
    PATHS,
    Butterfly,
    CallablePath,
    Circle,
    PathError,
    PathSample,
    SampledPath,
    Triangle,
    make_path,
)

ANALYTIC = ("butterfly", "triangle", "circle")
TS = np.linspace(0.0, 20.0, 401)


def fd_derivatives(path, ts, h=1e-5):
    """Central differences of path.sample positions (first) and velocities (second)."""
    r_p, rd_p, _ = path.sample(ts + h)
    r_m, rd_m, _ = path.sample(ts - h)
    return (r_p - r_m) / (2 * h), (rd_p - rd_m) / (2 * h)


# --- paper formulas ---------------------------------------------------------------------------


def test_butterfly_matches_eq20():
    t = 1.7
    a, b = math.cos(0.5 * t), math.cos(2 * t)
    expected = [
        0.05 * math.sin(0.5 * t) * (math.exp(a) - 2 * b) + 0.4521,
        0.05 * math.cos(0.5 * t) * (math.exp(a) - 2 * b) - 0.3,
        0.6318,
    ]
    np.testing.assert_allclose(Butterfly()(t).r, expected, rtol=0, atol=1e-15)


def test_triangle_matches_eq21():
    t = 3.3
    rho = 2 * math.pi * t / 10
    expected = [
        0.075 * math.sin(rho) - 0.0325 * math.cos(2 * rho) + 0.48,
        0.075 * math.cos(rho) - 0.0325 * math.sin(2 * rho) - 0.10,
        0.6,
    ]
    np.testing.assert_allclose(Triangle()(t).r, expected, rtol=0, atol=1e-15)


def test_circle_matches_eq23():
    t = 2.5
    expected = [0.5 + 0.1 * math.cos(0.5 * t), 0.3 + 0.1 * math.sin(0.5 * t)]
    np.testing.assert_allclose(Circle()(t).r, expected, rtol=0, atol=1e-15)


def test_paper_values_at_zero():
    # butterfly r(0): sin 0 = 0, cos 0 = 1, e^1 − 2 = 0.71828…
    np.testing.assert_allclose(
        Butterfly()(0.0).r, [0.4521, -0.3 + 0.05 * (math.e - 2), 0.6318], atol=1e-15
    )
    np.testing.assert_allclose(Triangle()(0.0).r, [0.4475, -0.025, 0.6], atol=1e-15)
    np.testing.assert_allclose(Circle()(0.0).r, [0.6, 0.3], atol=1e-15)


@pytest.mark.parametrize(
    ("name", "period"), [("butterfly", 4 * math.pi), ("triangle", 10.0), ("circle", 4 * math.pi)]
)
def test_paths_are_periodic(name, period):
    path = make_path(name)
    for a, b in zip(path.sample(TS), path.sample(TS + period), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


# --- derivatives ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ANALYTIC)
def test_analytic_derivatives_match_finite_differences(name):
    path = make_path(name)
    _, rd, rdd = path.sample(TS)
    rd_fd, rdd_fd = fd_derivatives(path, TS)
    np.testing.assert_allclose(rd, rd_fd, rtol=0, atol=1e-8)
    np.testing.assert_allclose(rdd, rdd_fd, rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", ANALYTIC)
def test_derivatives_with_parameters(name):
    path = make_path(name, scale=1.7, time_scale=2.3)
    base = make_path(name)
    r, rd, rdd = path.sample(TS)
    rb, rdb, rddb = base.sample(2.3 * TS)
    np.testing.assert_allclose(r - path.center, 1.7 * (rb - base.center), atol=1e-14)
    np.testing.assert_allclose(rd, 1.7 * 2.3 * rdb, atol=1e-13)
    np.testing.assert_allclose(rdd, 1.7 * 2.3**2 * rddb, atol=1e-12)
    rd_fd, rdd_fd = fd_derivatives(path, TS)
    np.testing.assert_allclose(rd, rd_fd, atol=1e-7)
    np.testing.assert_allclose(rdd, rdd_fd, atol=1e-7)


@settings(max_examples=50, deadline=None)
@given(t=st.floats(min_value=-100.0, max_value=100.0, allow_nan=False))
def test_velocity_is_derivative_of_position_everywhere(t):
    for name in ANALYTIC:
        path = make_path(name)
        h = 1e-5
        fd = (path(t + h).r - path(t - h).r) / (2 * h)
        np.testing.assert_allclose(path(t).rd, fd, atol=1e-8)


# --- evaluation API ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ANALYTIC)
def test_call_equals_sample_bit_for_bit(name):
    path = make_path(name)
    r, rd, rdd = path.sample(TS)
    for k in (0, 7, 200, 400):
        s = path(float(TS[k]))
        assert isinstance(s, PathSample)
        assert s.r.shape == (path.dim,)
        np.testing.assert_array_equal(s.r, r[k])
        np.testing.assert_array_equal(s.rd, rd[k])
        np.testing.assert_array_equal(s.rdd, rdd[k])


def test_shapes_and_dims():
    assert make_path("butterfly").dim == 3
    assert make_path("triangle").dim == 3
    assert make_path("circle").dim == 2
    r, rd, rdd = make_path("circle").sample(TS)
    assert r.shape == rd.shape == rdd.shape == (TS.size, 2)
    assert r.dtype == np.float64


def test_center_override():
    path = make_path("circle", center=[0.0, 0.0])
    np.testing.assert_allclose(path(0.0).r, [0.1, 0.0], atol=1e-15)


def test_non_finite_time_rejected():
    with pytest.raises(PathError, match="finite"):
        make_path("butterfly")(float("nan"))
    with pytest.raises(PathError, match="1-D"):
        make_path("butterfly").sample(np.zeros((2, 2)))


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"scale": 0.0}, "scale must be > 0"),
        ({"time_scale": float("nan")}, "time_scale must be finite"),
        ({"center": [0.0, 0.0]}, r"center must have shape \(3,\)"),
        ({"center": [0.0, np.nan, 0.0]}, "center must be finite"),
        ({"radius": 1.0}, "unknown parameters"),
    ],
)
def test_bad_parameters(params, match):
    with pytest.raises(PathError, match=match):
        make_path("butterfly", **params)


def test_unknown_name_lists_known():
    with pytest.raises(PathError, match="known paths: butterfly, triangle, circle, sampled"):
        make_path("spiral")
    assert PATHS == ("butterfly", "triangle", "circle", "sampled")


def test_path_error_is_value_error():
    assert issubclass(PathError, ValueError)


# --- CallablePath -----------------------------------------------------------------------------


def test_callable_path_with_numerical_derivatives():
    circle = Circle()
    path = CallablePath(lambda t: circle(t).r)
    assert path.dim == 2
    r, rd, rdd = path.sample(TS)
    r_ex, rd_ex, rdd_ex = circle.sample(TS)
    np.testing.assert_array_equal(r, r_ex)
    np.testing.assert_allclose(rd, rd_ex, atol=1e-9)
    np.testing.assert_allclose(rdd, rdd_ex, atol=1e-6)


def test_callable_path_uses_given_derivatives():
    circle = Circle()
    path = CallablePath(
        lambda t: circle(t).r, lambda t: circle(t).rd, lambda t: circle(t).rdd, dim=2
    )
    for a, b in zip(path.sample(TS), circle.sample(TS), strict=True):
        np.testing.assert_array_equal(a, b)


def test_callable_path_velocity_only():
    bf = Butterfly()
    path = CallablePath(lambda t: bf(t).r, rd=lambda t: bf(t).rd, dim=3)
    _, rd, rdd = path.sample(TS)
    _, rd_ex, rdd_ex = bf.sample(TS)
    np.testing.assert_array_equal(rd, rd_ex)
    np.testing.assert_allclose(rdd, rdd_ex, atol=1e-7)


def test_callable_path_errors():
    with pytest.raises(PathError, match="callable"):
        CallablePath(3.0)  # type: ignore[arg-type]
    with pytest.raises(PathError, match=r"returned shape \(2,\), expected \(3,\)"):
        CallablePath(lambda t: [t, t], dim=3)(0.0)
    with pytest.raises(PathError, match="not finite"):
        CallablePath(lambda t: [math.nan, t], dim=2)(0.0)
    with pytest.raises(PathError, match="positive integer"):
        CallablePath(lambda t: [t], dim=0)
    with pytest.raises(PathError, match="step must be > 0"):
        CallablePath(lambda t: [t], step=0.0)


# --- SampledPath ------------------------------------------------------------------------------

KNOT_T = np.array([0.0, 0.5, 1.3, 2.0, 3.1, 4.0])
KNOT_P = np.column_stack([np.sin(KNOT_T), np.cos(KNOT_T), 0.1 * KNOT_T**2])


def test_sampled_reproduces_knots():
    path = SampledPath(KNOT_T, KNOT_P)
    r, _, _ = path.sample(KNOT_T)
    np.testing.assert_allclose(r, KNOT_P, atol=1e-14)
    assert path.dim == 3


@pytest.mark.parametrize("bc_type", ["clamped", "natural", "not-a-knot"])
def test_sampled_is_c2_at_interior_knots(bc_type):
    path = SampledPath(KNOT_T, KNOT_P, bc_type=bc_type)
    eps = 1e-9
    for tk in KNOT_T[1:-1]:
        left = path.sample([tk - eps])
        right = path.sample([tk + eps])
        for a, b in zip(left, right, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-6)


def test_sampled_derivatives_match_finite_differences():
    path = SampledPath(KNOT_T, KNOT_P)
    ts = np.linspace(0.01, 3.99, 157)
    _, rd, rdd = path.sample(ts)
    rd_fd, rdd_fd = fd_derivatives(path, ts, h=1e-6)
    np.testing.assert_allclose(rd, rd_fd, atol=1e-7)
    np.testing.assert_allclose(rdd, rdd_fd, atol=1e-5)


def test_sampled_holds_outside_knots():
    path = SampledPath(KNOT_T, KNOT_P)
    r, rd, rdd = path.sample([-1.0, 4.5, 100.0])
    np.testing.assert_array_equal(r[0], KNOT_P[0])
    np.testing.assert_array_equal(r[1], KNOT_P[-1])
    np.testing.assert_array_equal(r[2], KNOT_P[-1])
    assert np.all(rd == 0.0) and np.all(rdd == 0.0)
    # clamped ends: the velocity is continuous into the hold
    np.testing.assert_allclose(path(4.0).rd, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("times", "points", "match"),
    [
        ([0.0, 1.0, 1.0], np.zeros((3, 2)), "strictly increasing"),
        ([0.0, 2.0, 1.0], np.zeros((3, 2)), r"times\[1\] = 2.0 is followed by times\[2\] = 1.0"),
        ([0.0], np.zeros((1, 2)), "at least 2"),
        ([0.0, 1.0], np.zeros((3, 2)), r"shape \(N, dim\)"),
        ([0.0, math.nan], np.zeros((2, 2)), "NaN"),
        ([0.0, 1.0], [[0.0, 0.0], [math.nan, 1.0]], r"NaN or inf at rows \[1\]"),
    ],
)
def test_sampled_bad_input(times, points, match):
    with pytest.raises(PathError, match=match):
        SampledPath(times, points)


def test_sampled_bad_bc_type():
    with pytest.raises(PathError, match="bc_type"):
        SampledPath([0.0, 1.0], [[0.0], [1.0]], bc_type="periodic")


def test_make_sampled_from_arrays_and_csv(tmp_path: FilePath):
    direct = make_path("sampled", times=KNOT_T, points=KNOT_P)
    csv = tmp_path / "knots.csv"
    lines = ["t,x,y,z"] + [
        ",".join(repr(float(v)) for v in (t, *p)) for t, p in zip(KNOT_T, KNOT_P, strict=True)
    ]
    csv.write_text("\n".join(lines) + "\n", encoding="utf-8")
    from_file = make_path("sampled", file=csv)
    ts = np.linspace(-0.5, 4.5, 77)
    for a, b in zip(direct.sample(ts), from_file.sample(ts), strict=True):
        np.testing.assert_array_equal(a, b)


def test_csv_without_header_2d(tmp_path: FilePath):
    csv = tmp_path / "planar.csv"
    csv.write_text("# planar waypoints\n0,0.5,0.3\n1,0.6,0.3\n2,0.6,0.4\n", encoding="utf-8")
    path = make_path("sampled", file=str(csv))
    assert path.dim == 2
    np.testing.assert_allclose(path(1.0).r, [0.6, 0.3], atol=1e-15)


def test_csv_errors(tmp_path: FilePath):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n1,2\n", encoding="utf-8")
    with pytest.raises(PathError, match="expected columns t,x,y or t,x,y,z"):
        make_path("sampled", file=bad)
    bad.write_text("t,x,y\n0,1,2\n1,oops,3\n", encoding="utf-8")
    with pytest.raises(PathError, match="data row 2 is not numeric"):
        make_path("sampled", file=bad)
    with pytest.raises(PathError, match="cannot read"):
        make_path("sampled", file=tmp_path / "missing.csv")
    with pytest.raises(PathError, match="either 'file' or both"):
        make_path("sampled")
    with pytest.raises(PathError, match="both 'times' and 'points'"):
        make_path("sampled", times=[0.0, 1.0])
