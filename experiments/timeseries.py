"""The record of one closed-loop run: per-control-instant arrays plus run metadata.

A :class:`TimeSeries` holds N rows, one per control instant k at time ``t[k]`` [s]:

=================  =======  ==========  ==================================================
field              shape    dtype       meaning [unit]
=================  =======  ==========  ==================================================
t                  (N,)     float64     time [s]
q, qd              (N, n)   float64     joint position [rad] and velocity [rad/s]
qdd                (N, n)   float64     commanded joint acceleration θ̈ [rad/s²]
tau                (N, n)   float64     commanded joint torque τ [N·m]
r, r_d             (N, m)   float64     actual and desired tip position [m]
omega              (N, m)   float64     task-space disturbance ω [m/s²]
lam1               (N, m)   float64     RNN state λ1 (equality multiplier)
lam2, lam3         (N, n)   float64     RNN states λ2, λ3 (torque-bound multipliers, ≥ 0)
status             (N,)     int8        solver status code of the instant
iterations         (N,)     int32       solver iterations of the instant
residual           (N,)     float64     solver residual of the instant
solve_time_us      (N,)     float64     solver wall time [µs]
qdd_actual         (N, n)   float64     the robot's actual joint acceleration [rad/s²]
=================  =======  ==========  ==================================================

``qdd_actual[k]`` is the plant's *mean* acceleration over the step that starts at ``t[k]``,
(θ̇_{k+1} − θ̇_k)/Δt (not the ABA value at the step's start): what the robot really did with
the command ``qdd[k]``/``tau[k]``. The in-process run stores the plant's value for every row;
a run read back from a bag (or built without it) derives it from consecutive velocities with
:func:`actual_acceleration` — the same numbers, except the last row, which is NaN there (its
next state is not recorded).

``meta`` is a JSON-serialisable dict. Keys the figures and metrics read (all optional):
``scenario``, ``scheme``, ``robot``, ``joint_names`` (list of n str), ``solver`` (dict with
``name``, ``mode``), ``dt`` [s], and ``limits``: a dict with ``position_lower``,
``position_upper`` [rad], ``velocity_lower``, ``velocity_upper`` [rad/s],
``acceleration_lower``, ``acceleration_upper`` [rad/s²], ``torque_lower``, ``torque_upper``
[N·m], each a list of n floats.

:meth:`TimeSeries.save` writes one ``.npz`` file (every field as an array, ``meta`` as a JSON
string); :meth:`TimeSeries.load` reads it back. :class:`TimeSeriesBuilder` preallocates N rows
for a run loop and fills one row per instant, so no list grows during the run.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "FIELDS",
    "FORMAT_VERSION",
    "LIMIT_KEYS",
    "ExperimentError",
    "actual_acceleration",
    "TimeSeries",
    "TimeSeriesBuilder",
    "TimeSeriesError",
]

FloatArray = npt.NDArray[np.float64]

FORMAT_VERSION = 2
"""Version of the .npz layout written by :meth:`TimeSeries.save` (2 added ``qdd_actual``;
version-1 files load with it derived from ``qd``)."""

# field name → (column kind, dtype); kind "" is (N,), "n" is (N, n joints), "m" is (N, m task).
_LAYOUT: dict[str, tuple[str, type[np.generic]]] = {
    "t": ("", np.float64),
    "q": ("n", np.float64),
    "qd": ("n", np.float64),
    "qdd": ("n", np.float64),
    "tau": ("n", np.float64),
    "r": ("m", np.float64),
    "r_d": ("m", np.float64),
    "omega": ("m", np.float64),
    "lam1": ("m", np.float64),
    "lam2": ("n", np.float64),
    "lam3": ("n", np.float64),
    "status": ("", np.int8),
    "iterations": ("", np.int32),
    "residual": ("", np.float64),
    "solve_time_us": ("", np.float64),
    "qdd_actual": ("n", np.float64),
}

FIELDS: tuple[str, ...] = tuple(_LAYOUT)
"""Array fields of a :class:`TimeSeries`, in storage order."""

LIMIT_KEYS: tuple[str, ...] = (
    "position_lower",
    "position_upper",
    "velocity_lower",
    "velocity_upper",
    "acceleration_lower",
    "acceleration_upper",
    "torque_lower",
    "torque_upper",
)
"""Keys of ``meta["limits"]``."""

# Fields a builder row may leave unset, and their fill value; the rest start as NaN so a
# forgotten field shows up in figures and metrics instead of passing as zero.
_ZERO_DEFAULT = frozenset(
    {"omega", "lam1", "lam2", "lam3", "status", "iterations", "solve_time_us"}
)


def actual_acceleration(t: FloatArray, qd: FloatArray, dt: float | None = None) -> FloatArray:
    """(θ̇_{k+1} − θ̇_k)/Δt_k [rad/s²] from velocities ``qd`` [rad/s] (N, n) at times ``t`` [s]
    (N,); the last row is NaN. Δt_k is ``dt`` [s] (the control period, as integer ns) wherever
    the stamps are one period apart (to 1 ns), else the stamps' difference."""
    qd = np.asarray(qd, dtype=np.float64)
    out = np.full(qd.shape, np.nan)
    if qd.ndim != 2 or qd.shape[0] < 2:
        return out
    step = np.diff(np.asarray(t, dtype=np.float64))
    if dt is not None and math.isfinite(dt) and dt > 0:
        period = round(float(dt) * 1e9) / 1e9
        step = np.where(np.abs(step - period) < 1e-9, period, step)
    with np.errstate(divide="ignore", invalid="ignore"):
        out[:-1] = np.diff(qd, axis=0) / step[:, None]
    return out


