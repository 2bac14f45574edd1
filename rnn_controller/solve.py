"""One entry point for every solver of (10), and what happens on a bad instance.

:func:`solve_qp10` never raises on the *values* of an instance (only on inconsistent shapes)
and never returns NaN. Bad instances get a deterministic fallback and a status:

==========================  ==================  =================================================
instance                    ``status``          ``qdd`` returned (``fallback``)
==========================  ==================  =================================================
NaN or inf anywhere         INVALID_INPUT       0 clipped into the box where it is finite, else 0
                                                (``invalid_input``); λ = 0
ξ⁻ > ξ⁺ for some joint      INFEASIBLE          the box collapses onto the midpoint of the crossed
                                                joints, then as below (``box_collapsed``)
J θ̈ = b0 not reachable      INFEASIBLE          nearest point: min ½‖θ̈‖² + ½w‖Jθ̈ − b0‖² over
inside box ∩ torque rows                        box ∩ torque rows (``relaxed``); λ = 0
box ∩ torque rows empty     INFEASIBLE          θ̈ = M⁻¹ clip(M θ̈₀, −b2, b1) with θ̈₀ = clip(0, box):
                                                the torque bounds win over the box
                                                (``torque_first``)
==========================  ==================  =================================================

In every row but the first, M θ̈ ∈ [−b2, b1], i.e. τ = Mθ̈ + c + g ∈ [τ⁻, τ⁺].
Multipliers of a fallback are zero, so a network warm-started from it does not wind up.
After an INFEASIBLE instant the RNN first asks the exact solver whether the new instance is
feasible (a few µs) instead of running into its iteration cap again.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from . import _kernels as K
from .errors import ConfigError
from .exact import (
    solve_exact,
    solve_nearest,
    solve_nearest_torque,
    solve_relaxed,
    solve_scaled_direction,
    solve_scaled_task,
)
from .qp import QP10, QPResult, Status
from .rnn import RNNSettings, solve_rnn

__all__ = ["solve_qp10", "solve", "SOLVERS", "fallback_solution", "solve_recovery"]

SOLVERS = ("rnn", "exact")

_DEFAULT_RNN = RNNSettings()
_WATCHDOG_ITER = 300


def _zero_lambdas(qp: QP10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros(qp.m), np.zeros(qp.n), np.zeros(qp.n)


def _torque_first(qp: QP10) -> np.ndarray:
    x0 = np.clip(np.zeros(qp.n), qp.lower, qp.upper)
    y = np.clip(qp.M @ x0, -qp.b2, qp.b1)
    try:
        x = np.linalg.solve(qp.M, y)
    except np.linalg.LinAlgError:
        x = np.linalg.lstsq(qp.M, y, rcond=None)[0]
    return x


def _infeasible(qp: QP10, solver: str, fallback: str = "") -> QPResult:
    x = solve_relaxed(qp)
    fb = fallback or "relaxed"
    if x is None:
        x = _torque_first(qp)
        fb = "torque_first" if not fallback else f"{fallback}+torque_first"
    if not np.all(np.isfinite(x)):
        x = np.zeros(qp.n)
    return QPResult(x, _zero_lambdas(qp), Status.INFEASIBLE, solver=solver, fallback=fb)


def fallback_solution(qp: QP10, solver: str = "", reason: str = "") -> QPResult:
    """The documented fallback θ̈ of an instance that no solver could solve (box ∩ torque rows)."""
    return _infeasible(qp, solver, reason)


def solve(
    qp: QP10,
    solver: str = "rnn",
    warm_start: QPResult | None = None,
    *,
    settings: RNNSettings | None = None,
    exact_backend: str = "daqp",
) -> QPResult:
    """Solve one instance with the policy of this module's table. See :func:`solve_qp10`."""
    if solver not in SOLVERS:
        raise ConfigError(f"solver must be one of {SOLVERS}, got {solver!r}")
    settings = settings or _DEFAULT_RNN
    name = "rnn" if solver == "rnn" else exact_backend
    check = qp.check()
    if check == K.CHECK_NON_FINITE:
        lo = np.where(np.isfinite(qp.lower), qp.lower, 0.0)
        hi = np.where(np.isfinite(qp.upper), qp.upper, 0.0)
        x = np.clip(np.zeros(qp.n), np.minimum(lo, hi), np.maximum(lo, hi))
        return QPResult(
            x, _zero_lambdas(qp), Status.INVALID_INPUT, solver=name, fallback="invalid_input"
        )
    if check == K.CHECK_BOX_CROSSED:
        bad = qp.lower > qp.upper
        mid = 0.5 * (qp.lower + qp.upper)
        qp = QP10(
            qp.J,
            qp.b0,
            qp.M,
            qp.b1,
            qp.b2,
            np.where(bad, mid, qp.lower),
            np.where(bad, mid, qp.upper),
        )
        res = solve(qp, solver, warm_start, settings=settings, exact_backend=exact_backend)
        if res.status == Status.SOLVED:
            res.status = Status.INFEASIBLE
            res.fallback = "box_collapsed"
        elif res.status == Status.INFEASIBLE:
            res.fallback = "box_collapsed+" + res.fallback
        return res

    if solver == "exact":
        res = solve_exact(qp, exact_backend)
        if res.status == Status.INFEASIBLE:
            return _infeasible(qp, name)
        return res

    if warm_start is not None and warm_start.status == Status.INFEASIBLE:
        probe = solve_exact(qp, "daqp")
        if probe.status == Status.INFEASIBLE:
            return _infeasible(qp, name)
        warm_start = None  # the fallback's θ̈ is no KKT guess for the network; start cold
    if settings.mode == "realtime":
        res = solve_rnn(qp, settings, warm_start)
    else:
        # Watchdog: a network that has not settled after a few hundred steps is asked whether
        # the instance is feasible at all before it spends the rest of its iteration budget.
        first = min(settings.max_iter, _WATCHDOG_ITER)
        res = solve_rnn(qp, replace(settings, max_iter=first), warm_start)
        if res.status == Status.NOT_CONVERGED:
            if solve_exact(qp, "daqp").status == Status.INFEASIBLE:
                out = _infeasible(qp, name)
                out.iterations = res.iterations
                return out
            if settings.max_iter > first:
                done = res.iterations
                res = solve_rnn(qp, replace(settings, max_iter=settings.max_iter - done), res)
                res.iterations += done
    if not np.all(np.isfinite(res.qdd)):  # cannot happen on finite data; belt and braces
        return _infeasible(qp, name, "non_finite")
    return res


