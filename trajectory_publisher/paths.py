"""Desired task-space paths r_d(t) with their first and second time derivatives.

Every path maps a time t [s] to a :class:`PathSample` holding the desired tip position
r_d [m], velocity ṙ_d [m/s] and acceleration r̈_d [m/s²] in the robot's base frame, which is
what the acceleration-level scheme (10) needs per control instant. ``path(t)`` evaluates one
instant; ``path.sample(ts)`` evaluates many at once and returns three ``(N, dim)`` arrays.
``path(t)`` is computed by the same code as ``path.sample([t])``, so a node that evaluates one
instant at a time and an in-process simulator that evaluates a whole time grid agree exactly.

The paper's paths (derivatives hand-derived, no numerical differentiation):

* :class:`Butterfly`, eq. (20), 3-D, PUMA 560 experiments.
* :class:`Triangle`, eq. (21), 3-D, PUMA 560 experiments.
* :class:`Circle`, eq. (23), 2-D, planar 4-DOF arm.

Each takes ``center`` (the constant offset [m], default the paper's), ``scale`` (dimensionless
factor on the shape around the centre, default 1) and ``time_scale`` (dimensionless factor on
time, t → time_scale·t, default 1; 2 runs the path twice as fast).

User paths:

* :class:`CallablePath` wraps Python callables ``r(t)``, and optionally ``rd(t)``, ``rdd(t)``.
  Missing derivatives are taken by *central differences* with step h (``step``, default
  1e-4 s): ṙ ≈ (r(t+h) − r(t−h)) / 2h, r̈ ≈ (r(t+h) − 2r(t) + r(t−h)) / h² (or the central
  difference of ``rd`` when ``rd`` is given). The truncation error is about h²/6·|r⃛| for the
  velocity and h²/12·|r⁗| for the acceleration; round-off adds about 1e-16·|r|/h² to the
  latter (≈ 1e-8 m/s² for |r| ≈ 1 m at the default step). Complex-step differentiation is not
  used because it needs callables that accept complex arguments.
* :class:`SampledPath` interpolates knots ``(times, points)`` with a C² cubic spline
  (``scipy.interpolate.CubicSpline``, ``bc_type="clamped"`` by default: zero velocity at both
  ends). Before the first knot it holds the first point and after the last knot it holds the
  last point, with zero velocity and zero acceleration in both cases.

Example::

    import numpy as np
    from trajectory_publisher.paths import CallablePath, SampledPath, make_path

    butterfly = make_path("butterfly")
    s = butterfly(1.0)                      # s.r, s.rd, s.rdd, each shape (3,)

    line = CallablePath(lambda t: [0.4 + 0.01 * t, 0.0, 0.6], dim=3)
    r, rd, rdd = line.sample(np.linspace(0.0, 10.0, 1001))   # each shape (1001, 3)

    knots = SampledPath([0.0, 1.0, 2.0], [[0.5, 0.3], [0.55, 0.35], [0.6, 0.3]])
    from_csv = make_path("sampled", file="waypoints.csv")      # columns t,x,y[,z]

:func:`make_path` builds any of them by name (``PATHS``); invalid input raises
:class:`PathError`.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

__all__ = [
    "path_from_params",
    "PATHS",
    "Butterfly",
    "CallablePath",
    "Circle",
    "Path",
    "PathError",
    "PathSample",
    "SampledPath",
    "Triangle",
    "load_path_csv",
    "make_path",
]

FloatArray = npt.NDArray[np.float64]
SampleArrays = tuple[FloatArray, FloatArray, FloatArray]

PATHS: tuple[str, ...] = ("butterfly", "triangle", "circle", "sampled")
"""Names accepted by :func:`make_path`."""


class PathError(ValueError):
    """Invalid path definition or evaluation input."""


@dataclass(frozen=True)
class PathSample:
    """Desired tip state at one instant.

    Attributes:
        r: Position [m], shape (dim,).
        rd: Velocity [m/s], shape (dim,).
        rdd: Acceleration [m/s²], shape (dim,).
    """

    r: FloatArray
    rd: FloatArray
    rdd: FloatArray


def _as_times(ts: npt.ArrayLike) -> FloatArray:
    """Validate times [s] as a finite 1-D float array."""
    arr = np.asarray(ts, dtype=np.float64)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        msg = f"times must be a scalar or a 1-D array, got shape {arr.shape}"
        raise PathError(msg)
    if not np.all(np.isfinite(arr)):
        msg = "times must be finite (got NaN or inf)"
        raise PathError(msg)
    return arr


def _as_vector(value: npt.ArrayLike, dim: int, what: str) -> FloatArray:
    """Validate a finite vector of length ``dim``."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (dim,):
        msg = f"{what} must have shape ({dim},), got {arr.shape}"
        raise PathError(msg)
    if not np.all(np.isfinite(arr)):
        msg = f"{what} must be finite, got {arr.tolist()}"
        raise PathError(msg)
    return arr