class ExperimentError(ValueError):
    """Base of the errors raised by the experiments package."""


class TimeSeriesError(ExperimentError):
    """Inconsistent time-series arrays, metadata or file."""


@dataclass
class TimeSeries:
    """Arrays over N control instants of one run (see the module docstring for units)."""

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    tau: FloatArray
    r: FloatArray
    r_d: FloatArray
    omega: FloatArray
    lam1: FloatArray
    lam2: FloatArray
    lam3: FloatArray
    status: npt.NDArray[np.int8]
    iterations: npt.NDArray[np.int32]
    residual: FloatArray
    solve_time_us: FloatArray
    qdd_actual: FloatArray | None = None  # None: derived from qd (see actual_acceleration)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        if self.qdd_actual is None:
            dt = self.meta.get("dt") if isinstance(self.meta, dict) else None
            self.qdd_actual = actual_acceleration(
                t, self.qd, float(dt) if isinstance(dt, (int, float)) else None
            )
        if t.ndim != 1:
            msg = f"TimeSeries: t must be 1-D, got shape {t.shape}"
            raise TimeSeriesError(msg)
        n_rows = t.shape[0]
        q = np.asarray(self.q)
        r = np.asarray(self.r)
        if q.ndim != 2 or r.ndim != 2:
            msg = f"TimeSeries: q and r must be 2-D, got shapes {q.shape} and {r.shape}"
            raise TimeSeriesError(msg)
        widths = {"": None, "n": q.shape[1], "m": r.shape[1]}
        for name, (kind, dtype) in _LAYOUT.items():
            arr = np.asarray(getattr(self, name), dtype=dtype)
            expected = (n_rows,) if kind == "" else (n_rows, widths[kind])
            if arr.shape != expected:
                msg = f"TimeSeries: {name} must have shape {expected}, got {arr.shape}"
                raise TimeSeriesError(msg)
            setattr(self, name, arr)
        if not isinstance(self.meta, dict):
            msg = f"TimeSeries: meta must be a dict, got {type(self.meta).__name__}"
            raise TimeSeriesError(msg)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.q.shape[1])

    @property
    def task_dim(self) -> int:
        """Task-space dimension m (2 planar, 3 spatial)."""
        return int(self.r.shape[1])

    @property
    def e(self) -> FloatArray:
        """Tracking error e = r − r_d [m], shape (N, m)."""
        return self.r - self.r_d

    @property
    def error_norm(self) -> FloatArray:
        """Euclidean tracking error ‖e‖ [m], shape (N,)."""
        norm: FloatArray = np.linalg.norm(self.e, axis=1)
        return norm

    @property
    def joint_names(self) -> list[str]:
        """``meta["joint_names"]``, or ``joint1 … jointn`` when absent or of the wrong length."""
        names = self.meta.get("joint_names")
        if isinstance(names, list) and len(names) == self.n_joints:
            return [str(x) for x in names]
        return [f"joint{i + 1}" for i in range(self.n_joints)]

    def limits(self, quantity: str) -> tuple[FloatArray, FloatArray] | None:
        """Bounds ``(lower, upper)`` of "position", "velocity", "acceleration" or "torque".

        Returns ``None`` when ``meta["limits"]`` does not carry both sides with n entries.
        """
        lim = self.meta.get("limits")
        if not isinstance(lim, dict):
            return None
        lo, hi = lim.get(f"{quantity}_lower"), lim.get(f"{quantity}_upper")
        if lo is None or hi is None:
            return None
        lower = np.asarray(lo, dtype=np.float64).reshape(-1)
        upper = np.asarray(hi, dtype=np.float64).reshape(-1)
        if lower.shape != (self.n_joints,) or upper.shape != (self.n_joints,):
            return None
        return lower, upper

    def save(self, path: str | Path) -> Path:
        """Write the run to one compressed ``.npz`` file (``.npz`` is appended if missing).

        Returns:
            The path written.

        Raises:
            TimeSeriesError: ``meta`` is not JSON-serialisable.
        """
        out = Path(path)
        if out.suffix != ".npz":
            out = out.with_name(out.name + ".npz")
        try:
            meta_json = json.dumps(self.meta, allow_nan=True, sort_keys=True)
        except (TypeError, ValueError) as exc:
            msg = f"TimeSeries.save: meta is not JSON-serialisable: {exc}"
            raise TimeSeriesError(msg) from exc
        arrays = {name: getattr(self, name) for name in FIELDS}
        out.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            out,
            meta=np.array(meta_json),
            format_version=np.array(FORMAT_VERSION, dtype=np.int32),
            **arrays,
        )
        return out

    @classmethod
    def load(cls, path: str | Path) -> TimeSeries:
        """Read a run written by :meth:`save`.

        Raises:
            TimeSeriesError: The file is missing, not an npz, lacks fields or is inconsistent.
        """
        src = Path(path)
        try:
            with np.load(src, allow_pickle=False) as data:
                optional = {"qdd_actual"}  # absent from version-1 files: derived
                missing = [
                    name
                    for name in (*FIELDS, "meta")
                    if name not in data.files and name not in optional
                ]
                if missing:
                    msg = f"TimeSeries.load: {str(src)!r} lacks fields {missing}"
                    raise TimeSeriesError(msg)
                version = int(data["format_version"]) if "format_version" in data.files else 0
                if version > FORMAT_VERSION:
                    msg = (
                        f"TimeSeries.load: {str(src)!r} has format version {version}, "
                        f"this code reads up to {FORMAT_VERSION}"
                    )
                    raise TimeSeriesError(msg)
                arrays = {name: np.array(data[name]) for name in FIELDS if name in data.files}
                meta_json = str(data["meta"])
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
            if isinstance(exc, TimeSeriesError):
                raise
            msg = f"TimeSeries.load: cannot read {str(src)!r}: {exc}"
            raise TimeSeriesError(msg) from exc
        try:
            meta = json.loads(meta_json)
        except json.JSONDecodeError as exc:
            msg = f"TimeSeries.load: meta in {str(src)!r} is not valid JSON: {exc}"
            raise TimeSeriesError(msg) from exc
        return cls(**arrays, meta=meta)


