"""The task rows (10b): the right-hand side b0 of J θ̈ = b0 for scheme (10) and scheme (22).

e  = r − r_d,     ė = J θ̇ − ṙ_d
(10)  b0 = r̈_d − J̇θ̇ − α e − β ė − γ ∫₀ᵗ e dt + ω
(22)  b0 = r̈_d − J̇θ̇ − δ1 e − δ2 ė + ω          (r̈_d where the paper's (22b) misprints ṙ_d)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["task_errors", "b0_integral", "b0_pd"]

FloatArray = NDArray[np.float64]


def task_errors(
    r: FloatArray, J: FloatArray, v: FloatArray, r_d: FloatArray, rd_d: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Position error e [m] and velocity error ė [m/s] of the tip."""
    return r - r_d, J @ v - rd_d


def b0_integral(
    rdd_d: FloatArray,
    Jdot_v: FloatArray,
    e: FloatArray,
    edot: FloatArray,
    e_int: FloatArray,
    omega: FloatArray,
    alpha: float,
    beta: float,
    gamma: float,
) -> FloatArray:
    """b0 of scheme (10) with the integral of e (``e_int`` [m·s]) and disturbance ω [m/s²]."""
    return rdd_d - Jdot_v - alpha * e - beta * edot - gamma * e_int + omega


def b0_pd(
    rdd_d: FloatArray,
    Jdot_v: FloatArray,
    e: FloatArray,
    edot: FloatArray,
    omega: FloatArray,
    delta1: float,
    delta2: float,
) -> FloatArray:
    """b0 of the conventional scheme (22): PD feedback only."""
    return rdd_d - Jdot_v - delta1 * e - delta2 * edot + omega