def _as_finite_scalar(value: float, what: str, *, positive: bool = False) -> float:
    """Validate a finite (optionally strictly positive) scalar."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        msg = f"{what} must be a number, got {value!r}"
        raise PathError(msg) from exc
    if not math.isfinite(x):
        msg = f"{what} must be finite, got {x}"
        raise PathError(msg)
    if positive and x <= 0.0:
        msg = f"{what} must be > 0, got {x}"
        raise PathError(msg)
    return x


class Path(abc.ABC):
    """A desired task-space path r_d(t) with analytic or interpolated derivatives.

    Subclasses implement :meth:`_evaluate` on a validated 1-D time array; evaluation of one
    instant goes through the same code, so ``path(t)`` equals row 0 of ``path.sample([t])``
    bit for bit.

    Attributes:
        dim: Task-space dimension m (2 for planar paths, 3 for spatial ones).
        name: Short name of the path (the :func:`make_path` key for built-in paths).
    """

    dim: int
    name: str

    def __call__(self, t: float) -> PathSample:
        """Evaluate the path at time ``t`` [s].

        Returns:
            The desired position [m], velocity [m/s] and acceleration [m/s²], each (dim,).
        """
        r, rd, rdd = self.sample(np.array([t], dtype=np.float64))
        return PathSample(r=r[0], rd=rd[0], rdd=rdd[0])

    def sample(self, ts: npt.ArrayLike) -> SampleArrays:
        """Evaluate the path at the times ``ts`` [s], shape (N,).

        Returns:
            ``(r, rd, rdd)``: positions [m], velocities [m/s] and accelerations [m/s²],
            each of shape (N, dim).
        """
        return self._evaluate(_as_times(ts))

    @abc.abstractmethod
    def _evaluate(self, ts: FloatArray) -> SampleArrays:
        """Evaluate on validated finite times (N,); return three (N, dim) arrays."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, dim={self.dim})"


class _AnalyticPath(Path):
    """Shared parameters of the paper's paths: r(t) = center + scale·s(k·t).

    ``s`` is the shape around the centre (in the paper's units, [m]); with u = k·t the
    derivatives are ṙ = scale·k·s'(u) and r̈ = scale·k²·s''(u).
    """

    _DEFAULT_CENTER: tuple[float, ...] = ()

    def __init__(
        self,
        center: Sequence[float] | FloatArray | None = None,
        scale: float = 1.0,
        time_scale: float = 1.0,
    ) -> None:
        """Set the path's geometry.

        Args:
            center: Constant offset [m], shape (dim,); the paper's value when omitted.
            scale: Dimensionless factor on the shape about the centre (> 0).
            time_scale: Dimensionless factor k on time, t → k·t (> 0).
        """
        self.dim = len(self._DEFAULT_CENTER)
        default = np.array(self._DEFAULT_CENTER, dtype=np.float64)
        self.center: FloatArray = (
            default if center is None else _as_vector(center, self.dim, f"{self.name} center")
        )
        self.scale = _as_finite_scalar(scale, f"{self.name} scale", positive=True)
        self.time_scale = _as_finite_scalar(time_scale, f"{self.name} time_scale", positive=True)

    @abc.abstractmethod
    def _shape(self, u: FloatArray) -> SampleArrays:
        """Shape s(u) about the centre and its derivatives s'(u), s''(u) w.r.t. u, (N, dim)."""

    def _evaluate(self, ts: FloatArray) -> SampleArrays:
        k = self.time_scale
        s, ds, dds = self._shape(k * ts)
        r = self.center + self.scale * s
        rd = (self.scale * k) * ds
        rdd = (self.scale * k * k) * dds
        return r, rd, rdd

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(center={self.center.tolist()}, scale={self.scale}, "
            f"time_scale={self.time_scale})"
        )


