"""Exact solvers of (10) from well-kept QP libraries: the oracle of the tests and an alternative
to the RNN.

- ``daqp``   (default): dual active-set, exact to machine precision on these small dense QPs.
- ``quadprog``: Goldfarb–Idnani dual active-set.
- ``proxsuite``: ProxQP (augmented Lagrangian; accurate to its ``eps_abs``, 1e-10 here).

Every backend returns the multipliers in the paper's convention (see :mod:`.qp`).
"""

from __future__ import annotations

import numpy as np

from .errors import SolverUnavailableError
from .qp import QP10, QPResult, Status, kkt_residual

__all__ = [
    "EXACT_BACKENDS",
    "solve_exact",
    "solve_relaxed",
    "solve_scaled_task",
    "solve_nearest",
    "solve_nearest_torque",
]

EXACT_BACKENDS = ("daqp", "quadprog", "proxsuite")

_DAQP_INFEASIBLE = -1


def _daqp():
    try:
        import daqp
    except ImportError as exc:  # pragma: no cover - daqp is a dependency
        msg = "the exact solver 'daqp' is not installed (pip install daqp)"
        raise SolverUnavailableError(msg) from exc
    return daqp


def _solve_daqp(qp: QP10) -> QPResult:
    daqp = _daqp()
    n, m = qp.n, qp.m
    A = np.vstack((qp.J, qp.M))
    bu = np.concatenate((qp.upper, qp.b0, qp.b1))
    bl = np.concatenate((qp.lower, qp.b0, -qp.b2))
    sense = np.zeros(n + m + n, dtype=np.int32)
    sense[n : n + m] = 5
    x, _f, flag, info = daqp.solve(np.eye(n), np.zeros(n), A, bu, bl, sense)
    if flag == _DAQP_INFEASIBLE or x is None:
        return QPResult(
            np.zeros(n),
            (np.zeros(m), np.zeros(n), np.zeros(n)),
            Status.INFEASIBLE,
            solver="daqp",
            extra={"exitflag": int(flag)},
        )
    lam = np.asarray(info["lam"], dtype=np.float64)
    # daqp: x + [I; J; M]ᵀ lam = 0  ⇒  λ1 = −lam_J, λ2 − λ3 = lam_M.
    lam_J = lam[n : n + m]
    lam_M = lam[n + m :]
    l1, l2, l3 = -lam_J, np.maximum(lam_M, 0.0), np.maximum(-lam_M, 0.0)
    x = np.asarray(x, dtype=np.float64)
    status = Status.SOLVED if flag >= 1 else Status.NOT_CONVERGED
    return QPResult(
        x,
        (l1, l2, l3),
        status,
        iterations=int(info.get("iterations", 0)),
        residual=kkt_residual(qp, x, l1, l2, l3),
        solver="daqp",
        extra={"exitflag": int(flag)},
    )


def _solve_quadprog(qp: QP10) -> QPResult:
    try:
        import quadprog
    except ImportError as exc:  # pragma: no cover
        raise SolverUnavailableError("the exact solver 'quadprog' is not installed") from exc
    n, m = qp.n, qp.m
    eye = np.eye(n)
    # quadprog: min ½xᵀGx − aᵀx  s.t.  Cᵀx ≥ b, the first meq rows as equalities.
    C = np.vstack((qp.J, -qp.M, qp.M, eye, -eye)).T
    b = np.concatenate((qp.b0, -qp.b1, -qp.b2, qp.lower, -qp.upper))
    try:
        x, _f, _xu, iters, lagr, _act = quadprog.solve_qp(eye, np.zeros(n), C, b, m)
    except ValueError:  # "constraints are inconsistent, no solution"
        return QPResult(
            np.zeros(n),
            (np.zeros(m), np.zeros(n), np.zeros(n)),
            Status.INFEASIBLE,
            solver="quadprog",
        )
    l1 = lagr[:m].copy()
    l2 = lagr[m : m + n].copy()
    l3 = lagr[m + n : m + 2 * n].copy()
    return QPResult(
        x,
        (l1, l2, l3),
        Status.SOLVED,
        iterations=int(iters[0]),
        residual=kkt_residual(qp, x, l1, l2, l3),
        solver="quadprog",
    )


