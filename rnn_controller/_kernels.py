"""Compiled (numba) inner loops of the RNN solver. Pure functions of arrays; see :mod:`.rnn`.

Notation: η = (x, y, z, w) = (θ̈, λ1, λ2, λ3); Ω = [lo, hi] × Rᵐ × R₊ⁿ × R₊ⁿ;
F(η) = (x − Jᵀy + Mᵀ(z − w),  Jx − b0,  −Mx + b1,  Mx + b2), so that the network (15) is
ε η̇ = −η + P_Ω(η − F(η)) (the paper's (16)/(17)).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Result codes shared with rnn.py.
CODE_SOLVED = 0
CODE_NOT_CONVERGED = 1


@njit(cache=True)
def _F(J, b0, M, b1, b2, x, y, z, w, Fx, Fy, Fz, Fw):
    m, n = J.shape
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M[i, j] * x[j]
        Fz[i] = -s + b1[i]
        Fw[i] = s + b2[i]
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += J[i, j] * x[j]
        Fy[i] = s - b0[i]
    for j in range(n):
        s = x[j]
        for i in range(m):
            s -= J[i, j] * y[i]
        for i in range(n):
            s += M[i, j] * (z[i] - w[i])
        Fx[j] = s


@njit(cache=True)
def _natural_residual(lo, hi, x, y, z, w, Fx, Fy, Fz, Fw):
    """‖η − P_Ω(η − F(η))‖∞ given F(η)."""
    r = 0.0
    for j in range(x.size):
        p = min(max(x[j] - Fx[j], lo[j]), hi[j])
        r = max(r, abs(x[j] - p))
    for i in range(y.size):
        r = max(r, abs(Fy[i]))
    for i in range(z.size):
        r = max(r, abs(z[i] - max(z[i] - Fz[i], 0.0)))
        r = max(r, abs(w[i] - max(w[i] - Fw[i], 0.0)))
    return r


@njit(cache=True)
def residual_original(J, b0, M, b1, b2, lo, hi, x, y, z, w):
    m, n = J.shape
    Fx = np.empty(n)
    Fy = np.empty(m)
    Fz = np.empty(n)
    Fw = np.empty(n)
    _F(J, b0, M, b1, b2, x, y, z, w, Fx, Fy, Fz, Fw)
    return _natural_residual(lo, hi, x, y, z, w, Fx, Fy, Fz, Fw)


@njit(cache=True)
def _project(lo, hi, x, y, z, w):
    for j in range(x.size):
        x[j] = min(max(x[j], lo[j]), hi[j])
    for i in range(z.size):
        z[i] = max(z[i], 0.0)
        w[i] = max(w[i], 0.0)


@njit(cache=True)
def _cholesky_solve(A, b):
    """Solve A v = b for small SPD A; returns (v, ok). ok is False when A is (near) singular."""
    k = A.shape[0]
    L = np.zeros((k, k))
    tr = 0.0
    for i in range(k):
        tr += abs(A[i, i])
    eps = 1e-13 * max(tr, 1e-300)
    for i in range(k):
        for j in range(i + 1):
            s = A[i, j]
            for p in range(j):
                s -= L[i, p] * L[j, p]
            if i == j:
                if s <= eps:
                    return b * 0.0, False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    v = b.copy()
    for i in range(k):
        s = v[i]
        for p in range(i):
            s -= L[i, p] * v[p]
        v[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):
        s = v[i]
        for p in range(i + 1, k):
            s -= L[p, i] * v[p]
        v[i] = s / L[i, i]
    return v, True


@njit(cache=True)
def _polish(J, b0, M, b1, b2, lo, hi, box_state, row_state, x, y, z, w):
    """KKT point of (10) for a guessed active set; writes (x, y, z, w) in original units.

    box_state[j]: −1 θ̈_j at ξ⁻, +1 at ξ⁺, 0 free.  row_state[i]: +1 torque row at τ⁺ (λ2 > 0),
    −1 at τ⁻ (λ3 > 0), 0 inactive. Returns False when the active set gives no unique point.
    """
    m, n = J.shape
    nfree = 0
    for j in range(n):
        if box_state[j] == 0:
            nfree += 1
    nrow = 0
    for i in range(n):
        if row_state[i] != 0:
            nrow += 1
    k = m + nrow
    if k > nfree:
        return False
    C = np.empty((k, n))
    d = np.empty(k)
    for i in range(m):
        for j in range(n):
            C[i, j] = J[i, j]
        d[i] = b0[i]
    r = m
    for i in range(n):
        if row_state[i] != 0:
            for j in range(n):
                C[r, j] = M[i, j]
            d[r] = b1[i] if row_state[i] > 0 else -b2[i]
            r += 1
    xb = np.zeros(n)
    for j in range(n):
        if box_state[j] < 0:
            xb[j] = lo[j]
        elif box_state[j] > 0:
            xb[j] = hi[j]
    for i in range(k):
        s = d[i]
        for j in range(n):
            if box_state[j] != 0:
                s -= C[i, j] * xb[j]
        d[i] = s
    G = np.zeros((k, k))
    for a in range(k):
        for b in range(a + 1):
            s = 0.0
            for j in range(n):
                if box_state[j] == 0:
                    s += C[a, j] * C[b, j]
            G[a, b] = s
            G[b, a] = s
    nu, ok = _cholesky_solve(G, d)
    if not ok:
        return False
    for j in range(n):
        if box_state[j] == 0:
            s = 0.0
            for a in range(k):
                s += C[a, j] * nu[a]
            x[j] = s
        else:
            x[j] = xb[j]
    for i in range(m):
        y[i] = nu[i]
    r = m
    for i in range(n):
        z[i] = 0.0
        w[i] = 0.0
        if row_state[i] > 0:
            z[i] = -nu[r]
            r += 1
        elif row_state[i] < 0:
            w[i] = nu[r]
            r += 1
    return True


@njit(cache=True)
def _guess_active_set(J, M, b1, b2, lo, hi, x, y, z, w, box_state, row_state):
    """Active set read off the network's state, as its projections (15a, c, d) would set it."""
    m, n = J.shape
    changed = False
    for j in range(n):
        u = 0.0
        for i in range(m):
            u += J[i, j] * y[i]
        for i in range(n):
            u -= M[i, j] * (z[i] - w[i])
        s = -1 if u < lo[j] else (1 if u > hi[j] else 0)
        if s != box_state[j]:
            changed = True
        box_state[j] = s
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M[i, j] * x[j]
        up = z[i] + s - b1[i]
        dn = w[i] - s - b2[i]
        st = 0
        if up > 0.0 and up >= dn:
            st = 1
        elif dn > 0.0:
            st = -1
        if st != row_state[i]:
            changed = True
        row_state[i] = st
    return changed