class TimeSeriesBuilder:
    """Preallocated rows for a run loop; fill row k with :meth:`set_row` (checked) or write the
    arrays of :meth:`columns` and :meth:`mark_filled` them (a hot loop), then :meth:`build`.

    Unset entries of a row are NaN for ``q, qd, qdd, tau, r, r_d, residual, qdd_actual`` and
    zero for ``omega, lam1, lam2, lam3, status, iterations, solve_time_us``. Every filled row
    must set ``t``. :meth:`build` keeps rows ``0 … K`` where K is the last filled row, and
    refuses gaps.
    """

    def __init__(
        self,
        n_rows: int,
        n_joints: int,
        task_dim: int,
        meta: dict[str, Any] | None = None,
    ) -> None:
        """Allocate.

        Args:
            n_rows: Capacity N (control instants).
            n_joints: Number of joints n.
            task_dim: Task-space dimension m.
            meta: Run metadata (see the module docstring); copied.
        """
        for label, value in (("n_rows", n_rows), ("n_joints", n_joints), ("task_dim", task_dim)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                msg = f"TimeSeriesBuilder: {label} must be a positive integer, got {value!r}"
                raise TimeSeriesError(msg)
        self.n_rows = int(n_rows)
        self.n_joints = int(n_joints)
        self.task_dim = int(task_dim)
        self.meta: dict[str, Any] = dict(meta) if meta is not None else {}
        widths = {"n": self.n_joints, "m": self.task_dim}
        self._arrays: dict[str, np.ndarray] = {}
        for name, (kind, dtype) in _LAYOUT.items():
            shape = (self.n_rows,) if kind == "" else (self.n_rows, widths[kind])
            fill = 0 if name in _ZERO_DEFAULT else math.nan
            self._arrays[name] = np.full(shape, fill, dtype=dtype)
        self._filled = np.zeros(self.n_rows, dtype=bool)

    def set_row(self, k: int, **values: Any) -> None:
        """Fill row ``k`` with the given fields (names from :data:`FIELDS`).

        Raises:
            TimeSeriesError: ``k`` out of range, unknown field, wrong shape, or ``t`` not set.
        """
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < self.n_rows:
            msg = f"TimeSeriesBuilder.set_row: row {k!r} is outside 0 … {self.n_rows - 1}"
            raise TimeSeriesError(msg)
        unknown = sorted(set(values) - set(FIELDS))
        if unknown:
            msg = f"TimeSeriesBuilder.set_row: unknown fields {unknown}; known: {list(FIELDS)}"
            raise TimeSeriesError(msg)
        if "t" not in values and not self._filled[k]:
            msg = f"TimeSeriesBuilder.set_row: row {k} must set t"
            raise TimeSeriesError(msg)
        for name, value in values.items():
            target = self._arrays[name]
            row_shape = target.shape[1:]
            arr = np.asarray(value, dtype=target.dtype)
            if arr.shape != row_shape:
                msg = (
                    f"TimeSeriesBuilder.set_row: {name} must have shape {row_shape}, "
                    f"got {arr.shape}"
                )
                raise TimeSeriesError(msg)
            target[k] = arr
        self._filled[k] = True

    def columns(self) -> dict[str, np.ndarray]:
        """The preallocated arrays themselves, by field name, for a loop that writes its rows
        in place (``col["q"][k] = q``: no checks, no keyword dict per row); it then declares
        the rows it wrote with :meth:`mark_filled`."""
        return dict(self._arrays)

    def mark_filled(self, stop: int) -> None:
        """Declare rows ``0 … stop − 1`` filled (written through :meth:`columns`)."""
        if isinstance(stop, bool) or not isinstance(stop, (int, np.integer)):
            msg = f"TimeSeriesBuilder.mark_filled: expected a row count, got {stop!r}"
            raise TimeSeriesError(msg)
        if not 0 <= stop <= self.n_rows:
            msg = f"TimeSeriesBuilder.mark_filled: {stop} rows is outside 0 … {self.n_rows}"
            raise TimeSeriesError(msg)
        self._filled[:stop] = True

    @property
    def n_filled(self) -> int:
        """Number of rows up to and including the last filled one."""
        idx = np.flatnonzero(self._filled)
        return int(idx[-1]) + 1 if idx.size else 0

    def build(self) -> TimeSeries:
        """The filled rows as a :class:`TimeSeries` (copies; the builder stays usable).

        Raises:
            TimeSeriesError: Nothing was filled, or a row before the last filled one is empty.
        """
        n = self.n_filled
        if n == 0:
            msg = "TimeSeriesBuilder.build: no row was filled"
            raise TimeSeriesError(msg)
        gaps = np.flatnonzero(~self._filled[:n])
        if gaps.size:
            msg = (
                f"TimeSeriesBuilder.build: rows {gaps[:10].tolist()} are empty before the "
                f"last filled row {n - 1}"
            )
            raise TimeSeriesError(msg)
        arrays = {name: arr[:n].copy() for name, arr in self._arrays.items()}
        return TimeSeries(**arrays, meta=dict(self.meta))


# Guard: the dataclass fields and the storage layout must list the same arrays.
_DATACLASS_FIELDS = tuple(f.name for f in fields(TimeSeries) if f.name != "meta")
if _DATACLASS_FIELDS != FIELDS:  # pragma: no cover - a programming error caught at import
    _msg = f"TimeSeries fields {_DATACLASS_FIELDS} differ from the layout {FIELDS}"
    raise ImportError(_msg)
