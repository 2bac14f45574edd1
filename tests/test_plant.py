"""The simulated plant integrates its ODE accurately: against converged solutions computed
independently (scipy's DOP853 at rtol = atol = 1e-12 on the same held-torque ODE), at fourth
order, without energy drift, with ω acting through J⁺, and refusing unusable commands."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant_sim import Plant, PlantError
from robot_model import RobotModel

ROOT = Path(__file__).resolve().parent.parent
TOL = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}


def held_rhs(model: RobotModel, tau: np.ndarray, omega: np.ndarray | None = None):
    """(θ, θ̇)' = (θ̇, M⁻¹(τ − c − g) + J⁺ω) with τ and ω held, written from M and c + g (not from
    the plant's forward dynamics), for scipy."""
    n = model.n

    def f(_t: float, y: np.ndarray) -> np.ndarray:
        q, v = y[:n], y[n:]
        M, h = model.dynamics(q, v)
        a = np.linalg.solve(M, tau - h)
        if omega is not None:
            _r, J, _jv = model.kinematics(q, v)
            a = a + np.linalg.lstsq(J, omega, rcond=None)[0]  # minimum-norm solution: J⁺ω
        return np.concatenate([v, a])

    return f


def reference_step(
    model: RobotModel,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    dt: float,
    omega: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    sol = solve_ivp(held_rhs(model, tau, omega), (0.0, dt), np.concatenate([q, v]), **TOL)
    assert sol.success, sol.message
    return sol.y[: model.n, -1], sol.y[model.n :, -1]


def puma() -> RobotModel:
    return RobotModel.from_name("puma560")


Q0_PUMA = np.array([0.0, 0.7854, 3.1416, 0.0, 0.7854, 0.0])


# -- (a) the closed loop against a converged solution ------------------------------------------


def closed_loop(duration: float, advance) -> np.ndarray:
    """The PUMA butterfly under scheme (10) for ``duration`` s with the plant ``advance``
    (q, v, τ, Δt) -> (q, v) at the product's 1 ms period; returns θ at the end."""
    from experiments.scenario import load_scenario
    from experiments.sim import build_setup
    from rnn_controller.controller import Reference

    setup = build_setup(load_scenario(ROOT / "scenarios" / "puma_butterfly.yaml"))
    assert setup.dt == 0.001
    q, v = setup.plant.q.copy(), setup.plant.v.copy()
    for k in range(int(round(duration / setup.dt))):
        t = k * setup.dt
        ps = setup.path(t)
        o = setup.controller.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd), setup.disturbance(t))
        q, v = advance(q, v, o.tau, setup.dt)
    return q


def plant_advance(integrator: str):
    plant: Plant | None = None

    def advance(q, v, tau, dt):
        nonlocal plant
        if plant is None:
            plant = Plant(puma(), q, v, integrator=integrator)
        return plant.step(tau, dt)

    return advance


@pytest.mark.parametrize("duration", [1.0, pytest.param(10.0, marks=pytest.mark.slow)])
def test_closed_loop_puma_matches_the_converged_solution(duration: float) -> None:
    model = puma()
    q_ref = closed_loop(duration, lambda q, v, tau, dt: reference_step(model, q, v, tau, dt))
    q_rk4 = closed_loop(duration, plant_advance("rk4"))
    assert np.max(np.abs(q_rk4 - q_ref)) < 1e-6
    if duration >= 10.0:
        # The first-order scheme is measurably off by then: the test can tell them apart.
        q_euler = closed_loop(duration, plant_advance("euler"))
        assert np.max(np.abs(q_euler - q_ref)) > 1e-4


# -- (b) fourth order ------------------------------------------------------------------------


@pytest.mark.parametrize("omega", [None, np.array([0.5, -0.3, 1.0])])
def test_rk4_converges_at_fourth_order_and_euler_at_first(omega: np.ndarray | None) -> None:
    model = puma()
    _M, h = model.dynamics(Q0_PUMA, np.zeros(6))
    tau = h + np.array([3.0, -2.0, 1.0, 0.2, -0.1, 0.05])  # gravity compensation plus a push
    v0 = np.array([0.5, -0.4, 0.3, 1.0, -0.8, 0.6])
    span = 0.4
    q_ref, v_ref = reference_step(model, Q0_PUMA, v0, tau, span, omega)

    def error(integrator: str, substeps: int) -> float:
        p = Plant(model, Q0_PUMA, v0, substeps=substeps, integrator=integrator)
        q, v = p.step(tau, span, omega)
        return float(max(np.max(np.abs(q - q_ref)), np.max(np.abs(v - v_ref))))

    rk4 = [error("rk4", s) for s in (8, 16, 32)]
    assert rk4[-1] > 1e-10  # still far above the reference's own error
    for coarse, fine in zip(rk4, rk4[1:]):
        assert 12.0 < coarse / fine < 20.0, rk4
    euler = [error("euler", s) for s in (64, 128, 256)]
    for coarse, fine in zip(euler, euler[1:]):
        assert 1.7 < coarse / fine < 2.3, euler


