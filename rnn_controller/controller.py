"""The controller of one robot: ``step(t, q, v, ref, omega) -> ControlOutput`` with τ inside limits.

The step API is deterministic and free of middleware: the in-process simulator, the ROS node
(timer or lock-step) and the tests call the same method.

Fallback policy (the solvers only report; the controller decides):

1. State not finite / wrong size → the safe command, status INVALID_INPUT.
2. Scheme (10)/(22) solved by the configured solver (RNN by default, warm-started).
3. RNN in ``converge`` mode not converged and ``fallback_to_exact`` → the exact solver's answer;
   if that fails too, the nearest point in box ∩ torque rows (status stays NOT_CONVERGED).
4. Infeasible instant → the solver layer's documented fallback θ̈ (:mod:`.solve`).
5. Always: τ = M θ̈ + c + g, clipped into [τ⁻, τ⁺] (unless ``clip_torque`` is off, which only the
   velocity baseline's experiments use); a non-finite τ is replaced by the safe command.

The safe command is τ = clip(g(θ) − D θ̇, τ⁻, τ⁺): gravity compensation with damping, inside
the limits (0 clipped into the limits if even θ is unusable).

The integral ∫₀ᵗ e dt of (10) is accumulated with the stamps of the states it acts on
(e_int += e·(t − t_prev)); a backward jump of the stamps resets it and the warm start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .baselines import solve_scheme11, velocity_qp_bounds
from .config import ControllerConfig
from .qp import QPResult, Status
from .scheme import build_qp
from .solve import fallback_solution, solve
from .task import task_errors

__all__ = ["Controller", "ControlOutput", "Reference"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Reference:
    """Desired tip position r_d [m], velocity ṙ_d [m/s], acceleration r̈_d [m/s²] at one instant."""

    r: FloatArray
    rd: FloatArray
    rdd: FloatArray


@dataclass
class ControlOutput:
    """What one control instant produced (everything a node publishes or a recorder keeps)."""

    tau: FloatArray
    qdd: FloatArray
    status: Status
    result: QPResult | None
    r: FloatArray
    e: FloatArray
    solve_time_us: float
    safe: bool = False
    box_adjusted: int = 0
    fallback: str = ""
    xi_lower: FloatArray | None = None
    """ξ⁻ of the instant's QP (None for the velocity baseline and invalid input)."""
    xi_upper: FloatArray | None = None

    @property
    def lambdas(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self.result is None:
            n, m = self.tau.size, self.e.size
            return np.zeros(m), np.zeros(n), np.zeros(n)
        return self.result.lambdas


class Controller:
    """Scheme (10) (or a baseline) for one :class:`robot_model.RobotModel`."""

    def __init__(self, model, config: ControllerConfig) -> None:  # noqa: ANN001
        if config.n != model.n:
            from .errors import ConfigError  # noqa: PLC0415
            raise ConfigError(f"controller config has {config.n} joints, the robot model {model.n}")
        self.model = model
        self.config = config
        self.reset()

    def reset(self) -> None:
        """Forget the integral, the warm start and the last stamp."""
        m = self.model.m
        self.e_int = np.zeros(m)
        self._t_prev: float | None = None
        self._warm: QPResult | None = None

    def warm_up(self) -> None:
        """Run every solver path once on made-up instants (compiled kernels load or compile on
        first use: ~0.3 s that must not fall into the first control period), then reset."""
        n, m = self.model.n, self.model.m
        q = np.clip(np.zeros(n), self.config.bounds.position_lower, self.config.bounds.position_upper)
        terms = self.model.terms(q, np.zeros(n))
        for offset in (1e-3, 10.0):  # a feasible and an infeasible (relaxed fallback) instant
            ref = Reference(terms.r + offset, np.zeros(m), np.zeros(m))
            self.step(0.0, q, np.zeros(n), ref)
            self.step(0.001, q, np.zeros(n), ref)
        self.reset()

    # -- helpers -----------------------------------------------------------------------------
    def _clip_tau(self, tau: FloatArray) -> FloatArray:
        return np.clip(tau, self.config.tau_lower, self.config.tau_upper)

    def safe_torque(self, q: FloatArray | None, v: FloatArray | None) -> FloatArray:
        """Gravity compensation with damping, clipped into the torque limits."""
        n = self.model.n
        zero = self._clip_tau(np.zeros(n))
        if q is None or np.shape(q) != (n,) or not np.all(np.isfinite(q)):
            return zero
        vv = np.zeros(n) if v is None or np.shape(v) != (n,) or not np.all(np.isfinite(v)) else v
        try:
            _M, g = self.model.dynamics(q, np.zeros(n))
        except Exception:  # noqa: BLE001 - never let the safe path raise
            return zero
        tau = self._clip_tau(g - self.config.safe_damping * vv)
        return tau if np.all(np.isfinite(tau)) else zero

    def _invalid(self, q, v, why: str) -> ControlOutput:  # noqa: ANN001
        n, m = self.model.n, self.model.m
        return ControlOutput(self.safe_torque(q, v), np.zeros(n), Status.INVALID_INPUT, None,
                             np.full(m, np.nan), np.full(m, np.nan), 0.0, safe=True, fallback=why)

    # -- the step ----------------------------------------------------------------------------
    def step(self, t: float, q: FloatArray, v: FloatArray, ref: Reference,
             omega: FloatArray | None = None) -> ControlOutput:
        """Torque for the state (q [rad], v [rad/s]) stamped ``t`` [s] and the reference at ``t``.

        ``omega`` [m/s²] is added into b0 when the configuration places it there; otherwise
        it is ignored (it acts on the robot in the plant).
        """
        cfg = self.config
        n, m = self.model.n, self.model.m
        q = np.asarray(q, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        if q.shape != (n,) or v.shape != (n,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return self._invalid(q, v, "invalid_state")
        r_d = np.asarray(ref.r, dtype=np.float64)
        rd_d = np.asarray(ref.rd, dtype=np.float64)
        rdd_d = np.asarray(ref.rdd, dtype=np.float64)
        if (r_d.shape != (m,) or rd_d.shape != (m,) or rdd_d.shape != (m,)
                or not (np.all(np.isfinite(r_d)) and np.all(np.isfinite(rd_d)) and np.all(np.isfinite(rdd_d)))):
            return self._invalid(q, v, "invalid_reference")
        w = np.zeros(m)
        if omega is not None and cfg.omega_placement == "b0":
            w = np.asarray(omega, dtype=np.float64)
            if w.shape != (m,) or not np.all(np.isfinite(w)):
                w = np.zeros(m)  # a bad disturbance sample is dropped, not applied

        terms = self.model.terms(q, v)
        e, _edot = task_errors(terms.r, terms.J, v, r_d, rd_d)
        if self._t_prev is not None and t < self._t_prev:
            self.reset()
        dt_int = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        self.e_int = self.e_int + e * dt_int

        t0 = time.perf_counter_ns()
        if cfg.scheme == "scheme11":
            b = cfg.bounds
            lo, hi = velocity_qp_bounds(q, cfg.k2, b.position_lower, b.position_upper,
                                        b.velocity_lower, b.velocity_upper)
            vcmd, status = solve_scheme11(terms.J, rd_d - cfg.k1 * e, lo, hi)
            qdd = (vcmd - v) / cfg.dt
            res = QPResult(qdd, (np.zeros(m), np.zeros(n), np.zeros(n)), status, solver="daqp")
            box_adj = 0
            xi = (None, None)
        else:
            qp, inst = build_qp(cfg.scheme, terms, v, q, r_d, rd_d, rdd_d, self.e_int, w, cfg.gains,
                                cfg.bounds, cfg.tau_lower, cfg.tau_upper)
            box_adj = inst.box_adjusted
            xi = (qp.lower, qp.upper)
            res = solve(qp, cfg.solver, self._warm, settings=cfg.rnn, exact_backend=cfg.exact_backend)
            if (res.status == Status.NOT_CONVERGED and cfg.solver == "rnn" and cfg.rnn.mode == "converge"
                    and cfg.fallback_to_exact):
                ex = solve(qp, "exact", exact_backend=cfg.exact_backend)
                if ex.status == Status.SOLVED:
                    ex.fallback = "exact"
                else:  # neither converged: the nearest point in box ∩ torque rows
                    ex = fallback_solution(qp, "rnn", "unsolved")
                    ex.status = Status.NOT_CONVERGED
                ex.iterations = res.iterations
                res = ex
            self._warm = res
            qdd = res.qdd
        solve_us = (time.perf_counter_ns() - t0) / 1e3

        tau = terms.M @ qdd + terms.h
        if cfg.clip_torque:
            tau = self._clip_tau(tau)
        safe = False
        if not np.all(np.isfinite(tau)):
            tau, safe = self.safe_torque(q, v), True
        return ControlOutput(tau, qdd, res.status, res, terms.r, e, solve_us, safe=safe,
                             box_adjusted=box_adj, fallback=res.fallback, xi_lower=xi[0], xi_upper=xi[1])
