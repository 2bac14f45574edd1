"""Controller.step: torque always inside the limits, the fallback policy, configuration checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rnn_controller import ConfigError, Status
from rnn_controller.config import ControllerConfig
from rnn_controller.controller import Controller, Reference
from rnn_controller.joint_bounds import JointBounds, acceleration_box
from rnn_controller.scheme import Gains, build_qp
from robot_model import RobotModel

PAPER = {
    "position_lower": -4.0,
    "position_upper": 4.0,
    "velocity_lower": -4.0,
    "velocity_upper": 4.0,
    "torque_lower": -40.0,
    "torque_upper": 40.0,
}


@pytest.fixture(scope="module")
def puma() -> RobotModel:
    return RobotModel.from_name("puma560")


def make(puma: RobotModel, **over) -> Controller:
    return Controller(puma, ControllerConfig.from_params(puma, {**PAPER, **over}))


REF = Reference(np.array([0.45, -0.3, 0.63]), np.zeros(3), np.zeros(3))


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    solver=st.sampled_from(["rnn", "exact"]),
    scheme=st.sampled_from(["scheme10", "scheme22"]),
)
def test_torque_is_always_inside_the_limits(
    puma: RobotModel, seed: int, solver: str, scheme: str
) -> None:
    rng = np.random.default_rng(seed)
    c = make(puma, solver=solver, scheme=scheme)
    for k in range(3):
        q = rng.uniform(-4.5, 4.5, 6)
        v = rng.uniform(-6, 6, 6)
        ref = Reference(rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3))
        o = c.step(0.001 * k, q, v, ref, rng.uniform(-2, 2, 3))
        assert o.tau.shape == (6,) and np.all(np.isfinite(o.tau))
        assert np.all(o.tau >= -40.0) and np.all(o.tau <= 40.0)


@pytest.mark.parametrize("bad", ["nan", "short", "inf_v"])
def test_invalid_state_gives_the_safe_command(puma: RobotModel, bad: str) -> None:
    c = make(puma)
    q, v = np.zeros(6), np.zeros(6)
    if bad == "nan":
        q[2] = np.nan
    elif bad == "short":
        q = np.zeros(5)
    else:
        v[0] = np.inf
    o = c.step(0.0, q, v, REF)
    assert o.status == Status.INVALID_INPUT and o.safe
    assert np.all(np.isfinite(o.tau)) and np.all(np.abs(o.tau) <= 40.0)
    if bad == "inf_v":  # q usable: gravity compensation
        _M, g = puma.dynamics(q, np.zeros(6))
        np.testing.assert_allclose(o.tau, np.clip(g, -40, 40))


def test_invalid_reference_gives_the_safe_command(puma: RobotModel) -> None:
    o = make(puma).step(
        0.0, np.zeros(6), np.zeros(6), Reference(np.array([np.nan, 0, 0]), np.zeros(3), np.zeros(3))
    )
    assert o.status == Status.INVALID_INPUT and np.all(np.abs(o.tau) <= 40.0)


def test_bad_disturbance_sample_is_dropped_not_applied(puma: RobotModel) -> None:
    a, b = make(puma), make(puma)
    q = np.full(6, 0.1)
    o1 = a.step(0.0, q, np.zeros(6), REF, np.array([np.nan, 0.0, 0.0]))
    o2 = b.step(0.0, q, np.zeros(6), REF, np.zeros(3))
    np.testing.assert_array_equal(o1.tau, o2.tau)


def test_torque_equals_inverse_dynamics_of_the_commanded_acceleration(puma: RobotModel) -> None:
    c = make(puma)
    q, v = np.array([0.1, 0.2, -0.1, 0.3, 0.2, 0.1]), np.full(6, 0.05)
    ps = Reference(puma.forward_kinematics(q) + 0.001, np.zeros(3), np.zeros(3))
    o = c.step(0.0, q, v, ps)
    assert o.status == Status.SOLVED
    np.testing.assert_allclose(o.tau, puma.inverse_dynamics(q, v, o.qdd), atol=1e-9)


def test_unconverged_network_falls_back_to_the_exact_solver(puma: RobotModel) -> None:
    c = make(puma, rnn_max_iter=1, rnn_polish=False)
    q = np.array([0.1, 0.2, -0.1, 0.3, 0.2, 0.1])
    o = c.step(
        0.0, q, np.zeros(6), Reference(puma.forward_kinematics(q) + 0.002, np.zeros(3), np.zeros(3))
    )
    assert o.status == Status.SOLVED and o.fallback == "exact"
    ref = make(puma, solver="exact").step(
        0.0, q, np.zeros(6), Reference(puma.forward_kinematics(q) + 0.002, np.zeros(3), np.zeros(3))
    )
    np.testing.assert_allclose(o.tau, ref.tau, atol=1e-9)


def test_integral_uses_the_state_stamps_and_resets_on_a_backward_jump(puma: RobotModel) -> None:
    c = make(puma)
    q = np.zeros(6)
    ref = Reference(puma.forward_kinematics(q) + 1e-3, np.zeros(3), np.zeros(3))  # (10) feasible
    e = puma.forward_kinematics(q) - ref.r
    c.step(1.0, q, np.zeros(6), ref)
    np.testing.assert_array_equal(c.e_int, np.zeros(3))  # first instant: no elapsed time
    c.step(1.004, q, np.zeros(6), ref)
    np.testing.assert_allclose(c.e_int, 0.004 * e, atol=1e-15)
    c.step(0.5, q, np.zeros(6), ref)  # time went backwards (e.g. a bag replayed): start over
    np.testing.assert_array_equal(c.e_int, np.zeros(3))


def test_scheme22_is_scheme10_without_the_integral(puma: RobotModel) -> None:
    cfg = ControllerConfig.from_params(puma, PAPER)
    q, v = np.full(6, 0.2), np.full(6, -0.1)
    terms = puma.terms(q, v)
    args = (terms, v, q, REF.r, REF.rd, REF.rdd)
    rest = (cfg.bounds, cfg.tau_lower, cfg.tau_upper)
    w = np.array([0.1, -0.2, 0.3])
    qp10, _ = build_qp(
        "scheme10", *args, np.zeros(3), w, Gains(alpha=5.0, beta=3.0, gamma=9.0), *rest
    )
    qp22, _ = build_qp("scheme22", *args, np.ones(3), w, Gains(delta1=5.0, delta2=3.0), *rest)
    np.testing.assert_allclose(qp10.b0, qp22.b0)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_acceleration_box_is_consistent_and_inside_the_hard_limits(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 6
    b = JointBounds(
        -np.full(n, 1.0),
        np.full(n, 1.0),
        -np.full(n, 4.0),
        np.full(n, 4.0),
        -np.full(n, 4.0),
        np.full(n, 4.0),
        kappa1=20.0,
        kappa2=20.0,
        margin=0.1,
    )
    q = rng.uniform(-2, 2, n)
    v = rng.uniform(-6, 6, n)
    lo, hi, adjusted = acceleration_box(b, q, v)
    assert np.all(lo <= hi) and np.all(lo >= -4.0) and np.all(hi <= 4.0)
    # Where the paper's formula gives a consistent box inside the hard limits, it is used as is.
    up = np.minimum.reduce([20 * (1 - 0.1 - q), 20 * (4 - v), np.full(n, 4.0)])
    dn = np.maximum.reduce([20 * (-1 + 0.1 - q), 20 * (-4 - v), np.full(n, -4.0)])
    ok = dn <= up
    np.testing.assert_allclose(hi[ok], up[ok])
    np.testing.assert_allclose(lo[ok], dn[ok])
    assert adjusted <= int(np.count_nonzero(~ok))


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"alpha": -1.0}, "parameter 'alpha': expected a positive finite number"),
        (
            {"torque_lower": [1.0, 2.0]},
            r"parameter 'torque_lower': expected a number or a list of 6 numbers, got 2 values",
        ),
        (
            {"position_lower": 1.0, "position_upper": -1.0},
            "joint 'joint1' has lower 1.0 > upper -1.0",
        ),
        (
            {"scheme": "scheme99"},
            "parameter 'scheme': expected one of scheme10, scheme22, scheme11",
        ),
        ({"velocity_upper": float("nan")}, "every value must be finite"),
        ({"rnn_polish": "yes"}, "parameter 'rnn_polish': expected true or false"),
        ({"kappa": 3.0}, r"unknown controller parameter\(s\) \['kappa'\]"),
    ],
)
def test_bad_configuration_is_a_clear_error(puma: RobotModel, params: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        ControllerConfig.from_params(puma, params)


def test_defaults_come_from_the_urdf(puma: RobotModel) -> None:
    cfg = ControllerConfig.from_params(puma, {})
    np.testing.assert_array_equal(cfg.bounds.position_lower, puma.limits.position_lower)
    np.testing.assert_array_equal(cfg.tau_upper, puma.limits.effort)
    np.testing.assert_array_equal(cfg.bounds.velocity_lower, -puma.limits.velocity)


def _outputs(o) -> list:
    l1, l2, l3 = o.lambdas
    res = o.result
    return [
        o.tau, o.qdd, o.r, o.e, o.xi_lower, o.xi_upper, o.tau_preclip, l1, l2, l3,
        int(o.status), o.box_adjusted, o.fallback, o.safe, o.recovering,
        res.iterations if res else 0, res.residual if res else 0.0,
    ]  # fmt: skip


def _count_general(ctl: Controller) -> list[int]:
    """A list that grows by one at every instant ``ctl`` takes its general (numpy) path."""
    calls: list[int] = []
    inner = ctl._step_general

    def counted(*args, **kwargs):
        calls.append(1)
        return inner(*args, **kwargs)

    ctl._step_general = counted  # type: ignore[method-assign]
    return calls


@pytest.mark.parametrize(
    ("over", "reorder"),
    [
        ({}, False),
        ({"scheme": "scheme22"}, False),
        ({"position_bound": "viability"}, False),
        ({"recovery": False, "position_upper": 1.0}, False),
        ({}, True),
        ({"null_space_rate": 1.5}, False),
        ({"null_space_rate": 0.7, "rest_posture": [0.1, 0.5, -0.5, 0.2, 0.3, -0.1]}, True),
    ],
    ids=[
        "scheme10",
        "scheme22",
        "viability",
        "recovery-off-outside",
        "joints-reordered",
        "posture-term",
        "posture-term-rest-reordered",
    ],
)
def test_compiled_instant_equals_the_general_path_bit_for_bit(
    puma: RobotModel, over: dict, reorder: bool
) -> None:
    """The compiled instant (Controller.step) and the numpy path it stands for
    (Controller._step_general) give the same outputs and the same next state on a closed loop
    that starts infeasible (10 cm off the path) and, in one case, crosses an angle limit."""
    model = puma
    if reorder:
        names = list(puma.joint_names)
        model = RobotModel.from_name("puma560", joint_names=names[3:] + names[:3])
    fast, slow = make(model, **over), make(model, **over)
    general_calls = _count_general(fast)
    rng = np.random.default_rng(7)
    q, v = rng.uniform(-1.0, 1.0, 6), np.zeros(6)
    q[0] = 0.95  # close to joint 1's upper bound in the recovery-off case
    r0 = model.forward_kinematics(q)
    steps = 400
    for k in range(steps):
        t = 0.001 * k
        s, c = np.sin(2.0 * t), np.cos(2.0 * t)
        ref = Reference(
            r0 + np.array([0.1 + 0.05 * s, 0.0, 0.0]),
            np.array([0.1 * c, 0.0, 0.0]),
            np.array([-0.2 * s, 0.0, 0.0]),
        )
        w = rng.uniform(-0.1, 0.1, 3)
        a = fast.step(t, q, v, ref, w)
        b = slow._step_general(t, q, v, ref, w)
        for x, y in zip(_outputs(a), _outputs(b), strict=True):
            if isinstance(x, np.ndarray):
                np.testing.assert_array_equal(x, y)
            else:
                assert x == y or (x != x and y != y)
        np.testing.assert_array_equal(fast.e_int, slow.e_int)
        v = v + 0.001 * a.qdd
        q = q + 0.001 * v
    # Both paths ran, and the loop passed from one to the other (warm starts across them).
    assert 0 < len(general_calls) < steps - 50


def test_inputs_of_any_array_kind_give_the_same_command(puma: RobotModel) -> None:
    """Lists, read-only and strided arrays, integer angles: the same outputs as float64
    arrays (the compiled instant takes what it can, the general path the rest)."""
    q = np.array([0.0, 1.0, -1.0, 0.0, 1.0, 0.0])
    v = np.full(6, 0.1)
    ref = Reference(puma.forward_kinematics(q) + 0.01, np.zeros(3), np.zeros(3))
    ro = q.copy()
    ro.setflags(write=False)
    strided = np.repeat(q, 2)[::2]
    variants = [
        (q, v, ref),
        (q.tolist(), v.tolist(), Reference(ref.r.tolist(), [0.0] * 3, [0.0] * 3)),
        (ro, v, ref),
        (strided, v, ref),
        (q.astype(np.int64), v, ref),
    ]
    outs = [make(puma).step(0.0, *args) for args in variants]
    for o in outs[1:]:
        np.testing.assert_array_equal(o.tau, outs[0].tau)
        np.testing.assert_array_equal(o.qdd, outs[0].qdd)
        assert o.status == outs[0].status == Status.SOLVED


def test_a_new_configuration_takes_effect_on_the_compiled_instant(puma: RobotModel) -> None:
    """Assigning Controller.config (a retune) repacks what the compiled instant reads: its
    outputs after the change equal the general path's under the new configuration."""
    fast, slow = make(puma), make(puma)
    general = _count_general(fast)
    q, v = np.array([0.0, 1.0, -1.0, 0.0, 1.0, 0.0]), np.zeros(6)
    r0 = puma.forward_kinematics(q)
    new = ControllerConfig.from_params(puma, {**PAPER, "alpha": 40.0, "acceleration_upper": 3.0})
    for k in range(60):
        if k == 30:
            fast.config = new
            slow.config = new
        ref = Reference(r0 + 1e-4 * k, np.full(3, 0.1), np.zeros(3))
        a = fast.step(0.001 * k, q, v, ref)
        b = slow._step_general(0.001 * k, q, v, ref)
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(a.xi_upper, b.xi_upper)
        v = v + 0.001 * a.qdd
        q = q + 0.001 * v
    assert not general  # every instant was a compiled one
    assert fast.config is new and np.all(a.xi_upper <= 3.0)