def _solve_proxsuite(qp: QP10) -> QPResult:
    try:
        import proxsuite
    except ImportError as exc:  # pragma: no cover
        raise SolverUnavailableError("the exact solver 'proxsuite' is not installed") from exc
    n, m = qp.n, qp.m
    qpx = proxsuite.proxqp.dense.QP(n, m, n, True)  # box constraints as their own block
    st = qpx.settings
    st.eps_abs, st.eps_rel, st.max_iter = 1e-10, 0.0, 10_000
    # The default infeasibility thresholds (1e-4) fire on feasible instances whose optimum is
    # on a bound; (10)'s instances are small and well scaled enough for strict ones.
    st.eps_primal_inf, st.eps_dual_inf = 1e-14, 1e-14
    qpx.init(np.eye(n), np.zeros(n), qp.J, qp.b0, qp.M, -qp.b2, qp.b1, qp.lower, qp.upper)
    qpx.solve()
    res = qpx.results
    x = np.asarray(res.x, dtype=np.float64)
    st = res.info.status
    name = str(st).rsplit(".", 1)[-1]
    if "INFEASIBLE" in name:
        return QPResult(
            np.zeros(n),
            (np.zeros(m), np.zeros(n), np.zeros(n)),
            Status.INFEASIBLE,
            solver="proxsuite",
        )
    # proxsuite: Hx + g + Aᵀy + Cᵀz_C + z_box = 0.
    y = np.asarray(res.y)
    zc = np.asarray(res.z)[:n]
    l1, l2, l3 = -y, np.maximum(zc, 0.0), np.maximum(-zc, 0.0)
    ok = "SOLVED" in name
    return QPResult(
        x,
        (l1, l2, l3),
        Status.SOLVED if ok else Status.NOT_CONVERGED,
        iterations=int(res.info.iter),
        residual=kkt_residual(qp, x, l1, l2, l3),
        solver="proxsuite",
    )


_BACKENDS = {"daqp": _solve_daqp, "quadprog": _solve_quadprog, "proxsuite": _solve_proxsuite}


def solve_exact(qp: QP10, backend: str = "daqp") -> QPResult:
    """Solve (10) exactly with ``backend`` (one of :data:`EXACT_BACKENDS`)."""
    try:
        fn = _BACKENDS[backend]
    except KeyError:
        msg = f"unknown exact QP backend {backend!r}; known: {', '.join(EXACT_BACKENDS)}"
        raise SolverUnavailableError(msg) from None
    return fn(qp)


def solve_relaxed(
    qp: QP10, weight: float = 1e6, a_ref: np.ndarray | None = None
) -> np.ndarray | None:
    """Fallback when (10) is infeasible: the θ̈ in box ∩ torque rows nearest to J θ̈ = b0.

    min ½‖θ̈ − a_ref‖² + ½·weight·‖Jθ̈ − b0‖²  s.t.  M θ̈ ∈ [−b2, b1], θ̈ ∈ [ξ⁻, ξ⁺]   (daqp);
    ``a_ref`` [rad/s²] defaults to 0. Returns None when box and torque rows have no common
    point either.
    """
    daqp = _daqp()
    n = qp.n
    H = np.eye(n) + weight * (qp.J.T @ qp.J)
    f = -weight * (qp.J.T @ qp.b0)
    if a_ref is not None:
        f = f - np.asarray(a_ref, dtype=np.float64)
    bu = np.concatenate((qp.upper, qp.b1))
    bl = np.concatenate((qp.lower, -qp.b2))
    x, _f, flag, _info = daqp.solve(H, f, qp.M, bu, bl, np.zeros(2 * n, dtype=np.int32))
    if flag < 1 or x is None:
        return None
    return np.asarray(x, dtype=np.float64)


