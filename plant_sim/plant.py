"""The simulated robot: forward dynamics integrated under a commanded torque.

The plant's ODE, with the torque τ (and ω, when given) held over the step:

    θ̈ = f(θ, θ̇) = ABA(θ, θ̇, τ) + J⁺(θ) ω     (J⁺ω only when the disturbance acts on the robot)

The second term models the physical reading of the paper's (8): an interference ω on the task
acceleration, r̈ = Jθ̈ + J̇θ̇ + ω; J⁺ is the Moore–Penrose pseudo-inverse of the task Jacobian,
evaluated wherever f is.

Integrators (``integrator``; each plant step Δt is divided into ``substeps`` equal parts h):

- ``"rk4"`` (default): classical fourth-order Runge–Kutta on (θ, θ̇), f evaluated at the four
  stages, stage configurations reached with the model's ``integrate`` from the step's start.
  Global error O(h⁴); at h = 1 ms on the PUMA it is within 1e-10 rad of the converged solution
  after 10 s (``tests/test_plant.py``).
- ``"euler"``: semi-implicit (symplectic) Euler, as Pinocchio's own examples:
  θ̇ ← θ̇ + f(θ, θ̇) h, θ ← integrate(θ, θ̇ h). First order: its error collects in the
  self-motion that no controller term damps (0.15 rad on the PUMA butterfly after 10 s at 1 ms).

Cost: one Pinocchio call per evaluation of f (``pin.aba`` on the plant's own ``Data``, unless
the model reorders joints, then through the model), the RK4 arithmetic in compiled kernels
(:mod:`._kernels`, the same operations in the same order as numpy: the same numbers bit for
bit), stage vectors in buffers allocated once; the new ``q``, ``v`` and ``mean_acceleration``
are new arrays every step, so references a caller kept to the old ones stay valid.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any, Callable

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import _kernels

__all__ = ["INTEGRATORS", "Plant", "PlantError"]

FloatArray = NDArray[np.float64]
Rhs = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]
"""f(θ, θ̇, τ) -> θ̈ with ω bound (see :meth:`Plant._rhs`)."""

INTEGRATORS: tuple[str, ...] = ("rk4", "euler")
"""Names accepted by :class:`Plant`'s ``integrator``."""


class PlantError(ValueError):
    """A command or setting the plant cannot use (names what and why)."""


