"""The viability option of joint_bounds keeps the angle limits that the paper's κ1 term cannot."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rnn_controller.joint_bounds import JointBounds, acceleration_box


def bounds(mode: str, n: int = 1) -> JointBounds:
    f = lambda x: np.full(n, x)  # noqa: E731
    return JointBounds(
        f(-1.0),
        f(1.0),
        f(-4.0),
        f(4.0),
        f(-4.0),
        f(4.0),
        kappa1=20.0,
        kappa2=20.0,
        margin=0.1,
        mode=mode,
        dt=0.001,
    )


def drive(mode: str, q0: float, v0: float, side: str, steps: int = 1500) -> float:
    """Push a joint as hard as the box allows towards one limit, the acceleration held over each
    step (integrated exactly, as the plant's RK4 does for a held acceleration); return the worst
    excursion beyond θ± ∓ ϑ."""
    b = bounds(mode)
    q, v = np.array([q0]), np.array([v0])
    worst = -np.inf
    for _ in range(steps):
        lo, hi, _ = acceleration_box(b, q, v)
        a = hi if side == "up" else lo
        q = q + v * b.dt + 0.5 * a * b.dt**2
        v = v + a * b.dt
        worst = max(worst, float(q[0] - 0.9) if side == "up" else float(-0.9 - q[0]))
    return worst


@settings(max_examples=25, deadline=None)
@given(q0=st.floats(-0.85, 0.85), v0=st.floats(-3.9, 3.9), side=st.sampled_from(["up", "down"]))
def test_viability_box_never_lets_a_joint_past_its_limit(q0: float, v0: float, side: str) -> None:
    # Only states from which stopping is possible at all: |v|² ≤ 2·a_max·distance.
    dist = (0.9 - q0) if v0 > 0 else (q0 + 0.9)
    if v0 * v0 > 2 * 4.0 * dist:
        return
    # The bounds are derived for exact integration of the held acceleration: not even the
    # O(a·dt²) overshoot a first-order integrator would add (1.5e-6 rad here).
    assert drive("viability", q0, v0, side) <= 1e-12


def test_the_papers_spring_term_overshoots_where_viability_does_not() -> None:
    assert drive("paper", 0.0, 2.0, "up") > 0.5  # even past θ⁺ itself (1.0 rad)
    assert drive("viability", 0.0, 2.0, "up") <= 1e-12


def test_viability_keeps_the_puma_inside_its_angle_limits_under_constant_disturbance(
    tmp_path,
) -> None:
    from pathlib import Path

    from experiments.metrics import compute_metrics
    from experiments.sim import run_scenario

    root = Path(__file__).resolve().parent.parent
    text = (root / "scenarios" / "puma_butterfly_constant.yaml").read_text()
    f = tmp_path / "via.yaml"
    f.write_text(
        text.replace("    margin: 0.1\n", "    margin: 0.1\n    position_bound: viability\n")
    )
    m = compute_metrics(run_scenario(f))
    assert m["max_violation"]["position"] == 0.0
    assert m["tracking_error_max"] < 2e-4
    assert m["max_violation"]["acceleration"] <= 1e-6 and m["max_violation"]["torque"] <= 1e-6