# -- the posture term (null_space_rate) ------------------------------------------------------
def test_the_posture_term_takes_the_feasible_acceleration_nearest_a_n(puma: RobotModel) -> None:
    """With null_space_rate k_n > 0 the command is argmin ½‖θ̈ − a_n‖² over (10)'s constraints,
    a_n = −2k_n θ̇ − k_n²(θ − θ_rest), as an independent solver (quadprog, linear term a_n)
    finds it; the task row J θ̈ = b0 holds as in (10) itself, and every bound holds."""
    import quadprog

    from rnn_controller.scheme import build_qp

    rest = np.array([0.2, -0.4, 0.6, 0.0, 0.5, -0.3])
    ctl = make(puma, null_space_rate=1.3, rest_posture=rest.tolist())
    cfg = ctl.config
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(40):
        q, v = rng.uniform(-1.5, 1.5, 6), rng.uniform(-0.5, 0.5, 6)
        ref = Reference(puma.forward_kinematics(q) + rng.uniform(-1e-3, 1e-3, 3), *rng.uniform(
            -0.2, 0.2, (2, 3)))  # fmt: skip
        ctl.reset()
        out = ctl.step(0.0, q, v, ref)
        terms = puma.terms(q, v)
        qp, _ = build_qp(
            "scheme10", terms, v, q, ref.r, ref.rd, ref.rdd, np.zeros(3), np.zeros(3),
            cfg.gains, cfg.bounds, cfg.tau_lower, cfg.tau_upper,
        )  # fmt: skip
        if out.status != Status.SOLVED:
            continue
        a_n = -2.6 * v - 1.69 * (q - rest)
        eye = np.eye(6)
        C = np.vstack([qp.J, -qp.M, qp.M, eye, -eye]).T
        b = np.concatenate([qp.b0, -qp.b1, -qp.b2, qp.lower, -qp.upper])
        want = quadprog.solve_qp(eye, a_n, C, b, 3)[0]
        np.testing.assert_allclose(out.qdd, want, atol=1e-7)
        np.testing.assert_allclose(qp.J @ out.qdd, qp.b0, atol=1e-9)
        assert np.all(out.qdd >= qp.lower - 1e-9) and np.all(out.qdd <= qp.upper + 1e-9)
        assert np.all(out.tau_preclip >= cfg.tau_lower - 1e-9)
        assert np.all(out.tau_preclip <= cfg.tau_upper + 1e-9)
        # and not the paper's (10) alone: the null space is used
        plain = make(puma).step(0.0, q, v, ref)
        assert np.linalg.norm(plain.qdd - out.qdd) > 1e-6
        checked += 1
    assert checked >= 15  # the others are infeasible instants (recovery: another test)