class Butterfly(_AnalyticPath):
    """Butterfly path, eq. (20) of the paper (3-D, period 4π s).

    With a = cos 0.5t, f(t) = e^a − 2 cos 2t:
    r = [0.05 sin(0.5t)·f + 0.4521, 0.05 cos(0.5t)·f − 0.3, 0.6318] [m].
    """

    name = "butterfly"
    _DEFAULT_CENTER = (0.4521, -0.3, 0.6318)
    AMPLITUDE = 0.05
    """Shape amplitude [m] of eq. (20)."""

    def _shape(self, u: FloatArray) -> SampleArrays:
        sh = np.sin(0.5 * u)
        ch = np.cos(0.5 * u)
        ea = np.exp(ch)
        f = ea - 2.0 * np.cos(2.0 * u)
        # f' = −0.5 sin(u/2) e^a + 4 sin 2u;  f'' = 0.25 (sin²(u/2) − cos(u/2)) e^a + 8 cos 2u
        df = -0.5 * sh * ea + 4.0 * np.sin(2.0 * u)
        ddf = 0.25 * (sh * sh - ch) * ea + 8.0 * np.cos(2.0 * u)
        a = self.AMPLITUDE
        zeros = np.zeros_like(u)
        s = np.stack([a * sh * f, a * ch * f, zeros], axis=1)
        ds = np.stack([a * (0.5 * ch * f + sh * df), a * (-0.5 * sh * f + ch * df), zeros], axis=1)
        dds = np.stack(
            [
                a * (-0.25 * sh * f + ch * df + sh * ddf),
                a * (-0.25 * ch * f - sh * df + ch * ddf),
                zeros,
            ],
            axis=1,
        )
        return s, ds, dds


class Triangle(_AnalyticPath):
    """Triangle path, eq. (21) of the paper (3-D, period 10 s).

    With ρ = 2πt/10:
    r = [0.075 sin ρ − 0.0325 cos 2ρ + 0.48, 0.075 cos ρ − 0.0325 sin 2ρ − 0.10, 0.6] [m].
    """

    name = "triangle"
    _DEFAULT_CENTER = (0.48, -0.10, 0.6)
    PERIOD = 10.0
    """Period [s] of eq. (21) at time_scale 1."""

    def _shape(self, u: FloatArray) -> SampleArrays:
        w = 2.0 * math.pi / self.PERIOD
        rho = w * u
        s1, c1 = np.sin(rho), np.cos(rho)
        s2, c2 = np.sin(2.0 * rho), np.cos(2.0 * rho)
        zeros = np.zeros_like(u)
        s = np.stack([0.075 * s1 - 0.0325 * c2, 0.075 * c1 - 0.0325 * s2, zeros], axis=1)
        ds = w * np.stack([0.075 * c1 + 0.065 * s2, -0.075 * s1 - 0.065 * c2, zeros], axis=1)
        dds = (w * w) * np.stack([-0.075 * s1 + 0.13 * c2, -0.075 * c1 + 0.13 * s2, zeros], axis=1)
        return s, ds, dds


class Circle(_AnalyticPath):
    """Circle path, eq. (23) of the paper (2-D, radius 0.1 m, period 4π s).

    r = [0.5 + 0.1 cos 0.5t, 0.3 + 0.1 sin 0.5t] [m].
    """

    name = "circle"
    _DEFAULT_CENTER = (0.5, 0.3)
    RADIUS = 0.1
    """Radius [m] of eq. (23) at scale 1."""
    RATE = 0.5
    """Angular rate [rad/s] of eq. (23) at time_scale 1."""

    def _shape(self, u: FloatArray) -> SampleArrays:
        w = self.RATE
        c, s = np.cos(w * u), np.sin(w * u)
        rad = self.RADIUS
        pos = rad * np.stack([c, s], axis=1)
        vel = (rad * w) * np.stack([-s, c], axis=1)
        acc = (rad * w * w) * np.stack([-c, -s], axis=1)
        return pos, vel, acc


