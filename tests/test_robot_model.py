"""Properties of robot_model.RobotModel that hold for any URDF arm, checked on both robots."""

from __future__ import annotations

import functools
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from robot_model import (
    ModelInputError,
    ModelTerms,
    RobotFileError,
    RobotModel,
    RobotModelError,
    UnknownFrameError,
    UnknownJointError,
    UnknownRobotError,
)

ROBOTS = ("puma560", "planar4")
N_STATES = 20


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return RobotModel.from_name(request.param)


@pytest.fixture(scope="module")
def puma() -> RobotModel:
    return RobotModel.from_name("puma560")


@pytest.fixture(scope="module")
def planar() -> RobotModel:
    return RobotModel.from_name("planar4")


def random_states(model: RobotModel, seed: int, count: int = N_STATES):
    """Seeded (q, v, a) within the joint limits (clipped to +-pi), |v| <= 2, |a| <= 5."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(model.limits.position_lower, -math.pi)
    hi = np.minimum(model.limits.position_upper, math.pi)
    for _ in range(count):
        yield (
            rng.uniform(lo, hi),
            rng.uniform(-2.0, 2.0, model.n),
            rng.uniform(-5.0, 5.0, model.n),
        )


# --- kinematics ---------------------------------------------------------------------------
def test_jacobian_matches_central_differences_of_fk(robot: RobotModel) -> None:
    eps = 1e-6
    for q, v, _ in random_states(robot, seed=1):
        _, J, _ = robot.kinematics(q, v)
        J_fd = np.empty_like(J)
        for i in range(robot.n):
            dq = np.zeros(robot.n)
            dq[i] = eps
            J_fd[:, i] = (robot.forward_kinematics(q + dq) - robot.forward_kinematics(q - dq)) / (
                2 * eps
            )
        np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_jdot_v_matches_central_differences_of_jacobian_along_v(robot: RobotModel) -> None:
    eps = 1e-6
    for q, v, _ in random_states(robot, seed=2):
        _, _, jdot_v = robot.kinematics(q, v)
        _, J_plus, _ = robot.kinematics(q + eps * v, v)
        _, J_minus, _ = robot.kinematics(q - eps * v, v)
        np.testing.assert_allclose(jdot_v, (J_plus - J_minus) / (2 * eps) @ v, atol=1e-7)


def test_tip_acceleration_is_j_a_plus_jdot_v(robot: RobotModel) -> None:
    # Along q(t) = q + v t + a t^2 / 2 the tip's second time derivative at t = 0 is J a + Jdot v.
    h = 1e-4
    for q, v, a in random_states(robot, seed=3, count=5):
        r_t = [robot.forward_kinematics(q + v * t + 0.5 * a * t * t) for t in (-h, 0.0, h)]
        r_ddot = (r_t[0] - 2 * r_t[1] + r_t[2]) / h**2
        _, J, jdot_v = robot.kinematics(q, v)
        np.testing.assert_allclose(J @ a + jdot_v, r_ddot, atol=1e-5)


def test_task_dimension(puma: RobotModel, planar: RobotModel) -> None:
    assert (puma.n, puma.m, puma.task, puma.tip_frame) == (6, 3, "position", "tool")
    assert (planar.n, planar.m, planar.task, planar.tip_frame) == (4, 2, "xy", "tip")
    t = puma.terms(np.zeros(6), np.zeros(6))
    assert (t.r.shape, t.J.shape, t.Jdot_v.shape, t.M.shape, t.h.shape) == (
        (3,),
        (3, 6),
        (3,),
        (6, 6),
        (6,),
    )


def test_xy_task_is_first_two_rows_of_position_task(planar: RobotModel) -> None:
    planar3d = RobotModel.from_name("planar4", task="position")
    for q, v, _ in random_states(planar, seed=4, count=5):
        r2, J2, jv2 = planar.kinematics(q, v)
        r3, J3, jv3 = planar3d.kinematics(q, v)
        np.testing.assert_array_equal(r2, r3[:2])
        np.testing.assert_array_equal(J2, J3[:2])
        np.testing.assert_array_equal(jv2, jv3[:2])
        # The arm stays in the z = 0 plane.
        assert r3[2] == pytest.approx(0.0, abs=1e-15)


# --- dynamics -----------------------------------------------------------------------------
def test_mass_matrix_symmetric_positive_definite(robot: RobotModel) -> None:
    for q, v, _ in random_states(robot, seed=5):
        M, _ = robot.dynamics(q, v)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


def test_inverse_and_forward_dynamics_are_inverse(robot: RobotModel) -> None:
    for q, v, a in random_states(robot, seed=6):
        tau = robot.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, rtol=0, atol=1e-9)
        a2 = robot.forward_dynamics(q, v, 10 * a)
        np.testing.assert_allclose(robot.inverse_dynamics(q, v, a2), 10 * a, rtol=0, atol=1e-9)


def test_inverse_dynamics_is_m_a_plus_h(robot: RobotModel) -> None:
    for q, v, a in random_states(robot, seed=7):
        M, h = robot.dynamics(q, v)
        np.testing.assert_allclose(robot.inverse_dynamics(q, v, a), M @ a + h, atol=1e-10)


def test_terms_consistent_with_kinematics_and_dynamics(robot: RobotModel) -> None:
    for q, v, _ in random_states(robot, seed=8):
        t = robot.terms(q, v)
        r, J, jdot_v = robot.kinematics(q, v)
        M, h = robot.dynamics(q, v)
        np.testing.assert_array_equal(t.r, r)
        np.testing.assert_array_equal(t.r, robot.forward_kinematics(q))
        np.testing.assert_array_equal(t.J, J)
        np.testing.assert_array_equal(t.Jdot_v, jdot_v)
        np.testing.assert_array_equal(t.M, M)
        np.testing.assert_array_equal(t.h, h)


def test_terms_arrays_are_not_overwritten_by_later_calls(robot: RobotModel) -> None:
    states = list(random_states(robot, seed=9, count=2))
    first = robot.terms(*states[0][:2])
    saved = ModelTerms(*(np.copy(x) for x in (first.r, first.J, first.Jdot_v, first.M, first.h)))
    robot.terms(*states[1][:2])
    robot.inverse_dynamics(*states[1])
    for name in ("r", "J", "Jdot_v", "M", "h"):
        np.testing.assert_array_equal(getattr(first, name), getattr(saved, name))


def test_integrate_is_q_plus_v_dt(robot: RobotModel) -> None:
    for q, v, _ in random_states(robot, seed=10, count=3):
        np.testing.assert_allclose(robot.integrate(q, v, 1e-3), q + 1e-3 * v, atol=1e-15)


@functools.cache
def _planar() -> RobotModel:
    return RobotModel.from_name("planar4")


@settings(max_examples=60, deadline=None)
@given(
    q=arrays(np.float64, 4, elements=st.floats(-math.pi, math.pi)),
    v=arrays(np.float64, 4, elements=st.floats(-4.0, 4.0)),
    tau=arrays(np.float64, 4, elements=st.floats(-2.0, 2.0)),
)
def test_planar_forward_then_inverse_dynamics_roundtrip(q, v, tau) -> None:
    planar = _planar()
    a = planar.forward_dynamics(q, v, tau)
    np.testing.assert_allclose(planar.inverse_dynamics(q, v, a), tau, rtol=0, atol=1e-9)


# --- armature -----------------------------------------------------------------------------
def test_puma_armature_from_sidecar_is_g2_jm(puma: RobotModel) -> None:
    # Corke's Puma560: Jm = 200e-6 (joints 1-3), 33e-6 (4-6) kg m^2; G as listed.
    jm = np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    gear = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    np.testing.assert_allclose(puma.armature, gear**2 * jm, rtol=1e-12)
    assert puma.armature[0] == pytest.approx(0.784, abs=1e-3)


def test_armature_adds_to_diagonal_of_m_and_armature_times_a_to_tau(puma: RobotModel) -> None:
    bare = RobotModel.from_name("puma560", armature=False)
    np.testing.assert_array_equal(bare.armature, np.zeros(6))
    for q, v, a in random_states(puma, seed=11, count=5):
        M, h = puma.dynamics(q, v)
        M0, h0 = bare.dynamics(q, v)
        np.testing.assert_allclose(M - M0, np.diag(puma.armature), atol=1e-12)
        np.testing.assert_allclose(h, h0, atol=1e-12)
        np.testing.assert_allclose(
            puma.inverse_dynamics(q, v, a) - bare.inverse_dynamics(q, v, a),
            puma.armature * a,
            atol=1e-10,
        )


def test_explicit_armature_array(planar: RobotModel) -> None:
    arm = [0.01, 0.02, 0.03, 0.04]
    loaded = RobotModel.from_name("planar4", armature=arm)
    np.testing.assert_array_equal(loaded.armature, arm)
    q = np.array([0.1, 0.2, 0.3, 0.4])
    M, _ = loaded.dynamics(q, np.zeros(4))
    M0, _ = planar.dynamics(q, np.zeros(4))
    np.testing.assert_allclose(np.diag(M - M0), arm, atol=1e-14)


# --- joint selection ----------------------------------------------------------------------
def test_subset_of_joints_locks_the_others_at_zero(planar: RobotModel) -> None:
    sub = RobotModel.from_name("planar4", joint_names=["joint1", "joint2", "joint3"])
    assert sub.n == 3 and sub.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_array_equal(sub.limits.position_lower, planar.limits.position_lower[:3])
    np.testing.assert_array_equal(sub.limits.effort, planar.limits.effort[:3])
    for q, v, _ in random_states(planar, seed=12, count=5):
        q[3] = v[3] = 0.0
        full = planar.terms(q, v)
        part = sub.terms(q[:3], v[:3])
        np.testing.assert_allclose(part.r, full.r, atol=1e-14)
        np.testing.assert_allclose(part.J, full.J[:, :3], atol=1e-14)
        np.testing.assert_allclose(part.Jdot_v, full.Jdot_v, atol=1e-13)
        np.testing.assert_allclose(part.M, full.M[:3, :3], atol=1e-14)
        np.testing.assert_allclose(part.h, full.h[:3], atol=1e-13)


def test_joint_order_follows_joint_names(puma: RobotModel) -> None:
    order = ["joint6", "joint2", "joint4", "joint1", "joint5", "joint3"]
    perm = [int(name[-1]) - 1 for name in order]
    shuffled = RobotModel.from_name("puma560", joint_names=order)
    assert shuffled.joint_names == tuple(order)
    np.testing.assert_array_equal(shuffled.armature, puma.armature[perm])
    np.testing.assert_array_equal(shuffled.limits.position_upper, puma.limits.position_upper[perm])
    for q, v, a in random_states(puma, seed=13, count=5):
        full = puma.terms(q, v)
        t = shuffled.terms(q[perm], v[perm])
        np.testing.assert_allclose(t.r, full.r, atol=1e-14)
        np.testing.assert_allclose(t.J, full.J[:, perm], atol=1e-14)
        np.testing.assert_allclose(t.Jdot_v, full.Jdot_v, atol=1e-13)
        np.testing.assert_allclose(t.M, full.M[np.ix_(perm, perm)], atol=1e-13)
        np.testing.assert_allclose(t.h, full.h[perm], atol=1e-12)
        tau = shuffled.inverse_dynamics(q[perm], v[perm], a[perm])
        np.testing.assert_allclose(tau, puma.inverse_dynamics(q, v, a)[perm], atol=1e-11)
        np.testing.assert_allclose(
            shuffled.forward_dynamics(q[perm], v[perm], tau), a[perm], atol=1e-9
        )
        np.testing.assert_allclose(
            shuffled.integrate(q[perm], v[perm], 0.1), puma.integrate(q, v, 0.1)[perm], atol=1e-15
        )


# --- the planar arm -----------------------------------------------------------------------
def test_planar_fk_at_paper_start_is_planar_sum(planar: RobotModel) -> None:
    theta0 = np.array([math.pi / 2, -math.pi / 3, -math.pi / 4, 0.0])  # paper, Sec. 4.2
    lengths = np.array([0.3, 0.3, 0.2, 0.2])  # paper, Table 4
    phi = np.cumsum(theta0)
    expected = np.array([lengths @ np.cos(phi), lengths @ np.sin(phi)])
    np.testing.assert_allclose(planar.forward_kinematics(theta0), expected, atol=1e-15)
    # By hand: x = 0.3 cos(pi/6) + 0.4 cos(pi/12), y = 0.3 + 0.15 - 0.4 sin(pi/12).
    np.testing.assert_allclose(expected, [0.6461779517, 0.3464723820], atol=1e-10)


def test_planar_gravity_torque_is_zero(planar: RobotModel) -> None:
    for q, _, _ in random_states(planar, seed=14):
        _, h = planar.dynamics(q, np.zeros(4))
        np.testing.assert_allclose(h, 0.0, atol=1e-14)


def test_planar_in_plane_gravity_would_exceed_the_paper_torque_bound() -> None:
    # The documented reason for the horizontal plane: held out level against in-plane gravity
    # the arm needs far more than tau+ = 2 Nm at joint 1.
    vertical = RobotModel.from_name("planar4", gravity=[0.0, -9.81, 0.0])
    _, h = vertical.dynamics(np.zeros(4), np.zeros(4))
    kg_per_m = 7850.0 * math.pi * 0.02**2  # steel bar, radius 0.02 m
    masses = [kg_per_m * a for a in (0.3, 0.3, 0.2, 0.2)]
    assert h[0] == pytest.approx(9.81 * sum(m * x for m, x in zip(masses, (0.15, 0.45, 0.7, 0.9))))
    assert h[0] > 6 * 2.0


def test_planar_limits(planar: RobotModel) -> None:
    np.testing.assert_allclose(planar.limits.position_lower, -math.pi)
    np.testing.assert_allclose(planar.limits.position_upper, math.pi)
    np.testing.assert_array_equal(planar.limits.velocity, 4.0)
    np.testing.assert_array_equal(planar.limits.effort, 2.0)
    np.testing.assert_array_equal(planar.armature, 0.0)


def test_puma_limits(puma: RobotModel) -> None:
    np.testing.assert_array_equal(puma.limits.velocity, 4.0)  # paper, Table 3
    np.testing.assert_array_equal(puma.limits.effort, 40.0)  # paper, Table 3
    assert np.all(puma.limits.position_lower < puma.limits.position_upper)
    np.testing.assert_array_equal(puma.gravity, [0.0, 0.0, -9.81])


# --- errors -------------------------------------------------------------------------------
def test_unknown_robot_lists_known_names() -> None:
    with pytest.raises(UnknownRobotError, match=r"'ur3'.*'puma560', 'planar4'"):
        RobotModel.from_name("ur3")


def test_unknown_tip_frame_lists_frames() -> None:
    with pytest.raises(UnknownFrameError, match=r"puma560\.urdf.*'flange'.*valid frames.*'tool'"):
        RobotModel.from_name("puma560", tip_frame="flange")


def test_unknown_joint_lists_joints() -> None:
    with pytest.raises(UnknownJointError, match=r"'joint7'.*'joint1', 'joint2'"):
        RobotModel.from_name("puma560", joint_names=["joint1", "joint7"])


def test_duplicate_joint_names() -> None:
    with pytest.raises(ModelInputError, match=r"joint_names: expected distinct"):
        RobotModel.from_name("planar4", joint_names=["joint1", "joint1"])


def test_unknown_task() -> None:
    with pytest.raises(ModelInputError, match=r"task: unknown task type 'pose'.*'position', 'xy'"):
        RobotModel.from_name("planar4", task="pose")


def test_missing_urdf(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.urdf"
    with pytest.raises(RobotFileError, match=r"nowhere\.urdf: URDF file not found"):
        RobotModel(path, tip_frame="tool")


def test_garbled_urdf(tmp_path: Path) -> None:
    path = tmp_path / "garbled.urdf"
    path.write_text('<robot name="x"><link name="a"><joint', encoding="utf-8")
    with pytest.raises(RobotFileError, match=r"garbled\.urdf: cannot parse the URDF"):
        RobotModel(path, tip_frame="a")


def _copy_planar(tmp_path: Path, sidecar: str | None) -> Path:
    path = tmp_path / "arm.urdf"
    shutil.copy(RobotModel.packaged_urdf("planar4"), path)
    if sidecar is not None:
        path.with_suffix(".yaml").write_text(sidecar, encoding="utf-8")
    return path


def test_garbled_sidecar(tmp_path: Path) -> None:
    path = _copy_planar(tmp_path, "armature: [1, 2\n")
    with pytest.raises(RobotFileError, match=r"arm\.yaml: cannot read the URDF sidecar"):
        RobotModel(path, tip_frame="tip")


def test_sidecar_with_unknown_key(tmp_path: Path) -> None:
    path = _copy_planar(tmp_path, "tip: tool\n")
    with pytest.raises(RobotFileError, match=r"arm\.yaml: unknown keys \['tip'\]"):
        RobotModel(path, tip_frame="tip")


def test_sidecar_armature_for_unknown_joint(tmp_path: Path) -> None:
    path = _copy_planar(tmp_path, "armature: {joint9: 0.1}\n")
    with pytest.raises(UnknownJointError, match=r"arm\.yaml: armature names unknown joint 'joint9"):
        RobotModel(path, tip_frame="tip")


def test_no_sidecar_means_zero_armature_and_default_gravity(tmp_path: Path) -> None:
    path = _copy_planar(tmp_path, None)
    model = RobotModel(path, tip_frame="tip")
    np.testing.assert_array_equal(model.armature, 0.0)
    np.testing.assert_array_equal(model.gravity, [0.0, 0.0, -9.81])
    with pytest.raises(RobotFileError, match=r"armature=True but .*arm\.urdf has no sidecar"):
        RobotModel(path, tip_frame="tip", armature=True)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"armature": [0.1, 0.2]}, r"armature: expected shape \(4,\), got shape \(2,\)"),
        ({"armature": [0.1, -0.2, 0, 0]}, r"armature: expected values >= 0"),
        ({"gravity": [0.0, 9.81]}, r"gravity: expected shape \(3,\), got shape \(2,\)"),
        ({"gravity": [0.0, 0.0, math.inf]}, r"gravity: expected finite values"),
    ],
)
def test_bad_construction_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ModelInputError, match=match):
        RobotModel.from_name("planar4", **kwargs)


CALLS = {
    "forward_kinematics": lambda m, q, v: m.forward_kinematics(q),
    "kinematics": lambda m, q, v: m.kinematics(q, v),
    "dynamics": lambda m, q, v: m.dynamics(q, v),
    "terms": lambda m, q, v: m.terms(q, v),
    "inverse_dynamics": lambda m, q, v: m.inverse_dynamics(q, v, np.zeros(6)),
    "forward_dynamics": lambda m, q, v: m.forward_dynamics(q, v, np.zeros(6)),
    "integrate": lambda m, q, v: m.integrate(q, v, 1e-3),
}


@pytest.mark.parametrize("call", sorted(CALLS))
def test_wrong_size_input(puma: RobotModel, call: str) -> None:
    with pytest.raises(ModelInputError, match=r"^q: expected shape \(6,\), got shape \(5,\)$"):
        CALLS[call](puma, np.zeros(5), np.zeros(6))


@pytest.mark.parametrize("call", sorted(set(CALLS) - {"forward_kinematics"}))
def test_nan_input(puma: RobotModel, call: str) -> None:
    v = np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    match = r"^v: expected finite values, got \[nan\] at indices \[2\]$"
    with pytest.raises(ModelInputError, match=match):
        CALLS[call](puma, np.zeros(6), v)


def test_other_bad_inputs(puma: RobotModel) -> None:
    with pytest.raises(ModelInputError, match=r"q: expected shape \(6,\), got shape \(1, 6\)"):
        puma.forward_kinematics(np.zeros((1, 6)))
    with pytest.raises(ModelInputError, match=r"q: expected a float vector"):
        puma.forward_kinematics(["a"] * 6)
    with pytest.raises(ModelInputError, match=r"tau: expected finite"):
        puma.forward_dynamics(np.zeros(6), np.zeros(6), [0, 0, 0, 0, 0, math.inf])
    with pytest.raises(ModelInputError, match=r"dt: expected a finite number"):
        puma.integrate(np.zeros(6), np.zeros(6), math.nan)


def test_every_error_is_a_robot_model_error() -> None:
    for exc in (
        RobotFileError,
        UnknownFrameError,
        UnknownJointError,
        UnknownRobotError,
        ModelInputError,
    ):
        assert issubclass(exc, RobotModelError)


def test_returned_limits_are_read_only(puma: RobotModel) -> None:
    with pytest.raises(ValueError, match="read-only"):
        puma.limits.effort[0] = 1000.0