def solve_recovery(
    qp: QP10,
    b_ff: np.ndarray,
    u: np.ndarray,
    a_ref: np.ndarray,
    hard: QP10,
    tau_pd: np.ndarray,
    h: np.ndarray,
    *,
    task: bool = True,
) -> QPResult:
    """The controller's recovery command (see :mod:`.controller`), in order of preference:

    ``recovery``       J θ̈ = b_ff + s·u with the largest reachable s ∈ [0, 1] (``extra["s"]``),
                       then θ̈ nearest ``a_ref``, inside box ∩ torque rows;
    ``recovery_ls``    not even b_ff is reachable: the θ̈ of box ∩ torque rows nearest to
                       J θ̈ = ``qp.b0`` (= b_ff + u; :func:`~.exact.solve_relaxed` with ``a_ref``);
    ``recovery_pd``    box ∩ torque rows empty: the θ̈ of ``hard`` (the same rows with the hard
                       box [θ̈⁻, θ̈⁺]) whose torque is nearest to ``tau_pd`` [Nm], a joint-space
                       PD torque with gravity compensation saturated at [τ⁻, τ⁺];
    ``pd``             the hard box ∩ torque rows is empty as well: the θ̈ of ``tau_pd`` itself
                       (θ̈ = M⁻¹(τ − h), ``h`` = c + g; the acceleration box cannot hold).

    ``task=False`` skips the first two (``recovery_home``: the θ̈ of box ∩ torque rows nearest
    ``a_ref``). Status SOLVED when s = 1 (the task row of ``qp`` holds exactly), else
    INFEASIBLE; the multipliers are zero. Units as in
    :func:`solve_qp10`.
    """

    def out(x: np.ndarray, fallback: str, s: float = 0.0) -> QPResult:
        status = Status.SOLVED if s >= 1.0 - 1e-9 else Status.INFEASIBLE
        return QPResult(
            x, _zero_lambdas(qp), status, solver="daqp", fallback=fallback, extra={"s": s}
        )

    if task:
        scaled = solve_scaled_task(qp, b_ff, u, a_ref)
        if scaled is not None:
            return out(scaled[0], "recovery", scaled[1])
        x = solve_relaxed(qp, a_ref=a_ref)
        if x is not None:
            return out(x, "recovery_ls")
    else:
        scaled = solve_scaled_direction(qp, a_ref)
        if scaled is not None:
            return out(scaled[0], "recovery_home")
        x = solve_nearest(qp, a_ref)
        if x is not None:
            return out(x, "recovery_home")
    x = solve_nearest_torque(hard, tau_pd, h)
    if x is not None:
        return out(x, "recovery_pd")
    try:
        x = np.linalg.solve(qp.M, tau_pd - h)
    except np.linalg.LinAlgError:
        x = np.linalg.lstsq(qp.M, tau_pd - h, rcond=None)[0]
    return out(x, "pd")


def solve_qp10(
    J,
    b0,
    M,
    b1,
    b2,
    lower,
    upper,
    solver: str = "rnn",
    warm_start: QPResult | None = None,
    **options,
) -> QPResult:
    """Solve the QP (10) of one instant.

    Parameters: ``J`` (m, n) task Jacobian; ``b0`` (m,) [m/s²]; ``M`` (n, n) inertia;
    ``b1``, ``b2`` (n,) torque rows [Nm]; ``lower``, ``upper`` (n,) ξ⁻, ξ⁺ [rad/s²].
    ``solver``: ``"rnn"`` (the network (15), default) or ``"exact"`` (daqp unless
    ``exact_backend=`` names another). ``warm_start``: the previous instant's result, or None.
    Other options: ``settings=RNNSettings(...)`` (mode ``converge``/``realtime``, tolerance...),
    ``exact_backend``.

    Returns a :class:`~rnn_controller.qp.QPResult` with ``.qdd``, ``.lambdas`` (λ1, λ2, λ3),
    ``.iterations``, ``.residual``, ``.status``.
    """
    qp = QP10.from_arrays(J, b0, M, b1, b2, lower, upper)
    return solve(qp, solver, warm_start, **options)
