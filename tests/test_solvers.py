"""The RNN (15) against exact QP solvers, and the behaviour of every solver on bad instances."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from qp_instances import random_any, random_feasible, random_vertex

from rnn_controller import QP10, RNNSettings, Status, kkt_residual, solve, solve_qp10
from rnn_controller.exact import solve_exact

ROOT = Path(__file__).resolve().parent.parent


def active_set(qp: QP10, x: np.ndarray, tol: float = 1e-7) -> tuple:
    Mx = qp.M @ x
    box = tuple(np.where(x <= qp.lower + tol, -1, np.where(x >= qp.upper - tol, 1, 0)))
    rows = tuple(np.where(Mx >= qp.b1 - tol, 1, np.where(Mx <= -qp.b2 + tol, -1, 0)))
    return box, rows


def assert_matches_exact(qp: QP10, r, e) -> None:
    assert r.status == Status.SOLVED, (r.status, r.iterations, r.residual)
    assert e.status == Status.SOLVED
    scale = max(1.0, np.linalg.norm(e.qdd))
    assert np.linalg.norm(r.qdd - e.qdd) <= 1e-6 * scale
    assert active_set(qp, r.qdd) == active_set(qp, e.qdd)
    for lam in r.lambdas[1:]:
        assert np.all(lam >= 0.0)
    assert r.residual <= 1e-8


def test_exact_backends_agree_and_are_kkt_points() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        qp = random_feasible(rng, tight=False)
        ref = solve_exact(qp, "daqp")
        assert ref.status == Status.SOLVED and ref.residual < 1e-9
        for backend, tol in (("quadprog", 1e-9), ("proxsuite", 1e-6)):
            other = solve_exact(qp, backend)
            assert other.status == Status.SOLVED, backend
            scale = max(1.0, np.linalg.norm(ref.qdd))
            np.testing.assert_allclose(other.qdd, ref.qdd, atol=tol * scale)
            for a, b in zip(other.lambdas, ref.lambdas):
                np.testing.assert_allclose(a, b, atol=1e3 * tol * max(1.0, np.abs(b).max()))


def test_daqp_solves_degenerate_instances() -> None:
    # Optima on several tight constraints at once: the oracle of the RNN tests must cope
    # (quadprog refuses some of these as "constraints are inconsistent").
    rng = np.random.default_rng(17)
    for _ in range(300):
        qp = random_feasible(rng)
        ref = solve_exact(qp, "daqp")
        assert ref.status == Status.SOLVED and ref.residual < 1e-9


@pytest.mark.parametrize("polish", [True, False], ids=["polish", "network-only"])
def test_rnn_converges_to_the_exact_solution_on_random_instances(polish: bool) -> None:
    rng = np.random.default_rng(2024)
    count = 3000 if polish else 300
    cfg = RNNSettings(polish=polish, max_iter=200_000)
    for _ in range(count):
        qp = random_feasible(rng)
        assert_matches_exact(qp, solve(qp, "rnn", settings=cfg), solve_exact(qp))


@pytest.fixture(scope="module")
def recorded():
    from experiments.instances import record_instances

    out = []
    for name in ("puma_butterfly", "puma_triangle_constant", "planar_circle"):
        out += record_instances(ROOT / "scenarios" / f"{name}.yaml", duration=3.0, every=3)
    return out


def test_rnn_matches_exact_on_instances_recorded_along_real_runs(recorded) -> None:
    solved = infeasible = 0
    warm = None
    for inst in recorded:
        e = solve_exact(inst.qp)
        r = solve(inst.qp, "rnn", warm)
        warm = r
        if e.status == Status.INFEASIBLE:
            assert r.status == Status.INFEASIBLE
            infeasible += 1
            continue
        assert_matches_exact(inst.qp, r, e)
        solved += 1
    assert solved > 500 and infeasible > 0  # the PUMA runs start infeasible (start off the path)


def test_torque_bounds_are_active_somewhere_along_the_recorded_runs(recorded) -> None:
    # Guards the test above against passing only on instances where the torque rows are idle.
    n_active = sum(
        any(active_set(i.qp, solve_exact(i.qp).qdd)[1])
        for i in recorded
        if solve_exact(i.qp).status == Status.SOLVED
    )
    assert n_active > 8


def _in_bounds(qp: QP10, x: np.ndarray, tol: float = 1e-6) -> bool:
    Mx = qp.M @ x
    return bool(
        np.all(x >= qp.lower - tol)
        and np.all(x <= qp.upper + tol)
        and np.all(Mx <= qp.b1 + tol * max(1, np.abs(qp.b1).max()))
        and np.all(-Mx <= qp.b2 + tol * max(1, np.abs(qp.b2).max()))
    )


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), solver=st.sampled_from(["rnn", "exact"]))
def test_every_output_respects_the_box_and_the_torque_rows(seed: int, solver: str) -> None:
    qp = random_any(np.random.default_rng(seed))
    r = solve(qp, solver)
    assert np.all(np.isfinite(r.qdd))
    if r.fallback.endswith("torque_first"):
        # box ∩ torque rows empty: the torque rows win
        Mx = qp.M @ r.qdd
        assert np.all(Mx <= qp.b1 + 1e-6) and np.all(-Mx <= qp.b2 + 1e-6)
    else:
        assert _in_bounds(qp, r.qdd)
    if r.status == Status.SOLVED:
        assert r.residual < 1e-8


def test_vertex_instances_are_handled_by_the_documented_policy() -> None:
    # Feasible set = one point: the network may not settle within its budget; the solver then
    # says NOT_CONVERGED with θ̈ in the box, and the controller's policy takes the exact answer.
    from rnn_controller.controller import Controller  # noqa: F401  (policy documented there)

    rng = np.random.default_rng(21)
    converged = 0
    for _ in range(50):
        qp = random_vertex(rng)
        e = solve_exact(qp)
        assert e.status == Status.SOLVED
        r = solve(qp, "rnn", settings=RNNSettings(max_iter=2000))
        assert r.status in (Status.SOLVED, Status.NOT_CONVERGED)
        assert np.all(r.qdd >= qp.lower) and np.all(r.qdd <= qp.upper)
        if r.status == Status.SOLVED:
            converged += 1
            assert_matches_exact(qp, r, e)
    assert converged > 0


def test_infeasible_equality_gets_the_relaxed_fallback_inside_all_bounds() -> None:
    qp = random_feasible(np.random.default_rng(3))
    bad = QP10(qp.J, qp.b0 + 1e3, qp.M, qp.b1, qp.b2, qp.lower, qp.upper)
    for solver in ("rnn", "exact"):
        r = solve(bad, solver)
        assert r.status == Status.INFEASIBLE and r.fallback == "relaxed"
        assert _in_bounds(bad, r.qdd)
        assert all(np.all(lam == 0) for lam in r.lambdas)


def test_inconsistent_box_collapses_and_says_so() -> None:
    qp = random_feasible(np.random.default_rng(4))
    lo = qp.lower.copy()
    hi = qp.upper.copy()
    lo[2], hi[2] = 1.0, -1.0
    r = solve_qp10(qp.J, qp.b0, qp.M, qp.b1, qp.b2, lo, hi)
    assert r.status == Status.INFEASIBLE and r.fallback.startswith("box_collapsed")
    assert r.qdd[2] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("field", ["J", "b0", "M", "b1", "b2", "lower", "upper"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_input_gives_invalid_input_and_finite_output(field: str, value: float) -> None:
    d = random_feasible(np.random.default_rng(5)).as_dict()
    a = d[field].copy()
    a.flat[0] = value
    d[field] = a
    for solver in ("rnn", "exact"):
        r = solve_qp10(**d, solver=solver)
        assert r.status == Status.INVALID_INPUT
        assert np.all(np.isfinite(r.qdd)) and all(np.all(np.isfinite(x)) for x in r.lambdas)


def test_empty_box_and_torque_intersection_puts_the_torque_first() -> None:
    qp = random_feasible(np.random.default_rng(6))
    # Box forces θ̈ ≥ 3 on every joint, torque rows force M θ̈ ≤ −100: no common point.
    bad = QP10(qp.J, qp.b0, qp.M, -100 * np.ones(6), qp.b2 + 200, np.full(6, 3.0), np.full(6, 4.0))
    r = solve(bad, "rnn")
    assert r.status == Status.INFEASIBLE and r.fallback == "torque_first"
    Mx = bad.M @ r.qdd
    assert np.all(Mx <= bad.b1 + 1e-9) and np.all(-Mx <= bad.b2 + 1e-9)


def test_no_wind_up_after_an_infeasible_start() -> None:
    rng = np.random.default_rng(8)
    qp = random_feasible(rng)
    infeasible = QP10(qp.J, qp.b0 + 50.0, qp.M, qp.b1, qp.b2, qp.lower, qp.upper)
    warm = None
    for _ in range(20):
        warm = solve(infeasible, "rnn", warm)
        assert warm.status == Status.INFEASIBLE
    # First feasible instant after the infeasible ones: converges, to the exact answer, and fast.
    e = solve_exact(qp)
    r = solve(qp, "rnn", warm)
    assert_matches_exact(qp, r, e)
    assert r.iterations < 300
    r2 = solve(qp, "rnn", r)
    assert r2.iterations == 0  # warm start from a KKT point is a KKT point


def test_realtime_mode_evolves_towards_the_kkt_point_and_stays_in_the_box() -> None:
    qp = random_feasible(np.random.default_rng(9))
    e = solve_exact(qp)
    cfg = RNNSettings(mode="realtime", epsilon=0.002, dt=0.001)
    r = None
    errs = []
    for _ in range(8000):  # 8 s of robot time at 1 kHz: 4000 time constants
        r = solve(qp, "rnn", r, settings=cfg)
        assert np.all(r.qdd >= qp.lower - 1e-12) and np.all(r.qdd <= qp.upper + 1e-12)
        errs.append(np.linalg.norm(r.qdd - e.qdd))
    assert errs[-1] < 1e-6 * max(1, np.linalg.norm(e.qdd))
    assert errs[-1] < errs[10]
    assert kkt_residual(qp, r.qdd, *r.lambdas) < 1e-6


def test_warm_start_of_the_wrong_size_is_ignored() -> None:
    rng = np.random.default_rng(10)
    big = random_feasible(rng)
    small = random_feasible(rng, n=4, m=2)
    r = solve(small, "rnn", solve(big, "rnn"))
    assert_matches_exact(small, r, solve_exact(small))


def test_shape_errors_name_the_array() -> None:
    from rnn_controller import QPShapeError

    d = random_feasible(np.random.default_rng(11)).as_dict()
    d["b1"] = d["b1"][:5]
    with pytest.raises(QPShapeError, match=r"b1 has shape \(5,\), expected \(6,\)"):
        solve_qp10(**d)


def test_unknown_solver_and_backend_are_clear_errors() -> None:
    from rnn_controller import ConfigError, SolverUnavailableError

    qp = random_feasible(np.random.default_rng(12))
    with pytest.raises(ConfigError, match="solver must be one of"):
        solve(qp, "osqp")
    with pytest.raises(SolverUnavailableError, match="unknown exact QP backend 'gurobi'"):
        solve(qp, "exact", exact_backend="gurobi")