def test_the_posture_term_makes_the_butterfly_repeat_in_joint_space() -> None:
    """The PUMA butterfly (period 4π s) over three periods in-process: with (10) as the paper
    writes it the redundant joints end each period elsewhere (the self-motion that, over
    minutes, runs a joint into its limit: README "Recovery"); with null_space_rate 1 they come
    back to the same posture and the tip tracks as well."""
    import dataclasses

    from experiments.scenario import load_scenario
    from experiments.sim import build_setup, run

    period = 4 * np.pi
    sc = load_scenario("scenarios/puma_butterfly.yaml")
    drift, err = {}, {}
    for k_n in (0.0, 1.0):
        sections = {
            name: ({**sec, "null_space_rate": k_n} if name.endswith("rnn_controller") else sec)
            for name, sec in sc.sections.items()
        }
        s = dataclasses.replace(
            sc, common={**sc.common, "duration": 3 * period + 0.1}, sections=sections
        )
        ts = run(build_setup(s))
        t, q = ts.t, ts.q
        at = [int(np.searchsorted(t, k * period)) for k in (1, 2, 3)]
        drift[k_n] = max(np.linalg.norm(q[at[1]] - q[at[0]]), np.linalg.norm(q[at[2]] - q[at[1]]))
        e = np.linalg.norm(ts.r - ts.r_d, axis=1)
        err[k_n] = float(e[t > 5.0].max())
    assert drift[0.0] > 0.1  # rad: the paper's scheme wanders in the null space
    assert drift[1.0] < 1e-3
    assert err[1.0] < 1e-3 and err[1.0] < 10 * err[0.0] + 1e-6
