"""The packaged PUMA 560 against Corke's Robotics Toolbox ``models.DH.Puma560``.

The toolbox model is brought to the same parameter choices as ours: d1 = 0 (the paper's
Table 2; the toolbox carries d1 = 0.6718 m, a pure height shift), a tool 0.2 m along z6,
friction fully off (``nofriction`` removes only Coulomb friction unless told otherwise), and
gravity 9.81 m/s^2 along -z. Its inertia matrix includes the rotor inertia G^2 Jm.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from robot_model import RobotModel

rtb = pytest.importorskip("roboticstoolbox")
SE3 = pytest.importorskip("spatialmath").SE3

N_STATES = 25
TOL = 1e-9


def toolbox_puma(*, rotor_inertia: bool = True):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = rtb.models.DH.Puma560().nofriction(coulomb=True, viscous=True)
    robot.links[0].d = 0.0
    robot.tool = SE3(0.0, 0.0, 0.2)
    if not rotor_inertia:
        for link in robot.links:
            link.Jm = 0.0
    # The links of a nofriction() copy still point at the original robot, so their setters
    # mark the wrong robot's C inverse-dynamics cache stale: invalidate ours explicitly.
    robot.dynchanged()
    np.testing.assert_array_equal(robot.gravity, [0.0, 0.0, -9.81])
    for link in robot.links:
        assert link.B == 0.0 and np.all(link.Tc == 0.0)
    return robot


def states(seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        yield rng.uniform(-np.pi, np.pi, 6), rng.uniform(-3.0, 3.0, 6)


@pytest.fixture(scope="module")
def toolbox():
    return toolbox_puma()


@pytest.fixture(scope="module")
def puma() -> RobotModel:
    return RobotModel.from_name("puma560")


def test_fk_and_jacobian_match_toolbox(puma: RobotModel, toolbox) -> None:
    for q, v in states(seed=21):
        t = puma.terms(q, v)
        np.testing.assert_allclose(t.r, toolbox.fkine(q).t, rtol=0, atol=TOL)
        np.testing.assert_allclose(t.J, toolbox.jacob0(q)[:3], rtol=0, atol=TOL)


def test_jdot_v_matches_toolbox(puma: RobotModel, toolbox) -> None:
    for q, v in states(seed=22):
        expected = toolbox.jacob0_dot(q, v)[:3] @ v
        np.testing.assert_allclose(puma.terms(q, v).Jdot_v, expected, rtol=0, atol=TOL)


def test_dynamics_match_toolbox(puma: RobotModel, toolbox) -> None:
    for q, v in states(seed=23):
        t = puma.terms(q, v)
        np.testing.assert_allclose(t.M, toolbox.inertia(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(t.h, toolbox.rne(q, v, np.zeros(6)), rtol=0, atol=TOL)
        # c and g separately, so that a sign slip in one cannot hide in the other.
        np.testing.assert_allclose(
            puma.dynamics(q, np.zeros(6))[1], toolbox.gravload(q), rtol=0, atol=TOL
        )


def test_inverse_dynamics_matches_toolbox(puma: RobotModel, toolbox) -> None:
    rng = np.random.default_rng(24)
    for q, v in states(seed=24):
        a = rng.uniform(-4.0, 4.0, 6)
        np.testing.assert_allclose(
            puma.inverse_dynamics(q, v, a), toolbox.rne(q, v, a), rtol=0, atol=TOL
        )


def test_without_armature_matches_toolbox_without_rotor_inertia() -> None:
    bare = RobotModel.from_name("puma560", armature=False)
    toolbox = toolbox_puma(rotor_inertia=False)
    rng = np.random.default_rng(25)
    for q, v in states(seed=25):
        a = rng.uniform(-4.0, 4.0, 6)
        M, h = bare.dynamics(q, v)
        np.testing.assert_allclose(M, toolbox.inertia(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(h, toolbox.rne(q, v, np.zeros(6)), rtol=0, atol=TOL)
        np.testing.assert_allclose(
            bare.inverse_dynamics(q, v, a), toolbox.rne(q, v, a), rtol=0, atol=TOL
        )


def test_armature_difference_is_toolbox_g2_jm(puma: RobotModel) -> None:
    robot = rtb.models.DH.Puma560()
    np.testing.assert_allclose(puma.armature, [lk.G**2 * lk.Jm for lk in robot.links], rtol=1e-14)


def test_limits_are_toolbox_qlim(puma: RobotModel) -> None:
    qlim = rtb.models.DH.Puma560().qlim
    np.testing.assert_allclose(puma.limits.position_lower, qlim[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(puma.limits.position_upper, qlim[1], rtol=0, atol=1e-15)


def test_kinematics_is_paper_table_2() -> None:
    # The toolbox model's DH table equals Table 2 apart from d1 (0.6718 there, 0 here).
    robot = rtb.models.DH.Puma560()
    np.testing.assert_allclose([lk.a for lk in robot.links], [0, 0.4318, 0.0203, 0, 0, 0])
    np.testing.assert_allclose([lk.d for lk in robot.links][1:], [0, 0.15005, 0.4318, 0, 0])
    np.testing.assert_allclose(
        [lk.alpha for lk in robot.links], np.pi / 2 * np.array([1, 0, -1, 1, -1, 0])
    )


def test_home_position_fits_paper_path(puma: RobotModel) -> None:
    # At theta = 0, r = (a2 + a3, -d3, d4 + tool) = (0.4521, -0.15005, 0.6318): the centre x and
    # the height z of the paper's butterfly path (20), which fit d1 = 0 and a 0.2 m tool.
    np.testing.assert_allclose(
        puma.forward_kinematics(np.zeros(6)), [0.4521, -0.15005, 0.6318], atol=1e-15
    )