# -- (b') the compiled step is the numpy formula, bit for bit -------------------------------


def formula_step(model, q, v, tau, dt, omega=None, substeps=1, integrator="rk4"):
    """The plant's step written out with the model's own forward dynamics, integrate and
    numpy: what the plant computed before its RK4 arithmetic was compiled."""

    def f(q, v):
        a = model.forward_dynamics(q, v, tau)
        if omega is not None:
            _r, J, _jv = model.kinematics(q, v)
            a = a + np.linalg.pinv(J) @ omega
        return a

    h = dt / substeps
    for _ in range(substeps):
        if integrator == "euler":
            v = v + f(q, v) * h
            q = model.integrate(q, v, h)
            continue
        a1 = f(q, v)
        v2 = v + 0.5 * h * a1
        a2 = f(model.integrate(q, v, 0.5 * h), v2)
        v3 = v + 0.5 * h * a2
        a3 = f(model.integrate(q, v2, 0.5 * h), v3)
        v4 = v + h * a3
        a4 = f(model.integrate(q, v3, h), v4)
        q = model.integrate(q, (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0, h)
        v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q, v


@pytest.mark.parametrize(
    ("joints", "omega", "substeps", "integrator"),
    [
        (None, False, 1, "rk4"),
        (None, True, 1, "rk4"),
        (None, False, 3, "rk4"),
        (None, False, 2, "euler"),
        ("reversed", False, 1, "rk4"),  # not Pinocchio's joint order: through the model
    ],
)
def test_step_gives_the_formulas_numbers_bit_for_bit(joints, omega, substeps, integrator) -> None:
    base = puma()
    model = (
        RobotModel.from_name("puma560", joint_names=list(reversed(base.joint_names)))
        if joints == "reversed"
        else base
    )
    rng = np.random.default_rng(3)
    q, v = rng.uniform(-1.0, 1.0, 6), rng.uniform(-1.0, 1.0, 6)
    plant = Plant(model, q, v, substeps=substeps, integrator=integrator)
    for _ in range(50):
        tau = rng.uniform(-30.0, 30.0, 6)
        w = rng.uniform(-1.0, 1.0, 3) if omega else None
        q_want, v_want = formula_step(model, q, v, tau, 0.001, w, substeps, integrator)
        q_got, v_got = plant.step(tau, 0.001, w)
        np.testing.assert_array_equal(q_got, q_want)
        np.testing.assert_array_equal(v_got, v_want)
        np.testing.assert_array_equal(plant.mean_acceleration, (v_want - v) / 0.001)
        q, v = q_want, v_want
    assert np.max(np.abs(v)) > 0.1  # the arm moved


# -- (c) energy ------------------------------------------------------------------------------


def test_free_planar_arm_keeps_its_kinetic_energy() -> None:
    arm = RobotModel.from_name("planar4", gravity=[0.0, 0.0, 0.0])
    q0 = np.array([np.pi / 2, -np.pi / 3, -np.pi / 4, 0.0])
    v0 = np.array([1.0, -1.5, 2.0, 2.5])

    def energy(q: np.ndarray, v: np.ndarray) -> float:
        M, h = arm.dynamics(q, v)
        assert np.allclose(arm.dynamics(q, np.zeros(4))[1], 0.0)  # no gravity torque at all
        return 0.5 * float(v @ M @ v)

    e0 = energy(q0, v0)
    plant = Plant(arm, q0, v0)
    zero = np.zeros(4)
    drift = 0.0
    for k in range(10_000):  # 10 s at the product's 1 ms step
        plant.step(zero, 0.001)
        if k % 500 == 499:
            drift = max(drift, abs(energy(plant.q, plant.v) - e0) / e0)
    assert drift < 1e-9
    assert np.max(np.abs(plant.v - v0)) > 0.1  # the arm did move: energy moved between joints


# -- (d) ω acts through J⁺ -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["puma560", "planar4"])
def test_omega_shifts_the_task_acceleration_by_omega(name: str) -> None:
    model = RobotModel.from_name(name)
    rng = np.random.default_rng(7)
    n, m = model.n, model.m
    plant = Plant(model, np.zeros(n))
    for _ in range(5):
        q = rng.uniform(-1.2, 1.2, n)
        v = rng.uniform(-1.0, 1.0, n)
        tau = rng.uniform(-5.0, 5.0, n)
        w = rng.uniform(-1.0, 1.0, m)
        _r, J, jdot_v = model.kinematics(q, v)
        rdd_free = J @ plant.acceleration(q, v, tau) + jdot_v
        rdd = J @ plant.acceleration(q, v, tau, w) + jdot_v
        np.testing.assert_allclose(rdd - rdd_free, w, atol=1e-9)
        # The same over real steps: the tip's second difference, with ω minus without.
        dt = 1e-4
        tips = []
        for omega in (None, w):
            p = Plant(model, q, v)
            r = [model.forward_kinematics(q)]
            for _k in range(2):
                r.append(model.forward_kinematics(p.step(tau, dt, omega)[0]))
            tips.append((r[0] - 2 * r[1] + r[2]) / dt**2)
        np.testing.assert_allclose(tips[1] - tips[0], w, atol=5e-3 * max(1.0, np.abs(w).max()))


def test_mean_acceleration_is_the_velocity_change_over_the_step() -> None:
    model = puma()
    plant = Plant(model, Q0_PUMA, np.full(6, 0.3))
    tau = np.array([1.0, 30.0, 5.0, 0.1, 0.0, -0.1])
    v_before = plant.v.copy()
    _q, v = plant.step(tau, 0.001)
    np.testing.assert_array_equal(plant.mean_acceleration, (v - v_before) / 0.001)
    # ≈ the start-of-step ABA value, to O(Δt)
    a0 = model.forward_dynamics(Q0_PUMA, v_before, tau)
    np.testing.assert_allclose(plant.mean_acceleration, a0, rtol=0.0, atol=0.05 * np.abs(a0).max())


# -- (e) unusable input ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("tau", "omega", "dt", "match"),
    [
        ([np.nan, 0, 0, 0, 0, 0], None, 0.001, "effort command: values must be finite"),
        ([0, 0, np.inf, 0, 0, 0], None, 0.001, "effort command: values must be finite"),
        ([0, 0, 0], None, 0.001, "effort command: expected 6 values"),
        ([[0] * 6], None, 0.001, "effort command: expected 6 values"),
        ([0] * 6, [0.0, 1.0], 0.001, "disturbance ω: expected 3 values"),
        ([0] * 6, [0.0, np.nan, 1.0], 0.001, "disturbance ω: values must be finite"),
        ([0] * 6, None, 0.0, "dt must be positive"),
        ([0] * 6, None, np.nan, "dt must be positive"),
        ([0, 0, 1e9, 0, 0, 0], None, 0.001, "joint 3 torque 1e\\+09 Nm is beyond"),
        ((0, 0, 0, 0, 0, np.nan), None, 0.001, "effort command: values must be finite"),
    ],
)
def test_unusable_commands_raise_plant_error_and_change_nothing(tau, omega, dt, match: str) -> None:
    plant = Plant(puma(), Q0_PUMA)
    with pytest.raises(PlantError, match=match):
        plant.step(tau, dt, omega)
    assert np.array_equal(plant.q, Q0_PUMA) and np.array_equal(plant.v, np.zeros(6))
    assert plant.t == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"integrator": "midpoint"}, "integrator: expected one of rk4, euler"),
        ({"substeps": 0}, "substeps must be an integer"),
        ({"substeps": 1.5}, "substeps must be an integer"),
    ],
)
def test_unusable_settings_raise_plant_error(kwargs: dict, match: str) -> None:
    with pytest.raises(PlantError, match=match):
        Plant(puma(), Q0_PUMA, **kwargs)


