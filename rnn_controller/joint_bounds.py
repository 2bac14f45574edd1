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

Beyond the paper, ``mode="viability"`` replaces the two soft terms by the discrete-time bounds
of Del Prete (IEEE RA-L 2018, "Joint position and velocity bounds in discrete-time
acceleration/torque control of robot manipulators"): θ̈ such that after one step of Δt the
joint can still stop before its angle limit with the hard deceleration θ̈⁻/θ̈⁺, and reaches no
velocity beyond θ̇±. Unlike the κ1 spring of (5) this keeps θ inside [θ⁻, θ⁺] whenever the
commanded θ̈ is realised (undisturbed plant, or ω entering b0).

:func:`recovery_box` is the box of the controller's recovery command (see :mod:`.controller`),
used only while some joint is outside [θ⁻, θ⁺] or (10) is infeasible: inside [θ⁻ + ϑ, θ⁺ − ϑ]
the viability bounds above (with ``brake``, the deceleration each joint can get, when that is
less than the hard θ̈ limits: a torque-limited arm); beyond it, a damped return instead of the
collapsed box, the joint's velocity being held at or below (in magnitude, towards the limit it
crossed) the return profile v_ret = −k_r·(θ − (θ⁺ − ϑ) + ϑ) ∈ [θ̇⁻, 0] (mirrored below): an
exponential approach with time constant 1/k_r [s] that enters the margin band at k_r·ϑ rad/s,
with every θ̈ inside the hard box [θ̈⁻, θ̈⁺] and no spring (no velocity is stored that the box
would later have to absorb).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["JointBounds", "acceleration_box", "recovery_box"]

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
    mode: str = "paper"
    """``paper``: (5) as printed; ``viability``: the discrete-time viability bounds."""
    dt: float = 0.001
    """Control period [s] (``viability`` mode)."""


def acceleration_box(
    b: JointBounds, q: FloatArray, v: FloatArray
) -> tuple[FloatArray, FloatArray, int]:
    """ξ⁻, ξ⁺ at joint angles ``q`` [rad] and velocities ``v`` [rad/s]; and how many joints
    were adjusted.

    The result always satisfies θ̈⁻ ≤ ξ⁻ ≤ ξ⁺ ≤ θ̈⁺ (given θ̈⁻ ≤ θ̈⁺).
    """
    a_lo, a_hi = b.acceleration_lower, b.acceleration_upper
    if b.mode == "viability":
        up, lo = _viability(b, q, v)
    else:
        up = np.minimum(
            b.kappa1 * (b.position_upper - b.margin - q), b.kappa2 * (b.velocity_upper - v)
        )
        lo = np.maximum(
            b.kappa1 * (b.position_lower + b.margin - q), b.kappa2 * (b.velocity_lower - v)
        )
    up = np.clip(up, a_lo, a_hi)
    lo = np.clip(lo, a_lo, a_hi)
    bad = lo > up
    adjusted = int(np.count_nonzero(bad))
    if adjusted:
        mid = 0.5 * (lo + up)
        lo = np.where(bad, mid, lo)
        up = np.where(bad, mid, up)
    return lo, up, adjusted


def recovery_box(
    b: JointBounds,
    q: FloatArray,
    v: FloatArray,
    rate: float,
    brake: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, int]:
    """Box of the recovery command at angles ``q`` [rad] and velocities ``v`` [rad/s].

    ``rate`` is k_r [1/s], the rate of the return of a joint beyond θ± ∓ ϑ (see the module
    docstring). ``brake`` = (down, up) [rad/s²]: the largest deceleration each joint can get towards
    θ̈⁻ resp. θ̈⁺ (e.g. what its torque limits give it); the viability bounds stop it with no more
    than that (and no more than the hard limits). None: the hard limits. Returns ξ⁻, ξ⁺ with θ̈⁻ ≤
    ξ⁻ ≤ ξ⁺ ≤ θ̈⁺, and the number of joints whose two bounds still crossed and were collapsed onto
    their midpoint (only when the joint is beyond its velocity limit, moving back, and beyond the
    other angle limit's band at once).
    """
    a_lo, a_hi = b.acceleration_lower, b.acceleration_upper
    up, lo = _viability(b, q, v, brake)
    q_hi = b.position_upper - b.margin
    q_lo = b.position_lower + b.margin
    # Beyond θ⁺ − ϑ: θ̇ ≤ v_ret within one period (as hard as the box allows), v_ret ≤ 0.
    v_ret_hi = np.clip(-rate * (q - q_hi + b.margin), b.velocity_lower, 0.0)
    up = np.where(q > q_hi, np.minimum((v_ret_hi - v) / b.dt, (b.velocity_upper - v) / b.dt), up)
    # Below θ⁻ + ϑ, mirrored: θ̇ ≥ v_ret ≥ 0.
    v_ret_lo = np.clip(rate * (q_lo - q + b.margin), 0.0, b.velocity_upper)
    lo = np.where(q < q_lo, np.maximum((v_ret_lo - v) / b.dt, (b.velocity_lower - v) / b.dt), lo)
    up = np.clip(up, a_lo, a_hi)
    lo = np.clip(lo, a_lo, a_hi)
    bad = lo > up
    adjusted = int(np.count_nonzero(bad))
    if adjusted:
        mid = 0.5 * (lo + up)
        lo = np.where(bad, mid, lo)
        up = np.where(bad, mid, up)
    return lo, up, adjusted


def _viability(
    b: JointBounds,
    q: FloatArray,
    v: FloatArray,
    brake: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    dt = b.dt
    q_hi = b.position_upper - b.margin
    q_lo = b.position_lower + b.margin
    # Upper side: stop before q_hi with the hard deceleration a_max = −θ̈⁻.
    a_max = np.maximum(-b.acceleration_lower, 1e-9)
    if brake is not None:
        a_max = np.clip(brake[0], 1e-9, a_max)
    up_pos = 2.0 * (q_hi - q - dt * v) / dt**2
    A = dt * dt
    B = dt * (2.0 * v + a_max * dt)
    C = v * v - 2.0 * a_max * (q_hi - q - dt * v)
    disc = B * B - 4.0 * A * C
    up_via = np.where(
        disc >= 0, np.maximum(-v / dt, (-B + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * A)), -v / dt
    )
    up = np.minimum.reduce([up_pos, up_via, (b.velocity_upper - v) / dt])
    # Lower side, mirrored: stop before q_lo with the hard acceleration θ̈⁺.
    a_max = np.maximum(b.acceleration_upper, 1e-9)
    if brake is not None:
        a_max = np.clip(brake[1], 1e-9, a_max)
    lo_pos = 2.0 * (q_lo - q - dt * v) / dt**2
    B = dt * (-2.0 * v + a_max * dt)
    C = v * v - 2.0 * a_max * (q - q_lo + dt * v)
    disc = B * B - 4.0 * A * C
    lo_via = np.where(
        disc >= 0, np.minimum(-v / dt, -(-B + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * A)), -v / dt
    )
    lo = np.maximum.reduce([lo_pos, lo_via, (b.velocity_lower - v) / dt])
    return up, lo
