"""The paper's claims, reproduced in-process from the scenario files (the README's table).

Every scenario is run once per test session (two processes in parallel) at the paper's
settings: 1 kHz control, plant step 1 ms (RK4, torque held over the step), RNN in converge mode.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

# Every scenario of the paper runs once per session (about 2-10 minutes on 2 cores).
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
SC = ROOT / "scenarios"

SCHEME10 = sorted(p.stem for p in SC.glob("*.yaml") if "scheme" not in p.stem)
# ω = 1 m/s² (constant) or up to 1 m/s² (random) acting on the 10 kg planar arm needs about
# 5 Nm at joint 1, beyond τ⁺ = 2 Nm: not rejectable, and box ∩ torque rows becomes empty.
# The torque bounds still hold there (tested below); the acceleration box yields.
OVERPOWERED = {"planar_circle_constant_plantside", "planar_circle_random_plantside"}
OTHERS = [
    "puma_butterfly_scheme11",
    "puma_triangle_scheme11",
    "puma_butterfly_constant_scheme22",
    "puma_triangle_constant_scheme22",
    "puma_butterfly_linear_scheme22",
    "puma_triangle_linear_scheme22",
]


def _run(name: str):
    from experiments.metrics import compute_metrics
    from experiments.sim import run_scenario

    ts = run_scenario(SC / f"{name}.yaml")
    return name, ts, compute_metrics(ts)


@pytest.fixture(scope="session")
def runs() -> dict:
    names = SCHEME10 + OTHERS
    with ProcessPoolExecutor(max_workers=2) as pool:
        return {n: (ts, m) for n, ts, m in pool.map(_run, names)}


def test_scenario_files_are_what_the_generator_writes() -> None:
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_scenarios.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("name", [n for n in SCHEME10 if n not in OVERPOWERED])
def test_scheme10_keeps_commanded_acceleration_and_torque_within_bounds(runs, name: str) -> None:
    _ts, m = runs[name]
    assert m["max_violation"]["acceleration"] <= 1e-6
    assert m["max_violation"]["torque"] <= 1e-6


@pytest.mark.parametrize("name", sorted(OVERPOWERED))
def test_torque_stays_within_bounds_even_when_the_disturbance_overpowers_the_arm(
    runs, name: str
) -> None:
    ts, m = runs[name]
    assert m["max_violation"]["torque"] <= 1e-9
    assert m["tracking_error_max"] > 0.05  # really overpowered: this is not a tracking run


@pytest.mark.parametrize("name", ["puma_butterfly", "puma_triangle", "planar_circle"])
def test_undisturbed_runs_respect_every_bound(runs, name: str) -> None:
    _ts, m = runs[name]
    v = m["max_violation"]
    assert v["position"] == 0.0 and v["velocity"] <= 1e-9
    assert v["acceleration"] <= 1e-6 and v["torque"] <= 1e-6


@pytest.mark.parametrize(
    ("name", "bound"), [("puma_butterfly", 2e-4), ("puma_triangle", 2e-4), ("planar_circle", 1e-4)]
)
def test_scheme10_tracks_after_the_transient(runs, name: str, bound: float) -> None:
    # Paper: tracking error at the 1e-4 level (Figs. 1, 2, 5), judged after the 5 s transient.
    _ts, m = runs[name]
    assert m["tracking_error_max"] < bound
    assert m["tracking_error_final"] < bound


@pytest.mark.parametrize("path", ["butterfly", "triangle"])
def test_velocity_level_scheme11_blows_through_the_acceleration_level_bounds_at_start(
    runs, path: str
) -> None:
    # Paper: up to ±200 rad/s² and ±600 Nm at the start (Figs. 1e-f, 2e-f). The implied θ̈ is
    # (θ̇_cmd − θ̇)/Δt, so its peak scales with 1/Δt; here Δt = 1 ms.
    ts, m = runs[f"puma_{path}_scheme11"]
    assert ts.meta["dt"] == 0.001
    assert max(m["peak_abs_acceleration"]) > 50 * 4.0
    assert max(m["peak_abs_torque"]) > 10 * 40.0
    start = ts.t < 0.05
    assert np.abs(ts.qdd[start]).max() == pytest.approx(max(m["peak_abs_acceleration"]))
    assert m["tracking_error_max"] < 1e-4  # while it tracks the path itself well


@pytest.mark.parametrize("path", ["butterfly", "triangle"])
def test_constant_disturbance_in_b0_scheme22_keeps_a_steady_error_scheme10_removes_it(
    runs, path: str
) -> None:
    _, m10 = runs[f"puma_{path}_constant"]
    _, m22 = runs[f"puma_{path}_constant_scheme22"]
    # (22): the PD loop settles at e = ω/δ1 = √3/21 ≈ 0.082 m; (10): the integral removes it.
    assert m22["tracking_error_final"] == pytest.approx(np.sqrt(3) / 21, rel=0.05)
    assert m10["tracking_error_final"] < 2e-4
    assert m22["tracking_error_final"] > 100 * m10["tracking_error_final"]


@pytest.mark.parametrize("path", ["butterfly", "triangle"])
def test_constant_disturbance_acting_on_the_puma_defeats_scheme10_until_the_recovery(
    runs, path: str
) -> None:
    # The same ω = (1, 1, 1) m/s² that (10) removes when it enters b0 (test above), acting on the
    # robot (θ̈ += J⁺ω): rejecting it drives the self-motion (joint 4 past θ⁺) until the task
    # is infeasible inside the bounds; (10) alone loses the path there (README), the recovery
    # command (default on) brings the joint back and the tip onto the path.
    _, m_b0 = runs[f"puma_{path}_constant"]
    _, m = runs[f"puma_{path}_constant_plantside"]
    assert m_b0["tracking_error_max"] < 2e-4
    assert m["infeasible_steps"] > 100
    assert m["max_violation"]["position"] > 0.1
    assert m["tracking_error_final"] < 2e-4
    # The commands stay in their bounds; the robot's actual θ̈ does not (J⁺ω comes on top).
    assert m["max_violation"]["acceleration"] <= 1e-6 and m["max_violation"]["torque"] <= 1e-6
    assert m["max_violation"]["actual_acceleration"] > 0.1


@pytest.mark.parametrize("path", ["butterfly", "triangle"])
def test_linear_disturbance_scheme22_error_grows_scheme10_stays_bounded(runs, path: str) -> None:
    ts10, m10 = runs[f"puma_{path}_linear"]
    ts22, _ = runs[f"puma_{path}_linear_scheme22"]
    e10, e22 = ts10.error_norm, ts22.error_norm
    i10 = int(np.searchsorted(ts22.t, 10.0))
    assert e22[-1] > 1.8 * e22[i10]  # (22): e ≈ ω(t)/δ1 grows with t
    assert e10[-1] < 1.05 * e10[i10]  # (10): the ramp leaves a constant error ≈ rate/γ
    assert e10[int(np.searchsorted(ts10.t, 5.0)) :].max() < 3e-3
    assert e22[-1] > 10 * e10[-1]


def test_planar_circle_holds_the_papers_torque_bounds_and_reaches_them(runs) -> None:
    ts, m = runs["planar_circle"]
    lo, hi = (
        np.array(ts.meta["limits"]["torque_lower"]),
        np.array(ts.meta["limits"]["torque_upper"]),
    )
    assert np.all(lo == -0.3) and np.all(hi == 2.0)
    assert m["max_violation"]["torque"] == 0.0
    at_hi = ts.tau >= hi - 1e-6
    at_lo = ts.tau <= lo + 1e-6
    assert at_hi.any() and at_lo.any()  # the bounds bind (Fig. 5(d))
    # λ2 > 0 only while τ sits on τ⁺, λ3 > 0 only while on τ⁻ (Fig. 5(e, f)).
    solved = ts.status == 0
    assert np.all(at_hi[(ts.lam2 > 1e-7) & solved[:, None]])
    assert np.all(at_lo[(ts.lam3 > 1e-7) & solved[:, None]])
    assert (ts.lam2 > 1e-7).any() and (ts.lam3 > 1e-7).any()


def test_planar_setup_as_printed_is_inconsistent() -> None:
    # θ1(0) = π/2 lies outside θ± = ±1, and no posture inside ±(1 − ϑ) reaches the whole circle:
    # the reason for the documented reading θ± = ±2 rad.
    from scipy.optimize import minimize

    from robot_model import RobotModel

    arm = RobotModel.from_name("planar4")
    assert np.pi / 2 > 1.0
    worst = 0.0
    for t in np.linspace(0.0, 4 * np.pi, 24):
        target = np.array([0.5 + 0.1 * np.cos(0.5 * t), 0.3 + 0.1 * np.sin(0.5 * t)])
        best = min(
            minimize(
                lambda q, target=target: float(np.sum((arm.forward_kinematics(q) - target) ** 2)),
                np.random.default_rng(s).uniform(-0.9, 0.9, 4),
                bounds=[(-0.9, 0.9)] * 4,
            ).fun
            for s in range(6)
        )
        worst = max(worst, float(np.sqrt(best)))
    assert worst > 0.01  # some point of the circle is more than 1 cm out of reach
