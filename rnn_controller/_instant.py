"""The common control instant of scheme (10)/(22), compiled (numba) in one function.

:func:`control_instant` does, in one call from Python, what the readable modules do one
numpy call at a time (:mod:`.task`, :mod:`.scheme`, :mod:`.joint_bounds`,
:mod:`.torque_bounds`, :mod:`.solve` and :mod:`.rnn`), in the same floating-point operations
and order, so that its results equal theirs bit for bit (``tests/test_controller.py``):

1. model terms from Pinocchio's outputs (Pinocchio's joint order → the model's, M symmetrised
   from its upper triangle as :meth:`robot_model.RobotModel.terms` does);
2. task errors e = r − r_d, ė = Jθ̇ − ṙ_d, the integral e_int + e·Δt, b0 of (10) or (22);
3. torque rows b1 = τ⁺ − h, b2 = −τ⁻ + h; the box ξ⁻, ξ⁺ of (5) (or the viability bounds),
   clipped into [θ̈⁻, θ̈⁺] and collapsed onto the midpoint where they cross;
4. the network (15) integrated to its equilibrium from the warm start (:func:`._kernels.converge`,
   the watchdog's first ``max_iter`` steps);
5. τ = M θ̈ + h and its clip into [τ⁻, τ⁺].

It settles only the common case: a finite instance inside the angle limits whose network
converges. Anything else returns a ``DECLINED_*`` code and the caller runs the general Python
path from the same state (nothing here mutates the caller's state but ``out``).

Memory: the results go into ``out``, one flat buffer the caller supplies per instant (its
views are the arrays the controller hands out, so they must not be overwritten by the next
instant); the few small temporaries (the terms in the model's order, b0, b1, b2 and the
network's work vectors) are allocated by numba inside the call, never by Python.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._kernels import CHECK_OK, CODE_SOLVED, check_instance, converge

DONE = 0
DECLINED_OUTSIDE = 1  # a joint outside [θ⁻, θ⁺] with the recovery on
DECLINED_INSTANCE = 2  # non-finite data or a crossed box: solve()'s fallbacks decide
DECLINED_UNCONVERGED = 3  # the network did not settle within the watchdog's steps
DECLINED_NON_FINITE = 4  # θ̈ or τ not finite

# The configuration is one float64 vector (fewer arguments: each costs at every call):
# ``lim`` (8, n) row by row, then ``par``, then ``perm`` (n) — see :func:`pack_config`.
# Rows of ``lim`` (REST: θ_rest of the posture term):
POS_LO, POS_HI, VEL_LO, VEL_HI, ACC_LO, ACC_HI, TAU_LO, TAU_HI, REST = range(9)
N_LIM = 9
# Entries of ``par`` (flags and counts as exact small integers):
(
    P_ALPHA,
    P_BETA,
    P_GAMMA,
    P_DELTA1,
    P_DELTA2,
    P_KAPPA1,
    P_KAPPA2,
    P_MARGIN,
    P_DT,
    P_TOL,
    F_SCHEME22,
    F_VIABILITY,
    F_RECOVERY,
    F_POLISH,
    F_POLISH_EVERY,
    F_MAX_ITER,
    F_CLIP,
    P_NULL,
) = range(18)
N_PAR = 18


def pack_config(lim: np.ndarray, par: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """The configuration vector of :func:`control_instant` from ``lim`` (N_LIM, n), ``par``
    (``N_PAR``) and ``perm`` (n,)."""
    return np.concatenate((np.ravel(lim), par, perm)).astype(np.float64)


@njit(cache=True)
def _unpack_config(cfg, n):
    lim = cfg[: N_LIM * n].reshape((N_LIM, n))
    par = cfg[N_LIM * n : N_LIM * n + N_PAR]
    perm = np.empty(n, np.int64)
    for k in range(n):
        perm[k] = int(cfg[N_LIM * n + N_PAR + k])
    return lim, par, perm


def layout(n: int, m: int) -> dict[str, slice]:
    """Where :func:`control_instant` writes each output in ``out`` (a flat float64 array)."""
    sizes = (
        ("tau", n),
        ("qdd", n),
        ("l1", m),
        ("l2", n),
        ("l3", n),
        ("r", m),
        ("e", m),
        ("xi_lower", n),
        ("xi_upper", n),
        ("tau_preclip", n),
        ("e_int", m),
    )
    out, k = {}, 0
    for name, size in sizes:
        out[name] = slice(k, k + size)
        k += size
    out["all"] = slice(0, k)
    out["warm"] = slice(out["qdd"].start, out["l3"].stop)  # (θ̈, λ1, λ2, λ3), contiguous
    return out


@njit(cache=True)
def all_finite(x):
    """True when every entry of ``x`` is finite."""
    for i in range(x.size):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _viability_box(lim, par, q, v, up, lo):
    """The discrete-time viability bounds of :func:`.joint_bounds._viability`, entry by entry."""
    dt = par[P_DT]
    dt2 = dt * dt
    A = dt * dt
    for j in range(q.size):
        q_hi = lim[POS_HI, j] - par[P_MARGIN]
        q_lo = lim[POS_LO, j] + par[P_MARGIN]
        a_max = max(-lim[ACC_LO, j], 1e-9)
        up_pos = 2.0 * (q_hi - q[j] - dt * v[j]) / dt2
        B = dt * (2.0 * v[j] + a_max * dt)
        C = v[j] * v[j] - 2.0 * a_max * (q_hi - q[j] - dt * v[j])
        disc = B * B - 4.0 * A * C
        if disc >= 0:
            up_via = max(-v[j] / dt, (-B + math.sqrt(max(disc, 0.0))) / (2.0 * A))
        else:
            up_via = -v[j] / dt
        up[j] = min(min(up_pos, up_via), (lim[VEL_HI, j] - v[j]) / dt)
        a_max = max(lim[ACC_HI, j], 1e-9)
        lo_pos = 2.0 * (q_lo - q[j] - dt * v[j]) / dt2
        B = dt * (-2.0 * v[j] + a_max * dt)
        C = v[j] * v[j] - 2.0 * a_max * (q[j] - q_lo + dt * v[j])
        disc = B * B - 4.0 * A * C
        if disc >= 0:
            lo_via = min(-v[j] / dt, -(-B + math.sqrt(max(disc, 0.0))) / (2.0 * A))
        else:
            lo_via = -v[j] / dt
        lo[j] = max(max(lo_pos, lo_via), (lim[VEL_LO, j] - v[j]) / dt)


@njit(cache=True)
def control_instant(x, r_pin, J_pin, a_pin, M_pin, h_pin, cfg, dt_int, out):
    """One instant of scheme (10)/(22) on finite inputs (see the module docstring).

    ``x``: (θ [rad], θ̇ [rad/s], r_d [m], ṙ_d [m/s], r̈_d [m/s²], ω [m/s²], ∫e dt so far
    [m·s], warm start (θ̈, λ1, λ2, λ3) or nothing for a cold start) concatenated (one
    argument instead of eight: each costs at every call);
    ``r_pin``, ``J_pin``, ``a_pin``, ``M_pin``, ``h_pin``: Pinocchio's tip position, frame
    Jacobian (6, n), classical tip acceleration, inertia (upper triangle) and c + g, in
    Pinocchio's joint order; ``cfg``: the configuration (:func:`pack_config`: the limits
    ``POS_LO``..., the parameters ``P_*``, ``F_*``, and perm[k] = Pinocchio's index of joint
    k); ``dt_int`` the time since the last instant [s]. Writes :func:`layout`'s fields into
    ``out``. Returns (code, iterations, residual, polished, joints whose box was collapsed).
    """
    n = (cfg.size - N_PAR) // (N_LIM + 1)
    m = (out.size - 7 * n) // 4  # layout(n, m) is 7n + 4m long
    lim, par, perm = _unpack_config(cfg, n)
    q = x[:n]
    v = x[n : 2 * n]
    r_d = x[2 * n : 2 * n + m]
    rd_d = x[2 * n + m : 2 * n + 2 * m]
    rdd_d = x[2 * n + 2 * m : 2 * n + 3 * m]
    w = x[2 * n + 3 * m : 2 * n + 4 * m]
    e_int_prev = x[2 * n + 4 * m : 2 * n + 5 * m]
    warm = x[2 * n + 5 * m :]
    o = 0
    tau = out[o : o + n]
    o += n
    qdd = out[o : o + n]
    o += n
    l1 = out[o : o + m]
    o += m
    l2 = out[o : o + n]
    o += n
    l3 = out[o : o + n]
    o += n
    r = out[o : o + m]
    o += m
    e = out[o : o + m]
    o += m
    lo = out[o : o + n]
    o += n
    hi = out[o : o + n]
    o += n
    pre = out[o : o + n]
    o += n
    e_int = out[o : o + m]

    # 1. Model terms in the model's joint order.
    J = np.empty((m, n))
    M = np.empty((n, n))
    h = np.empty(n)
    for a in range(n):
        pa = perm[a]
        for i in range(m):
            J[i, a] = J_pin[i, pa]
        for b in range(n):
            pb = perm[b]
            M[a, b] = M_pin[pa, pb] if pa <= pb else M_pin[pb, pa]
        h[a] = h_pin[pa]

    # 2. Task errors, integral, b0.
    Jv = np.dot(J, v)
    b0 = np.empty(m)
    scheme22 = par[F_SCHEME22] != 0.0
    for i in range(m):
        r[i] = r_pin[i]
        e[i] = r[i] - r_d[i]
        edot = Jv[i] - rd_d[i]
        e_int[i] = e_int_prev[i] + e[i] * dt_int
        if scheme22:
            b0[i] = rdd_d[i] - a_pin[i] - par[P_DELTA1] * e[i] - par[P_DELTA2] * edot + w[i]
        else:
            b0[i] = (
                rdd_d[i]
                - a_pin[i]
                - par[P_ALPHA] * e[i]
                - par[P_BETA] * edot
                - par[P_GAMMA] * e_int[i]
                + w[i]
            )

    # 3. Torque rows and the acceleration box (joint_bounds.acceleration_box).
    b1 = np.empty(n)
    b2 = np.empty(n)
    outside = False
    for j in range(n):
        b1[j] = lim[TAU_HI, j] - h[j]
        b2[j] = -lim[TAU_LO, j] + h[j]
        if q[j] > lim[POS_HI, j] or q[j] < lim[POS_LO, j]:
            outside = True
    if outside and par[F_RECOVERY] != 0.0:
        return DECLINED_OUTSIDE, 0, 0.0, False, 0
    if par[F_VIABILITY] != 0.0:
        _viability_box(lim, par, q, v, hi, lo)
    else:
        for j in range(n):
            hi[j] = min(
                par[P_KAPPA1] * (lim[POS_HI, j] - par[P_MARGIN] - q[j]),
                par[P_KAPPA2] * (lim[VEL_HI, j] - v[j]),
            )
            lo[j] = max(
                par[P_KAPPA1] * (lim[POS_LO, j] + par[P_MARGIN] - q[j]),
                par[P_KAPPA2] * (lim[VEL_LO, j] - v[j]),
            )
    adjusted = 0
    for j in range(n):
        hi[j] = min(max(hi[j], lim[ACC_LO, j]), lim[ACC_HI, j])
        lo[j] = min(max(lo[j], lim[ACC_LO, j]), lim[ACC_HI, j])
        if lo[j] > hi[j]:
            adjusted += 1
            mid = 0.5 * (lo[j] + hi[j])
            lo[j] = mid
            hi[j] = mid
    # 3b. The posture term (controller._solve_with_posture): (10) in x = θ̈ − a_n, its data
    # shifted; lo/hi stay the box of θ̈ (what the record shows), xlo/xhi are x's.
    k_n = par[P_NULL]
    a_n = np.zeros(n)
    xlo = lo
    xhi = hi
    if k_n > 0.0:
        for j in range(n):
            a_n[j] = (-2.0 * k_n) * v[j] - (k_n * k_n) * (q[j] - lim[REST, j])
        Ja = np.dot(J, a_n)
        Ma = np.dot(M, a_n)
        for i in range(m):
            b0[i] = b0[i] - Ja[i]
        xlo = np.empty(n)
        xhi = np.empty(n)
        for j in range(n):
            b1[j] = b1[j] - Ma[j]
            b2[j] = b2[j] + Ma[j]
            xlo[j] = lo[j] - a_n[j]
            xhi[j] = hi[j] - a_n[j]
    if check_instance(J, b0, M, b1, b2, xlo, xhi) != CHECK_OK:
        return DECLINED_INSTANCE, 0, 0.0, False, adjusted

    # 4. The network (15), warm-started, to its equilibrium.
    if warm.size == 0:
        qdd[:] = 0.0
        l1[:] = 0.0
        l2[:] = 0.0
        l3[:] = 0.0
    else:
        qdd[:] = warm[:n]
        l1[:] = warm[n : n + m]
        l2[:] = warm[n + m : 2 * n + m]
        l3[:] = warm[2 * n + m :]
    code, iters, res, polished = converge(
        J,
        b0,
        M,
        b1,
        b2,
        xlo,
        xhi,
        qdd,
        l1,
        l2,
        l3,
        par[P_TOL],
        int(par[F_MAX_ITER]),
        par[F_POLISH] != 0.0,
        int(par[F_POLISH_EVERY]),
    )
    if code != CODE_SOLVED:
        return DECLINED_UNCONVERGED, iters, res, polished, adjusted
    if k_n > 0.0:
        for j in range(n):
            qdd[j] = qdd[j] + a_n[j]

    # 5. τ = M θ̈ + h, clipped into [τ⁻, τ⁺].
    Mq = np.dot(M, qdd)
    clip = par[F_CLIP] != 0.0
    for j in range(n):
        if not math.isfinite(qdd[j]):
            return DECLINED_NON_FINITE, iters, res, polished, adjusted
        pre[j] = Mq[j] + h[j]
        if not math.isfinite(pre[j]):
            return DECLINED_NON_FINITE, iters, res, polished, adjusted
        tau[j] = min(max(pre[j], lim[TAU_LO, j]), lim[TAU_HI, j]) if clip else pre[j]
    return DONE, iters, res, polished, adjusted
