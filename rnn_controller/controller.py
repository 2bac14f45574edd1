"""The controller of one robot: ``step(t, q, v, ref, omega) -> ControlOutput`` with τ inside limits.

The step API is deterministic and free of middleware: the in-process simulator, the ROS node
(timer or lock-step) and the tests call the same method.

Fallback policy (:func:`rnn_controller.solve.solve` already applies the solver-level ones of
its table — invalid input, inconsistent box, unreachable task, the exact feasibility check
with daqp when the network does not settle; the controller adds the rest):

1. State not finite / wrong size → the safe command, status INVALID_INPUT.
2. Scheme (10)/(22) solved by the configured solver (RNN by default, warm-started).
3. RNN in ``converge`` mode not converged and ``fallback_to_exact`` → the exact solver's answer;
   if that fails too, the nearest point in box ∩ torque rows (status stays NOT_CONVERGED).
4. Infeasible instant, or a joint outside [θ⁻, θ⁺] → the recovery command below (with
   ``recovery`` off: the solver layer's documented fallback θ̈, :mod:`.solve`).
5. Always: τ = M θ̈ + c + g, clipped into [τ⁻, τ⁺] (unless ``clip_torque`` is off, which only the
   velocity baseline's experiments use); a non-finite τ is replaced by the safe command.

Speed: the common instant — finite inputs, stamps moving forward, every joint inside
[θ⁻, θ⁺] (or the recovery off), the network of (15) settling within the watchdog's first
steps — runs as one compiled function (:func:`._instant.control_instant`) on Pinocchio's
outputs (:meth:`robot_model.RobotModel.pin_terms`), with the same floating-point operations
as :mod:`.scheme`, :mod:`.solve` and :mod:`.rnn`, so its outputs equal theirs bit for bit
(``tests/test_controller.py``). Every other instant, and the scheme (11), exact-solver and
realtime configurations, run the numpy path that applies the policy above step by step.

The safe command is τ = clip(g(θ) − D θ̇, τ⁻, τ⁺): gravity compensation with damping, inside
the limits (0 clipped into the limits if even θ is unusable).

Recovery command (``recovery``, default on; k_r = ``recovery_rate`` [1/s]). Where (10) is
feasible and every joint is inside [θ⁻, θ⁺], (10) is solved exactly as the paper writes it.
Elsewhere the least-squares fallback of (10) is the wrong aim: against an unreachable b0 it
saturates every joint and drives the null space anywhere, and the κ1 term of (5) turns a
joint beyond its limit into an undamped spring. Instead (:func:`.solve.solve_recovery`):

- box: :func:`.joint_bounds.recovery_box` — viability bounds inside [θ⁻ + ϑ, θ⁺ − ϑ], a damped
  return (time constant 1/k_r) beyond it, always inside [θ̈⁻, θ̈⁺];
- task: J θ̈ = b_ff + s·u with b_ff = r̈_d − J̇θ̇, u = −αe − βė − γ∫e + ω (the frozen
  integral) and the largest s ∈ [0, 1] that box ∩ torque rows can reach, i.e. b0 − b_ff
  saturated along its own direction to what the arm can do (s = 1 is (10b) itself); in the
  remaining freedom θ̈ nearest −k_r θ̇ (the null space is damped, time constant 1/k_r);
- if not even b_ff is reachable: θ̈ nearest to J θ̈ = b0 (the relaxed task of (10), but in
  this box and with the null space damped); if box ∩ torque rows is empty:
  the torque of a joint-space PD with gravity compensation, g − diag(M)·(2k_r θ̇ + k_r²·d),
  d the excursion beyond θ± ∓ ϑ plus ϑ (0 inside), as nearly as the hard box and the torque
  rows allow;
- stall: if ‖e‖ has not dropped below 0.8 of its last mark for ``recovery_stall_time`` s
  (and is above 1 mm), the task is dropped and the joints go home (θ_home = ``rest_posture``,
  default the middle of their angle range), critically damped: θ̈ = s·a_h, a_h = −2k_r θ̇ −
  k_r²(θ − θ_home), with the largest s ∈ (0, 1] that box and torque rows allow (every joint
  accelerates the way a_h sends it; where no s > 0 is feasible, θ̈ nearest a_h), until within
  0.05 rad of home and at rest (0.05 rad/s); then the task recovery resumes. This gets the
  arm out of postures from which no straight task-space approach respects the angle limits.

Posture term (``null_space_rate`` k_n, default 0: (10) as the paper writes it): (10)'s
objective becomes ½‖θ̈ − a_n‖², a_n = −2k_n θ̇ − k_n²(θ − θ_rest) (``rest_posture``, default
the middle of the angle range) — solved as (10) in x = θ̈ − a_n with shifted data
(:meth:`Controller._solve_with_posture`, and the compiled instant), so that the redundant
joints return to a posture instead of drifting over a repeated path.

The integral ∫₀ᵗ e dt of (10) is accumulated with the stamps of the states it acts on
(e_int += e·(t − t_prev)); a backward jump of the stamps resets it and the warm start. With
``recovery`` on it is frozen (not accumulated) on every instant that does not send (10)'s
solution — recovery instants and the safe command — so it cannot wind up while the task is
out of reach, nor jump over a stall (the first instant after a stall with a large error is
infeasible); the next (10) instant integrates over its own period only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import _instant as I
from .baselines import solve_scheme11, velocity_qp_bounds
from .config import ControllerConfig
from .joint_bounds import recovery_box
from .qp import QP10, QPResult, Status
from .scheme import build_qp
from .solve import _WATCHDOG_ITER, fallback_solution, solve, solve_recovery
from .task import task_errors
from .torque_bounds import torque_rows

__all__ = ["Controller", "ControlOutput", "Reference"]

FloatArray = NDArray[np.float64]

_PROGRESS = 0.8  # recovery progresses while ‖e‖ drops below this fraction of its last mark
_ON_PATH = 1e-3  # [m] below this error the recovery counts as progressing
_HOME_TOL = 0.05  # [rad], [rad/s] homing ends within this of the range's middle, at rest
_SETTLED = 0.5  # [s] on the path this long, a posture that cannot follow it any more goes home
_RELAPSE_HOLD = 0.3  # [s] ... unless (10) has it back on the path (for this long with the
# posture term: _tracking)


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
    """Wall time [µs] of the solve; on a compiled instant, of the compiled function (QP
    assembly, solve and τ: the solve is most of it)."""
    safe: bool = False
    box_adjusted: int = 0
    fallback: str = ""
    xi_lower: FloatArray | None = None
    """ξ⁻ of the instant's QP (None for the velocity baseline and invalid input)."""
    xi_upper: FloatArray | None = None
    tau_preclip: FloatArray | None = None
    """τ = M θ̈ + c + g before the final clip into [τ⁻, τ⁺] [Nm] (None on the safe command)."""
    recovering: bool = False
    """The recovery command was sent (see the module docstring), not (10)'s solution."""

    @property
    def lambdas(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self.result is None:
            n, m = self.tau.size, self.e.size
            return np.zeros(m), np.zeros(n), np.zeros(n)
        return self.result.lambdas


class Controller:
    """Scheme (10) (or a baseline) for one :class:`robot_model.RobotModel`."""

    def __init__(self, model, config: ControllerConfig) -> None:
        if config.n != model.n:
            from .errors import ConfigError

            raise ConfigError(f"controller config has {config.n} joints, the robot model {model.n}")
        self.model = model
        n, m = model.n, model.m
        self._perm = model.pin_order
        layout = I.layout(n, m)
        self._size = layout["all"].stop
        names = ("tau", "qdd", "l1", "l2", "l3", "r", "e", "xi_lower", "xi_upper")
        self._slices = tuple(layout[k] for k in (*names, "tau_preclip", "e_int", "warm"))
        self._zeros_m = np.zeros(m)
        self._shapes = ((n,), (m,))
        self._cold = np.zeros(0)
        self.config = config
        self.reset()

    @property
    def config(self) -> ControllerConfig:
        """The configuration in force; assigning a new one takes effect at the next step."""
        return self._config

    @config.setter
    def config(self, config: ControllerConfig) -> None:
        self._config = config
        b, g, s = config.bounds, config.gains, config.rnn
        lim = np.ascontiguousarray(
            np.vstack(
                (
                    b.position_lower,
                    b.position_upper,
                    b.velocity_lower,
                    b.velocity_upper,
                    b.acceleration_lower,
                    b.acceleration_upper,
                    config.tau_lower,
                    config.tau_upper,
                    self._rest(config),
                )
            ),
            dtype=np.float64,
        )
        par = np.zeros(I.N_PAR)
        par[I.P_ALPHA], par[I.P_BETA], par[I.P_GAMMA] = g.alpha, g.beta, g.gamma
        par[I.P_DELTA1], par[I.P_DELTA2] = g.delta1, g.delta2
        par[I.P_KAPPA1], par[I.P_KAPPA2], par[I.P_MARGIN] = b.kappa1, b.kappa2, b.margin
        par[I.P_DT], par[I.P_TOL] = b.dt, s.tol
        par[I.F_SCHEME22] = config.scheme == "scheme22"
        par[I.F_VIABILITY] = b.mode == "viability"
        par[I.F_RECOVERY] = config.recovery
        par[I.F_POLISH] = s.polish
        par[I.F_POLISH_EVERY] = s.polish_every
        par[I.F_MAX_ITER] = min(s.max_iter, _WATCHDOG_ITER)  # as solve()'s first chunk
        par[I.F_CLIP] = config.clip_torque
        par[I.P_NULL] = config.null_space_rate
        self._cfg = I.pack_config(lim, par, self._perm)
        # The compiled instant covers scheme (10)/(22) with the network in converge mode.
        self._compiled = (
            config.scheme in ("scheme10", "scheme22")
            and config.solver == "rnn"
            and s.mode == "converge"
            and b.mode in ("paper", "viability")
        )

    def reset(self) -> None:
        """Forget the integral, the warm start and the last stamp."""
        m = self.model.m
        self.e_int = np.zeros(m)
        self._t_prev: float | None = None
        self._warm: QPResult | None = None
        self._warm_buf: FloatArray | None = None  # self._warm as one (θ̈, λ1, λ2, λ3) vector
        self._homing = False
        self._tracked_since: float | None = None  # stamp [s] since which (10) keeps ‖e‖ < 1 mm
        self._relapse_since: float | None = None  # stamp [s] of a relapse not recovered yet
        self._progress: tuple[float, float] | None = (
            None  # (‖e‖ [m], stamp [s]) of the last progress
        )

    def warm_up(self) -> None:
        """Run every solver path once on made-up instants (compiled kernels load or compile on
        first use: ~0.3 s that must not fall into the first control period), then reset."""
        n, m = self.model.n, self.model.m
        q = np.clip(
            np.zeros(n), self.config.bounds.position_lower, self.config.bounds.position_upper
        )
        terms = self.model.terms(q, np.zeros(n))
        for offset in (1e-3, 10.0):  # a feasible and an infeasible (relaxed fallback) instant
            ref = Reference(terms.r + offset, np.zeros(m), np.zeros(m))
            self.step(0.0, q, np.zeros(n), ref)
            self.step(0.001, q, np.zeros(n), ref)
            self.reset()
            self._step_general(0.0, q, np.zeros(n), ref)  # the Python path's kernels too
        # The compiled instant even if this configuration does not use it (a later retune may).
        x = np.concatenate((q, np.zeros(n), terms.r, np.zeros(4 * m)))
        I.all_finite(x)
        r_p, J_p, a_p, M_p, h_p = self.model.pin_terms(q, np.zeros(n))
        I.control_instant(x, r_p, J_p, a_p, M_p, h_p, self._cfg, 0.0, np.empty(self._size))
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
        except Exception:  # never let the safe path raise
            return zero
        tau = self._clip_tau(g - self.config.safe_damping * vv)
        return tau if np.all(np.isfinite(tau)) else zero

    def _invalid(self, q, v, why: str) -> ControlOutput:
        n, m = self.model.n, self.model.m
        return ControlOutput(
            self.safe_torque(q, v),
            np.zeros(n),
            Status.INVALID_INPUT,
            None,
            np.full(m, np.nan),
            np.full(m, np.nan),
            0.0,
            safe=True,
            fallback=why,
        )

    # -- the step ----------------------------------------------------------------------------
    def step(
        self,
        t: float,
        q: FloatArray,
        v: FloatArray,
        ref: Reference,
        omega: FloatArray | None = None,
    ) -> ControlOutput:
        """Torque for the state (q [rad], v [rad/s]) stamped ``t`` [s] and the reference at ``t``.

        ``omega`` [m/s²] is added into b0 when the configuration places it there; otherwise
        it is ignored (it acts on the robot in the plant).

        The common instant — finite inputs, stamps moving forward, every joint inside its
        limits, the network converging — runs as one compiled function
        (:func:`._instant.control_instant`: the same operations as the modules it stands for,
        equal bit for bit); every other instant, and the baseline, exact-solver and realtime
        configurations, take the general path below, which applies the fallback policy of the
        module docstring. ``solve_time_us`` is the compiled function's time (QP assembly,
        solve and τ) on the first, the solver's alone on the second.
        """
        cfg = self._config
        if not self._compiled or self._homing or (self._t_prev is not None and t < self._t_prev):
            return self._step_general(t, q, v, ref, omega)
        warm = self._warm_vector()
        w = self._zeros_m if omega is None or cfg.omega_placement != "b0" else omega
        try:  # arrays of the right shapes (anything else: the general path's checks)
            n_, m_ = self._shapes
            if (
                warm is None
                or q.shape != n_
                or v.shape != n_
                or ref.r.shape != m_
                or ref.rd.shape != m_
                or ref.rdd.shape != m_
                or w.shape != m_
            ):
                return self._step_general(t, q, v, ref, omega)
        except AttributeError:
            return self._step_general(t, q, v, ref, omega)
        # (θ, θ̇, r_d, ṙ_d, r̈_d, ω, ∫e dt, warm start) as one float64 vector
        x = np.concatenate((q, v, ref.r, ref.rd, ref.rdd, w, self.e_int, warm))
        if x.dtype != np.float64 or not I.all_finite(x):
            return self._step_general(t, q, v, ref, omega)
        dt_int = 0.0 if self._t_prev is None else t - self._t_prev
        n = self.model.n
        r_p, J_p, a_p, M_p, h_p = self.model.pin_terms(x[:n], x[n : 2 * n])
        out = np.empty(self._size)
        t0 = time.perf_counter_ns()
        code, iters, residual, polished, adjusted = I.control_instant(
            x, r_p, J_p, a_p, M_p, h_p, self._cfg, dt_int, out
        )
        solve_us = (time.perf_counter_ns() - t0) / 1e3
        if code != I.DONE:
            return self._step_general(t, q, v, ref, omega)
        tau, qdd, l1, l2, l3, r, e, xi_lo, xi_hi, pre, e_int, warm_next = [
            out[k] for k in self._slices
        ]
        res = QPResult(
            qdd,
            (l1, l2, l3),
            Status.SOLVED,
            iterations=int(iters),
            residual=float(residual),
            solver="rnn",
            extra={"polished": bool(polished)},
        )
        self._warm, self._warm_buf = res, warm_next
        self.e_int = e_int
        self._t_prev = t
        self._tracking(t, e)
        return ControlOutput(
            tau,
            qdd,
            Status.SOLVED,
            res,
            r,
            e,
            solve_us,
            box_adjusted=int(adjusted),
            xi_lower=xi_lo,
            xi_upper=xi_hi,
            tau_preclip=pre,
        )

    def _warm_vector(self) -> FloatArray | None:
        """The warm start of the compiled instant: (θ̈, λ1, λ2, λ3) of the last result, an
        empty vector for a cold start (as :func:`.rnn.solve_rnn`), or None after an infeasible
        instant (the general path first asks the exact solver, :func:`.solve.solve`)."""
        if self._warm_buf is not None:
            return self._warm_buf
        res = self._warm
        if res is None or res.status == Status.INVALID_INPUT:
            return self._cold
        if res.status == Status.INFEASIBLE:
            return None
        n, m = self.model.n, self.model.m
        l1, l2, l3 = res.lambdas
        if res.qdd.shape != (n,) or l1.shape != (m,) or l2.shape != (n,) or l3.shape != (n,):
            return self._cold
        self._warm_buf = np.concatenate((res.qdd, l1, l2, l3), dtype=np.float64)
        return self._warm_buf

    def _step_general(
        self,
        t: float,
        q: FloatArray,
        v: FloatArray,
        ref: Reference,
        omega: FloatArray | None = None,
    ) -> ControlOutput:
        """:meth:`step` one numpy call at a time, with every fallback of the module docstring."""
        self._warm_buf = None  # self._warm may change below
        cfg = self.config
        n, m = self.model.n, self.model.m
        q = np.asarray(q, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        if (
            q.shape != (n,)
            or v.shape != (n,)
            or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)))
        ):
            return self._invalid(q, v, "invalid_state")
        r_d = np.asarray(ref.r, dtype=np.float64)
        rd_d = np.asarray(ref.rd, dtype=np.float64)
        rdd_d = np.asarray(ref.rdd, dtype=np.float64)
        if (
            r_d.shape != (m,)
            or rd_d.shape != (m,)
            or rdd_d.shape != (m,)
            or not (
                np.all(np.isfinite(r_d))
                and np.all(np.isfinite(rd_d))
                and np.all(np.isfinite(rdd_d))
            )
        ):
            return self._invalid(q, v, "invalid_reference")
        w = np.zeros(m)
        if omega is not None and cfg.omega_placement == "b0":
            w = np.asarray(omega, dtype=np.float64)
            if w.shape != (m,) or not np.all(np.isfinite(w)):
                w = np.zeros(m)  # a bad disturbance sample is dropped, not applied

        terms = self.model.terms(q, v)
        e, edot = task_errors(terms.r, terms.J, v, r_d, rd_d)
        if self._t_prev is not None and t < self._t_prev:
            self.reset()
        dt_int = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        e_int_prev = self.e_int
        e_int = e_int_prev + e * dt_int  # committed below unless the instant recovers
        if cfg.scheme == "scheme11" or not cfg.recovery:
            self.e_int = e_int

        t0 = time.perf_counter_ns()
        recovering = False
        res: QPResult | None  # None until an instance is solved
        xi: tuple[FloatArray | None, FloatArray | None]  # the box ξ⁻, ξ⁺ [rad/s²] if any
        if cfg.scheme == "scheme11":
            b = cfg.bounds
            lo, hi = velocity_qp_bounds(
                q, cfg.k2, b.position_lower, b.position_upper, b.velocity_lower, b.velocity_upper
            )
            vcmd, status = solve_scheme11(terms.J, rd_d - cfg.k1 * e, lo, hi)
            qdd = (vcmd - v) / cfg.dt
            res = QPResult(qdd, (np.zeros(m), np.zeros(n), np.zeros(n)), status, solver="daqp")
            box_adj = 0
            xi = (None, None)
        else:
            b = cfg.bounds
            outside = bool(np.any(q > b.position_upper) or np.any(q < b.position_lower))
            res = None
            if not (cfg.recovery and outside):
                qp, inst = build_qp(
                    cfg.scheme,
                    terms,
                    v,
                    q,
                    r_d,
                    rd_d,
                    rdd_d,
                    e_int,
                    w,
                    cfg.gains,
                    cfg.bounds,
                    cfg.tau_lower,
                    cfg.tau_upper,
                )
                box_adj = inst.box_adjusted
                xi = (qp.lower, qp.upper)
                if cfg.null_space_rate > 0.0:
                    res = self._solve_with_posture(qp, q, v)
                else:
                    res = self._solve10(qp)
            if cfg.recovery and (res is None or res.status == Status.INFEASIBLE or self._homing):
                res, box_adj, xi = self._recover(t, terms, q, v, e, edot, rdd_d, w)
                recovering = True
                self._warm = None  # the recovery θ̈ is no KKT guess for the network
            else:
                self._warm = res
                if cfg.recovery:
                    self.e_int = e_int
                    self._tracking(t, e)
            assert res is not None  # solved by (10) or by the recovery above
            qdd = res.qdd
        solve_us = (time.perf_counter_ns() - t0) / 1e3

        tau_preclip = terms.M @ qdd + terms.h
        tau = self._clip_tau(tau_preclip) if cfg.clip_torque else tau_preclip
        safe = False
        if not np.all(np.isfinite(tau)):
            tau, safe = self.safe_torque(q, v), True
            if cfg.recovery:
                self.e_int = e_int_prev  # no integration while the safe command is sent
        return ControlOutput(
            tau,
            qdd,
            res.status,
            res,
            terms.r,
            e,
            solve_us,
            safe=safe,
            box_adjusted=box_adj,
            fallback=res.fallback,
            xi_lower=xi[0],
            xi_upper=xi[1],
            tau_preclip=None if safe else tau_preclip,
            recovering=recovering,
        )

    def _solve_with_posture(self, qp: QP10, q: FloatArray, v: FloatArray) -> QPResult:
        """(10) with the posture term (``null_space_rate`` k_n > 0): minimise ½‖θ̈ − a_n‖²,
        a_n = −2k_n θ̇ − k_n²(θ − θ_rest), under (10)'s constraints. With x = θ̈ − a_n this is
        (10) itself in x, its data shifted: J x = b0 − J a_n, M x ≤ b1 − M a_n,
        −M x ≤ b2 + M a_n, ξ⁻ − a_n ≤ x ≤ ξ⁺ − a_n — the same solvers, the same feasible set
        (shifted), the multipliers unchanged; θ̈ = x + a_n. Among the accelerations that meet
        the task and every bound, it takes the one nearest a critically damped return of the
        joints to θ_rest, so the self-motion a repeated path leaves behind decays (time constant
        1/k_n) instead of drifting into a joint limit or a singularity."""
        cfg = self.config
        k = cfg.null_space_rate
        a_n = (-2.0 * k) * v - (k * k) * (q - self._rest(cfg))
        Ma = qp.M @ a_n
        shifted = QP10(
            qp.J, qp.b0 - qp.J @ a_n, qp.M, qp.b1 - Ma, qp.b2 + Ma, qp.lower - a_n, qp.upper - a_n
        )
        res = self._solve10(shifted)
        res.qdd = res.qdd + a_n
        return res

    @staticmethod
    def _rest(cfg: ControllerConfig) -> FloatArray:
        """θ_rest of the posture term: ``rest_posture``, or the middle of the angle range."""
        if cfg.rest_posture is not None:
            return cfg.rest_posture
        b = cfg.bounds
        return 0.5 * (b.position_lower + b.position_upper)

    def _solve10(self, qp: QP10) -> QPResult:
        """(10) (or (22)) by the configured solver, with the exact solver behind the RNN."""
        cfg = self.config
        res = solve(qp, cfg.solver, self._warm, settings=cfg.rnn, exact_backend=cfg.exact_backend)
        if (
            res.status == Status.NOT_CONVERGED
            and cfg.solver == "rnn"
            and cfg.rnn.mode == "converge"
            and cfg.fallback_to_exact
        ):
            ex = solve(qp, "exact", exact_backend=cfg.exact_backend)
            if ex.status == Status.SOLVED:
                ex.fallback = "exact"
            else:  # neither converged: the nearest point in box ∩ torque rows
                ex = fallback_solution(qp, "rnn", "unsolved")
                ex.status = Status.NOT_CONVERGED
            ex.iterations = res.iterations
            res = ex
        return res

    def _tracking(self, t: float, e: FloatArray) -> None:
        """Note an instant that sent (10)'s solution: since when the tip has been on the path."""
        if float(e @ e) < _ON_PATH * _ON_PATH:
            if self._tracked_since is None:
                self._tracked_since = t
            # Back on the path: the relapse was a blip — at once without the posture term (the
            # posture drifts on and may leave the limits by itself; holding out for 0.3 s let a
            # real-time run relapse 9 times instead of 4, up to 1.6 m off), only after 0.3 s on the
            # path with it (the posture then repeats every period of the path, so a relapse
            # that comes back every period never goes away: the error at each onset is still
            # small, and forgiving it at once let one sweep start alternate for good).
            hold = _RELAPSE_HOLD if self._config.null_space_rate > 0.0 else 0.0
            if self._relapse_since is not None and t - self._tracked_since >= hold:
                self._relapse_since = None
        else:
            self._tracked_since = None

    def _recover(
        self,
        t: float,
        terms,
        q: FloatArray,
        v: FloatArray,
        e: FloatArray,
        edot: FloatArray,
        rdd_d: FloatArray,
        w: FloatArray,
    ) -> tuple[QPResult, int, tuple[FloatArray, FloatArray]]:
        """The recovery command (module docstring): the largest reachable share of the task
        feedback inside the recovery box, the frozen integral included."""
        cfg = self.config
        g = cfg.gains
        b = cfg.bounds
        brake = None
        if cfg.recovery_brake == "torque":  # what each joint's own torque gives it, alone
            m_ii = np.maximum(np.diag(terms.M), 1e-12)
            brake = ((terms.h - cfg.tau_lower) / m_ii, (cfg.tau_upper - terms.h) / m_ii)
        lo, hi, adjusted = recovery_box(b, q, v, cfg.recovery_rate, brake)
        b1, b2 = torque_rows(terms.h, cfg.tau_lower, cfg.tau_upper)
        b_ff = rdd_d - terms.Jdot_v
        if cfg.scheme == "scheme10":
            u = -g.alpha * e - g.beta * edot - g.gamma * self.e_int + w
        else:
            u = -g.delta1 * e - g.delta2 * edot + w
        qp = QP10(terms.J, b_ff + u, terms.M, b1, b2, lo, hi)
        k = cfg.recovery_rate
        q_mid = self._rest(cfg)  # home: rest_posture, or the middle of the angle range
        err = float(np.linalg.norm(e))
        if self._homing:
            if np.max(np.abs(q - q_mid)) < _HOME_TOL and np.max(np.abs(v)) < _HOME_TOL:
                self._homing, self._progress = False, None
        elif self._progress is None or err < _PROGRESS * self._progress[0] or err < _ON_PATH:
            self._progress = (err, t)
        elif t - self._progress[1] > cfg.recovery_stall_time:
            self._homing = True
        hard = QP10(terms.J, qp.b0, terms.M, b1, b2, b.acceleration_lower, b.acceleration_upper)
        _M, grav = self.model.dynamics(q, np.zeros(self.model.n))
        q_hi, q_lo = b.position_upper - b.margin, b.position_lower + b.margin
        # Beyond θ± ∓ ϑ the spring aims a further ϑ inside, where the return box can be met.
        beyond = np.where(q > q_hi, q - q_hi + b.margin, 0.0) + np.where(
            q < q_lo, q - q_lo - b.margin, 0.0
        )
        tau_pd = self._clip_tau(grav - np.diag(terms.M) * (2.0 * k * v + k * k * beyond))
        if self._homing:  # critically damped towards home, task dropped
            a_ref = -2.0 * k * v - k * k * (q - q_mid)
        else:
            a_ref = -k * v
        res = solve_recovery(qp, b_ff, u, a_ref, hard, tau_pd, terms.h, task=not self._homing)
        if res.fallback == "recovery_ls":
            # Not even the path's feed-forward is reachable. Right after a tracked stretch this
            # is the posture, not the start: the null space has drifted to where the path runs
            # into the limits, and going back to it would only repeat the relapse. Unless (10)
            # has the tip back on the path within _RELAPSE_HOLD (_tracking), go home.
            if self._tracked_since is not None and t - self._tracked_since >= _SETTLED:
                self._relapse_since = t
            self._tracked_since = None
        elif err >= _ON_PATH:
            self._tracked_since = None
        if self._homing:
            self._relapse_since = None
        elif self._relapse_since is not None and t - self._relapse_since >= _RELAPSE_HOLD:
            self._homing, self._progress, self._relapse_since = True, None, None
        return res, adjusted, (lo, hi)
