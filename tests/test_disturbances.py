"""Tests of disturbance_injector.disturbances: paper formulas (Figures 3–6), reproducibility."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from disturbance_injector import (
    DISTURBANCES,
    Disturbance,
    DisturbanceError,
    RandomDisturbance,
    make_disturbance,
)

TS = np.linspace(0.0, 20.0, 2001)


# --- paper values (Section 4.1.3 and Figure 6 captions) ---------------------------------------


def test_linear_at_two_seconds():
    np.testing.assert_allclose(make_disturbance("linear", 3)(2.0), [0.06, 0.04, 0.02], atol=1e-16)
    np.testing.assert_allclose(make_disturbance("linear", 2)(2.0), [0.06, 0.04], atol=1e-16)


def test_sine_paper_formula():
    t = 1.3
    expected = [0.01 * math.sin(2 * t), 0.01 * math.cos(0.5 * t), 0.01 * math.sin(t)]
    np.testing.assert_allclose(make_disturbance("sine", 3)(t), expected, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(make_disturbance("sine", 2)(t), expected[:2], rtol=1e-14)
    # at t = 0: [0, 0.01, 0]
    np.testing.assert_allclose(make_disturbance("sine", 3)(0.0), [0.0, 0.01, 0.0], atol=1e-18)


def test_exponential_paper_formula():
    t = 2.0
    expected = [0.35 * math.exp(-0.5 * t), 0.15 * math.exp(-0.8 * t), 0.1 * math.exp(-t)]
    np.testing.assert_allclose(make_disturbance("exponential", 3)(t), expected, rtol=1e-15)
    np.testing.assert_allclose(make_disturbance("exponential", 3)(0.0), [0.35, 0.15, 0.1])


def test_constant_and_none():
    np.testing.assert_array_equal(make_disturbance("constant", 3)(5.0), [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(
        make_disturbance("constant", 2, amplitude=[0.5, -2])(5.0), [0.5, -2.0]
    )
    np.testing.assert_array_equal(make_disturbance("none", 3).sample(TS), np.zeros((TS.size, 3)))


def test_random_is_in_unit_interval():
    w = make_disturbance("random", 3).sample(TS)
    assert w.shape == (TS.size, 3)
    assert np.all(w >= 0.0) and np.all(w < 1.0)
    assert 0.4 < w.mean() < 0.6


def test_overridden_parameters():
    w = make_disturbance("sine", 2, amplitude=0.2, frequency=[1.0, 3.0], phase=0.0)
    np.testing.assert_allclose(w(0.7), [0.2 * math.sin(0.7), 0.2 * math.sin(2.1)], rtol=1e-15)
    w = make_disturbance("exponential", 2, amplitude=[1.0, 2.0], rate=2.0)
    np.testing.assert_allclose(w(1.0), [math.exp(-2.0), 2 * math.exp(-2.0)], rtol=1e-15)
    w = make_disturbance("linear", 3, rate=[1.0, 0.0, -1.0])
    np.testing.assert_allclose(w(3.0), [3.0, 0.0, -3.0])
    w = make_disturbance("random", 2, low=[-1.0, 5.0], high=[1.0, 6.0])
    v = w.sample(TS)
    assert np.all((v[:, 0] >= -1) & (v[:, 0] < 1) & (v[:, 1] >= 5) & (v[:, 1] < 6))


# --- start_time --------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", DISTURBANCES)
def test_start_time_shifts_and_gates(kind):
    late = make_disturbance(kind, 3, start_time=2.5)
    early = make_disturbance(kind, 3)
    before = TS[TS < 2.5]
    np.testing.assert_array_equal(late.sample(before), np.zeros((before.size, 3)))
    after = np.array([2.5, 3.0, 7.25, 19.0])
    np.testing.assert_allclose(late.sample(after), early.sample(after - 2.5), rtol=1e-12)


def test_linear_start_time_value():
    w = make_disturbance("linear", 3, start_time=1.0)
    np.testing.assert_allclose(w(3.0), [0.06, 0.04, 0.02], atol=1e-16)
    np.testing.assert_array_equal(w(0.999), [0.0, 0.0, 0.0])


# --- purity and reproducibility ---------------------------------------------------------------


@pytest.mark.parametrize("kind", DISTURBANCES)
def test_call_equals_sample_bit_for_bit(kind):
    w = make_disturbance(kind, 3)
    batch = w.sample(TS)
    for k in (0, 1, 999, 2000):
        np.testing.assert_array_equal(w(float(TS[k])), batch[k])


def test_random_reproducible_without_state():
    a = make_disturbance("random", 3, seed=11)
    b = make_disturbance("random", 3, seed=11)
    forward = a.sample(TS)
    # a fresh object, queried in reverse and out of order, gives the same values
    backward = np.array([b(float(t)) for t in TS[::-1]])[::-1]
    np.testing.assert_array_equal(forward, backward)


def test_random_same_in_another_process():
    times = [0.0, 0.0015, 0.123, 7.77, 19.999]
    code = (
        "import numpy as np; from disturbance_injector import make_disturbance; "
        "w = make_disturbance('random', 3, seed=5); "
        f"print(repr(w.sample(np.array({times!r})).tolist()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
        cwd=Path(__file__).resolve().parents[1],
    ).stdout
    here = make_disturbance("random", 3, seed=5).sample(np.array(times)).tolist()
    assert json.loads(out) == here


def test_random_seed_dependence():
    a = make_disturbance("random", 3, seed=0).sample(TS)
    b = make_disturbance("random", 3, seed=1).sample(TS)
    assert not np.any(np.all(a == b, axis=1))


def test_random_piecewise_constant_per_period():
    w = make_disturbance("random", 2, seed=3, period=0.01)
    inside = w.sample([0.0200, 0.0250, 0.0299])
    np.testing.assert_array_equal(inside[0], inside[1])
    np.testing.assert_array_equal(inside[0], inside[2])
    assert not np.array_equal(w(0.0300), inside[0])
    # a time meant to be on a boundary stays in its period despite round-off (3 × 0.01)
    np.testing.assert_array_equal(w(3 * 0.01), w(0.0305))
    assert isinstance(w, RandomDisturbance)
    np.testing.assert_array_equal(w.period_index(np.array([0.0, 0.0099, 0.01, 0.03])), [0, 0, 1, 3])


def test_random_value_is_the_documented_draw():
    w = make_disturbance("random", 3, seed=9, period=0.001)
    expected = np.random.default_rng([9, 1234]).random(3)
    np.testing.assert_array_equal(w(1.2345), expected)


@settings(max_examples=40, deadline=None)
@given(
    kind=st.sampled_from(DISTURBANCES),
    dim=st.sampled_from([2, 3]),
    t=st.floats(min_value=-50.0, max_value=50.0, allow_nan=False),
)
def test_pure_function_of_time(kind, dim, t):
    w1 = make_disturbance(kind, dim, seed=2) if kind == "random" else make_disturbance(kind, dim)
    w2 = make_disturbance(kind, dim, seed=2) if kind == "random" else make_disturbance(kind, dim)
    v = w1(t)
    assert v.shape == (dim,) and v.dtype == np.float64
    assert np.all(np.isfinite(v))
    np.testing.assert_array_equal(v, w2(t))
    np.testing.assert_array_equal(v, w1(t))


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kind", "dim", "params", "match"),
    [
        ("wind", 3, {}, "unknown disturbance kind 'wind'; known kinds: none, constant, random"),
        ("sine", 4, {}, "default amplitude exists only for dim 2 or 3"),
        ("linear", 1, {}, "exists only for dim 2 or 3"),
        ("sine", 0, {}, "positive integer"),
        ("constant", 3, {"amplitude": [1.0, 2.0]}, r"length dim = 3, got shape \(2,\)"),
        ("exponential", 2, {"amplitude": [0.1, 0.2, 0.3]}, "length dim = 2"),
        ("sine", 3, {"frequency": [1.0, math.nan, 1.0]}, "frequency must be finite"),
        ("constant", 2, {"amplitude": math.nan}, "amplitude must be finite"),
        ("random", 3, {"period": 0.0}, "period must be > 0"),
        ("random", 3, {"period": math.nan}, "period must be finite"),
        ("random", 3, {"seed": -1}, "seed must be a non-negative integer"),
        ("random", 3, {"low": 1.0, "high": 0.5}, "need low < high"),
        ("linear", 3, {"start_time": math.inf}, "start_time must be finite"),
        ("linear", 3, {"slope": 1.0}, r"unknown parameters \['slope'\]"),
    ],
)
def test_bad_input(kind, dim, params, match):
    with pytest.raises(DisturbanceError, match=match):
        make_disturbance(kind, dim, **params)


def test_explicit_vectors_allow_other_dims():
    w = make_disturbance("linear", 4, rate=[1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(w(1.0), [1.0, 2.0, 3.0, 4.0])
    assert make_disturbance("constant", 6)(0.0).shape == (6,)


def test_nan_time_rejected():
    with pytest.raises(DisturbanceError, match="finite"):
        make_disturbance("sine", 3)(math.nan)


def test_registry_and_types():
    assert DISTURBANCES == ("none", "constant", "random", "sine", "exponential", "linear")
    assert issubclass(DisturbanceError, ValueError)
    for kind in DISTURBANCES:
        w = make_disturbance(kind, 2)
        assert isinstance(w, Disturbance)
        assert w.kind == kind and w.dim == 2
