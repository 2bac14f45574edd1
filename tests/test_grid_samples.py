"""The lock-step publishers' chunked sampling (node_suite.GridSamples): the same values, bit for
bit, as evaluating the path or ω one instant at a time, across chunk boundaries, off the grid,
and when the vectorised call fails."""

from __future__ import annotations

import numpy as np
import pytest

from disturbance_injector.disturbances import make_disturbance
from node_suite import GridSamples
from trajectory_publisher.paths import make_path

DT_NS = 1_000_000


@pytest.mark.parametrize("name", ["butterfly", "triangle", "circle"])
def test_chunks_of_a_path_equal_the_instant_by_instant_values(name: str) -> None:
    path = make_path(name)
    grid = GridSamples(path.sample, DT_NS, chunk=64)
    for k in [*range(0, 200), 1000, 1001, 5_000_000]:  # boundaries, a jump, a late instant
        t_ns = k * DT_NS
        (r, rd, rdd), j = grid.at(t_ns)
        one = path(max(0, t_ns) * 1e-9)
        assert np.array_equal(r[j], one.r) and np.array_equal(rd[j], one.rd), k
        assert np.array_equal(rdd[j], one.rdd), k


def test_an_instant_off_the_grid_starts_a_new_chunk_with_the_same_values() -> None:
    path = make_path("butterfly")
    grid = GridSamples(path.sample, DT_NS, chunk=16)
    grid.at(0)
    (r, _, _), j = grid.at(2_500_123)  # not a multiple of the period after the chunk's start
    assert j == 0 and grid.start_ns == 2_500_123
    assert np.array_equal(r[0], path(2_500_123 * 1e-9).r)


def test_chunks_of_a_disturbance_equal_the_instant_by_instant_values() -> None:
    w = make_disturbance("sine", 3)
    grid = GridSamples(w.sample, DT_NS, chunk=50)
    for k in range(0, 180):
        rows, j = grid.at(k * DT_NS)
        assert np.array_equal(rows[j], w(k * DT_NS * 1e-9)), k


def test_a_vectorised_call_that_fails_falls_back_to_the_single_instant() -> None:
    calls: list[int] = []

    def sample(ts: np.ndarray) -> np.ndarray:
        calls.append(ts.size)
        if ts.size > 1 and ts[-1] > 0.05:  # fails beyond 50 ms, as a path defined up to then
            raise ValueError("beyond the path")
        return ts[:, None] * 2.0

    grid = GridSamples(sample, DT_NS, chunk=100)
    rows, j = grid.at(10 * DT_NS)
    assert rows[j][0] == pytest.approx(0.02) and calls == [100, 1]
    assert grid.start_ns is None  # no chunk kept: the next instant tries again
