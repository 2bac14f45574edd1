"""The metrics of one run (``metrics.json``), computed from a :class:`TimeSeries`.

The same function serves runs made in-process and runs read back from a bag. Keys are a
contract (other tools read them): ``scenario``, ``scheme``, ``duration_s``, ``steps``,
``transient_s``, ``tracking_error_max``, ``tracking_error_rms``, ``tracking_error_final``,
``peak_abs_velocity``, ``peak_abs_acceleration``, ``peak_actual_acceleration``,
``peak_abs_torque``, ``max_violation`` (``position``, ``velocity``, ``acceleration``,
``actual_acceleration``, ``torque``), ``infeasible_steps``, ``solver``
(``name``, ``mode``, ``iterations_median``, ``iterations_max``, ``residual_max``,
``solve_time_us_median``, ``solve_time_us_p99``).

Violations are measured against the hard limits of ``meta["limits"]``: position and velocity
on the robot's state, acceleration and torque on the *commanded* θ̈ and τ, and
``actual_acceleration`` on the robot's actual θ̈ (``TimeSeries.qdd_actual``, its mean
acceleration over each step). ``peak_actual_acceleration`` [rad/s²] is per joint, like
``peak_abs_acceleration``. Both actual-θ̈ metrics are over every step but the last, whose
end state a bag does not hold, so that a run and its bag give the same numbers.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from rnn_controller.qp import Status

from .timeseries import TimeSeries

__all__ = ["compute_metrics", "write_metrics", "METRIC_KEYS"]

METRIC_KEYS = (
    "scenario",
    "scheme",
    "duration_s",
    "steps",
    "transient_s",
    "tracking_error_max",
    "tracking_error_rms",
    "tracking_error_final",
    "peak_abs_velocity",
    "peak_abs_acceleration",
    "peak_actual_acceleration",
    "peak_abs_torque",
    "max_violation",
    "infeasible_steps",
    "solver",
)


def _violation(x: np.ndarray, lo: Any, hi: Any) -> float:
    if lo is None or hi is None or x.size == 0:
        return 0.0
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    v = np.maximum(np.maximum(x - hi, lo - x), 0.0)
    return float(np.nanmax(v)) if np.any(np.isfinite(v)) else 0.0


def compute_metrics(ts: TimeSeries, *, transient: float | None = None) -> dict[str, Any]:
    """Metrics of ``ts``; ``transient`` [s] defaults to ``meta["transient_s"]`` (else 5 s)."""
    meta = ts.meta
    tr = float(meta.get("transient_s", 5.0) if transient is None else transient)
    en = ts.error_norm
    window = ts.t >= tr - 1e-9
    ew = en[window] if np.any(window) else en[-1:]
    lim = meta.get("limits", {}) or {}
    solver = meta.get("solver", {}) or {}
    it = ts.iterations.astype(np.float64)
    res = ts.residual[np.isfinite(ts.residual)]
    st = ts.solve_time_us
    dt = float(meta.get("dt", (ts.t[1] - ts.t[0]) if len(ts) > 1 else 0.0))
    assert ts.qdd_actual is not None  # TimeSeries.__post_init__ derives it when absent
    actual = ts.qdd_actual[:-1]  # the last step's end state is not in a bag
    finite = np.isfinite(actual)
    peak_actual = (
        np.max(np.where(finite, np.abs(actual), 0.0), axis=0)
        if actual.size
        else np.zeros(ts.n_joints)
    )
    return {
        "scenario": meta.get("scenario", ""),
        "scheme": meta.get("scheme", ""),
        "duration_s": float(ts.t[-1] - ts.t[0] + dt) if len(ts) else 0.0,
        "steps": len(ts),
        "transient_s": tr,
        "tracking_error_max": float(np.max(ew)),
        "tracking_error_rms": float(np.sqrt(np.mean(ew**2))),
        "tracking_error_final": float(en[-1]),
        "peak_abs_velocity": np.max(np.abs(ts.qd), axis=0).tolist(),
        "peak_abs_acceleration": np.max(np.abs(ts.qdd), axis=0).tolist(),
        "peak_actual_acceleration": peak_actual.tolist(),
        "peak_abs_torque": np.max(np.abs(ts.tau), axis=0).tolist(),
        "max_violation": {
            "position": _violation(ts.q, lim.get("position_lower"), lim.get("position_upper")),
            "velocity": _violation(ts.qd, lim.get("velocity_lower"), lim.get("velocity_upper")),
            "acceleration": _violation(
                ts.qdd, lim.get("acceleration_lower"), lim.get("acceleration_upper")
            ),
            "actual_acceleration": _violation(
                actual, lim.get("acceleration_lower"), lim.get("acceleration_upper")
            ),
            "torque": _violation(ts.tau, lim.get("torque_lower"), lim.get("torque_upper")),
        },
        "infeasible_steps": int(np.count_nonzero(ts.status == int(Status.INFEASIBLE))),
        "solver": {
            "name": solver.get("name", ""),
            "mode": solver.get("mode", ""),
            "iterations_median": float(np.median(it)) if it.size else 0.0,
            "iterations_max": int(np.max(it)) if it.size else 0,
            "residual_max": float(np.max(res)) if res.size else 0.0,
            "solve_time_us_median": float(np.median(st)) if st.size else 0.0,
            "solve_time_us_p99": float(np.percentile(st, 99)) if st.size else 0.0,
        },
    }


def write_metrics(metrics: dict[str, Any], path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    return p