@njit(cache=True)
def _guess_active_set_primal(M, b1, b2, lo, hi, x, z, w, box_state, row_state):
    """Second guess: θ̈ components sitting on the box and rows with a positive multiplier."""
    n = x.size
    changed = False
    for j in range(n):
        s = -1 if x[j] <= lo[j] else (1 if x[j] >= hi[j] else 0)
        if s != box_state[j]:
            changed = True
        box_state[j] = s
    for i in range(n):
        st = 1 if z[i] > 0.0 and z[i] >= w[i] else (-1 if w[i] > 0.0 else 0)
        if st != row_state[i]:
            changed = True
        row_state[i] = st
    return changed


@njit(cache=True)
def _trim(m, z, w, box_state, row_state):
    """Drop the torque rows with the smallest multipliers until the active set can be solved."""
    n = z.size
    nfree = 0
    nrow = 0
    for j in range(n):
        if box_state[j] == 0:
            nfree += 1
        if row_state[j] != 0:
            nrow += 1
    while m + nrow > nfree and nrow > 0:
        best = -1
        bv = 0.0
        for i in range(n):
            if row_state[i] != 0:
                v = z[i] if row_state[i] > 0 else w[i]
                if best < 0 or v < bv:
                    best = i
                    bv = v
        row_state[best] = 0
        nrow -= 1


@njit(cache=True)
def _refine(J, b0, M, b1, b2, lo, hi, box_state, row_state, x, y, z, w, tol, rounds):
    """Primal–dual active-set rounds from a guess: solve it, re-read the active set off the
    solution (as the network's projections would), repeat. Returns the residual reached
    (inf when no round gave a point)."""
    best = np.inf
    m, n = J.shape
    for _ in range(rounds):
        nfree = 0
        nrow = 0
        for j in range(n):
            if box_state[j] == 0:
                nfree += 1
            if row_state[j] != 0:
                nrow += 1
        if m + nrow > nfree and nrow > 0:
            # Over-determined guess: try dropping each active row in turn, keep the best.
            bres = np.inf
            brow = row_state.copy()
            for r in range(n):
                if row_state[r] == 0:
                    continue
                rs2 = row_state.copy()
                rs2[r] = 0
                _trim(m, z.copy(), w.copy(), box_state, rs2)
                if _polish(J, b0, M, b1, b2, lo, hi, box_state, rs2, x, y, z.copy(), w.copy()):
                    zz = np.zeros(n)
                    ww = np.zeros(n)
                    _polish(J, b0, M, b1, b2, lo, hi, box_state, rs2, x, y, zz, ww)
                    res = residual_original(J, b0, M, b1, b2, lo, hi, x, y, zz, ww)
                    if res < bres:
                        bres = res
                        brow[:] = rs2
            row_state[:] = brow
        _trim(m, z, w, box_state, row_state)
        if not _polish(J, b0, M, b1, b2, lo, hi, box_state, row_state, x, y, z, w):
            return best
        res = residual_original(J, b0, M, b1, b2, lo, hi, x, y, z, w)
        best = res
        if res < tol:
            return res
        if not _guess_active_set(J, M, b1, b2, lo, hi, x, y, z, w, box_state, row_state):
            return res
    return best


