"""The quadratic program (10) of one control instant, as a value, and the result type of its
solvers.

    minimise   ½‖θ̈‖²
    subject to J θ̈ = b0,   M θ̈ ≤ b1,   −M θ̈ ≤ b2,   lower ≤ θ̈ ≤ upper

``lower``/``upper`` are ξ⁻/ξ⁺ of (10e, 10f). Multipliers follow the paper's Lagrangian (12),
L = ½‖θ̈‖² + λ1ᵀ(b0 − Jθ̈) + λ2ᵀ(Mθ̈ − b1) + λ3ᵀ(−Mθ̈ − b2), so at the optimum
θ̈ = P_Ω(Jᵀλ1 − Mᵀλ2 + Mᵀλ3) with λ2, λ3 ≥ 0.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .errors import QPShapeError

__all__ = ["QP10", "QPResult", "Status", "kkt_residual"]

FloatArray = NDArray[np.float64]


class Status(enum.IntEnum):
    """What a solver made of an instance (stored as an int in time series and messages)."""

    SOLVED = 0
    """A KKT point of (10) to the requested tolerance."""
    NOT_CONVERGED = 1
    """The iteration cap or the real-time budget ended first; ``qdd`` is the last iterate, in
    the box."""
    INFEASIBLE = 2
    """(10) has no feasible point; ``qdd`` is the documented fallback (see :mod:`.solve`)."""
    INVALID_INPUT = 3
    """NaN/inf or inconsistent data; ``qdd`` is the documented safe fallback."""


@dataclass(frozen=True)
class QP10:
    """Data of (10) at one instant. Units: θ̈ in rad/s², J θ̈ in m/s², M θ̈ in Nm."""

    J: FloatArray  # (m, n)
    b0: FloatArray  # (m,)
    M: FloatArray  # (n, n)
    b1: FloatArray  # (n,)   τ⁺ − c − g
    b2: FloatArray  # (n,)  −τ⁻ + c + g
    lower: FloatArray  # (n,) ξ⁻
    upper: FloatArray  # (n,) ξ⁺

    def __post_init__(self) -> None:
        m, n = np.shape(self.J) if np.ndim(self.J) == 2 else (-1, -1)
        want = {
            "J": (m, n),
            "b0": (m,),
            "M": (n, n),
            "b1": (n,),
            "b2": (n,),
            "lower": (n,),
            "upper": (n,),
        }
        for name, shape in want.items():
            got = np.shape(getattr(self, name))
            if m < 0 or got != shape:
                msg = f"QP10.{name} has shape {got}, expected {shape} (J is {np.shape(self.J)})"
                raise QPShapeError(msg)

    @property
    def n(self) -> int:
        return int(self.J.shape[1])

    @property
    def m(self) -> int:
        return int(self.J.shape[0])

    def check(self) -> int:
        """0 usable, 1 some entry not finite, 2 some ξ⁻ > ξ⁺ (``_kernels.CHECK_*``)."""
        from ._kernels import check_instance

        return int(
            check_instance(self.J, self.b0, self.M, self.b1, self.b2, self.lower, self.upper)
        )

    def as_dict(self) -> dict[str, FloatArray]:
        return {
            k: np.asarray(getattr(self, k)) for k in ("J", "b0", "M", "b1", "b2", "lower", "upper")
        }

    @classmethod
    def from_arrays(cls, J, b0, M, b1, b2, lower, upper) -> "QP10":
        f = lambda a: np.array(a, dtype=np.float64, copy=True)  # noqa: E731
        return cls(f(J), f(b0), f(M), f(b1), f(b2), f(lower), f(upper))


@dataclass
class QPResult:
    """A solver's answer for one instance.

    ``lambdas`` is (λ1, λ2, λ3) in the paper's sign convention; ``residual`` is the KKT
    residual :func:`kkt_residual` of (qdd, λ) on the instance (∞-norm, mixed units).
    """

    qdd: FloatArray
    lambdas: tuple[FloatArray, FloatArray, FloatArray]
    status: Status
    iterations: int = 0
    residual: float = float("nan")
    solver: str = ""
    fallback: str = ""
    """Empty when ``qdd`` solves (10); else which fallback produced it."""
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == Status.SOLVED


def kkt_residual(
    qp: QP10, qdd: FloatArray, l1: FloatArray, l2: FloatArray, l3: FloatArray
) -> float:
    """Natural residual ‖η − P_Ω(η − F(η))‖∞ of the projection equation (17); zero at the KKT point.

    Its four blocks are: θ̈ − P_box(Jᵀλ1 − Mᵀλ2 + Mᵀλ3), Jθ̈ − b0, λ2 − max(λ2 + Mθ̈ − b1, 0)
    and λ3 − max(λ3 − Mθ̈ − b2, 0): stationarity, equality, and the two complementarities.
    """
    from ._kernels import residual_original

    f = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return float(
        residual_original(
            qp.J, qp.b0, qp.M, qp.b1, qp.b2, qp.lower, qp.upper, f(qdd), f(l1), f(l2), f(l3)
        )
    )
