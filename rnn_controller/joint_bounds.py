"""Joint angle, velocity and acceleration limits as one box on θ̈: ξ⁻, ξ⁺ of (5) / (10e, 10f).

    ξ⁺ = min{ κ1(θ⁺ − ϑ − θ), κ2(θ̇⁺ − θ̇), θ̈⁺ }
    ξ⁻ = max{ κ1(θ⁻ + ϑ − θ), κ2(θ̇⁻ − θ̇), θ̈⁻ }

The paper leaves open what happens when the box is empty (ξ⁻ > ξ⁺), which occurs as soon as a
joint starts outside [θ⁻ + ϑ, θ⁺ − ϑ] (e.g. the planar arm's θ1(0) = π/2 > θ⁺ = 1): the
position term then asks for more deceleration than θ̈⁻ allows. The rule here, deterministic and
documented: the angle and velocity terms are first clipped into the hard acceleration box
[θ̈⁻, θ̈⁺] (the actuator cannot do more, so a soft bound asking for more is read as "as much as
allowed"); if the two soft terms still conflict, both bounds collapse onto their midpoint.
The number of joints so adjusted is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["JointBounds", "acceleration_box"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class JointBounds:
    """Per-joint limits (model joint order) and the gains of (5). Units rad, rad/s, rad/s²."""

    position_lower: FloatArray
    position_upper: FloatArray
    velocity_lower: FloatArray
    velocity_upper: FloatArray
    acceleration_lower: FloatArray
    acceleration_upper: FloatArray
    kappa1: float = 20.0
    """Gain of the angle term [1/s²]."""
    kappa2: float = 20.0
    """Gain of the velocity term [1/s]."""
    margin: float = 0.1
    """ϑ: safety margin inside the angle limits [rad]."""


def acceleration_box(b: JointBounds, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray, int]:
    """ξ⁻, ξ⁺ at joint angles ``q`` [rad] and velocities ``v`` [rad/s]; and how many joints were adjusted.

    The result always satisfies θ̈⁻ ≤ ξ⁻ ≤ ξ⁺ ≤ θ̈⁺ (given θ̈⁻ ≤ θ̈⁺).
    """
    a_lo, a_hi = b.acceleration_lower, b.acceleration_upper
    up = np.minimum(b.kappa1 * (b.position_upper - b.margin - q), b.kappa2 * (b.velocity_upper - v))
    lo = np.maximum(b.kappa1 * (b.position_lower + b.margin - q), b.kappa2 * (b.velocity_lower - v))
    up = np.clip(up, a_lo, a_hi)
    lo = np.clip(lo, a_lo, a_hi)
    bad = lo > up
    adjusted = int(np.count_nonzero(bad))
    if adjusted:
        mid = 0.5 * (lo + up)
        lo = np.where(bad, mid, lo)
        up = np.where(bad, mid, up)
    return lo, up, adjusted