# -- the actual θ̈ in the run record ---------------------------------------------------------


def short_run(name: str, duration: float = 0.5):
    import dataclasses

    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, run

    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    return run(build_setup(dataclasses.replace(sc, common={**sc.common, "duration": duration})))


def test_run_records_the_plants_actual_acceleration_beside_the_commanded_one() -> None:
    from experiments.timeseries import actual_acceleration

    ts = short_run("puma_butterfly")
    assert np.all(np.isfinite(ts.qdd_actual))
    # What a bag's reader derives from consecutive velocities: the same numbers.
    derived = actual_acceleration(ts.t, ts.qd, ts.meta["dt"])
    np.testing.assert_array_equal(derived[:-1], ts.qdd_actual[:-1])
    # Without ω on the robot, τ = Mθ̈ + c + g makes the robot do what was commanded, up to the
    # O(Δt) change of M, c, g over the step (held torque).
    assert 0.0 < np.max(np.abs(ts.qdd_actual - ts.qdd)) < 5e-3


def test_omega_on_the_robot_shows_in_the_actual_acceleration() -> None:
    ts = short_run("puma_butterfly_constant_plantside")
    model = puma()
    w = ts.omega
    assert np.all(np.linalg.norm(w, axis=1) > 1.0)
    for k in range(0, len(ts), 25):
        _r, J, _jv = model.kinematics(ts.q[k], ts.qd[k])
        np.testing.assert_allclose(J @ (ts.qdd_actual[k] - ts.qdd[k]), w[k], atol=0.02)
