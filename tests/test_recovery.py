"""Recovery from anywhere: far-off starts, starts beyond the angle limits, stalls, restarts.

The controller's recovery command (rnn_controller/controller.py) replaces (10) only while (10)
is infeasible or a joint is outside [θ⁻, θ⁺]; these tests check that it leaves (10) alone
elsewhere, that its pieces do what their docstrings say (against an independent LP solver),
and, in closed loop on the PUMA, that the joints get back inside their limits and the tip onto
the path with every commanded θ̈ in its hard box and every commanded τ (before the final
clip) in [τ⁻, τ⁺]. (The planar arm is not recovered from everywhere: README.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from experiments.recovery import REPORTED_START, random_starts, run_from
from rnn_controller import QP10
from rnn_controller.config import ControllerConfig
from rnn_controller.controller import Controller, Reference
from rnn_controller.exact import solve_scaled_direction, solve_scaled_task
from rnn_controller.joint_bounds import JointBounds, recovery_box
from rnn_controller.qp import Status
from robot_model import RobotModel

ROOT = Path(__file__).resolve().parent.parent
PUMA = ROOT / "scenarios" / "puma_butterfly.yaml"
PLANAR = ROOT / "scenarios" / "planar_circle.yaml"
PAPER = {
    "position_lower": -4.0,
    "position_upper": 4.0,
    "velocity_lower": -4.0,
    "velocity_upper": 4.0,
    "torque_lower": -40.0,
    "torque_upper": 40.0,
}

# Documented times (README "Recovery from anywhere") [s]: the reported start is inside its
# angle limits for good within REPORTED_INSIDE_S and on the path for good within REPORTED_ON_PATH_S
# (measured 7.9 s and 10.0 s); a random far-off start reaches the path within SWEEP_ON_PATH_S.
REPORTED_RUN_S, REPORTED_INSIDE_S, REPORTED_ON_PATH_S = 15.0, 10.0, 12.0
SWEEP_RUN_S, SWEEP_ON_PATH_S, SWEEP_FOR_GOOD_S = 60.0, 20.0, 58.0
TOL = 1e-6  # solver tolerance on the commanded bounds [rad/s²], [Nm]


@pytest.fixture(scope="module")
def puma() -> RobotModel:
    return RobotModel(ROOT / "robot_model" / "urdf" / "puma560.urdf", tip_frame="tool")


def one_joint(rate: float = 2.0) -> JointBounds:
    f = lambda x: np.array([x])  # noqa: E731
    return JointBounds(f(-1.0), f(1.0), f(-4.0), f(4.0), f(-4.0), f(4.0), margin=0.1, dt=0.001)


@settings(max_examples=200, deadline=None)
@given(q=st.floats(-3.0, 3.0), v=st.floats(-6.0, 6.0))
def test_recovery_box_is_inside_the_hard_box(q: float, v: float) -> None:
    lo, hi, _ = recovery_box(one_joint(), np.array([q]), np.array([v]), 2.0)
    assert -4.0 <= lo[0] <= hi[0] <= 4.0


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(q0=st.floats(1.0, 3.0), v0=st.floats(-4.0, 4.0), lazy=st.booleans())
def test_a_joint_beyond_its_limit_comes_back_damped(q0: float, v0: float, lazy: bool) -> None:
    # Any θ̈ the box allows: the laziest (its upper bound) or the most eager (its lower bound).
    b = one_joint()
    q, v = np.array([q0]), np.array([v0])
    inside_at = None
    for k in range(10_000):
        lo, hi, _ = recovery_box(b, q, v, 2.0)
        a = hi if lazy else lo
        v = v + a * b.dt
        q = q + v * b.dt
        assert abs(v[0]) <= 4.0 + 1e-9 or k < 1500  # back within θ̇± after braking
        if inside_at is None and q[0] <= 1.0:
            inside_at = k * b.dt
        if inside_at is not None:
            assert q[0] <= 1.0 + 1e-9  # and it stays inside: no spring throws it out again
            assert q[0] >= -1.0 - 1e-9
    assert inside_at is not None
    # Braking from v0 at 4 rad/s², then at most 1/k_r·ln((q − θ⁺ + 2ϑ)/ϑ) along the profile.
    stop = max(v0, 0.0) / 4.0
    overshoot = q0 + max(v0, 0.0) ** 2 / 8.0 - 0.9
    assert inside_at <= stop + 0.5 * np.log(overshoot / 0.1 + 1.0) + 0.5


def test_a_torque_limited_brake_keeps_a_pushed_joint_inside() -> None:
    """``recovery_box(..., brake)``: joints pushed up as hard as the box allows, whose actuators
    can decelerate them by ``brake`` only (torque-limited, less than θ̈⁻ allows), stop before
    θ⁺ − ϑ from every state they can stop from at all; without the brake the box lets them
    build up speed they cannot shed. 200 seeded joints at once, 30 s each."""
    rng = np.random.default_rng(7)
    k = 200
    brake = rng.uniform(0.05, 4.0, k)
    q0 = rng.uniform(-0.85, 0.85, k)
    v0 = rng.uniform(0.0, 1.0, k) * np.sqrt(2 * brake * (0.9 - q0))  # can still stop
    f = lambda x: np.full(k, x)  # noqa: E731
    b = JointBounds(f(-1.0), f(1.0), f(-4.0), f(4.0), f(-4.0), f(4.0), margin=0.1, dt=0.001)

    def worst(br: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        q, v, out = q0.copy(), v0.copy(), np.full(k, -np.inf)
        for _ in range(30_000):
            _lo, hi, _ = recovery_box(b, q, v, 2.0, br)
            a = np.maximum(hi, -brake)  # the actuator cannot decelerate more than this
            q, v = q + v * b.dt + 0.5 * a * b.dt**2, v + a * b.dt
            out = np.maximum(out, q - 0.9)
        return out

    assert np.max(worst((brake, brake))) <= 1e-12
    unbraked = worst(None)
    assert np.mean(unbraked[brake < 1.0] > 1e-3) > 0.9  # the hard box alone overshoots


def _max_share_lp(qp: QP10, b_ff: np.ndarray, u: np.ndarray) -> float | None:
    """max s s.t. Jθ̈ − s·u = b_ff, box, torque rows, 0 ≤ s ≤ 1, by scipy's HiGHS."""
    n = qp.n
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.hstack((qp.J, -u[:, None]))
    A_ub = np.vstack((np.hstack((qp.M, np.zeros((n, 1)))), np.hstack((-qp.M, np.zeros((n, 1))))))
    b_ub = np.concatenate((qp.b1, qp.b2))
    bounds = [(lo, hi) for lo, hi in zip(qp.lower, qp.upper)] + [(0.0, 1.0)]
    r = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_ff, bounds=bounds, method="highs")
    return float(r.x[-1]) if r.status == 0 else None


