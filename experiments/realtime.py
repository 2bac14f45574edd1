"""Timing facts of a real-time run recorded in a bag (``metrics.json``'s ``realtime`` block)
and its timing figure.

In real-time mode (``lockstep: false``) the controller acts on a timer at its control rate on
the newest joint state it has. So a tick may act on a state an earlier tick already acted on
(no fresh state arrived in between: several ``/rnn_controller/state`` records share a stamp),
joint states may arrive faster than the ticks use them (some are never acted on), and timer
periods may be late. :func:`realtime_facts` counts these; the names are documented in
msgs_conventions.md ("Recording and analysis"). Every input is an array of integer
nanoseconds, in bag (arrival) order.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["LATE_FACTOR", "plot_timing", "realtime_facts", "repeat_violation"]

IntArray = npt.NDArray[np.int64]

#: A gap or period longer than this many control periods is "late" (as the controller's own
#: ``missed_deadlines``: periods > 1.5 dt).
LATE_FACTOR = 1.5

#: [ns] stamps beyond this (≈ 11.6 days) are on a wall clock, not a run's sim time from 0
#: (experiments.bag.WALL_CLOCK_NS).
_WALL_CLOCK_NS = 10**15

#: The controller's /diagnostics values copied into ``controller_timing`` (floats).
_TIMING_KEYS = ("timer_rate_hz", "period_p50_us", "period_p99_us", "period_max_us",
                "period_jitter_p99_us", "latency_p50_us", "latency_p99_us",
                "latency_max_us")  # fmt: skip


def _float(text: str | None) -> float | None:
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def _clocked(times_ns: npt.ArrayLike) -> IntArray:
    """Receive times [ns], sorted, without those logged at 0: on sim time a recorder's clock
    reads 0 until its first /clock (ROS's rule), so those say nothing about intervals."""
    t = np.asarray(times_ns, dtype=np.int64)
    return np.sort(t[t > 0])


def repeat_violation(values: npt.ArrayLike, lower: Any, upper: Any) -> float:
    """Largest amount [units of ``values``] by which rows of ``values`` (k, n) leave
    [``lower``, ``upper``] (0 if inside, or if there are no rows or no limits)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0 or lower is None or upper is None:
        return 0.0
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    v = np.maximum(np.maximum(x - hi, lo - x), 0.0)
    return float(np.nanmax(v)) if np.any(np.isfinite(v)) else 0.0


def realtime_facts(
    state_stamps_ns: npt.ArrayLike,
    dt: float,
    *,
    joint_state_stamps_ns: npt.ArrayLike | None = None,
    command_times_ns: npt.ArrayLike | None = None,
    diagnostics: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The ``realtime`` block of metrics.json.

    Args:
        state_stamps_ns: ``stamp_ns`` of every ``/rnn_controller/state`` record [ns].
        dt: control period [s].
        joint_state_stamps_ns: header stamps of the recorded ``/joint_states`` [ns] (None: the
            topic was not recorded; the facts that need it are then None).
        command_times_ns: receive times at the recorder of ``/effort_controller/commands``
            [ns] (None: not recorded); those logged at 0 (before the recorder's sim clock
            started) count as commands but not for the intervals.
        diagnostics: the ``values`` of the controller's last ``/diagnostics`` status (None:
            not recorded).

    Returns:
        ``control_ticks``, ``states_acted_on``, ``ticks_without_fresh_state``,
        ``repeated_stamps``, ``max_ticks_per_state``, ``state_gap_max_s``,
        ``late_state_gaps``, ``joint_states_recorded``, ``dropped_samples``,
        ``commands_recorded``, ``safe_commands``, ``command_gaps_max_s``,
        ``command_gap_p99_s``, ``late_periods``, ``periods``, ``controller_timing``.
    """
    stamps = np.asarray(state_stamps_ns, dtype=np.int64)
    distinct, ticks = np.unique(stamps, return_counts=True)
    gaps = np.diff(distinct) * 1e-9
    late_s = LATE_FACTOR * float(dt)
    out: dict[str, Any] = {
        "control_ticks": int(stamps.size),
        "states_acted_on": int(distinct.size),
        "ticks_without_fresh_state": int(stamps.size - distinct.size),
        "repeated_stamps": int(np.count_nonzero(ticks > 1)),
        "max_ticks_per_state": int(ticks.max()) if ticks.size else 0,
        "state_gap_max_s": float(gaps.max()) if gaps.size else 0.0,
        "late_state_gaps": int(np.count_nonzero(gaps > late_s + 1e-12)),
        "joint_states_recorded": None,
        "dropped_samples": None,
        "commands_recorded": None,
        "safe_commands": None,
        "command_gaps_max_s": None,
        "command_gap_p99_s": None,
        "late_periods": None,
        "periods": None,
        "controller_timing": None,
    }
    if joint_state_stamps_ns is not None:
        # As the record carries them: stamp_ns is a float64, exact up to 2⁵³ ns (104 days);
        # wall-clock stamps (ns since 1970) are rounded to a multiple of 256 ns there.
        js = np.asarray(joint_state_stamps_ns, dtype=np.int64)
        js = np.unique(js.astype(np.float64).astype(np.int64))
        if distinct.size:  # the states published while the controller ran
            js = js[(js >= distinct[0]) & (js <= distinct[-1])]
        out["joint_states_recorded"] = int(np.asarray(joint_state_stamps_ns).size)
        out["dropped_samples"] = int(np.count_nonzero(~np.isin(js, distinct)))
    if command_times_ns is not None:
        cmd = np.asarray(command_times_ns, dtype=np.int64)
        cgaps = np.diff(_clocked(cmd)) * 1e-9
        out["commands_recorded"] = int(cmd.size)
        out["safe_commands"] = max(int(cmd.size) - int(stamps.size), 0)
        out["command_gaps_max_s"] = float(cgaps.max()) if cgaps.size else 0.0
        out["command_gap_p99_s"] = float(np.percentile(cgaps, 99)) if cgaps.size else 0.0
    if diagnostics is not None:
        missed = _float(diagnostics.get("missed_deadlines"))
        periods = _float(diagnostics.get("periods"))
        out["late_periods"] = None if missed is None else int(missed)
        out["periods"] = None if periods is None else int(periods)
        out["controller_timing"] = {
            k: _float(diagnostics.get(k)) for k in _TIMING_KEYS if k in diagnostics
        }
    return out


def plot_timing(
    out_dir: Path,
    state_stamps_ns: npt.ArrayLike,
    dt: float,
    facts: Mapping[str, Any],
    *,
    command_times_ns: npt.ArrayLike | None = None,
    title: str = "",
) -> Path:
    """``timing.png``: the gaps between consecutive states acted on [ms] over t, the control
    ticks per state over t (> 1: ticks without a fresh state), and the intervals between
    commands at the recorder [ms]; late thresholds (1.5 dt) dashed. Returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    stamps = np.asarray(state_stamps_ns, dtype=np.int64)
    distinct, ticks = np.unique(stamps, return_counts=True)
    # Wall-clock stamps (ns since 1970) are shown from the first state acted on.
    origin = int(distinct[0]) if distinct.size and distinct[0] > _WALL_CLOCK_NS else 0
    t = (distinct - origin) * 1e-9
    xlabel = "t [s]" if origin == 0 else "t − first state acted on [s]"
    late_ms = LATE_FACTOR * float(dt) * 1e3
    fig = Figure(figsize=(15.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    ax = axes[0]
    if distinct.size > 1:
        ax.plot(t[1:], np.diff(distinct) * 1e-6, ".", ms=2.5, color="tab:blue")
    ax.axhline(late_ms, color="0.35", ls="--", lw=1.0, label=f"{LATE_FACTOR:g} dt")
    ax.set(xlabel=xlabel, ylabel="gap [ms]", title="gap between consecutive states acted on")
    ax.legend(fontsize=8, loc="upper right")
    ax = axes[1]
    ax.plot(t, ticks, ".", ms=2.5, color="tab:orange")
    if ticks.size and ticks.max() > 10:
        ax.set_yscale("log")
    ax.set(xlabel=xlabel, ylabel="ticks", title="control ticks per state (> 1: no fresh state)")
    ax = axes[2]
    clocked = None if command_times_ns is None else _clocked(command_times_ns)
    if clocked is not None and clocked.size > 1:
        cgaps = np.diff(clocked) * 1e-6
        ax.hist(cgaps, bins=60, color="tab:green", log=True)
        ax.axvline(late_ms, color="0.35", ls="--", lw=1.0)
        ax.set(xlabel="interval [ms] (recorder's clock)", ylabel="commands")
    else:
        ax.text(0.5, 0.5, "/effort_controller/commands not recorded", ha="center",
                transform=ax.transAxes)  # fmt: skip
    ax.set_title("intervals between commands at the recorder")
    summary = (
        f"{facts['control_ticks']} ticks on {facts['states_acted_on']} states: "
        f"{facts['ticks_without_fresh_state']} without a fresh state, "
        f"{facts['late_state_gaps']} gaps > {LATE_FACTOR:g} dt"
    )
    if facts.get("dropped_samples") is not None:
        summary += f", {facts['dropped_samples']} joint states never acted on"
    if facts.get("late_periods") is not None:
        summary += f"; controller: {facts['late_periods']} of {facts['periods']} periods late"
    fig.suptitle(f"{title + ': ' if title else ''}real-time timing — {summary}", fontsize=10)
    path = Path(out_dir) / "timing.png"
    fig.savefig(path, dpi=110)
    return path