@njit(cache=True)
def _unscale(s0, s1, xs, ys, zs, ws, x, y, z, w):
    """Equilibrated state → original units: λ = S λ̃ (θ̈ is unchanged by row scaling)."""
    for i in range(ys.size):
        y[i] = ys[i] * s0[i]
    for i in range(zs.size):
        z[i] = zs[i] * s1[i]
        w[i] = ws[i] * s1[i]
    x[:] = xs


@njit(cache=True)
def converge(J, b0, M, b1, b2, lo, hi, x, y, z, w, tol, max_iter, polish, polish_every):
    """Integrate the scaled network to its equilibrium, the KKT point of (10).

    Inputs (x, y, z, w) are the warm start in original units and are overwritten with the
    result. Returns (code, iterations, residual, polished).

    Method: the rows of J and M are equilibrated (unit 2-norm); this scales the multipliers and
    leaves the primal solution and the equilibrium unchanged. The network's flow
    η̇ = −η + P_Ω(η − ρF(η)) is then followed with He's projection–contraction rule: an
    explicit projected Euler predictor η̄ = P_Ω(η − ρF(η)), and a corrector
    η⁺ = P_Ω(η − γ α* ρ F(η̄)) along the contraction direction, with the step ρ adapted so that
    ρ‖F(η) − F(η̄)‖ ≤ ν‖η − η̄‖ (stable however stiff the instance). Optionally, every
    ``polish_every`` iterations the active set the network's projections currently select is
    solved exactly and accepted only if it is a KKT point to ``tol``.
    """
    m, n = J.shape
    s0 = np.empty(m)
    s1 = np.empty(n)
    Js = np.empty((m, n))
    Ms = np.empty((n, n))
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += J[i, j] * J[i, j]
        s0[i] = 1.0 / max(math.sqrt(s), 1e-12)
        for j in range(n):
            Js[i, j] = J[i, j] * s0[i]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += M[i, j] * M[i, j]
        s1[i] = 1.0 / max(math.sqrt(s), 1e-12)
        for j in range(n):
            Ms[i, j] = M[i, j] * s1[i]
    b0s = b0 * s0
    b1s = b1 * s1
    b2s = b2 * s1
    ys = y / s0
    zs = z / s1
    ws = w / s1
    xs = x.copy()
    _project(lo, hi, xs, ys, zs, ws)

    box_state = np.zeros(n, np.int64)
    row_state = np.zeros(n, np.int64)
    box_state2 = np.zeros(n, np.int64)
    row_state2 = np.zeros(n, np.int64)
    px = np.empty(n)
    py = np.empty(m)
    pz = np.empty(n)
    pw = np.empty(n)

    Fx = np.empty(n)
    Fy = np.empty(m)
    Fz = np.empty(n)
    Fw = np.empty(n)
    Gx = np.empty(n)
    Gy = np.empty(m)
    Gz = np.empty(n)
    Gw = np.empty(n)
    ex = np.empty(n)
    ey = np.empty(m)
    ez = np.empty(n)
    ew = np.empty(n)
    _F(Js, b0s, Ms, b1s, b2s, xs, ys, zs, ws, Fx, Fy, Fz, Fw)

    rho = 1.0
    nu_ = 0.9
    gamma = 1.8
    tol_s = tol
    it = 0
    while True:
        # --- polish attempts on the active sets selected by the current state
        if polish:
            for guess in range(2):
                bs = box_state if guess == 0 else box_state2
                rs_ = row_state if guess == 0 else row_state2
                if guess == 0:
                    changed = _guess_active_set(Js, Ms, b1s, b2s, lo, hi, xs, ys, zs, ws, bs, rs_)
                else:
                    changed = _guess_active_set_primal(Ms, b1s, b2s, lo, hi, xs, zs, ws, bs, rs_)
                if changed or it % polish_every == 0:
                    for i in range(m):
                        py[i] = ys[i]
                    for i in range(n):
                        pz[i] = zs[i]
                        pw[i] = ws[i]
                    res = _refine(
                        J, b0, M, b1, b2, lo, hi, bs.copy(), rs_.copy(), px, py, pz, pw, tol, 8
                    )
                    if res < tol:
                        x[:] = px
                        y[:] = py
                        z[:] = pz
                        w[:] = pw
                        return CODE_SOLVED, it, res, True
        # --- convergence test (scaled residual first, then the original one)
        rs = _natural_residual(lo, hi, xs, ys, zs, ws, Fx, Fy, Fz, Fw)
        if rs < tol_s:
            _unscale(s0, s1, xs, ys, zs, ws, x, y, z, w)
            res = residual_original(J, b0, M, b1, b2, lo, hi, x, y, z, w)
            if res < tol:
                return CODE_SOLVED, it, res, False
            tol_s *= 0.1
        if it >= max_iter:
            break
        it += 1
        # --- predictor with adaptive step
        for _ in range(60):
            for j in range(n):
                ex[j] = min(max(xs[j] - rho * Fx[j], lo[j]), hi[j])
            for i in range(m):
                ey[i] = ys[i] - rho * Fy[i]
            for i in range(n):
                ez[i] = max(zs[i] - rho * Fz[i], 0.0)
                ew[i] = max(ws[i] - rho * Fw[i], 0.0)
            _F(Js, b0s, Ms, b1s, b2s, ex, ey, ez, ew, Gx, Gy, Gz, Gw)
            nd = 0.0
            nf = 0.0
            for j in range(n):
                nd += (xs[j] - ex[j]) ** 2
                nf += (Fx[j] - Gx[j]) ** 2
            for i in range(m):
                nd += (ys[i] - ey[i]) ** 2
                nf += (Fy[i] - Gy[i]) ** 2
            for i in range(n):
                nd += (zs[i] - ez[i]) ** 2 + (ws[i] - ew[i]) ** 2
                nf += (Fz[i] - Gz[i]) ** 2 + (Fw[i] - Gw[i]) ** 2
            nd = math.sqrt(nd)
            nf = math.sqrt(nf)
            if rho * nf <= nu_ * nd or nd == 0.0:
                break
            rho *= 0.7 * min(1.0, nu_ * nd / (rho * nf))
        if nd == 0.0:
            continue
        # --- corrector along the contraction direction d = (η − η̄) − ρ(F(η) − F(η̄))
        dd = 0.0
        ed = 0.0
        for j in range(n):
            dj = (xs[j] - ex[j]) - rho * (Fx[j] - Gx[j])
            dd += dj * dj
            ed += (xs[j] - ex[j]) * dj
        for i in range(m):
            di = (ys[i] - ey[i]) - rho * (Fy[i] - Gy[i])
            dd += di * di
            ed += (ys[i] - ey[i]) * di
        for i in range(n):
            di = (zs[i] - ez[i]) - rho * (Fz[i] - Gz[i])
            dd += di * di
            ed += (zs[i] - ez[i]) * di
            di = (ws[i] - ew[i]) - rho * (Fw[i] - Gw[i])
            dd += di * di
            ed += (ws[i] - ew[i]) * di
        alpha = ed / dd if dd > 0.0 else 1.0
        step = gamma * alpha * rho
        for j in range(n):
            xs[j] = min(max(xs[j] - step * Gx[j], lo[j]), hi[j])
        for i in range(m):
            ys[i] = ys[i] - step * Gy[i]
        for i in range(n):
            zs[i] = max(zs[i] - step * Gz[i], 0.0)
            ws[i] = max(ws[i] - step * Gw[i], 0.0)
        _F(Js, b0s, Ms, b1s, b2s, xs, ys, zs, ws, Fx, Fy, Fz, Fw)
        if rho * nf < 0.3 * nd:
            rho *= 1.5
    _unscale(s0, s1, xs, ys, zs, ws, x, y, z, w)
    res = residual_original(J, b0, M, b1, b2, lo, hi, x, y, z, w)
    return CODE_NOT_CONVERGED, it, res, False