VectorFn = Callable[[float], npt.ArrayLike]


class CallablePath(Path):
    """A path given by Python callables of time t [s].

    ``r(t)`` returns the position [m], ``rd(t)`` the velocity [m/s], ``rdd(t)`` the
    acceleration [m/s²], each array-like of shape (dim,). Missing derivatives are taken by
    central differences with step ``step`` [s] (see the module docstring for the error).
    The callables are called once per time (a Python loop), unlike the analytic paths.
    """

    def __init__(
        self,
        r: VectorFn,
        rd: VectorFn | None = None,
        rdd: VectorFn | None = None,
        *,
        dim: int | None = None,
        step: float = 1e-4,
        name: str = "callable",
    ) -> None:
        """Wrap the callables.

        Args:
            r: Position r(t) [m].
            rd: Velocity ṙ(t) [m/s]; central differences of ``r`` when omitted.
            rdd: Acceleration r̈(t) [m/s²]; central differences of ``rd`` (or second
                differences of ``r``) when omitted.
            dim: Task-space dimension; inferred from ``r(0.0)`` when omitted.
            step: Finite-difference step h [s] (> 0).
            name: Name shown in logs.
        """
        for label, fn in (("r", r), ("rd", rd), ("rdd", rdd)):
            if fn is not None and not callable(fn):
                msg = f"CallablePath: {label} must be callable, got {type(fn).__name__}"
                raise PathError(msg)
        self._r = r
        self._rd = rd
        self._rdd = rdd
        self.step = _as_finite_scalar(step, "CallablePath step", positive=True)
        self.name = name
        if dim is None:
            probe = np.asarray(r(0.0), dtype=np.float64)
            if probe.ndim != 1 or probe.size == 0:
                msg = f"CallablePath: r(0.0) must return a 1-D vector, got shape {probe.shape}"
                raise PathError(msg)
            dim = int(probe.size)
        if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
            msg = f"CallablePath: dim must be a positive integer, got {dim!r}"
            raise PathError(msg)
        self.dim = int(dim)

    def _call(self, fn: VectorFn, t: float, label: str) -> FloatArray:
        try:
            value = np.asarray(fn(t), dtype=np.float64)
        except (TypeError, ValueError) as exc:
            msg = f"CallablePath {self.name!r}: {label}({t}) did not return numbers: {exc}"
            raise PathError(msg) from exc
        if value.shape != (self.dim,):
            msg = (
                f"CallablePath {self.name!r}: {label}({t}) returned shape {value.shape}, "
                f"expected ({self.dim},)"
            )
            raise PathError(msg)
        if not np.all(np.isfinite(value)):
            msg = f"CallablePath {self.name!r}: {label}({t}) is not finite: {value.tolist()}"
            raise PathError(msg)
        return value

    def _evaluate(self, ts: FloatArray) -> SampleArrays:
        n = ts.shape[0]
        r = np.empty((n, self.dim))
        rd = np.empty((n, self.dim))
        rdd = np.empty((n, self.dim))
        h = self.step
        for i, t in enumerate(ts.tolist()):
            r[i] = self._call(self._r, t, "r")
            if self._rd is not None:
                rd[i] = self._call(self._rd, t, "rd")
                if self._rdd is not None:
                    rdd[i] = self._call(self._rdd, t, "rdd")
                else:
                    rd_plus = self._call(self._rd, t + h, "rd")
                    rd_minus = self._call(self._rd, t - h, "rd")
                    rdd[i] = (rd_plus - rd_minus) / (2.0 * h)
                continue
            r_plus = self._call(self._r, t + h, "r")
            r_minus = self._call(self._r, t - h, "r")
            rd[i] = (r_plus - r_minus) / (2.0 * h)
            if self._rdd is not None:
                rdd[i] = self._call(self._rdd, t, "rdd")
            else:
                rdd[i] = (r_plus - 2.0 * r[i] + r_minus) / (h * h)
        return r, rd, rdd