class Plant:
    """Forward-dynamics simulation of one :class:`robot_model.RobotModel`.

    State: ``q`` [rad], ``v`` [rad/s], ``t`` [s]. After each :meth:`step`,
    ``mean_acceleration`` [rad/s²] is the acceleration the robot actually had over that step,
    (θ̇_{k+1} − θ̇_k)/Δt (zeros before the first step).
    """

    def __init__(
        self, model: Any, q0: Any, v0: Any = None, *, substeps: int = 1, integrator: str = "rk4"
    ) -> None:
        n = model.n
        self.model = model
        self.q = self._vec("initial_position", q0, n)
        self.v = self._vec("initial_velocity", np.zeros(n) if v0 is None else v0, n)
        if isinstance(substeps, bool) or int(substeps) != substeps or int(substeps) < 1:
            raise PlantError(f"substeps must be an integer ≥ 1, got {substeps}")
        self.substeps = int(substeps)
        if integrator not in INTEGRATORS:
            raise PlantError(
                f"integrator: expected one of {', '.join(INTEGRATORS)}, got {integrator!r}"
            )
        self.integrator = str(integrator)
        self.t = 0.0
        self.mean_acceleration: FloatArray = np.zeros(n)
        self._bound = self.IMPLAUSIBLE_TORQUE_FACTOR * np.maximum(model.limits.effort, 1.0)
        # ABA straight on Pinocchio (own Data) where the model's joint vectors are Pinocchio's
        # as they are (same order, one coordinate per joint): the same call the model makes,
        # without its per-call checks and reordering. Otherwise through the model.
        pm = getattr(model, "pin_model", None)  # a model of another kind: through its own FD
        self._aba: Rhs | None = None
        if (
            isinstance(pm, pin.Model)
            and pm.nq == n
            and tuple(pm.names[1:]) == tuple(getattr(model, "joint_names", ()))
        ):
            self._aba = partial(pin.aba, pm, pm.createData())
        # RK4 stage buffers: the stage configuration and the velocities v2, v3, v4.
        self._qs, self._v2, self._v3, self._v4 = np.zeros((4, n))
        _kernels.stage(self.q, self.v, self.v, self.v, 0.0, self._qs, self._v2)  # compile/load
        _kernels.combine(*(self.v,) * 9, 0.0, self._qs, self._v2)
        _kernels.settle(self.v, self.v, self.v, 1.0, self._qs)
        _kernels.command_fault(self.v, self._bound)

    @staticmethod
    def _vec(name: str, x: Any, n: int) -> FloatArray:
        a = np.asarray(x, dtype=np.float64).reshape(-1) if np.ndim(x) <= 1 else None
        if a is None or a.shape != (n,):
            raise PlantError(f"{name}: expected {n} values, got shape {np.shape(x)}")
        if not np.all(np.isfinite(a)):
            raise PlantError(f"{name}: values must be finite, got {a.tolist()}")
        return a.copy()

    #: A command beyond this many times the robot file's effort limit is no torque any drive
    #: could apply, but a corrupted message: it is refused (the velocity-level baseline (11)
    #: commands up to ~250× the limit on purpose, so the bound is far above that).
    IMPLAUSIBLE_TORQUE_FACTOR = 1e4

    def check_command(self, tau: Any) -> FloatArray:
        """The command as an (n,) array (a copy), or :class:`PlantError` saying why it is
        unusable (wrong length, not finite, or beyond :attr:`IMPLAUSIBLE_TORQUE_FACTOR` × the
        effort limits, where the simulation would overflow)."""
        n = self.model.n
        if type(tau) is np.ndarray and tau.dtype == np.float64 and tau.shape == (n,):
            t = tau.copy()
        else:
            t = self._vec("effort command", tau, n)  # says what is wrong, or a copy
        fault = _kernels.command_fault(t, self._bound)
        if fault == _kernels.COMMAND_NOT_FINITE:
            raise PlantError(f"effort command: values must be finite, got {t.tolist()}")
        if fault != _kernels.COMMAND_OK:
            raise PlantError(
                f"effort command: joint {fault + 1} torque {t[fault]:.4g} Nm is beyond "
                f"{self.IMPLAUSIBLE_TORQUE_FACTOR:g} × its effort limit"
            )
        return t

    def acceleration(
        self, q: FloatArray, v: FloatArray, tau: FloatArray, omega: FloatArray | None = None
    ) -> FloatArray:
        """θ̈ = ABA(θ, θ̇, τ) [+ J⁺(θ) ω] [rad/s²] at ``q`` [rad], ``v`` [rad/s] under ``tau`` [Nm]
        and, if given, the task-space disturbance ``omega`` [m/s²] acting on the robot."""
        a = self.model.forward_dynamics(q, v, tau)
        if omega is not None:
            _r, J, _jv = self.model.kinematics(q, v)
            a = a + np.linalg.pinv(J) @ omega
        return a

    def _rhs(self, w: FloatArray | None) -> Rhs:
        """f(q, v, τ) = :meth:`acceleration` (q, v, τ, ``w``) for arrays the plant made itself
        (finite float64 (n,) vectors; ``w`` (m,) or None): the same numbers, without the
        model's checks."""
        aba = self._aba if self._aba is not None else self.model.forward_dynamics
        if w is None:
            return aba

        def f(q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
            _r, J, _jv = self.model.kinematics(q, v)
            return aba(q, v, tau) + np.linalg.pinv(J) @ w

        return f

    def step(self, tau: Any, dt: float, omega: Any = None) -> tuple[FloatArray, FloatArray]:
        """Advance by ``dt`` [s] under torque ``tau`` [Nm] held over the step; ``omega`` [m/s²]
        (held too) acts on the tip if given. Returns copies of the new ``(q, v)``."""
        tau = self.check_command(tau)
        w = None if omega is None else self._vec("disturbance ω", omega, self.model.m)
        if not (math.isfinite(dt) and dt > 0):
            raise PlantError(f"step dt must be positive and finite, got {dt}")
        h = dt / self.substeps
        q, v = self.q, self.v
        sub = self._rk4 if self.integrator == "rk4" else self._euler
        for _ in range(self.substeps):
            q, v = sub(q, v, tau, w, h)
        mean = np.empty(v.shape)
        if not _kernels.settle(self.v, q, v, dt, mean):
            raise PlantError(f"the simulation diverged at t = {self.t:.6f} s (non-finite state)")
        self.mean_acceleration = mean
        self.q, self.v = q, v
        self.t += dt
        return self.q.copy(), self.v.copy()

    def _euler(
        self, q: FloatArray, v: FloatArray, tau: FloatArray, w: FloatArray | None, h: float
    ) -> tuple[FloatArray, FloatArray]:
        v1 = v + self._rhs(w)(q, v, tau) * h
        return q + v1 * h, v1  # integrate(q, v1, h) for 1-DoF joints

    def _rk4(
        self, q: FloatArray, v: FloatArray, tau: FloatArray, w: FloatArray | None, h: float
    ) -> tuple[FloatArray, FloatArray]:
        # Stage velocities are tangent vectors at q (the model's joints are 1-DoF, so the
        # configuration space is a vector space and integrate(q, u, s) = q + s·u exactly).
        # With qs the stage configuration (one buffer, reused) and the kernels of _kernels:
        #   a1 = f(q, v);                      v2 = v + h/2·a1
        #   a2 = f(q + h/2·v, v2);             v3 = v + h/2·a2
        #   a3 = f(q + h/2·v2, v3);            v4 = v + h·a3
        #   a4 = f(q + h·v3, v4)
        #   q1 = q + h·(v + 2 v2 + 2 v3 + v4)/6,  v1 = v + h/6·(a1 + 2 a2 + 2 a3 + a4)
        f, stage = self._rhs(w), _kernels.stage
        qs, v2, v3, v4 = self._qs, self._v2, self._v3, self._v4
        half = 0.5 * h
        a1 = f(q, v, tau)
        stage(q, v, v, a1, half, qs, v2)
        a2 = f(qs, v2, tau)
        stage(q, v, v2, a2, half, qs, v3)
        a3 = f(qs, v3, tau)
        stage(q, v, v3, a3, h, qs, v4)
        a4 = f(qs, v4, tau)
        q1, v1 = np.empty(q.shape), np.empty(v.shape)
        _kernels.combine(q, v, v2, v3, v4, a1, a2, a3, a4, h, q1, v1)
        return q1, v1
