"""The simulated robot: forward dynamics integrated under a commanded torque.

Integrator (semi-implicit Euler, as Pinocchio's own examples; the torque is held over the step):

    θ̈ = ABA(θ, θ̇, τ) + J⁺ω        (J⁺ω only when the disturbance acts on the robot)
    θ̇ ← θ̇ + θ̈ Δt
    θ ← integrate(θ, θ̇ Δt)

with Δt the plant step divided into ``substeps`` equal parts. The second term models the
physical reading of the paper's (8): an interference ω on the task acceleration,
r̈ = Jθ̈ + J̇θ̇ + ω; J⁺ is the Moore–Penrose pseudo-inverse of the task Jacobian.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["Plant", "PlantError"]

FloatArray = NDArray[np.float64]


class PlantError(ValueError):
    """A command or setting the plant cannot use (names what and why)."""


class Plant:
    """Forward-dynamics simulation of one :class:`robot_model.RobotModel`."""

    def __init__(self, model, q0, v0=None, *, substeps: int = 1) -> None:  # noqa: ANN001
        n = model.n
        self.model = model
        self.q = self._vec("initial_position", q0, n)
        self.v = self._vec("initial_velocity", np.zeros(n) if v0 is None else v0, n)
        if int(substeps) < 1:
            raise PlantError(f"substeps must be ≥ 1, got {substeps}")
        self.substeps = int(substeps)
        self.t = 0.0

    @staticmethod
    def _vec(name: str, x, n: int) -> FloatArray:  # noqa: ANN001
        a = np.asarray(x, dtype=np.float64).reshape(-1) if np.ndim(x) <= 1 else None
        if a is None or a.shape != (n,):
            raise PlantError(f"{name}: expected {n} values, got shape {np.shape(x)}")
        if not np.all(np.isfinite(a)):
            raise PlantError(f"{name}: values must be finite, got {a.tolist()}")
        return a.copy()

    def check_command(self, tau) -> FloatArray:  # noqa: ANN001
        """The command as an (n,) array, or :class:`PlantError` saying why it is unusable."""
        return self._vec("effort command", tau, self.model.n)

    def step(self, tau, dt: float, omega=None) -> tuple[FloatArray, FloatArray]:  # noqa: ANN001
        """Advance by ``dt`` [s] under torque ``tau`` [Nm]; ``omega`` [m/s²] acts on the tip if given."""
        tau = self.check_command(tau)
        if not (np.isfinite(dt) and dt > 0):
            raise PlantError(f"step dt must be positive and finite, got {dt}")
        h = dt / self.substeps
        model = self.model
        for _ in range(self.substeps):
            a = model.forward_dynamics(self.q, self.v, tau)
            if omega is not None:
                _r, J, _jv = model.kinematics(self.q, self.v)
                a = a + np.linalg.pinv(J) @ np.asarray(omega, dtype=np.float64)
            self.v = self.v + a * h
            self.q = model.integrate(self.q, self.v, h)
        self.t += dt
        return self.q.copy(), self.v.copy()
