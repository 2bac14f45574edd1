"""A 7-DOF arm written elsewhere: the Franka Emika Panda of example-robot-data, fingers locked.

The model (joints, limits, start postures), both Panda scenarios in-process with every bound
checked on each instant's own command (θ̈ against the hard box, τ = Mθ̈ + c + g *before* the
final clip, θ̇ and θ against the scenario's limits) and tracking after the transient, and one
four-process lock-step run over DDS whose metrics equal rnn-sim's. Also: URDF ``continuous``
joints, (cos, sin) in Pinocchio's configuration and one angle here.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from robot_model import RobotFileError, RobotModel

ROOT = Path(__file__).resolve().parent.parent
VELOCITY = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
ACCELERATION = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
TORQUE = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
TOL = 1e-6


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.from_name("panda")


def _scenario(name: str, duration: float | None = None):
    from experiments.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    if duration is not None:
        sc = dataclasses.replace(sc, common={**sc.common, "duration": duration})
    return sc


def test_panda_has_seven_arm_joints_and_the_datasheet_limits(panda: RobotModel) -> None:
    assert panda.n == 7 and panda.m == 3
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    # The finger joints are locked out of the model, not just left out of the vectors.
    assert panda.pin_model.nq == panda.pin_model.nv == 7
    assert "panda_finger_joint1" not in list(panda.pin_model.names)
    np.testing.assert_array_equal(panda.limits.velocity, VELOCITY)
    np.testing.assert_array_equal(panda.limits.effort, TORQUE)
    assert panda.limits.position_lower[3] == -3.0718 and panda.limits.position_upper[3] == -0.0698


@pytest.mark.parametrize("path", ["butterfly", "triangle"])
def test_panda_scenarios_start_on_the_path_inside_the_joint_ranges(
    panda: RobotModel, path: str
) -> None:
    from experiments.sim import build_setup

    setup = build_setup(_scenario(f"panda_{path}"))
    q0 = setup.plant.q
    cfg = setup.controller.config.bounds
    np.testing.assert_array_equal(cfg.position_lower, panda.limits.position_lower)
    np.testing.assert_array_equal(cfg.position_upper, panda.limits.position_upper)
    np.testing.assert_array_equal(cfg.velocity_upper, VELOCITY)
    np.testing.assert_array_equal(cfg.acceleration_upper, ACCELERATION)
    np.testing.assert_array_equal(setup.controller.config.tau_upper, TORQUE)
    # Strictly inside [θ⁻ + ϑ, θ⁺ − ϑ] (ϑ = 0.1 rad): joint 4's range is all negative.
    assert np.all(q0 > panda.limits.position_lower + 0.1)
    assert np.all(q0 < panda.limits.position_upper - 0.1)
    assert q0[3] < -0.0698 - 0.1
    assert np.linalg.norm(panda.forward_kinematics(q0) - setup.path(0.0).r) < 2e-5


def _run_checked(name: str) -> dict[str, float]:
    """Run a scenario's loop as experiments.sim does, checking every instant's own command."""
    from experiments.sim import build_setup, step_ns
    from rnn_controller.controller import Reference

    setup = build_setup(_scenario(name))
    sp = setup.scenario.params("rnn_controller")
    a_lo, a_hi = np.array(sp["acceleration_lower"]), np.array(sp["acceleration_upper"])
    t_lo, t_hi = np.array(sp["torque_lower"]), np.array(sp["torque_upper"])
    v_lo, v_hi = np.array(sp["velocity_lower"]), np.array(sp["velocity_upper"])
    q_lo, q_hi = np.array(sp["position_lower"]), np.array(sp["position_upper"])
    ctrl, plant, dt = setup.controller, setup.plant, setup.dt
    err_after = 0.0
    worst = {"qdd": 0.0, "tau": 0.0, "qd": 0.0, "q": 0.0}
    for k in range(setup.steps):
        t = (k * step_ns(dt)) * 1e-9
        q, v = plant.q, plant.v
        ps = setup.path(t)
        o = ctrl.step(t, q, v, Reference(ps.r, ps.rd, ps.rdd), None)
        assert o.tau_preclip is not None and not o.safe and not o.recovering, k
        worst["qdd"] = max(worst["qdd"], float(np.max(np.maximum(o.qdd - a_hi, a_lo - o.qdd))))
        worst["tau"] = max(
            worst["tau"], float(np.max(np.maximum(o.tau_preclip - t_hi, t_lo - o.tau_preclip)))
        )
        worst["qd"] = max(worst["qd"], float(np.max(np.maximum(v - v_hi, v_lo - v))))
        worst["q"] = max(worst["q"], float(np.max(np.maximum(q - q_hi, q_lo - q))))
        if t >= setup.scenario.transient:
            err_after = max(err_after, float(np.linalg.norm(o.e)))
        plant.step(o.tau, dt, None)
    return {**worst, "error_after": err_after}


@pytest.mark.slow
@pytest.mark.parametrize("path", ["butterfly", "triangle"])
def test_panda_keeps_every_bound_and_tracks_after_the_transient(path: str) -> None:
    res = _run_checked(f"panda_{path}")
    for key in ("qdd", "tau", "qd", "q"):
        assert res[key] <= TOL, (key, res[key])
    # The path starts at r(θ(0)); after 5 s the error stays at the 1e-4 m level of the paper.
    assert res["error_after"] < 5e-4, res["error_after"]


def test_panda_instants_match_the_exact_solver(panda: RobotModel) -> None:
    """The network's θ̈ on the Panda's QP equals daqp's (same instance, warm and cold)."""
    from experiments.sim import build_setup
    from rnn_controller.controller import Reference

    setup = build_setup(_scenario("panda_butterfly"))
    exact = build_setup(_scenario("panda_butterfly"))
    exact.controller = type(exact.controller)(
        exact.model, dataclasses.replace(exact.controller.config, solver="exact")
    )
    for k in range(200):
        t = k * 1e-3
        q, v = setup.plant.q, setup.plant.v
        ps = setup.path(t)
        ref = Reference(ps.r, ps.rd, ps.rdd)
        a = setup.controller.step(t, q, v, ref, None)
        b = exact.controller.step(t, q, v, ref, None)
        np.testing.assert_allclose(a.qdd, b.qdd, atol=1e-7, rtol=0)
        setup.plant.step(a.tau, setup.dt, None)


