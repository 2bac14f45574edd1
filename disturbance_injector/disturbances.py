"""External disturbance ω(t) in the task space, as in the paper's robustness experiments.

ω enters the acceleration-level task equation, so it has the units of a task acceleration,
[m/s²], one component per task coordinate (dim = m: 3 for the PUMA 560 paths, 2 for the
planar arm). Every disturbance is a pure function of time: ``d(t)`` depends on nothing but
``t`` and the construction parameters, so a ROS node and an in-process simulator that pass
the same float ``t`` get the same ω bit for bit. ``d(t)`` is computed by the same code as row 0
of ``d.sample([t])``.

Kinds (:data:`DISTURBANCES`) and the paper's defaults; with τ = t − start_time:

=============  ==========================================  ==================================
kind           ω(τ) per component i                        defaults (3-D; planar: first two)
=============  ==========================================  ==================================
none           0                                           —
constant       a_i                                         a = 1
random         U(low, high), piecewise constant per        low = 0, high = 1, period = 1e-3 s,
               ``period``, drawn from                      seed = 0
               ``np.random.default_rng([seed, k])``
sine           a_i sin(f_i τ + φ_i)                        a = 0.01, f = [2, 0.5, 1] rad/s,
                                                           φ = [0, π/2, 0] rad
                                                           (i.e. [sin 2τ, cos 0.5τ, sin τ])
exponential    a_i exp(−r_i τ)                             a = [0.35, 0.15, 0.1],
                                                           r = [0.5, 0.8, 1] 1/s
linear         r_i τ                                       r = [0.03, 0.02, 0.01] m/s³
=============  ==========================================  ==================================

``start_time`` [s] (default 0): ω = 0 for t < start_time, and the formula is evaluated at
τ = t − start_time from then on (a disturbance switched on at start_time).

Random: the period index is k = floor(τ / period + 1e-6); the 1e-6 (a millionth of a period)
keeps a time meant to be on a period boundary, such as 3 × 0.001, in period 3 despite
round-off. Each period's value is drawn from a generator seeded with ``[seed, k]``, so any t
is reproducible without state and without replaying earlier periods.

Vector parameters (``amplitude``, ``frequency``, ``phase``, ``rate``) accept a scalar (the same
for every component) or a sequence of length dim. The paper's per-component defaults exist for
dim 2 and 3; for other dims pass every vector parameter of the kind explicitly.

Example::

    from disturbance_injector.disturbances import make_disturbance

    w = make_disturbance("linear", 3)
    w(2.0)                                  # array([0.06, 0.04, 0.02])
    noise = make_disturbance("random", 2, seed=7, start_time=1.0)
    noise.sample(np.linspace(0.0, 5.0, 5001))   # shape (5001, 2)
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "DISTURBANCES",
    "ConstantDisturbance",
    "Disturbance",
    "DisturbanceError",
    "ExponentialDisturbance",
    "LinearDisturbance",
    "NoDisturbance",
    "RandomDisturbance",
    "SineDisturbance",
    "disturbance_from_params",
    "make_disturbance",
]

FloatArray = npt.NDArray[np.float64]

DISTURBANCES: tuple[str, ...] = ("none", "constant", "random", "sine", "exponential", "linear")
"""Kinds accepted by :func:`make_disturbance`."""

_PAPER_DIMS = (2, 3)
_PERIOD_SNAP = 1e-6


class DisturbanceError(ValueError):
    """Invalid disturbance definition or evaluation input."""


def _check_dim(dim: int) -> int:
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        msg = f"disturbance dim must be a positive integer, got {dim!r}"
        raise DisturbanceError(msg)
    return int(dim)


def _finite_scalar(value: Any, what: str, *, positive: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        msg = f"{what} must be a number, got {value!r}"
        raise DisturbanceError(msg) from exc
    if not math.isfinite(x):
        msg = f"{what} must be finite, got {x}"
        raise DisturbanceError(msg)
    if positive and x <= 0.0:
        msg = f"{what} must be > 0, got {x}"
        raise DisturbanceError(msg)
    return x


def _vector(
    value: Any,
    dim: int,
    what: str,
    default3: Sequence[float] | None,
    kind: str,
) -> FloatArray:
    """A finite per-component parameter of length ``dim``.

    ``None`` selects the paper's default (its first ``dim`` components, dim ∈ {2, 3});
    a scalar is broadcast to every component.
    """
    if value is None:
        if default3 is None:
            msg = f"{kind}: {what} is required"
            raise DisturbanceError(msg)
        if dim not in _PAPER_DIMS:
            msg = (
                f"{kind}: the paper's default {what} exists only for dim 2 or 3, got dim {dim}; "
                f"pass {what} as a scalar or a list of length {dim}"
            )
            raise DisturbanceError(msg)
        return np.array(default3[:dim], dtype=np.float64)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        msg = f"{kind}: {what} must be numbers, got {value!r}"
        raise DisturbanceError(msg) from exc
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,):
        msg = f"{kind}: {what} must be a scalar or have length dim = {dim}, got shape {arr.shape}"
        raise DisturbanceError(msg)
    if not np.all(np.isfinite(arr)):
        msg = f"{kind}: {what} must be finite, got {arr.tolist()}"
        raise DisturbanceError(msg)
    return arr


def _as_times(ts: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(ts, dtype=np.float64)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        msg = f"times must be a scalar or a 1-D array, got shape {arr.shape}"
        raise DisturbanceError(msg)
    if not np.all(np.isfinite(arr)):
        msg = "times must be finite (got NaN or inf)"
        raise DisturbanceError(msg)
    return arr


class Disturbance(abc.ABC):
    """A task-space disturbance ω(t) [m/s²], a pure function of t.

    Attributes:
        dim: Number of components (task-space dimension m).
        kind: The :func:`make_disturbance` key.
        start_time: Switch-on time [s]; ω = 0 before it, the formula uses t − start_time.
    """

    kind: str = ""

    def __init__(self, dim: int, *, start_time: float = 0.0) -> None:
        self.dim = _check_dim(dim)
        self.start_time = _finite_scalar(start_time, f"{self.kind}: start_time")

    def _vec(self, value: Any, what: str, default3: Sequence[float] | None = None) -> FloatArray:
        """A per-component parameter of this disturbance (see :func:`_vector`)."""
        return _vector(value, self.dim, what, default3, self.kind)

    def __call__(self, t: float) -> FloatArray:
        """ω at time ``t`` [s], shape (dim,) [m/s²]."""
        row: FloatArray = self.sample(np.array([t], dtype=np.float64))[0]
        return row

    def sample(self, ts: npt.ArrayLike) -> FloatArray:
        """ω at the times ``ts`` [s], shape (N,); returns (N, dim) [m/s²]."""
        t = _as_times(ts)
        out = np.zeros((t.shape[0], self.dim))
        active = t >= self.start_time
        if np.any(active):
            out[active] = self._formula(t[active] - self.start_time)
        return out

    @abc.abstractmethod
    def _formula(self, tau: FloatArray) -> FloatArray:
        """ω at the times since switch-on τ ≥ 0 [s], (N,) → (N, dim)."""

    def params(self) -> dict[str, Any]:
        """The construction parameters (JSON-friendly), for logs and run metadata."""
        return {"start_time": self.start_time}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"{type(self).__name__}(dim={self.dim}, {args})"


class NoDisturbance(Disturbance):
    """ω = 0."""

    kind = "none"

    def _formula(self, tau: FloatArray) -> FloatArray:
        return np.zeros((tau.shape[0], self.dim))


class ConstantDisturbance(Disturbance):
    """ω_i = a_i [m/s²] (paper: a = 1 per component, Figures 3(a), 6(a))."""

    kind = "constant"

    def __init__(self, dim: int, *, amplitude: Any = 1.0, start_time: float = 0.0) -> None:
        """Args: amplitude a [m/s²], scalar or (dim,); start_time [s]."""
        super().__init__(dim, start_time=start_time)
        self.amplitude = self._vec(amplitude, "amplitude")

    def _formula(self, tau: FloatArray) -> FloatArray:
        return np.broadcast_to(self.amplitude, (tau.shape[0], self.dim)).copy()

    def params(self) -> dict[str, Any]:
        return {"amplitude": self.amplitude.tolist(), **super().params()}


class RandomDisturbance(Disturbance):
    """Uniform random ω ∈ [low, high) per component, piecewise constant per period.

    Paper: "rand ∈ (0, 1)" (Figures 3(b), 6(b)). The value for period
    k = floor(τ / period + 1e-6) is ``np.random.default_rng([seed, k]).uniform(low, high, dim)``.
    """

    kind = "random"

    def __init__(
        self,
        dim: int,
        *,
        seed: int = 0,
        period: float = 1e-3,
        low: Any = 0.0,
        high: Any = 1.0,
        start_time: float = 0.0,
    ) -> None:
        """Args: seed (int ≥ 0); period [s] (> 0); low, high [m/s²], scalar or (dim,),
        low < high; start_time [s]."""
        super().__init__(dim, start_time=start_time)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            msg = f"random: seed must be a non-negative integer, got {seed!r}"
            raise DisturbanceError(msg)
        self.seed = int(seed)
        self.period = _finite_scalar(period, "random: period", positive=True)
        self.low = self._vec(low, "low")
        self.high = self._vec(high, "high")
        if np.any(self.low >= self.high):
            msg = (
                f"random: need low < high per component, got low={self.low.tolist()}, "
                f"high={self.high.tolist()}"
            )
            raise DisturbanceError(msg)

    def period_index(self, tau: FloatArray) -> npt.NDArray[np.int64]:
        """Period index k ≥ 0 of times since switch-on τ [s]."""
        return np.floor(tau / self.period + _PERIOD_SNAP).astype(np.int64)

    def _draw(self, k: int) -> FloatArray:
        rng = np.random.default_rng([self.seed, k])
        return self.low + (self.high - self.low) * rng.random(self.dim)

    def _formula(self, tau: FloatArray) -> FloatArray:
        ks = self.period_index(tau)
        unique, inverse = np.unique(ks, return_inverse=True)
        values = np.empty((unique.shape[0], self.dim))
        for j, k in enumerate(unique.tolist()):
            values[j] = self._draw(k)
        return values[inverse.reshape(-1)]

    def params(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "period": self.period,
            "low": self.low.tolist(),
            "high": self.high.tolist(),
            **super().params(),
        }


class SineDisturbance(Disturbance):
    """ω_i = a_i sin(f_i τ + φ_i) [m/s²].

    Paper (Figures 4, 6(c)): [0.01 sin 2t, 0.01 cos 0.5t, 0.01 sin t], i.e. a = 0.01,
    f = [2, 0.5, 1] rad/s, φ = [0, π/2, 0] rad.
    """

    kind = "sine"
    DEFAULT_AMPLITUDE = (0.01, 0.01, 0.01)
    DEFAULT_FREQUENCY = (2.0, 0.5, 1.0)
    DEFAULT_PHASE = (0.0, math.pi / 2.0, 0.0)

    def __init__(
        self,
        dim: int,
        *,
        amplitude: Any = None,
        frequency: Any = None,
        phase: Any = None,
        start_time: float = 0.0,
    ) -> None:
        """Args: amplitude a [m/s²], frequency f [rad/s], phase φ [rad] (scalars or (dim,),
        the paper's when omitted); start_time [s]."""
        super().__init__(dim, start_time=start_time)
        self.amplitude = self._vec(amplitude, "amplitude", self.DEFAULT_AMPLITUDE)
        self.frequency = self._vec(frequency, "frequency", self.DEFAULT_FREQUENCY)
        self.phase = self._vec(phase, "phase", self.DEFAULT_PHASE)

    def _formula(self, tau: FloatArray) -> FloatArray:
        return self.amplitude * np.sin(tau[:, None] * self.frequency + self.phase)

    def params(self) -> dict[str, Any]:
        return {
            "amplitude": self.amplitude.tolist(),
            "frequency": self.frequency.tolist(),
            "phase": self.phase.tolist(),
            **super().params(),
        }


class ExponentialDisturbance(Disturbance):
    """ω_i = a_i exp(−r_i τ) [m/s²].

    Paper (Figures 4, 6(d)): [0.35 e^(−0.5t), 0.15 e^(−0.8t), 0.1 e^(−t)].
    """

    kind = "exponential"
    DEFAULT_AMPLITUDE = (0.35, 0.15, 0.1)
    DEFAULT_RATE = (0.5, 0.8, 1.0)

    def __init__(
        self,
        dim: int,
        *,
        amplitude: Any = None,
        rate: Any = None,
        start_time: float = 0.0,
    ) -> None:
        """Args: amplitude a [m/s²], decay rate r [1/s] (scalars or (dim,), the paper's
        when omitted); start_time [s]."""
        super().__init__(dim, start_time=start_time)
        self.amplitude = self._vec(amplitude, "amplitude", self.DEFAULT_AMPLITUDE)
        self.rate = self._vec(rate, "rate", self.DEFAULT_RATE)

    def _formula(self, tau: FloatArray) -> FloatArray:
        return self.amplitude * np.exp(-(tau[:, None] * self.rate))

    def params(self) -> dict[str, Any]:
        return {
            "amplitude": self.amplitude.tolist(),
            "rate": self.rate.tolist(),
            **super().params(),
        }


class LinearDisturbance(Disturbance):
    """ω_i = r_i τ [m/s²], r in [m/s³].

    Paper (Figures 4, 6(e)): [0.03t, 0.02t, 0.01t].
    """

    kind = "linear"
    DEFAULT_RATE = (0.03, 0.02, 0.01)

    def __init__(self, dim: int, *, rate: Any = None, start_time: float = 0.0) -> None:
        """Args: rate (slope) r [m/s³], scalar or (dim,), the paper's when omitted;
        start_time [s]."""
        super().__init__(dim, start_time=start_time)
        self.rate = self._vec(rate, "rate", self.DEFAULT_RATE)

    def _formula(self, tau: FloatArray) -> FloatArray:
        return tau[:, None] * self.rate

    def params(self) -> dict[str, Any]:
        return {"rate": self.rate.tolist(), **super().params()}


_KINDS: dict[str, type[Disturbance]] = {
    "none": NoDisturbance,
    "constant": ConstantDisturbance,
    "random": RandomDisturbance,
    "sine": SineDisturbance,
    "exponential": ExponentialDisturbance,
    "linear": LinearDisturbance,
}

_ALLOWED: dict[str, frozenset[str]] = {
    "none": frozenset({"start_time"}),
    "constant": frozenset({"amplitude", "start_time"}),
    "random": frozenset({"seed", "period", "low", "high", "start_time"}),
    "sine": frozenset({"amplitude", "frequency", "phase", "start_time"}),
    "exponential": frozenset({"amplitude", "rate", "start_time"}),
    "linear": frozenset({"rate", "start_time"}),
}


def make_disturbance(kind: str, dim: int, **params: Any) -> Disturbance:
    """Build a disturbance by kind.

    Args:
        kind: One of :data:`DISTURBANCES`.
        dim: Number of components (task-space dimension m). "sine", "exponential" and
            "linear" have per-component paper defaults only for dim ∈ {2, 3}; for another
            dim every vector parameter of the kind must be given. "none", "constant" and
            "random" have scalar defaults and accept any dim ≥ 1.
        **params: Parameters of the kind's class (see the module docstring); ``None``
            values select the defaults.

    Raises:
        DisturbanceError: Unknown kind, unknown parameter, bad dim, wrong length, NaN.
    """
    key = kind.strip().lower() if isinstance(kind, str) else kind
    if key not in _KINDS:
        msg = f"unknown disturbance kind {kind!r}; known kinds: {', '.join(DISTURBANCES)}"
        raise DisturbanceError(msg)
    unknown = sorted(set(params) - _ALLOWED[key])
    if unknown:
        msg = f"disturbance {key!r}: unknown parameters {unknown}; allowed: {sorted(_ALLOWED[key])}"
        raise DisturbanceError(msg)
    dim = _check_dim(dim)
    given = {k: v for k, v in params.items() if v is not None}
    return _KINDS[key](dim, **given)


def disturbance_from_params(params: dict[str, Any], dim: int) -> Disturbance:
    """A disturbance from node/scenario parameters: ``kind`` and the kind's parameters
    (``amplitude``, ``frequency``, ``rate``, ``phase``, ``low``, ``high``: lists, empty = the
    paper's default; ``seed``, ``period`` for random; ``start_time``)."""
    kind = str(params.get("kind", "none"))
    allowed = _ALLOWED.get(kind.strip().lower(), frozenset())
    kw: dict[str, Any] = {}
    for key in (
        "amplitude",
        "frequency",
        "rate",
        "phase",
        "low",
        "high",
        "seed",
        "period",
        "start_time",
    ):
        v = params.get(key)
        if v is None or (isinstance(v, (list, tuple)) and len(v) == 0) or key not in allowed:
            continue
        kw[key] = v
    return make_disturbance(kind, dim, **kw)
