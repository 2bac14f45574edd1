"""Joint torque limits (3d) as the two rows (10c, 10d) on θ̈, through τ = M(θ)θ̈ + c + g (6)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["torque_rows"]

FloatArray = NDArray[np.float64]


def torque_rows(
    h: FloatArray, tau_lower: FloatArray, tau_upper: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """b1 = τ⁺ − (c + g) and b2 = −τ⁻ + (c + g), so that M θ̈ ≤ b1 and −M θ̈ ≤ b2 [Nm].

    ``h`` is c(θ, θ̇) + g(θ) [Nm].
    """
    return tau_upper - h, -tau_lower + h