@pytest.mark.parametrize("seed", range(30))
def test_scaled_task_takes_the_largest_reachable_share_of_the_feedback(
    puma: RobotModel, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    cfg = ControllerConfig.from_params(puma, PAPER)
    q = rng.uniform(-3.0, 3.0, 6)
    v = rng.uniform(-3.0, 3.0, 6)
    t = puma.terms(q, v)
    lo, hi, _ = recovery_box(cfg.bounds, q, v, 2.0)
    b1, b2 = cfg.tau_upper - t.h, -cfg.tau_lower + t.h
    b_ff = -t.Jdot_v
    u = rng.normal(size=3) * rng.choice([1.0, 30.0, 300.0])
    qp = QP10(t.J, b_ff + u, t.M, b1, b2, lo, hi)
    got = solve_scaled_task(qp, b_ff, u, -2.0 * v)
    want = _max_share_lp(qp, b_ff, u)
    assert (got is None) == (want is None)
    if got is None:
        return
    x, s = got
    assert s == pytest.approx(want, abs=1e-6)
    np.testing.assert_allclose(t.J @ x, b_ff + s * u, atol=1e-7)
    assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
    assert np.all(t.M @ x <= b1 + 1e-7) and np.all(-t.M @ x <= b2 + 1e-7)


def _max_step_lp(qp: QP10, a: np.ndarray) -> float | None:
    """max s s.t. s·a in the box and the torque rows, 0 ≤ s ≤ 1, by scipy's HiGHS."""
    Ma = qp.M @ a
    A_ub = np.concatenate((a, -a, Ma, -Ma))[:, None]
    b_ub = np.concatenate((qp.upper, -qp.lower, qp.b1, qp.b2))
    r = linprog([-1.0], A_ub=A_ub, b_ub=b_ub, bounds=[(0.0, 1.0)], method="highs")
    return float(r.x[0]) if r.status == 0 else None


@pytest.mark.parametrize("seed", range(40))
def test_homing_takes_the_largest_feasible_share_of_its_own_direction(
    puma: RobotModel, seed: int
) -> None:
    """The homing command is s·a_ref with the largest s ∈ (0, 1] that box and torque rows
    allow: every joint accelerates the way the PD towards home sends it (the nearest point
    in θ̈ of a saturated a_ref could push one joint away from home to help another)."""
    rng = np.random.default_rng(seed)
    cfg = ControllerConfig.from_params(puma, {**PAPER, "torque_lower": -5.0})
    q = rng.uniform(-3.5, 3.5, 6)
    v = rng.uniform(-2.0, 2.0, 6) * rng.choice([0.0, 1.0])
    t = puma.terms(q, v)
    lo, hi, _ = recovery_box(cfg.bounds, q, v, 2.0)
    b1, b2 = cfg.tau_upper - t.h, -cfg.tau_lower + t.h
    qp = QP10(t.J, np.zeros(3), t.M, b1, b2, lo, hi)
    a = (-4.0 * v - 4.0 * (q - rng.uniform(-1.0, 1.0, 6))) * rng.choice([0.02, 1.0])
    got = solve_scaled_direction(qp, a)
    want = _max_step_lp(qp, a)
    if want is None or want <= 1e-9:
        assert got is None
        return
    assert got is not None
    x, s = got
    assert s == pytest.approx(want, abs=1e-9)
    np.testing.assert_array_equal(x, s * a)
    assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
    assert np.all(t.M @ x <= b1 + 1e-7) and np.all(-t.M @ x <= b2 + 1e-7)


def _controller(model: RobotModel, **params) -> Controller:
    return Controller(model, ControllerConfig.from_params(model, {**PAPER, **params}))


@pytest.mark.parametrize("seed", range(20))
def test_scheme10_is_untouched_where_it_is_feasible_and_inside_the_limits(
    puma: RobotModel, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    on, off = _controller(puma), _controller(puma, recovery=False)
    q = rng.uniform(-1.0, 1.0, 6)
    v = rng.uniform(-0.5, 0.5, 6)
    r = puma.forward_kinematics(q)
    for k in range(5):
        ref = Reference(r + 0.001 * (k + 1), rng.normal(size=3) * 0.01, np.zeros(3))
        a = on.step(0.001 * k, q, v, ref)
        b = off.step(0.001 * k, q, v, ref)
        if b.status != Status.SOLVED:  # (10) infeasible here (e.g. gravity at the torque limit)
            assert a.recovering
            return
        assert a.status == Status.SOLVED and not a.recovering
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(on.e_int, off.e_int)


def test_integral_is_frozen_while_recovering_and_across_a_stall(puma: RobotModel) -> None:
    c = _controller(puma)
    q = np.array(REPORTED_START)
    far = Reference(puma.forward_kinematics(np.zeros(6)), np.zeros(3), np.zeros(3))
    c.step(0.0, q, np.zeros(6), far)
    o = c.step(0.001, q, np.zeros(6), far)
    assert o.recovering and o.status == Status.INFEASIBLE
    np.testing.assert_array_equal(c.e_int, np.zeros(3))
    o = c.step(2.001, q, np.zeros(6), far)  # a 2 s stall with a 1 m error: no 2 m·s jump
    assert o.recovering
    np.testing.assert_array_equal(c.e_int, np.zeros(3))
    # A feasible instant integrates again, over the elapsed stamps.
    near = Reference(puma.forward_kinematics(q) + 1e-4, np.zeros(3), np.zeros(3))
    o = c.step(2.002, q, np.zeros(6), near)
    assert not o.recovering
    np.testing.assert_allclose(c.e_int, 0.001 * o.e, atol=1e-15)


def test_a_joint_beyond_its_limit_is_driven_back_not_collapsed(puma: RobotModel) -> None:
    c = _controller(puma)
    q = np.array([0.0, 0.0, 0.0, 4.3, 0.0, 0.0])  # joint 4 past θ⁺ = 4 rad, at rest
    ref = Reference(puma.forward_kinematics(q), np.zeros(3), np.zeros(3))
    o = c.step(0.0, q, np.zeros(6), ref)
    assert o.recovering
    assert o.xi_upper[3] < 0.0 and o.xi_lower[3] == -4.0  # inwards, any rate up to the hard bound
    assert o.qdd[3] < 0.0


def _bounds_held(run) -> None:
    where = f"q0 = {run.q0.tolist()}, v0 = {run.v0.tolist()}"
    assert run.acceleration_excess <= TOL, where
    assert run.torque_excess <= TOL, where


@pytest.mark.slow
@pytest.mark.parametrize("joint2", [0.0, 5.08])
def test_the_reported_puma_start_recovers(joint2: float) -> None:
    v0 = np.zeros(6)
    v0[1] = joint2
    run = run_from(PUMA, REPORTED_START, v0, REPORTED_RUN_S)
    _bounds_held(run)
    assert run.time_inside <= REPORTED_INSIDE_S
    assert run.time_on_path_for_good <= REPORTED_ON_PATH_S
    assert run.final_error < 1e-3
    # No wind-up carried out of the recovery: the integral stays small once on the path.
    assert run.e_int_on_path_max < 2e-3


@pytest.mark.slow
def test_the_fast_reported_start_stays_on_the_path_after_its_relapse() -> None:
    # From θ̇2 = 5.08 rad/s the tip is on the path by 10 s, but in a posture whose null space
    # drifts to where the butterfly runs into joint 4's limit: (10) relapses into the recovery
    # at ≈ 27 s with the path's own feed-forward out of reach. The posture goes home, and the
    # arm comes back to the path for good (before the relapse rule it ended 5.3 mm off).
    v0 = np.zeros(6)
    v0[1] = 5.08
    run = run_from(PUMA, REPORTED_START, v0, SWEEP_RUN_S)
    _bounds_held(run)
    assert run.time_inside <= SWEEP_FOR_GOOD_S
    assert run.time_on_path_for_good <= SWEEP_FOR_GOOD_S
    assert run.final_error < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("k", range(5))
def test_random_far_off_puma_starts_reach_the_path_within_the_bounds(k: int) -> None:
    q0, v0 = random_starts(PUMA, 4, 1, outside=1)[k]  # the README sweep's seed
    run = run_from(PUMA, q0, v0, SWEEP_RUN_S)
    _bounds_held(run)
    assert run.time_on_path <= SWEEP_ON_PATH_S
    # ... and stays there: a posture that relapses goes home and comes back (README).
    assert run.time_inside <= SWEEP_FOR_GOOD_S
    assert run.time_on_path_for_good <= SWEEP_FOR_GOOD_S
    assert run.final_error < 1e-3


@pytest.mark.slow
def test_a_posture_that_runs_into_its_limits_every_period_goes_home() -> None:
    # With the posture term the fourth sweep start tracks in the other arm configuration (base
    # and shoulder turned by ≈ π): once per period of the butterfly the path runs into joints
    # 1–3's limits, (10) alternates with the least-squares recovery for ≈ 1.5 s, and the tip is
    # back under 1 mm for a few ms at the onset of each episode. A relapse is forgiven only
    # after 0.3 s back on the path; forgiven at the first instant under 1 mm, this run stayed
    # 3e-5–4e-2 m off the path for the whole minute (on the path for good only at 59.97 s).
    q0, v0 = random_starts(PUMA, 4, 1, outside=1)[3]
    run = run_from(PUMA, q0, v0, 40.0, params={"null_space_rate": 1.0})
    _bounds_held(run)
    assert run.time_inside <= 5.0
    assert run.time_on_path_for_good <= 30.0
    assert run.final_error < 1e-3


@pytest.mark.slow
def test_a_planar_arm_pinned_at_its_limits_goes_home_and_comes_back_to_the_path() -> None:
    # Where the fourth planar start of the README sweep got stuck (posture term on): joints 1
    # and 2 at θ⁺ − ϑ, at rest, 1.1 m off. Homing with θ̈ nearest the saturated PD drove joint
    # 1 into its limit to help joint 2 against the weak τ⁻ = −0.3 Nm and stayed there (1.1 m
    # off after 35 s); to the middle of ±2 rad (the outstretched arm) it did not get back
    # either (6 cm). Home is now the scenario's rest_posture (the paper's start), reached
    # along the PD's own direction.
    q0 = np.array([1.9, 1.9, 0.34, 0.22])
    run = run_from(PLANAR, q0, np.zeros(4), 35.0, params={"null_space_rate": 1.0})
    assert run.torque_excess <= TOL
    # θ̈ leaves its box only where no θ̈ inside it has its torque inside [τ⁻, τ⁺]
    assert run.acceleration_excess_possible <= TOL
    assert run.time_inside <= 12.0
    assert run.time_on_path_for_good <= 30.0
    assert run.final_error < 1e-3


@pytest.mark.slow
def test_the_planar_recovery_brakes_by_its_torques_and_keeps_every_bound() -> None:
    # The third planar start of the README sweep: the task recovery took joint 1 to 2.7 rad/s
    # within 1.7 s, which τ⁻ = −0.3 Nm cannot stop before its limit; for 1.2 s after that no θ̈
    # in the hard box had its torque inside the limits (475 instants, θ̈ 30 rad/s² beyond the
    # box, joint 4 at 6 rad/s). Braking by the torques (recovery_brake: torque) keeps the arm
    # where a command can hold both bounds.
    q0, v0 = random_starts(PLANAR, 4, 1, outside=1, speed=0.1)[2]
    params = {"null_space_rate": 1.0, "recovery_brake": "torque"}
    run = run_from(PLANAR, q0, v0, 5.0, params=params)
    assert run.impossible_instants == 0
    _bounds_held(run)
    hard = run_from(PLANAR, q0, v0, 3.0, params={**params, "recovery_brake": "hard"})
    assert hard.impossible_instants > 100
