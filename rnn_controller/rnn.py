"""The recurrent neural network (15) as a solver of (10).

    ε θ̈'  = −θ̈ + P_Ω(Jᵀλ1 − Mᵀλ2 + Mᵀλ3)
    ε λ1' = b0 − Jθ̈
    ε λ2' = max(Mθ̈ − b1 + λ2, 0) − λ2
    ε λ3' = max(−Mθ̈ − b2 + λ3, 0) − λ3

Two modes:

``converge``
    The network is integrated in virtual time until its state is the equilibrium, i.e. the KKT
    point of (10), to a residual ``tol`` (default 1e-8), or until ``max_iter`` steps. The flow
    is integrated on the row-equilibrated instance (rows of J and M scaled to unit norm: same
    feasible set, same θ̈, multipliers rescaled back) by He's projection–contraction rule, a
    projected predictor–corrector whose step adapts to the instance, so it stays stable on stiff
    instances (large entries of M, e.g. the PUMA's rotor inertia). Optionally (``polish``,
    default on) the active set selected by the network's projections is solved exactly every
    few steps and taken only if it passes the same KKT test; this is what makes warm-started
    instants cost a handful of steps. Explicit Euler on (15) needs a step below
    2ε/λ_max(JᵀJ + 2MᵀM) and thousands of steps per instant on the PUMA; it is not used.

``realtime``
    The network evolves with its own time constant ε alongside the robot, as in the paper's
    continuous-time simulation: each control period Δt advances it by Δt/ε time constants
    (classical RK4, sub-steps chosen from a bound on the Jacobian). Its θ̈ lags the optimum;
    the result's residual says by how much.

The state (θ̈, λ1, λ2, λ3) is warm-started from the previous instant's result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels as K
from .errors import ConfigError
from .qp import QP10, QPResult, Status

__all__ = ["RNNSettings", "solve_rnn", "RNN_MODES"]

RNN_MODES = ("converge", "realtime")


@dataclass(frozen=True)
class RNNSettings:
    """Settings of the RNN solver. Times in seconds."""

    mode: str = "converge"
    tol: float = 1e-8
    """KKT residual (∞-norm of the natural map of (17)) at which ``converge`` stops."""
    max_iter: int = 20000
    polish: bool = True
    polish_every: int = 10
    epsilon: float = 0.002
    """ε of (15): the network's time constant [s] (``realtime`` mode)."""
    dt: float = 0.001
    """Control period [s]: how far ``realtime`` mode advances the network per instant."""
    lam_cap: float = 1e6
    """Anti-windup clip of the multipliers in ``realtime`` mode."""

    def __post_init__(self) -> None:
        if self.mode not in RNN_MODES:
            raise ConfigError(f"rnn mode must be one of {RNN_MODES}, got {self.mode!r}")
        for name in ("tol", "epsilon", "dt", "lam_cap"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"rnn setting {name} must be a positive finite number, got {v!r}")
        if self.max_iter < 1 or self.polish_every < 1:
            raise ConfigError("rnn settings max_iter and polish_every must be ≥ 1")


def _warm(qp: QP10, warm_start: QPResult | None) -> tuple[np.ndarray, ...]:
    n, m = qp.n, qp.m
    if warm_start is not None and warm_start.status != Status.INVALID_INPUT:
        x = warm_start.qdd
        l1, l2, l3 = warm_start.lambdas
        # Results are finite by construction (solve() guarantees it); only sizes can differ.
        if x.shape == (n,) and l1.shape == (m,) and l2.shape == (n,) and l3.shape == (n,):
            return x.copy(), l1.copy(), l2.copy(), l3.copy()
    return np.zeros(n), np.zeros(m), np.zeros(n), np.zeros(n)


def solve_rnn(qp: QP10, settings: RNNSettings, warm_start: QPResult | None = None) -> QPResult:
    """Run the network on a finite instance with a consistent box (see
    :func:`.solve.solve_qp10`)."""
    x, l1, l2, l3 = _warm(qp, warm_start)
    if settings.mode == "converge":
        code, iters, res, polished = K.converge(
            qp.J,
            qp.b0,
            qp.M,
            qp.b1,
            qp.b2,
            qp.lower,
            qp.upper,
            x,
            l1,
            l2,
            l3,
            settings.tol,
            settings.max_iter,
            settings.polish,
            settings.polish_every,
        )
        status = Status.SOLVED if code == K.CODE_SOLVED else Status.NOT_CONVERGED
        return QPResult(
            x,
            (l1, l2, l3),
            status,
            iterations=int(iters),
            residual=float(res),
            solver="rnn",
            extra={"polished": bool(polished)},
        )
    steps, res = K.realtime(
        qp.J,
        qp.b0,
        qp.M,
        qp.b1,
        qp.b2,
        qp.lower,
        qp.upper,
        x,
        l1,
        l2,
        l3,
        settings.dt / settings.epsilon,
        settings.lam_cap,
    )
    np.clip(x, qp.lower, qp.upper, out=x)
    status = Status.SOLVED if res < settings.tol else Status.NOT_CONVERGED
    return QPResult(
        x, (l1, l2, l3), status, iterations=int(steps), residual=float(res), solver="rnn"
    )