@njit(cache=True)
def _rhs(J, b0, M, b1, b2, lo, hi, x, y, z, w, dx, dy, dz, dw, Fx, Fy, Fz, Fw):
    """The right-hand side of (15) times ε: −η + P_Ω(η − F(η))."""
    _F(J, b0, M, b1, b2, x, y, z, w, Fx, Fy, Fz, Fw)
    for j in range(x.size):
        dx[j] = -x[j] + min(max(x[j] - Fx[j], lo[j]), hi[j])
    for i in range(y.size):
        dy[i] = -Fy[i]
    for i in range(z.size):
        dz[i] = -z[i] + max(z[i] - Fz[i], 0.0)
        dw[i] = -w[i] + max(w[i] - Fw[i], 0.0)


@njit(cache=True)
def realtime(J, b0, M, b1, b2, lo, hi, x, y, z, w, horizon, lam_cap):
    """Advance the unscaled network (15) by ``horizon`` = Δt/ε time constants (in place).

    Classical RK4 with a sub-step count chosen from a bound on the network's Jacobian,
    L ≤ 1 + ‖J‖_F + 2‖M‖_F, so that h·L ≤ 2 (inside RK4's stability region on both the real
    and the imaginary axis). Multipliers are clipped to ±lam_cap (anti-windup while (10) is
    infeasible). Returns (substeps, residual).
    """
    m, n = J.shape
    nj = 0.0
    for i in range(m):
        for j in range(n):
            nj += J[i, j] ** 2
    nm = 0.0
    for i in range(n):
        for j in range(n):
            nm += M[i, j] ** 2
    L = 1.0 + math.sqrt(nj) + 2.0 * math.sqrt(nm)
    steps = max(1, int(math.ceil(horizon * L / 2.0)))
    h = horizon / steps
    N = n + m + 2 * n
    k = np.empty((4, N))
    Fx = np.empty(n)
    Fy = np.empty(m)
    Fz = np.empty(n)
    Fw = np.empty(n)
    tx = np.empty(n)
    ty = np.empty(m)
    tz = np.empty(n)
    tw = np.empty(n)
    for _ in range(steps):
        for stage in range(4):
            c = 0.0 if stage == 0 else (0.5 * h if stage < 3 else h)
            for j in range(n):
                tx[j] = x[j] + (c * k[stage - 1, j] if stage > 0 else 0.0)
            for i in range(m):
                ty[i] = y[i] + (c * k[stage - 1, n + i] if stage > 0 else 0.0)
            for i in range(n):
                tz[i] = z[i] + (c * k[stage - 1, n + m + i] if stage > 0 else 0.0)
                tw[i] = w[i] + (c * k[stage - 1, 2 * n + m + i] if stage > 0 else 0.0)
            kr = k[stage]
            _rhs(
                J,
                b0,
                M,
                b1,
                b2,
                lo,
                hi,
                tx,
                ty,
                tz,
                tw,
                kr[:n],
                kr[n : n + m],
                kr[n + m : 2 * n + m],
                kr[2 * n + m :],
                Fx,
                Fy,
                Fz,
                Fw,
            )
        for j in range(n):
            x[j] += h / 6.0 * (k[0, j] + 2 * k[1, j] + 2 * k[2, j] + k[3, j])
        for i in range(m):
            q = n + i
            y[i] += h / 6.0 * (k[0, q] + 2 * k[1, q] + 2 * k[2, q] + k[3, q])
            y[i] = min(max(y[i], -lam_cap), lam_cap)
        for i in range(n):
            q = n + m + i
            z[i] += h / 6.0 * (k[0, q] + 2 * k[1, q] + 2 * k[2, q] + k[3, q])
            z[i] = min(max(z[i], 0.0), lam_cap)
            q = 2 * n + m + i
            w[i] += h / 6.0 * (k[0, q] + 2 * k[1, q] + 2 * k[2, q] + k[3, q])
            w[i] = min(max(w[i], 0.0), lam_cap)
    res = residual_original(J, b0, M, b1, b2, lo, hi, x, y, z, w)
    return steps, res


CHECK_OK = 0
CHECK_NON_FINITE = 1
CHECK_BOX_CROSSED = 2


@njit(cache=True)
def check_instance(J, b0, M, b1, b2, lo, hi):
    """CHECK_NON_FINITE if any entry is NaN/inf, else CHECK_BOX_CROSSED if some lo > hi, else OK."""
    for a in (b0, b1, b2, lo, hi):
        for i in range(a.size):
            if not math.isfinite(a[i]):
                return CHECK_NON_FINITE
    for A in (J, M):
        for i in range(A.shape[0]):
            for j in range(A.shape[1]):
                if not math.isfinite(A[i, j]):
                    return CHECK_NON_FINITE
    for i in range(lo.size):
        if lo[i] > hi[i]:
            return CHECK_BOX_CROSSED
    return CHECK_OK