def solve_scaled_task(
    qp: QP10, b_ff: np.ndarray, u: np.ndarray, a_ref: np.ndarray, weight: float = 1e6
) -> tuple[np.ndarray, float] | None:
    """The recovery command: the largest feasible share s ∈ [0, 1] of the feedback ``u``.

    max s, then min ½‖θ̈ − a_ref‖²  s.t.  J θ̈ = b_ff + s·u,  M θ̈ ∈ [−b2, b1],  θ̈ ∈ [ξ⁻, ξ⁺]
    (``qp.b0`` is not used), as one daqp problem with the cost ½‖θ̈ − a_ref‖² + ½s² − weight·s.
    ``b_ff`` [m/s²] is the feed-forward part of b0, ``u`` [m/s²] its feedback part, ``a_ref``
    [rad/s²] the preferred θ̈. Returns (θ̈, s), or None when not even s = 0 is reachable.
    """
    daqp = _daqp()
    n, m = qp.n, qp.m
    H = np.eye(n + 1)
    f = np.concatenate((-np.asarray(a_ref, dtype=np.float64), [-weight]))
    A = np.zeros((m + n, n + 1))
    A[:m, :n] = qp.J
    A[:m, n] = -np.asarray(u, dtype=np.float64)
    A[m:, :n] = qp.M
    bu = np.concatenate((qp.upper, [1.0], b_ff, qp.b1))
    bl = np.concatenate((qp.lower, [0.0], b_ff, -qp.b2))
    sense = np.zeros(n + 1 + m + n, dtype=np.int32)
    sense[n + 1 : n + 1 + m] = 5
    x, _f, flag, _info = daqp.solve(H, f, A, bu, bl, sense)
    if flag < 1 or x is None:
        return None
    x = np.asarray(x, dtype=np.float64)
    return x[:n], float(np.clip(x[n], 0.0, 1.0))


def solve_scaled_direction(qp: QP10, a_ref: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The largest share s ∈ (0, 1] of ``a_ref`` [rad/s²] inside box ∩ torque rows, as
    (s·a_ref, s), or None when no s > 0 is (every joint then keeps the sign of its share of
    a_ref: none is driven away from where a_ref sends it). Each row is one interval of s."""
    a = np.asarray(a_ref, dtype=np.float64)
    Ma = qp.M @ a
    c = np.concatenate((a, -a, Ma, -Ma))  # row by row: c·s ≤ d
    d = np.concatenate((qp.upper, -qp.lower, qp.b1, qp.b2))
    lo, hi = 0.0, 1.0
    pos, neg = c > 1e-12, c < -1e-12
    if np.any(~pos & ~neg & (d < -1e-12)):
        return None  # a row that no s satisfies
    if pos.any():
        hi = min(hi, float(np.min(d[pos] / c[pos])))
    if neg.any():
        lo = max(lo, float(np.max(d[neg] / c[neg])))
    if hi < lo or hi <= 1e-9:
        return None
    return hi * a, hi


def solve_nearest(qp: QP10, a_ref: np.ndarray) -> np.ndarray | None:
    """The θ̈ of box ∩ torque rows nearest to ``a_ref`` [rad/s²] (the task is dropped), or None
    when the two have no common point."""
    daqp = _daqp()
    n = qp.n
    bu = np.concatenate((qp.upper, qp.b1))
    bl = np.concatenate((qp.lower, -qp.b2))
    x, _f, flag, _info = daqp.solve(
        np.eye(n),
        -np.asarray(a_ref, dtype=np.float64),
        qp.M,
        bu,
        bl,
        np.zeros(2 * n, dtype=np.int32),
    )
    if flag < 1 or x is None:
        return None
    return np.asarray(x, dtype=np.float64)


def solve_nearest_torque(qp: QP10, tau_ref: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """The θ̈ of box ∩ torque rows whose torque M θ̈ + h is nearest to ``tau_ref`` [Nm]
    (``h`` = c + g [Nm]), or None when the two have no common point."""
    daqp = _daqp()
    n = qp.n
    H = qp.M.T @ qp.M + 1e-9 * np.eye(n)
    f = -qp.M.T @ (np.asarray(tau_ref, dtype=np.float64) - h)
    bu = np.concatenate((qp.upper, qp.b1))
    bl = np.concatenate((qp.lower, -qp.b2))
    x, _f, flag, _info = daqp.solve(H, f, qp.M, bu, bl, np.zeros(2 * n, dtype=np.int32))
    if flag < 1 or x is None:
        return None
    return np.asarray(x, dtype=np.float64)
