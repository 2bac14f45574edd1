"""The velocity-level baseline (11) of Remark 1 (from the paper's reference [12]).

    minimise ½‖θ̇‖²  s.t.  J θ̇ = ṙ_d − k1 (r − r_d),
                          max(k2(θ⁻ − θ), θ̇⁻) ≤ θ̇ ≤ min(θ̇⁺, k2(θ⁺ − θ))

It commands a joint velocity. On a torque-controlled robot the velocity command is realised
over one sampling period Δt, so the implied acceleration is θ̈ = (θ̇_cmd − θ̇)/Δt and the torque
τ = M θ̈ + c + g: neither is bounded by (11), and the start-up peak scales with 1/Δt.
The conventional acceleration-level scheme (22) is (10) with PD feedback; it is built by
:func:`rnn_controller.scheme.build_qp` with ``scheme="scheme22"``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .qp import Status

__all__ = ["velocity_qp_bounds", "solve_scheme11"]

FloatArray = NDArray[np.float64]


def velocity_qp_bounds(
    q: FloatArray,
    k2: float,
    pos_lo: FloatArray,
    pos_hi: FloatArray,
    vel_lo: FloatArray,
    vel_hi: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Box of (11c) on θ̇ [rad/s]; an empty box collapses onto its midpoint (as for (10))."""
    lo = np.maximum(k2 * (pos_lo - q), vel_lo)
    hi = np.minimum(vel_hi, k2 * (pos_hi - q))
    bad = lo > hi
    if np.any(bad):
        mid = 0.5 * (lo + hi)
        lo, hi = np.where(bad, mid, lo), np.where(bad, mid, hi)
    return lo, hi


def solve_scheme11(
    J: FloatArray, rhs: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, Status]:
    """θ̇ of (11) by daqp; if J θ̇ = rhs is unreachable in the box, the nearest point
    (weighted LS)."""
    import daqp

    n, m = J.shape[1], J.shape[0]
    bu = np.concatenate((hi, rhs))
    bl = np.concatenate((lo, rhs))
    sense = np.zeros(n + m, dtype=np.int32)
    sense[n:] = 5
    x, _f, flag, _info = daqp.solve(np.eye(n), np.zeros(n), J, bu, bl, sense)
    if flag >= 1 and x is not None:
        return np.asarray(x, dtype=np.float64), Status.SOLVED
    w = 1e6
    x, _f, flag, _info = daqp.solve(
        np.eye(n) + w * J.T @ J,
        -w * J.T @ rhs,
        np.zeros((0, n)),
        hi,
        lo,
        np.zeros(n, dtype=np.int32),
    )
    if flag >= 1 and x is not None:
        return np.asarray(x, dtype=np.float64), Status.INFEASIBLE
    return np.clip(np.zeros(n), lo, hi), Status.INFEASIBLE