class SampledPath(Path):
    """A path through knots (t_k, p_k) by a C² cubic spline.

    Between the first and last knot the path is ``CubicSpline(times, points, bc_type)``
    with its analytic first and second derivatives; it passes through every knot. Before
    the first knot it holds ``points[0]`` and after the last knot it holds ``points[-1]``,
    both with zero velocity and zero acceleration. With the default ``bc_type="clamped"``
    the spline's end velocities are zero, so the velocity is continuous across the holds
    (the acceleration generally jumps there).
    """

    def __init__(
        self,
        times: npt.ArrayLike,
        points: npt.ArrayLike,
        *,
        bc_type: str = "clamped",
        name: str = "sampled",
    ) -> None:
        """Build the spline.

        Args:
            times: Knot times [s], shape (N,), N ≥ 2, strictly increasing, finite.
            points: Knot positions [m], shape (N, dim), finite.
            bc_type: Spline end condition: "clamped" (zero end velocity), "natural"
                (zero end acceleration) or "not-a-knot".
            name: Name shown in logs.
        """
        t = np.asarray(times, dtype=np.float64)
        p = np.asarray(points, dtype=np.float64)
        if t.ndim != 1 or t.shape[0] < 2:
            msg = f"SampledPath: times must be 1-D with at least 2 entries, got shape {t.shape}"
            raise PathError(msg)
        if p.ndim == 1 and p.shape[0] == t.shape[0]:
            p = p.reshape(-1, 1)
        if p.ndim != 2 or p.shape[0] != t.shape[0] or p.shape[1] < 1:
            msg = (
                f"SampledPath: points must have shape (N, dim) with N = len(times) = "
                f"{t.shape[0]}, got {p.shape}"
            )
            raise PathError(msg)
        if not np.all(np.isfinite(t)):
            msg = "SampledPath: times contain NaN or inf"
            raise PathError(msg)
        if not np.all(np.isfinite(p)):
            bad = np.flatnonzero(~np.all(np.isfinite(p), axis=1))
            msg = f"SampledPath: points contain NaN or inf at rows {bad.tolist()}"
            raise PathError(msg)
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            k = int(np.flatnonzero(steps <= 0.0)[0])
            msg = (
                f"SampledPath: times must be strictly increasing; times[{k}] = {t[k]} is "
                f"followed by times[{k + 1}] = {t[k + 1]}"
            )
            raise PathError(msg)
        if bc_type not in ("clamped", "natural", "not-a-knot"):
            msg = (
                f"SampledPath: bc_type must be 'clamped', 'natural' or 'not-a-knot', "
                f"got {bc_type!r}"
            )
            raise PathError(msg)
        self.name = name
        self.dim = int(p.shape[1])
        self.times: FloatArray = t.copy()
        self.points: FloatArray = p.copy()
        self.bc_type = bc_type
        self._spline = CubicSpline(t, p, axis=0, bc_type=bc_type)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    @property
    def t_start(self) -> float:
        """Time of the first knot [s]."""
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        """Time of the last knot [s]; the path holds its last point after it."""
        return float(self.times[-1])

    def _evaluate(self, ts: FloatArray) -> SampleArrays:
        n = ts.shape[0]
        r = np.empty((n, self.dim))
        rd = np.zeros((n, self.dim))
        rdd = np.zeros((n, self.dim))
        before = ts < self.times[0]
        after = ts > self.times[-1]
        inside = ~(before | after)
        r[before] = self.points[0]
        r[after] = self.points[-1]
        if np.any(inside):
            ti = ts[inside]
            r[inside] = self._spline(ti)
            rd[inside] = self._d1(ti)
            rdd[inside] = self._d2(ti)
        return r, rd, rdd


