"""Compiled (numba) vector arithmetic of :class:`plant_sim.plant.Plant`'s RK4 step.

Each kernel performs exactly the floating-point operations, in the same order, as the numpy
expressions it replaces (element by element; numba does not contract a·b + c into a fused
multiply-add nor reassociate without ``fastmath``), so the plant's results are the same bit
for bit. They exist because a numpy expression on a 6-vector costs about a microsecond per
operator, and an RK4 step has about twenty of them.

Stage configurations use integrate(q, u, s) = q + u·s, exact for the 1-DoF joints the
model accepts (revolute, prismatic and continuous all integrate by adding the angle).
"""

from __future__ import annotations

import math

from numba import njit

# check_command's verdicts (or ≥ 0: the first joint beyond its bound).
COMMAND_OK = -1
COMMAND_NOT_FINITE = -2


@njit(cache=True)
def command_fault(tau, bound):  # pragma: no cover - compiled
    """COMMAND_NOT_FINITE if any entry of ``tau`` is NaN or infinite, else the first index i
    with |τ_i| > bound_i, else COMMAND_OK."""
    for i in range(tau.size):
        if not math.isfinite(tau[i]):
            return COMMAND_NOT_FINITE
    for i in range(tau.size):
        if abs(tau[i]) > bound[i]:
            return i
    return COMMAND_OK


@njit(cache=True)
def stage(q, v, u, a, s, q_out, v_out):  # pragma: no cover - compiled
    """q_out = q + u·s (the stage configuration); v_out = v + s·a (the stage velocity)."""
    for i in range(q.size):
        q_out[i] = q[i] + u[i] * s
        v_out[i] = v[i] + s * a[i]


@njit(cache=True)
def combine(q, v, v2, v3, v4, a1, a2, a3, a4, h, q_out, v_out):  # pragma: no cover - compiled
    """The RK4 update: q_out = q + ((v + 2·v2 + 2·v3 + v4)/6)·h and
    v_out = v + (h/6)·(a1 + 2·a2 + 2·a3 + a4)."""
    c = h / 6.0
    for i in range(q.size):
        u = (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]) / 6.0
        q_out[i] = q[i] + u * h
        v_out[i] = v[i] + c * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@njit(cache=True)
def settle(v_start, q, v, dt, mean_out):  # pragma: no cover - compiled
    """mean_out = (v − v_start)/dt; True when q and v are finite."""
    ok = True
    for i in range(q.size):
        mean_out[i] = (v[i] - v_start[i]) / dt
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            ok = False
    return ok