@pytest.mark.slow
@pytest.mark.integration
def test_panda_four_process_lockstep_run_gives_rnn_sims_metrics(tmp_path: Path) -> None:
    from experiments.metrics import compute_metrics
    from experiments.sim import build_setup, run

    duration = 6.0  # past the 5 s transient, so the after-transient metrics are defined
    out = tmp_path / "panda"
    r = subprocess.run(
        [
            "bash",
            str(ROOT / "scripts" / "run_scenario.sh"),
            str(ROOT / "scenarios" / "panda_triangle.yaml"),
            "--duration",
            str(duration),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ),
        check=False,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    live = json.loads((out / "metrics.json").read_text())
    ref = compute_metrics(run(build_setup(_scenario("panda_triangle", duration))))
    timing = {"solve_time_us_median", "solve_time_us_p99"}

    def comparable(m: dict) -> dict:
        c = {k: v for k, v in m.items() if k != "solver"}
        c["solver"] = {k: v for k, v in m["solver"].items() if k not in timing}
        return c

    assert live["steps"] == round(duration * 1000)
    assert comparable(live) == comparable(json.loads(json.dumps(ref)))


# -- continuous joints ---------------------------------------------------------------------
_URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.15 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0 0.02"/><mass value="1.0"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="{j1}"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/>{limit}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.25 0 0"/></joint>
</robot>
"""


def _two_link(tmp_path: Path, j1: str) -> RobotModel:
    limit = (
        '<limit lower="-100" upper="100" effort="50" velocity="3"/>'
        if j1 == "revolute"
        else '<limit effort="50" velocity="3"/>'
    )
    f = tmp_path / f"two_link_{j1}.urdf"
    f.write_text(_URDF.format(j1=j1, limit=limit), encoding="utf-8")
    return RobotModel(f, tip_frame="tip")


def test_a_continuous_joint_is_one_angle_with_the_revolute_joints_dynamics(tmp_path: Path) -> None:
    cont, rev = _two_link(tmp_path, "continuous"), _two_link(tmp_path, "revolute")
    assert cont.pin_model.nq == 3 and cont.pin_model.nv == 2 and cont.n == 2
    assert cont.continuous_joints == ("j1",) and rev.continuous_joints == ()
    assert cont.limits.position_lower[0] == -np.inf and cont.limits.position_upper[0] == np.inf
    assert (cont.limits.position_lower[1], cont.limits.position_upper[1]) == (-2.0, 2.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-7.0, 7.0, 2) * [1.0, 0.25]  # angles beyond ±π on the continuous joint
        v, a, tau = rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2), rng.uniform(-10, 10, 2)
        tc, tr = cont.terms(q, v), rev.terms(q, v)
        pairs = ((tc.r, tr.r), (tc.J, tr.J), (tc.Jdot_v, tr.Jdot_v), (tc.M, tr.M), (tc.h, tr.h))
        for x, y in pairs:
            np.testing.assert_allclose(x, y, atol=1e-12)
        np.testing.assert_allclose(
            cont.inverse_dynamics(q, v, a), rev.inverse_dynamics(q, v, a), atol=1e-12
        )
        np.testing.assert_allclose(
            cont.forward_dynamics(q, v, tau), rev.forward_dynamics(q, v, tau), atol=1e-10
        )
    # Independent check of the (cos, sin) encoding: Pinocchio's own configuration.
    q = np.array([2.5, 0.3])
    qp = np.array([np.cos(2.5), np.sin(2.5), 0.3])
    data = cont.pin_model.createData()
    pin.framesForwardKinematics(cont.pin_model, data, qp)
    np.testing.assert_allclose(
        cont.forward_kinematics(q),
        data.oMf[cont.pin_model.getFrameId("tip")].translation,
        atol=1e-14,
    )
    # Integration keeps counting turns instead of wrapping into (−π, π].
    np.testing.assert_allclose(cont.integrate([3.0, 0.0], [1.0, 0.5], 0.5), [3.5, 0.25])


def test_a_continuous_joint_runs_under_the_controller_with_angle_bounds_given(
    tmp_path: Path,
) -> None:
    from rnn_controller.config import ConfigError, ControllerConfig
    from rnn_controller.controller import Controller, Reference

    cont = _two_link(tmp_path, "continuous")
    # No angle limit in the URDF: the controller's θ± must be given, and saying so is one error.
    with pytest.raises(ConfigError, match="position_lower"):
        ControllerConfig.from_params(cont, {})
    cfg = ControllerConfig.from_params(
        cont, {"position_lower": [-10.0, -2.0], "position_upper": [10.0, 2.0]}
    )
    ctrl = Controller(cont, cfg)
    q, v = np.array([3.5, 0.4]), np.zeros(2)
    ref = Reference(cont.forward_kinematics(q), np.zeros(3), np.zeros(3))
    out = ctrl.step(0.0, q, v, ref, None)
    assert out.tau_preclip is not None and np.all(np.isfinite(out.tau))


def test_other_multi_dof_joints_are_refused_with_one_clear_error(tmp_path: Path) -> None:
    f = tmp_path / "floating.urdf"
    f.write_text(
        _URDF.format(j1="floating", limit="").replace('<axis xyz="0 0 1"/>', "", 1),
        encoding="utf-8",
    )
    with pytest.raises(RobotFileError, match=r"joint 'j1' .*only 1-DoF joints"):
        RobotModel(f, tip_frame="tip")