def load_path_csv(file: str | FilePath) -> tuple[FloatArray, FloatArray]:
    """Read knots from a CSV file with columns ``t,x,y`` or ``t,x,y,z``.

    A header line (``t,x,y[,z]``) is optional; lines starting with ``#`` are ignored.
    Times are in [s], positions in [m].

    Returns:
        ``(times (N,), points (N, dim))`` with dim 2 or 3.
    """
    path = FilePath(file)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        msg = f"cannot read path file {str(path)!r}: {exc}"
        raise PathError(msg) from exc
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    if not lines:
        msg = f"path file {str(path)!r} is empty"
        raise PathError(msg)
    first = [c.strip().lower() for c in lines[0].split(",")]
    if first in (["t", "x", "y"], ["t", "x", "y", "z"]):
        lines = lines[1:]
        n_cols = len(first)
    else:
        n_cols = len(first)
    if n_cols not in (3, 4):
        msg = (
            f"path file {str(path)!r}: expected columns t,x,y or t,x,y,z, "
            f"got {n_cols} columns in {lines[0]!r}"
        )
        raise PathError(msg)
    rows: list[list[float]] = []
    for number, line in enumerate(lines, start=1):
        cells = line.split(",")
        if len(cells) != n_cols:
            msg = (
                f"path file {str(path)!r}: data row {number} has {len(cells)} columns, "
                f"expected {n_cols}"
            )
            raise PathError(msg)
        try:
            rows.append([float(c) for c in cells])
        except ValueError as exc:
            msg = f"path file {str(path)!r}: data row {number} is not numeric: {line!r}"
            raise PathError(msg) from exc
    data = np.array(rows, dtype=np.float64).reshape(-1, n_cols)
    return data[:, 0].copy(), data[:, 1:].copy()


_ANALYTIC: dict[str, type[_AnalyticPath]] = {
    "butterfly": Butterfly,
    "triangle": Triangle,
    "circle": Circle,
}


def make_path(name: str, **params: Any) -> Path:
    """Build a path by name.

    Args:
        name: One of :data:`PATHS`.
        **params: For "butterfly", "triangle", "circle": ``center``, ``scale``,
            ``time_scale`` (see :class:`Butterfly`). For "sampled": either ``times`` and
            ``points`` or ``file`` (CSV, see :func:`load_path_csv`), and optionally
            ``bc_type``.

    Raises:
        PathError: Unknown name, unknown or invalid parameters.
    """
    key = name.strip().lower() if isinstance(name, str) else name
    if key in _ANALYTIC:
        cls = _ANALYTIC[key]
        allowed = {"center", "scale", "time_scale"}
        unknown = sorted(set(params) - allowed)
        if unknown:
            msg = f"path {key!r}: unknown parameters {unknown}; allowed: {sorted(allowed)}"
            raise PathError(msg)
        return cls(**params)
    if key == "sampled":
        allowed = {"times", "points", "file", "bc_type"}
        unknown = sorted(set(params) - allowed)
        if unknown:
            msg = f"path 'sampled': unknown parameters {unknown}; allowed: {sorted(allowed)}"
            raise PathError(msg)
        bc_type = params.get("bc_type", "clamped")
        has_file = params.get("file") is not None
        has_knots = params.get("times") is not None or params.get("points") is not None
        if has_file == has_knots:
            msg = "path 'sampled': give either 'file' or both 'times' and 'points'"
            raise PathError(msg)
        if has_file:
            times, points = load_path_csv(params["file"])
        else:
            if params.get("times") is None or params.get("points") is None:
                msg = "path 'sampled': both 'times' and 'points' are required"
                raise PathError(msg)
            times, points = params["times"], params["points"]
        return SampledPath(times, points, bc_type=bc_type)
    msg = f"unknown path {name!r}; known paths: {', '.join(PATHS)}"
    raise PathError(msg)


def path_from_params(params: dict[str, Any], base_dir: str | FilePath | None = None) -> Path:
    """A path from node/scenario parameters: ``path`` (a :data:`PATHS` name), ``path_file``
    (CSV of a sampled path, relative to ``base_dir``), ``path_time_scale``."""
    name = str(params.get("path", "butterfly"))
    kw: dict[str, Any] = {}
    if name == "sampled":
        f = params.get("path_file")
        if f and base_dir is not None and not FilePath(f).is_absolute():
            f = FilePath(base_dir) / f
        kw["file"] = f
    elif params.get("path_time_scale") is not None:
        kw["time_scale"] = float(params["path_time_scale"])
    return make_path(name, **kw)
