"""Assembly of the QP (10) (and of (22)) of one instant from the robot's state and the reference.

This is the single place where the paper's equations meet: model terms (r, J, J̇θ̇, M, c + g),
the task rows (:mod:`.task`), the torque rows (:mod:`.torque_bounds`) and the joint box
(:mod:`.joint_bounds`). The result is a :class:`~rnn_controller.qp.QP10` value that can be
logged, replayed and handed to any solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .joint_bounds import JointBounds, acceleration_box
from .qp import QP10
from .task import b0_integral, b0_pd, task_errors
from .torque_bounds import torque_rows

__all__ = ["Gains", "Instant", "build_qp"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Gains:
    """Feedback gains. (10): α [1/s²], β [1/s], γ [1/s³]; (22): δ1 [1/s²], δ2 [1/s]."""

    alpha: float = 21.0
    beta: float = 7.0
    gamma: float = 21.0
    delta1: float = 21.0
    delta2: float = 7.0


@dataclass(frozen=True)
class Instant:
    """Everything derived at one instant besides the QP: for logging and for the torque."""

    e: FloatArray  # (m,) r − r_d [m]
    edot: FloatArray  # (m,) J θ̇ − ṙ_d [m/s]
    h: FloatArray  # (n,) c + g [Nm]
    box_adjusted: int  # joints whose ξ⁻ > ξ⁺ were collapsed (see joint_bounds)


def build_qp(
    scheme: str,
    terms,
    v: FloatArray,
    q: FloatArray,
    r_d: FloatArray,
    rd_d: FloatArray,
    rdd_d: FloatArray,
    e_int: FloatArray,
    omega: FloatArray,
    gains: Gains,
    bounds: JointBounds,
    tau_lower: FloatArray,
    tau_upper: FloatArray,
) -> tuple[QP10, Instant]:
    """QP of scheme ``"scheme10"`` (integral feedback) or ``"scheme22"`` (PD only).

    ``terms`` is a :class:`robot_model.ModelTerms` at (q, v); ``e_int`` is ∫₀ᵗ e dt [m·s]
    (ignored by (22)); ``omega`` the disturbance added into b0 [m/s²] (zeros if it acts on the
    robot instead).
    """
    e, edot = task_errors(terms.r, terms.J, v, r_d, rd_d)
    if scheme == "scheme10":
        b0 = b0_integral(
            rdd_d, terms.Jdot_v, e, edot, e_int, omega, gains.alpha, gains.beta, gains.gamma
        )
    elif scheme == "scheme22":
        b0 = b0_pd(rdd_d, terms.Jdot_v, e, edot, omega, gains.delta1, gains.delta2)
    else:  # pragma: no cover - validated by the config
        raise ValueError(f"build_qp: unknown scheme {scheme!r}")
    b1, b2 = torque_rows(terms.h, tau_lower, tau_upper)
    lo, hi, adjusted = acceleration_box(bounds, q, v)
    return QP10(terms.J, b0, terms.M, b1, b2, lo, hi), Instant(e, edot, terms.h, adjusted)
