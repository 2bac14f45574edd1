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

__all__ = ["EXACT_BACKENDS", "solve_exact", "solve_relaxed"]

EXACT_BACKENDS = ("daqp", "quadprog", "proxsuite")

_DAQP_INFEASIBLE = -1


def _daqp():
    try:
        import daqp  # noqa: PLC0415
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
    sense[n:n + m] = 5
    x, _f, flag, info = daqp.solve(np.eye(n), np.zeros(n), A, bu, bl, sense)
    if flag == _DAQP_INFEASIBLE or x is None:
        return QPResult(np.zeros(n), (np.zeros(m), np.zeros(n), np.zeros(n)), Status.INFEASIBLE,
                        solver="daqp", extra={"exitflag": int(flag)})
    lam = np.asarray(info["lam"], dtype=np.float64)
    # daqp: x + [I; J; M]ᵀ lam = 0  ⇒  λ1 = −lam_J, λ2 − λ3 = lam_M.
    lam_J = lam[n:n + m]
    lam_M = lam[n + m:]
    l1, l2, l3 = -lam_J, np.maximum(lam_M, 0.0), np.maximum(-lam_M, 0.0)
    x = np.asarray(x, dtype=np.float64)
    status = Status.SOLVED if flag >= 1 else Status.NOT_CONVERGED
    return QPResult(x, (l1, l2, l3), status, iterations=int(info.get("iterations", 0)),
                    residual=kkt_residual(qp, x, l1, l2, l3), solver="daqp",
                    extra={"exitflag": int(flag)})


def _solve_quadprog(qp: QP10) -> QPResult:
    try:
        import quadprog  # noqa: PLC0415
    except ImportError as exc:  # pragma: no cover
        raise SolverUnavailableError("the exact solver 'quadprog' is not installed") from exc
    n, m = qp.n, qp.m
    I = np.eye(n)
    # quadprog: min ½xᵀGx − aᵀx  s.t.  Cᵀx ≥ b, the first meq rows as equalities.
    C = np.vstack((qp.J, -qp.M, qp.M, I, -I)).T
    b = np.concatenate((qp.b0, -qp.b1, -qp.b2, qp.lower, -qp.upper))
    try:
        x, _f, _xu, iters, lagr, _act = quadprog.solve_qp(I, np.zeros(n), C, b, m)
    except ValueError:  # "constraints are inconsistent, no solution"
        return QPResult(np.zeros(n), (np.zeros(m), np.zeros(n), np.zeros(n)), Status.INFEASIBLE,
                        solver="quadprog")
    l1 = lagr[:m].copy()
    l2 = lagr[m:m + n].copy()
    l3 = lagr[m + n:m + 2 * n].copy()
    return QPResult(x, (l1, l2, l3), Status.SOLVED, iterations=int(iters[0]),
                    residual=kkt_residual(qp, x, l1, l2, l3), solver="quadprog")


def _solve_proxsuite(qp: QP10) -> QPResult:
    try:
        import proxsuite  # noqa: PLC0415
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
        return QPResult(np.zeros(n), (np.zeros(m), np.zeros(n), np.zeros(n)), Status.INFEASIBLE,
                        solver="proxsuite")
    # proxsuite: Hx + g + Aᵀy + Cᵀz_C + z_box = 0.
    y = np.asarray(res.y)
    zc = np.asarray(res.z)[:n]
    l1, l2, l3 = -y, np.maximum(zc, 0.0), np.maximum(-zc, 0.0)
    ok = "SOLVED" in name
    return QPResult(x, (l1, l2, l3), Status.SOLVED if ok else Status.NOT_CONVERGED,
                    iterations=int(res.info.iter), residual=kkt_residual(qp, x, l1, l2, l3),
                    solver="proxsuite")


_BACKENDS = {"daqp": _solve_daqp, "quadprog": _solve_quadprog, "proxsuite": _solve_proxsuite}


def solve_exact(qp: QP10, backend: str = "daqp") -> QPResult:
    """Solve (10) exactly with ``backend`` (one of :data:`EXACT_BACKENDS`)."""
    try:
        fn = _BACKENDS[backend]
    except KeyError:
        msg = f"unknown exact QP backend {backend!r}; known: {', '.join(EXACT_BACKENDS)}"
        raise SolverUnavailableError(msg) from None
    return fn(qp)


def solve_relaxed(qp: QP10, weight: float = 1e6) -> np.ndarray | None:
    """Fallback when (10) is infeasible: the θ̈ in box ∩ torque rows nearest to J θ̈ = b0.

    min ½‖θ̈‖² + ½·weight·‖Jθ̈ − b0‖²  s.t.  M θ̈ ∈ [−b2, b1], θ̈ ∈ [ξ⁻, ξ⁺]   (daqp).
    Returns None when box and torque rows have no common point either.
    """
    daqp = _daqp()
    n = qp.n
    H = np.eye(n) + weight * (qp.J.T @ qp.J)
    f = -weight * (qp.J.T @ qp.b0)
    bu = np.concatenate((qp.upper, qp.b1))
    bl = np.concatenate((qp.lower, -qp.b2))
    x, _f, flag, _info = daqp.solve(H, f, qp.M, bu, bl, np.zeros(2 * n, dtype=np.int32))
    if flag < 1 or x is None:
        return None
    return np.asarray(x, dtype=np.float64)
